// SPDX-License-Identifier: Apache-2.0
// The firmware's configuration of the default method (AdaptiveAnticipator with float frames and
// Accum = float, capacities of firmware/src/walk_run.hpp) on a real gait trial, against the
// host's double core. Gait trial 4-1 is one where the float root finder's warm start
// used to overflow (a root thrown far out overflows the degree-29 Horner evaluation in float):
// two models were dropped and one forecast moved 44 % from the host's.
#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/sim/log.hpp"
#include "takens/sim/xsens_text.hpp"

#include "data_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace {

template <typename Scalar, typename Accum>
using Core = takens::AdaptiveAnticipator<Scalar, 15, 100, 30, 20, 15, Accum>;

template <typename C>
typename C::Settings config(int channels) {
  typename C::Settings c;
  c.channels = channels;
  c.context = 100;
  c.delays = 80;
  return c;
}

TEST(FloatAccumReal, GaitTrial4FloatAccumulationStaysWithTheHost) {
  TAKENS_REQUIRE_SHARED("xsens-mtw-gait");
  const auto dir = takens::test::shared_data() / "xsens-mtw-gait";
  const auto out = std::filesystem::temp_directory_path() /
                   ("takens_test_float_accum_" +
                    std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + ".csv");
  takens::sim::convert_xsens_mtw((dir / "4-1_lb.txt").string(), (dir / "4-1_lf.txt").string(),
                                 (dir / "4-1_rf.txt").string(), out.string());
  const takens::sim::AccelerometerLog log = takens::sim::read_log(out.string());
  std::filesystem::remove(out);
  const int m = static_cast<int>(log.accel.rows());
  ASSERT_EQ(m, 9);
  static Core<float, float> device;
  static Core<double, double> host;
  ASSERT_EQ(device.configure(config<Core<float, float>>(m)), takens::Status::kOk);
  ASSERT_EQ(host.configure(config<Core<double, double>>(m)), takens::Status::kOk);
  std::vector<float> xf(9), od(20 * 9);
  std::vector<double> xd(9), oh(20 * 9);
  long forecasts = 0, over = 0;
  double worst = 0;
  for (Eigen::Index k = 0; k < log.accel.cols(); ++k) {
    for (int i = 0; i < m; ++i) {
      xd[static_cast<std::size_t>(i)] = log.accel(i, k);
      xf[static_cast<std::size_t>(i)] = static_cast<float>(log.accel(i, k));
    }
    ASSERT_EQ(device.push(xf.data()), host.push(xd.data())) << "frame " << k;
    if (!device.ready()) continue;
    ASSERT_EQ(device.forecast(20, od.data()), host.forecast(20, oh.data())) << "frame " << k;
    ++forecasts;
    double w = 0;
    for (std::size_t i = 0; i < od.size(); ++i)
      w = std::fmax(w, std::fabs(od[i] - oh[i]) / std::fmax(std::fabs(oh[i]), 1.0));
    over += w > 0.01 ? 1 : 0;
    worst = std::fmax(worst, w);
  }
  EXPECT_GT(forecasts, 2700);
  EXPECT_EQ(device.stats().root_failures, 0u);
  EXPECT_EQ(device.stats().clamped_models, host.stats().clamped_models);
  EXPECT_EQ(device.stats().failed_models, 0u);
  // Near-unit clamped roots still amplify float rounding in a forecast or two (docs/firmware.md).
  EXPECT_LE(over, 2) << "forecasts more than 1 % from the host's; largest " << worst;
}

}  // namespace
