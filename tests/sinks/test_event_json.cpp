// SPDX-License-Identifier: Apache-2.0
// The JSON form of the live events (takens/sinks/event_json.hpp): the fields the page and other
// readers rely on, site order kept, non-finite numbers as null.
#include "takens/sinks/event_json.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <limits>

using takens::sinks::DevicesEvent;
using takens::sinks::ForecastEvent;
using takens::sinks::to_json;

namespace {

ForecastEvent two_sites() {
  ForecastEvent e;
  e.t_s = 1.25;
  e.forecast_t_s = 1.45;
  e.sites = {"RightHand", "LeftFoot"};  // not alphabetical: the order must be kept
  e.forecast_mps2 = {1, 2, 3, 4, 5, 6};
  e.measured_mps2 = {-1, -2, -3, -4, -5, -6};
  e.score_model_mse = 12.5;
  e.score_hold_mse = 20;
  e.scored = 7;
  e.method = "robust DMDd";
  e.latency_us = 42;
  return e;
}

}  // namespace

TEST(EventJson, ForecastHasItsFieldsOnOneLine) {
  const std::string text = to_json(two_sites());
  EXPECT_EQ(text.find('\n'), std::string::npos);
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j["type"], "forecast");
  EXPECT_DOUBLE_EQ(j["t_s"].get<double>(), 1.25);
  EXPECT_DOUBLE_EQ(j["forecast_t_s"].get<double>(), 1.45);
  EXPECT_EQ(j["sites"], nlohmann::json({"RightHand", "LeftFoot"}));
  EXPECT_EQ(j["forecast"]["RightHand"], nlohmann::json({1.0, 2.0, 3.0}));
  EXPECT_EQ(j["forecast"]["LeftFoot"], nlohmann::json({4.0, 5.0, 6.0}));
  EXPECT_EQ(j["measured"]["LeftFoot"], nlohmann::json({-4.0, -5.0, -6.0}));
  EXPECT_DOUBLE_EQ(j["score"]["model_mse"].get<double>(), 12.5);
  EXPECT_DOUBLE_EQ(j["score"]["hold_mse"].get<double>(), 20.0);
  EXPECT_EQ(j["score"]["scored"], 7);
  EXPECT_EQ(j["score"]["method"], "robust DMDd");
  EXPECT_DOUBLE_EQ(j["latency_us"].get<double>(), 42.0);
  EXPECT_EQ(j["status"], "ok");
  // Site order in the per-site objects too (a reader may iterate them).
  EXPECT_LT(text.find("\"RightHand\":[1"), text.find("\"LeftFoot\":[4"));
}

// Method prior: the gate's shares per site (in site order) and over all sites; none otherwise.
TEST(EventJson, TheGatesSharesPerSiteAndOverAll) {
  ForecastEvent e = two_sites();
  EXPECT_FALSE(nlohmann::json::parse(to_json(e)).contains("gate"));
  e.experts = {"prior", "adaptive", "hold"};
  e.gate_horizon = 20;
  e.trust = {0.5, 0.3, 0.2, 0.1, 0.1, 0.8, 0.3, 0.2, std::numeric_limits<double>::quiet_NaN()};
  const std::string text = to_json(e);
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j["gate"]["horizon_frames"], 20);
  EXPECT_EQ(j["gate"]["experts"], nlohmann::json({"prior", "adaptive", "hold"}));
  EXPECT_DOUBLE_EQ(j["gate"]["trust"]["RightHand"]["prior"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["gate"]["trust"]["LeftFoot"]["hold"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(j["gate"]["trust"]["all"]["adaptive"].get<double>(), 0.2);
  EXPECT_TRUE(j["gate"]["trust"]["all"]["hold"].is_null());
  EXPECT_LT(text.find("\"RightHand\":{\"prior\""), text.find("\"LeftFoot\":{\"prior\""));
}

TEST(EventJson, NonFiniteNumbersAreNull) {
  ForecastEvent e = two_sites();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  e.forecast_mps2[1] = nan;
  e.measured_mps2[5] = -inf;
  e.score_model_mse = nan;  // not scored yet
  e.score_hold_mse = inf;
  e.latency_us = nan;
  e.held = true;
  const std::string text = to_json(e);
  EXPECT_EQ(text.find("nan"), std::string::npos) << text;
  EXPECT_EQ(text.find("inf"), std::string::npos) << text;
  EXPECT_EQ(text.find("NaN"), std::string::npos) << text;
  const auto j = nlohmann::json::parse(text);  // strict JSON: throws on NaN tokens
  EXPECT_TRUE(j["forecast"]["RightHand"][1].is_null());
  EXPECT_EQ(j["forecast"]["RightHand"][2], 3.0);
  EXPECT_TRUE(j["measured"]["LeftFoot"][2].is_null());
  EXPECT_TRUE(j["score"]["model_mse"].is_null());
  EXPECT_TRUE(j["score"]["hold_mse"].is_null());
  EXPECT_TRUE(j["latency_us"].is_null());
  EXPECT_EQ(j["status"], "hold");
}

TEST(EventJson, MissingValuesAreNullNotGarbage) {
  ForecastEvent e = two_sites();
  e.measured_mps2.resize(4);  // fewer than 3 per site
  const auto j = nlohmann::json::parse(to_json(e));
  EXPECT_EQ(j["measured"]["LeftFoot"][0], -4.0);
  EXPECT_TRUE(j["measured"]["LeftFoot"][1].is_null());
  EXPECT_TRUE(j["measured"]["LeftFoot"][2].is_null());
}

TEST(EventJson, DevicesAndTheirState) {
  DevicesEvent e;
  e.devices.push_back({"suit:/dev/pts/3@921600=A,B", true, 0, 0});
  e.devices.push_back({"witmotion:/dev/ttyUSB0@115200=Root", false, 2, 1});
  e.devices.push_back({std::string("bad:\xff\xfe"), true, 0, 0});  // not UTF-8: replaced
  const auto j = nlohmann::json::parse(to_json(e));
  EXPECT_EQ(j["type"], "devices");
  ASSERT_EQ(j["devices"].size(), 3u);
  EXPECT_EQ(j["devices"][0]["spec"], "suit:/dev/pts/3@921600=A,B");
  EXPECT_EQ(j["devices"][0]["connected"], true);
  EXPECT_EQ(j["devices"][1]["connected"], false);
  EXPECT_EQ(j["devices"][1]["disconnects"], 2);
  EXPECT_EQ(j["devices"][1]["reconnects"], 1);
  EXPECT_EQ(j["devices"][2]["spec"].get<std::string>().rfind("bad:", 0), 0u);
}
