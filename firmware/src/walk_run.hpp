// SPDX-License-Identifier: Apache-2.0
// The firmware's workload, shared by the Cortex-M4F program (main.cpp) and the host reference
// (reference.cpp) so that both run the same anticipators on the same frames: M5F5 (five sites,
// 15 channels, all forecast), float frames, context 100, 80 delays, horizon 20, the library's
// default Settings otherwise. Three methods:
//  - adaptive: AdaptiveAnticipator (adaptive_anticipator.hpp), the method `takens replay` and
//    `takens anticipate` run by default, with Accum = float (the M4F's FPU; the robust family's
//    Gram of differences with a ridge is well conditioned: docs/firmware.md) unless
//    -DTAKENS_FW_ADAPTIVE_ACCUM_DOUBLE;
//  - paper: the paper's core Anticipator (anticipator.hpp), Accum = double (its uncentred Gram
//    needs it), software-emulated on the M4F;
//  - prior: GatedAnticipator (gated_anticipator.hpp), the default method wherever a prior is
//    given: the adaptive core above, the compiled-in prior (walk_prior_table.hpp, generated from
//    data/cmu_m5.prior: trained on other CMU takes, never this walk) and holding, mixed by their
//    errors on this stream; the gate's Accum is the adaptive core's.
// The stream is run once per entry of kRuns (method, refit period), reconfiguring one object
// of that method (they share one storage: only one is alive at a time).
//
// The output protocol (text lines through semihosting; the reference parses them):
//   takens-fw 3 frames=N channels=15 context=100 delays=80 horizon=20 adaptive_accum=float|double
//   calib ticks=T insns=I            SysTick ticks of a loop of I instructions
//   run method=M refit=R core_bytes=B   then, for that run (M: 0 paper, 1 adaptive, 2 prior):
//   f K PUSH FORECAST v0 .. v299     frame K's forecast, the float bit patterns in hex
//   stats v0 v1 ..                   the core's counters (stats_values())
//   perf frames=F ticks=T max_ticks=M push_ticks=P   push + refit + forecast of the F frames
//                                    that forecast (P: push + refit alone)
//   mem ram_bytes=.. flash_bytes=.. storage_bytes=.. stack_used=.. stack_size=..   after all runs
//   end
#pragma once

#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/stream/gated_anticipator.hpp"

#include <cstddef>
#include <cstdint>

#include "walk_m5_table.hpp"     // generated from data/cmu_02_01_walk_m5.csv: kWalkFrames, kWalk
#include "walk_prior_table.hpp"  // generated from data/cmu_m5.prior: kPrior*

#ifdef TAKENS_FW_ADAPTIVE_ACCUM_DOUBLE
#define TAKENS_FW_ADAPTIVE_ACCUM double
#define TAKENS_FW_ADAPTIVE_ACCUM_NAME "double"
#else
#define TAKENS_FW_ADAPTIVE_ACCUM float
#define TAKENS_FW_ADAPTIVE_ACCUM_NAME "float"
#endif

namespace takens::fw {

inline constexpr int kChannels = 15;  // M5: RightHand, LeftHand, RightFoot, LeftFoot, Root
inline constexpr int kContext = 100;
inline constexpr int kDelays = 80;
inline constexpr int kHorizon = 20;
inline constexpr int kColumns = kContext - kDelays;            // the paper's c
inline constexpr int kRobustColumns = (3 * kColumns + 1) / 2;  // the largest robust model's
static_assert(kWalkChannels == kChannels, "the table must hold the five M5 sites");

using PaperCore = Anticipator<float, kChannels, kContext, kColumns, kHorizon, kChannels, double>;
using AdaptiveCore = AdaptiveAnticipator<float, kChannels, kContext, kRobustColumns, kHorizon,
                                         kChannels, TAKENS_FW_ADAPTIVE_ACCUM>;
using GatedCore = GatedAnticipator<float, kChannels, kContext, kRobustColumns, kHorizon, kChannels,
                                   TAKENS_FW_ADAPTIVE_ACCUM>;
inline constexpr int kOutputs = kChannels * kHorizon;
static_assert(kPriorChannels == kChannels, "the prior must be trained for the five M5 sites");
static_assert(kPriorHorizon >= kHorizon, "the prior must forecast the firmware's horizon");
static_assert(kPriorWindow <= kContext, "the prior's window must fit in the context");

enum class Method : int { kPaper = 0, kAdaptive = 1, kPrior = 2 };
inline const char* method_name(Method m) {
  return m == Method::kPaper ? "paper" : m == Method::kAdaptive ? "adaptive" : "prior";
}
inline const char* accum_name(Method m) {
  return m == Method::kPaper ? "double" : TAKENS_FW_ADAPTIVE_ACCUM_NAME;
}
// The default method: the adaptive one without a prior, the gated one with a prior.
inline bool is_default(Method m) {
  return m != Method::kPaper;
}

// The firmware's bars, per frame that forecasts (half and all of a 10 ms frame at 64 MHz).
inline constexpr double kInstructionBar = 320000;     // average
inline constexpr double kMaxInstructionBar = 640000;  // any single frame

struct RunSpec {
  Method method;
  int refit_period;
  bool average_bar;  // the run must average under kInstructionBar
  bool max_bar;      // and no frame of it may exceed kMaxInstructionBar
};
// The default method refitting every frame (both bars); the paper's core every frame (no bar:
// 645k, double emulated) and every 4th frame (the smallest period under the average bar).
// The gated default with the prior, every frame (both bars).
inline constexpr RunSpec kRuns[] = {
    {Method::kAdaptive, 1, true, true},
    {Method::kPaper, 1, false, false},
    {Method::kPaper, 4, true, false},
    {Method::kPrior, 1, true, true},
};
inline constexpr int kRunCount = sizeof(kRuns) / sizeof(kRuns[0]);

template <typename Core>
typename Core::Settings walk_config(int refit_period) {
  typename Core::Settings c;
  c.channels = kChannels;
  c.context = kContext;
  c.delays = kDelays;
  c.refit_period = refit_period;
  if constexpr (requires { c.prior; }) {
    c.prior = PriorView<float>{kPriorChannels, kPriorWindow,      kPriorHorizon,
                               false,          kPriorFeatureMean, kPriorTargetMean,
                               kPriorWeights,  kPriorRank,        kPriorBasis};
    c.gate_horizon = kHorizon;
  }
  return c;
}

// The counters printed on the `stats` line, in a fixed order (compared with the host's).
inline constexpr int kMaxStats = 14;
inline int stats_values(const PaperCore::Stats& s, std::uint64_t* v) {
  const std::uint64_t a[] = {
      s.refits,        s.truncated_refits,  s.clamped_refits,    s.root_sweeps,
      s.root_failures, s.guarded_forecasts, s.fallback_forecasts};
  for (std::size_t i = 0; i < sizeof(a) / sizeof(a[0]); ++i) v[i] = a[i];
  return static_cast<int>(sizeof(a) / sizeof(a[0]));
}
inline int stats_values(const AdaptiveCore::Stats& s, std::uint64_t* v) {
  const std::uint64_t a[] = {
      s.refits,          s.still_models,     s.failed_models,     s.clamped_models,
      s.root_failures,   s.root_sweeps,      s.guarded_forecasts, s.fallback_forecasts,
      s.still_forecasts, s.shrunk_forecasts, s.clipped_values};
  for (std::size_t i = 0; i < sizeof(a) / sizeof(a[0]); ++i) v[i] = a[i];
  return static_cast<int>(sizeof(a) / sizeof(a[0]));
}
inline int stats_values(const GatedCore::Stats& s, std::uint64_t* v) {
  const int n = stats_values(static_cast<const AdaptiveCore::Stats&>(s), v);
  const std::uint64_t a[] = {s.gate_scored, s.gate_held, s.prior_unusable};
  for (std::size_t i = 0; i < sizeof(a) / sizeof(a[0]); ++i)
    v[static_cast<std::size_t>(n) + i] = a[i];
  return n + static_cast<int>(sizeof(a) / sizeof(a[0]));
}

}  // namespace takens::fw
