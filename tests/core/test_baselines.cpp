// SPDX-License-Identifier: Apache-2.0
#include "takens/batch/baselines.hpp"

#include <gtest/gtest.h>

TEST(Baselines, ZeroOrderHoldRepeatsTheLastFrame) {
  Eigen::MatrixXd w(2, 3);
  w << 1, 2, 3, 4, 5, 6;
  const Eigen::MatrixXd f = takens::forecast_zero_order_hold(w, 4);
  ASSERT_EQ(f.cols(), 4);
  for (int h = 0; h < 4; ++h) EXPECT_EQ(f.col(h), w.col(2));
}

TEST(Baselines, ConstantVelocityExtrapolatesTheLastStep) {
  Eigen::MatrixXd w(1, 3);
  w << 0, 1, 3;
  const Eigen::MatrixXd f = takens::forecast_constant_velocity(w, 3);
  EXPECT_DOUBLE_EQ(f(0, 0), 5);
  EXPECT_DOUBLE_EQ(f(0, 1), 7);
  EXPECT_DOUBLE_EQ(f(0, 2), 9);
  Eigen::MatrixXd one(1, 1);
  one << 2;
  EXPECT_DOUBLE_EQ(takens::forecast_constant_velocity(one, 2)(0, 1), 2);
}
