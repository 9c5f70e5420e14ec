// SPDX-License-Identifier: Apache-2.0
#include "takens/sinks/osc_sender.hpp"

#include <lo/lo.h>

#include <cmath>
#include <stdexcept>

namespace takens::sinks {
namespace {

// Seconds from the NTP epoch (1900) to the Unix epoch (1970).
constexpr double kNtpUnixOffsetS = 2208988800.0;

lo_timetag ntp_timetag(double unix_s) {
  const double ntp = unix_s + kNtpUnixOffsetS;
  const double sec = std::floor(ntp);
  lo_timetag t;
  t.sec = static_cast<std::uint32_t>(sec);
  t.frac = static_cast<std::uint32_t>(std::ldexp(ntp - sec, 32));
  return t;
}

bool all_finite(const double* v, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k)
    if (!std::isfinite(v[k])) return false;
  return true;
}

}  // namespace

OscSender::OscSender(const std::string& host, std::uint16_t port) {
  const std::string p = std::to_string(port);
  address_ = lo_address_new(host.c_str(), p.c_str());
  if (!address_) throw std::runtime_error("--osc " + host + ":" + p + ": liblo cannot use it");
}

OscSender::~OscSender() {
  if (address_) lo_address_free(static_cast<lo_address>(address_));
}

void OscSender::send(const ForecastEvent& e) {
  const auto a = static_cast<lo_address>(address_);
  if (!std::isfinite(e.wall_time_s) || !std::isfinite(e.t_s)) {
    ++skipped_;
    return;
  }
  lo_bundle b = lo_bundle_new(ntp_timetag(e.wall_time_s));
  // One message: time first (double), then float32 values; not added when any is not finite.
  auto add = [&](const std::string& path, double t, const double* v, std::size_t n) {
    if (!std::isfinite(t) || !all_finite(v, n)) {
      ++skipped_;
      return;
    }
    lo_message m = lo_message_new();
    lo_message_add_double(m, t);
    for (std::size_t k = 0; k < n; ++k) lo_message_add_float(m, static_cast<float>(v[k]));
    lo_bundle_add_message(b, path.c_str(), m);
  };
  lo_message frame = lo_message_new();
  lo_message_add_int64(frame, e.frame);
  lo_message_add_double(frame, e.t_s);
  lo_bundle_add_message(b, "/takens/frame", frame);
  for (std::size_t s = 0; s < e.sites.size(); ++s) {
    if (3 * s + 2 < e.measured_mps2.size())
      add("/takens/measured/" + e.sites[s], e.t_s, &e.measured_mps2[3 * s], 3);
    if (3 * s + 2 < e.forecast_mps2.size())
      add("/takens/forecast/" + e.sites[s], e.forecast_t_s, &e.forecast_mps2[3 * s], 3);
  }
  if (e.scored > 0) {
    const double mse[2] = {e.score_model_mse, e.score_hold_mse};
    add("/takens/score", e.t_s, mse, 2);
  }
  // The gate's shares: one message per site, then one over every site.
  const std::size_t n = e.experts.size();
  for (std::size_t s = 0; n > 0 && s <= e.sites.size() && n * (s + 1) <= e.trust.size(); ++s)
    add(s < e.sites.size() ? "/takens/trust/" + e.sites[s] : std::string("/takens/trust"), e.t_s,
        &e.trust[n * s], n);
  lo_send_bundle(a, b) < 0 ? ++failed_ : ++sent_;
  lo_bundle_free_recursive(b);
}

void OscSender::send(const DevicesEvent& e) {
  const auto a = static_cast<lo_address>(address_);
  for (const auto& d : e.devices) {
    const int r = lo_send(a, "/takens/device", "si", d.spec.c_str(), d.connected ? 1 : 0);
    r < 0 ? ++failed_ : ++sent_;
  }
}

void OscSender::send(const StatusEvent& e) {
  const auto a = static_cast<lo_address>(address_);
  const int r = lo_send(a, "/takens/status", "ss", e.event.c_str(), e.detail.c_str());
  r < 0 ? ++failed_ : ++sent_;
}

}  // namespace takens::sinks
