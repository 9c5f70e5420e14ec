// SPDX-License-Identifier: Apache-2.0
// HDF5 loaded when first needed (dlopen), not at program start: libhdf5 pulls in libcurl, TLS,
// Kerberos and LDAP (about 35 shared libraries), which every `takens` start would otherwise load
// and relocate, though only the Human3.6M reader uses it. The SONAME comes from the library
// found at configure time (TAKENS_HDF5_SONAME). Private to sim/src.
#pragma once

#include <hdf5.h>

namespace takens::sim::hdf5 {

struct Api {
#define TAKENS_HDF5_FN(name) decltype(&::name) name = nullptr;
  TAKENS_HDF5_FN(H5open)
  TAKENS_HDF5_FN(H5Eget_auto2)
  TAKENS_HDF5_FN(H5Eset_auto2)
  TAKENS_HDF5_FN(H5Fis_hdf5)
  TAKENS_HDF5_FN(H5Fopen)
  TAKENS_HDF5_FN(H5Fclose)
  TAKENS_HDF5_FN(H5Lexists)
  TAKENS_HDF5_FN(H5Dopen2)
  TAKENS_HDF5_FN(H5Dclose)
  TAKENS_HDF5_FN(H5Dget_space)
  TAKENS_HDF5_FN(H5Dread)
  TAKENS_HDF5_FN(H5Sclose)
  TAKENS_HDF5_FN(H5Screate_simple)
  TAKENS_HDF5_FN(H5Sget_simple_extent_ndims)
  TAKENS_HDF5_FN(H5Sget_simple_extent_dims)
  TAKENS_HDF5_FN(H5Sselect_hyperslab)
#undef TAKENS_HDF5_FN
  const hid_t* native_double_g = nullptr;  // H5T_NATIVE_DOUBLE_g
  // H5T_NATIVE_DOUBLE, as its macro computes it: H5open() first (the library may have been
  // closed and reopened by other code in the process, which renumbers its types).
  hid_t native_double() const {
    H5open();
    return *native_double_g;
  }
};

// The library, loaded and initialised on the first call (thread-safe); throws Failure naming the
// library when it cannot be loaded.
const Api& api();

}  // namespace takens::sim::hdf5
