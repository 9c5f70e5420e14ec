// SPDX-License-Identifier: Apache-2.0
// The adaptive DMDd's two rules as plain functions: the frames left out of a
// channel's range, its trimmed range, and the stillness lengths. Shared by the batch form
// (adaptive_dmdd.hpp) and the streaming core (adaptive_anticipator.hpp); no Eigen, no
// allocation, no exceptions, so the firmware builds it.
//
// What it costs: trimmed_range() is two selections (std::nth_element) over n values;
// sorted_range() two reads.
#pragma once

#include <algorithm>

namespace takens {

// Frames left out at each end of a channel's range over n frames: ceil(n / 10).
constexpr int range_trim(int frames) {
  return (frames + 9) / 10;
}

// The order statistics the range keeps of n values: the (k+1)-th smallest and largest.
constexpr int range_keep(int n) {
  const int k = range_trim(n);
  return 2 * k >= n ? (n - 1) / 2 : k;
}

// The trimmed range of `values[0..n)` (reordered in place), widened to take in `last`.
template <typename Scalar>
void trimmed_range(Scalar* values, int n, Scalar last, Scalar& lo, Scalar& hi) {
  const int k = range_keep(n);
  std::nth_element(values, values + k, values + n);
  lo = values[k];
  std::nth_element(values + k, values + (n - 1 - k), values + n);
  hi = values[n - 1 - k];
  lo = last < lo ? last : lo;
  hi = last > hi ? last : hi;
}

// The same from values already sorted ascending (the streaming core keeps them so).
template <typename Scalar>
void sorted_range(const Scalar* sorted, int n, Scalar last, Scalar& lo, Scalar& hi) {
  const int k = range_keep(n);
  lo = sorted[k] < last ? sorted[k] : last;
  hi = sorted[n - 1 - k] > last ? sorted[n - 1 - k] : last;
}

// The stillness lengths for a window of n frames and d delays: J = round(c / 2) >= 1,
// L = min(2c, n - J) >= 1 (c = n - d >= 3, checked by the callers).
struct StillnessSpan {
  int lag = 1;     // J
  int frames = 1;  // L
};
constexpr StillnessSpan stillness_span(int context, int delays) {
  const int c = context - delays;
  StillnessSpan s;
  s.lag = (c + 1) / 2 < 1 ? 1 : (c + 1) / 2;
  s.frames = 2 * c < context - s.lag ? 2 * c : context - s.lag;
  if (s.frames < 1) s.frames = 1;
  return s;
}

}  // namespace takens
