// SPDX-License-Identifier: Apache-2.0
// takens: anticipate human body motion from body-worn accelerometers (DMD with delays).
//
// Exit status: 0 success; 1 a runtime error (a bad file, a failed write, nothing to score);
// 2 a usage error (an unknown subcommand or option, a value out of its range). Every message
// starts with "takens:".
#include "commands.hpp"
#include "output.hpp"

#include "takens/app/version.hpp"
#include "takens/sim/motion.hpp"

#include <unistd.h>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace takens::cli {

CLI::Validator number_in(double lo, double hi, const std::string& unit, bool above_lo) {
  std::ostringstream range;
  range << std::setprecision(12) << "expected " << unit << ", " << (above_lo ? "more than " : "")
        << lo << (above_lo ? ", up to " : " to ") << hi;
  const std::string expected = range.str();
  return CLI::Validator(
      [lo, hi, above_lo, expected](std::string& text) {
        const char* begin = text.c_str();
        char* end = nullptr;
        const double v = std::strtod(begin, &end);
        const bool number = end != begin && *end == '\0' && std::isfinite(v);
        if (number && (above_lo ? v > lo : v >= lo) && v <= hi) return std::string();
        return expected + " ('" + text + "' is not)";
      },
      expected);
}

std::vector<int> parse_int_list(const std::string& text, const std::string& option) {
  std::vector<int> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size())
      throw UsageError(option + ": '" + item + "' is not a whole number");
    out.push_back(v);
  }
  if (out.empty()) throw UsageError(option + ": empty list");
  return out;
}

std::vector<int> parse_horizons(const std::string& text, int max_frames) {
  std::vector<int> out = parse_int_list(text, "--horizons");
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out[i] < 1 || out[i] > max_frames)
      throw UsageError("--horizons: " + std::to_string(out[i]) + " is outside 1.." +
                       std::to_string(max_frames) + " frames");
    for (std::size_t k = 0; k < i; ++k)
      if (out[k] == out[i])
        throw UsageError("--horizons: " + std::to_string(out[i]) + " is given twice");
  }
  return out;
}

bool stderr_is_terminal() {
  return isatty(fileno(stderr)) != 0;
}

Verbosity& verbosity() {
  static Verbosity v = Verbosity::kNormal;
  return v;
}

void add_verbosity_flags(CLI::App& command) {
  CLI::Option* q = command.add_flag_callback(
      "-q,--quiet", [] { verbosity() = Verbosity::kQuiet; },
      "standard error: errors and warnings only (no progress, no summary)");
  CLI::Option* v = command.add_flag_callback(
      "-v,--verbose", [] { verbosity() = Verbosity::kVerbose; },
      "standard error: the settings and each input file as it is read, too");
  q->excludes(v);
  for (CLI::App* sub : command.get_subcommands({})) add_verbosity_flags(*sub);
}

void note(const std::string& what) {
  if (!quiet()) std::cerr << "takens: " << what << "\n";
}

void detail(const std::string& what) {
  if (verbose()) std::cerr << "takens: " << what << "\n";
}

namespace {
std::atomic<bool> g_stop{false};
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) {
  g_stop_signal = sig;
  g_stop.store(true);
}
}  // namespace

void install_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaction(sig, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

bool stop_requested() {
  return g_stop.load();
}

const std::atomic<bool>& stop_flag() {
  return g_stop;
}

Interrupted::Interrupted()
    : std::runtime_error(std::string("interrupted by SIG") + sigabbrev_np(g_stop_signal)),
      signal_(g_stop_signal) {}

}  // namespace takens::cli

namespace {

// `takens --version`: the version on the first line (what help2man and scripts read), then the
// build, so that a result can be traced to the code and compiler that made it.
std::string version_text() {
  std::string build_type = takens::app::kBuildType;
  if (build_type.empty()) build_type = "none";
  return std::string("takens ") + takens::app::kVersion + "\ncommit: " + takens::app::git_commit() +
         "\ncompiler: " + takens::app::kCompiler + "\nbuild type: " + build_type;
}

int usage_error(const std::string& what, const std::string& sub) {
  std::cerr << "takens: " << what << "\n"
            << "takens: run 'takens " << (sub.empty() ? "" : sub + " ") << "--help' for usage\n";
  return 2;
}

// What CLI11 reports, in our words and on one line.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  // Start-up costs: a command builds the parser of its own subcommand only (all of them for
  // --help or an unknown word), and --version prints before any parser is built.
  if (argc == 2 && std::strcmp(argv[1], "--version") == 0) {
    std::cout << version_text() << "\n";
    return std::cout.flush() ? 0 : 1;
  }
  struct Subcommand {
    const char* name;
    void (*add)(CLI::App&);
  };
  static constexpr Subcommand kSubcommands[] = {
    {"eval", takens::cli::add_eval_command},
    {"simulate", takens::cli::add_simulate_command},
    {"convert", takens::cli::add_convert_command},
    {"replay", takens::cli::add_replay_command},
    {"train", takens::cli::add_train_command},
#if defined(TAKENS_HAVE_DRIVERS)
    {"devices", takens::cli::add_devices_command},
    {"record", takens::cli::add_record_command},
    {"anticipate", takens::cli::add_anticipate_command},
    {"fake-device", takens::cli::add_fake_device_command},
#endif
  };
  CLI::App app{"takens: short-term anticipation of human body motion by DMD with delays", "takens"};
  app.require_subcommand(1);
  app.set_version_flag("--version", version_text());
  // An unknown first word is an unknown subcommand (CLI11 would call it an extra argument).
  std::string sub;
  const Subcommand* chosen = nullptr;
  if (argc > 1 && argv[1][0] != '-') {
    sub = argv[1];
    std::string names;
    for (const Subcommand& s : kSubcommands) {
      names += (names.empty() ? "" : ", ") + std::string(s.name);
      if (sub == s.name) chosen = &s;
    }
    if (!chosen)
      return usage_error("unknown subcommand '" + sub + "' (the subcommands: " + names + ")", "");
  }
  if (chosen) {
    chosen->add(app);
  } else {
    for (const Subcommand& s : kSubcommands) s.add(app);
  }
  for (CLI::App* s : app.get_subcommands({})) takens::cli::add_verbosity_flags(*s);
  takens::cli::set_command_line(argc, argv);
  try {
    app.parse(argc, argv);
    // Everything printed reached its destination, or the run failed; a reader that closed its
    // end (`| head`) ends the program, which is not a failure.
    errno = 0;
    std::cout.flush();
    if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout)) {
      if (errno == EPIPE || takens::cli::stdout_closed()) return 0;
      throw takens::sim::Failure(std::string("standard output: write failed: ") +
                                 std::strerror(errno ? errno : EIO));
    }
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    return usage_error(one_line(e.what()), sub);
  } catch (const takens::cli::UsageError& e) {
    return usage_error(e.what(), sub);
  } catch (const takens::cli::Interrupted& e) {
    std::cerr << "takens: " << e.what() << "; nothing written\n";
    return 128 + e.signal();
  } catch (const std::exception& e) {
    std::cerr << "takens: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
