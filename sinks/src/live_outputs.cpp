// SPDX-License-Identifier: Apache-2.0
#include "takens/sinks/live_outputs.hpp"

#include "takens/sinks/event_json.hpp"
#include "takens/sinks/web_page.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

namespace takens::sinks {

LiveOutputs::LiveOutputs(const std::string& serve, const std::string& osc,
                         std::vector<std::string> sites, std::string method,
                         std::function<DevicesEvent()> devices)
    : sites_(std::move(sites)), method_(std::move(method)), devices_(std::move(devices)) {
  if (!serve.empty()) {
    ServerSettings o;
    parse_host_port(serve, o.host, o.port);
    server_ = std::make_unique<EventServer>(o, std::string(web_page()));
    const bool v6 = o.host.find(':') != std::string::npos;
    std::fprintf(stderr, "takens: live view at http://%s%s%s:%u/ (events at /events)\n",
                 v6 ? "[" : "", o.host.c_str(), v6 ? "]" : "",
                 static_cast<unsigned>(server_->port()));
  }
  if (!osc.empty()) {
    std::string host;
    std::uint16_t port = 0;
    parse_host_port(osc, host, port);
    osc_ = std::make_unique<OscSender>(host, port);
  }
  event_.sites = sites_;
  event_.method = method_;
  event_.forecast_mps2.resize(3 * sites_.size());
  event_.measured_mps2.resize(3 * sites_.size());
  if ((server_ || osc_) && devices_) {
    poll_devices();  // the state at the start, retained for every browser that comes
    poller_ = std::thread([this] {
      std::unique_lock<std::mutex> lock(mutex_);
      while (!cv_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop_; })) {
        lock.unlock();
        poll_devices();
        lock.lock();
      }
    });
  }
}

LiveOutputs::~LiveOutputs() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (poller_.joinable()) poller_.join();
  if (server_) {
    const ServerStats s = server_->stats();
    std::fprintf(
        stderr,
        "takens: live view: %llu events published, %llu pages and %llu event streams "
        "served, %llu events dropped for slow browsers, %llu requests refused (404 "
        "%llu, 405 %llu, other %llu)\n",
        static_cast<unsigned long long>(s.published), static_cast<unsigned long long>(s.pages),
        static_cast<unsigned long long>(s.streams), static_cast<unsigned long long>(s.dropped),
        static_cast<unsigned long long>(s.not_found + s.bad_method + s.bad_request),
        static_cast<unsigned long long>(s.not_found), static_cast<unsigned long long>(s.bad_method),
        static_cast<unsigned long long>(s.bad_request));
  }
  if (osc_)
    std::fprintf(
        stderr,
        "takens: OSC: %llu bundles and messages sent, %llu failed, %llu messages not finite\n",
        static_cast<unsigned long long>(osc_->sent()),
        static_cast<unsigned long long>(osc_->failed()),
        static_cast<unsigned long long>(osc_->skipped()));
}

void LiveOutputs::poll_devices() {
  const DevicesEvent now = devices_();
  // Each device's connection and disconnection, as it happens (the first poll: the start).
  connected_.resize(now.devices.size(), 0);
  for (std::size_t i = 0; i < now.devices.size(); ++i) {
    const bool c = now.devices[i].connected;
    if ((c ? 1 : 0) == connected_[i] && !(c && first_poll_)) continue;
    connected_[i] = c ? 1 : 0;
    status(StatusEvent{c ? "connected" : "disconnected", now.devices[i].spec,
                       std::numeric_limits<double>::quiet_NaN()});
  }
  first_poll_ = false;
  // Published only on a change (connected or the counts); the last one is retained.
  std::string json = to_json(now);
  if (json == last_devices_) return;
  last_devices_ = json;
  if (server_) server_->publish(json, true);
  if (osc_) {
    std::lock_guard<std::mutex> lock(mutex_);
    osc_->send(now);
  }
}

void LiveOutputs::set_gate(std::vector<std::string> experts, int horizon_frames) {
  event_.trust.assign(experts.size() * (sites_.size() + 1),
                      std::numeric_limits<double>::quiet_NaN());
  event_.experts = std::move(experts);
  event_.gate_horizon = horizon_frames;
}

void LiveOutputs::status(const StatusEvent& e) {
  if (server_) server_->publish(to_json(e));
  if (osc_) {
    std::lock_guard<std::mutex> lock(mutex_);
    osc_->send(e);
  }
}

void LiveOutputs::forecast(const ForecastInput& f) {
  if (!server_ && !osc_) return;
  const std::size_t n = 3 * sites_.size();
  event_.frame = f.frame;
  event_.t_s = f.t_s;
  event_.forecast_t_s = f.forecast_t_s;
  event_.wall_time_s = f.wall_time_s;
  event_.age_us = f.age_us;
  event_.forecast_mps2.assign(f.forecast_mps2, f.forecast_mps2 + n);
  event_.measured_mps2.assign(f.measured_mps2, f.measured_mps2 + n);
  const double channels = static_cast<double>(f.scored) * static_cast<double>(n);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  event_.score_model_mse = f.scored ? f.se_model / channels : nan;
  event_.score_hold_mse = f.scored ? f.se_hold / channels : nan;
  event_.scored = f.scored;
  event_.latency_us = f.latency_us;
  event_.held = f.held;
  event_.bridged = f.bridged;
  if (f.trust != nullptr) event_.trust.assign(f.trust, f.trust + event_.trust.size());
  if (server_) server_->publish(to_json(event_));
  if (osc_) {
    std::lock_guard<std::mutex> lock(mutex_);
    osc_->send(event_);
  }
}

}  // namespace takens::sinks
