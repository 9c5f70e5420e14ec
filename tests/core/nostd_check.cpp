// SPDX-License-Identifier: Apache-2.0
// The streaming core as the firmware builds it: -fno-exceptions -fno-rtti (set in
// tests/CMakeLists.txt), no iostream, no heap in the loop. Compiling this file is most of the
// check; running it (CTest core.nostd_check) forecasts a two-tone signal and exits non-zero
// when the forecast is wrong, so a broken core cannot pass by merely compiling.
#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/stream/forecaster.hpp"

#if defined(__cpp_exceptions) || defined(__EXCEPTIONS)
#error "nostd_check must be compiled with -fno-exceptions"
#endif
#if defined(__GXX_RTTI) || defined(__cpp_rtti)
#error "nostd_check must be compiled with -fno-rtti"
#endif
// libstdc++ include guards: the core must not drag in the stream library.
#if defined(_GLIBCXX_IOSTREAM) || defined(_GLIBCXX_OSTREAM) || defined(_GLIBCXX_ISTREAM)
#error "the core includes the stream library"
#endif

#include <cmath>

namespace {
// M5F1-sized, float, as on the Cortex-M4F: 15 channels, the first site (3 channels) forecast.
using Core = takens::Anticipator<float, 15, 100, 20, 20, 3>;
Core core;  // static storage: nothing on the heap, nothing large on the stack
// The default method's core, M5F5 float.
using Adaptive = takens::AdaptiveAnticipator<float, 15, 100, 30, 20>;
Adaptive adaptive;
// The Forecaster interface over a core held by value (double, as the host runs it).
takens::CoreForecaster<takens::Anticipator<double, 15, 100, 20, 20, 3>> via_interface;
}  // namespace

int main() {
  Core::Settings cfg;
  cfg.channels = 15;
  cfg.context = 100;
  cfg.delays = 80;
  cfg.target_count = 3;
  cfg.targets = {0, 1, 2};
  if (core.configure(cfg) != takens::Status::kOk) return 1;
  auto value = [](int ch, int k) {
    return static_cast<float>(std::sin(0.11 * k + 0.3 * ch) + 0.5 * std::cos(0.037 * k * (1 + ch % 3)));
  };
  float frame[15];
  for (int k = 0; k < 300; ++k) {
    for (int ch = 0; ch < 15; ++ch) frame[ch] = value(ch, k);
    const takens::Status st = core.push(frame);
    if (st != (k + 1 < 100 ? takens::Status::kNotReady : takens::Status::kOk)) return 4;
  }
  float out[3 * 20];
  if (core.forecast(20, out) != takens::Status::kOk) return 2;
  float worst = 0;
  for (int j = 0; j < 20; ++j)
    for (int t = 0; t < 3; ++t) worst = std::fmax(worst, std::fabs(out[j * 3 + t] - value(t, 300 + j)));
  if (!(worst < 1e-3f)) return 3;
  frame[4] = NAN;
  if (core.push(frame) != takens::Status::kNonFiniteInput || core.stats().rejected_frames != 1) return 4;
  // The adaptive core on the same motion: a smooth two-tone keeps most of the model (phi near
  // 1), forecasts are finite and inside the context's range.
  Adaptive::Settings acfg;
  acfg.channels = 15;
  acfg.context = 100;
  acfg.delays = 80;
  if (adaptive.configure(acfg) != takens::Status::kOk) return 5;
  for (int k = 0; k < 300; ++k) {
    for (int ch = 0; ch < 15; ++ch) frame[ch] = value(ch, k);
    (void)adaptive.push(frame);
  }
  float aout[15 * 20];
  if (adaptive.forecast(20, aout) != takens::Status::kOk) return 6;
  if (!(adaptive.stillness_weight() > 0.5)) return 7;
  for (float v : aout)
    if (!std::isfinite(v) || std::fabs(v) > 1.5f) return 8;
  // Through the interface: the same forecast in double.
  takens::Forecaster& f = via_interface;
  takens::Anticipator<double, 15, 100, 20, 20, 3>::Settings dcfg;
  dcfg.channels = 15;
  dcfg.context = 100;
  dcfg.delays = 80;
  dcfg.target_count = 3;
  dcfg.targets = {0, 1, 2};
  if (via_interface.configure(dcfg) != takens::Status::kOk || f.max_horizon() != 20) return 9;
  double dframe[15];
  for (int k = 0; k < 300; ++k) {
    for (int ch = 0; ch < 15; ++ch) dframe[ch] = value(ch, k);
    (void)f.push(dframe);
  }
  double dout[3 * 20];
  if (f.forecast(20, dout) != takens::Status::kOk || f.refits() == 0) return 10;
  for (int j = 0; j < 20; ++j)
    for (int t = 0; t < 3; ++t)
      if (!(std::fabs(dout[j * 3 + t] - value(t, 300 + j)) < 1e-3)) return 11;
  f.reset();
  if (f.refits() != 0) return 12;
  return 0;
}
