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
//   x_{t+h} = x_t + target_mean + (phi - feature_mean)^T weights, for every h up to `horizon`.
// Changes, not levels, by default: a sensor's offsets (gravity in its frame, where it was
// strapped) differ between people; its changes carry the motion.
//
// Cost: building phi is c w operations; a forecast of h frames is features x c h multiply-adds
// (M5, 30 frames, 20 ahead: 450 x 300). No allocation, no state: a view over the caller's arrays.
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
  const Scalar* weights = nullptr;       // features() x (channels horizon), row-major

  int features() const { return channels * ((levels ? 1 : 0) + window - 1); }
  int targets() const { return channels * horizon; }
  // Sizes positive, arrays present: what every use checks first.
  bool valid() const {
    return channels > 0 && window >= 2 && horizon > 0 && feature_mean && target_mean && weights;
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
  for (int f = 0; f < p.features(); ++f) {
    const Scalar d = phi[static_cast<std::size_t>(f)] - p.feature_mean[f];
    const Scalar* row = p.weights + static_cast<std::ptrdiff_t>(f) * q;
    for (int j = 0; j < n; ++j) out[static_cast<std::size_t>(j)] += d * row[j];
  }
  for (int j = 0; j < n; ++j)
    out[static_cast<std::size_t>(j)] += newest[static_cast<std::size_t>(j % p.channels)];
  return Status::kOk;
}

}  // namespace takens
