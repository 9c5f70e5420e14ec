// SPDX-License-Identifier: Apache-2.0
// Adaptive DMDd, batch form: the robust DMDd (robust_dmdd.hpp) told, from the window itself, how
// far to trust it against holding the last frame. The default method of `takens
// replay` and `takens anticipate`; adaptive_anticipator.hpp is its fixed-memory streaming form,
// equal to this function to rounding on every window.
//
// What it is. Two decisions on top of the robust forecast f (frames n+1..n+h of the window's
// n frames x_0..x_{n-1}, m channels), both scale-free:
//  1. Range: each channel's forecast is clipped to the range that channel took in the window,
//     its highest and lowest tenth of frames left out (range_trim(n) = ceil(n / 10) each side),
//     widened to take in the last frame. Accelerations of a body are bounded and a cycle
//     repeats within the range it has shown; a forecast outside it is the model extrapolating
//     its own fit (a walk starting out of stillness, the ringing after an impact), not the
//     body; and an excursion of a few frames (a motion-capture glitch, an impact) must not
//     widen the range it sets. (Positions are not bounded so: turn this off for them.)
//  2. Stillness: the forecast's displacement from the last frame is scaled by
//     phi = 1 - s_1 / s_J, clipped to [0, 1], where s_j is the sum over the newest L frames of
//     |x_t - x_{t-j}| (the Euclidean norm over all m channels), J = round(c / 2) and
//     L = min(2c, n - J), c = n - delays. White noise around a still pose has the same spread
//     at every lag (s_1 = s_J: phi = 0, hold); predictable motion spreads with the lag (smooth
//     motion s_J ~ J s_1: phi near 1, the model as it is). What lies between is trusted in
//     proportion. A still pose is where holding is nearly exact and any model fitted on the
//     motion before it loses by a large factor.
// docs/beyond-the-paper.md has the measurements that led here and what else was tried.
//
// What it costs. The robust batch, plus O(n m) for the range and O(L m) for the stillness.
// This function allocates (Eigen dynamic matrices, and a copy of each channel for its range).
#pragma once

#include "takens/adaptive_rules.hpp"
#include "takens/batch/robust_dmdd.hpp"
#include "takens/defaults.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

namespace takens {

template <typename Scalar>
struct AdaptiveDmddSettings {
  RobustDmddSettings<Scalar> robust{};         // the model (delays, ridge, bag, ...)
  bool range_clip = defaults::kRangeClip;      // decision 1 (off for positions)
  bool still_shrink = defaults::kStillShrink;  // decision 2
};

struct AdaptiveDmddInfo {
  RobustDmddInfo robust{};
  double stillness_weight = 1.0;  // phi: 1 the model's displacement as it is, 0 hold
  int clipped_values = 0;         // forecast values clipped to their channel's range
};

// Forecast of frames n+1 .. n+horizon of `window` (m x n, one frame per column) into `out`
// (m x horizon). Returns as forecast_robust_dmdd().
template <typename Scalar, typename Derived>
Status forecast_adaptive_dmdd(const Eigen::MatrixBase<Derived>& window, int horizon,
                              const AdaptiveDmddSettings<Scalar>& o,
                              Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& out,
                              AdaptiveDmddInfo* info = nullptr) {
  AdaptiveDmddInfo local;
  AdaptiveDmddInfo& inf = info ? *info : local;
  inf = AdaptiveDmddInfo{};
  const Status st = forecast_robust_dmdd(window, horizon, o.robust, out, &inf.robust);
  if (st != Status::kOk) return st;
  const Eigen::Index n = window.cols();
  const auto last = window.col(n - 1).template cast<Scalar>();
  if (o.range_clip) {
    std::vector<Scalar> values(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < window.rows(); ++i) {
      for (Eigen::Index t = 0; t < n; ++t)
        values[static_cast<std::size_t>(t)] = static_cast<Scalar>(window(i, t));
      Scalar lo, hi;
      trimmed_range(values.data(), static_cast<int>(n), last(i), lo, hi);
      for (Eigen::Index j = 0; j < out.cols(); ++j) {
        const Scalar v = std::clamp(out(i, j), lo, hi);
        inf.clipped_values += v != out(i, j) ? 1 : 0;
        out(i, j) = v;
      }
    }
  }
  if (o.still_shrink) {
    const StillnessSpan span = stillness_span(static_cast<int>(n), o.robust.delays);
    double s1 = 0, sj = 0;
    for (Eigen::Index t = n - span.frames; t < n; ++t) {
      const auto now = window.col(t).template cast<double>();
      s1 += (now - window.col(t - 1).template cast<double>()).norm();
      sj += (now - window.col(t - span.lag).template cast<double>()).norm();
    }
    const double phi = sj > 0 ? std::clamp(1.0 - s1 / sj, 0.0, 1.0) : 0.0;
    inf.stillness_weight = phi;
    for (Eigen::Index j = 0; j < out.cols(); ++j)
      out.col(j) = last + static_cast<Scalar>(phi) * (out.col(j) - last);
  }
  return Status::kOk;
}

}  // namespace takens
