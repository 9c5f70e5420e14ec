// The live commands' shared command-line glue (record, anticipate, fake-device): the stop
// signals, and a drivers::Session opened from the command line's specs with its device events
// printed on stderr. Everything else of the live path is in drivers/ (session.hpp).
#pragma once

#include "takens/drivers/session.hpp"

#include <memory>
#include <string>
#include <vector>

namespace takens::cli::live {

// SIGINT/SIGTERM set a flag (nothing else happens in the handler); SIGPIPE is ignored, so that a
// closed output is a write error (EPIPE) the commands end on.
void install_stop_signals();
bool stop_requested();
const std::atomic<bool>& stop_flag();

// The specs parsed, then the devices opened at `rate_hz` frames per second, a frame waiting at
// most `max_latency_s` for a late sensor, configured at every connection when `configure`.
// Throws sim::Failure on a malformed spec or a device that cannot be opened.
std::unique_ptr<drivers::Session> open_session(const std::vector<std::string>& specs,
                                               double rate_hz, double max_latency_s,
                                               bool configure);

// stdout written and flushed: throws sim::Failure when it failed (a full disk, /dev/full), and
// returns false when the reader went away (a closed pipe: EPIPE), so that the caller ends.
bool stdout_ok();

}  // namespace takens::cli::live
