// SPDX-License-Identifier: Apache-2.0
// What `takens anticipate --serve HOST:PORT --osc HOST:PORT` adds: the live view (event_server.hpp,
// the page and /events) and OSC (osc_sender.hpp), fed one call per forecast. The devices' state
// is polled every 100 ms on a thread of its own (a device that vanished makes no forecasts, so
// the forecasts cannot carry that news) and published when it changes.
//
// Cost: per forecast one ForecastEvent built (two small vectors), its JSON when serving, one UDP
// datagram per site when sending OSC; the caller's thread never waits on a socket.
#pragma once

#include "takens/sinks/event_server.hpp"
#include "takens/sinks/forecast_event.hpp"
#include "takens/sinks/osc_sender.hpp"

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace takens::sinks {

// One forecast as the anticipator hands it over.
struct ForecastInput {
  std::int64_t frame = 0;
  double t_s = 0, forecast_t_s = 0;
  double wall_time_s = 0;                 // the frame's time on the wall clock, Unix seconds
  double age_us = 0;                      // from the frame's time to now
  double latency_us = 0;                  // from the sample that completed the frame to now
  const double* forecast_mps2 = nullptr;  // 3 per site, at forecast_t_s
  const double* measured_mps2 = nullptr;  // 3 per site, the frame at t_s
  // Sums of squared errors over `scored` forecasts of every site and axis (the means are
  // computed here).
  double se_model = 0, se_hold = 0;
  std::uint64_t scored = 0;
  bool held = false;
  bool bridged = false;           // made at a bridged frame
  const double* trust = nullptr;  // with a gate: ForecastEvent::trust's values
};

class LiveOutputs {
 public:
  // serve, osc: "HOST:PORT", or empty for none. Prints the page's address to stderr. Throws
  // std::invalid_argument (a malformed address) or std::runtime_error (cannot bind / resolve).
  LiveOutputs(const std::string& serve, const std::string& osc, std::vector<std::string> sites,
              std::string method, std::function<DevicesEvent()> devices);
  ~LiveOutputs();  // stops the poller; prints the server's counts to stderr when serving
  LiveOutputs(const LiveOutputs&) = delete;
  LiveOutputs& operator=(const LiveOutputs&) = delete;

  // The method is gated (method prior): every forecast then carries the experts' shares
  // (ForecastEvent::experts, trust) of the forecast `horizon_frames` ahead.
  void set_gate(std::vector<std::string> experts, int horizon_frames);

  // One forecast: to the page's events and as an OSC bundle.
  void forecast(const ForecastInput& f);
  // Something that happened (a window restart): to the page and over OSC, when it happens.
  // Device connections and disconnections are said by the poller.
  void status(const StatusEvent& e);

  const EventServer* server() const { return server_.get(); }

 private:
  void poll_devices();

  std::vector<std::string> sites_;
  std::string method_;
  std::function<DevicesEvent()> devices_;
  std::unique_ptr<EventServer> server_;
  std::unique_ptr<OscSender> osc_;
  ForecastEvent event_;          // reused: its vectors are allocated once
  std::string last_devices_;     // the devices' state last published (the poller's thread only)
  std::vector<char> connected_;  // each device's state last said (the poller's thread only)
  bool first_poll_ = true;
  std::mutex mutex_;  // the OSC sender is used by both threads
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread poller_;
};

}  // namespace takens::sinks
