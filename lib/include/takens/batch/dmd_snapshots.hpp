// SPDX-License-Identifier: Apache-2.0
// Batch DMDd by the method of snapshots: the same model as fit_dmd(), from small Gram matrices.
//
// Every quantity exact DMD needs is an inner product of delay vectors, and an inner product of
// two delay vectors is a sum of inner products of frames: (H^T H)_ij = sum_k <x_{i+k}, x_{j+k}>.
// So this path computes the band of the frame Gram x_a . x_b (|a - b| < c, c = n - d columns),
// sums its diagonals into the c x c Gram of H, and does the rest in c x c: the eigen-
// decomposition of X^T X gives V and S^2, S~ = S^-1 V^T X^T Y V S^-1, the amplitudes come from
// the normal equations of B = Y V S^-1 (B^T B b = B^T x~), and only the newest block of the
// modes, Y_newest V S^-1 W L^-1 (m x r), is formed. Cost O(n c m + c^2 d + c^3) against
// fit_dmd's O((d+1) m c^2). All but the eigenpairs is DmdOperator::project()
// (dmd_operator.hpp); the rank cut, the eigen step and the clamp are fit_dmd()'s (dmd.hpp,
// namespace detail).
//
// What it costs in accuracy: the Gram squares the condition number, so singular values below
// about sqrt(eps) s_max are noise. In double on Human3.6M windows (smallest singular values
// around 3e-5 s_max) the forecasts agree with fit_dmd() to about 1e-7 relative; use fit_dmd()
// where the tiniest singular values matter (Table 3's reconstructions), and never this in float
// on uncentred data.
#pragma once

#include "takens/batch/dmd.hpp"
#include "takens/batch/dmd_operator.hpp"

namespace takens {

template <typename Scalar, typename Derived>
Status fit_dmd_snapshots(const Eigen::MatrixBase<Derived>& window, int delays,
                         const DmdSettings<Scalar>& options, DmdModel<Scalar>& model) {
  using Complex = std::complex<Scalar>;
  using ComplexMatrix = typename DmdModel<Scalar>::ComplexMatrix;
  using ComplexVector = typename DmdModel<Scalar>::ComplexVector;

  model = DmdModel<Scalar>{};
  // The Gram, V, S, the rank cut, S~, z = B^+ x~_a and the newest block of B: DmdOperator's.
  DmdOperator<Scalar> projection;
  const Status st = projection.project(window, delays, options);
  if (st != Status::kOk && st != Status::kRankZero) return st;
  const int m = static_cast<int>(window.rows());
  model.channels = m;
  model.delays = delays;
  model.frames = static_cast<int>(window.cols());
  model.singular = projection.singular();
  if (st != Status::kOk) return st;

  ComplexVector lambda;
  ComplexMatrix W;
  const int kept = detail::eigen_step(projection.propagator(), lambda, W);
  if (kept == 0) return Status::kRankZero;

  // Amplitudes: Theta = B W L^-1 with B = Y V S^-1, so Theta^+ x = L W^-1 B^+ x = L W^-1 z.
  model.anchor = options.amplitudes == AmplitudeFit::kSecondColumn ? 2 : model.columns();
  ComplexVector b = W.partialPivLu().solve(projection.coordinates().template cast<Complex>());
  for (int i = 0; i < kept; ++i) b(i) *= lambda(i);
  model.amplitudes = b;

  // Newest block of the modes, B_newest W L^-1, as two real products (B_newest is real): half
  // the work of a complex one.
  ComplexMatrix newest(m, kept);
  newest.real() = projection.newest_block() * W.real();
  newest.imag() = projection.newest_block() * W.imag();
  for (int i = 0; i < kept; ++i) newest.col(i) /= lambda(i);

  if (options.clamp_unstable) detail::clamp_unstable<Scalar>(lambda);

  model.eigenvalues = std::move(lambda);
  model.newest_modes = std::move(newest);
  model.rank = kept;
  return Status::kOk;
}

}  // namespace takens
