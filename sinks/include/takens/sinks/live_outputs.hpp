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

  // One forecast: 3 values per site each in forecast_mps2 (at forecast_t_s) and measured_mps2
  // (the frame at t_s); se_model and se_hold are the sums of squared errors over `scored`
  // forecasts of every site and axis (the means are computed here). trust: with a gate,
  // ForecastEvent::trust's values (experts per site, then over all sites), else ignored.
  void forecast(double t_s, double forecast_t_s, const double* forecast_mps2,
                const double* measured_mps2, double se_model, double se_hold, std::uint64_t scored,
                double latency_us, bool held, const double* trust = nullptr);

  const EventServer* server() const { return server_.get(); }

 private:
  void poll_devices();

  std::vector<std::string> sites_;
  std::string method_;
  std::function<DevicesEvent()> devices_;
  std::unique_ptr<EventServer> server_;
  std::unique_ptr<OscSender> osc_;
  ForecastEvent event_;       // reused: its vectors are allocated once
  std::string last_devices_;  // the devices' state last published (the poller's thread only)
  std::mutex mutex_;          // the OSC sender is used by both threads
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread poller_;
};

}  // namespace takens::sinks
