// The subcommands of the `takens` program: each file cmd_<name>.cpp adds one to the app.
#pragma once

#include <CLI/CLI.hpp>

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

// "5,10,20" -> {5, 10, 20}; throws UsageError naming `option`.
std::vector<int> parse_int_list(const std::string& text, const std::string& option);
// --horizons: each within 1..max_frames, none twice (a repeated horizon is refused).
std::vector<int> parse_horizons(const std::string& text, int max_frames);
bool stderr_is_terminal();

}  // namespace takens::cli
