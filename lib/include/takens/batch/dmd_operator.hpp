// SPDX-License-Identifier: Apache-2.0
// Batch DMDd in operator form: fit_dmd_snapshots()'s model and forecasts, without the
// eigendecomposition, in buffers kept from one window to the next.
//
// Exact DMD's forecast of model column j is Theta L^(j - a) b, with Theta = B W L^-1 (B = Y V
// S^-1), b = L W^-1 B^+ x~_a, and S~ = W L W^-1. The eigenvectors cancel:
//   Theta L^(j - a) b = B W L^(j - a) W^-1 B^+ x~_a = B S~^(j - a) z,   z = B^+ x~_a,
// so a forecast is the r x r real operator S~ applied to an r-vector, mapped out by the newest
// block of B (m x r). Paper Algorithm 1 and this give the same numbers in exact arithmetic; in
// floating point this one skips the nonsymmetric eigensolver (the costliest step of a fit at
// r ~ 20), the complex products, and W^-1, which is ill-conditioned where two modes nearly
// coincide. Eigenvalues are computed only to clamp (settings.clamp_unstable): S~ is then
// rebuilt as W L' W^-1 from the clamped L'. The quantities (the Gram of the delay matrix, its
// eigenvectors V and S^2, the rank cut) are the method of snapshots'; fit_dmd_snapshots() is
// project() plus the eigenpairs. So is the accuracy caveat: singular values below about
// sqrt(eps) s_max are noise (eval falls back to fit_dmd's SVD there).
//
// Cost per window: the band of frame inner products and the Gram, O(n c m + c^2 d); a symmetric
// eigensolver on (c-1) x (c-1); O(c^2 r) for S~ and B^T B; per forecast frame r^2 + m r. Its
// buffers grow to a window's size once; after that a window of that size and rank costs one
// allocation, the c-1 scalars Eigen's SelfAdjointEigenSolver takes to form its Q
// (tests/core/test_no_alloc.cpp), and the clamp path a few more (Eigen's EigenSolver).
// Not thread-safe: one DmdOperator per thread.
#pragma once

#include "takens/batch/dmd.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace takens {

template <typename Scalar>
class DmdOperator {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  // Fits the window (m x n, one frame per column) with `delays` delays: project(), then the
  // clamp when the settings ask for it, then S~^(c - a) z, the newest column's coordinates, from
  // which forecasts start. Statuses as fit_dmd_snapshots(): kWindowTooShort, kBadArgument,
  // kNonFiniteInput, kRankZero (no singular value passes the tolerance, S~ = 0, or, clamping, the
  // eigensolver failed). After a failure rank() is 0 and forecast() refuses.
  template <typename Derived>
  Status fit(const Eigen::MatrixBase<Derived>& window, int delays,
             const DmdSettings<Scalar>& settings) {
    if (const Status st = project(window, delays, settings); st != Status::kOk) return st;
    if (settings.clamp_unstable && !clamp()) {
      rank_ = 0;
      return Status::kRankZero;
    }
    for (int k = 0; k < columns_ - anchor_; ++k) {
      rhs_.noalias() = propagator_ * state_;
      state_.swap(rhs_);
    }
    forecastable_ = true;
    return Status::kOk;
  }

  // The projection alone, what fit_dmd_snapshots() takes its eigenpairs from: S~ (unclamped),
  // z = B^+ x~_a in coordinates(), the newest block of B in newest_block(), the singular values
  // and the rank. forecast() refuses until fit(). Statuses as fit().
  template <typename Derived>
  Status project(const Eigen::MatrixBase<Derived>& window, int delays,
                 const DmdSettings<Scalar>& settings) {
    rank_ = 0;
    forecastable_ = false;
    if (const Status st = detail::check_window(window, delays); st != Status::kOk) return st;
    // A reference: for the same Scalar cast() is the window itself (auto would copy it).
    const auto& w = window.template cast<Scalar>();
    const int n = static_cast<int>(window.cols());
    const int c = delay_columns(n, delays);
    const int cx = c - 1;
    channels_ = static_cast<int>(window.rows());
    columns_ = c;
    anchor_ = settings.amplitudes == AmplitudeFit::kSecondColumn ? 2 : c;
    delay_gram(w, delays, band_, gram_);

    symmetric_.compute(gram_.topLeftCorner(cx, cx));
    if (symmetric_.info() != Eigen::Success) return Status::kRankZero;
    // Descending, as an SVD gives them.
    singular_ = symmetric_.eigenvalues().reverse().cwiseMax(Scalar(0)).cwiseSqrt();
    const int r = detail::rank_cut(singular_, (delays + 1) * channels_, cx, settings);
    if (r == 0) return Status::kRankZero;

    // V S^-1 (cx x r), columns in descending order of s.
    vs_.resize(cx, r);
    for (int i = 0; i < r; ++i)
      vs_.col(i) = symmetric_.eigenvectors().col(cx - 1 - i) / singular_(i);
    // S~ = VS^T X^T Y VS, B^T B = VS^T Y^T Y VS, B^T x~_a = VS^T Y^T x~_a (Gram blocks).
    product_.resize(cx, r);
    product_.noalias() = gram_.block(0, 1, cx, cx) * vs_;
    propagator_.resize(r, r);
    propagator_.noalias() = vs_.transpose() * product_;
    if (propagator_.isZero(Scalar(0))) return Status::kRankZero;
    product_.noalias() = gram_.block(1, 1, cx, cx) * vs_;
    normal_.resize(r, r);
    normal_.noalias() = vs_.transpose() * product_;
    rhs_.resize(r);
    rhs_.noalias() = vs_.transpose() * gram_.block(1, anchor_ - 1, cx, 1);
    normal_factor_.compute(normal_);
    state_.resize(r);
    state_ = normal_factor_.solve(rhs_);  // z = B^+ x~_a
    // The newest block of B = Y V S^-1: Y's newest block is frames d+2..n.
    newest_.resize(channels_, r);
    newest_.noalias() = w.rightCols(cx) * vs_;
    rank_ = r;
    return Status::kOk;
  }

  // Frames n+1 .. n+horizon of the last window fitted, into `out` (m x horizon). kNotReady when
  // no fit succeeded, kBadArgument for horizon < 1.
  Status forecast(int horizon, Matrix& out) {
    if (!forecastable_) return Status::kNotReady;
    if (horizon < 1) return Status::kBadArgument;
    states_.resize(rank_, horizon);
    states_.col(0).noalias() = propagator_ * state_;
    for (int h = 1; h < horizon; ++h) states_.col(h).noalias() = propagator_ * states_.col(h - 1);
    out.resize(channels_, horizon);
    out.noalias() = newest_ * states_;
    return Status::kOk;
  }

  int rank() const { return rank_; }
  // All singular values of X (descending) of the last fit that got as far as the Gram.
  const Vector& singular() const { return singular_; }
  // S~ (r x r) of the last successful fit, clamped when the settings asked for it (project():
  // as projected).
  const Matrix& propagator() const { return propagator_; }
  // r: z = B^+ x~_a after project(), S~^(c - a) z (the newest column's) after fit().
  const Vector& coordinates() const { return state_; }
  // m x r: the newest block of B = Y V S^-1.
  const Matrix& newest_block() const { return newest_; }

 private:
  // S~ = W L' W^-1 with the eigenvalues outside the unit circle scaled onto it; false when the
  // eigensolver fails. Conjugate pairs stay conjugate, so the rebuilt S~ is real up to rounding.
  bool clamp() {
    using Complex = std::complex<Scalar>;
    using ComplexMatrix = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic>;
    eigen_.compute(propagator_, true);
    if (eigen_.info() != Eigen::Success) return false;
    auto lambda = eigen_.eigenvalues();
    if ((lambda.cwiseAbs().array() <= Scalar(1)).all()) return true;
    detail::clamp_unstable<Scalar>(lambda);
    const ComplexMatrix W = eigen_.eigenvectors();
    const ComplexMatrix WL = W * lambda.asDiagonal();
    // X W = W L'  <=>  W^T X^T = (W L')^T.
    propagator_ = W.transpose().partialPivLu().solve(WL.transpose()).transpose().real();
    return propagator_.allFinite();
  }

  int rank_ = 0;
  bool forecastable_ = false;
  int channels_ = 0, columns_ = 0, anchor_ = 0;  // m, c = n - d, a
  Matrix band_, gram_;
  Eigen::SelfAdjointEigenSolver<Matrix> symmetric_;
  Eigen::EigenSolver<Matrix> eigen_;
  Vector singular_;
  Matrix vs_, product_, propagator_, normal_, newest_, states_;
  Eigen::LDLT<Matrix> normal_factor_;
  Vector rhs_, state_;
};

}  // namespace takens
