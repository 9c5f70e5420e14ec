// SPDX-License-Identifier: Apache-2.0
// Forecasts 0.2 s of a wrist accelerometer's three axes with the default streaming core (the
// adaptive DMDd) and prints the largest error of the forecast, in m/s^2. The README's C++
// example is lines of this file.
#include <takens/sized.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <span>

namespace {
// A 1.1 Hz arm swing with a slower sway, sampled at 100 Hz (stands in for a sensor).
std::array<float, 3> accel_mps2(int frame) {
  const double t = frame / 100.0, w = 2 * 3.141592653589793 * 1.1;
  return {static_cast<float>(3.0 * std::sin(w * t) + 0.5 * std::sin(0.3 * w * t)),
          static_cast<float>(2.0 * std::cos(w * t)),
          static_cast<float>(9.81 + 0.8 * std::sin(2 * w * t + 0.4))};
}
}  // namespace

int main() {
  // 3 channels, 1 s of context (100 frames), 80 delays, forecasts up to 20 frames ahead; the
  // capacities follow from these. The state is ~100 KB here (MBs for host-sized cores): heap.
  using Core = takens::SizedAdaptiveAnticipator<float, 3, 100, 80, 20>;
  auto core = std::make_unique<Core>();
  for (int i = 0; i < 150; ++i) {
    const std::array<float, 3> frame = accel_mps2(i);
    const takens::Status st = core->push(std::span<const float>(frame));
    if (st != takens::Status::kOk && st != takens::Status::kNotReady) {
      std::fprintf(stderr, "push: %s\n", takens::to_string(st));
      return 1;
    }
  }
  std::array<float, 3 * 20> out{};  // out[j * 3 + c]: channel c, j + 1 frames ahead
  if (const takens::Status st = core->forecast(20, std::span<float>(out));
      st != takens::Status::kOk) {
    std::fprintf(stderr, "forecast: %s\n", takens::to_string(st));
    return 1;
  }
  double worst = 0;
  for (int j = 0; j < 20; ++j) {
    const std::array<float, 3> truth = accel_mps2(150 + j);
    for (int c = 0; c < 3; ++c) worst = std::fmax(worst, std::fabs(out[j * 3 + c] - truth[c]));
  }
  std::printf("%.6g\n", worst);
  return 0;
}
