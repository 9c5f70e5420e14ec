// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/device_clock.hpp"

#include <algorithm>
#include <cmath>

namespace takens::drivers {

DeviceClock::DeviceClock(std::uint64_t period_us, std::uint64_t settle_us, double max_drift_ppm)
    : period_us_(std::max<std::int64_t>(static_cast<std::int64_t>(period_us), 1)),
      settle_us_(static_cast<std::int64_t>(settle_us)),
      max_drift_ppm_(max_drift_ppm) {}

// The assembler's rule (FrameAssembler::push), on the re-based times it will be given.
void DeviceClock::track(std::int64_t virtual_us, std::int64_t arrival_us) {
  const std::int64_t d = arrival_us - virtual_us;
  if (!init_) {
    init_ = true;
    envelope_us_ = d;
  } else {
    const double dt =
        virtual_us > last_virtual_us_ ? static_cast<double>(virtual_us - last_virtual_us_) : 0.0;
    const auto allowance = static_cast<std::int64_t>(std::ceil(dt * max_drift_ppm_ * 1e-6));
    envelope_us_ = std::min(envelope_us_ + allowance, d);
  }
  last_virtual_us_ = std::max(last_virtual_us_, virtual_us);
  last_arrival_us_ = arrival_us;
}

void DeviceClock::push(const TimedSample& in, std::vector<TimedSample>& out) {
  if (!in.has_device_time) {
    out.push_back(in);
    return;
  }
  const auto dev = static_cast<std::int64_t>(in.device_time_us);
  const auto arr = static_cast<std::int64_t>(in.arrival_us);
  if (init_ && !settling_) {
    const std::int64_t v = dev + adjust_us_;
    const std::int64_t elapsed = std::max<std::int64_t>(arr - last_arrival_us_, 0);
    // A clock that went back (the device restarted) or leapt ahead: re-based below.
    if (v < last_virtual_us_ || v > last_virtual_us_ + elapsed + 1000000) {
      settling_ = true;
      settle_until_us_ = arr + settle_us_;
      held_.clear();
      ++jumps_;
    }
  }
  if (settling_) {
    held_.push_back(in);
    if (arr >= settle_until_us_) anchor(out);
    return;
  }
  if (!init_) last_virtual_us_ = dev;
  track(dev + adjust_us_, arr);
  TimedSample s = in;
  s.device_time_us = static_cast<std::uint64_t>(dev + adjust_us_);
  out.push_back(s);
}

void DeviceClock::finish(std::vector<TimedSample>& out) {
  if (settling_ && !held_.empty()) anchor(out);
}

void DeviceClock::anchor(std::vector<TimedSample>& out) {
  const TimedSample* best = &held_.front();
  for (const auto& h : held_)
    if (static_cast<std::int64_t>(h.arrival_us - h.device_time_us) <
        static_cast<std::int64_t>(best->arrival_us - best->device_time_us))
      best = &h;
  // best: arrival - virtual = the envelope (its host time is its arrival, as the least-lag
  // sample's is on the old clock).
  adjust_us_ = static_cast<std::int64_t>(best->arrival_us) - envelope_us_ -
               static_cast<std::int64_t>(best->device_time_us);
  // The new clock continues after the old one (a burst that came with more lag than any sample
  // before could otherwise put the first held sample at or before the last one).
  const auto d0 = static_cast<std::int64_t>(held_.front().device_time_us);
  if (d0 + adjust_us_ <= last_virtual_us_) adjust_us_ = last_virtual_us_ + period_us_ - d0;
  settling_ = false;
  for (auto h : held_) {
    const std::int64_t v = static_cast<std::int64_t>(h.device_time_us) + adjust_us_;
    track(v, static_cast<std::int64_t>(h.arrival_us));
    h.device_time_us = static_cast<std::uint64_t>(v);
    out.push_back(h);
  }
  held_.clear();
}

}  // namespace takens::drivers
