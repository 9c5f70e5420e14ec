// SPDX-License-Identifier: Apache-2.0
// takens_bench, replay: the parts of `takens replay` timed alone, for bench/replay_speed.sh.
//
//   replay_model/<method>: push one frame and forecast 20 frames ahead, every frame, through the
//     Forecaster replay builds (host capacities, app/forecaster.hpp), context 100, 80 delays, on
//     the frames of the log in $TAKENS_BENCH_LOG (the bundled walk simulated, M5, without it): the
//     model's share of a replay, per frame.
//   replay_model_sized/adaptive: the same with the core sized for M5 (15 channels, these
//     settings) instead of the host's capacities: what the capacities cost.
//   log_parse: LogReader over the whole of that log, bytes per second (the parse rate).
#include "paths.hpp"

#include <benchmark/benchmark.h>

#include "takens/app/replay.hpp"
#include "takens/sim/accelerometer.hpp"
#include "takens/sim/bvh.hpp"
#include "takens/sim/log.hpp"

#include <cstdlib>
#include <filesystem>

namespace {

constexpr int kContext = 100;
constexpr int kDelays = 80;
constexpr int kHorizon = 20;

// The log benchmarked: $TAKENS_BENCH_LOG, or the bundled walk simulated into a temporary file.
const std::string& bench_log() {
  static const std::string path = [] {
    if (const char* p = std::getenv("TAKENS_BENCH_LOG"); p && *p) return std::string(p);
    const auto bvh =
        std::filesystem::path(takens::bench::kSourceDir) / "data/samples/cmu_02_01_walk.bvh";
    takens::sim::SimulateSettings so;
    so.rate_hz = 100;
    so.lowpass_hz = 10;
    const auto log = takens::sim::simulate(takens::sim::read_bvh(bvh.string(), {}),
                                           takens::sim::site_names(takens::sim::SiteSet::kM5),
                                           takens::sim::SensorModel{}, so);
    const std::string out = (std::filesystem::temp_directory_path() / "takens_bench_walk.csv");
    takens::sim::write_log(out, log);
    return out;
  }();
  return path;
}

const takens::sim::AccelerometerLog& bench_frames() {
  static const auto log = takens::sim::read_log(bench_log());
  return log;
}

template <int MaxChannels, int MaxContext, int MaxColumns, int MaxHorizon>
void run_model(benchmark::State& state, takens::app::StreamMethod method) {
  const auto& log = bench_frames();
  if (log.accel.rows() > MaxChannels) {
    state.SkipWithError("the log has more channels than this core's capacity");
    return;
  }
  takens::app::ForecasterSettings fs;
  fs.method = method;
  fs.channels = static_cast<int>(log.accel.rows());
  fs.context = kContext;
  fs.delays = kDelays;
  auto f = takens::app::make_forecaster<MaxChannels, MaxContext, MaxColumns, MaxHorizon>(fs);
  Eigen::MatrixXd out(fs.channels, kHorizon);
  Eigen::Index k = 0;
  for (; k < kContext; ++k) (void)f->push(log.accel.col(k).data());
  for (auto _ : state) {
    (void)f->push(log.accel.col(k).data());
    benchmark::DoNotOptimize(f->forecast(kHorizon, out.data()));
    benchmark::DoNotOptimize(out.data());
    if (++k == log.accel.cols()) k = 0;  // (a refit over the seam: as the repeated log has)
  }
  state.SetLabel(std::to_string(fs.channels) + " channels");
}

void replay_model(benchmark::State& state, takens::app::StreamMethod method) {
  run_model<takens::app::kHostMaxChannels, takens::app::kHostMaxContext,
            takens::app::kHostMaxColumns, takens::app::kHostMaxHorizon>(state, method);
}
// The same core sized for M5 at these settings: what the host's capacities cost.
void replay_model_sized(benchmark::State& state, takens::app::StreamMethod method) {
  run_model<15, kContext, kContext - kDelays, kHorizon>(state, method);
}
BENCHMARK_CAPTURE(replay_model, adaptive, takens::app::StreamMethod::kAdaptive)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(replay_model, robust, takens::app::StreamMethod::kRobust)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(replay_model, paper, takens::app::StreamMethod::kPaper)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(replay_model_sized, adaptive, takens::app::StreamMethod::kAdaptive)
    ->Unit(benchmark::kMicrosecond);

void log_parse(benchmark::State& state) {
  const auto bytes = static_cast<std::int64_t>(std::filesystem::file_size(bench_log()));
  std::int64_t rows = 0;
  for (auto _ : state) {
    takens::sim::LogReader reader(bench_log());
    takens::sim::LogRow row;
    while (reader.next(row)) benchmark::DoNotOptimize(row.accel.data());
    rows = reader.rows();
  }
  state.SetBytesProcessed(state.iterations() * bytes);
  state.counters["rows"] = static_cast<double>(rows);
}
BENCHMARK(log_parse)->Unit(benchmark::kMillisecond);

}  // namespace
