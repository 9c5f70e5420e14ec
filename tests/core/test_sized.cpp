// SPDX-License-Identifier: Apache-2.0
// The sized cores (sized.hpp) and the std::span overloads of push/forecast.
#include "takens/sized.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <span>
#include <vector>

namespace {

using takens::Status;

// Capacities from the sizes: the paper's core holds context - delays columns, the robust one
// round(3 (context - delays) / 2), at most context - 1.
static_assert(takens::SizedAnticipator<float, 3, 100, 80, 20>::max_columns == 20);
static_assert(takens::SizedRobustAnticipator<float, 3, 100, 80, 20>::max_columns == 30);
static_assert(takens::SizedRobustAnticipator<float, 3, 100, 79, 20>::max_columns == 32);
static_assert(takens::SizedAdaptiveAnticipator<float, 3, 100, 80, 20>::max_columns == 30);
static_assert(takens::robust_columns(10, 1) == 9);
static_assert(takens::SizedRobustAnticipator<double, 5, 60, 40, 7, 2>::max_targets == 2);

double value(int ch, int k) {
  return std::sin(0.13 * k + 0.7 * ch) + 0.4 * std::cos(0.05 * k * (ch + 1));
}

template <typename Sized, typename Raw>
void expect_same_as_raw_core() {
  auto sized = std::make_unique<Sized>();
  ASSERT_EQ(sized->config_status(), Status::kOk);  // configured by its constructor
  EXPECT_EQ(sized->config().channels, 3);
  EXPECT_EQ(sized->config().context, 60);
  EXPECT_EQ(sized->config().delays, 40);
  auto raw = std::make_unique<Raw>();
  typename Raw::Settings cfg;
  cfg.channels = 3;
  cfg.context = 60;
  cfg.delays = 40;
  ASSERT_EQ(raw->configure(cfg), Status::kOk);
  std::array<double, 3> frame{};
  for (int k = 0; k < 90; ++k) {
    for (int c = 0; c < 3; ++c) frame[static_cast<std::size_t>(c)] = value(c, k);
    const Status want = k + 1 < 60 ? Status::kNotReady : Status::kOk;
    ASSERT_EQ(sized->push(std::span<const double>(frame)), want);
    ASSERT_EQ(raw->push(frame.data()), want);
  }
  std::array<double, 3 * 10> a{}, b{};
  ASSERT_EQ(sized->forecast(10, std::span<double>(a)), Status::kOk);
  ASSERT_EQ(raw->forecast(10, b.data()), Status::kOk);
  EXPECT_EQ(a, b);
}

TEST(SizedAnticipator, IsTheRawCoreWithItsSizes) {
  expect_same_as_raw_core<takens::SizedAnticipator<double, 3, 60, 40, 10>,
                          takens::Anticipator<double, 3, 60, 20, 10>>();
}

TEST(SizedAnticipator, RobustIsTheRawCoreWithItsSizes) {
  expect_same_as_raw_core<takens::SizedRobustAnticipator<double, 3, 60, 40, 10>,
                          takens::RobustAnticipator<double, 3, 60, 30, 10>>();
}

TEST(SizedAnticipator, FewerTargetsForecastTheFirstChannels) {
  using Core = takens::SizedRobustAnticipator<double, 5, 60, 40, 7, 2>;
  auto core = std::make_unique<Core>();
  ASSERT_EQ(core->config_status(), Status::kOk);
  EXPECT_EQ(core->config().target_count, 2);
  EXPECT_EQ(core->config().targets[0], 0);
  EXPECT_EQ(core->config().targets[1], 1);
  // sized_config() is the starting point for other settings.
  Core::Settings cfg = Core::sized_config();
  cfg.targets = {4, 2};
  cfg.refit_period = 3;
  EXPECT_EQ(core->configure(cfg), Status::kOk);
}

template <typename Core>
void spans_are_size_checked() {
  auto core = std::make_unique<Core>();
  std::vector<float> frame(3, 1.0f);
  std::vector<float> longer(4, 1.0f);
  EXPECT_EQ(core->push(std::span<const float>(longer)), Status::kBadArgument);
  EXPECT_EQ(core->push(std::span<const float>(longer).first(2)), Status::kBadArgument);
  EXPECT_EQ(core->stats().frames, 0u);  // nothing taken
  for (int k = 0; k < 60; ++k) {
    frame[0] = static_cast<float>(value(0, k));
    ASSERT_NE(core->push(std::span<const float>(frame)), Status::kBadArgument);
  }
  EXPECT_TRUE(core->ready());
  std::vector<float> out(3 * 5 - 1, -7.0f);  // one value short of 5 frames
  EXPECT_EQ(core->forecast(5, std::span<float>(out)), Status::kBadArgument);
  for (float v : out) EXPECT_EQ(v, -7.0f);  // untouched
  out.resize(3 * 5);
  EXPECT_EQ(core->forecast(5, std::span<float>(out)), Status::kOk);
  std::vector<float> bigger(3 * 10, -7.0f);  // a larger buffer is fine: the first h x targets
  EXPECT_EQ(core->forecast(5, std::span<float>(bigger)), Status::kOk);
  EXPECT_EQ(bigger[15], -7.0f);
  EXPECT_EQ(core->forecast(0, std::span<float>(bigger)), Status::kBadArgument);
}

TEST(SizedAnticipator, SpansAreSizeChecked) {
  spans_are_size_checked<takens::SizedAnticipator<float, 3, 60, 40, 10>>();
  spans_are_size_checked<takens::SizedRobustAnticipator<float, 3, 60, 40, 10>>();
}

}  // namespace
