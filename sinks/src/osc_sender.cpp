// SPDX-License-Identifier: Apache-2.0
#include "takens/sinks/osc_sender.hpp"

#include <lo/lo.h>

#include <cmath>
#include <stdexcept>

namespace takens::sinks {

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
  auto count = [&](int r) { r < 0 ? ++failed_ : ++sent_; };
  for (std::size_t s = 0; s < e.sites.size() && 3 * s + 2 < e.forecast_mps2.size(); ++s) {
    const double* v = &e.forecast_mps2[3 * s];
    if (!std::isfinite(e.forecast_t_s) || !std::isfinite(v[0]) || !std::isfinite(v[1]) ||
        !std::isfinite(v[2])) {
      ++skipped_;
      continue;
    }
    const std::string path = "/takens/forecast/" + e.sites[s];
    count(lo_send(a, path.c_str(), "ffff", static_cast<float>(e.forecast_t_s),
                  static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])));
  }
  // The gate's shares: one message per site, then one over every site.
  const std::size_t n = e.experts.size();
  for (std::size_t s = 0; n > 0 && s <= e.sites.size() && n * (s + 1) <= e.trust.size(); ++s) {
    const double* w = &e.trust[n * s];
    bool finite = std::isfinite(e.t_s);
    for (std::size_t k = 0; k < n; ++k) finite = finite && std::isfinite(w[k]);
    if (!finite) {
      ++skipped_;
      continue;
    }
    const std::string path =
        s < e.sites.size() ? "/takens/trust/" + e.sites[s] : std::string("/takens/trust");
    lo_message m = lo_message_new();
    lo_message_add_float(m, static_cast<float>(e.t_s));
    for (std::size_t k = 0; k < n; ++k) lo_message_add_float(m, static_cast<float>(w[k]));
    count(lo_send_message(a, path.c_str(), m));
    lo_message_free(m);
  }
  if (e.scored > 0) {
    if (std::isfinite(e.score_model_mse) && std::isfinite(e.score_hold_mse))
      count(lo_send(a, "/takens/score", "fff", static_cast<float>(e.t_s),
                    static_cast<float>(e.score_model_mse), static_cast<float>(e.score_hold_mse)));
    else
      ++skipped_;
  }
}

void OscSender::send(const DevicesEvent& e) {
  const auto a = static_cast<lo_address>(address_);
  for (const auto& d : e.devices) {
    const int r = lo_send(a, "/takens/device", "si", d.spec.c_str(), d.connected ? 1 : 0);
    r < 0 ? ++failed_ : ++sent_;
  }
}

}  // namespace takens::sinks
