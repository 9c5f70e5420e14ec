// SPDX-License-Identifier: Apache-2.0
// Sized anticipators: the streaming cores with their capacities derived, at compile time, from
// the sizes a user knows: channels per frame, context (frames in the window), delays, the
// longest horizon to forecast, and how many channels to forecast.
//
//   using Core = takens::SizedAdaptiveAnticipator<float, 3, 100, 80, 20>;  // channels, context,
//   auto core = std::make_unique<Core>();  // delays, horizon; configured for exactly those
//   core->push(std::span<const float>(frame));  // ... then core->forecast(20, std::span(out))
//
// The raw cores (anticipator.hpp, robust_anticipator.hpp) take capacities instead: MaxColumns is
// context - delays for the paper's method and round(3 (context - delays) / 2) for the robust one
// (its largest model), and a wrong one is found only at run time as kCapacityExceeded. Here a
// size that cannot work (context - delays < 3, a horizon < 1, ...) is a static_assert, and the
// default constructor configures the core with the sizes (every channel forecast when Targets
// equals Channels, else the first Targets; change them through sized_config() and configure()).
//
// What it costs: nothing beyond the core it names (same class, no virtual calls, no allocation).
// Its state is sizeof(Core), fixed, and grows with the capacities (about Context x columns
// Accum values of band and Gram rings): tens of KB for a wearable's sizes, up to megabytes on a
// host, so allocate it once (std::make_unique), not on the stack.
#pragma once

#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/stream/robust_anticipator.hpp"
#include "takens/status.hpp"

namespace takens {

// Delay-vector columns each core needs for a context and delays.
constexpr int paper_columns(int context, int delays) {
  return context - delays;
}
// The robust core's largest model: round(3c/2) columns (c = context - delays), at most context - 1
// (robust_anticipator.hpp's layout()).
constexpr int robust_columns(int context, int delays) {
  const int c = context - delays;
  const int big = (3 * c + 1) / 2;
  return big > context - 1 ? context - 1 : big;
}

namespace detail {

template <typename Core, int Channels, int Context, int Delays, int Horizon, int Targets>
class Sized : public Core {
  static_assert(Channels >= 1 && Targets >= 1 && Targets <= Channels, "1 <= Targets <= Channels");
  static_assert(Delays >= 1, "delays >= 1");
  static_assert(Context - Delays >= 3, "context - delays must be at least 3 delay vectors");
  static_assert(Horizon >= 1, "horizon >= 1");

 public:
  using Settings = typename Core::Settings;
  static constexpr int channels = Channels;
  static constexpr int context = Context;
  static constexpr int delays = Delays;
  static constexpr int horizon = Horizon;
  static constexpr int targets = Targets;

  // The core's default configuration with these sizes; change any field and configure() it.
  static Settings sized_config() {
    Settings c;
    c.channels = Channels;
    c.context = Context;
    c.delays = Delays;
    if (Targets < Channels) {
      c.target_count = Targets;
      for (int t = 0; t < Targets; ++t) c.targets[static_cast<std::size_t>(t)] = t;
    }
    return c;
  }

  // Configured with sized_config(), which fits the capacities by construction.
  Sized() { (void)Core::configure(sized_config()); }
};

}  // namespace detail

// The paper's DMDd (anticipator.hpp), sized.
template <typename Scalar, int Channels, int Context, int Delays, int Horizon,
          int Targets = Channels, typename Accum = double>
using SizedAnticipator = detail::Sized<
    Anticipator<Scalar, Channels, Context, paper_columns(Context, Delays), Horizon, Targets, Accum>,
    Channels, Context, Delays, Horizon, Targets>;

// The robust DMDd (robust_anticipator.hpp), sized.
template <typename Scalar, int Channels, int Context, int Delays, int Horizon,
          int Targets = Channels, typename Accum = double>
using SizedRobustAnticipator =
    detail::Sized<RobustAnticipator<Scalar, Channels, Context, robust_columns(Context, Delays),
                                    Horizon, Targets, Accum>,
                  Channels, Context, Delays, Horizon, Targets>;

// The adaptive DMDd (adaptive_anticipator.hpp, the default of replay and anticipate), sized:
// the robust core's capacities.
template <typename Scalar, int Channels, int Context, int Delays, int Horizon,
          int Targets = Channels, typename Accum = double>
using SizedAdaptiveAnticipator =
    detail::Sized<AdaptiveAnticipator<Scalar, Channels, Context, robust_columns(Context, Delays),
                                      Horizon, Targets, Accum>,
                  Channels, Context, Delays, Horizon, Targets>;

}  // namespace takens
