// Batch DMDd by the method of snapshots: the same model as fit_dmd(), from small Gram matrices.
//
// Every quantity exact DMD needs is an inner product of delay vectors, and an inner product of
// two delay vectors is a sum of inner products of frames: (H^T H)_ij = sum_k <x_{i+k}, x_{j+k}>.
// So this path computes the band of the frame Gram x_a . x_b (|a - b| < c, c = n - d columns),
// sums its diagonals into the c x c Gram of H, and does the rest in c x c: the eigen-
// decomposition of X^T X gives V and S^2, S~ = S^-1 V^T X^T Y V S^-1, the amplitudes come from
// the normal equations of B = Y V S^-1 (B^T B b = B^T x~), and only the newest block of the
// modes, Y_newest V S^-1 W L^-1 (m x r), is formed. Cost O(n c m + c^2 d + c^3) against
// fit_dmd's O((d+1) m c^2). The rank cut, the eigen step and the clamp are fit_dmd()'s
// (dmd.hpp, namespace detail).
//
// What it costs in accuracy: the Gram squares the condition number, so singular values below
// about sqrt(eps) s_max are noise. In double on Human3.6M windows (smallest singular values
// around 3e-5 s_max) the forecasts agree with fit_dmd() to about 1e-7 relative; use fit_dmd()
// where the tiniest singular values matter (Table 3's reconstructions), and never this in float
// on uncentred data.
#pragma once

#include "takens/batch/dmd.hpp"

#include <Eigen/Cholesky>

namespace takens {

template <typename Scalar, typename Derived>
Status fit_dmd_snapshots(const Eigen::MatrixBase<Derived>& window, int delays,
                         const DmdSettings<Scalar>& options, DmdModel<Scalar>& model) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Complex = std::complex<Scalar>;
  using ComplexMatrix = typename DmdModel<Scalar>::ComplexMatrix;
  using ComplexVector = typename DmdModel<Scalar>::ComplexVector;

  model = DmdModel<Scalar>{};
  if (const Status st = detail::check_window(window, delays); st != Status::kOk) return st;
  const int n = static_cast<int>(window.cols());
  const int c = delay_columns(n, delays);
  const int m = static_cast<int>(window.rows());
  model.channels = m;
  model.delays = delays;
  model.frames = n;

  const Matrix w = window.template cast<Scalar>();
  const Matrix G = delay_gram(w, delays);

  const int cx = c - 1;
  Eigen::SelfAdjointEigenSolver<Matrix> sym(G.topLeftCorner(cx, cx));
  if (sym.info() != Eigen::Success) return Status::kRankZero;
  // Descending order, as an SVD gives them.
  const Vector s2 = sym.eigenvalues().reverse();
  const Matrix Vall = sym.eigenvectors().rowwise().reverse();
  model.singular = s2.cwiseMax(Scalar(0)).cwiseSqrt();
  // X is (d+1) m x cx, as fit_dmd()'s.
  const int r = detail::rank_cut(model.singular, (delays + 1) * m, cx, options);
  if (r == 0) return Status::kRankZero;

  const Matrix V = Vall.leftCols(r);
  const Vector s_inv = model.singular.head(r).cwiseInverse();
  const Matrix VS = V * s_inv.asDiagonal();  // V S^-1, cx x r
  const Matrix S_tilde = VS.transpose() * G.block(0, 1, cx, cx) * VS;

  ComplexVector lambda;
  ComplexMatrix W;
  const int kept = detail::eigen_step(S_tilde, lambda, W);
  if (kept == 0) return Status::kRankZero;

  // Amplitudes: Theta = B W L^-1 with B = Y V S^-1, so Theta^+ x = L W^-1 B^+ x, and
  // B^+ x = (B^T B)^-1 B^T x with B^T B = VS^T G_YY VS and B^T x = VS^T Y^T x.
  model.anchor = options.amplitudes == AmplitudeFit::kSecondColumn ? 2 : c;
  const Matrix BtB = VS.transpose() * G.block(1, 1, cx, cx) * VS;
  const Vector Btx = VS.transpose() * G.block(1, model.anchor - 1, cx, 1);
  const Vector Bpx = BtB.ldlt().solve(Btx);
  ComplexVector b = W.partialPivLu().solve(Bpx.template cast<Complex>());
  for (int i = 0; i < kept; ++i) b(i) *= lambda(i);
  model.amplitudes = b;

  // Newest block of the modes: Y's newest block is frames d+2..n (0-based d+1..n-1).
  const Matrix Bnewest = w.rightCols(cx) * VS;
  // B_newest W as two real products (B_newest is real): half the work of a complex one.
  ComplexMatrix newest(m, kept);
  newest.real() = Bnewest * W.real();
  newest.imag() = Bnewest * W.imag();
  for (int i = 0; i < kept; ++i) newest.col(i) /= lambda(i);

  if (options.clamp_unstable) detail::clamp_unstable<Scalar>(lambda);

  model.eigenvalues = std::move(lambda);
  model.newest_modes = std::move(newest);
  model.rank = kept;
  return Status::kOk;
}

}  // namespace takens
