// SPDX-License-Identifier: Apache-2.0
// The checks every streaming core (anticipator.hpp, robust_anticipator.hpp) shares: its settings
// against its capacities, a frame's values, and a forecast's plausibility before it leaves.
//
// check_settings() refuses, in this order: bad arguments (kBadArgument: no channels, no context,
// too few delays, refit_period < 1, a negative or non-finite runaway factor, or what the core
// itself refuses), what exceeds the capacities (kCapacityExceeded: channels, context), a window
// of fewer than 3 delay vectors (kWindowTooShort), more delay vectors than MaxColumns
// (kCapacityExceeded), more targets than MaxTargets (kCapacityExceeded), then no targets or a
// target index outside the frame (kBadArgument). plausible() passes a forecast whose values are
// finite and (runaway_factor > 0) within runaway_factor times a scale of the last value.
//
// What it costs: O(channels + targets) for the checks, O(h) per target for the guard; no state.
#pragma once

#include "takens/status.hpp"

#include <cmath>
#include <cstddef>
#include <limits>

namespace takens::detail {

// `own_arguments_ok`: the core's own fields are valid; `columns()` (called only once channels,
// context and delays are in range) gives the most delay vectors the settings need.
template <int MaxChannels, int MaxContext, int MaxColumns, int MaxTargets, typename Settings,
          typename Columns>
Status check_settings(const Settings& c, int min_delays, bool own_arguments_ok,
                      const Columns& columns) {
  if (c.channels < 1 || c.context < 1 || c.delays < min_delays || c.refit_period < 1 ||
      !own_arguments_ok)
    return Status::kBadArgument;
  if (!(c.runaway_factor >= 0) || !std::isfinite(c.runaway_factor)) return Status::kBadArgument;
  if (c.channels > MaxChannels || c.context > MaxContext) return Status::kCapacityExceeded;
  if (c.context - c.delays < 3) return Status::kWindowTooShort;
  if (columns() > MaxColumns) return Status::kCapacityExceeded;
  if (c.target_count > MaxTargets || (c.target_count < 0 && c.channels > MaxTargets))
    return Status::kCapacityExceeded;
  if (c.target_count == 0) return Status::kBadArgument;
  for (int i = 0; i < c.target_count; ++i) {
    const int t = c.targets[static_cast<std::size_t>(i)];
    if (t < 0 || t >= c.channels) return Status::kBadArgument;
  }
  return Status::kOk;
}

// target_count < 0 means every channel, in order: spelled out.
template <typename Settings>
void resolve_targets(Settings& c) {
  if (c.target_count >= 0) return;
  c.target_count = c.channels;
  for (int i = 0; i < c.channels; ++i) c.targets[static_cast<std::size_t>(i)] = i;
}

// True when frame[0..m-1] are all finite.
template <typename Scalar>
bool finite_frame(const Scalar* frame, int m) {
  for (int i = 0; i < m; ++i)
    if (!std::isfinite(frame[i])) return false;
  return true;
}

// Holds: every step of out (target_count x h, column-major) is the last frame's targets.
template <typename Scalar, typename Index>
void hold(const Scalar* last, const Index& targets, int mt, int h, Scalar* out) {
  for (int j = 0; j < h; ++j)
    for (int t = 0; t < mt; ++t) out[j * mt + t] = last[targets[static_cast<std::size_t>(t)]];
}

// Target t's forecast (out[j * mt + t], j < h) is finite and, with runaway_factor > 0, within
// runaway_factor * (scale + 1e-6 |last|) of `last`.
template <typename Scalar>
bool plausible(const Scalar* out, int h, int mt, int t, Scalar last, Scalar scale,
               Scalar runaway_factor) {
  const bool bounded = runaway_factor > Scalar(0);
  const Scalar limit =
      runaway_factor * (scale + Scalar(1e-6) * std::abs(last)) + std::numeric_limits<Scalar>::min();
  for (int j = 0; j < h; ++j) {
    const Scalar v = out[j * mt + t];
    if (!std::isfinite(v)) return false;
    if (bounded && !(std::abs(v - last) <= limit)) return false;
  }
  return true;
}

}  // namespace takens::detail
