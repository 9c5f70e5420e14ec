// SPDX-License-Identifier: Apache-2.0
// The stream runner of replay and anticipate: its scoring on synthetic streams with
// known answers, gaps, and the M<n>F<k> parser. No log, no device: frames pushed directly.
#include "takens/app/stream_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace {

namespace ta = takens::app;

// Sites: 2, channels 6; target: site 1.
constexpr int kSites = 2;

std::unique_ptr<ta::StreamRunner> make_runner(ta::Scorer& scorer, int context, int stride,
                                              ta::StreamMethod method = ta::StreamMethod::kPaper,
                                              int bridge_frames = 0) {
  ta::ForecasterSettings fs;
  fs.method = method;
  fs.channels = 3 * kSites;
  fs.context = context;
  fs.delays = context / 3;
  std::vector<std::unique_ptr<takens::Forecaster>> m;
  m.push_back(ta::make_host_forecaster(fs));
  ta::StreamRunner::Settings s;
  s.sites = kSites;
  s.targets = {1};
  s.context = context;
  s.stride = stride;
  s.bridge_frames = bridge_frames;
  return std::make_unique<ta::StreamRunner>(s, std::move(m), scorer);
}

// A noise-free sum of two sinusoids per channel: DMDd with enough delays forecasts it exactly.
void sine_frame(int k, double* x) {
  for (int c = 0; c < 3 * kSites; ++c)
    x[c] = std::sin(0.07 * k + c) + 0.5 * std::cos(0.19 * k + 2 * c);
}

TEST(StreamRunner, ScoresEachOriginWhenItsFutureHasArrived) {
  ta::Scorer scorer({"dmdd"}, {"B"}, {5, 10});
  auto runner = make_runner(scorer, 60, 7);
  std::vector<std::int64_t> origins, scored_at;
  std::int64_t now = 0;
  double x[3 * kSites];
  runner->on_scored = [&](const ta::OriginForecast& f) {
    scored_at.push_back(now);
    // The truth is the stream's frames after the origin (target site 1: channels 3..5).
    for (int h = 1; h <= 10; ++h) {
      double want[3 * kSites];
      sine_frame(static_cast<int>(f.frame) + h, want);
      for (int ax = 0; ax < 3; ++ax) EXPECT_EQ(f.truth(ax, h - 1), want[3 + ax]);
    }
  };
  for (now = 0; now < 200; ++now) {
    sine_frame(static_cast<int>(now), x);
    if (runner->push(x, true, 0.01 * double(now), now) != nullptr) origins.push_back(now);
  }
  // Origins from the 60th frame on, every 7 frames; each scored 10 frames later (the longest
  // horizon); those whose future runs past the end are not.
  ASSERT_FALSE(origins.empty());
  EXPECT_EQ(origins.front(), 59);
  for (std::size_t i = 1; i < origins.size(); ++i) EXPECT_EQ(origins[i] - origins[i - 1], 7);
  ASSERT_EQ(scored_at.size(), static_cast<std::size_t>(scorer.scored()));
  for (std::size_t i = 0; i < scored_at.size(); ++i) EXPECT_EQ(scored_at[i], origins[i] + 10);
  EXPECT_EQ(origins.size() - scored_at.size(), 2u);  // 192 and 199: no 10 frames after them
  // DMDd is exact on it; holding is not.
  for (std::size_t j = 0; j < 2; ++j) {
    EXPECT_LT(scorer.mean(0, 1, j), 1e-12) << j;
    EXPECT_GT(scorer.mean(1, 1, j), 1e-3) << j;
  }
  EXPECT_EQ(runner->gaps(), 0);
  EXPECT_EQ(runner->failed_fits(), 0);
}

TEST(StreamRunner, BaselinesScoreAsComputedByHandOnARamp) {
  // x_k = a k on every axis: constant velocity is exact, holding misses by a j at j frames
  // ahead, so its error at horizon h is a^2 (h + 1)(2h + 1) / 6.
  const double a = 0.3;
  ta::Scorer scorer({"dmdd"}, {"B"}, {1, 4, 9});
  auto runner = make_runner(scorer, 30, 1);
  double x[3 * kSites];
  for (int k = 0; k < 100; ++k) {
    for (double& v : x) v = a * k;
    runner->push(x, true, 0.01 * k, k);
  }
  ASSERT_EQ(scorer.scored(), 100 - 30 + 1 - 9);
  const std::vector<int> hs{1, 4, 9};
  for (std::size_t j = 0; j < hs.size(); ++j) {
    const double h = hs[j];
    EXPECT_NEAR(scorer.mean(1, 1, j), a * a * (h + 1) * (2 * h + 1) / 6, 1e-12) << h;
    EXPECT_NEAR(scorer.median(1, 1, j), a * a * (h + 1) * (2 * h + 1) / 6,
                ta::MedianHistogram::kRelativeError * a * a * (h + 1) * (2 * h + 1) / 6)
        << h;
    EXPECT_NEAR(scorer.mean(2, 1, j), 0.0, 1e-20) << h;
  }
  const auto rows = scorer.rows();  // dmdd, zero, cv; sites B, all
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[2].method, "zero");
  EXPECT_EQ(rows[3].site, "all");
  EXPECT_DOUBLE_EQ(rows[3].mean[1], scorer.mean(1, 1, 1));
}

TEST(StreamRunner, AGapRestartsTheStreamAndDropsTheOriginsItCrosses) {
  ta::Scorer scorer({"dmdd"}, {"B"}, {10});
  auto runner = make_runner(scorer, 40, 1);
  double x[3 * kSites];
  std::vector<std::int64_t> origins;
  for (int k = 0; k < 150; ++k) {
    sine_frame(k, x);
    const bool whole = k != 70;
    if (k == 71) x[0] = std::numeric_limits<double>::quiet_NaN();  // non-finite: a gap too
    if (runner->push(x, whole && k != 71, 0.01 * k, k) != nullptr) origins.push_back(k);
  }
  EXPECT_EQ(runner->gaps(), 2);
  // Before the gap: origins 39..69; after it: 40 whole frames again (72..111), so 111..149.
  ASSERT_EQ(origins.size(), 31u + 39u);
  EXPECT_EQ(origins[30], 69);
  EXPECT_EQ(origins[31], 111);
  // Origins 60..69 had frame 70 in their future: not scored, counted.
  EXPECT_EQ(runner->dropped_future(), 10);
  EXPECT_EQ(scorer.scored(), (59 - 39 + 1) + (139 - 111 + 1));
  EXPECT_LT(scorer.mean(0, 1, 0), 1e-12);  // the restarted stream is exact again
}

// Live bridging: one or two incomplete frames inside a run are bridged (the missing values held
// from the frame before), counted and flagged; no origin whose future holds one is scored (its
// truth would be invented); three in a row restart the stream as before.
TEST(StreamRunner, ShortGapsAreBridgedNeverScoredAndLongOnesRestart) {
  ta::Scorer scorer({"dmdd"}, {"B"}, {10});
  auto runner = make_runner(scorer, 40, 1, ta::StreamMethod::kPaper, 2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double x[3 * kSites];
  std::vector<std::int64_t> origins, bridged_origins;
  for (int k = 0; k < 200; ++k) {
    sine_frame(k, x);
    bool whole = true;
    if (k == 70) x[3] = nan, whole = false;   // a sample of site 1 missing: bridged
    if (k == 80 || k == 81) whole = false;    // two frames missing: bridged (nothing given)
    if (k >= 120 && k <= 122) whole = false;  // three: a restart at the third
    const ta::OriginForecast* f = runner->push(whole || k == 70 ? x : nullptr, whole, 0.01 * k, k);
    if (f != nullptr) {
      origins.push_back(k);
      if (f->bridged) bridged_origins.push_back(k);
    }
  }
  EXPECT_EQ(runner->bridged(), 1 + 2 + 2);
  EXPECT_EQ(runner->gaps(), 1);  // frame 122
  EXPECT_EQ(bridged_origins, (std::vector<std::int64_t>{70, 80, 81, 120, 121}));
  // Origins 39..121 without a pause, then 40 whole frames again from 123: 162..199.
  ASSERT_EQ(origins.size(), (121u - 39 + 1) + (199u - 162 + 1));
  EXPECT_EQ(origins[121 - 39 + 1], 162);
  // Not scored (counted as dropped): every origin with a bridged or missing frame in its 10-frame
  // future: 60..80 (frames 70, 80, 81) and 110..121 (frames 120..122).
  EXPECT_EQ(scorer.scored() + runner->dropped_future(),
            static_cast<std::int64_t>(origins.size()) - 10 /* the last ones' future not come */);
  EXPECT_EQ(runner->dropped_future(), (69 - 60 + 1) + (81 - 71 + 1) + (121 - 110 + 1));
}

TEST(StreamRunner, TheSettingsMustFitTheScorer) {
  ta::Scorer scorer({"dmdd", "robust"}, {"B"}, {10});
  EXPECT_THROW(make_runner(scorer, 40, 1), takens::sim::Failure);  // one forecaster, two methods
  ta::Scorer one({"dmdd"}, {"B"}, {10});
  EXPECT_THROW(make_runner(one, 40, 0), takens::sim::Failure);  // stride 0
  EXPECT_THROW(ta::Scorer({"dmdd"}, {"B"}, {}), takens::sim::Failure);
  EXPECT_THROW(ta::Scorer({"dmdd"}, {"B"}, {0}), takens::sim::Failure);
}

TEST(SiteConfig, ParsesMnFkOnce) {
  const auto c = ta::parse_site_config("M5F1");
  EXPECT_EQ(c.sites, takens::sim::site_names(takens::sim::SiteSet::kM5));
  ASSERT_EQ(c.targets.size(), 1u);
  EXPECT_EQ(c.targets[0], "RightHand");
  EXPECT_EQ(ta::parse_site_config("m17f5").targets,
            takens::sim::site_names(takens::sim::SiteSet::kM5));
  for (const char* bad : {"M5", "X5F5", "MF5", "M5F", "M1F5", "M5F7", ""})
    EXPECT_THROW(ta::parse_site_config(bad), takens::sim::Failure) << bad;
}

TEST(ChannelMap, ReadsTheContextSitesOfASourceAndSaysWhatIsMissing) {
  const std::vector<std::string> source{"Root", "LeftFoot", "RightHand"};
  const ta::ChannelMap map(source, {"RightHand", "Root"}, "test");
  EXPECT_EQ(map.channels(), 6);
  const double accel[3][3] = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}};
  bool present[3] = {true, false, true};
  double out[6];
  auto get = [&](std::size_t s) -> const double(&)[3] { return accel[s]; };
  EXPECT_TRUE(map.gather([&](std::size_t s) { return present[s]; }, get, out));
  EXPECT_EQ(std::vector<double>(out, out + 6), (std::vector<double>{7, 8, 9, 1, 2, 3}));
  present[0] = false;
  EXPECT_FALSE(map.gather([&](std::size_t s) { return present[s]; }, get, out));
  EXPECT_EQ(ta::ChannelMap::missing(source, {"Root", "Head"}), "Head");
  EXPECT_EQ(ta::ChannelMap::missing(source, {"Root"}), "");
  EXPECT_THROW(ta::ChannelMap(source, {"Head"}, "test"), takens::sim::Failure);
}

}  // namespace
