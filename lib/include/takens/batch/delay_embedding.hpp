// SPDX-License-Identifier: Apache-2.0
// Delay embedding: the Hankel-block matrix of a window of frames.
//
// For a window x_1..x_n (m channels, one frame per column) and d delays, the delay matrix has
// d+1 blocks of m rows and n-d columns; block k (0-based) of column j holds x_{j+k}. Column j
// is therefore the delay vector ending at frame j+d, newest frame in the last block (Takens'
// reconstruction of the hidden state from a short history). Cost: (d+1) m (n-d) copies.
#pragma once

#include <Eigen/Core>

namespace takens {

// Number of delay-vector columns a window of `frames` frames gives with `delays` delays
// (0 or negative when the window is too short).
constexpr int delay_columns(int frames, int delays) {
  return frames - delays;
}

// Writes the delay matrix of `window` (m x n) into `out`, resized to ((d+1) m) x (n-d).
// Requires 0 <= delays < n.
template <typename Derived, typename Out>
void delay_embed(const Eigen::MatrixBase<Derived>& window, int delays, Out& out) {
  const Eigen::Index m = window.rows();
  const Eigen::Index cols = window.cols() - delays;
  out.resize((delays + 1) * m, cols);
  for (int k = 0; k <= delays; ++k) out.middleRows(k * m, m) = window.middleCols(k, cols);
}

// The Gram matrix H^T H of the delay matrix of `window` (m x n) with `delays` delays, c x c
// (c = n - delays), without forming H: (H^T H)_ij = sum_{l=0..d} <x_{i+l}, x_{j+l}>, from the
// band of frame inner products <x_a, x_{a+k}>, k < c. Cost O(n c m + c^2 d) instead of
// O((d+1) m c^2). Requires 0 <= delays < n.
// This form writes into `band` (n x c, the frame inner products) and `gram` (c x c), resized
// only when the sizes change: a caller that keeps them allocates once per window size.
template <typename Derived, typename Matrix>
void delay_gram(const Eigen::MatrixBase<Derived>& window, int delays, Matrix& band, Matrix& gram) {
  using Scalar = typename Matrix::Scalar;
  const int n = static_cast<int>(window.cols());
  const int c = delay_columns(n, delays);
  band.resize(n, c);
  band.setZero();
  for (int a = 0; a < n; ++a)
    for (int k = 0; k < c && a + k < n; ++k) band(a, k) = window.col(a).dot(window.col(a + k));
  gram.resize(c, c);
  for (int i = 0; i < c; ++i)
    for (int j = i; j < c; ++j) {
      Scalar s = 0;
      for (int l = 0; l <= delays; ++l) s += band(i + l, j - i);
      gram(i, j) = gram(j, i) = s;
    }
}

template <typename Derived>
Eigen::Matrix<typename Derived::Scalar, Eigen::Dynamic, Eigen::Dynamic> delay_gram(
    const Eigen::MatrixBase<Derived>& window, int delays) {
  Eigen::Matrix<typename Derived::Scalar, Eigen::Dynamic, Eigen::Dynamic> band, gram;
  delay_gram(window, delays, band, gram);
  return gram;
}

}  // namespace takens
