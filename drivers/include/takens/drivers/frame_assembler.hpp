// SPDX-License-Identifier: Apache-2.0
// The frame assembler: per-sensor timestamped samples in (five sensors on five ports, or one
// hub), synchronous frames at a fixed rate out. Each sensor's samples are put on the host clock:
// with device timestamps, through an offset that follows the lower envelope of
// (arrival - device time), so that transport jitter (always late, never early) drops out and a
// bounded clock drift is followed; without them, the arrival time is used as is. Frame k is at
// t0 + k / rate_hz; each sensor contributes the sample nearest the frame time within a tolerance
// (half a period by default), or is marked missing: nothing is interpolated or invented. A frame
// is emitted once every sensor has delivered past it, or when it is `max_latency_us` old.
// A sensor whose samples fall about halfway between two frame times keeps the frame it was given
// (hysteresis, see kHysteresisPeriods in frame_assembler.cpp): jitter of its times smaller than a
// quarter period does not move its samples from one frame to the next and back.
// Device times are mapped onto the host clock when a frame is built (with the offset estimate of
// that moment), and the first frame waits `max_latency_us` (at most half the queue's span) after
// the first sample, so the offset estimate has settled before frame times are fixed. A sample whose
// time on the host clock is before the session's start (`start_us`: a device's own backlog, sent
// late in a burst once the port is read, as a device left streaming unread does) is stale: dropped
// and counted, and frame 0 is never before the start.
//
// Cost: fixed capacity (kMaxSensors sensors, kQueueCapacity pending samples each: its size is
// in drivers/README.md, Sizes; allocate it once rather than on a small stack), no allocation;
// push() is O(1),
// pop() O(sensors x pending). Pure: the caller passes the times.
#pragma once

#include "takens/drivers/limits.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

namespace takens::drivers {

struct AssemblerSettings {
  double rate_hz = 50.0;
  std::size_t sensors = 1;
  std::uint32_t tolerance_us = 0;         // 0: half the frame period
  std::uint32_t max_latency_us = 100000;  // emit a frame at most this long after its time
  double max_drift_ppm = 1000.0;          // how fast a device clock may drift against the host's
  std::uint64_t start_us = 0;             // host clock: the session's start (0: none)
};

struct TimedSample {
  std::uint64_t arrival_us = 0;  // host clock, when the bytes arrived
  bool has_device_time = false;
  std::uint64_t device_time_us = 0;  // the sensor's own clock, if the protocol has one
  std::array<double, 3> accel_mps2{};
};

struct Frame {
  std::uint64_t index = 0;    // k
  std::uint64_t time_us = 0;  // host clock: t0 + k * period
  std::size_t sensors = 0;
  std::array<std::array<double, 3>, kMaxSensors> accel_mps2{};
  std::array<bool, kMaxSensors> present{};
  // Sample time minus frame time (host clock) of each present sensor.
  std::array<std::int64_t, kMaxSensors> skew_us{};
  std::size_t missing() const;
};

struct AssemblerStats {
  std::uint64_t samples_in = 0;
  std::uint64_t samples_used = 0;
  std::uint64_t samples_unused = 0;   // not nearest to any frame (faster sensor, duplicates)
  std::uint64_t samples_late = 0;     // arrived after their frame was emitted
  std::uint64_t queue_overflows = 0;  // oldest pending sample dropped: pop() not called enough
  std::uint64_t samples_stale = 0;    // from before start_us (a backlog), dropped
  std::uint64_t frames_out = 0;
  std::uint64_t missing = 0;     // sensor slots marked missing, over all frames
  std::uint64_t bad_sensor = 0;  // push() with an index >= sensors
};

class FrameAssembler {
 public:
  static constexpr std::size_t kQueueCapacity = 128;
  explicit FrameAssembler(const AssemblerSettings& s);

  void push(std::size_t sensor, const TimedSample& s);
  // The next frame that is complete, or old enough at host time now_us; nullopt otherwise.
  std::optional<Frame> pop(std::uint64_t now_us);

  const AssemblerStats& stats() const { return stats_; }
  // Current estimate of (host - device) clock offset of a sensor with device timestamps.
  std::optional<std::int64_t> clock_offset_us(std::size_t sensor) const;
  std::uint64_t period_us() const { return period_us_; }

 private:
  struct Pending {
    std::int64_t raw_us;  // device time, or arrival time when the sample had none
    bool device;
    std::array<double, 3> v;
  };
  struct Queue {
    std::array<Pending, kQueueCapacity> items{};
    std::size_t head = 0, size = 0;
    Pending& at(std::size_t i) { return items[(head + i) % kQueueCapacity]; }
    const Pending& at(std::size_t i) const { return items[(head + i) % kQueueCapacity]; }
    void pop_front() {
      head = (head + 1) % kQueueCapacity;
      --size;
    }
  };
  struct Clock {
    bool init = false;
    std::int64_t offset_us = 0;
    std::uint64_t last_device_us = 0;
  };
  std::int64_t frame_time(std::uint64_t k) const;
  bool stale(std::size_t sensor, const Pending& p) const {
    return settings_.start_us > 0 &&
           host_time(sensor, p) < static_cast<std::int64_t>(settings_.start_us) - tolerance_us_;
  }
  std::int64_t host_time(std::size_t sensor, const Pending& p) const {
    return p.device ? p.raw_us + clocks_[sensor].offset_us : p.raw_us;
  }
  // The sensor's window around a frame time, as offsets from it: the tolerance, moved by the
  // hysteresis toward the side its last sample fell on.
  std::int64_t window_lo_us(std::size_t sensor) const {
    return lean_[sensor] * hysteresis_us_ - tolerance_us_;
  }
  std::int64_t window_hi_us(std::size_t sensor) const {
    return lean_[sensor] * hysteresis_us_ + tolerance_us_;
  }

  AssemblerSettings settings_;
  std::uint64_t period_us_ = 20000;
  std::int64_t tolerance_us_ = 10000;
  std::int64_t hysteresis_us_ = 0;  // how far a sensor's window moves toward its lean
  // -1, 0, +1: the side of the frame time the sensor's last used sample was on, when it was more
  // than a quarter period from it (0 otherwise).
  std::array<std::int8_t, kMaxSensors> lean_{};
  std::array<Queue, kMaxSensors> queues_{};
  std::array<Clock, kMaxSensors> clocks_{};
  std::array<Pending, kMaxSensors> newest_{};
  std::array<bool, kMaxSensors> seen_{};
  bool any_ = false;
  std::uint64_t first_arrival_us_ = 0;
  bool started_ = false;
  std::int64_t t0_us_ = 0;
  std::uint64_t next_ = 0;  // index of the next frame to emit
  AssemblerStats stats_;
};

}  // namespace takens::drivers
