// SPDX-License-Identifier: Apache-2.0
// HDF5 loaded on first use: see hdf5_lazy.hpp.
#include "hdf5_lazy.hpp"

#include "takens/sim/motion.hpp"

#include <dlfcn.h>

#include <string>

namespace takens::sim::hdf5 {

const Api& api() {
  static const Api loaded = [] {
    void* lib = ::dlopen(TAKENS_HDF5_SONAME, RTLD_NOW | RTLD_GLOBAL);
    if (!lib)
      throw Failure(std::string("cannot load the HDF5 library (" TAKENS_HDF5_SONAME "): ") +
                  ::dlerror());
    Api a;
    auto load = [&](auto& fn, const char* name) {
      void* sym = ::dlsym(lib, name);
      if (!sym) throw Failure(std::string(TAKENS_HDF5_SONAME ": no symbol ") + name);
      fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(sym);
    };
#define TAKENS_HDF5_LOAD(name) load(a.name, #name);
    TAKENS_HDF5_LOAD(H5open)
    TAKENS_HDF5_LOAD(H5Eget_auto2)
    TAKENS_HDF5_LOAD(H5Eset_auto2)
    TAKENS_HDF5_LOAD(H5Fis_hdf5)
    TAKENS_HDF5_LOAD(H5Fopen)
    TAKENS_HDF5_LOAD(H5Fclose)
    TAKENS_HDF5_LOAD(H5Lexists)
    TAKENS_HDF5_LOAD(H5Dopen2)
    TAKENS_HDF5_LOAD(H5Dclose)
    TAKENS_HDF5_LOAD(H5Dget_space)
    TAKENS_HDF5_LOAD(H5Dread)
    TAKENS_HDF5_LOAD(H5Sclose)
    TAKENS_HDF5_LOAD(H5Screate_simple)
    TAKENS_HDF5_LOAD(H5Sget_simple_extent_ndims)
    TAKENS_HDF5_LOAD(H5Sget_simple_extent_dims)
    TAKENS_HDF5_LOAD(H5Sselect_hyperslab)
#undef TAKENS_HDF5_LOAD
    if (a.H5open() < 0) throw Failure(TAKENS_HDF5_SONAME ": H5open failed");
    // The global lookup, not the library's own symbol: a program that also links HDF5 (the
    // tests) holds a copy-relocated H5T_NATIVE_DOUBLE_g of its own, the one HDF5 then sets.
    void* native = ::dlsym(RTLD_DEFAULT, "H5T_NATIVE_DOUBLE_g");
    if (!native) throw Failure(TAKENS_HDF5_SONAME ": no symbol H5T_NATIVE_DOUBLE_g");
    a.native_double_g = static_cast<const hid_t*>(native);
    return a;
  }();
  return loaded;
}

}  // namespace takens::sim::hdf5
