// SPDX-License-Identifier: Apache-2.0
// Batch DMD with delays (DMDd): one window in, one exact-DMD model out, forecasts out.
//
// This is Algorithm 1 of Enes et al. (Sensors 2020, 20, 976) as docs/protocol.md pins it down, kept
// plain so that it is obviously right: it builds the explicit delay matrix H ((d+1) m rows,
// n-d columns), takes the SVD of X = H[:, 0..c-2] (c = n-d), keeps the numerical rank
// r (singular values above max(rows, cols) * eps * s_max unless told otherwise), forms
// S~ = U* Y V S^-1 (Y = H[:, 1..c-1]), its eigenpairs (l_i, w_i) with l_i != 0, the exact modes
// Theta = Y V S^-1 W L^-1 and the amplitudes from the least-squares fit Theta b = x~ of one
// column of H. Column j (1-based) of the model is Theta L^(j - anchor) b.
//
// It is the reference every faster path is checked against, not the thing to run per frame:
// it allocates (Eigen dynamic matrices) and costs O((d+1) m c^2) for the SVD plus the same
// again for the complex least-squares fit. The fixed-memory streaming anticipator lives in
// anticipator.hpp.
#pragma once

#include "takens/batch/delay_embedding.hpp"
#include "takens/defaults.hpp"
#include "takens/status.hpp"

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <cmath>
#include <complex>
#include <limits>

namespace takens {

// Which column of the delay matrix the amplitudes are fitted on.
enum class AmplitudeFit {
  kSecondColumn,  // the paper: a = L^-1 Theta^+ x~_2
  kNewestColumn,  // a' = Theta^+ x~_{n-d}: what a streaming anticipator uses
};

template <typename Scalar>
struct DmdSettings {
  // 0: numerical rank from the tolerance below; k > 0: at most k modes (the k largest
  // singular values that pass the tolerance). The same knob as Anticipator::Settings::max_rank.
  int max_rank = 0;
  // Singular values <= rank_tolerance * s_max are dropped. Negative: max(rows, cols) * eps,
  // numpy's matrix_rank default and docs/protocol.md's (defaults::batch_rank_tolerance).
  Scalar rank_tolerance = Scalar(-1);
  AmplitudeFit amplitudes = AmplitudeFit::kSecondColumn;
  // Scale eigenvalues with |l| > 1 back onto the unit circle. Off for the paper's reproduction.
  bool clamp_unstable = defaults::kPaperClampReproduction;
};

template <typename Scalar>
struct DmdModel {
  using Complex = std::complex<Scalar>;
  using ComplexVector = Eigen::Matrix<Complex, Eigen::Dynamic, 1>;
  using ComplexMatrix = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic>;

  ComplexVector eigenvalues;   // r
  ComplexMatrix modes;         // ((d+1) m) x r, Theta; empty when only the newest block is kept
  ComplexMatrix newest_modes;  // m x r, the newest block of Theta (what forecasts need)
  ComplexVector amplitudes;    // r, b: column `anchor` = Theta b
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> singular;  // all singular values of X, descending
  int channels = 0;                                   // m
  int delays = 0;                                     // d
  int frames = 0;                                     // n, frames in the window
  int anchor = 0;  // 1-based model column the amplitudes were fitted on
  int rank = 0;    // r, modes kept

  int columns() const { return frames - delays; }

  // Column j (1-based) of the model's delay matrix, complex: Theta L^(j - anchor) b.
  ComplexVector column(int j) const {
    ComplexVector coeff(rank);
    for (int i = 0; i < rank; ++i) coeff(i) = amplitudes(i) * power(eigenvalues(i), j - anchor);
    return modes * coeff;
  }

  // Newest block (frame) of column j, real part: the model's frame j + d.
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> newest_frame_of_column(int j) const {
    ComplexVector coeff(rank);
    for (int i = 0; i < rank; ++i) coeff(i) = amplitudes(i) * power(eigenvalues(i), j - anchor);
    return (newest_modes * coeff).real();
  }

  // Newest blocks of columns first .. first + count - 1 (m x count, real part), as
  // newest_frame_of_column() of each, in one product: the powers run from column to column
  // (l^(k+1) = l^k l, the same products power() makes for k >= 0) instead of being taken anew.
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> newest_frames(int first, int count) const {
    ComplexMatrix coeff(rank, count);
    for (int i = 0; i < rank; ++i) {
      Complex p = power(eigenvalues(i), first - anchor);
      for (int k = 0; k < count; ++k, p *= eigenvalues(i)) coeff(i, k) = amplitudes(i) * p;
    }
    // Re(N C) = Re N Re C - Im N Im C: two real products, half the work of the complex one.
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> n_re = newest_modes.real(),
                                                                n_im = newest_modes.imag();
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> out = n_re * coeff.real();
    out.noalias() -= n_im * coeff.imag();
    return out;
  }

 private:
  static Complex power(Complex l, int k) {
    Complex p(1);
    const bool inverse = k < 0;
    for (int i = 0; i < (inverse ? -k : k); ++i) p *= l;
    return inverse ? Complex(1) / p : p;
  }
};

namespace detail {

// The steps fit_dmd() and fit_dmd_snapshots() share.

// kBadArgument (negative delays, empty window), kWindowTooShort (fewer than 3 delay vectors),
// kNonFiniteInput (NaN/inf), else ok.
template <typename Derived>
Status check_window(const Eigen::MatrixBase<Derived>& window, int delays) {
  if (delays < 0 || window.rows() == 0 || window.cols() == 0) return Status::kBadArgument;
  if (delay_columns(static_cast<int>(window.cols()), delays) < 3) return Status::kWindowTooShort;
  if (!window.allFinite()) return Status::kNonFiniteInput;
  return Status::kOk;
}

// The rank cut: how many of the descending singular values pass the tolerance (negative:
// defaults::batch_rank_tolerance(rows, cols) of the rows x cols X), at most max_rank (> 0);
// 0 when none does.
template <typename Scalar>
int rank_cut(const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& singular, long rows, long cols,
             const DmdSettings<Scalar>& options) {
  const Scalar s_max = singular.size() ? singular(0) : Scalar(0);
  const Scalar rel_tol = options.rank_tolerance >= 0
                             ? options.rank_tolerance
                             : defaults::batch_rank_tolerance<Scalar>(rows, cols);
  int r = 0;
  while (r < singular.size() && singular(r) > rel_tol * s_max) ++r;
  if (options.max_rank > 0) r = std::min(r, options.max_rank);
  return s_max > 0 ? r : 0;
}

// The eigen step: eigenpairs (lambda, W) of the r x r S~, those with lambda = 0 left out (a zero
// eigenvalue has no mode Theta_i = Y V S^-1 w_i / l_i). Returns how many are kept (0: none, or
// the eigensolver failed).
template <typename Scalar>
int eigen_step(const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& S_tilde,
               typename DmdModel<Scalar>::ComplexVector& lambda,
               typename DmdModel<Scalar>::ComplexMatrix& W) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  Eigen::EigenSolver<Matrix> eig(S_tilde, true);
  if (eig.info() != Eigen::Success) return 0;
  lambda = eig.eigenvalues();
  W = eig.eigenvectors();
  const int r = static_cast<int>(lambda.size());
  int kept = 0;
  for (int i = 0; i < r; ++i) {
    if (lambda(i) == std::complex<Scalar>(0)) continue;
    lambda(kept) = lambda(i);
    W.col(kept) = W.col(i);
    ++kept;
  }
  if (kept == 0) return 0;
  lambda.conservativeResize(kept);
  W.conservativeResize(Eigen::NoChange, kept);
  return kept;
}

// Eigenvalues with |l| > 1 scaled back onto the unit circle (options.clamp_unstable).
template <typename Scalar>
void clamp_unstable(typename DmdModel<Scalar>::ComplexVector& lambda) {
  for (Eigen::Index i = 0; i < lambda.size(); ++i)
    if (std::abs(lambda(i)) > Scalar(1)) lambda(i) /= std::abs(lambda(i));
}

}  // namespace detail

// Fits the model of `window` (m x n, one frame per column) with `delays` delays.
// Returns kWindowTooShort when n - delays < 3 (X and Y need two columns), kBadArgument for
// negative delays or an empty window, kNonFiniteInput for NaN/inf, kRankZero when no
// singular value passes the tolerance (the model is then left empty).
template <typename Scalar, typename Derived>
Status fit_dmd(const Eigen::MatrixBase<Derived>& window, int delays,
               const DmdSettings<Scalar>& options, DmdModel<Scalar>& model) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Complex = std::complex<Scalar>;
  using ComplexMatrix = typename DmdModel<Scalar>::ComplexMatrix;
  using ComplexVector = typename DmdModel<Scalar>::ComplexVector;

  model = DmdModel<Scalar>{};
  if (const Status st = detail::check_window(window, delays); st != Status::kOk) return st;

  model.channels = static_cast<int>(window.rows());
  model.delays = delays;
  model.frames = static_cast<int>(window.cols());

  Matrix H;
  delay_embed(window.template cast<Scalar>(), delays, H);
  const Eigen::Index c = H.cols();
  const auto X = H.leftCols(c - 1);
  const auto Y = H.rightCols(c - 1);

  Eigen::JacobiSVD<Matrix, Eigen::ColPivHouseholderQRPreconditioner> svd(
      X, Eigen::ComputeThinU | Eigen::ComputeThinV);
  model.singular = svd.singularValues();
  const int r = detail::rank_cut(model.singular, X.rows(), X.cols(), options);
  if (r == 0) return Status::kRankZero;

  const Matrix U = svd.matrixU().leftCols(r);
  const Matrix V = svd.matrixV().leftCols(r);
  const Matrix YVSinv = (Y * V) * model.singular.head(r).cwiseInverse().asDiagonal();
  const Matrix S_tilde = U.transpose() * YVSinv;

  ComplexVector lambda;
  ComplexMatrix W;
  const int kept = detail::eigen_step(S_tilde, lambda, W);
  if (kept == 0) return Status::kRankZero;

  ComplexMatrix theta = YVSinv.template cast<Complex>() * W;
  for (int i = 0; i < kept; ++i) theta.col(i) /= lambda(i);

  // Amplitudes: minimum-norm least squares, as numpy's lstsq (Theta^+ x~).
  model.anchor = options.amplitudes == AmplitudeFit::kSecondColumn ? 2 : static_cast<int>(c);
  const ComplexVector target = H.col(model.anchor - 1).template cast<Complex>();
  model.amplitudes = theta.completeOrthogonalDecomposition().solve(target);

  if (options.clamp_unstable) detail::clamp_unstable<Scalar>(lambda);

  model.eigenvalues = std::move(lambda);
  model.newest_modes = theta.bottomRows(model.channels);
  model.modes = std::move(theta);
  model.rank = kept;
  return Status::kOk;
}

// Frames n+1 .. n+horizon of the window (m x horizon): the newest block of model columns
// n-d+1 .. n-d+horizon.
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> forecast(const DmdModel<Scalar>& model,
                                                               int horizon) {
  return model.newest_frames(model.columns() + 1, horizon);
}

// The model's reconstruction of frames 2..n of the window (m x (n-1)): frames 2..d+2 from the
// blocks of column 2, frames d+3..n from the newest block of columns 3..n-d. Frame 1 belongs
// only to column 1, which Algorithm 1 does not reconstruct. Needs the full modes (fit_dmd's).
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> reconstruct(const DmdModel<Scalar>& model) {
  const int m = model.channels;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> out(m, model.frames - 1);
  const auto second = model.column(2).real().eval();
  for (int k = 0; k <= model.delays; ++k) out.col(k) = second.segment(k * m, m);
  for (int j = 3; j <= model.columns(); ++j)
    out.col(j + model.delays - 2) = model.newest_frame_of_column(j);
  return out;
}

}  // namespace takens
