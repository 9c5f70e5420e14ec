// SPDX-License-Identifier: Apache-2.0
// The subcommands of the `takens` program: each file cmd_<name>.cpp adds one to the app.
#pragma once

#include "takens/sim/motion.hpp"

#include <CLI/CLI.hpp>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

namespace takens::cli {

void add_eval_command(CLI::App& app);
void add_simulate_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_replay_command(CLI::App& app);
void add_train_command(CLI::App& app);
#if defined(TAKENS_HAVE_DRIVERS)
// Live devices (cmd_devices.cpp, cmd_record.cpp, cmd_anticipate.cpp, cmd_fake_device.cpp).
void add_devices_command(CLI::App& app);
void add_record_command(CLI::App& app);
void add_anticipate_command(CLI::App& app);
void add_fake_device_command(CLI::App& app);
#endif

// Shared helpers for the subcommands.

// A usage error found after parsing (a value out of its range, a bad list): main() prints it
// with a pointer to --help and exits 2 (runtime errors, takens::sim::Failure, exit 1).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A number option's range, checked while CLI11 parses: before any file or device is opened, and
// a usage error (exit 2). CLI::Range lets NaN through and prints its bounds to 300 digits; this
// refuses NaN and infinities and says the range as written here ("expected seconds, 0 to 60").
// `above_lo`: lo itself is refused (a rate above 0).
CLI::Validator number_in(double lo, double hi, const std::string& unit, bool above_lo = false);
// The longest run the live commands take (--seconds), and the same for a fake device.
inline constexpr double kMaxRunSeconds = 30 * 86400.0;

// parse() (an option's text read by a sim:: or app:: parser, which throws sim::Failure) with its
// failure made a usage error naming `option`.
template <class Parse>
auto usage_checked(const std::string& option, Parse parse) -> decltype(parse()) {
  try {
    return parse();
  } catch (const sim::Failure& e) {
    throw UsageError(option + ": " + e.what());
  }
}

// "5,10,20" -> {5, 10, 20}; throws UsageError naming `option`.
std::vector<int> parse_int_list(const std::string& text, const std::string& option);
// --horizons: each within 1..max_frames, none twice (a repeated horizon is refused).
std::vector<int> parse_horizons(const std::string& text, int max_frames);
bool stderr_is_terminal();

// -q/--quiet and -v/--verbose, the same on every subcommand (main() adds them to each).
// Quiet: standard error carries errors and warnings only (no progress, no summary); verbose: the
// settings and each input file as it is read, besides the usual.
enum class Verbosity { kQuiet, kNormal, kVerbose };
Verbosity& verbosity();
void add_verbosity_flags(CLI::App& command);
inline bool quiet() {
  return verbosity() == Verbosity::kQuiet;
}
inline bool verbose() {
  return verbosity() == Verbosity::kVerbose;
}
// Progress that rewrites its line: only to a terminal, and never with -q.
inline bool show_progress() {
  return stderr_is_terminal() && !quiet();
}
// "takens: <what>" on standard error unless -q (summaries: "wrote FILE: ...").
void note(const std::string& what);
// "takens: <what>" on standard error with -v only.
void detail(const std::string& what);

// SIGINT, SIGTERM and SIGHUP (a closed terminal) set a flag (nothing else happens in the
// handler): a live command ends as at --seconds, its output whole; replay stops and throws
// Interrupted. SIGPIPE is ignored, so that a closed output is a write error (EPIPE) the commands
// end on.
void install_stop_signals();
bool stop_requested();
const std::atomic<bool>& stop_flag();
// A command given up at a stop signal: main() says so and exits 128 + the signal (130 for
// SIGINT, 143 for SIGTERM), its temporary files removed on the way out.
class Interrupted : public std::runtime_error {
 public:
  Interrupted();
  int signal() const { return signal_; }

 private:
  int signal_;
};

}  // namespace takens::cli
