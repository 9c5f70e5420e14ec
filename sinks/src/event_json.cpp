// SPDX-License-Identifier: Apache-2.0
#include "takens/sinks/event_json.hpp"

#include <nlohmann/json.hpp>

#include <cmath>

namespace takens::sinks {
namespace {

using Json = nlohmann::ordered_json;  // keys in the order written: sites stay in site order

// nlohmann::json would write NaN and infinity as null too, but only by its own convention; say so
// here, where the format is defined.
Json number(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

Json per_site(const std::vector<std::string>& sites, const std::vector<double>& v) {
  Json o = Json::object();
  for (std::size_t s = 0; s < sites.size(); ++s) {
    Json a = Json::array();
    for (std::size_t ax = 0; ax < 3; ++ax) {
      const std::size_t i = 3 * s + ax;
      a.push_back(i < v.size() ? number(v[i]) : Json(nullptr));
    }
    o[sites[s]] = std::move(a);
  }
  return o;
}

}  // namespace

std::string to_json(const ForecastEvent& e) {
  Json j;
  j["type"] = "forecast";
  j["frame"] = e.frame;
  j["t_s"] = number(e.t_s);
  j["forecast_t_s"] = number(e.forecast_t_s);
  j["sites"] = e.sites;
  j["forecast"] = per_site(e.sites, e.forecast_mps2);
  j["measured"] = per_site(e.sites, e.measured_mps2);
  j["score"] = {{"method", e.method},
                {"model_mse", number(e.score_model_mse)},
                {"hold_mse", number(e.score_hold_mse)},
                {"scored", e.scored}};
  j["latency_us"] = number(e.latency_us);
  j["age_us"] = number(e.age_us);
  j["status"] = e.held ? "hold" : e.bridged ? "bridged" : "ok";
  if (!e.experts.empty()) {
    const std::size_t n = e.experts.size();
    Json trust = Json::object();
    for (std::size_t s = 0; s <= e.sites.size(); ++s) {
      Json shares = Json::object();
      for (std::size_t k = 0; k < n; ++k)
        shares[e.experts[k]] = n * s + k < e.trust.size() ? number(e.trust[n * s + k]) : Json();
      trust[s < e.sites.size() ? e.sites[s] : std::string("all")] = std::move(shares);
    }
    j["gate"] = {
        {"horizon_frames", e.gate_horizon}, {"experts", e.experts}, {"trust", std::move(trust)}};
  }
  // Invalid UTF-8 in a site name or spec (from the command line) is replaced, not thrown on.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

std::string to_json(const StatusEvent& e) {
  Json j;
  j["type"] = "status";
  j["event"] = e.event;
  j["detail"] = e.detail;
  j["t_s"] = number(e.t_s);
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

std::string to_json(const DevicesEvent& e) {
  Json j;
  j["type"] = "devices";
  j["devices"] = Json::array();
  for (const auto& d : e.devices)
    j["devices"].push_back({{"spec", d.spec},
                            {"connected", d.connected},
                            {"disconnects", d.disconnects},
                            {"reconnects", d.reconnects}});
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

}  // namespace takens::sinks
