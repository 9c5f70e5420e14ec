// SPDX-License-Identifier: Apache-2.0
// The live commands' shared command-line glue (record, anticipate, fake-device): a
// drivers::Session opened from the command line's specs with its device events
// printed on stderr. Everything else of the live path is in drivers/ (session.hpp).
#pragma once

#include "takens/drivers/limits.hpp"
#include "takens/drivers/session.hpp"

#include <memory>
#include <string>
#include <vector>

namespace takens::cli::live {

// --max-latency: a frame waits at most this long for a late sensor, seconds.
inline constexpr double kMaxLatencyS = 60;

// The command line's specs parsed, before anything is opened: a malformed spec, or two that name
// one device, is a UsageError.
std::vector<drivers::DeviceSpec> parse_specs(const std::vector<std::string>& specs);

// The devices opened at `rate_hz` frames per second, a frame waiting at most `max_latency_s` for
// a late sensor, configured at every connection when `configure`. Throws sim::Failure on a
// device that cannot be opened.
std::unique_ptr<drivers::Session> open_session(const std::vector<drivers::DeviceSpec>& specs,
                                               double rate_hz, double max_latency_s,
                                               bool configure);

// stdout written and flushed: throws sim::Failure when it failed (a full disk, /dev/full), and
// returns false when the reader went away (a closed pipe: EPIPE), so that the caller ends.
bool stdout_ok();

}  // namespace takens::cli::live
