// SPDX-License-Identifier: Apache-2.0
// CSV fields, JSON, gnuplot: see output.hpp.
#include "output.hpp"

#include "takens/app/forecaster.hpp"
#include "takens/sim/motion.hpp"
#include "takens/sim/output_file.hpp"

#include <nlohmann/json.hpp>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <ostream>
#include <sstream>

extern char** environ;

namespace takens::cli {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

void print_json(std::ostream& out, const nlohmann::json& value) {
  out << value.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
}

std::string gnuplot_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += '\'';
    out += c == '\n' ? ' ' : c;
  }
  return out + "'";
}

void run_gnuplot(const std::string& script) {
  int fds[2];
  if (::pipe(fds) != 0) throw sim::Failure(std::string("--plot: pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[1]);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  char arg0[] = "gnuplot";
  char* argv[] = {arg0, nullptr};
  pid_t pid = -1;
  const int err = posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[0]);
  if (err != 0) {
    ::close(fds[1]);
    throw sim::Failure(std::string("--plot: cannot run gnuplot (is it installed?): ") +
                       std::strerror(err));
  }
  // gnuplot dying early must be an error here, not a SIGPIPE that ends takens.
  struct sigaction ignore {
  }, old{};
  ignore.sa_handler = SIG_IGN;
  sigaction(SIGPIPE, &ignore, &old);
  bool written = true;
  for (std::size_t done = 0; done < script.size();) {
    const ssize_t n = ::write(fds[1], script.data() + done, script.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      written = false;
      break;
    }
    done += static_cast<std::size_t>(n);
  }
  ::close(fds[1]);
  sigaction(SIGPIPE, &old, nullptr);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!written || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw sim::Failure("--plot: gnuplot failed (its messages are above)");
}

void check_png(const std::string& path) {
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static constexpr unsigned char kEnd[12] = {0,   0,   0,    0,    'I',  'E',
                                             'N', 'D', 0xae, 0x42, 0x60, 0x82};
  std::ifstream in(path, std::ios::binary);
  if (!in) throw sim::Failure("--plot: gnuplot wrote no image");
  std::string head(sizeof kSignature, '\0'), tail(sizeof kEnd, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  in.seekg(-static_cast<std::streamoff>(tail.size()), std::ios::end);
  in.read(tail.data(), static_cast<std::streamsize>(tail.size()));
  if (!in || std::memcmp(head.data(), kSignature, sizeof kSignature) != 0 ||
      std::memcmp(tail.data(), kEnd, sizeof kEnd) != 0)
    throw sim::Failure(
        "--plot: gnuplot's image is cut off or not a PNG (a full disk?); the old file is kept");
}

void commit_drawn_png(sim::OutputFile& png, const std::string& drawn) {
  check_png(drawn);
  std::ifstream in(drawn, std::ios::binary);
  png.stream() << in.rdbuf();
  png.commit();
}

// Forecasts at one horizon against the truth, for one site's three axes: the gnuplot script
// that draws `data` (CSV: time, truth, method, hold, constant velocity; 3 axes each) into `png`.
std::string replay_plot_script(const std::string& png, const std::string& data,
                               const std::string& site, int horizon, double rate_hz,
                               const Eigen::Array3d& lo, const Eigen::Array3d& hi,
                               const std::string& method) {
  std::ostringstream gp;
  std::ostringstream title;
  title << "Forecasts " << horizon << " frames (" << std::setprecision(3)
        << (rate_hz > 0 ? horizon / rate_hz : 0.0) << " s) ahead, site " << site;
  gp << "set terminal pngcairo size 1200,900 font 'sans,10'\n"
     << "set output " << gnuplot_quote(png) << "\n"
     << "set datafile separator ','\n"
     << "set multiplot layout 3,1 title " << gnuplot_quote(title.str()) << "\n"
     << "set grid\nset key outside right\n";
  const char* axes[] = {"ax", "ay", "az"};
  for (int a = 0; a < 3; ++a) {
    // Scaled to the log's range: a diverging forecast (constant velocity on accelerations)
    // would otherwise flatten the truth into a line.
    const double pad = 0.25 * (hi(a) - lo(a)) + 1e-9;
    gp << "set yrange [" << lo(a) - pad << ":" << hi(a) + pad << "]\n";
    gp << "set ylabel '" << axes[a] << " (m/s^2)'\n";
    if (a == 2) gp << "set xlabel 'time (s)'\n";
    gp << "plot " << gnuplot_quote(data) << " using 1:" << 2 + a
       << " with lines lw 2 lc rgb 'black' title 'log', "
       << "'' using 1:" << 5 + a << " with lines lw 1.5 lc rgb '#d62728' title '"
       << app::method_title(app::parse_stream_method(method)) << "', "
       << "'' using 1:" << 8 + a
       << " with lines lw 1 dt 2 lc rgb '#1f77b4' title 'zero-order hold', "
       << "'' using 1:" << 11 + a
       << " with lines lw 1 dt 3 lc rgb '#2ca02c' title 'constant velocity'\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

}  // namespace takens::cli
