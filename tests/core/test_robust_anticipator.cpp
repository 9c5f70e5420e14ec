// SPDX-License-Identifier: Apache-2.0
// The streaming robust DMDd (robust_anticipator.hpp) against the batch one (robust_dmdd.hpp):
// the same forecasts at every origin of a sliding stream, and its handling of bad input.
// The contract every streaming core keeps (not ready, NaN frames, reset, gaps, finite forecasts,
// capacities, the batch reference, no allocation) is tests/core/test_stream_contract.cpp.
#include "takens/stream/robust_anticipator.hpp"

#include "takens/batch/robust_dmdd.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>

namespace {

using takens::Status;
using Matrix = Eigen::MatrixXd;

// m channels: offsets, two tones mixed per channel, amplitude growing by `growth` per frame
// (> 1 gives unstable fits, so the clamp is exercised), white noise.
Matrix signal(int m, int frames, double growth, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  Matrix w(m, frames);
  for (int k = 0; k < frames; ++k) {
    const double a = std::pow(growth, k);
    const double s1 = std::sin(2 * M_PI * k / 25.0), s2 = std::cos(2 * M_PI * k / 9.5 + 0.4);
    for (int i = 0; i < m; ++i)
      w(i, k) =
          3.0 * i - 1.0 + a * (std::cos(0.7 * i) * s1 + std::sin(1.3 * i + 0.2) * s2) + g(rng);
  }
  return w;
}

template <typename Scalar>
using Stream = takens::RobustAnticipator<Scalar, 8, 80, 40, 30>;

struct Case {
  int context, delays, horizon;
  bool bag, clamp;
  double growth;
  bool clamps = false;  // the case must clamp at some origin
};

// Streams `w`; at every 3rd origin from the first full window on, compares the forecast with the
// batch's on the same window. Returns the largest difference relative to the window's scale.
template <typename Scalar>
double worst_difference(const Matrix& w, const Case& k, int* clamped = nullptr) {
  typename Stream<Scalar>::Settings cfg;
  cfg.channels = static_cast<int>(w.rows());
  cfg.context = k.context;
  cfg.delays = k.delays;
  cfg.bag = k.bag;
  cfg.clamp_unstable = k.clamp;
  cfg.runaway_factor = 0;
  auto s = std::make_unique<Stream<Scalar>>();
  EXPECT_EQ(s->configure(cfg), Status::kOk);
  takens::RobustDmddSettings<double> o;
  o.delays = k.delays;
  o.bag = k.bag;
  o.clamp_unstable = k.clamp;
  const int m = static_cast<int>(w.rows());
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> f(m, k.horizon);
  const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> ws = w.cast<Scalar>();
  double worst = 0;
  int clamps = 0;
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    const Status pushed = s->push(ws.col(t).data());
    if (t + 1 < k.context) {
      EXPECT_EQ(pushed, Status::kNotReady);
      continue;
    }
    EXPECT_EQ(pushed, Status::kOk);
    clamps += s->clamped_modes() > 0 ? 1 : 0;
    // Every 3rd origin (the stream still slides frame by frame): the batch reference is slow
    // under the sanitizers' -O0 build.
    if ((t + 1 - k.context) % 3 != 0) continue;
    EXPECT_EQ(s->forecast(k.horizon, f.data()), Status::kOk);
    const auto window = w.middleCols(t + 1 - k.context, k.context);
    Matrix batch;
    takens::RobustDmddInfo info;
    EXPECT_EQ(takens::forecast_robust_dmdd(window, k.horizon, o, batch, &info), Status::kOk);
    EXPECT_FALSE(info.held);
    const double scale = window.cwiseAbs().maxCoeff();
    worst = std::max(worst, (f.template cast<double>() - batch).cwiseAbs().maxCoeff() / scale);
  }
  if (clamped) *clamped = clamps;
  return worst;
}

TEST(RobustAnticipatorTest, EqualsTheBatchAlongASlidingStreamInDouble) {
  const Case cases[] = {
      {60, 40, 20, true, true, 1.0, true},     // c = 20: models of 10, 20, 30 columns
      {60, 40, 20, true, true, 1.004, true},   // growing
      {60, 40, 20, false, true, 1.004, true},  // the c model alone
      {60, 48, 10, true, false, 1.0},          // c = 12, no clamp
      {50, 45, 30, true, true, 1.01},          // c = 5: 3, 5, 8 columns
      {40, 10, 5, true, true, 1.0, true},      // c = 30: 3c/2 = 45 > n - 1 = 39, merged
  };
  for (const Case& k : cases) {
    const Matrix w = signal(5, 200, k.growth, 0.05, 7);
    int clamped = 0;
    const double worst = worst_difference<double>(w, k, &clamped);
    EXPECT_LT(worst, 1e-9) << "context " << k.context << " delays " << k.delays << " bag " << k.bag
                           << " growth " << k.growth;
    if (k.clamps) {
      EXPECT_GT(clamped, 0) << "the clamp was not exercised";
    }
  }
}

TEST(RobustAnticipatorTest, FloatFramesStayCloseToTheDoubleBatch) {
  const Matrix w = signal(5, 200, 1.0, 0.05, 3);
  EXPECT_LT(worst_difference<float>(w, {60, 40, 20, true, true, 1.0}), 2e-4);
}

TEST(RobustAnticipatorTest, LayoutOfTheBag) {
  Stream<double>::Settings cfg;
  cfg.channels = 2;
  cfg.context = 60;
  cfg.delays = 40;
  Stream<double> s;
  ASSERT_EQ(s.configure(cfg), Status::kOk);
  ASSERT_EQ(s.models(), 3);
  EXPECT_EQ(s.model_columns(0), 10);
  EXPECT_EQ(s.model_columns(1), 20);
  EXPECT_EQ(s.model_columns(2), 30);
  cfg.bag = false;
  ASSERT_EQ(s.configure(cfg), Status::kOk);
  EXPECT_EQ(s.models(), 1);
  EXPECT_EQ(s.model_columns(0), 20);
}

TEST(RobustAnticipatorTest, TargetsAreTheChosenChannelsOfTheFullForecast) {
  const Matrix w = signal(6, 120, 1.0, 0.02, 11);
  Stream<double>::Settings all, some;
  all.channels = some.channels = 6;
  all.context = some.context = 60;
  all.delays = some.delays = 40;
  some.target_count = 2;
  some.targets[0] = 4;
  some.targets[1] = 1;
  Stream<double> a(all), b(some);
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    ASSERT_NE(a.push(w.col(t).data()), Status::kNonFiniteInput);
    ASSERT_NE(b.push(w.col(t).data()), Status::kNonFiniteInput);
  }
  Matrix fa(6, 15), fb(2, 15);
  ASSERT_EQ(a.forecast(15, fa.data()), Status::kOk);
  ASSERT_EQ(b.forecast(15, fb.data()), Status::kOk);
  EXPECT_LT((fb.row(0) - fa.row(4)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((fb.row(1) - fa.row(1)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RobustAnticipatorTest, AStillWindowForecastsItsLastFrameExactly) {
  Stream<double>::Settings cfg;
  cfg.channels = 3;
  cfg.context = 40;
  cfg.delays = 20;
  Stream<double> s(cfg);
  const double frame[3] = {0.25, 9.81, -3.0};
  for (int k = 0; k < 50; ++k) ASSERT_NE(s.push(frame), Status::kNonFiniteInput);
  Matrix out(3, 10);
  ASSERT_EQ(s.forecast(10, out.data()), Status::kOk);
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 3; ++i) EXPECT_EQ(out(i, j), frame[i]);
  EXPECT_GT(s.stats().still_models, 0u);
  EXPECT_EQ(s.stats().failed_models, 0u);
}

TEST(RobustAnticipatorTest, RefitPeriodKeepsTheModelBetweenRefits) {
  const Matrix w = signal(3, 120, 1.0, 0.05, 13);
  Stream<double>::Settings cfg;
  cfg.channels = 3;
  cfg.context = 60;
  cfg.delays = 40;
  cfg.refit_period = 4;
  Stream<double> s(cfg);
  for (Eigen::Index t = 0; t < w.cols(); ++t)
    ASSERT_NE(s.push(w.col(t).data()), Status::kNonFiniteInput);
  // Frames 60..120: the first full window refits, then every fourth frame.
  EXPECT_EQ(s.stats().refits, 1u + (120u - 60u) / 4u);
}

TEST(RobustAnticipatorTest, ConfigurationErrorsAreReported) {
  Stream<double>::Settings cfg;
  cfg.channels = 3;
  cfg.context = 60;
  cfg.delays = 58;  // 2 columns
  Stream<double> s;
  EXPECT_EQ(s.configure(cfg), Status::kWindowTooShort);
  cfg.delays = 0;
  EXPECT_EQ(s.configure(cfg), Status::kBadArgument);
  cfg.delays = 20;  // c = 40: the 3c/2 model needs 59 columns > 40
  EXPECT_EQ(s.configure(cfg), Status::kCapacityExceeded);
  cfg.bag = false;  // the c model alone fits
  EXPECT_EQ(s.configure(cfg), Status::kOk);
  cfg.bag = true;
  cfg.delays = 40;
  cfg.channels = 9;
  EXPECT_EQ(s.configure(cfg), Status::kCapacityExceeded);
  cfg.channels = 3;
  cfg.ridge = -1;
  EXPECT_EQ(s.configure(cfg), Status::kBadArgument);
  cfg.ridge = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s.configure(cfg), Status::kBadArgument);
  cfg.ridge = 1e-3;
  cfg.target_count = 1;
  cfg.targets[0] = 3;
  EXPECT_EQ(s.configure(cfg), Status::kBadArgument);
  const double frame[3] = {0, 0, 0};
  EXPECT_EQ(s.push(frame), Status::kBadArgument);  // unconfigured after a failed configure
}

TEST(RobustAnticipatorTest, ARunawayForecastIsReplacedByHolding) {
  // A signal that grows 10 % per frame, with the clamp off: the model's forecast explodes.
  Matrix w(1, 80);
  for (int k = 0; k < 80; ++k) w(0, k) = std::pow(1.1, k) * std::sin(0.9 * k);
  takens::RobustAnticipator<double, 1, 60, 30, 200> s;
  takens::RobustAnticipator<double, 1, 60, 30, 200>::Settings cfg;
  cfg.channels = 1;
  cfg.context = 60;
  cfg.delays = 40;
  cfg.clamp_unstable = false;
  cfg.runaway_factor = 2;
  ASSERT_EQ(s.configure(cfg), Status::kOk);
  for (int k = 0; k < 80; ++k) ASSERT_NE(s.push(&w(0, k)), Status::kNonFiniteInput);
  std::array<double, 200> out{};
  EXPECT_EQ(s.forecast(200, out.data()), Status::kFallbackHold);
  for (double v : out) EXPECT_EQ(v, w(0, 79));
  EXPECT_EQ(s.stats().guarded_forecasts, 1u);
}

}  // namespace
