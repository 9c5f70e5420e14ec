// The live commands' command-line glue: stop signals, the session opened from specs, stdout.
#include "live.hpp"
#include "output.hpp"

#include "takens/sim/motion.hpp"

#include <unistd.h>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>

namespace takens::cli::live {

namespace td = takens::drivers;

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) {
  g_stop.store(true);
}
}  // namespace

void install_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

bool stop_requested() {
  return g_stop.load();
}

const std::atomic<bool>& stop_flag() {
  return g_stop;
}

std::unique_ptr<td::Session> open_session(const std::vector<std::string>& specs, double rate_hz,
                                          double max_latency_s, bool configure) {
  std::vector<td::DeviceSpec> parsed;
  for (const auto& s : specs) {
    auto p = td::parse_spec(s);
    if (!p) throw sim::Failure(p.error().message);
    parsed.push_back(std::move(*p));
  }
  if (!(max_latency_s >= 0) || max_latency_s > 60)
    throw sim::Failure("--max-latency: expected seconds, 0 to 60");
  td::SessionSettings so;
  so.rate_hz = rate_hz;
  so.max_latency_us = static_cast<std::uint32_t>(max_latency_s * 1e6);
  so.configure = configure;
  so.cancel = &g_stop;
  so.on_event = [](const std::string& e) {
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
