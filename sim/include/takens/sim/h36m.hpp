// SPDX-License-Identifier: Apache-2.0
// Human3.6M reader: the `3D_positions` dataset of a take, as the paper's 17 joints.
//
// A take is an HDF5 file with one dataset `3D_positions`, shape (96, N) float64: 32 joints x
// (x, y, z) in millimetres, world frame, z up, 50 Hz, one frame per column. read_h36m() keeps the
// 17 joints of docs/protocol.md in its order (m = 51 rows) and names them with h36m_joint_names().
// Cost: one HDF5 read of the 51 rows kept (51 N doubles, the other 45 rows are not read) and one
// transposing copy into the column-major positions; the file is closed before it returns.
// read_h36m_rows() is the same read without the copy, into a buffer the caller keeps and reuses.
#pragma once

#include "takens/sim/motion.hpp"

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace takens::sim {

// The 0-based ids, among Human3.6M's 32 joints, of the 17 joints kept, in docs/protocol.md's order.
const std::vector<int>& h36m_joint_ids();

// The largest position a take holds, mm (100 km): beyond it the squared errors of a forecast
// overflow, so it is an error naming the frame, not a NaN score.
inline constexpr double kH36mMaxAbsPositionMm = 1e8;
// The frame rate of the takes' 3D_positions.
inline constexpr double kH36mRateHz = 50.0;

// Reads one take. Throws Failure ("<file>: <what>") for a missing or corrupt file, a missing
// dataset, a shape other than (96, N), a value not finite or beyond kH36mMaxAbsPositionMm.
Motion read_h36m(const std::filesystem::path& file);

// Doubles kept from one read to the next: grown, never shrunk, never zeroed (contents are not
// kept when it grows). Its memory comes in 2 MiB-aligned blocks the kernel is asked (madvise) to
// back with huge pages: every fresh 4 KiB page costs a page fault, and on a virtual machine a
// fault can cost tens of microseconds, more than reading the page's data.
class RowBuffer {
 public:
  double* data() { return data_.get(); }
  const double* data() const { return data_.get(); }
  std::size_t size() const { return size_; }
  void resize(std::size_t n);  // throws std::bad_alloc when memory runs out

 private:
  struct Free {
    void operator()(double* p) const;
  };
  std::unique_ptr<double[], Free> data_;
  std::size_t size_ = 0, capacity_ = 0;
};

// Reads the rows of `joint_ids` (ascending, of the 32; by default the same 17) with one HDF5 read
// straight into `rows`, in the file's layout: row-major 3 |ids| x N (one coordinate per row, N
// frames), resized to that many doubles; a buffer reused from take to take costs no fresh
// pages. Returns N. Throws as read_h36m() does.
std::size_t read_h36m_rows(const std::filesystem::path& file, RowBuffer& rows,
                           const std::vector<int>& joint_ids = h36m_joint_ids());

// The action of a take: the file name up to the first space or dot ("Walking 1.h5" -> Walking).
std::string h36m_action(const std::filesystem::path& file);

}  // namespace takens::sim
