// SPDX-License-Identifier: Apache-2.0
// Forecasts as OSC over UDP (liblo), for programs that use them live (a synthesiser, a game
// engine, a robot loop). Per forecast one bundle, its timetag the frame's time (NTP, from the
// wall clock: the moment the frame's samples were taken), holding:
//   /takens/frame               hd    frame index (int64), t_s (double: exact after hours)
//   /takens/measured/<Site>     dfff  t_s, ax ay az   (the frame the forecast was made on)
//   /takens/forecast/<Site>     dfff  forecast_t_s, ax ay az   (the time the values are for)
//   /takens/score               dff   t_s, model_mse, hold_mse   (once a forecast is scored)
//   /takens/trust/<Site>        dfff  t_s, the gate's shares prior, adaptive, hold (method prior)
//   /takens/trust               dfff  t_s, the same over every site (method prior)
// and, outside the bundles, as they happen (timetag: now):
//   /takens/status              ss    event ("connected", "disconnected", "restart"), detail
//                                     (the device's spec, or the restart's cause)
//   /takens/device              si    spec, connected (1|0)   (on every device change)
// Accelerations are float32, times double. A message with a value that is not finite is left
// out of its bundle (counted). UDP: nothing waits for the receiver, and a receiver that is absent
// costs nothing. docs/live.md has the address space.
//
// Cost: one sendto() per forecast (a bundle of about 60 bytes per site), one per status.
#pragma once

#include "takens/sinks/forecast_event.hpp"

#include <cstdint>
#include <string>

namespace takens::sinks {

class OscSender {
 public:
  // Throws std::runtime_error when liblo cannot make the address.
  OscSender(const std::string& host, std::uint16_t port);
  ~OscSender();
  OscSender(const OscSender&) = delete;
  OscSender& operator=(const OscSender&) = delete;

  void send(const ForecastEvent& e);
  void send(const DevicesEvent& e);
  void send(const StatusEvent& e);
  std::uint64_t sent() const { return sent_; }        // bundles and messages sent
  std::uint64_t failed() const { return failed_; }    // liblo reported an error
  std::uint64_t skipped() const { return skipped_; }  // messages left out: not finite

 private:
  void* address_ = nullptr;  // lo_address (liblo stays out of this header)
  std::uint64_t sent_ = 0, failed_ = 0, skipped_ = 0;
};

}  // namespace takens::sinks
