// SPDX-License-Identifier: Apache-2.0
// The adaptive DMDd: its streaming form (adaptive_anticipator.hpp) against the plain
// reference (adaptive_dmdd.hpp: the robust batch refitted from the raw frames of the window,
// then the range and the stillness weight computed by naive loops over the same frames) at
// every origin of sliding streams with gaps; the two decisions on inputs made to need them; bad
// input.
// The contract every streaming core keeps (not ready, NaN frames, reset, gaps, finite forecasts,
// capacities, the batch reference, no allocation) is tests/core/test_stream_contract.cpp.
#include "takens/stream/adaptive_anticipator.hpp"

#include "takens/batch/adaptive_dmdd.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

namespace {

using takens::Status;
using Matrix = Eigen::MatrixXd;

template <typename Scalar>
using Stream = takens::AdaptiveAnticipator<Scalar, 8, 80, 40, 30>;

// m channels of motion-like frames in segments: two tones (frames 0..159), a still pose with
// sensor noise (160..259), an impact spike at 300 inside motion again (260..359), noise only
// (360..419), then a walk-like start (420..). Each segment makes one decision matter.
Matrix segments(int m, int frames, unsigned seed, bool spike = true) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 0.02);
  Matrix w(m, frames);
  for (int k = 0; k < frames; ++k) {
    const double s1 = std::sin(2 * M_PI * k / 25.0), s2 = std::cos(2 * M_PI * k / 9.5 + 0.4);
    const bool still = (k >= 160 && k < 260) || (k >= 360 && k < 420);
    for (int i = 0; i < m; ++i) {
      double v = 3.0 * i - 1.0 + g(rng);
      if (!still) v += std::cos(0.7 * i) * s1 + std::sin(1.3 * i + 0.2) * s2;
      if (spike && k == 300) v += 25.0 * (i % 2 == 0 ? 1 : -1);
      if (k >= 420) v += 0.02 * (k - 420) * std::sin(0.4 * i + 0.1 * k);
      w(i, k) = v;
    }
  }
  return w;
}

struct Case {
  int context, delays, horizon;
  bool range_clip, still_shrink;
  std::vector<int> gaps;     // frames after which the stream restarts (a dropped sample)
  std::vector<int> targets;  // empty: every channel
};

struct Seen {
  int compared = 0;
  std::uint64_t still = 0, shrunk = 0, clipped = 0;
};

// Streams `w` as replay does (a gap resets the core); at every 10th origin (the stream still
// slides every frame; the reference is slow under the sanitizers' -O0) compares the forecast
// with the reference on the frames since the restart. Returns the largest difference relative
// to the window's scale.
template <typename Scalar>
double worst_difference(const Matrix& w, const Case& k, Seen& seen) {
  typename Stream<Scalar>::Settings cfg;
  const int m = static_cast<int>(w.rows());
  cfg.channels = m;
  cfg.context = k.context;
  cfg.delays = k.delays;
  cfg.range_clip = k.range_clip;
  cfg.still_shrink = k.still_shrink;
  cfg.runaway_factor = 0;
  if (!k.targets.empty()) {
    cfg.target_count = static_cast<int>(k.targets.size());
    for (std::size_t t = 0; t < k.targets.size(); ++t) cfg.targets[t] = k.targets[t];
  }
  auto s = std::make_unique<Stream<Scalar>>();
  EXPECT_EQ(s->configure(cfg), Status::kOk);
  takens::AdaptiveDmddSettings<double> o;
  o.robust.delays = k.delays;
  o.range_clip = k.range_clip;
  o.still_shrink = k.still_shrink;
  const int mt = k.targets.empty() ? m : static_cast<int>(k.targets.size());
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> f(mt, k.horizon);
  const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> ws = w.cast<Scalar>();
  double worst = 0;
  Eigen::Index start = 0;  // first frame of the current run
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    for (int g : k.gaps)
      if (t == g) {
        s->reset();
        start = t;
      }
    const Status pushed = s->push(ws.col(t).data());
    if (t + 1 - start < k.context) {
      EXPECT_EQ(pushed, Status::kNotReady);
      continue;
    }
    EXPECT_EQ(pushed, Status::kOk);
    if ((t + 1 - start - k.context) % 10 != 0) continue;
    EXPECT_EQ(s->forecast(k.horizon, f.data()), Status::kOk);
    const auto window = w.middleCols(t + 1 - k.context, k.context);
    Matrix batch;
    takens::AdaptiveDmddInfo info;
    EXPECT_EQ(takens::forecast_adaptive_dmdd(window, k.horizon, o, batch, &info), Status::kOk);
    EXPECT_FALSE(info.robust.held);
    Matrix want(mt, k.horizon);
    for (int r = 0; r < mt; ++r) want.row(r) = batch.row(k.targets.empty() ? r : k.targets[r]);
    const double scale = window.cwiseAbs().maxCoeff();
    worst = std::max(worst, (f.template cast<double>() - want).cwiseAbs().maxCoeff() / scale);
    const double phi_tolerance = std::is_same_v<Scalar, double> ? 1e-12 : 1e-5;
    EXPECT_NEAR(s->stillness_weight(), k.still_shrink ? info.stillness_weight : 1.0, phi_tolerance);
    ++seen.compared;
  }
  const auto& st = s->stats();
  seen.still = st.still_forecasts;
  seen.shrunk = st.shrunk_forecasts;
  seen.clipped = st.clipped_values;
  return worst;
}

TEST(AdaptiveAnticipatorTest, EqualsThePlainReferenceOnSlidingStreamsWithGapsInDouble) {
  const Matrix w = segments(5, 520, 7);
  const Case cases[] = {
      {60, 40, 20, true, true, {}, {}},               // c = 20: J = 10, L = 40
      {60, 40, 20, true, true, {230, 331, 400}, {}},  // restarts in still and moving parts
      {60, 40, 20, false, true, {}, {}},              // stillness alone
      {60, 40, 20, true, false, {}, {}},              // range alone
      {50, 45, 10, true, true, {250}, {}},            // c = 5: J = 3, L = 10
      {40, 10, 5, true, true, {}, {4, 1}},            // c = 30: L = min(60, 25) = 25; targets
  };
  for (const Case& k : cases) {
    Seen seen;
    const double worst = worst_difference<double>(w, k, seen);
    EXPECT_LT(worst, 1e-9) << "context " << k.context << " delays " << k.delays;
    EXPECT_GT(seen.compared, 12);
    // The segments exercise both decisions wherever they are on.
    if (k.still_shrink) {
      EXPECT_GT(seen.still + seen.shrunk, 0u) << "context " << k.context;
    }
    if (k.range_clip) {
      EXPECT_GT(seen.clipped, 0u) << "context " << k.context;
    }
  }
}

// Without the spike: next to it a float window's model can differ from the double one's where a
// root sits on the unit circle (clamped in one, not in the other).
TEST(AdaptiveAnticipatorTest, FloatFramesStayCloseToTheDoubleReference) {
  const Matrix w = segments(5, 520, 3, false);
  Seen seen;
  EXPECT_LT(worst_difference<float>(w, {60, 40, 20, true, true, {300}, {}}, seen), 2e-4);
}

// A still pose with sensor noise after motion: the weight is 0 or nearly, the forecast holds.
TEST(AdaptiveAnticipatorTest, AStillPoseHoldsTheLastFrame) {
  const Matrix w = segments(5, 250, 5);  // the window ends 90 frames into the still segment
  Stream<double>::Settings cfg;
  cfg.channels = 5;
  cfg.context = 60;
  cfg.delays = 40;
  Stream<double> s(cfg);
  for (Eigen::Index t = 0; t < w.cols(); ++t)
    ASSERT_NE(s.push(w.col(t).data()), Status::kBadArgument);
  EXPECT_LT(s.stillness_weight(), 0.2);
  Matrix f(5, 20);
  ASSERT_EQ(s.forecast(20, f.data()), Status::kOk);
  const Eigen::VectorXd last = w.col(w.cols() - 1);
  const Matrix robust = [&] {
    Matrix r(5, 20);
    auto copy = std::make_unique<Stream<double>::Robust>();
    EXPECT_EQ(copy->configure(cfg), Status::kOk);
    for (Eigen::Index t = 0; t < w.cols(); ++t) (void)copy->push(w.col(t).data());
    EXPECT_EQ(copy->forecast(20, r.data()), Status::kOk);
    return r;
  }();
  // Closer to holding than the robust model is, by the weight.
  EXPECT_LT((f.colwise() - last).norm(), 0.2 * (robust.colwise() - last).norm() + 1e-12);
}

// Smooth motion keeps nearly all of the model: J s_1 ~ s_J.
TEST(AdaptiveAnticipatorTest, SmoothMotionKeepsTheModel) {
  Stream<double>::Settings cfg;
  cfg.channels = 3;
  cfg.context = 60;
  cfg.delays = 40;
  Stream<double> s(cfg);
  for (int k = 0; k < 100; ++k) {
    const double f[3] = {std::sin(0.05 * k), std::cos(0.05 * k), 0.01 * k};
    (void)s.push(f);
  }
  EXPECT_GT(s.stillness_weight(), 0.85);
}

// A forecast never leaves the range its channel took in the context, whatever the model says.
TEST(AdaptiveAnticipatorTest, ForecastsStayInTheContextsRange) {
  const Matrix w = segments(5, 520, 11);
  Stream<double>::Settings cfg;
  cfg.channels = 5;
  cfg.context = 60;
  cfg.delays = 40;
  Stream<double> s(cfg);
  Matrix f(5, 30);
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    if (s.push(w.col(t).data()) != Status::kOk) continue;
    const Status st = s.forecast(30, f.data());
    ASSERT_TRUE(st == Status::kOk || st == Status::kFallbackHold) << to_string(st);
    const auto window = w.middleCols(t + 1 - 60, 60);
    for (int i = 0; i < 5; ++i) {
      EXPECT_GE(f.row(i).minCoeff(), window.row(i).minCoeff());
      EXPECT_LE(f.row(i).maxCoeff(), window.row(i).maxCoeff());
    }
  }
  EXPECT_GT(s.stats().clipped_values, 0u);
}

TEST(AdaptiveAnticipatorTest, NonFiniteFramesAreRejectedAndLeaveTheStateAsItWas) {
  const Matrix w = segments(4, 200, 13);
  Stream<double>::Settings cfg;
  cfg.channels = 4;
  cfg.context = 60;
  cfg.delays = 40;
  auto a = std::make_unique<Stream<double>>(cfg);
  auto b = std::make_unique<Stream<double>>(cfg);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    (void)a->push(w.col(t).data());
    (void)b->push(w.col(t).data());
    if (t % 17 == 3) {
      Eigen::VectorXd bad = w.col(t);
      bad(t % 4) = t % 2 ? nan : inf;
      EXPECT_EQ(b->push(bad.data()), Status::kNonFiniteInput);
    }
  }
  Matrix fa(4, 10), fb(4, 10);
  ASSERT_EQ(a->forecast(10, fa.data()), Status::kOk);
  ASSERT_EQ(b->forecast(10, fb.data()), Status::kOk);
  EXPECT_EQ((fa - fb).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_DOUBLE_EQ(a->stillness_weight(), b->stillness_weight());
  EXPECT_GT(b->stats().rejected_frames, 0u);
  EXPECT_EQ(a->stats().rejected_frames, 0u);
  EXPECT_EQ(b->stats().frames, a->stats().frames);
}

}  // namespace
