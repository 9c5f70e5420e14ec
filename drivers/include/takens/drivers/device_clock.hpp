// SPDX-License-Identifier: Apache-2.0
// Device clock re-basing: one sensor's device timestamps kept continuous across a device restart.
//
// A device clock that goes back (the device restarted, or a new one answers on the port) or leaps
// more than 1 s past the host's elapsed time would put its samples on frames long gone or far
// ahead. Such a jump starts a settling phase: samples are held for `settle_us` of host time, so
// that the new clock is anchored on the held sample that came with the least lag (a restarted
// device's first bytes often come in a burst). The anchor puts that sample exactly on the lower
// envelope of (arrival - device time) that the frame assembler keeps for the sensor (tracked
// here by the same rule: the minimum, allowed to rise at max_drift_ppm), so the assembler's
// clock offset neither steps nor creeps: the new samples land on the frames of their arrival.
// (Rounding the step down to whole frame periods, as this did before, left the new clock up to a
// period early; the assembler's offset then crept up by that much at the drift allowance, and
// once it had crept past half a period every later sample slipped one frame: an empty row in the
// middle of the stream and, where the slip met a frame already out, late samples.)
// Samples without a device time pass through unchanged.
//
// Cost: pure (the caller passes arrival times); O(1) per sample, plus a scan of the held samples
// (settle_us of them at most) once per jump; `held` grows to that many samples and is reused.
#pragma once

#include "takens/drivers/frame_assembler.hpp"

#include <cstdint>
#include <vector>

namespace takens::drivers {

class DeviceClock {
 public:
  // max_drift_ppm: the assembler's (AssemblerSettings::max_drift_ppm).
  DeviceClock(std::uint64_t period_us, std::uint64_t settle_us, double max_drift_ppm = 1000.0);

  // One sample in; the samples released (re-based, in order) appended to `out`: none while a jump
  // settles, all the held ones when it has.
  void push(const TimedSample& s, std::vector<TimedSample>& out);
  // End of stream: samples still held are anchored on what came and released.
  void finish(std::vector<TimedSample>& out);

  bool settling() const { return settling_; }
  std::uint64_t jumps() const { return jumps_; }  // re-basings started
  std::size_t held() const { return held_.size(); }
  // The lower envelope of (arrival - re-based device time), as the assembler keeps it.
  std::int64_t envelope_us() const { return envelope_us_; }

 private:
  void anchor(std::vector<TimedSample>& out);
  void track(std::int64_t virtual_us, std::int64_t arrival_us);
  std::int64_t period_us_, settle_us_;
  double max_drift_ppm_;
  bool init_ = false;
  std::int64_t envelope_us_ = 0;  // min(arrival - virtual), rising at the drift bound
  std::int64_t adjust_us_ = 0, last_virtual_us_ = 0, last_arrival_us_ = 0;
  bool settling_ = false;
  std::int64_t settle_until_us_ = 0;
  std::uint64_t jumps_ = 0;
  std::vector<TimedSample> held_;
};

}  // namespace takens::drivers
