// SPDX-License-Identifier: Apache-2.0
// Each method's defaults, defined once: the batch functions (batch/), the streaming cores
// (stream/) and the host forecaster take theirs from here.
//
// Where two uses of one method differ, both are named here with the reason:
// - The paper's DMDd clamps unstable eigenvalues in the streaming core (a wearable's forecast
//   must not diverge) and not where the paper is reproduced (the batch fit_dmd() and the replay
//   of `--method paper`, whose numbers are the paper's protocol).
// - The paper's rank tolerance is relative to s_max on the singular values of X in the batch
//   (numpy's matrix_rank default, max(rows, cols) eps; docs/protocol.md) and relative to the
//   largest diagonal on the Cholesky pivots of G_XX = X^T X in the stream (squared singular values,
//   so a different quantity; 1e4 eps of the Gram's type).
// - The runaway guard exists only in the streaming cores (a batch forecast is one call the
//   caller inspects); the paper's replay turns it off with the clamp.
// No state, no cost: constants only.
#pragma once

#include <limits>

namespace takens::defaults {

// The paper's window at 100 Hz: 1 s of context, 80 delays (c = 20 delay vectors).
inline constexpr int kContext = 100;
inline constexpr int kDelays = 80;

// A streaming forecast moving further than this many times its window's scale from the last
// frame is replaced by holding it (0: only NaN/inf are guarded).
inline constexpr double kRunawayFactor = 1000.0;

// The paper's DMDd.
inline constexpr bool kPaperClampStream = true;         // Anticipator::Settings
inline constexpr bool kPaperClampReproduction = false;  // DmdSettings, the paper's replay
// Batch: singular values <= this * s_max are dropped, for a rows x cols X.
template <typename Scalar>
constexpr Scalar batch_rank_tolerance(long rows, long cols) {
  return static_cast<Scalar>(rows > cols ? rows : cols) * std::numeric_limits<Scalar>::epsilon();
}
// Stream: Cholesky pivots / eigenvalues of G_XX <= this * its largest diagonal are dropped.
template <typename Accum>
constexpr Accum stream_rank_tolerance() {
  return Accum(1e4) * std::numeric_limits<Accum>::epsilon();
}

// The robust DMDd (and the adaptive one, built on it), batch and stream alike.
inline constexpr double kRidge = 1e-3;  // Tikhonov weight relative to trace / p
inline constexpr bool kRobustClamp = true;
inline constexpr bool kBag = true;
inline constexpr bool kForwardBackward = true;

// The adaptive DMDd's two decisions.
inline constexpr bool kRangeClip = true;
inline constexpr bool kStillShrink = true;

}  // namespace takens::defaults
