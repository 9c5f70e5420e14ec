// SPDX-License-Identifier: Apache-2.0
// Forecasts as OSC messages over UDP (liblo), for programs that use them live (a synthesiser, a
// game engine, a robot loop). Per forecast:
//   /takens/forecast/<Site> ffff  t ax ay az   (t = forecast_t_s, the time the values are for)
//   /takens/score           fff   t_s model_mse hold_mse   (once a forecast has been scored)
//   /takens/trust/<Site>    ffff  t_s prior adaptive hold  (method prior: the gate's shares)
//   /takens/trust           ffff  t_s prior adaptive hold  (the same over every site)
// and when a device connects or disconnects:
//   /takens/device          si    spec connected(1|0)
// Floats are OSC's float32; a non-finite value is never sent (that message is skipped and
// counted). UDP: nothing waits for the receiver, and a receiver that is absent costs nothing.
//
// Cost: one sendto() per message, each under 100 bytes.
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
  std::uint64_t sent() const { return sent_; }
  std::uint64_t failed() const { return failed_; }    // liblo reported an error
  std::uint64_t skipped() const { return skipped_; }  // not finite

 private:
  void* address_ = nullptr;  // lo_address (liblo stays out of this header)
  std::uint64_t sent_ = 0, failed_ = 0, skipped_ = 0;
};

}  // namespace takens::sinks
