// SPDX-License-Identifier: Apache-2.0
// Robust DMDd: the paper's DMD with delays made safe for real, noisy accelerometers.
//
// What it is. With its amplitudes fitted on the newest delay vector and X of full column rank,
// DMDd is a scalar AR(p) recurrence on the frames, p = n - d - 1 coefficients shared by every
// channel and fitted by least squares over the d + 1 block rows of the delay matrix (see
// anticipator.hpp). This keeps that model and changes four things, each measured on the real
// Xsens gait logs and on Human3.6M S5 (docs/beyond-the-paper.md, bench/explore/):
//  1. It models the frame differences u_t = x_{t+1} - x_t (n - 1 of them, d - 1 delays, so the
//     same p) and integrates the forecast from the last frame: the constant mode lambda = 1 is
//     exact instead of estimated, and 2. and 3. then pull the forecast towards zero-order hold,
//     never towards zero.
//  2. Forward-backward Tikhonov (ridge) least squares for the AR column: the same k predicts
//     the newest delay vector from the p before it and the oldest from the p after it (time
//     reversed; Marple's modified covariance method, the idea of fbDMD against noise bias):
//     k = (G_f + G_b + a I)^-1 (g_f + g_b), a = ridge * trace(G_f + G_b) / p, a fixed fraction
//     of the mean squared singular value. Both halves come from the same Gram of H.
//  3. Companion eigenvalues with |lambda| > 1 are moved onto the unit circle (on differences a
//     drift is one root at 1, so this no longer breaks a linear trend as it does on levels).
//  4. Bagging over embeddings: the velocity forecasts of the models with round(c/2), c and
//     round(3c/2) delay vectors (c = n - d, the paper's count) are averaged.
// Everything is linear in the window except the clamp, and every model is a DMDd whose
// eigenvalues and modes can be read off the companion matrix.
//
// The whole forecast is one scalar filter of the last L frames (L = the largest p + 1), the same
// for every channel: robust_dmdd_filter() returns it (horizon x L), forecast_robust_dmdd()
// applies it.
//
// What it costs. Per model (c' columns, p = c' - 1): the delay Gram by the method of snapshots
// O((n - 1) c' m + c'^2 d), an LDLT of p x p (p^3 / 3), the companion's eigenvalues (~10 p^3),
// its scalar response O(p^2 h) (the recurrence on the p unit states) or, only when a root is
// outside the unit circle, its eigenvectors and the modal response (O(p^3 + p^2 h)); then one
// m x L x h product for the forecast. The three models cost about (1/8 + 1 + 27/8) = 4.5 times
// the p^3 work of one DMDd of the same delays, the Gram about 3 times, the forecast 1.5 times
// (L = 3c/2 against p = c - 1); the measured ratios: docs/library.md ("The robust
// anticipator"). The Gram of differences is well conditioned (no offset, and the ridge bounds its
// condition number by about p / ridge), so unlike the paper's uncentred Gram it survives the
// method of snapshots, and float. This batch
// function allocates (Eigen dynamic matrices); its fixed-memory streaming form, equal to it to
// rounding, is robust_anticipator.hpp.
#pragma once

#include "takens/batch/delay_embedding.hpp"
#include "takens/defaults.hpp"
#include "takens/status.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <complex>

namespace takens {

template <typename Scalar>
struct RobustDmddSettings {
  // The defaults: defaults.hpp (shared with RobustAnticipator::Settings).
  int delays = defaults::kDelays;  // d, as the paper's: sets the middle model's columns c = n - d
  Scalar ridge = Scalar(defaults::kRidge);  // Tikhonov weight relative to trace(G_XX) / p; 0: LS
  bool clamp_unstable = defaults::kRobustClamp;  // |lambda| > 1 onto the unit circle
  bool bag = defaults::kBag;  // average the models with c/2, c, 3c/2 columns (else c only)
  bool differences = true;    // model frame differences (false: the frames, as the paper)
  // Forward-backward least squares: k must also predict each delay vector from the p after it,
  // reversed in time (Marple's modified covariance method; fbDMD's idea against noise bias).
  bool forward_backward = defaults::kForwardBackward;
};

struct RobustDmddInfo {
  int models = 0;          // models averaged
  int clamped_models = 0;  // models with at least one eigenvalue clamped
  int failed_models = 0;   // models left out (singular solve or eigensolver failure)
  bool held = false;       // no usable model or a non-finite forecast: zero-order hold returned
};

namespace detail {

// One AR/DMDd model on `u` (m x N) with `delays` delays, as its scalar response: the forecast
// h + 1 steps ahead is sum_i R(h, i) u_{N-p+i} (0-based columns), the same for every channel.
// R is horizon x p. Returns false when the model cannot be formed.
template <typename Scalar>
bool robust_dmdd_model(const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& u, int delays,
                       int horizon, const RobustDmddSettings<Scalar>& o,
                       Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& R, bool& clamped) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Complex = std::complex<Scalar>;
  using ComplexMatrix = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic>;
  using ComplexVector = Eigen::Matrix<Complex, Eigen::Dynamic, 1>;
  clamped = false;
  const int N = static_cast<int>(u.cols());
  const int c = N - delays;
  const int p = c - 1;
  if (delays < 0 || p < 1) return false;

  // Gram of the delay vectors (method of snapshots).
  const Matrix G = delay_gram(u, delays);
  Matrix Gxx = G.topLeftCorner(p, p);
  Vector rhs = G.col(p).head(p);
  if (o.forward_backward) {  // the same k also predicts h_0 from h_{c-1}, .., h_1 (reversed)
    for (int i = 0; i < p; ++i) {
      for (int j = 0; j < p; ++j) Gxx(i, j) += G(c - 1 - i, c - 1 - j);
      rhs(i) += G(c - 1 - i, 0);
    }
  }
  const Scalar trace = Gxx.trace();
  if (!(trace > 0)) {  // no motion: the model is zero (zero velocity, or the zero frame)
    R.setZero(horizon, p);
    return true;
  }
  Gxx.diagonal().array() += o.ridge * trace / Scalar(p);
  const Eigen::LDLT<Matrix> ldlt(Gxx);
  if (ldlt.info() != Eigen::Success) return false;
  const Vector k = ldlt.solve(rhs);
  if (!k.allFinite()) return false;

  // state_{t+1} = state_t C, state = the last p frames (oldest first), C the companion.
  Matrix C = Matrix::Zero(p, p);
  for (int i = 0; i + 1 < p; ++i) C(i + 1, i) = Scalar(1);
  C.col(p - 1) = k;

  bool unstable = false;
  Eigen::EigenSolver<Matrix> eig;
  if (o.clamp_unstable) {
    eig.compute(C, false);
    if (eig.info() != Eigen::Success) return false;
    for (int i = 0; i < p; ++i)
      if (std::abs(eig.eigenvalues()(i)) > Scalar(1)) unstable = true;
  }
  R.resize(horizon, p);
  if (!unstable) {  // the recurrence run on the p unit states: no eigenvectors needed
    Matrix state = Matrix::Identity(p, p);  // row i: the response to state column i
    for (int h = 0; h < horizon; ++h) {
      const Vector next = state * k;
      R.row(h) = next.transpose();
      for (int i = 0; i + 1 < p; ++i) state.col(i) = state.col(i + 1);
      state.col(p - 1) = next;
    }
    return true;
  }
  // Modal form with the unstable eigenvalues clamped: state_h = state W L^h W^-1, so the
  // response to the state is Re(W L^h W^-1 e_p).
  eig.compute(C, true);
  if (eig.info() != Eigen::Success) return false;
  ComplexVector lambda = eig.eigenvalues();
  const ComplexMatrix W = eig.eigenvectors();
  const Eigen::PartialPivLU<ComplexMatrix> lu(W);
  ComplexVector e_last = ComplexVector::Zero(p);
  e_last(p - 1) = Complex(1);
  const ComplexVector w_last = lu.solve(e_last);  // last column of W^-1
  for (int i = 0; i < p; ++i) {
    const Scalar mag = std::abs(lambda(i));
    if (mag > Scalar(1)) lambda(i) /= mag;
  }
  clamped = true;
  ComplexVector power = ComplexVector::Ones(p);
  for (int h = 0; h < horizon; ++h) {
    power = power.cwiseProduct(lambda);
    R.row(h) = (W * power.cwiseProduct(w_last)).real().transpose();
  }
  return R.allFinite();
}

}  // namespace detail

// The forecast as one linear filter: frame n+h (h = 1..horizon) is
// sum_j filter(h-1, j) x_{n-L+1+j}, j = 0..L-1, the same scalar filter for every channel.
// L = filter.cols() (the largest model's p, plus one on differences). This is what the bag,
// the clamp and the integration come to; a streaming core can keep it and apply it per frame
// (m L horizon MACs). Returns as forecast_robust_dmdd(); on a fallback the filter holds.
template <typename Scalar, typename Derived>
Status robust_dmdd_filter(const Eigen::MatrixBase<Derived>& window, int horizon,
                          const RobustDmddSettings<Scalar>& o,
                          Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& filter,
                          RobustDmddInfo* info = nullptr) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  RobustDmddInfo local;
  RobustDmddInfo& inf = info ? *info : local;
  inf = RobustDmddInfo{};
  if (horizon < 1 || o.delays < 1 || window.rows() == 0 || window.cols() == 0)
    return Status::kBadArgument;
  const int n = static_cast<int>(window.cols());
  if (n - o.delays < 3) return Status::kWindowTooShort;
  if (!window.allFinite()) return Status::kNonFiniteInput;

  const Matrix w = window.template cast<Scalar>();
  const Matrix u = o.differences ? Matrix(w.rightCols(n - 1) - w.leftCols(n - 1)) : w;
  const int N = static_cast<int>(u.cols());
  // The paper's c = n - d delay vectors; on differences d - 1 delays keep c (and p).
  const int c = n - o.delays;
  int cols[3] = {c, c, c};
  int count = 1;
  if (o.bag) {
    cols[0] = (c + 1) / 2;
    cols[1] = c;
    cols[2] = (3 * c + 1) / 2;
    count = 3;
  }
  int p_max = 1;
  for (int i = 0; i < count; ++i) {
    cols[i] = std::clamp(cols[i], 2, N);  // p = c_i - 1 >= 1, delays = N - c_i >= 0
    p_max = std::max(p_max, cols[i] - 1);
  }
  // V: the bag's mean response to the last p_max columns of u.
  Matrix V = Matrix::Zero(horizon, p_max), R;
  int prev = -1;
  for (int i = 0; i < count; ++i) {
    if (cols[i] == prev) continue;
    prev = cols[i];
    bool clamped = false;
    if (!detail::robust_dmdd_model<Scalar>(u, N - cols[i], horizon, o, R, clamped)) {
      ++inf.failed_models;
      continue;
    }
    V.rightCols(R.cols()) += R;
    ++inf.models;
    if (clamped) ++inf.clamped_models;
  }
  const int L = o.differences ? p_max + 1 : p_max;
  const auto hold = [&] {
    inf.held = true;
    filter.setZero(horizon, L);
    filter.col(L - 1).setOnes();
  };
  if (inf.models == 0) {
    hold();
    return Status::kOk;
  }
  V /= Scalar(inf.models);
  if (!o.differences) {
    filter = V;
  } else {
    // x_{n+h} = x_n + sum_{s<=h} v_s, v_s = sum_i V(s, i) (f_{i+1} - f_i) over the last L
    // frames f_0..f_{L-1}.
    filter.setZero(horizon, L);
    Eigen::Matrix<Scalar, 1, Eigen::Dynamic> cum =
        Eigen::Matrix<Scalar, 1, Eigen::Dynamic>::Zero(p_max);
    for (int h = 0; h < horizon; ++h) {
      cum += V.row(h);
      filter(h, L - 1) = Scalar(1);
      filter.row(h).segment(1, p_max) += cum;
      filter.row(h).segment(0, p_max) -= cum;
    }
  }
  if (!filter.allFinite()) hold();
  return Status::kOk;
}

// Forecast of frames n+1 .. n+horizon of `window` (m x n, one frame per column) into `out`
// (m x horizon). Returns kBadArgument (horizon < 1, delays < 1 or an empty window),
// kWindowTooShort (the paper's model needs n - delays >= 3), kNonFiniteInput; ok otherwise,
// also when the forecast fell back to holding the last frame (info->held says so).
template <typename Scalar, typename Derived>
Status forecast_robust_dmdd(const Eigen::MatrixBase<Derived>& window, int horizon,
                            const RobustDmddSettings<Scalar>& o,
                            Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& out,
                            RobustDmddInfo* info = nullptr) {
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> filter;
  RobustDmddInfo local;
  RobustDmddInfo& inf = info ? *info : local;
  const Status st = robust_dmdd_filter(window, horizon, o, filter, &inf);
  if (st != Status::kOk) return st;
  const auto L = filter.cols();
  out = window.rightCols(L).template cast<Scalar>() * filter.transpose();
  if (!out.allFinite()) {
    inf.held = true;
    out = window.col(window.cols() - 1).template cast<Scalar>().replicate(1, horizon);
  }
  return Status::kOk;
}

}  // namespace takens
