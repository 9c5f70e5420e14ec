// SPDX-License-Identifier: Apache-2.0
#include "takens/batch/robust_dmdd.hpp"

#include "takens/batch/baselines.hpp"
#include "takens/batch/dmd.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace {

using takens::RobustDmddInfo;
using takens::RobustDmddSettings;
using takens::Status;
using Matrix = Eigen::MatrixXd;

// Three channels: a gravity-like offset, two sinusoids (periods 25 and 9.5 frames) mixed
// differently per channel, amplitude growing by `growth` per frame, plus white noise.
Matrix gait_like(int frames, double growth, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  Matrix w(3, frames);
  for (int k = 0; k < frames; ++k) {
    const double a = std::pow(growth, k);
    const double s1 = std::sin(2 * M_PI * k / 25.0), s2 = std::cos(2 * M_PI * k / 9.5 + 0.4);
    w(0, k) = 9.81 + a * (1.0 * s1 + 0.3 * s2) + g(rng);
    w(1, k) = -1.5 + a * (0.5 * s1 - 0.8 * s2) + g(rng);
    w(2, k) = 3.0 + a * (-0.2 * s1 + 1.1 * s2) + g(rng);
  }
  return w;
}

// A plain reference: the explicit delay matrix of the differences, the forward-backward ridge
// solution by SVD of the stacked rows,
// the companion's eigenvalues clamped, the modal forecast, bagged and integrated.
Matrix reference(const Matrix& w, int delays, int horizon, double ridge) {
  const int n = static_cast<int>(w.cols()), m = static_cast<int>(w.rows());
  const Matrix u = w.rightCols(n - 1) - w.leftCols(n - 1);
  const int N = n - 1, c = n - delays;
  Matrix velocity = Matrix::Zero(m, horizon);
  const int cols[3] = {(c + 1) / 2, c, (3 * c + 1) / 2};
  for (int ci : cols) {
    const int d = N - ci, p = ci - 1;
    Matrix H((d + 1) * m, ci);
    for (int j = 0; j < ci; ++j)
      for (int l = 0; l <= d; ++l) H.block(l * m, j, m, 1) = u.col(j + l);
    // Forward rows: h_{c-1} from h_0..h_{p-1}; backward rows: h_0 from h_{c-1}, .., h_1.
    Matrix X(2 * H.rows(), p);
    Eigen::VectorXd target(2 * H.rows());
    X.topRows(H.rows()) = H.leftCols(p);
    for (int i = 0; i < p; ++i) X.bottomRows(H.rows()).col(i) = H.col(ci - 1 - i);
    target << H.col(p), H.col(0);
    Eigen::JacobiSVD<Matrix> svd(X, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Eigen::VectorXd s = svd.singularValues();
    const double a = ridge * s.squaredNorm() / p;
    const Eigen::VectorXd f = s.cwiseQuotient((s.array().square() + a).matrix());
    const Eigen::VectorXd k = svd.matrixV() * f.cwiseProduct(svd.matrixU().transpose() * target);
    Matrix C = Matrix::Zero(p, p);
    for (int i = 0; i + 1 < p; ++i) C(i + 1, i) = 1;
    C.col(p - 1) = k;
    Eigen::EigenSolver<Matrix> eig(C);
    Eigen::VectorXcd lambda = eig.eigenvalues();
    for (int i = 0; i < p; ++i)
      if (std::abs(lambda(i)) > 1) lambda(i) /= std::abs(lambda(i));
    const Eigen::MatrixXcd W = eig.eigenvectors();
    const Eigen::MatrixXcd Winv = W.inverse();
    const Eigen::MatrixXcd Z = u.rightCols(p).cast<std::complex<double>>() * W;
    for (int h = 1; h <= horizon; ++h) {
      Eigen::VectorXcd coeff(p);
      for (int i = 0; i < p; ++i) coeff(i) = std::pow(lambda(i), h) * Winv(i, p - 1);
      velocity.col(h - 1) += (Z * coeff).real() / 3.0;
    }
  }
  Matrix out(m, horizon);
  Eigen::VectorXd x = w.col(n - 1);
  for (int h = 0; h < horizon; ++h) out.col(h) = x += velocity.col(h);
  return out;
}

TEST(RobustDmdd, MatchesThePlainReference) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Matrix w = gait_like(120, 1.004, 0.2, seed);  // growing: some roots get clamped
    Matrix out;
    RobustDmddSettings<double> o;
    o.delays = 90;
    RobustDmddInfo info;
    ASSERT_EQ(takens::forecast_robust_dmdd(w, 25, o, out, &info), Status::kOk);
    EXPECT_EQ(info.models, 3);
    EXPECT_FALSE(info.held);
    const Matrix ref = reference(w, 90, 25, 1e-3);
    const Matrix zoh = takens::forecast_zero_order_hold(w, 25);
    EXPECT_LT((out - ref).norm(), 1e-8 * (ref - zoh).norm()) << "seed " << seed;
  }
}

TEST(RobustDmdd, ContinuesANoiselessOscillationAndItsOffset) {
  const Matrix all = gait_like(160, 1.0, 0.0, 1);
  const Matrix w = all.leftCols(120);
  Matrix out;
  RobustDmddSettings<double> o;
  o.delays = 90;
  o.ridge = 1e-9;  // almost plain least squares: the model is then exact
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 40, o, out), Status::kOk);
  EXPECT_LT((out - all.rightCols(40)).cwiseAbs().maxCoeff(), 1e-4);
  // The default ridge biases it only slightly, and it stays far better than holding.
  o.ridge = 1e-3;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 40, o, out), Status::kOk);
  const Matrix zoh = takens::forecast_zero_order_hold(w, 40);
  EXPECT_LT((out - all.rightCols(40)).squaredNorm(), 1e-2 * (zoh - all.rightCols(40)).squaredNorm());
}

TEST(RobustDmdd, ClampingKeepsAGrowingOscillationBounded) {
  // 3 % growth per frame: the paper's model (unclamped, frames) follows the growth out.
  const Matrix w = gait_like(120, 1.03, 0.0, 1);
  const double span = (w.rowwise().maxCoeff() - w.rowwise().minCoeff()).maxCoeff();
  RobustDmddSettings<double> o;
  o.delays = 90;
  RobustDmddInfo info;
  Matrix out;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 100, o, out, &info), Status::kOk);
  EXPECT_GE(info.clamped_models, 1);
  const double reach = (out.colwise() - w.col(119)).cwiseAbs().maxCoeff();
  EXPECT_LT(reach, 3 * span);
  // The forward fit alone follows the growth out; the clamp is what bounds it.
  o.forward_backward = false;
  o.clamp_unstable = false;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 100, o, out, &info), Status::kOk);
  EXPECT_EQ(info.clamped_models, 0);
  EXPECT_GT((out.colwise() - w.col(119)).cwiseAbs().maxCoeff(), 10 * span);
  o.clamp_unstable = true;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 100, o, out, &info), Status::kOk);
  EXPECT_GE(info.clamped_models, 1);
  EXPECT_LT((out.colwise() - w.col(119)).cwiseAbs().maxCoeff(), 3 * span);
}

TEST(RobustDmdd, ConstantWindowIsHeldExactly) {
  Matrix w(4, 50);
  for (int k = 0; k < 50; ++k) w.col(k) << 9.81, -1.0, 0.0, 1e3;
  RobustDmddSettings<double> o;
  o.delays = 30;
  Matrix out;
  RobustDmddInfo info;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 10, o, out, &info), Status::kOk);
  EXPECT_FALSE(info.held);  // a zero model of the differences, not a fallback
  EXPECT_EQ(out, w.col(49).replicate(1, 10));
}

TEST(RobustDmdd, RampKeepsItsVelocity) {
  // Constant velocity with a little noise: the forecast must beat holding by far.
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 0.01);
  Matrix all(2, 140);
  for (int k = 0; k < 140; ++k) all.col(k) << 0.5 * k + g(rng), 100 - 0.25 * k + g(rng);
  const Matrix w = all.leftCols(100);
  RobustDmddSettings<double> o;
  o.delays = 60;
  Matrix out;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 40, o, out), Status::kOk);
  const Matrix truth = all.rightCols(40);
  EXPECT_LT((out - truth).squaredNorm(),
            0.01 * (takens::forecast_zero_order_hold(w, 40) - truth).squaredNorm());
}

TEST(RobustDmdd, NoiseAloneStaysNearTheLastFrame) {
  // White noise has nothing to forecast: the forecast stays within the noise's range of the
  // last frame (the paper's model on noise can run away; this one is pulled to the hold).
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Matrix w(9, 200);
    for (int k = 0; k < 200; ++k)
      for (int i = 0; i < 9; ++i) w(i, k) = g(rng);
    RobustDmddSettings<double> o;
    o.delays = 160;
    Matrix out;
    ASSERT_EQ(takens::forecast_robust_dmdd(w, 40, o, out), Status::kOk);
    EXPECT_LT((out.colwise() - w.col(199)).cwiseAbs().maxCoeff(), 8.0) << "trial " << trial;
  }
}

TEST(RobustDmdd, PaperModeWithoutRegularisationIsTheAR) {
  // differences, forward-backward, ridge, clamp and bag off: the paper's DMDd with newest-column
  // amplitudes.
  const Matrix w = gait_like(100, 0.995, 0.05, 5);
  RobustDmddSettings<double> o;
  o.delays = 70;
  o.ridge = 0;
  o.clamp_unstable = false;
  o.bag = false;
  o.differences = false;
  o.forward_backward = false;
  Matrix out;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 20, o, out), Status::kOk);
  takens::DmdSettings<double> dopt;
  dopt.amplitudes = takens::AmplitudeFit::kNewestColumn;
  takens::DmdModel<double> model;
  ASSERT_EQ(takens::fit_dmd(w, 70, dopt, model), Status::kOk);
  ASSERT_EQ(model.rank, 29);  // full column rank: the companion form holds
  const Matrix paper = takens::forecast(model, 20);
  EXPECT_LT((out - paper).norm(), 1e-7 * paper.norm());
}

TEST(RobustDmdd, DoesNotDependOnTheOrigin) {
  // Moving every frame by a constant (another room, another gravity axis or sensor bias) moves
  // the forecast by the same constant; the paper's model on levels has no intercept and does not.
  const Matrix w = gait_like(200, 1.0, 0.3, 4);
  Eigen::VectorXd offset(3);
  offset << 3000.0, -250.0, 40.0;
  const Matrix shifted = w.colwise() + offset;
  RobustDmddSettings<double> o;
  o.delays = 160;
  Matrix a, b;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 40, o, a), Status::kOk);
  ASSERT_EQ(takens::forecast_robust_dmdd(shifted, 40, o, b), Status::kOk);
  const Matrix zoh = takens::forecast_zero_order_hold(w, 40);
  EXPECT_LT(((b.colwise() - offset) - a).norm(), 1e-9 * (a - zoh).norm());
  o.differences = false;
  o.forward_backward = false;
  o.ridge = 0;
  o.clamp_unstable = false;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 40, o, a), Status::kOk);
  ASSERT_EQ(takens::forecast_robust_dmdd(shifted, 40, o, b), Status::kOk);
  EXPECT_GT(((b.colwise() - offset) - a).norm(), 1e-3 * (a - zoh).norm());
}

TEST(RobustDmdd, IsOneScalarFilterOfTheLastFrames) {
  const Matrix w = gait_like(200, 1.0, 0.3, 6);
  RobustDmddSettings<double> o;
  o.delays = 160;  // c = 40: models of 19, 39 and 59 coefficients, so 60 frames on differences
  Matrix filter, out;
  ASSERT_EQ(takens::robust_dmdd_filter(w, 40, o, filter), Status::kOk);
  ASSERT_EQ(filter.rows(), 40);
  ASSERT_EQ(filter.cols(), 60);
  // Every row sums to one: a constant frame is forecast as itself.
  EXPECT_LT((filter.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-9);
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 40, o, out), Status::kOk);
  EXPECT_LT((out - w.rightCols(60) * filter.transpose()).norm(), 1e-12 * out.norm());
  // Each channel alone gets the same forecast from the same filter.
  EXPECT_LT((out.row(1) - w.row(1).tail(60) * filter.transpose()).norm(), 1e-12 * out.norm());
}

TEST(RobustDmdd, FloatAgreesWithDouble) {
  const Matrix w = gait_like(200, 1.0, 0.3, 9);
  RobustDmddSettings<double> od;
  od.delays = 160;
  RobustDmddSettings<float> of;
  of.delays = 160;
  Matrix outd;
  Eigen::MatrixXf outf;
  ASSERT_EQ(takens::forecast_robust_dmdd(w, 40, od, outd), Status::kOk);
  ASSERT_EQ(takens::forecast_robust_dmdd(Eigen::MatrixXf(w.cast<float>()), 40, of, outf), Status::kOk);
  const Matrix zoh = takens::forecast_zero_order_hold(w, 40);
  EXPECT_LT((outf.cast<double>() - outd).norm(), 1e-3 * (outd - zoh).norm());
}

TEST(RobustDmdd, RejectsBadInput) {
  Matrix w = gait_like(50, 1.0, 0.1, 1);
  RobustDmddSettings<double> o;
  o.delays = 48;
  Matrix out;
  EXPECT_EQ(takens::forecast_robust_dmdd(w, 5, o, out), Status::kWindowTooShort);
  o.delays = 30;
  EXPECT_EQ(takens::forecast_robust_dmdd(w, 0, o, out), Status::kBadArgument);
  o.delays = 0;
  EXPECT_EQ(takens::forecast_robust_dmdd(w, 5, o, out), Status::kBadArgument);
  o.delays = 30;
  w(1, 20) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(takens::forecast_robust_dmdd(w, 5, o, out), Status::kNonFiniteInput);
  EXPECT_EQ(takens::forecast_robust_dmdd(Matrix(0, 0), 5, o, out), Status::kBadArgument);
}

}  // namespace
