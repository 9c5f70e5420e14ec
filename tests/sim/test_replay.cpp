#include "takens/sim/replay.hpp"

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

const takens::sim::ReplayRow& row(const takens::sim::ReplayResult& r, const std::string& method,
                                  const std::string& site) {
  for (const auto& x : r.rows)
    if (x.method == method && x.site == site) return x;
  throw std::runtime_error("no row");
}

TEST(Replay, ForecastsANoiseFreeSumOfSinusoidsExactly) {
  const auto path = write_sine_log("replay_sine.csv", 300);
  takens::sim::ReplayOptions o;
  o.context = 60;
  o.delays = 20;
  o.horizons = {5, 10};
  o.stride = 10;
  o.methods = {takens::sim::StreamMethod::robust, takens::sim::StreamMethod::paper};
  const auto r = takens::sim::replay({path}, o);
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
  const auto r2 = takens::sim::replay({path, path}, o);
  EXPECT_EQ(r2.origins_scored, 48);
  EXPECT_NEAR(row(r2, "zero", "all").mean[0], row(r, "zero", "all").mean[0], 1e-12);
}

TEST(Replay, DroppedSamplesAreNeverFilledAndAreCounted) {
  // A drop at frame 100: origins whose 10-frame future holds it are not scored, and the stream
  // restarts after it (no window spans the gap).
  const auto path = write_sine_log("replay_drop.csv", 300, {100});
  takens::sim::ReplayOptions o;
  o.context = 60;
  o.delays = 20;
  o.horizons = {10};
  o.stride = 1;
  o.methods = {takens::sim::StreamMethod::paper};
  const auto r = takens::sim::replay({path}, o);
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
  takens::sim::ReplayOptions o;
  o.context = 60;
  o.delays = 20;
  o.horizons = {5};
  const auto r = takens::sim::replay({path}, o);
  EXPECT_EQ(r.frames, 200);
  EXPECT_EQ(r.truncated_logs, 1);
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_NE(r.notes[0].find("cut off"), std::string::npos);
}

TEST(Replay, BadOptionsAndSites) {
  const auto path = write_sine_log("replay_bad.csv", 100);
  takens::sim::ReplayOptions o;
  o.context = 50;
  o.delays = 80;
  EXPECT_THROW(takens::sim::replay({path}, o), takens::sim::Error);
  o.delays = 10;
  o.sites = {"LeftFoot"};
  EXPECT_THROW(takens::sim::replay({path}, o), takens::sim::Error);
  o.sites = {"Root"};
  o.targets = {"RightHand"};
  EXPECT_THROW(takens::sim::replay({path}, o), takens::sim::Error);
  EXPECT_THROW(takens::sim::replay({"/nonexistent.csv"}, takens::sim::ReplayOptions{}),
               takens::sim::Error);
}

}  // namespace

namespace {

TEST(Replay, RealtimePacesTheRowsByTheirTimestamps) {
  // 60 rows at 100 Hz span 0.59 s: paced, the replay cannot end sooner.
  const auto path = write_sine_log("replay_realtime.csv", 60);
  takens::sim::ReplayOptions o;
  o.context = 30;
  o.delays = 10;
  o.horizons = {5};
  o.realtime = true;
  const auto start = std::chrono::steady_clock::now();
  const auto r = takens::sim::replay({path}, o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(s, 0.58);
  EXPECT_EQ(r.frames, 60);
}

}  // namespace
