// SPDX-License-Identifier: Apache-2.0
// The streaming anticipator: configuration checks, the fallback and rejection paths, exact
// forecasts of noise-free signals, degenerate and badly scaled windows, agreement with the
// batch DMDd, clamping and the runaway guard. Typed over float and double.
// The contract every streaming core keeps (not ready, NaN frames, reset, gaps, finite forecasts,
// capacities, the batch reference, no allocation) is tests/core/test_stream_contract.cpp.
#include "takens/stream/anticipator.hpp"
#include "takens/batch/dmd.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <vector>

namespace {

using takens::Status;

constexpr int kM = 6;        // channels
constexpr int kN = 64;       // context
constexpr int kD = 44;       // delays: c = 20 delay vectors, p = 19
constexpr int kP = kN - kD - 1;
constexpr int kH = 32;       // horizon capacity

template <typename T>
using Core = takens::Anticipator<T, kM, kN, kN - kD, kH>;

template <typename T>
struct Tol;
template <>
struct Tol<double> {
  static constexpr double exact = 1e-9;   // noise-free forecasts, relative
  static constexpr double batch = 1e-8;   // against the batch DMDd
};
template <>
struct Tol<float> {
  static constexpr double exact = 2e-3;  // float frames: 6e-8 rounding amplified by the model
  static constexpr double batch = 2e-2;
};

// A short AR order for the exact-mode tests: with 8 delay vectors (p = 7) a handful of modes
// fill X's columns while X stays well conditioned (19 modes in 20 columns of 64 frames give
// sigma ratios ~1e-6, whose squares the Gram cannot resolve: the truncated form takes over).
constexpr int kD7 = kN - 8;

template <typename T>
typename Core<T>::Settings config(int targets = -1, int delays = kD) {
  typename Core<T>::Settings c;
  c.channels = kM;
  c.context = kN;
  c.delays = delays;
  c.target_count = targets;
  return c;
}

using Signal = std::function<double(int ch, int k)>;

// Pushes frames 0..frames-1 of `f`; returns the anticipator.
template <typename T>
std::unique_ptr<Core<T>> stream(const Signal& f, int frames,
                                typename Core<T>::Settings cfg = config<T>()) {
  auto a = std::make_unique<Core<T>>();
  EXPECT_EQ(a->configure(cfg), Status::kOk);
  std::array<T, kM> x{};
  for (int k = 0; k < frames; ++k) {
    for (int ch = 0; ch < cfg.channels; ++ch)
      x[static_cast<std::size_t>(ch)] = static_cast<T>(f(ch, k));
    const Status st = a->push(x.data());
    EXPECT_EQ(st, k + 1 < cfg.context ? Status::kNotReady : Status::kOk) << "frame " << k;
  }
  return a;
}

// Max |forecast - truth| over all targets and steps, relative to max |truth|.
template <typename T>
double rel_error(Core<T>& a, const Signal& f, int frames, int h, Status expect = Status::kOk) {
  std::vector<T> out(static_cast<std::size_t>(kM * h));
  EXPECT_EQ(a.forecast(h, out.data()), expect);
  double err = 0, scale = 0;
  for (int j = 0; j < h; ++j)
    for (int ch = 0; ch < kM; ++ch) {
      const double truth = f(ch, frames + j);
      err = std::max(err, std::abs(double(out[static_cast<std::size_t>(j * kM + ch)]) - truth));
      scale = std::max(scale, std::abs(truth));
    }
  return err / scale;
}

template <typename T>
class AnticipatorTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(AnticipatorTest, Scalars);

TYPED_TEST(AnticipatorTest, ConfigurationIsCheckedAgainstTheCapacities) {
  using T = TypeParam;
  Core<T> a;
  EXPECT_EQ(a.config_status(), Status::kBadArgument);  // never configured
  T frame[kM] = {};
  T out[kM * 4];
  EXPECT_EQ(a.push(frame), Status::kBadArgument);
  EXPECT_EQ(a.forecast(4, out), Status::kBadArgument);
  auto c = config<T>();
  EXPECT_EQ(a.configure(c), Status::kOk);
  c = config<T>(); c.channels = 0;
  EXPECT_EQ(a.configure(c), Status::kBadArgument);
  EXPECT_EQ(a.push(frame), Status::kBadArgument);  // a failed configure leaves it unusable
  c = config<T>(); c.channels = kM + 1;
  EXPECT_EQ(a.configure(c), Status::kCapacityExceeded);
  c = config<T>(); c.context = kN + 1;
  EXPECT_EQ(a.configure(c), Status::kCapacityExceeded);
  c = config<T>(); c.delays = kN - 2;
  EXPECT_EQ(a.configure(c), Status::kWindowTooShort);
  c = config<T>(); c.delays = kD - 1;  // 21 delay vectors > MaxColumns
  EXPECT_EQ(a.configure(c), Status::kCapacityExceeded);
  c = config<T>(); c.delays = -1;
  EXPECT_EQ(a.configure(c), Status::kBadArgument);
  c = config<T>(); c.target_count = 2; c.targets[0] = 1; c.targets[1] = kM;
  EXPECT_EQ(a.configure(c), Status::kBadArgument);
  c = config<T>(); c.target_count = 0;
  EXPECT_EQ(a.configure(c), Status::kBadArgument);
  c = config<T>(); c.refit_period = 0;
  EXPECT_EQ(a.configure(c), Status::kBadArgument);
  c = config<T>(); c.runaway_factor = T(-1);
  EXPECT_EQ(a.configure(c), Status::kBadArgument);
  using Small = takens::Anticipator<T, kM, kN, kN - kD, kH, 2>;
  typename Small::Settings s;
  s.channels = kM; s.context = kN; s.delays = kD;  // all 6 channels as targets: too many
  Small small;
  EXPECT_EQ(small.configure(s), Status::kCapacityExceeded);
  s.target_count = 2; s.targets = {4, 1};
  EXPECT_EQ(small.configure(s), Status::kOk);
}



// A constant plus three sinusoids: exactly p = 7 modes, so X has full column rank and the
// companion form is exact: forecasts to near machine precision (float: to its frames' rounding).
double three_tones(int ch, int k) {
  return 3.0 + ch + std::sin(0.3 * k + ch) + 0.7 * std::sin(0.9 * k - 2.0 * ch) +
         0.4 * std::cos(1.7 * k + 0.5 * ch);
}
TYPED_TEST(AnticipatorTest, ForecastsANoiseFreeSumOfSinusoidsToMachinePrecision) {
  using T = TypeParam;
  const Signal f = three_tones;
  auto a = stream<T>(f, 200, config<T>(-1, kD7));
  EXPECT_EQ(a->rank(), 7);
  EXPECT_FALSE(a->truncated());
  EXPECT_LT(rel_error(*a, f, 200, kH), Tol<T>::exact);
}

// Three sinusoids: 6 modes < p, X rank-deficient: the truncated snapshots form, still exact.
TYPED_TEST(AnticipatorTest, ForecastsFewSinusoidsExactlyThroughTheTruncatedForm) {
  using T = TypeParam;
  const Signal f = [](int ch, int k) {
    return std::sin(0.21 * k + ch) + 0.5 * std::cos(0.05 * k - 2.0 * ch) + 0.3 * std::sin(0.9 * k);
  };
  auto a = stream<T>(f, 130);
  EXPECT_TRUE(a->truncated());
  EXPECT_EQ(a->rank(), 6);
  EXPECT_LT(rel_error(*a, f, 130, kH), Tol<T>::exact);
  EXPECT_GT(a->stats().truncated_refits, 0u);
}

// Identity-like: frame k is the unit vector e_(k mod 6), a cyclic permutation.
TYPED_TEST(AnticipatorTest, ContinuesACyclicPermutationOfUnitVectors) {
  using T = TypeParam;
  const Signal f = [](int ch, int k) { return k % kM == ch ? 1.0 : 0.0; };
  auto a = stream<T>(f, 100);
  EXPECT_LT(rel_error(*a, f, 100, kH), Tol<T>::exact);
}

TYPED_TEST(AnticipatorTest, ConstantSignalsAtAnyScaleForecastTheConstant) {
  using T = TypeParam;
  for (double scale : {1.0, 1e6, 1e-6}) {
    const Signal f = [scale](int ch, int) { return scale * (ch - 2.5); };
    auto a = stream<T>(f, 80);
    EXPECT_LT(rel_error(*a, f, 80, kH), Tol<T>::exact) << "scale " << scale;
    EXPECT_EQ(a->rank(), 1) << "scale " << scale;
  }
}

TYPED_TEST(AnticipatorTest, AllZeroWindowHoldsThenRecovers) {
  using T = TypeParam;
  auto a = std::make_unique<Core<T>>(config<T>());
  T frame[kM] = {};
  for (int k = 0; k < 100; ++k) ASSERT_NE(a->push(frame), Status::kNonFiniteInput);
  EXPECT_EQ(a->refit(), Status::kRankZero);
  T out[kM * 5];
  EXPECT_EQ(a->forecast(5, out), Status::kFallbackHold);
  for (T v : out) EXPECT_EQ(v, T(0));
  EXPECT_GT(a->stats().rank_zero_refits, 0u);
  // A window with signal again gives a model again.
  for (int k = 0; k < kN; ++k) {
    for (int ch = 0; ch < kM; ++ch) frame[ch] = T(std::sin(0.3 * k + ch));
    ASSERT_EQ(a->push(frame), Status::kOk);
  }
  EXPECT_EQ(a->forecast(5, out), Status::kOk);
}

TYPED_TEST(AnticipatorTest, RankOneWindowsAreForecastExactly) {
  using T = TypeParam;
  // x_k = u 0.97^k: one mode, a rank-1 delay matrix.
  const Signal geometric = [](int ch, int k) { return (1.0 + ch) * std::pow(0.97, k); };
  auto a = stream<T>(geometric, 90);
  EXPECT_EQ(a->rank(), 1);
  EXPECT_LT(rel_error(*a, geometric, 90, kH), Tol<T>::exact);
}

TYPED_TEST(AnticipatorTest, ForecastsScaleWithTheInput) {
  using T = TypeParam;
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  std::vector<double> w(static_cast<std::size_t>(kM * 120));
  for (auto& v : w) v = g(rng);
  const Signal noise = [&](int ch, int k) { return w[static_cast<std::size_t>(k * kM + ch)]; };
  std::array<T, kM * 20> ref{}, out{};
  auto a = stream<T>(noise, 120);
  ASSERT_EQ(a->forecast(20, ref.data()), Status::kOk);
  for (double scale : {1e6, 1e-6}) {
    auto b = stream<T>([&](int ch, int k) { return scale * noise(ch, k); }, 120);
    ASSERT_EQ(b->forecast(20, out.data()), Status::kOk) << scale;
    double err = 0, mag = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      err = std::max(err, std::abs(double(out[i]) / scale - double(ref[i])));
      mag = std::max(mag, std::abs(double(ref[i])));
    }
    EXPECT_LT(err / mag, Tol<T>::exact) << "scale " << scale;
  }
}

// Random (fixed seed) windows: the streaming forecast is the batch DMDd's (newest-column
// amplitudes; clamping on and off).
TYPED_TEST(AnticipatorTest, RandomWindowsMatchTheBatchDmd) {
  using T = TypeParam;
  std::mt19937 rng(2024);
  std::normal_distribution<double> g;
  const int frames = 300;
  Eigen::MatrixXd x(kM, frames);
  for (int k = 0; k < frames; ++k)
    for (int ch = 0; ch < kM; ++ch)
      x(ch, k) = 100.0 + 5.0 * std::sin(0.1 * k + ch) + g(rng);  // offset, tone, white noise
  for (bool clamp : {false, true}) {
    auto cfg = config<T>();
    cfg.clamp_unstable = clamp;
    cfg.runaway_factor = T(0);
    auto a = stream<T>([&](int ch, int k) { return x(ch, k); }, frames, cfg);
    std::array<T, kM * 20> out{};
    ASSERT_EQ(a->forecast(20, out.data()), Status::kOk);
    takens::DmdSettings<double> o;
    o.amplitudes = takens::AmplitudeFit::kNewestColumn;
    o.clamp_unstable = clamp;
    takens::DmdModel<double> model;
    ASSERT_EQ(takens::fit_dmd(x.rightCols(kN), kD, o, model), Status::kOk);
    ASSERT_EQ(model.rank, kP);
    const Eigen::MatrixXd b = takens::forecast(model, 20);
    const Eigen::MatrixXd s =
        Eigen::Map<const Eigen::Matrix<T, kM, 20>>(out.data()).template cast<double>();
    EXPECT_LT((s - b).norm() / b.norm(), Tol<T>::batch) << "clamp " << clamp;
  }
}

// Near-degenerate: two channels equal up to 1e-9, and two more modes at 1e-9 amplitude than
// X has columns for. The forecast stays that of the clean seven-mode signal.
TYPED_TEST(AnticipatorTest, NearDegenerateWindowsStillForecastWell) {
  using T = TypeParam;
  const Signal clean = [](int ch, int k) { return three_tones(ch == 1 ? 0 : ch, k); };
  const Signal near = [&](int ch, int k) {
    return clean(ch, k) + (ch == 1 ? 1e-9 * std::sin(1.3 * k) : 0.0);
  };
  auto a = stream<T>(near, 150, config<T>(-1, kD7));
  EXPECT_LT(rel_error(*a, clean, 150, kH), 100 * Tol<T>::exact);
}

// A growing oscillation (|lambda| = 1.04) among 5 steady modes: 7 modes, the companion form.
// Clamped, the growing mode keeps the amplitude it has at the newest frame, exactly what the
// batch's clamp does; unclamped it grows as the model says; with a tight runaway bound the
// forecast is held instead.
double steady(int ch, int k) {
  return 1.0 + ch + 0.5 * std::sin(0.9 * k + ch) + 0.3 * std::cos(1.9 * k - ch);
}
TYPED_TEST(AnticipatorTest, ClampsUnstableModesAndGuardsRunaways) {
  using T = TypeParam;
  const Signal grow = [](int ch, int k) {
    return std::pow(1.04, k - 100) * std::sin(0.3 * k + ch) + steady(ch, k);
  };
  const Signal held = [](int ch, int k) {  // the growing mode frozen at frame 119
    return std::pow(1.04, 19) * std::sin(0.3 * k + ch) + steady(ch, k);
  };
  auto clamped = stream<T>(grow, 120, config<T>(-1, kD7));
  EXPECT_FALSE(clamped->truncated());
  EXPECT_GE(clamped->clamped_modes(), 2);
  EXPECT_GT(clamped->stats().clamped_refits, 0u);
  EXPECT_LT(rel_error(*clamped, held, 120, kH), 10 * Tol<T>::exact);
  auto cfg = config<T>(-1, kD7);
  cfg.clamp_unstable = false;
  auto free_run = stream<T>(grow, 120, cfg);
  EXPECT_LT(rel_error(*free_run, grow, 120, kH), 10 * Tol<T>::exact);
  EXPECT_EQ(free_run->clamped_modes(), 0);
  cfg.runaway_factor = T(0.1);  // forecasts may move 10 % of the window's span at most
  auto guarded = stream<T>(grow, 120, cfg);
  std::array<T, kM * kH> out{};
  ASSERT_EQ(guarded->forecast(kH, out.data()), Status::kFallbackHold);
  EXPECT_EQ(guarded->stats().guarded_forecasts, 1u);
  for (int j = 0; j < kH; ++j)
    for (int ch = 0; ch < kM; ++ch)
      EXPECT_EQ(out[static_cast<std::size_t>(j * kM + ch)], static_cast<T>(grow(ch, 119)));
}

TYPED_TEST(AnticipatorTest, TargetSubsetIsTheSameModelOnFewerChannels) {
  using T = TypeParam;
  const Signal f = [](int ch, int k) { return std::sin(0.2 * k + ch) * (1 + 0.01 * k) + ch; };
  auto all = stream<T>(f, 140);
  auto cfg = config<T>(2);
  cfg.targets[0] = 4;
  cfg.targets[1] = 1;
  auto some = stream<T>(f, 140, cfg);
  std::array<T, kM * 10> a{};
  std::array<T, 2 * 10> s{};
  ASSERT_EQ(all->forecast(10, a.data()), Status::kOk);
  ASSERT_EQ(some->forecast(10, s.data()), Status::kOk);
  for (int j = 0; j < 10; ++j) {
    EXPECT_EQ(s[static_cast<std::size_t>(2 * j)], a[static_cast<std::size_t>(kM * j + 4)]);
    EXPECT_EQ(s[static_cast<std::size_t>(2 * j + 1)], a[static_cast<std::size_t>(kM * j + 1)]);
  }
}

TYPED_TEST(AnticipatorTest, RefitPeriodAndReset) {
  using T = TypeParam;
  auto cfg = config<T>();
  cfg.refit_period = 5;
  const Signal f = [](int ch, int k) { return std::sin(0.2 * k + ch) + 0.1 * std::sin(0.71 * k); };
  auto a = stream<T>(f, kN + 22, cfg);
  EXPECT_EQ(a->stats().refits, 5u);  // at frame n, then every 5th: n+5, .., n+20
  EXPECT_LT(rel_error(*a, f, kN + 22, 10), Tol<T>::exact);  // a 2-frame-old model, newest frames
  a->reset();
  EXPECT_EQ(a->frames_held(), 0);
  EXPECT_EQ(a->stats().frames, 0u);
  T out[kM];
  EXPECT_EQ(a->forecast(1, out), Status::kNotReady);
}

}  // namespace
