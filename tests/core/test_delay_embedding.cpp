// SPDX-License-Identifier: Apache-2.0
#include "takens/batch/delay_embedding.hpp"

#include <gtest/gtest.h>

TEST(DelayEmbedding, BlocksHoldShiftedFrames) {
  Eigen::MatrixXd w(2, 5);
  w << 1, 2, 3, 4, 5, 10, 20, 30, 40, 50;
  Eigen::MatrixXd h;
  takens::delay_embed(w, 2, h);
  ASSERT_EQ(h.rows(), 6);
  ASSERT_EQ(h.cols(), 3);
  // column j, block k holds x_{j+k}
  for (int j = 0; j < 3; ++j)
    for (int k = 0; k <= 2; ++k) {
      EXPECT_EQ(h(2 * k, j), w(0, j + k));
      EXPECT_EQ(h(2 * k + 1, j), w(1, j + k));
    }
}

TEST(DelayEmbedding, ZeroDelaysIsTheWindow) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Random(3, 7);
  Eigen::MatrixXd h;
  takens::delay_embed(w, 0, h);
  EXPECT_EQ(h, w);
  EXPECT_EQ(takens::delay_columns(7, 0), 7);
  EXPECT_EQ(takens::delay_columns(7, 6), 1);
}

TEST(DelayEmbedding, GramEqualsTheDelayMatrixProduct) {
  const Eigen::MatrixXd w = Eigen::MatrixXd::Random(4, 23);
  Eigen::MatrixXd h;
  takens::delay_embed(w, 7, h);
  const Eigen::MatrixXd g = takens::delay_gram(w, 7);
  ASSERT_EQ(g.rows(), 16);
  EXPECT_LT((g - h.transpose() * h).cwiseAbs().maxCoeff(), 1e-12);
}
