// SPDX-License-Identifier: Apache-2.0
// MedianHistogram: the median of a stream of non-negative numbers in fixed memory, to within a
// stated relative error.
//
// A log-spaced histogram made from the bits of the double itself: for a positive finite x, the
// exponent and the top kMantissaBits bits of the mantissa name its bin, so every bin spans a
// ratio of at most 1 + 2^-10 and the bin's midpoint is within 2^-11 (0.049 %) of every value in
// it. median() returns the midpoint of the bin(s) holding the middle value(s): its relative error
// is at most kRelativeError. Exact zeros and +inf have bins of their own (reported exactly).
// Memory: one block of 1024 counters (4 KiB) per binary exponent that occurs, allocated the first
// time it does (a stream of squared errors touches a few dozen); nothing grows with the count.
// add() is O(1); median() walks the occupied blocks. NaN is refused (add() returns false).
#pragma once

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace takens::app {

class MedianHistogram {
 public:
  static constexpr int kMantissaBits = 10;
  static constexpr double kRelativeError = 1.0 / (1 << (kMantissaBits + 1));  // 2^-11

  // Counts x (>= 0, +inf allowed); false (not counted) for NaN or a negative x.
  bool add(double x) {
    if (!(x >= 0.0)) return false;
    ++count_;
    if (x == 0.0) {
      ++zeros_;
    } else if (std::isinf(x)) {
      ++infinities_;
    } else {
      const std::uint64_t key = std::bit_cast<std::uint64_t>(x) >> (52 - kMantissaBits);
      const auto block = static_cast<std::size_t>(key >> kMantissaBits);
      if (blocks_.empty()) blocks_.resize(kBlocks);
      if (!blocks_[block]) blocks_[block] = std::make_unique<Block>();
      ++(*blocks_[block])[key & kMask];
    }
    return true;
  }
  std::uint64_t count() const { return count_; }
  // The median (mean of the two middle values for an even count), within kRelativeError; NaN
  // when nothing was added.
  double median() const {
    if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
    const double lo = kth((count_ - 1) / 2), hi = kth(count_ / 2);
    return lo == hi ? lo : 0.5 * (lo + hi);
  }
  // Bytes held (the blocks allocated and the block table).
  std::size_t bytes() const {
    std::size_t n = blocks_.capacity() * sizeof(blocks_[0]);
    for (const auto& b : blocks_) n += b ? sizeof(Block) : 0;
    return n;
  }

 private:
  static constexpr std::size_t kPerBlock = std::size_t{1} << kMantissaBits;
  static constexpr std::uint64_t kMask = kPerBlock - 1;
  static constexpr std::size_t kBlocks = 2048;  // binary exponents of a double (with subnormals)
  using Block = std::array<std::uint32_t, kPerBlock>;

  // The k-th smallest value counted (0-based), as its bin's midpoint.
  double kth(std::uint64_t k) const {
    if (k < zeros_) return 0.0;
    std::uint64_t seen = zeros_;
    for (std::size_t b = 0; b < blocks_.size(); ++b) {
      if (!blocks_[b]) continue;
      const Block& block = *blocks_[b];
      for (std::size_t i = 0; i < kPerBlock; ++i) {
        seen += block[i];
        if (k < seen) {
          const std::uint64_t key = (std::uint64_t{b} << kMantissaBits) | i;
          const double lo = std::bit_cast<double>(key << (52 - kMantissaBits));
          const double hi = std::bit_cast<double>((key + 1) << (52 - kMantissaBits));
          return 0.5 * (lo + hi);
        }
      }
    }
    return std::numeric_limits<double>::infinity();
  }

  std::uint64_t count_ = 0, zeros_ = 0, infinities_ = 0;
  std::vector<std::unique_ptr<Block>> blocks_;  // kBlocks entries once anything is added
};

}  // namespace takens::app
