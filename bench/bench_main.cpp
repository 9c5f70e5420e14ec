// SPDX-License-Identifier: Apache-2.0
// takens_bench: speed of the core, each fast path beside the plain reference it replaces.
//
//   batch_fit_forecast/<solver>/<scalar>: one window's DMDd fit and a 20-frame forecast, M17,
//     context 100, 80 delays, on a real Human3.6M window when ../shared/data is present
//     (synthetic multi-sine motion otherwise; the label says which). <solver>: svd (fit_dmd, the
//     plain reference), snapshots (fit_dmd_snapshots), operator (DmdOperator, what eval runs).
#include "paths.hpp"

#include <benchmark/benchmark.h>

#include "takens/batch/dmd.hpp"
#include "takens/batch/dmd_operator.hpp"
#include "takens/batch/dmd_snapshots.hpp"
#include "takens/sim/h36m.hpp"

#include <cmath>
#include <filesystem>

namespace {

constexpr int kContext = 100;
constexpr int kDelays = 80;
constexpr int kHorizon = 20;

struct BenchWindow {
  Eigen::MatrixXd frames;  // 51 x kContext
  const char* label;
};

const BenchWindow& window_m17() {
  static const BenchWindow w = [] {
    const std::filesystem::path file =
        std::filesystem::path(takens::bench::kSharedData) / "h36m/S5/Walking.h5";
    if (std::filesystem::exists(file)) {
      const auto m = takens::sim::read_h36m(file);
      return BenchWindow{m.positions.middleCols(150, kContext), "h36m S5 Walking"};
    }
    Eigen::MatrixXd f(51, kContext);
    for (int c = 0; c < 51; ++c)
      for (int k = 0; k < kContext; ++k)
        f(c, k) = 1000.0 * std::sin(0.01 * c) + 100.0 * std::sin(0.13 * k + c) +
                  30.0 * std::cos(0.31 * k + 0.5 * c);
    return BenchWindow{f, "synthetic"};
  }();
  return w;
}

// The operator form (dmd_operator.hpp) as eval runs it: one object, its buffers kept.
template <typename Scalar>
void batch_fit_forecast_operator(benchmark::State& state) {
  const BenchWindow& w = window_m17();
  const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> frames = w.frames.cast<Scalar>();
  takens::DmdSettings<Scalar> options;
  takens::DmdOperator<Scalar> op;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> f;
  for (auto _ : state) {
    takens::Status st = op.fit(frames, kDelays, options);
    if (st == takens::Status::kOk) st = op.forecast(kHorizon, f);
    if (st != takens::Status::kOk) state.SkipWithError(takens::to_string(st));
    benchmark::DoNotOptimize(f.data());
  }
  state.SetLabel(w.label);
  state.counters["rank"] = op.rank();
}

template <typename Scalar, bool Snapshots>
void batch_fit_forecast(benchmark::State& state) {
  const BenchWindow& w = window_m17();
  const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> frames = w.frames.cast<Scalar>();
  takens::DmdSettings<Scalar> options;
  takens::DmdModel<Scalar> model;
  for (auto _ : state) {
    const takens::Status st = Snapshots ? takens::fit_dmd_snapshots(frames, kDelays, options, model)
                                        : takens::fit_dmd(frames, kDelays, options, model);
    if (st != takens::Status::kOk) state.SkipWithError(takens::to_string(st));
    auto f = takens::forecast(model, kHorizon);
    benchmark::DoNotOptimize(f.data());
  }
  state.SetLabel(w.label);
  state.counters["rank"] = model.rank;
}

BENCHMARK(batch_fit_forecast<double, false>)
    ->Name("batch_fit_forecast/svd/double")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(batch_fit_forecast<float, false>)
    ->Name("batch_fit_forecast/svd/float")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(batch_fit_forecast<double, true>)
    ->Name("batch_fit_forecast/snapshots/double")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(batch_fit_forecast<float, true>)
    ->Name("batch_fit_forecast/snapshots/float")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(batch_fit_forecast_operator<double>)
    ->Name("batch_fit_forecast/operator/double")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(batch_fit_forecast_operator<float>)
    ->Name("batch_fit_forecast/operator/float")
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
