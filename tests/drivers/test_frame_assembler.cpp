// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <set>
#include <vector>

#include "takens/drivers/frame_assembler.hpp"

namespace td = takens::drivers;

namespace {

// A sample whose values encode (sensor, sample index), so a frame shows which samples it took.
td::TimedSample sample(std::size_t sensor, std::uint64_t k, std::uint64_t device_us,
                       std::uint64_t arrival_us, bool device_time = true) {
  td::TimedSample s;
  s.has_device_time = device_time;
  s.device_time_us = device_us;
  s.arrival_us = arrival_us;
  s.accel_mps2 = {static_cast<double>(sensor), static_cast<double>(k), 9.81};
  return s;
}

struct Sim {
  std::size_t sensors = 3;
  double rate_hz = 100;
  double seconds = 10;
  double drift_ppm[4] = {0, 0, 0, 0};                // device clock rate error per sensor
  std::uint64_t phase_us[4] = {0, 1500, 3000, 700};  // sampling phase per sensor
  std::uint64_t latency_us = 3000;                   // fixed transport latency
  std::uint64_t jitter_us = 0;                       // plus uniform 0..jitter
  std::uint64_t burst_every = 0;  // deliver in bursts of this many samples (FTDI 16 ms)
  std::set<std::pair<std::size_t, std::uint64_t>> drop;  // (sensor, k) never delivered
  bool device_time = true;
  std::uint32_t seed = 1;
};

struct Result {
  std::vector<td::Frame> frames;
  td::AssemblerStats stats;
  std::uint64_t missing = 0;  // in the frames kept (the probe frame after the data excluded)
};

Result run(const Sim& sim, td::AssemblerSettings set) {
  set.sensors = sim.sensors;
  set.rate_hz = sim.rate_hz;
  td::FrameAssembler a(set);
  std::mt19937 rng(sim.seed);
  std::uniform_int_distribution<std::uint64_t> jit(0, sim.jitter_us);
  struct Ev {
    std::uint64_t arrival;
    std::size_t sensor;
    td::TimedSample s;
  };
  std::vector<Ev> evs;
  const auto n = static_cast<std::uint64_t>(sim.seconds * sim.rate_hz);
  const double period = 1e6 / sim.rate_hz;
  for (std::size_t i = 0; i < sim.sensors; ++i)
    for (std::uint64_t k = 0; k < n; ++k) {
      const double host_sample =
          1e6 + static_cast<double>(sim.phase_us[i]) + static_cast<double>(k) * period;
      // The device clock counts at (1 + drift) the host's rate, from its own zero.
      const auto device = static_cast<std::uint64_t>(
          5e5 * static_cast<double>(i + 1) + (host_sample - 1e6) * (1 + sim.drift_ppm[i] * 1e-6));
      std::uint64_t arrival = static_cast<std::uint64_t>(host_sample) + sim.latency_us + jit(rng);
      if (sim.burst_every > 0) {
        const std::uint64_t b =
            static_cast<std::uint64_t>(static_cast<double>(sim.burst_every) * period);
        arrival = (arrival / b + 1) * b;
      }
      if (sim.drop.count({i, k})) continue;
      evs.push_back({arrival, i, sample(i, k, device, arrival, sim.device_time)});
    }
  std::stable_sort(evs.begin(), evs.end(),
                   [](const Ev& x, const Ev& y) { return x.arrival < y.arrival; });
  Result r;
  for (auto& e : evs) {
    a.push(e.sensor, e.s);
    while (auto f = a.pop(e.arrival)) r.frames.push_back(*f);
  }
  const std::uint64_t end = evs.empty() ? 0 : evs.back().arrival + 1000000;
  while (auto f = a.pop(end)) {
    if (f->missing() == f->sensors) break;  // past the end of the data
    r.frames.push_back(*f);
  }
  r.stats = a.stats();
  for (const auto& f : r.frames) r.missing += f.missing();
  if (getenv("TK_DEBUG"))
    for (const auto& f : r.frames)
      if (f.index < 3 || f.index + 3 > r.frames.size() || f.missing())
        std::printf("frame %llu t=%llu: %d/%g %d/%g %d/%g\n", (unsigned long long)f.index,
                    (unsigned long long)f.time_us, f.present[0], f.accel_mps2[0][1], f.present[1],
                    f.accel_mps2[1][1], f.present[2], f.accel_mps2[2][1]);
  return r;
}

// Frame k must hold sample k of every sensor (all sensors sample at the frame rate here).
void expect_aligned(const Result& r, std::size_t sensors, std::uint64_t frames) {
  ASSERT_EQ(r.frames.size(), frames);
  for (const auto& f : r.frames)
    for (std::size_t i = 0; i < sensors; ++i)
      if (f.present[i]) {
        EXPECT_EQ(f.accel_mps2[i][0], static_cast<double>(i));
        EXPECT_EQ(f.accel_mps2[i][1], static_cast<double>(f.index))
            << "sensor " << i << " frame " << f.index;
      }
}

}  // namespace

TEST(FrameAssembler, AlignedSensorsWithJitterGiveEveryFrameWhole) {
  Sim sim;
  sim.jitter_us = 4000;  // transport jitter of up to 0.4 periods
  auto r = run(sim, {});
  expect_aligned(r, 3, 1000);
  EXPECT_EQ(r.missing, 0u);
  EXPECT_EQ(r.stats.samples_used, 3000u);
  EXPECT_EQ(r.stats.samples_late, 0u);
  // Sensor 2 samples 3 ms after sensor 0; the offset estimates add a few hundred us at most.
  for (const auto& f : r.frames) EXPECT_NEAR(static_cast<double>(f.skew_us[2]), 3000.0, 700.0);
}

TEST(FrameAssembler, DroppedSamplesAreMarkedMissingNeverInvented) {
  Sim sim;
  sim.jitter_us = 2000;
  sim.drop = {{0, 10}, {1, 11}, {1, 12}, {2, 500}, {2, 999}};
  auto r = run(sim, {});
  expect_aligned(r, 3, 1000);
  EXPECT_EQ(r.missing, 5u);
  EXPECT_EQ(r.stats.samples_used, 3000u - 5u);
  EXPECT_FALSE(r.frames[10].present[0]);
  EXPECT_FALSE(r.frames[11].present[1]);
  EXPECT_FALSE(r.frames[12].present[1]);
  EXPECT_FALSE(r.frames[500].present[2]);
  EXPECT_TRUE(r.frames[500].present[0]);
  EXPECT_FALSE(r.frames[999].present[2]);
}

TEST(FrameAssembler, FollowsClockDriftThroughDeviceTimestamps) {
  Sim sim;
  sim.seconds = 120;
  sim.drift_ppm[1] = 300;  // 36 ms over the run: more than three periods
  sim.drift_ppm[2] = -250;
  sim.jitter_us = 3000;
  auto r = run(sim, {});
  expect_aligned(r, 3, 12000);
  EXPECT_EQ(r.missing, 0u);
}

TEST(FrameAssembler, BurstyDeliveryLikeAnFtdiLatencyTimer) {
  Sim sim;
  sim.burst_every = 2;  // 20 ms bursts at 100 Hz
  auto r = run(sim, {});
  expect_aligned(r, 3, 1000);
  EXPECT_EQ(r.missing, 0u);
}

TEST(FrameAssembler, ArrivalTimesWhenThereAreNoDeviceTimestamps) {
  Sim sim;
  sim.device_time = false;
  sim.jitter_us = 1500;
  sim.phase_us[1] = 0;
  sim.phase_us[2] = 500;
  auto r = run(sim, {});
  expect_aligned(r, 3, 1000);
  EXPECT_EQ(r.missing, 0u);
}

TEST(FrameAssembler, SilentSensorIsMissingAfterTheLatencyBound) {
  td::AssemblerSettings s;
  s.sensors = 2;
  s.rate_hz = 100;
  s.max_latency_us = 50000;
  td::FrameAssembler a(s);
  std::vector<td::Frame> frames;
  for (std::uint64_t k = 0; k < 100; ++k) {
    const std::uint64_t t = 1000000 + k * 10000;
    a.push(0, sample(0, k, t, t + 2000));
    while (auto f = a.pop(t + 2000)) frames.push_back(*f);
  }
  // Sensor 1 never spoke: frames still come, 50 ms behind, with it missing.
  ASSERT_GE(frames.size(), 94u);
  for (const auto& f : frames) {
    EXPECT_TRUE(f.present[0]);
    EXPECT_FALSE(f.present[1]);
    EXPECT_EQ(f.accel_mps2[0][1], static_cast<double>(f.index));
  }
  EXPECT_EQ(a.stats().missing, frames.size());
}

TEST(FrameAssembler, LateSamplesAndFasterSensorsAreCounted) {
  td::AssemblerSettings s;
  s.sensors = 2;
  s.rate_hz = 50;
  td::FrameAssembler a(s);
  std::uint64_t frames = 0;
  // Sensor 0 at 50 Hz, sensor 1 at 100 Hz (every other sample is surplus).
  for (std::uint64_t k = 0; k < 200; ++k) {
    const std::uint64_t t = 1000000 + k * 10000;
    if (k % 2 == 0) a.push(0, sample(0, k / 2, t, t + 1000));
    a.push(1, sample(1, k, t, t + 1000));
    while (auto f = a.pop(t + 1000)) {
      ++frames;
      EXPECT_EQ(f->missing(), 0u);
      EXPECT_EQ(f->accel_mps2[1][1], static_cast<double>(2 * f->index));
    }
  }
  EXPECT_GE(a.stats().samples_unused, 95u);
  // A sample for a frame already emitted.
  a.push(0, sample(0, 0, 1000000, 5000000));
  EXPECT_EQ(a.stats().samples_late, 1u);
  a.push(7, sample(7, 0, 0, 0));
  EXPECT_EQ(a.stats().bad_sensor, 1u);
  EXPECT_EQ(frames, a.stats().frames_out);
}

// Capacity: M17's 17 sensors and the full kMaxSensors, each on its own device clock and phase,
// one sample lost: every frame holds sample k of every sensor but the lost one; a sensor index
// past the capacity (settings asking for more are clamped) is counted, never stored.
TEST(FrameAssembler, SeventeenAndMaxSensorsLineUp) {
  for (const std::size_t n : {std::size_t{17}, td::kMaxSensors}) {
    td::AssemblerSettings s;
    s.sensors = n;
    s.rate_hz = 100;
    auto a = std::make_unique<td::FrameAssembler>(s);
    std::vector<td::Frame> frames;
    const std::uint64_t lost_k = 40, lost_sensor = n - 1;
    for (std::uint64_t k = 0; k < 200; ++k)
      for (std::size_t i = 0; i < n; ++i) {
        if (k == lost_k && i == lost_sensor) continue;
        const std::uint64_t host = 1000000 + k * 10000 + 100 * i;  // phase 0..3.1 ms
        a->push(i, sample(i, k, 7000000 * (i + 1) + k * 10000, host + 2000));
        while (auto f = a->pop(host + 2000)) frames.push_back(*f);
      }
    ASSERT_GE(frames.size(), 150u) << n;
    for (const auto& f : frames) {
      ASSERT_EQ(f.sensors, n);
      for (std::size_t i = 0; i < n; ++i) {
        const bool lost = f.index == lost_k && i == lost_sensor;
        EXPECT_EQ(f.present[i], !lost) << n << " sensors, frame " << f.index << ", sensor " << i;
        if (lost) continue;
        EXPECT_EQ(f.accel_mps2[i][0], static_cast<double>(i));
        EXPECT_EQ(f.accel_mps2[i][1], static_cast<double>(f.index));
      }
    }
    EXPECT_EQ(a->stats().missing, 1u) << n;
  }
  td::AssemblerSettings s;
  s.sensors = td::kMaxSensors + 5;
  auto a = std::make_unique<td::FrameAssembler>(s);
  a->push(td::kMaxSensors, sample(0, 0, 0, 0));
  EXPECT_EQ(a->stats().bad_sensor, 1u);
}

// A device left streaming unread sends its backlog in a burst once the port is read: 4 s of
// samples from before the session's start arrive within 50 ms of it, then the stream goes on in
// real time. The backlog is stale: dropped and counted (never frames), frame 0 is at the start,
// and every sample is accounted for.
TEST(FrameAssembler, ABacklogFromBeforeTheStartIsStaleNotFrames) {
  td::AssemblerSettings set;
  set.rate_hz = 100;
  set.sensors = 1;
  const std::uint64_t start = 10'000'000, period = 10'000, latency = 2'000;
  set.start_us = start;
  td::FrameAssembler a(set);
  // Device time d is host time d + latency when fresh; the backlog's 400 samples (device times
  // start - 4 s .. start) all arrive in the burst.
  std::uint64_t k = 0, now = start, frames = 0, first_frame_us = 0;
  auto pop_all = [&] {
    while (auto f = a.pop(now)) {
      if (frames++ == 0) first_frame_us = f->time_us;
      if (f->present[0])
        EXPECT_GE(f->accel_mps2[0][1], 400.0) << "a backlog sample in frame " << f->index;
    }
  };
  for (; k < 400; ++k) {
    now = start + 5'000 + k * 100;  // 400 samples in 40 ms
    a.push(0, sample(0, k, start - 4'000'000 + k * period - latency, now));
    if (k % 20 == 0) pop_all();
  }
  for (; k < 600; ++k) {  // then fresh, in real time
    now = std::max(now, start + (k - 400) * period + latency);
    a.push(0, sample(0, k, start + (k - 400) * period, now));
    pop_all();
  }
  const std::uint64_t frames_of_data = frames;
  now += 1'000'000;
  pop_all();  // the frames after the data: missing
  const auto& st = a.stats();
  EXPECT_EQ(st.samples_stale, 400u);
  EXPECT_EQ(st.samples_used, 200u);
  EXPECT_EQ(st.samples_in, st.samples_used + st.samples_unused + st.samples_late +
                               st.queue_overflows + st.samples_stale);
  EXPECT_LE(frames_of_data, 201u);
  EXPECT_NEAR(static_cast<double>(first_frame_us), static_cast<double>(start + latency), 5'000.0);
}

// A latency bound longer than the queue's span (2 s at 100 Hz; 128 samples are 1.28 s) does not
// make frame 0 wait until the queue overflows.
TEST(FrameAssembler, ALongLatencyBoundOverflowsNothingBeforeFrameZero) {
  td::AssemblerSettings set;
  set.rate_hz = 100;
  set.sensors = 1;
  set.max_latency_us = 2'000'000;
  td::FrameAssembler a(set);
  std::uint64_t now = 0, frames = 0;
  for (std::uint64_t k = 0; k < 300; ++k) {
    now = 1'000'000 + k * 10'000 + 2'000;
    a.push(0, sample(0, k, k * 10'000, now));
    while (auto f = a.pop(now)) frames += f->present[0] ? 1 : 0;
  }
  EXPECT_EQ(a.stats().queue_overflows, 0u);
  EXPECT_GE(frames, 290u);
}

// Sensor 1 samples half a period after sensor 0 (whose first sample puts frame 0), with its times
// jittering uniformly over a quarter period about that midpoint between frame times (no device
// times: its arrival times are its times). Nearest-frame assignment alone moved its samples from
// one frame to the next and back: a frame with two of them (one unused) beside an empty one. The
// hysteresis keeps every one of its samples, one per frame and in order, none more than 5/8 of a
// period from its frame time. Then its phase moves on by a fifth of a period, past the band the
// hysteresis holds: once one of its samples is beyond 5/8 of a period they go to the nearer
// frame, none is lost in the turn, and none stays further than half a period from its frame.
TEST(FrameAssembler, JitterAboutTheMidpointBetweenFramesFlipsNoSample) {
  td::AssemblerSettings s;
  s.sensors = 2;
  s.rate_hz = 100;
  td::FrameAssembler a(s);
  const std::int64_t period = 10000, latency = 2000;
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::int64_t> jitter(-period / 8 + 1, period / 8 - 1);
  std::vector<td::Frame> frames;
  const std::uint64_t n = 1000, turn = 600;  // the phase moves at sample `turn`
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::int64_t t = 1000000 + static_cast<std::int64_t>(k) * period;
    const std::int64_t phase = k < turn ? period / 2 : period / 2 + period / 5;
    const auto t0 = static_cast<std::uint64_t>(t + latency);
    const auto t1 = static_cast<std::uint64_t>(t + phase + jitter(rng) + latency);
    a.push(0, sample(0, k, 0, t0, false));
    while (auto f = a.pop(t0)) frames.push_back(*f);
    a.push(1, sample(1, k, 0, t1, false));
    while (auto f = a.pop(t1)) frames.push_back(*f);
  }
  while (auto f = a.pop(1000000 + (n + 100) * period)) frames.push_back(*f);
  const auto& st = a.stats();
  EXPECT_EQ(st.samples_used, 2 * n);
  EXPECT_EQ(st.samples_unused, 0u);
  EXPECT_EQ(st.samples_late, 0u);
  double prev = -1;
  std::size_t empty = 0;
  for (const auto& f : frames) {
    if (f.index >= n) break;  // past sensor 0's data
    ASSERT_TRUE(f.present[0]) << "frame " << f.index;
    EXPECT_EQ(f.accel_mps2[0][1], static_cast<double>(f.index));
    if (!f.present[1]) {
      ++empty;
      continue;
    }
    const double k = f.accel_mps2[1][1];
    EXPECT_GT(k, prev) << "frame " << f.index;
    prev = k;
    EXPECT_LE(std::abs(f.skew_us[1]), 5 * period / 8) << "frame " << f.index;
    if (k >= turn + 20) {  // the first beyond 5/8 of a period has gone to the next frame
      EXPECT_LE(std::abs(f.skew_us[1]), period / 2) << "frame " << f.index << " after the turn";
    }
  }
  // Sensor 1's first sample is after frame 0 or in it; its last may be after sensor 0's last.
  EXPECT_LE(empty, 2u);
}
