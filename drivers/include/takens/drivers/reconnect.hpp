// SPDX-License-Identifier: Apache-2.0
// The reconnect policy of a live device: how long to wait before the next attempt to reopen it,
// and which device it may take back. After a disconnect the reader waits the current back-off,
// then tries; each failed attempt doubles it (0.1 s doubling to 2 s by default); a connection
// resets it to the minimum. The first failure of a series is the one to report (later ones
// would repeat it every 2 s). IdentityCheck keeps the identity a protocol gave first (an MTi's
// DeviceID, a suit hub's serial) and judges the ones given after a reopening against it.
//
// Cost: pure, a few integers; IdentityCheck holds one string.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <string_view>

namespace takens::drivers {

class ReconnectPolicy {
 public:
  ReconnectPolicy(std::uint32_t min_ms, std::uint32_t max_ms)
      : min_ms_(std::max<std::uint32_t>(min_ms, 1)),
        max_ms_(std::max(max_ms, std::max<std::uint32_t>(min_ms, 1))),
        wait_ms_(min_ms_) {}

  // The device went away: wait this long before the first attempt.
  std::uint32_t on_disconnect() const { return wait_ms_; }
  // An attempt failed: wait this long before the next one (the back-off then doubles).
  std::uint32_t on_failed_attempt() {
    const std::uint32_t w = wait_ms_;
    wait_ms_ = std::min(max_ms_, wait_ms_ > max_ms_ / 2 ? max_ms_ : wait_ms_ * 2);
    ++failures_;
    return w;
  }
  // Reopened: the next outage starts from the minimum again.
  void on_connected() {
    wait_ms_ = min_ms_;
    failures_ = 0;
  }
  // True for the first failed attempt of an outage (the one worth a message).
  bool report_failure() const { return failures_ == 1; }
  std::uint32_t wait_ms() const { return wait_ms_; }

 private:
  std::uint32_t min_ms_, max_ms_, wait_ms_;
  std::uint32_t failures_ = 0;
};

// The first identity a device gave is its own; later ones must be the same.
class IdentityCheck {
 public:
  enum class Verdict : std::uint8_t {
    kFirst,     // the first identity given: kept as the device's
    kSame,      // the device's own
    kOther,     // another device
    kUnproven,  // none given, but the device had one: not proven to be it
    kUnknown,   // none given, none known: nothing to check
  };
  // `now`: the identity given at this opening (or in this message); empty for none.
  Verdict check(std::string_view now) {
    if (first_.empty()) {
      if (now.empty()) return Verdict::kUnknown;
      first_ = now;
      return Verdict::kFirst;
    }
    if (now.empty()) return Verdict::kUnproven;
    return now == first_ ? Verdict::kSame : Verdict::kOther;
  }
  const std::string& first() const { return first_; }  // empty until one was given

 private:
  std::string first_;
};

}  // namespace takens::drivers
