// SPDX-License-Identifier: Apache-2.0
// The two baselines every forecast is measured against.
//
// Zero-order hold repeats the last frame; constant velocity extrapolates the last difference
// (x_{n+h} = x_n + h (x_n - x_{n-1})). Both cost O(m h) and need no model. They are what a
// forecaster must beat to be worth running: on Human3.6M at 0.1 s constant velocity is close to
// DMDd, and on noisy accelerometers zero-order hold is hard to beat.
#pragma once

#include <Eigen/Core>

namespace takens {

// Frames n+1..n+horizon by holding frame n of `window` (m x n, n >= 1).
template <typename Derived>
Eigen::Matrix<typename Derived::Scalar, Eigen::Dynamic, Eigen::Dynamic> forecast_zero_order_hold(
    const Eigen::MatrixBase<Derived>& window, int horizon) {
  return window.col(window.cols() - 1).replicate(1, horizon);
}

// Frames n+1..n+horizon by constant velocity from the last two frames (n >= 2; with one frame
// it holds).
template <typename Derived>
Eigen::Matrix<typename Derived::Scalar, Eigen::Dynamic, Eigen::Dynamic> forecast_constant_velocity(
    const Eigen::MatrixBase<Derived>& window, int horizon) {
  using Scalar = typename Derived::Scalar;
  const Eigen::Index n = window.cols();
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> out(window.rows(), horizon);
  const auto last = window.col(n - 1);
  const Eigen::Matrix<Scalar, Eigen::Dynamic, 1> step =
      n >= 2 ? (last - window.col(n - 2)).eval()
             : Eigen::Matrix<Scalar, Eigen::Dynamic, 1>::Zero(window.rows());
  for (int h = 1; h <= horizon; ++h) out.col(h - 1) = last + Scalar(h) * step;
  return out;
}

}  // namespace takens
