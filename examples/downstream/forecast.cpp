// Forecasts 0.2 s of a simulated wrist accelerometer with the streaming core and prints the
// largest error of the forecast, in m/s^2.
#include <takens/anticipator.hpp>

#include <cmath>
#include <cstdio>
#include <memory>

namespace {
// Three axes of a 1.1 Hz arm swing with a slower sway, 100 Hz.
void accel_mps2(int frame, float out[3]) {
  const double t = frame / 100.0, w = 2 * 3.141592653589793 * 1.1;
  out[0] = static_cast<float>(3.0 * std::sin(w * t) + 0.5 * std::sin(0.3 * w * t));
  out[1] = static_cast<float>(2.0 * std::cos(w * t));
  out[2] = static_cast<float>(9.81 + 0.8 * std::sin(2 * w * t + 0.4));
}
}  // namespace

int main() {
  // 3 channels, 1 s of context, 80 delays, up to 20 frames ahead.
  using Core = takens::Anticipator<float, 3, 100, 20, 20>;
  auto core = std::make_unique<Core>();  // large state: keep it off the stack
  Core::Config cfg;
  cfg.channels = 3;
  cfg.context = 100;
  cfg.delays = 80;
  if (core->configure(cfg) != takens::Status::ok) return 1;
  float frame[3];
  for (int i = 0; i < 150; ++i) {
    accel_mps2(i, frame);
    if (const takens::Status st = core->push(frame);
        st != takens::Status::ok && st != takens::Status::not_ready)
      return 1;
  }
  float out[3 * 20];
  if (core->forecast(20, out) != takens::Status::ok) return 1;
  double worst = 0;
  for (int j = 0; j < 20; ++j) {
    accel_mps2(150 + j, frame);
    for (int c = 0; c < 3; ++c) worst = std::fmax(worst, std::fabs(out[j * 3 + c] - frame[c]));
  }
  std::printf("%.6g\n", worst);
  return 0;
}
