// SPDX-License-Identifier: Apache-2.0
// DMDd in operator form (dmd_operator.hpp) and the method of snapshots (dmd_snapshots.hpp)
// against the plain SVD reference, fit_dmd(): the same forecasts, the same refusals, the clamp.
#include "takens/batch/dmd_operator.hpp"
#include "takens/batch/dmd_snapshots.hpp"

#include <gtest/gtest.h>

#include <complex>
#include <limits>
#include <random>

namespace {

using takens::AmplitudeFit;
using takens::DmdModel;
using takens::DmdOperator;
using takens::DmdSettings;
using takens::Status;

// m channels of motion-like signal: an offset per channel, three damped or growing tones
// (|z| = growth), a little noise; well conditioned for delays up to ~frames/3.
Eigen::MatrixXd tones(int m, int frames, double growth = 0.995, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1e-3);
  Eigen::MatrixXd w(m, frames);
  for (int k = 0; k < frames; ++k)
    for (int ch = 0; ch < m; ++ch)
      w(ch, k) = 10.0 * std::cos(0.7 * ch) +
                 std::pow(growth, k) *
                     (3.0 * std::sin(0.11 * k + 0.4 * ch) + std::sin(0.37 * k + 1.1 * ch)) +
                 0.5 * std::cos(0.23 * k + 0.3 * ch) + noise(rng);
  return w;
}

double relative(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / b.norm();
}

Eigen::MatrixXd reference_forecast(const Eigen::MatrixXd& w, int delays,
                                   const DmdSettings<double>& s, int horizon) {
  DmdModel<double> model;
  EXPECT_EQ(takens::fit_dmd(w, delays, s, model), Status::kOk);
  return takens::forecast(model, horizon);
}

TEST(DmdOperator, ForecastsAsTheSvdReferenceAndTheSnapshots) {
  for (const AmplitudeFit anchor : {AmplitudeFit::kSecondColumn, AmplitudeFit::kNewestColumn}) {
    for (const int delays : {4, 12, 25}) {
      SCOPED_TRACE(testing::Message() << "delays " << delays << " anchor "
                                      << (anchor == AmplitudeFit::kSecondColumn ? 2 : -1));
      const Eigen::MatrixXd w = tones(6, 80);
      DmdSettings<double> s;
      s.amplitudes = anchor;
      s.max_rank = 7;  // the three tones' pairs and the offset: above that, noise
      const Eigen::MatrixXd ref = reference_forecast(w, delays, s, 30);
      DmdOperator<double> op;
      ASSERT_EQ(op.fit(w, delays, s), Status::kOk);
      EXPECT_EQ(op.rank(), 7);
      Eigen::MatrixXd out;
      ASSERT_EQ(op.forecast(30, out), Status::kOk);
      ASSERT_EQ(out.rows(), 6);
      ASSERT_EQ(out.cols(), 30);
      EXPECT_LT(relative(out, ref), 1e-8);
      DmdModel<double> snap;
      ASSERT_EQ(takens::fit_dmd_snapshots(w, delays, s, snap), Status::kOk);
      EXPECT_LT(relative(takens::forecast(snap, 30), ref), 1e-8);
      // The singular values are the SVD's, from the Gram's eigenvalues.
      DmdModel<double> svd;
      ASSERT_EQ(takens::fit_dmd(w, delays, s, svd), Status::kOk);
      EXPECT_LT((op.singular().head(7) - svd.singular.head(7)).norm() / svd.singular(0), 1e-10);
    }
  }
}

TEST(DmdOperator, ClampsAGrowingSignalAsTheReferenceDoes) {
  const Eigen::MatrixXd w = tones(4, 70, 1.02);  // tones growing 2 % per frame
  DmdSettings<double> s;
  s.max_rank = 5;
  s.clamp_unstable = true;
  const Eigen::MatrixXd ref = reference_forecast(w, 10, s, 40);
  DmdOperator<double> op;
  ASSERT_EQ(op.fit(w, 10, s), Status::kOk);
  Eigen::MatrixXd clamped;
  ASSERT_EQ(op.forecast(40, clamped), Status::kOk);
  EXPECT_LT(relative(clamped, ref), 1e-8);
  Eigen::EigenSolver<Eigen::MatrixXd> eig(op.propagator());
  EXPECT_LE(eig.eigenvalues().cwiseAbs().maxCoeff(), 1.0 + 1e-9);

  // Unclamped, the growth goes on: the forecasts part (and still match the reference).
  s.clamp_unstable = false;
  ASSERT_EQ(op.fit(w, 10, s), Status::kOk);
  Eigen::MatrixXd grown;
  ASSERT_EQ(op.forecast(40, grown), Status::kOk);
  EXPECT_LT(relative(grown, reference_forecast(w, 10, s, 40)), 1e-8);
  EXPECT_GT(relative(grown, clamped), 0.05);
  Eigen::EigenSolver<Eigen::MatrixXd> free_eig(op.propagator());
  EXPECT_GT(free_eig.eigenvalues().cwiseAbs().maxCoeff(), 1.01);
}

TEST(DmdOperator, RefusesWhatTheReferenceRefuses) {
  DmdOperator<double> op;
  Eigen::MatrixXd out;
  const DmdSettings<double> s;
  EXPECT_EQ(op.forecast(5, out), Status::kNotReady);  // nothing fitted yet
  const Eigen::MatrixXd w = tones(3, 40);
  EXPECT_EQ(op.fit(w, 38, s), Status::kWindowTooShort);  // 2 delay vectors
  EXPECT_EQ(op.fit(w, -1, s), Status::kBadArgument);
  EXPECT_EQ(op.fit(Eigen::MatrixXd(0, 0), 2, s), Status::kBadArgument);
  Eigen::MatrixXd bad = w;
  bad(1, 17) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(op.fit(bad, 5, s), Status::kNonFiniteInput);
  EXPECT_EQ(op.fit(Eigen::MatrixXd::Zero(3, 40), 5, s), Status::kRankZero);
  DmdModel<double> model;
  EXPECT_EQ(takens::fit_dmd_snapshots(Eigen::MatrixXd::Zero(3, 40), 5, s, model),
            Status::kRankZero);
  EXPECT_EQ(op.rank(), 0);
  EXPECT_EQ(op.forecast(5, out), Status::kNotReady);  // a failed fit leaves nothing to forecast

  ASSERT_EQ(op.project(w, 5, s), Status::kOk);  // the projection alone is not a forecaster
  EXPECT_GT(op.rank(), 0);
  EXPECT_EQ(op.forecast(5, out), Status::kNotReady);
  ASSERT_EQ(op.fit(w, 5, s), Status::kOk);
  EXPECT_EQ(op.forecast(0, out), Status::kBadArgument);
  EXPECT_EQ(op.forecast(1, out), Status::kOk);
  EXPECT_TRUE(out.allFinite());
}

TEST(DmdOperator, KeepsNothingFromTheWindowBefore) {
  const Eigen::MatrixXd a = tones(5, 60, 0.99, 1), b = tones(5, 90, 1.0, 2);
  DmdSettings<double> s;
  s.max_rank = 6;
  DmdOperator<double> fresh, reused;
  Eigen::MatrixXd first, again, other;
  ASSERT_EQ(fresh.fit(a, 8, s), Status::kOk);
  ASSERT_EQ(fresh.forecast(12, first), Status::kOk);
  ASSERT_EQ(reused.fit(b, 20, s), Status::kOk);  // another size and delay count first
  ASSERT_EQ(reused.forecast(25, other), Status::kOk);
  ASSERT_EQ(reused.fit(a, 8, s), Status::kOk);
  ASSERT_EQ(reused.forecast(12, again), Status::kOk);
  EXPECT_EQ(first, again);  // bit for bit
}

TEST(DmdOperator, FloatForecastsCenteredMotion) {
  // Float on centred data (the Gram squares the condition number: uncentred float is not for
  // this path, as the header says): within 1e-3 of the double reference.
  Eigen::MatrixXd w = tones(6, 80);
  w.colwise() -= w.rowwise().mean();
  DmdSettings<double> sd;
  sd.max_rank = 6;
  DmdSettings<float> sf;
  sf.max_rank = 6;
  DmdOperator<float> op;
  ASSERT_EQ(op.fit(w.cast<float>(), 12, sf), Status::kOk);
  Eigen::MatrixXf out;
  ASSERT_EQ(op.forecast(20, out), Status::kOk);
  EXPECT_LT(relative(out.cast<double>(), reference_forecast(w, 12, sd, 20)), 1e-3);
}

TEST(DmdModel, NewestFramesAreTheNewestBlocksOfTheirColumns) {
  const Eigen::MatrixXd w = tones(4, 60);
  DmdModel<double> model;
  DmdSettings<double> s;
  s.amplitudes = AmplitudeFit::kNewestColumn;  // negative powers for the early columns
  ASSERT_EQ(takens::fit_dmd(w, 10, s, model), Status::kOk);
  const Eigen::MatrixXd frames = model.newest_frames(3, 60);
  for (int k = 0; k < 60; ++k)
    EXPECT_LT((frames.col(k) - model.newest_frame_of_column(3 + k)).norm(),
              1e-10 * frames.col(k).norm())
        << "column " << 3 + k;
}

}  // namespace
