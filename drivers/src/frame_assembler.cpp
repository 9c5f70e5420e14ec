// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/frame_assembler.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace takens::drivers {

namespace {

// Hysteresis of a sensor's frame. With the default tolerance the windows of consecutive frames
// meet halfway between their times, so the samples of a sensor that falls about there (a device
// restarted at that phase of the frame grid, a second device sampling half a period after the
// first) went to one frame or the next as their times jittered by a few hundred microseconds:
// two samples in one window (one unused) and an empty window beside it, over and over. So once a
// sensor's last sample was more than a quarter period from its frame time (in the outer half of
// the window), its window is moved an eighth of a period toward that side, and the sample
// nearest the window's centre is taken. For a sensor whose times jitter within a quarter period,
// peak to peak, about a phase p of the frame grid (|p| <= 1/2 period):
// - if they all stay within 3/8 of a period of the frame times, they are inside every position
//   of the window (the three positions share -3/8 .. 3/8): no lean moves them;
// - else every one is more than a quarter period from the frame time on p's side (p beyond 1/4
//   and jitter of +-1/8): the first taken on that side leans the window toward them, which then
//   reaches 5/8 of a period on that side and so holds them all, one per frame, from then on. A
//   sensor that came from the other lean (a restart at another phase) can lose one sample in
//   the turn, once.
// A phase that moves further than 1/8 past the midpoint goes to the next frame: the lean holds
// samples against jitter, not against a real change of phase, and no sample is more than 5/8 of
// a period from its frame time. An eighth is the least that holds a quarter period of jitter;
// more would hold samples nearer another frame time and delay frames further (a frame waits for
// every sensor to deliver past its window). In periods, so the rule is the same at every rate.
// With a tolerance under half a period the windows do not meet, a sample between them is
// unused rather than flipped, and there is no hysteresis.
constexpr double kHysteresisPeriods = 1.0 / 8;
constexpr double kLeanPeriods = 1.0 / 4;  // a last sample further than this from its frame leans

}  // namespace

std::size_t Frame::missing() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < sensors; ++i) n += present[i] ? 0 : 1;
  return n;
}

FrameAssembler::FrameAssembler(const AssemblerSettings& s) : settings_(s) {
  settings_.sensors = std::min(settings_.sensors, kMaxSensors);
  const double rate = settings_.rate_hz > 0 ? settings_.rate_hz : 50.0;
  period_us_ = static_cast<std::uint64_t>(std::llround(1e6 / rate));
  if (period_us_ == 0) period_us_ = 1;
  tolerance_us_ = settings_.tolerance_us > 0 ? static_cast<std::int64_t>(settings_.tolerance_us)
                                             : static_cast<std::int64_t>(period_us_ / 2);
  if (2 * tolerance_us_ >= static_cast<std::int64_t>(period_us_))
    hysteresis_us_ = static_cast<std::int64_t>(
        std::llround(kHysteresisPeriods * static_cast<double>(period_us_)));
}

std::int64_t FrameAssembler::frame_time(std::uint64_t k) const {
  return t0_us_ + static_cast<std::int64_t>(k * period_us_);
}

std::optional<std::int64_t> FrameAssembler::clock_offset_us(std::size_t sensor) const {
  if (sensor >= settings_.sensors || !clocks_[sensor].init) return std::nullopt;
  return clocks_[sensor].offset_us;
}

void FrameAssembler::push(std::size_t sensor, const TimedSample& s) {
  ++stats_.samples_in;
  if (sensor >= settings_.sensors) {
    ++stats_.bad_sensor;
    return;
  }
  Pending p{static_cast<std::int64_t>(s.arrival_us), false, s.accel_mps2};
  if (s.has_device_time) {
    Clock& c = clocks_[sensor];
    const std::int64_t d =
        static_cast<std::int64_t>(s.arrival_us) - static_cast<std::int64_t>(s.device_time_us);
    if (!c.init) {
      c.init = true;
      c.offset_us = d;
    } else {
      // Lower envelope of (arrival - device), allowed to rise at the drift bound.
      const double dt = s.device_time_us > c.last_device_us
                            ? static_cast<double>(s.device_time_us - c.last_device_us)
                            : 0.0;
      const auto allowance =
          static_cast<std::int64_t>(std::ceil(dt * settings_.max_drift_ppm * 1e-6));
      c.offset_us = std::min(c.offset_us + allowance, d);
    }
    c.last_device_us = std::max(c.last_device_us, s.device_time_us);
    p = Pending{static_cast<std::int64_t>(s.device_time_us), true, s.accel_mps2};
  }
  if (!any_) {
    any_ = true;
    first_arrival_us_ = s.arrival_us;
  }
  // Too late for frames already emitted?
  if (started_ && next_ > 0 && host_time(sensor, p) < frame_time(next_) + window_lo_us(sensor)) {
    ++(stale(sensor, p) ? stats_.samples_stale : stats_.samples_late);
    return;
  }
  Queue& q = queues_[sensor];
  if (q.size == kQueueCapacity) {
    // A backlog's burst before frame 0 overflows the queue: its oldest samples are stale.
    ++(stale(sensor, q.at(0)) ? stats_.samples_stale : stats_.queue_overflows);
    q.pop_front();
  }
  q.at(q.size++) = p;
  if (!seen_[sensor] || p.raw_us > newest_[sensor].raw_us) newest_[sensor] = p;
  seen_[sensor] = true;
}

std::optional<Frame> FrameAssembler::pop(std::uint64_t now_us) {
  if (!any_) return std::nullopt;
  if (!started_) {
    // Let the clock offsets settle, drop what is from before the start, then put frame 0 at the
    // earliest pending sample.
    // (At most half the queue's span: a longer wait would overflow the queues before frame 0.)
    const std::uint64_t settle_us =
        std::min<std::uint64_t>(settings_.max_latency_us, kQueueCapacity / 2 * period_us_);
    if (now_us < first_arrival_us_ + settle_us) return std::nullopt;
    bool have = false;
    for (std::size_t i = 0; i < settings_.sensors; ++i) {
      Queue& q = queues_[i];
      std::size_t kept = 0;
      for (std::size_t j = 0; j < q.size; ++j) {
        if (stale(i, q.at(j))) {
          ++stats_.samples_stale;
          continue;
        }
        q.at(kept++) = q.at(j);
      }
      q.size = kept;
      if (seen_[i] && stale(i, newest_[i])) seen_[i] = false;
    }
    for (std::size_t i = 0; i < settings_.sensors; ++i)
      for (std::size_t j = 0; j < queues_[i].size; ++j) {
        const std::int64_t t = host_time(i, queues_[i].at(j));
        if (!have || t < t0_us_) t0_us_ = t;
        have = true;
      }
    if (!have) return std::nullopt;
    started_ = true;
  }
  const std::int64_t T = frame_time(next_);
  // Ready when every sensor delivered past the window, or the frame is old enough.
  bool all_past = true;
  for (std::size_t i = 0; i < settings_.sensors; ++i)
    if (!seen_[i] || host_time(i, newest_[i]) <= T + window_hi_us(i)) all_past = false;
  const bool old =
      static_cast<std::int64_t>(now_us) >= T + static_cast<std::int64_t>(settings_.max_latency_us);
  if (!all_past && !old) return std::nullopt;

  Frame f;
  f.index = next_;
  f.time_us = static_cast<std::uint64_t>(std::max<std::int64_t>(T, 0));
  f.sensors = settings_.sensors;
  for (std::size_t i = 0; i < settings_.sensors; ++i) {
    Queue& q = queues_[i];
    const std::int64_t lo = window_lo_us(i), hi = window_hi_us(i);
    const std::int64_t centre = lean_[i] * hysteresis_us_;
    // Samples before this frame's window can no longer be used.
    while (q.size > 0 && host_time(i, q.at(0)) < T + lo) {
      q.pop_front();
      ++stats_.samples_unused;
    }
    // Nearest the window's centre (queues are in arrival order; times mostly increase).
    std::size_t best = q.size;
    std::int64_t best_d = 0;
    for (std::size_t j = 0; j < q.size; ++j) {
      const std::int64_t d = host_time(i, q.at(j)) - T;
      if (d < lo || d > hi) continue;
      if (best == q.size || std::llabs(d - centre) < std::llabs(best_d - centre)) {
        best = j;
        best_d = d;
      }
    }
    // A sensor not leaning with a sample near each edge of the window: its samples straddle the
    // midpoint between frames, a period apart. The earlier is taken (no later frame can have it);
    // the lean it gives holds the later one for the next frame.
    if (lean_[i] == 0 && hysteresis_us_ > 0 && best < q.size &&
        best_d > tolerance_us_ - hysteresis_us_) {
      for (std::size_t j = 0; j < q.size; ++j) {
        const std::int64_t d = host_time(i, q.at(j)) - T;
        if (d >= lo && d < hysteresis_us_ - tolerance_us_) {
          best = j;
          best_d = d;
          break;
        }
      }
    }
    if (best == q.size) {
      f.present[i] = false;
      ++stats_.missing;
      continue;
    }
    f.present[i] = true;
    f.accel_mps2[i] = q.at(best).v;
    f.skew_us[i] = best_d;
    ++stats_.samples_used;
    const auto lean_us =
        static_cast<std::int64_t>(std::llround(kLeanPeriods * static_cast<double>(period_us_)));
    lean_[i] = best_d > lean_us ? 1 : best_d < -lean_us ? -1 : 0;
    // The chosen sample and the window's others before it are consumed; the rest stay (a sample
    // after the frame time may be the nearest to the next frame only if it is past this window).
    for (std::size_t j = 0; j <= best; ++j) {
      if (j < best) ++stats_.samples_unused;
      q.pop_front();
    }
    // Remaining samples still inside this window can serve no later frame nearer than this one;
    // they stay only if they are also within the next frame's window (with the new lean).
    while (q.size > 0 && host_time(i, q.at(0)) < frame_time(next_ + 1) + window_lo_us(i)) {
      q.pop_front();
      ++stats_.samples_unused;
    }
  }
  ++next_;
  ++stats_.frames_out;
  return f;
}

}  // namespace takens::drivers
