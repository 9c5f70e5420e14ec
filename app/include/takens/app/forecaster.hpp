// SPDX-License-Identifier: Apache-2.0
// The host's streaming methods: their names, and make_forecaster(), which builds one behind the
// Forecaster interface (lib: takens/stream/forecaster.hpp) for the host tools that let the user
// choose (`takens replay --method`, `takens anticipate --method`, the Python module).
//
// Three methods: `adaptive` (the default: adaptive_anticipator.hpp: the robust model
// told when to hold), `robust` (robust_anticipator.hpp) and `paper` (the published
// DMDd: anticipator.hpp, unchanged). All are fixed-capacity cores; make_forecaster()
// builds one on the heap (a few MB for the host's capacities) and turns a configuration it
// cannot take into a sim::Failure that names the capacity. A virtual call per frame costs nothing
// next to the model's work; the firmware uses the cores directly.
#pragma once

#include "takens/batch/delay_embedding.hpp"
#include "takens/defaults.hpp"
#include "takens/sim/motion.hpp"
#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/stream/forecaster.hpp"
#include "takens/stream/gated_anticipator.hpp"
#include "takens/stream/robust_anticipator.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace takens::app {

// kPrior: a trained prior gated with the adaptive DMDd and holding (gated_anticipator.hpp);
// needs ForecasterSettings::prior.
enum class StreamMethod { kAdaptive, kRobust, kPaper, kPrior };
inline constexpr StreamMethod kDefaultStreamMethod = StreamMethod::kAdaptive;

// "adaptive" (alias "default"), "robust", "paper" (alias "dmdd"); throws sim::Failure otherwise.
inline StreamMethod parse_stream_method(const std::string& name) {
  if (name == "adaptive" || name == "default") return StreamMethod::kAdaptive;
  if (name == "robust") return StreamMethod::kRobust;
  if (name == "paper" || name == "dmdd") return StreamMethod::kPaper;
  if (name == "prior") return StreamMethod::kPrior;
  throw sim::Failure("unknown method '" + name + "' (expected adaptive, robust, paper or prior)");
}
// The label of a method in tables: "adaptive", "robust" or "dmdd" (the paper's name for its
// method).
inline const char* method_label(StreamMethod m) {
  switch (m) {
    case StreamMethod::kAdaptive:
      return "adaptive";
    case StreamMethod::kRobust:
      return "robust";
    case StreamMethod::kPrior:
      return "prior";
    case StreamMethod::kPaper:
      break;
  }
  return "dmdd";
}
// A longer name, for figure keys and live status lines.
inline const char* method_title(StreamMethod m) {
  switch (m) {
    case StreamMethod::kAdaptive:
      return "adaptive DMDd";
    case StreamMethod::kRobust:
      return "robust DMDd";
    case StreamMethod::kPrior:
      return "prior, gated";
    case StreamMethod::kPaper:
      break;
  }
  return "DMDd (paper)";
}

struct ForecasterSettings {
  StreamMethod method = kDefaultStreamMethod;
  int channels = 0;
  int context = defaults::kContext;
  int delays = defaults::kDelays;
  std::vector<int> targets;  // channel indices; empty: every channel
  int refit_period = 1;
  // The paper's method only (the robust one always clamps and guards; see its header).
  // Off by default: a host replays the paper's method as published (defaults.hpp says why).
  bool clamp_unstable = defaults::kPaperClampReproduction;
  double runaway_factor = 0.0;
  // The adaptive method only: clip each target to its range over the context (accelerations;
  // off for positions, which are not bounded so).
  bool range_clip = defaults::kRangeClip;
  // The prior method only: the prior (its arrays must outlive the forecaster) and the furthest
  // forecast that will be asked for (0: the prior's horizon, within the capacity).
  PriorView<double> prior;
  int gate_horizon = 0;
};

namespace detail {

template <typename Core>
std::unique_ptr<Forecaster> make_core(const ForecasterSettings& s, typename Core::Settings cfg,
                                      const char* columns_note) {
  cfg.channels = s.channels;
  cfg.context = s.context;
  cfg.delays = s.delays;
  cfg.refit_period = s.refit_period;
  if (s.targets.size() > static_cast<std::size_t>(Core::max_targets))
    throw sim::Failure("too many forecast channels (" + std::to_string(s.targets.size()) +
                       "; capacity " + std::to_string(Core::max_targets) + ")");
  cfg.target_count = s.targets.empty() ? -1 : static_cast<int>(s.targets.size());
  for (std::size_t i = 0; i < s.targets.size(); ++i) cfg.targets[i] = s.targets[i];
  auto f = std::make_unique<CoreForecaster<Core>>();
  if (const Status st = f->configure(cfg); st != Status::kOk)
    throw sim::Failure(
        std::string("the ") + method_label(s.method) + " anticipator cannot take context " +
        std::to_string(s.context) + ", delays " + std::to_string(s.delays) + ", " +
        std::to_string(s.channels) + " channels: " + to_string(st) +
        " (capacity: " + std::to_string(Core::max_channels) + " channels, context " +
        std::to_string(Core::max_context) + ", " + columns_note + " " +
        std::to_string(Core::max_columns) + ", horizon " + std::to_string(Core::max_horizon) + ")");
  return f;
}

}  // namespace detail

// The paper's core holds context - delays <= MaxColumns delay vectors; the robust one's largest
// model (and so the adaptive one's) needs round(3 (context - delays) / 2), so it gets
// MaxColumns * 3 / 2 + 1.
template <int MaxChannels, int MaxContext, int MaxColumns, int MaxHorizon>
struct RobustCapacity {
  static constexpr int columns = MaxColumns * 3 / 2 + 1;
  static constexpr int context = MaxContext > columns ? MaxContext : columns;
  // The core of method prior (its gate is read through GatedAnticipator::trust).
  using Gated = GatedAnticipator<double, MaxChannels, context, columns, MaxHorizon>;
};

template <int MaxChannels, int MaxContext, int MaxColumns, int MaxHorizon>
std::unique_ptr<Forecaster> make_forecaster(const ForecasterSettings& s) {
  if (s.method == StreamMethod::kPaper) {
    using Core = Anticipator<double, MaxChannels, MaxContext, MaxColumns, MaxHorizon>;
    typename Core::Settings cfg;
    cfg.clamp_unstable = s.clamp_unstable;
    cfg.runaway_factor = s.runaway_factor;
    return detail::make_core<Core>(s, cfg, "context - delays");
  }
  using Capacity = RobustCapacity<MaxChannels, MaxContext, MaxColumns, MaxHorizon>;
  constexpr int kRobustColumns = Capacity::columns;
  constexpr int kRobustContext = Capacity::context;
  if (s.method == StreamMethod::kPrior) {
    using Core = typename Capacity::Gated;
    typename Core::Settings cfg;
    cfg.range_clip = s.range_clip;
    cfg.prior = s.prior;
    cfg.gate_horizon = s.gate_horizon;
    if (!s.prior.valid()) throw sim::Failure("method prior needs a prior (--prior FILE)");
    if (s.prior.channels != s.channels)
      throw sim::Failure("the prior has " + std::to_string(s.prior.channels) +
                         " channels, the stream " + std::to_string(s.channels));
    if (s.gate_horizon > s.prior.horizon)
      throw sim::Failure("a forecast " + std::to_string(s.gate_horizon) +
                         " frames ahead is beyond the prior's " + std::to_string(s.prior.horizon));
    return detail::make_core<Core>(s, cfg, "3 (context - delays) / 2");
  }
  if (s.method == StreamMethod::kAdaptive) {
    using Core =
        AdaptiveAnticipator<double, MaxChannels, kRobustContext, kRobustColumns, MaxHorizon>;
    typename Core::Settings cfg;
    cfg.range_clip = s.range_clip;
    return detail::make_core<Core>(s, cfg, "3 (context - delays) / 2");
  }
  using Core = RobustAnticipator<double, MaxChannels, kRobustContext, kRobustColumns, MaxHorizon>;
  return detail::make_core<Core>(s, typename Core::Settings{}, "3 (context - delays) / 2");
}

// The host's capacities, defined here once for every host tool (replay, anticipate, the Python
// module): 32 sensors (96 channels: as many as the frame assembler and `record` take), windows up
// to 1000 frames (10 s at 100 Hz) with up to 160 delay vectors (the robust core's largest model:
// 241), forecasts up to 500 frames ahead. The cores' loops run over the runtime sizes; the
// memory is allocated once per forecaster (docs/results.md, Speed, has the figures).
inline constexpr int kHostMaxChannels = 96;
inline constexpr int kHostMaxContext = 1000;
inline constexpr int kHostMaxColumns = 160;  // context - delays
inline constexpr int kHostMaxHorizon = 500;

// What is wrong with a window of `context` frames embedded with `delays` delays, naming both;
// empty when the window gives the 3 delay vectors a fit needs. The batch evaluation's rule.
inline std::string window_problem(int context, int delays) {
  if (delays < 0) return "delays: " + std::to_string(delays) + " is negative";
  if (delay_columns(context, delays) < 3)
    return std::to_string(delays) + " delays do not fit a context of " + std::to_string(context) +
           " frames (at most " + std::to_string(context - 3) + ")";
  return {};
}

// The same for the host's streaming methods (replay, anticipate, the Python module), which also
// hold at most kHostMaxColumns delay vectors (context - delays): the capacity said in the
// options' terms.
inline std::string stream_window_problem(int context, int delays) {
  if (std::string p = window_problem(context, delays); !p.empty()) return p;
  if (const int columns = delay_columns(context, delays); columns > kHostMaxColumns)
    return "a context of " + std::to_string(context) + " frames with " + std::to_string(delays) +
           " delays gives " + std::to_string(columns) +
           " delay vectors (context - delays); the streaming methods take at most " +
           std::to_string(kHostMaxColumns) + ": use --delays " +
           std::to_string(context - kHostMaxColumns) + " or more, or a shorter --context";
  return {};
}

inline std::unique_ptr<Forecaster> make_host_forecaster(const ForecasterSettings& s) {
  return make_forecaster<kHostMaxChannels, kHostMaxContext, kHostMaxColumns, kHostMaxHorizon>(s);
}

// The gated core inside a host forecaster of method prior, to read its gate; nullptr for any
// other method.
using HostGatedCore =
    RobustCapacity<kHostMaxChannels, kHostMaxContext, kHostMaxColumns, kHostMaxHorizon>::Gated;
inline const HostGatedCore* host_gate(const Forecaster& f) {
  const auto* core = dynamic_cast<const CoreForecaster<HostGatedCore>*>(&f);
  return core != nullptr ? &core->core() : nullptr;
}

}  // namespace takens::app
