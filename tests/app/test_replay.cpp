// SPDX-License-Identifier: Apache-2.0
#include "takens/app/replay.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>

namespace {

using takens::sim::AccelerometerLog;

// Two sites of sinusoidal accelerations at 100 Hz; `drop` marks samples of site 0 as dropped.
std::string write_sine_log(const std::string& name, int n, const std::vector<int>& drop = {}) {
  AccelerometerLog log;
  log.header.sites = {"RightHand", "Root"};
  log.header.rate_hz = 100;
  log.header.model = "ideal";
  log.header.frame = "world";
  log.header.source = "test";
  log.t_s.resize(n);
  log.accel.resize(6, n);
  log.present.setConstant(2, n, true);
  for (int k = 0; k < n; ++k) {
    log.t_s(k) = k / 100.0;
    for (int c = 0; c < 6; ++c)
      log.accel(c, k) = std::sin(0.07 * k + c) + 0.5 * std::cos(0.19 * k + 2 * c);
  }
  for (int k : drop) {
    log.accel.block(0, k, 3, 1).setConstant(std::numeric_limits<double>::quiet_NaN());
    log.present(0, k) = false;
  }
  const std::string path = testing::TempDir() + name;
  takens::sim::write_log(path, log);
  return path;
}

const takens::app::ScoreRow& row(const takens::app::ReplayResult& r, const std::string& method,
                                 const std::string& site) {
  for (const auto& x : r.rows)
    if (x.method == method && x.site == site) return x;
  throw std::runtime_error("no row");
}

TEST(Replay, ForecastsANoiseFreeSumOfSinusoidsExactly) {
  const auto path = write_sine_log("replay_sine.csv", 300);
  takens::app::ReplaySettings o;
  o.context = 60;
  o.delays = 20;
  o.horizons = {5, 10};
  o.stride = 10;
  o.methods = {takens::app::StreamMethod::kRobust, takens::app::StreamMethod::kPaper};
  const auto r = takens::app::replay({path}, o);
  ASSERT_EQ(r.methods, (std::vector<std::string>{"robust", "dmdd", "zero", "cv"}));
  // origins at frames 59, 69, ..., whose 10-frame future lies inside the 300 frames
  EXPECT_EQ(r.origins_scored, 24);
  EXPECT_EQ(r.gaps, 0);
  EXPECT_LT(row(r, "dmdd", "all").mean[1], 1e-12);
  EXPECT_GT(row(r, "zero", "all").mean[1], 1e-2);
  // The robust method's ridge shrinks it towards holding: close, not exact.
  EXPECT_LT(row(r, "robust", "all").mean[1], 1e-2 * row(r, "zero", "all").mean[1]);
  // Worst origin against holding: 1 for holding itself, tiny for an exact forecast.
  EXPECT_DOUBLE_EQ(row(r, "zero", "all").worst_vs_zero[1], 1.0);
  EXPECT_LT(row(r, "dmdd", "all").worst_vs_zero[1], 1e-9);
  EXPECT_LT(row(r, "robust", "all").worst_vs_zero[1], 0.1);
  EXPECT_GT(row(r, "robust", "all").worst_vs_zero[1], 0.0);
  EXPECT_EQ(row(r, "dmdd", "RightHand").origins, 24u);
  // Each log is its own stream: two copies pool twice the origins with the same errors.
  const auto r2 = takens::app::replay({path, path}, o);
  EXPECT_EQ(r2.origins_scored, 48);
  EXPECT_NEAR(row(r2, "zero", "all").mean[0], row(r, "zero", "all").mean[0], 1e-12);
}

TEST(Replay, DroppedSamplesAreNeverFilledAndAreCounted) {
  // A drop at frame 100: origins whose 10-frame future holds it are not scored, and the stream
  // restarts after it (no window spans the gap).
  const auto path = write_sine_log("replay_drop.csv", 300, {100});
  takens::app::ReplaySettings o;
  o.context = 60;
  o.delays = 20;
  o.horizons = {10};
  o.stride = 1;
  o.methods = {takens::app::StreamMethod::kPaper};
  const auto r = takens::app::replay({path}, o);
  EXPECT_EQ(r.gaps, 1);
  EXPECT_EQ(r.origins_dropped_future, 10);  // origins 90..99
  // before the drop: origins 59..89 (31); after: frames 101..160 fill the context, so 160..289
  // (130)
  EXPECT_EQ(r.origins_scored, 31 + 130);
  EXPECT_LT(row(r, "dmdd", "all").mean[0], 1e-12);
}

TEST(Replay, ATruncatedLogIsReadToItsLastWholeRowAndSaysSo) {
  const auto path = write_sine_log("replay_cut.csv", 200);
  {
    std::ofstream out(path, std::ios::app);
    out << "2.00,0.1,0.2";  // a recorder killed mid-row
  }
  takens::app::ReplaySettings o;
  o.context = 60;
  o.delays = 20;
  o.horizons = {5};
  const auto r = takens::app::replay({path}, o);
  EXPECT_EQ(r.frames, 200);
  EXPECT_EQ(r.truncated_logs, 1);
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_NE(r.notes[0].find("cut off"), std::string::npos);
}

TEST(Replay, BadOptionsAndSites) {
  const auto path = write_sine_log("replay_bad.csv", 100);
  takens::app::ReplaySettings o;
  o.context = 50;
  o.delays = 80;
  EXPECT_THROW(takens::app::replay({path}, o), takens::sim::Failure);
  o.delays = 10;
  o.sites = {"LeftFoot"};
  EXPECT_THROW(takens::app::replay({path}, o), takens::sim::Failure);
  o.sites = {"Root"};
  o.targets = {"RightHand"};
  EXPECT_THROW(takens::app::replay({path}, o), takens::sim::Failure);
  EXPECT_THROW(takens::app::replay({"/nonexistent.csv"}, takens::app::ReplaySettings{}),
               takens::sim::Failure);
}

}  // namespace

namespace {

TEST(Replay, RealtimePacesTheRowsByTheirTimestamps) {
  // 60 rows at 100 Hz span 0.59 s: paced, the replay cannot end sooner.
  const auto path = write_sine_log("replay_realtime.csv", 60);
  takens::app::ReplaySettings o;
  o.context = 30;
  o.delays = 10;
  o.horizons = {5};
  o.realtime = true;
  const auto start = std::chrono::steady_clock::now();
  const auto r = takens::app::replay({path}, o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(s, 0.58);
  EXPECT_EQ(r.frames, 60);
}

}  // namespace

#include "takens/app/median_histogram.hpp"

#include <algorithm>
#include <random>

namespace {

double exact_median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The fixed-memory median is within its stated bound of the exact one.
TEST(MedianHistogram, IsWithinItsBoundOfTheExactMedian) {
  std::mt19937_64 rng(7);
  std::lognormal_distribution<double> spread(0.0, 4.0);  // squared errors span decades
  for (const std::size_t n : {1u, 2u, 3u, 10u, 101u, 1000u, 100000u}) {
    takens::app::MedianHistogram h;
    std::vector<double> v;
    for (std::size_t i = 0; i < n; ++i) {
      const double x = i % 17 == 0 ? 0.0 : spread(rng);
      v.push_back(x);
      ASSERT_TRUE(h.add(x));
    }
    const double exact = exact_median(v);
    const double got = h.median();
    if (exact == 0.0) {
      EXPECT_EQ(got, 0.0);
    } else {
      EXPECT_LE(std::abs(got - exact) / exact, takens::app::MedianHistogram::kRelativeError)
          << n << " values: " << got << " against " << exact;
    }
  }
  EXPECT_LE(takens::app::MedianHistogram::kRelativeError, 1e-3);  // the bar it is held to
  takens::app::MedianHistogram empty;
  EXPECT_TRUE(std::isnan(empty.median()));
  EXPECT_FALSE(empty.add(std::nan("")));
  EXPECT_FALSE(empty.add(-1.0));
}

// Its memory does not grow with the count: it holds one block per binary exponent met, so a
// million values of one range take what ten thousand took.
TEST(MedianHistogram, MemoryDoesNotGrowWithTheCount) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> range(0.5, 2000.0);  // 12 binary exponents
  takens::app::MedianHistogram h;
  for (int i = 0; i < 10000; ++i) h.add(range(rng));
  const std::size_t small = h.bytes();
  for (int i = 0; i < 1000000; ++i) h.add(range(rng));
  EXPECT_EQ(h.bytes(), small);
  EXPECT_LE(small, 2048 * sizeof(void*) + 12 * 4096);
  EXPECT_EQ(h.count(), 1010000u);
}

// The replay's medians against the exact medians of the same origins (from the sink).
TEST(Replay, MediansMatchTheExactOnesWithinTheBound) {
  const auto path = write_sine_log("replay_median.csv", 900);
  takens::app::ReplaySettings o;
  o.context = 60;
  o.delays = 20;
  o.horizons = {5, 10};
  o.methods = {takens::app::StreamMethod::kRobust};
  std::vector<std::vector<double>> errors(2);  // zero-order hold, "all", per horizon
  const auto r = takens::app::replay({path}, o, [&](const takens::app::OriginForecast& f) {
    const Eigen::MatrixXd diff = f.forecasts[1] - f.truth;  // zero-order hold
    for (int i = 0; i < 2; ++i) {
      const int h = o.horizons[static_cast<std::size_t>(i)];
      errors[static_cast<std::size_t>(i)].push_back(diff.leftCols(h).squaredNorm() /
                                                    double(diff.rows() * h));
    }
  });
  ASSERT_GT(r.origins_scored, 800);
  for (std::size_t i = 0; i < 2; ++i) {
    const double exact = exact_median(errors[i]);
    const double got = row(r, "zero", "all").median[i];
    EXPECT_LE(std::abs(got - exact) / exact, takens::app::MedianHistogram::kRelativeError);
    double sum = 0;
    for (double e : errors[i]) sum += e;
    EXPECT_NEAR(row(r, "zero", "all").mean[i], sum / double(errors[i].size()), 1e-12 * sum);
  }
}

// --realtime does not sleep through a jump in the timestamps; it says so.
TEST(Replay, RealtimeDoesNotSleepThroughAHugeTimeJump) {
  AccelerometerLog log;
  log.header.sites = {"Root"};
  log.header.rate_hz = 100;
  const int n = 80;
  log.t_s.resize(n);
  log.accel.resize(3, n);
  log.present.setConstant(1, n, true);
  for (int k = 0; k < n; ++k) {
    log.t_s(k) = k / 100.0 + (k >= 40 ? 1e6 : 0.0);
    for (int c = 0; c < 3; ++c) log.accel(c, k) = std::sin(0.1 * k + c);
  }
  const std::string path = testing::TempDir() + "replay_jump.csv";
  takens::sim::write_log(path, log);
  takens::app::ReplaySettings o;
  o.context = 20;
  o.delays = 5;
  o.horizons = {5};
  o.realtime = true;
  std::vector<std::string> warnings;
  o.warn = [&](const std::string& w) { warnings.push_back(w); };
  const auto start = std::chrono::steady_clock::now();
  const auto r = takens::app::replay({path}, o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(s, 5.0);
  EXPECT_GE(s, 0.75);  // the 0.79 s either side of the jump are paced
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("time jumps by 1000000"), std::string::npos) << warnings[0];
  EXPECT_EQ(r.frames, n);
}

// Replay takes as many sensors as record writes (32 = 96 channels).
TEST(Replay, TakesThirtyTwoSensors) {
  AccelerometerLog log;
  const int sensors = 32, n = 140;
  for (int s = 0; s < sensors; ++s)
    log.header.sites.push_back(std::string("S").append(std::to_string(s)));
  log.header.rate_hz = 100;
  log.t_s.resize(n);
  log.accel.resize(3 * sensors, n);
  log.present.setConstant(sensors, n, true);
  for (int k = 0; k < n; ++k) {
    log.t_s(k) = k / 100.0;
    for (int c = 0; c < 3 * sensors; ++c) log.accel(c, k) = std::sin(0.05 * k * (1 + c % 5) + c);
  }
  const std::string path = testing::TempDir() + "replay_32.csv";
  takens::sim::write_log(path, log);
  takens::app::ReplaySettings o;
  o.context = 100;
  o.delays = 60;
  o.horizons = {10};
  o.stride = 10;
  o.methods = {takens::app::StreamMethod::kRobust, takens::app::StreamMethod::kPaper};
  const auto r = takens::app::replay({path}, o);
  EXPECT_EQ(r.targets.size(), 32u);
  EXPECT_EQ(r.origins_scored, 4);  // origins 99, 109, 119, 129
  EXPECT_TRUE(std::isfinite(row(r, "robust", "all").mean[0]));
  EXPECT_TRUE(std::isfinite(row(r, "dmdd", "all").mean[0]));
}

}  // namespace
