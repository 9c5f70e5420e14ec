// SPDX-License-Identifier: Apache-2.0
// A trained prior: a linear map, learnt offline from other people's recordings, from the recent
// window of a stream to its next `horizon` frames. The core only reads it; training (sums of
// sufficient statistics, ridge strengths by leave-one-group-out) and the file format are the
// host's (app/prior.hpp, docs/prior-format.md).
//
// Features of an origin t (the newest frame x_t, c channels, `window` frames w):
//   levels:  x_t                                      (c values; only when `levels` is set)
//   changes: x_t - x_{t-1}, ..., x_{t-w+2} - x_{t-w+1} (c (w - 1) values, newest first)
// Targets: x_{t+h} - x_t for h = 1 .. horizon, frame-major (h - 1) c + channel. The forecast is
//   x_{t+h} = x_t + target_mean + (phi - feature_mean)^T weights, for every h up to `horizon`;
// with a rank r > 0 the weights are factored, features x r times `basis` (r x targets): the
// targets of every horizon move together along r patterns, so a forecast costs r (features +
// c h) multiply-adds instead of features x c h.
// Changes, not levels, by default: a sensor's offsets (gravity in its frame, where it was
// strapped) differ between people; its changes carry the motion.
//
// Cost: building phi is c w operations; a forecast of h frames is features x c h multiply-adds,
// or r (features + c h) with a rank. No allocation, no state: a view over the caller's arrays.
#pragma once

#include "takens/status.hpp"

#include <cmath>
#include <cstddef>
#include <span>

namespace takens {

template <typename Scalar>
struct PriorView {
  int channels = 0;
  int window = 0;   // frames of context a feature vector reads (2 or more)
  int horizon = 0;  // frames ahead it forecasts
  bool levels = false;
  const Scalar* feature_mean = nullptr;  // features()
  const Scalar* target_mean = nullptr;   // channels x horizon
  const Scalar* weights = nullptr;       // features() x columns(), row-major
  int rank = 0;                          // 0: weights are features() x targets()
  const Scalar* basis = nullptr;         // rank x targets(), row-major (rank > 0 only)

  int features() const { return channels * ((levels ? 1 : 0) + window - 1); }
  int targets() const { return channels * horizon; }
  int columns() const { return rank > 0 ? rank : targets(); }
  // Sizes positive, arrays present: what every use checks first.
  bool valid() const {
    return channels > 0 && window >= 2 && horizon > 0 && feature_mean && target_mean && weights &&
           rank >= 0 && (rank == 0 || basis);
  }
};

// phi of the origin whose newest frame is `frame(0)` and older ones `frame(k)`, k < window:
// frame(k) returns a pointer to that frame's `channels` values. `phi` holds features().
template <typename Scalar, typename FrameAt>
void prior_features(const PriorView<Scalar>& p, FrameAt&& frame, Scalar* phi) {
  int i = 0;
  if (p.levels)
    for (int c = 0; c < p.channels; ++c) phi[i++] = frame(0)[c];
  for (int k = 0; k + 1 < p.window; ++k) {
    const Scalar* a = frame(k);
    const Scalar* b = frame(k + 1);
    for (int c = 0; c < p.channels; ++c) phi[i++] = a[c] - b[c];
  }
}

namespace detail {
// z[r] += (phi[f] - feature_mean[f]) weights[f][r0 + r] down the features, for r < nr: with
// Block = nr the inner loop's trip count is a constant (z in registers); Block = 1 any nr.
template <int Block, typename Scalar>
void prior_coordinates(const PriorView<Scalar>& p, const Scalar* phi, int r0, int nr, Scalar* z) {
  const int count = Block > 1 ? Block : nr;
  for (int f = 0; f < p.features(); ++f) {
    const Scalar d = phi[f] - p.feature_mean[f];
    const Scalar* w = p.weights + static_cast<std::ptrdiff_t>(f) * p.rank + r0;
    for (int r = 0; r < count; ++r) z[r] += d * w[r];
  }
}
}  // namespace detail

// The forecast of frames 1 .. h after the origin into out[(j - 1) channels + c]: `phi` from
// prior_features(), `newest` the origin's frame. kBadArgument for an invalid view or h outside
// 1 .. horizon; kNonFiniteInput when phi or the newest frame is not finite (out untouched).
template <typename Scalar>
Status prior_forecast(const PriorView<Scalar>& p, std::span<const Scalar> phi,
                      std::span<const Scalar> newest, int h, std::span<Scalar> out) {
  if (!p.valid() || h < 1 || h > p.horizon || static_cast<int>(phi.size()) != p.features() ||
      static_cast<int>(newest.size()) != p.channels ||
      static_cast<int>(out.size()) < h * p.channels)
    return Status::kBadArgument;
  for (Scalar v : phi)
    if (!std::isfinite(v)) return Status::kNonFiniteInput;
  for (Scalar v : newest)
    if (!std::isfinite(v)) return Status::kNonFiniteInput;
  const int n = h * p.channels;
  const int q = p.targets();
  for (int j = 0; j < n; ++j) out[static_cast<std::size_t>(j)] = p.target_mean[j];
  if (p.rank > 0) {
    // The coordinates z of kBlock patterns at a time, accumulated down the features (a row of
    // the weights each: contiguous, and independent sums, where one pattern's dot product is a
    // serial chain of adds); a whole block has a trip count the compiler knows, so z stays in
    // registers (vector ones on a host, the FPU's on a microcontroller). Then z times those
    // patterns' first n targets, four patterns per pass over out (a quarter of its loads and
    // stores), each value's adds in pattern order as one pattern per pass would make them.
    // Scratch: kBlock scalars on the stack.
    constexpr int kBlock = 16;
    for (int r0 = 0; r0 < p.rank; r0 += kBlock) {
      const int nr = p.rank - r0 < kBlock ? p.rank - r0 : kBlock;
      Scalar z[kBlock] = {};
      if (nr == kBlock)
        detail::prior_coordinates<kBlock>(p, phi.data(), r0, kBlock, z);
      else
        detail::prior_coordinates<1>(p, phi.data(), r0, nr, z);
      int r = 0;
      for (; r + 4 <= nr; r += 4) {
        const Scalar* b0 = p.basis + static_cast<std::ptrdiff_t>(r0 + r) * q;
        const Scalar *b1 = b0 + q, *b2 = b1 + q, *b3 = b2 + q;
        for (int j = 0; j < n; ++j) {
          Scalar v = out[static_cast<std::size_t>(j)];
          v += z[r] * b0[j];
          v += z[r + 1] * b1[j];
          v += z[r + 2] * b2[j];
          v += z[r + 3] * b3[j];
          out[static_cast<std::size_t>(j)] = v;
        }
      }
      for (; r < nr; ++r) {
        const Scalar* row = p.basis + static_cast<std::ptrdiff_t>(r0 + r) * q;
        for (int j = 0; j < n; ++j) out[static_cast<std::size_t>(j)] += z[r] * row[j];
      }
    }
  } else {
    for (int f = 0; f < p.features(); ++f) {
      const Scalar d = phi[static_cast<std::size_t>(f)] - p.feature_mean[f];
      const Scalar* row = p.weights + static_cast<std::ptrdiff_t>(f) * q;
      for (int j = 0; j < n; ++j) out[static_cast<std::size_t>(j)] += d * row[j];
    }
  }
  for (int j = 0; j < n; ++j)
    out[static_cast<std::size_t>(j)] += newest[static_cast<std::size_t>(j % p.channels)];
  return Status::kOk;
}

}  // namespace takens
