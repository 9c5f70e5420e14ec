// SPDX-License-Identifier: Apache-2.0
// The JSON form of the events (forecast_event.hpp), one object on one line, as /events sends it
// (`data: {JSON}`) and docs/devices.md ("See it live") describes:
//   {"type":"forecast","t_s":..,"forecast_t_s":..,"sites":[..],"forecast":{"Site":[ax,ay,az]},
//    "measured":{"Site":[ax,ay,az]},"score":{"method":..,"model_mse":..,"hold_mse":..,
//    "scored":n},"latency_us":..,"status":"ok"|"hold",
//    "gate":{"horizon_frames":h,"experts":["prior","adaptive","hold"],
//            "trust":{"Site":{"prior":..,"adaptive":..,"hold":..},...,"all":{..}}}}
//   ("gate" with method prior only; docs/live.md describes every field)
//   {"type":"devices","devices":[{"spec":..,"connected":true,"disconnects":n,"reconnects":n}]}
//   {"type":"status","event":"connected"|"disconnected"|"restart","detail":..,"t_s":..}
// Every number is finite or null: a NaN or infinity becomes null, never a token JSON lacks.
//
// Cost: a few microseconds per forecast of five sites (nlohmann::json builds a tree).
#pragma once

#include "takens/sinks/forecast_event.hpp"

#include <string>

namespace takens::sinks {

std::string to_json(const ForecastEvent& e);
std::string to_json(const DevicesEvent& e);
std::string to_json(const StatusEvent& e);

}  // namespace takens::sinks
