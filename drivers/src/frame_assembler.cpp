// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/frame_assembler.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace takens::drivers {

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
  if (started_ && next_ > 0 && host_time(sensor, p) < frame_time(next_) - tolerance_us_) {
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
    if (!seen_[i] || host_time(i, newest_[i]) <= T + tolerance_us_) all_past = false;
  const bool old =
      static_cast<std::int64_t>(now_us) >= T + static_cast<std::int64_t>(settings_.max_latency_us);
  if (!all_past && !old) return std::nullopt;

  Frame f;
  f.index = next_;
  f.time_us = static_cast<std::uint64_t>(std::max<std::int64_t>(T, 0));
  f.sensors = settings_.sensors;
  for (std::size_t i = 0; i < settings_.sensors; ++i) {
    Queue& q = queues_[i];
    // Samples before this frame's window can no longer be used.
    while (q.size > 0 && host_time(i, q.at(0)) < T - tolerance_us_) {
      q.pop_front();
      ++stats_.samples_unused;
    }
    // Nearest sample within the window (queues are in arrival order; times mostly increase).
    std::size_t best = q.size;
    std::int64_t best_d = 0;
    for (std::size_t j = 0; j < q.size; ++j) {
      const std::int64_t d = host_time(i, q.at(j)) - T;
      if (std::llabs(d) > tolerance_us_) continue;
      if (best == q.size || std::llabs(d) < std::llabs(best_d)) {
        best = j;
        best_d = d;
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
    // The chosen sample and the window's others before it are consumed; the rest stay (a sample
    // after the frame time may be the nearest to the next frame only if it is past this window).
    for (std::size_t j = 0; j <= best; ++j) {
      if (j < best) ++stats_.samples_unused;
      q.pop_front();
    }
    // Remaining samples still inside this window can serve no later frame nearer than this one;
    // they stay only if they are also within the next frame's window.
    while (q.size > 0 && host_time(i, q.at(0)) < frame_time(next_ + 1) - tolerance_us_) {
      q.pop_front();
      ++stats_.samples_unused;
    }
  }
  ++next_;
  ++stats_.frames_out;
  return f;
}

}  // namespace takens::drivers
