// SPDX-License-Identifier: Apache-2.0
#include "takens/sim/h36m.hpp"

#include "hdf5_lazy.hpp"

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <new>

#include <sys/mman.h>

namespace takens::sim {
namespace {

constexpr int kAllJoints = 32;
constexpr const char* kDataset = "3D_positions";

// Closes an HDF5 handle on scope exit (each kind has its own close function).
struct H5Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  ~H5Handle() {
    if (id >= 0) close(id);
  }
};

// Silences HDF5's own stack dump on stderr: errors are reported once, as our own message.
struct QuietHdf5 {
  const hdf5::Api& h5 = hdf5::api();
  H5E_auto2_t func = nullptr;
  void* data = nullptr;
  QuietHdf5() {
    h5.H5Eget_auto2(H5E_DEFAULT, &func, &data);
    h5.H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { h5.H5Eset_auto2(H5E_DEFAULT, func, data); }
};

}  // namespace

const std::vector<int>& h36m_joint_ids() {
  static const std::vector<int> ids = {0, 1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27};
  return ids;
}

std::string h36m_action(const std::filesystem::path& file) {
  const std::string name = file.filename().string();
  return name.substr(0, name.find_first_of(" ."));
}

void RowBuffer::Free::operator()(double* p) const {
  std::free(p);
}

void RowBuffer::resize(std::size_t n) {
  if (n > capacity_) {
    constexpr std::size_t kHugePage = std::size_t{2} << 20;
    const std::size_t bytes = (n * sizeof(double) + kHugePage - 1) / kHugePage * kHugePage;
    void* p = std::aligned_alloc(kHugePage, bytes);
    if (!p) throw std::bad_alloc();
    // Only a request: without transparent huge pages the memory is the same, in 4 KiB pages.
    ::madvise(p, bytes, MADV_HUGEPAGE);
    data_.reset(static_cast<double*>(p));
    capacity_ = bytes / sizeof(double);
  }
  size_ = n;
}

std::size_t read_h36m_rows(const std::filesystem::path& file, RowBuffer& rows,
                           const std::vector<int>& joint_ids) {
  const std::string where = file.string() + ": ";
  if (!std::filesystem::exists(file)) throw Failure(where + "no such file");
  QuietHdf5 quiet;
  const hdf5::Api& h5 = quiet.h5;
  H5Handle f{h5.H5Fopen(file.c_str(), 0x0000u /* H5F_ACC_RDONLY, whose macro calls H5check() */,
                        H5P_DEFAULT),
             h5.H5Fclose};
  // Asked only on failure: H5Fis_hdf5 opens the file once more (a tenth of a take's read time).
  if (f.id < 0 && h5.H5Fis_hdf5(file.c_str()) <= 0) throw Failure(where + "not an HDF5 file");
  if (f.id < 0) throw Failure(where + "cannot open as HDF5 (corrupt?)");
  if (h5.H5Lexists(f.id, kDataset, H5P_DEFAULT) <= 0)
    throw Failure(where + "no dataset '" + kDataset + "'");
  H5Handle ds{h5.H5Dopen2(f.id, kDataset, H5P_DEFAULT), h5.H5Dclose};
  if (ds.id < 0) throw Failure(where + "cannot open dataset '" + kDataset + "'");
  H5Handle space{h5.H5Dget_space(ds.id), h5.H5Sclose};
  if (h5.H5Sget_simple_extent_ndims(space.id) != 2)
    throw Failure(where + "dataset '" + kDataset + "' is not 2-D");
  hsize_t dims[2] = {0, 0};
  h5.H5Sget_simple_extent_dims(space.id, dims, nullptr);
  if (dims[0] != 3 * kAllJoints)
    throw Failure(where + "dataset '" + kDataset + "' has shape (" + std::to_string(dims[0]) +
                  ", " + std::to_string(dims[1]) + "), expected (96, frames)");
  const auto frames = static_cast<std::size_t>(dims[1]);
  const std::size_t kept = 3 * joint_ids.size();
  rows.resize(kept * frames);
  if (frames == 0) return 0;
  // One read of the rows of the joints kept (their runs of consecutive joints as one
  // hyperslab selection), into the row-major (3 joints, N) buffer: the file's layout.
  H5Handle file_space{h5.H5Dget_space(ds.id), h5.H5Sclose};
  const auto& ids = joint_ids;
  bool first = true;
  for (std::size_t j = 0; j < ids.size();) {
    std::size_t run = 1;
    while (j + run < ids.size() && ids[j + run] == ids[j] + static_cast<int>(run)) ++run;
    const hsize_t start[2] = {3 * static_cast<hsize_t>(ids[j]), 0};
    const hsize_t count[2] = {3 * static_cast<hsize_t>(run), dims[1]};
    if (h5.H5Sselect_hyperslab(file_space.id, first ? H5S_SELECT_SET : H5S_SELECT_OR, start,
                               nullptr, count, nullptr) < 0)
      throw Failure(where + "cannot select the joints of dataset '" + kDataset + "'");
    first = false;
    j += run;
  }
  const hsize_t mem_dims[2] = {static_cast<hsize_t>(kept), dims[1]};
  H5Handle mem_space{h5.H5Screate_simple(2, mem_dims, nullptr), h5.H5Sclose};
  if (h5.H5Dread(ds.id, h5.native_double(), mem_space.id, file_space.id, H5P_DEFAULT, rows.data()) <
      0)
    throw Failure(where + "cannot read dataset '" + kDataset + "' (corrupt?)");
  const Eigen::Map<const Eigen::ArrayXd> all(rows.data(), static_cast<Eigen::Index>(rows.size()));
  if (!all.allFinite()) throw Failure(where + "dataset holds NaN or infinite values");
  // A position no body reaches would overflow the squared errors to inf (a NaN score): named
  // by frame, as a bad cell of a log is.
  if (!(all.abs() <= kH36mMaxAbsPositionMm).all())
    for (std::size_t i = 0; i < rows.size(); ++i)
      if (!(std::abs(rows.data()[i]) <= kH36mMaxAbsPositionMm))
        throw Failure(where + "frame " + std::to_string(i % frames) + ", joint " +
                      h36m_joint_names()[i / frames / 3] + ": position " +
                      std::to_string(rows.data()[i]) + " mm is beyond +-" +
                      std::to_string(static_cast<long long>(kH36mMaxAbsPositionMm)) +
                      " mm (not a body's motion)");
  return frames;
}

Motion read_h36m(const std::filesystem::path& file) {
  // (The buffer is kept from one take to the next: fresh pages cost a fault each.)
  thread_local RowBuffer rows;
  const std::size_t frames = read_h36m_rows(file, rows, h36m_joint_ids());
  const auto kept = static_cast<Eigen::Index>(3 * h36m_joint_ids().size());
  Motion m;
  m.joint_names = h36m_joint_names();
  // HDF5 cannot transpose: one copy makes the column-major 51 x N of Motion (a frame per column).
  m.positions =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          rows.data(), kept, static_cast<Eigen::Index>(frames));
  m.rate_hz = kH36mRateHz;
  m.unit = std::string("mm");
  m.up_axis = std::string("z");  // (a std::string, not a literal: GCC 12 warns falsely otherwise)
  m.source = file.string();
  return m;
}

}  // namespace takens::sim
