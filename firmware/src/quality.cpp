// SPDX-License-Identifier: Apache-2.0
// fw_quality: how far the firmware's configuration of the default method is from the host's.
// Streams accelerometer logs (takens-accel-log CSV, up to 15 channels: M5, or the 3 gait
// sites) through three AdaptiveAnticipators of the firmware's capacities (walk_run.hpp),
// context 100, 80 delays, refit every frame, horizon 20:
//   device: Scalar = float,  Accum = float   (the firmware's AdaptiveCore)
//   float:  Scalar = float,  Accum = double  (isolates the accumulation)
//   host:   Scalar = double, Accum = double  (`takens replay`'s default core)
// and prints, per log and pooled, the largest relative difference of the device's forecast
// values from each (relative to max(|value|, 1 m/s^2), as fw_reference) and the RMS error of
// each at 0.2 s (step 20) against the frames that came.
//   fw_quality [--bar REL] LOG.csv...      exits 1 when a device/host difference exceeds REL
// Frames with a missing value (NaN) are pushed all the same: every core rejects them alike.
#include "takens/stream/adaptive_anticipator.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

constexpr int kMaxChannels = 15, kContext = 100, kDelays = 80, kHorizon = 20;
constexpr double kFloor = 1.0;  // m/s^2

template <typename Scalar, typename Accum>
using Core =
    takens::AdaptiveAnticipator<Scalar, kMaxChannels, kContext, 30, kHorizon, kMaxChannels, Accum>;

struct Log {
  int channels = 0;
  std::vector<double> values;  // row-major, frames x channels
  int frames() const { return channels > 0 ? static_cast<int>(values.size()) / channels : 0; }
};

bool read_log(const char* path, Log& log) {
  std::FILE* in = std::fopen(path, "r");
  if (in == nullptr) return false;
  std::vector<char> buf(1 << 16);
  bool header = false;
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), in) != nullptr) {
    const char* s = buf.data();
    if (s[0] == '#' || s[0] == '\n') continue;
    if (!header) {  // t_s,<site>_ax,...
      header = true;
      for (const char* c = s; *c != '\0'; ++c) log.channels += *c == ',' ? 1 : 0;
      if (log.channels < 1 || log.channels > kMaxChannels) break;
      continue;
    }
    const char* c = std::strchr(s, ',');
    for (int i = 0; i < log.channels; ++i) {
      if (c == nullptr) {
        log.values.push_back(NAN);
        continue;
      }
      ++c;
      char* e = nullptr;
      const double v = std::strtod(c, &e);
      log.values.push_back(e == c ? NAN : v);  // an empty field: a dropped sample
      c = std::strchr(c, ',');
    }
  }
  std::fclose(in);
  return header && log.channels >= 1 && log.channels <= kMaxChannels;
}

struct Figures {
  double rel_host = 0, rel_float = 0;  // largest device difference from host / float-double
  double se_device = 0, se_float = 0, se_host = 0;
  long scored = 0, forecasts = 0;
  long over_host = 0;  // forecasts with a value more than 1 % from the host's
  void add(const Figures& o) {
    over_host += o.over_host;
    rel_host = std::fmax(rel_host, o.rel_host);
    rel_float = std::fmax(rel_float, o.rel_float);
    se_device += o.se_device;
    se_float += o.se_float;
    se_host += o.se_host;
    scored += o.scored;
    forecasts += o.forecasts;
  }
  void print(const char* name) const {
    const double n = static_cast<double>(scored > 0 ? scored : 1);
    std::printf(
        "%s: forecasts=%ld over_1pct=%ld device_vs_host_max_rel=%.3g "
        "device_vs_float_double_max_rel=%.3g "
        "rmse_0.2s device=%.4f float_double=%.4f host=%.4f m/s^2\n",
        name, forecasts, over_host, rel_host, rel_float, std::sqrt(se_device / n),
        std::sqrt(se_float / n), std::sqrt(se_host / n));
  }
};

template <typename C>
typename C::Settings config(int channels) {
  typename C::Settings c;
  c.channels = channels;
  c.context = kContext;
  c.delays = kDelays;
  c.refit_period = 1;
  return c;
}

double rel(double a, double b) {
  const double d = std::fabs(a - b);
  return std::isfinite(d) ? d / std::fmax(std::fabs(b), kFloor) : INFINITY;
}

bool run(const Log& log, Figures& f) {
  static Core<float, float> device;
  static Core<float, double> fl;
  static Core<double, double> host;
  const int m = log.channels;
  if (device.configure(config<Core<float, float>>(m)) != takens::Status::kOk ||
      fl.configure(config<Core<float, double>>(m)) != takens::Status::kOk ||
      host.configure(config<Core<double, double>>(m)) != takens::Status::kOk)
    return false;
  std::vector<float> xf(static_cast<std::size_t>(m)), od(kHorizon * m), of(kHorizon * m);
  std::vector<double> oh(static_cast<std::size_t>(kHorizon * m));
  const int frames = log.frames();
  for (int k = 0; k < frames; ++k) {
    const double* x = &log.values[static_cast<std::size_t>(k * m)];
    for (int i = 0; i < m; ++i) xf[static_cast<std::size_t>(i)] = static_cast<float>(x[i]);
    const takens::Status sd = device.push(xf.data());
    if (sd != fl.push(xf.data()) || sd != host.push(x)) return false;  // host gets the doubles
    if (!device.ready()) continue;
    // A held forecast (kFallbackHold) is a forecast too: the values are what is compared here.
    (void)device.forecast(kHorizon, od.data());
    (void)fl.forecast(kHorizon, of.data());
    (void)host.forecast(kHorizon, oh.data());
    ++f.forecasts;
    double worst = 0;
    for (std::size_t i = 0; i < od.size(); ++i) {
      worst = std::fmax(worst, rel(od[i], oh[i]));
      f.rel_host = std::fmax(f.rel_host, rel(od[i], oh[i]));
      f.rel_float = std::fmax(f.rel_float, rel(od[i], of[i]));
    }
    f.over_host += worst > 0.01 ? 1 : 0;
    if (k + kHorizon >= frames) continue;
    const double* truth = &log.values[static_cast<std::size_t>((k + kHorizon) * m)];
    bool finite = true;
    for (int i = 0; i < m; ++i) finite = finite && std::isfinite(truth[i]);
    if (!finite) continue;
    for (int i = 0; i < m; ++i) {
      const std::size_t at = static_cast<std::size_t>((kHorizon - 1) * m + i);
      f.se_device += (od[at] - truth[i]) * (od[at] - truth[i]);
      f.se_float += (of[at] - truth[i]) * (of[at] - truth[i]);
      f.se_host += (oh[at] - truth[i]) * (oh[at] - truth[i]);
      ++f.scored;
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  double bar = INFINITY;
  int first = 1;
  if (argc > 2 && std::strcmp(argv[1], "--bar") == 0) {
    bar = std::strtod(argv[2], nullptr);
    first = 3;
  }
  if (first >= argc) {
    std::fprintf(stderr, "usage: fw_quality [--bar REL] LOG.csv...\n");
    return 2;
  }
  Figures all;
  for (int a = first; a < argc; ++a) {
    Log log;
    Figures f;
    if (!read_log(argv[a], log) || !run(log, f)) {
      std::fprintf(stderr, "fw_quality: cannot read or run %s\n", argv[a]);
      return 2;
    }
    f.print(argv[a]);
    all.add(f);
  }
  all.print("pooled");
  if (!(all.rel_host <= bar)) {
    std::printf("FAIL: device forecasts differ from the host's by %.3g relative (bar %.3g)\n",
                all.rel_host, bar);
    return 1;
  }
  return 0;
}
