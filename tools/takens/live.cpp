// SPDX-License-Identifier: Apache-2.0
// The live commands' command-line glue: the session opened from specs, stdout.
#include "live.hpp"
#include "commands.hpp"
#include "output.hpp"

#include "takens/sim/motion.hpp"

#include <unistd.h>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace takens::cli::live {

namespace td = takens::drivers;

std::vector<td::DeviceSpec> parse_specs(const std::vector<std::string>& specs) {
  std::vector<td::DeviceSpec> parsed;
  for (const auto& s : specs) {
    auto p = td::parse_spec(s);
    if (!p) throw UsageError(p.error().message);
    parsed.push_back(std::move(*p));
  }
  if (const std::string twice = td::repeated_device(parsed); !twice.empty())
    throw UsageError(twice);
  return parsed;
}

std::unique_ptr<td::Session> open_session(const std::vector<td::DeviceSpec>& parsed, double rate_hz,
                                          double max_latency_s, bool configure) {
  if (verbose()) {
    for (const auto& d : parsed) detail("device " + d.text);
    std::ostringstream set;
    set << "rate_hz: " << rate_hz << ", max_latency_s: " << max_latency_s
        << (configure ? ", configuring the devices" : "");
    detail(set.str());
  }
  td::SessionSettings so;
  so.rate_hz = rate_hz;
  so.max_latency_us = static_cast<std::uint32_t>(max_latency_s * 1e6);
  so.configure = configure;
  so.cancel = &stop_flag();
  so.on_event = [](const std::string& e) {
    if (quiet()) return;
    const bool tty = isatty(fileno(stderr)) != 0;
    std::fprintf(stderr, "%stakens: %s\n", tty ? "\r\033[K" : "", e.c_str());
  };
  auto s = td::Session::open(parsed, so);
  if (!s) throw sim::Failure(s.error().message);
  return std::move(*s);
}

bool stdout_ok() {
  errno = 0;
  if (std::fflush(stdout) == 0 && !std::ferror(stdout)) return true;
  if (errno == EPIPE) {
    stdout_closed() = true;
    return false;
  }
  throw sim::Failure(std::string("stdout: ") + (errno ? std::strerror(errno) : "write failed"));
}

}  // namespace takens::cli::live
