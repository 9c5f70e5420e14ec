// SPDX-License-Identifier: Apache-2.0
#include "takens/batch/dmd.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <random>

namespace {

using takens::DmdModel;
using takens::DmdSettings;
using takens::Status;

// Two channels carrying a sum of damped sinusoids x_k = sum_i Re(c_i z_i^k).
Eigen::MatrixXd damped_sinusoids(int frames, const std::vector<std::complex<double>>& z) {
  Eigen::MatrixXd w(2, frames);
  for (int k = 0; k < frames; ++k) {
    double a = 0, b = 0;
    for (std::size_t i = 0; i < z.size(); ++i) {
      const std::complex<double> p = std::pow(z[i], k);
      a += (p * std::complex<double>(1.0 + double(i), 0.5)).real();
      b += (p * std::complex<double>(0.3, -1.0 + double(i))).real();
    }
    w(0, k) = a;
    w(1, k) = b;
  }
  return w;
}

TEST(Dmd, RecoversEigenvaluesOfDampedSinusoids) {
  const std::vector<std::complex<double>> z = {std::polar(0.99, 0.3), std::polar(0.97, 0.8),
                                               std::polar(1.0, 1.7)};
  const Eigen::MatrixXd w = damped_sinusoids(60, z);
  DmdModel<double> model;
  ASSERT_EQ(takens::fit_dmd(w, 5, DmdSettings<double>{}, model), Status::kOk);
  // Real signals: each z_i comes with its conjugate.
  ASSERT_EQ(model.rank, 6);
  for (const auto& zi : z) {
    for (const auto& target : {zi, std::conj(zi)}) {
      double best = 1e9;
      for (int i = 0; i < model.rank; ++i)
        best = std::min(best, std::abs(model.eigenvalues(i) - target));
      EXPECT_LT(best, 1e-10) << "eigenvalue " << target;
    }
  }
}

TEST(Dmd, ForecastsAKnownLinearSystem) {
  // x_{k+1} = A x_k with A a rotation-and-damping in 3-D: DMD without delays is exact.
  Eigen::Matrix3d a;
  const double c = std::cos(0.2), s = std::sin(0.2);
  a << 0.99 * c, -0.99 * s, 0, 0.99 * s, 0.99 * c, 0, 0, 0, 0.95;
  Eigen::MatrixXd w(3, 40);
  w.col(0) << 1.0, -0.5, 2.0;
  for (int k = 1; k < 40; ++k) w.col(k) = a * w.col(k - 1);
  DmdModel<double> model;
  ASSERT_EQ(takens::fit_dmd(w.leftCols(30), 0, DmdSettings<double>{}, model), Status::kOk);
  const Eigen::MatrixXd f = takens::forecast(model, 10);
  EXPECT_LT((f - w.middleCols(30, 10)).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Dmd, DelaysMakeAScalarOscillatorForecastable) {
  // One channel, a single sinusoid: without delays DMD has one eigenvalue and cannot
  // oscillate; with one delay it recovers the rotation exactly.
  Eigen::MatrixXd w(1, 80);
  for (int k = 0; k < 80; ++k) w(0, k) = std::sin(0.25 * k + 0.4);
  DmdModel<double> model;
  ASSERT_EQ(takens::fit_dmd(w.leftCols(50), 1, DmdSettings<double>{}, model), Status::kOk);
  EXPECT_EQ(model.rank, 2);
  const Eigen::MatrixXd f = takens::forecast(model, 30);
  EXPECT_LT((f - w.middleCols(50, 30)).cwiseAbs().maxCoeff(), 1e-10);
  // The same with the amplitudes fitted on the newest column.
  DmdSettings<double> newest;
  newest.amplitudes = takens::AmplitudeFit::kNewestColumn;
  ASSERT_EQ(takens::fit_dmd(w.leftCols(50), 1, newest, model), Status::kOk);
  EXPECT_LT((takens::forecast(model, 30) - w.middleCols(50, 30)).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Dmd, ReconstructionIsExactWhenTheDelayMatrixIsWide) {
  // Theory: with c - 1 <= rank of the delay space, Y lies in the span of the modes and the
  // window is reproduced exactly. Random data, m = 4, n = 20, d = 10: 44 rows, 9 columns.
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  Eigen::MatrixXd w(4, 20);
  for (int i = 0; i < w.size(); ++i) w.data()[i] = g(rng);
  DmdModel<double> model;
  ASSERT_EQ(takens::fit_dmd(w, 10, DmdSettings<double>{}, model), Status::kOk);
  const Eigen::MatrixXd rec = takens::reconstruct(model);
  EXPECT_LT((rec - w.rightCols(19)).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(Dmd, WithoutDelaysATallWindowIsNotReproduced) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  Eigen::MatrixXd w(3, 30);
  for (int i = 0; i < w.size(); ++i) w.data()[i] = g(rng);
  DmdModel<double> model;
  ASSERT_EQ(takens::fit_dmd(w, 0, DmdSettings<double>{}, model), Status::kOk);
  EXPECT_GT((takens::reconstruct(model) - w.rightCols(29)).squaredNorm() / 87.0, 1e-2);
}

TEST(Dmd, FixedRankAndClamping) {
  const std::vector<std::complex<double>> z = {std::polar(1.05, 0.3), std::polar(0.9, 0.9)};
  const Eigen::MatrixXd w = damped_sinusoids(40, z);
  DmdSettings<double> o;
  o.max_rank = 2;
  DmdModel<double> model;
  ASSERT_EQ(takens::fit_dmd(w, 4, o, model), Status::kOk);
  EXPECT_EQ(model.rank, 2);
  o.max_rank = 0;
  o.clamp_unstable = true;
  ASSERT_EQ(takens::fit_dmd(w, 4, o, model), Status::kOk);
  for (int i = 0; i < model.rank; ++i) EXPECT_LE(std::abs(model.eigenvalues(i)), 1.0 + 1e-12);
  EXPECT_TRUE(takens::forecast(model, 200).allFinite());
}

TEST(Dmd, RejectsBadInput) {
  DmdModel<double> model;
  Eigen::MatrixXd w = Eigen::MatrixXd::Random(3, 10);
  EXPECT_EQ(takens::fit_dmd(w, 8, DmdSettings<double>{}, model), Status::kWindowTooShort);
  EXPECT_EQ(takens::fit_dmd(w, -1, DmdSettings<double>{}, model), Status::kBadArgument);
  EXPECT_EQ(takens::fit_dmd(Eigen::MatrixXd(0, 0), 0, DmdSettings<double>{}, model),
            Status::kBadArgument);
  w(1, 4) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(takens::fit_dmd(w, 2, DmdSettings<double>{}, model), Status::kNonFiniteInput);
  EXPECT_EQ(takens::fit_dmd(Eigen::MatrixXd::Zero(3, 10), 2, DmdSettings<double>{}, model),
            Status::kRankZero);
}

TEST(Dmd, FloatAgreesWithDoubleOnAWellConditionedSignal) {
  Eigen::MatrixXd w(2, 60);
  for (int k = 0; k < 60; ++k) {
    w(0, k) = std::sin(0.2 * k) + 0.5 * std::cos(0.05 * k);
    w(1, k) = std::cos(0.2 * k);
  }
  DmdModel<double> md;
  DmdModel<float> mf;
  DmdSettings<float> of;
  of.rank_tolerance = 1e-4f;
  DmdSettings<double> od;
  od.rank_tolerance = 1e-4;
  ASSERT_EQ(takens::fit_dmd(w, 6, od, md), Status::kOk);
  ASSERT_EQ(takens::fit_dmd(w.cast<float>(), 6, of, mf), Status::kOk);
  const Eigen::MatrixXd fd = takens::forecast(md, 10);
  const Eigen::MatrixXd ff = takens::forecast(mf, 10).cast<double>();
  EXPECT_LT((fd - ff).cwiseAbs().maxCoeff(), 1e-3);
}

}  // namespace
