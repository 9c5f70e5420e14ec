// SPDX-License-Identifier: Apache-2.0
// takens_bench, streaming: one frame of the fixed-memory anticipator against the naive refit.
//
//   stream_update/<config>/<scalar>: push one frame (which refits the model) and forecast(20),
//     Anticipator defaults (clamping on), context 100, 80 delays; frames stream through a
//     Human3.6M S5 Walking take (synthetic multi-sine motion without ../shared/data; the label
//     says which). Counter state_bytes = sizeof(anticipator).
//   robust_update/<config>/<scalar>: the same step of the robust DMDd (robust_anticipator.hpp,
//     the default of replay and anticipate: three models of 10, 20 and 30 delay vectors on
//     frame differences), on the same frames; its bound is 4x stream_update.
//   default_update/<config>/<scalar>: the same step of the default method, exactly what replay
//     and anticipate run by default: the adaptive DMDd (adaptive_anticipator.hpp: the robust
//     core plus the range clip and the stillness weight), on the same frames; its bound is
//     4x stream_update.
//   prior_update/<config>/<scalar>: the same step of method prior (gated_anticipator.hpp: the
//     adaptive core, a prior of 30 frames of context and 20 ahead with full weights, holding,
//     and the gate that scores all three every frame), on the same frames; its bound is 2x
//     default_update. prior_update_rank26/...: the same with the weights factored at rank 26,
//     as `takens train` factors a prior when a smaller rank serves every held-out group (26 on
//     the gait subjects). Counters prior_bytes = the prior's arrays (the caller's, not in
//     state_bytes) and prior_rank. The prior's weights are fixed numbers: its cost does not
//     depend on them.
//   naive_refit/<config>/<scalar>: the same step done plainly: the window's explicit delay
//     matrix ((d+1) m x (n-d)), Eigen's BDCSVD of X, exact DMD (S~ = U^T Y V S^-1, its
//     eigenpairs, the newest block of the modes, amplitudes on the newest column, clamped
//     eigenvalues) and the 20-frame forecast. Counter state_bytes = its working set (window +
//     delay matrix; heap).
//   <name>_synthetic/<config>/<scalar>: the same step on the synthetic frames whatever is
//     present (a user's clone has no ../shared): per channel an offset and two sines of the same
//     two frequencies, so every window has rank 5 and the paper core takes its truncated form.
// Every benchmark also reports worst_us: the frame of the take that costs most, each frame's
// cost being its fastest over the passes through the take (min-of-N, so a preemption on a
// loaded machine does not count as a frame's cost; with a single pass, its only time).
// Per-frame timing adds two steady_clock reads (~40 ns) to each frame's mean.
// Configs (docs/protocol.md sites): M1F1 = right hand (3 channels), M5F5 = hands, feet, root (15),
// M17F17 = all 17 joints (51); F = M: every channel forecast.
#include "paths.hpp"

#include <benchmark/benchmark.h>

#include "takens/batch/delay_embedding.hpp"
#include "takens/sim/h36m.hpp"
#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/stream/gated_anticipator.hpp"
#include "takens/stream/robust_anticipator.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <chrono>
#include <cmath>
#include <complex>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace {

constexpr int kContext = 100;
constexpr int kDelays = 80;
constexpr int kColumns = kContext - kDelays;
constexpr int kHorizon = 20;

struct Frames {
  Eigen::MatrixXd x;  // m x frames
  const char* label;
};

const Frames& frames_of(takens::sim::SiteSet set, bool synthetic = false) {
  static Frames cache[2][3];
  Frames& f = cache[synthetic ? 1 : 0][static_cast<int>(set)];
  if (f.x.size()) return f;
  const std::filesystem::path file =
      std::filesystem::path(takens::bench::kSharedData) / "h36m/S5/Walking.h5";
  if (!synthetic && std::filesystem::exists(file)) {
    f.x = takens::sim::select(takens::sim::read_h36m(file), takens::sim::site_names(set)).positions;
    f.label = "h36m S5 Walking";
  } else {
    const int m = 3 * static_cast<int>(takens::sim::site_names(set).size());
    f.x.resize(m, 2000);
    for (int c = 0; c < m; ++c)
      for (int k = 0; k < 2000; ++k)
        f.x(c, k) = 1000.0 * std::sin(0.01 * c) + 100.0 * std::sin(0.13 * k + c) +
                    30.0 * std::cos(0.31 * k + 0.5 * c);
    f.label = "synthetic";
  }
  return f;
}

// Each frame's fastest time over the passes through the take; worst_us = the slowest of those.
class FrameTimes {
 public:
  explicit FrameTimes(Eigen::Index frames) : best_(static_cast<std::size_t>(frames), kNone) {}
  void record(Eigen::Index k, std::chrono::steady_clock::duration t) {
    const double us = std::chrono::duration<double, std::micro>(t).count();
    double& b = best_[static_cast<std::size_t>(k)];
    b = b < us ? b : us;
    ++timed_;
  }
  // worst_us, and passes = frames timed / frames in the take (below 2, some frames' times are
  // single samples).
  void report(benchmark::State& state) const {
    double worst = 0;
    for (const double b : best_)
      if (b != kNone) worst = worst > b ? worst : b;
    state.counters["worst_us"] = worst;
    state.counters["passes"] = static_cast<double>(timed_) / static_cast<double>(best_.size());
  }

 private:
  static constexpr double kNone = std::numeric_limits<double>::infinity();
  std::vector<double> best_;
  std::uint64_t timed_ = 0;
};

// push + forecast(20) of `Core` over the take, looping; the core's counters alongside.
template <typename Core, typename Configure = void (*)(typename Core::Settings&)>
void run_core(
    benchmark::State& state, takens::sim::SiteSet set, bool synthetic,
    Configure configure = [](typename Core::Settings&) {}) {
  using Scalar = typename Core::scalar_type;
  constexpr int M = Core::max_channels;
  const Frames& fr = frames_of(set, synthetic);
  const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> x = fr.x.template cast<Scalar>();
  typename Core::Settings cfg;
  cfg.channels = M;
  cfg.context = kContext;
  cfg.delays = kDelays;
  configure(cfg);
  auto core = std::make_unique<Core>();
  if (core->configure(cfg) != takens::Status::kOk) state.SkipWithError("configure");
  Eigen::Index k = 0;
  for (; k < kContext; ++k)
    if (core->push(x.col(k).data()) == takens::Status::kNonFiniteInput) state.SkipWithError("NaN");
  std::array<Scalar, M * kHorizon> out{};
  FrameTimes times(x.cols());
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(core->push(x.col(k).data()));
    benchmark::DoNotOptimize(core->forecast(kHorizon, out.data()));
    benchmark::DoNotOptimize(out.data());
    times.record(k, std::chrono::steady_clock::now() - t0);
    if (++k == x.cols()) k = 0;
  }
  times.report(state);
  state.SetLabel(fr.label);
  state.counters["state_bytes"] = static_cast<double>(sizeof(Core));
  const auto& s = core->stats();
  if constexpr (requires { s.clamped_refits; })
    state.counters["clamped_frac"] = double(s.clamped_refits) / double(s.refits ? s.refits : 1);
  else
    state.counters["clamped_frac"] = double(s.clamped_models) / double(s.refits ? 3 * s.refits : 1);
}

template <typename Scalar, int M>
void stream_update(benchmark::State& state, takens::sim::SiteSet set, bool synthetic) {
  run_core<takens::Anticipator<Scalar, M, kContext, kColumns, kHorizon>>(state, set, synthetic);
}

// The robust core's largest model has 3 kColumns / 2 = 30 delay vectors.
template <typename Scalar, int M>
void robust_update(benchmark::State& state, takens::sim::SiteSet set, bool synthetic) {
  run_core<takens::RobustAnticipator<Scalar, M, kContext, kColumns * 3 / 2, kHorizon>>(state, set,
                                                                                       synthetic);
}

// The default: the robust core's capacities, plus its own rings.
template <typename Scalar, int M>
void default_update(benchmark::State& state, takens::sim::SiteSet set, bool synthetic) {
  run_core<takens::AdaptiveAnticipator<Scalar, M, kContext, kColumns * 3 / 2, kHorizon>>(state, set,
                                                                                         synthetic);
}

// Method prior: the gated core on the adaptive core's capacities, a prior of 30 frames, 20 ahead,
// of rank Rank (0: full weights, as `takens train` left the simulated M5 prior).
template <typename Scalar, int M, int Rank = 0>
void prior_update(benchmark::State& state, takens::sim::SiteSet set, bool synthetic) {
  constexpr int kPriorRank = Rank;
  constexpr int kWindow = 30;
  const int features = M * (kWindow - 1), targets = M * kHorizon;
  const int rank = std::min({kPriorRank, features, targets}), columns = rank > 0 ? rank : targets;
  std::vector<Scalar> mean(static_cast<std::size_t>(features), Scalar(0)),
      target_mean(static_cast<std::size_t>(targets), Scalar(0)),
      weights(static_cast<std::size_t>(features) * static_cast<std::size_t>(columns)),
      basis(static_cast<std::size_t>(rank) * static_cast<std::size_t>(targets));
  for (std::size_t i = 0; i < weights.size(); ++i)
    weights[i] = Scalar(1e-2) * static_cast<Scalar>(std::sin(0.37 * double(i)));
  for (std::size_t i = 0; i < basis.size(); ++i)
    basis[i] = Scalar(1e-1) * static_cast<Scalar>(std::cos(0.23 * double(i)));
  const takens::PriorView<Scalar> view{
      M,    kWindow,     kHorizon, false, mean.data(), target_mean.data(), weights.data(),
      rank, basis.data()};
  run_core<takens::GatedAnticipator<Scalar, M, kContext, kColumns * 3 / 2, kHorizon>>(
      state, set, synthetic, [&](auto& cfg) {
        cfg.prior = view;
        cfg.gate_horizon = kHorizon;
      });
  state.counters["prior_rank"] = rank;
  state.counters["prior_bytes"] =
      static_cast<double>((weights.size() + basis.size()) * sizeof(Scalar));
}

template <typename Scalar, int M>
void naive_refit(benchmark::State& state, takens::sim::SiteSet set, bool synthetic) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Complex = std::complex<Scalar>;
  using CMatrix = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic>;
  using CVector = Eigen::Matrix<Complex, Eigen::Dynamic, 1>;
  const Frames& fr = frames_of(set, synthetic);
  const Matrix x = fr.x.template cast<Scalar>();
  Eigen::Index k = kContext;
  Matrix window(M, kContext), H, out(M, kHorizon);
  FrameTimes times(x.cols());
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    // The window ending at frame k (wrapping around the take).
    for (int j = 0; j < kContext; ++j)
      window.col(j) = x.col((k - kContext + 1 + j + x.cols()) % x.cols());
    takens::delay_embed(window, kDelays, H);
    const auto X = H.leftCols(kColumns - 1);
    const auto Y = H.rightCols(kColumns - 1);
    Eigen::BDCSVD<Matrix> svd(X, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const auto& s = svd.singularValues();
    const Scalar tol = Scalar(H.rows()) * std::numeric_limits<Scalar>::epsilon() * s(0);
    int r = 0;
    while (r < s.size() && s(r) > tol) ++r;
    const Matrix U = svd.matrixU().leftCols(r);
    const Matrix YVS = Y * svd.matrixV().leftCols(r) * s.head(r).cwiseInverse().asDiagonal();
    Eigen::EigenSolver<Matrix> eig(U.transpose() * YVS, true);
    CVector lambda = eig.eigenvalues();
    const CMatrix W = eig.eigenvectors();
    // Modes Theta = Y V S^-1 W L^-1; amplitudes Theta^+ x_c from the reduced coordinates
    // (Theta = U S~ W L^-1 on range U): b = L W^-1 S~^-1 U^T x_c.
    const CMatrix thetaN =
        YVS.bottomRows(M).template cast<Complex>() * W * lambda.cwiseInverse().asDiagonal();
    const CVector coord = (U.transpose() * H.col(kColumns - 1)).template cast<Complex>();
    CVector b = W.partialPivLu().solve(
        (U.transpose() * YVS).template cast<Complex>().partialPivLu().solve(coord));
    b = lambda.asDiagonal() * b;
    for (int i = 0; i < r; ++i)
      if (std::abs(lambda(i)) > Scalar(1)) lambda(i) /= std::abs(lambda(i));
    CVector pw = b;
    for (int h = 0; h < kHorizon; ++h) {
      pw = lambda.asDiagonal() * pw;
      out.col(h) = (thetaN * pw).real();
    }
    benchmark::DoNotOptimize(out.data());
    times.record(k, std::chrono::steady_clock::now() - t0);
    if (++k == x.cols()) k = 0;
  }
  times.report(state);
  state.SetLabel(fr.label);
  state.counters["state_bytes"] =
      static_cast<double>(sizeof(Scalar) * static_cast<std::size_t>(window.size() + H.size()));
}

using takens::sim::SiteSet;
using Fn = void (*)(benchmark::State&, SiteSet, bool);
// <name>/<config>/<scalar> on the take, <name>_synthetic/... on the synthetic frames.
void add(const std::string& name, const char* config, const char* scalar, Fn fn, SiteSet set) {
  for (const bool synthetic : {false, true})
    benchmark::RegisterBenchmark(
        (name + (synthetic ? "_synthetic/" : "/") + config + "/" + scalar).c_str(), fn, set,
        synthetic)
        ->Unit(benchmark::kMicrosecond);
}
const bool registered = [] {
  add("stream_update", "M1F1", "float", stream_update<float, 3>, SiteSet::kM1);
  add("stream_update", "M1F1", "double", stream_update<double, 3>, SiteSet::kM1);
  add("stream_update", "M5F5", "float", stream_update<float, 15>, SiteSet::kM5);
  add("stream_update", "M5F5", "double", stream_update<double, 15>, SiteSet::kM5);
  add("stream_update", "M17F17", "float", stream_update<float, 51>, SiteSet::kM17);
  add("stream_update", "M17F17", "double", stream_update<double, 51>, SiteSet::kM17);
  add("robust_update", "M1F1", "float", robust_update<float, 3>, SiteSet::kM1);
  add("robust_update", "M1F1", "double", robust_update<double, 3>, SiteSet::kM1);
  add("robust_update", "M5F5", "float", robust_update<float, 15>, SiteSet::kM5);
  add("robust_update", "M5F5", "double", robust_update<double, 15>, SiteSet::kM5);
  add("robust_update", "M17F17", "float", robust_update<float, 51>, SiteSet::kM17);
  add("robust_update", "M17F17", "double", robust_update<double, 51>, SiteSet::kM17);
  add("default_update", "M1F1", "float", default_update<float, 3>, SiteSet::kM1);
  add("default_update", "M1F1", "double", default_update<double, 3>, SiteSet::kM1);
  add("default_update", "M5F5", "float", default_update<float, 15>, SiteSet::kM5);
  add("default_update", "M5F5", "double", default_update<double, 15>, SiteSet::kM5);
  add("default_update", "M17F17", "float", default_update<float, 51>, SiteSet::kM17);
  add("default_update", "M17F17", "double", default_update<double, 51>, SiteSet::kM17);
  add("prior_update", "M1F1", "float", prior_update<float, 3>, SiteSet::kM1);
  add("prior_update", "M5F5", "float", prior_update<float, 15>, SiteSet::kM5);
  add("prior_update", "M5F5", "double", prior_update<double, 15>, SiteSet::kM5);
  add("prior_update_rank26", "M5F5", "float", prior_update<float, 15, 26>, SiteSet::kM5);
  add("naive_refit", "M1F1", "float", naive_refit<float, 3>, SiteSet::kM1);
  add("naive_refit", "M1F1", "double", naive_refit<double, 3>, SiteSet::kM1);
  add("naive_refit", "M5F5", "float", naive_refit<float, 15>, SiteSet::kM5);
  add("naive_refit", "M5F5", "double", naive_refit<double, 15>, SiteSet::kM5);
  add("naive_refit", "M17F17", "float", naive_refit<float, 51>, SiteSet::kM17);
  add("naive_refit", "M17F17", "double", naive_refit<double, 51>, SiteSet::kM17);
  return true;
}();

}  // namespace
