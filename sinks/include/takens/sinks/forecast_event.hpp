// SPDX-License-Identifier: Apache-2.0
// What the anticipator tells the world: one forecast (ForecastEvent) and the state of its devices
// (DevicesEvent). Plain values, no I/O; the sinks (event_json.hpp, event_server.hpp,
// osc_sender.hpp) turn them into JSON, Server-Sent Events and OSC.
//
// Cost: a ForecastEvent holds 6 doubles per site in two vectors (allocated when it is built).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace takens::sinks {

// One forecast, made at t_s (the time of the frame it was made on) for forecast_t_s.
struct ForecastEvent {
  std::int64_t frame = 0;  // the frame's index (t_s = frame / rate)
  double t_s = 0;
  double forecast_t_s = 0;
  double wall_time_s = 0;  // the frame's time on the wall clock (Unix seconds): OSC's timetag
  double age_us = 0;       // from the frame's time (its samples taken) to the forecast out
  std::vector<std::string> sites;     // the forecast sites, in order
  std::vector<double> forecast_mps2;  // 3 per site (ax, ay, az), the value at forecast_t_s
  std::vector<double> measured_mps2;  // 3 per site, the frame at t_s (what the page draws)
  // Live score so far: mean squared error per channel, (m/s^2)^2, of each forecast against the
  // frame it forecast, and of zero-order hold (the frame at t_s) on the same frames. NaN until a
  // forecast has been scored.
  double score_model_mse = 0;
  double score_hold_mse = 0;
  std::uint64_t scored = 0;  // forecasts scored
  std::string method;        // "adaptive DMDd", "DMDd (paper)", "prior, gated", ...
  double latency_us = 0;     // sample arrival to forecast
  bool held = false;         // the core held the last frame (no model yet / guard)
  bool bridged = false;      // made at a bridged frame (a late sample's values held over)
  // The gate of method prior (empty for the other methods): its experts ("prior", "adaptive",
  // "hold"), and their shares of the forecast gate_horizon frames ahead (each site's mean over
  // its three axes; they sum to 1): experts.size() per site in site order, then the same over
  // every site.
  std::vector<std::string> experts;
  std::vector<double> trust;
  int gate_horizon = 0;  // frames
};

// Whether each device is connected, sent when that changes (and to every new browser).
struct DeviceState {
  std::string spec;  // as given on the command line
  bool connected = false;
  std::uint64_t disconnects = 0;
  std::uint64_t reconnects = 0;
};
struct DevicesEvent {
  std::vector<DeviceState> devices;
};

// Something that happened to the stream, said when it happens: a device "connected" or
// "disconnected" (detail: its spec), or the forecaster's window "restart" (detail: the cause,
// e.g. "a sample of LeftFoot missing"), at t_s (the stream's time; NaN when not known).
struct StatusEvent {
  std::string event;
  std::string detail;
  double t_s = 0;
};

}  // namespace takens::sinks
