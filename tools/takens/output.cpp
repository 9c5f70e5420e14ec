// SPDX-License-Identifier: Apache-2.0
// CSV fields, JSON, gnuplot: see output.hpp.
#include "output.hpp"

#include "commands.hpp"

#include "takens/app/forecaster.hpp"
#include "takens/app/version.hpp"
#include "takens/sim/motion.hpp"
#include "takens/sim/output_file.hpp"

#include <nlohmann/json.hpp>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdlib>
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

void print_json(std::ostream& out, const nlohmann::ordered_json& value) {
  out << value.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << "\n";
}

namespace {
std::vector<std::string>& command_words() {
  static std::vector<std::string> words;
  return words;
}

std::string shell_word(const std::string& w) {
  if (!w.empty() && w.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789-_./,:=+@%") == std::string::npos)
    return w;
  std::string out = "'";
  for (char c : w) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// One metadata value on one CSV comment line.
std::string csv_meta_value(const nlohmann::ordered_json& v) {
  const auto dumped = [](const nlohmann::ordered_json& x) {
    return x.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
  };
  if (v.is_string()) {
    const std::string& t = v.get_ref<const std::string&>();
    for (unsigned char c : t)
      if (c < 0x20) return dumped(v);  // a line break in a path: kept on its line, escaped
    return t;
  }
  if (v.is_array()) {
    std::string out;
    for (const auto& x : v) {
      if (!out.empty()) out += ',';
      out += x.is_string() ? csv_field(csv_meta_value(x)) : csv_meta_value(x);
    }
    return out;
  }
  return dumped(v);
}
}  // namespace

void set_command_line(int argc, const char* const* argv) {
  // "takens", not the path it was started by: the file names the program, not a machine's paths.
  command_words().assign({"takens"});
  for (int i = 1; i < argc; ++i) command_words().emplace_back(argv[i]);
}

std::string command_line() {
  std::string out;
  for (const auto& w : command_words()) out += (out.empty() ? "" : " ") + shell_word(w);
  return out;
}

nlohmann::ordered_json json_document(const OutputMeta& meta) {
  nlohmann::ordered_json doc;
  doc["takens_version"] = app::kVersion;
  doc["command"] = meta.command;
  doc["command_line"] = command_line();
  doc["inputs"] = meta.inputs;
  doc["rate_hz"] = meta.rate_hz;
  doc["horizons_frames"] = meta.horizons_frames;
  nlohmann::ordered_json seconds = nlohmann::ordered_json::array();
  for (int h : meta.horizons_frames)
    seconds.push_back(meta.rate_hz > 0 ? h / meta.rate_hz : std::nan(""));
  doc["horizons_s"] = std::move(seconds);
  doc["units"] = meta.units;
  doc["error"] = meta.error;
  doc["settings"] = meta.settings;
  return doc;
}

void write_csv_metadata(std::ostream& out, const OutputMeta& meta,
                        const nlohmann::ordered_json& extra) {
  const auto line = [&out](const std::string& key, const nlohmann::ordered_json& v) {
    out << "# " << key << ": " << csv_meta_value(v) << "\n";
  };
  const nlohmann::ordered_json doc = json_document(meta);  // items() refers into it
  for (const auto& [key, v] : doc.items()) {
    if (key != "settings") {
      line(key, v);
      continue;
    }
    for (const auto& [name, setting] : v.items()) line(name, setting);
  }
  for (const auto& [key, v] : extra.items()) line(key, v);
}

void echo_settings(const OutputMeta& meta) {
  if (!verbose()) return;
  OutputMeta shown = meta;
  shown.inputs.clear();
  std::ostringstream lines;
  write_csv_metadata(lines, shown);
  std::istringstream in(lines.str());
  for (std::string l; std::getline(in, l);)
    if (l.rfind("# inputs:", 0) != 0) detail(l.substr(2));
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

std::string method_key_title(const std::string& label) {
  if (label == "zero") return "zero-order hold";
  if (label == "cv") return "constant velocity";
  return app::method_title(app::parse_stream_method(label));
}

ReplayPlot window_of_plot(const std::filesystem::path& all, const std::filesystem::path& window,
                          ReplayPlot plot) {
  std::ifstream in(all);
  std::ofstream out(window);
  if (!in || !out) throw sim::Failure("--plot: cannot write in " + window.parent_path().string());
  const std::size_t n = plot.methods.size();
  std::vector<double> sq(n, 0.0);
  plot.lo = Eigen::Array3d::Constant(1e300);
  plot.hi = -plot.lo;
  plot.points = 0;
  std::vector<double> v;
  for (std::string line; std::getline(in, line);) {
    v.clear();
    std::istringstream cells(line);
    for (std::string c; std::getline(cells, c, ',');) v.push_back(std::strtod(c.c_str(), nullptr));
    if (v.size() != 4 + 3 * n || v[0] < plot.from_s || v[0] > plot.to_s) continue;
    ++plot.points;
    out << line << "\n";
    for (int a = 0; a < 3; ++a) {
      plot.lo(a) = std::min(plot.lo(a), v[1 + static_cast<std::size_t>(a)]);
      plot.hi(a) = std::max(plot.hi(a), v[1 + static_cast<std::size_t>(a)]);
      for (std::size_t k = 0; k < n; ++k) {
        const double e =
            v[4 + 3 * k + static_cast<std::size_t>(a)] - v[1 + static_cast<std::size_t>(a)];
        sq[k] += e * e;
      }
    }
  }
  out.close();
  if (!out) throw sim::Failure("--plot: cannot write in " + window.parent_path().string());
  if (plot.points == 0) throw sim::Failure("--plot: no forecast in the window drawn");
  plot.mse.clear();
  for (double s : sq) plot.mse.push_back(s / (3.0 * double(plot.points)));
  return plot;
}

std::string replay_plot_script(const std::string& png, const std::string& data,
                               const ReplayPlot& plot) {
  std::ostringstream gp;
  std::ostringstream title;
  title << std::setprecision(3) << "site " << plot.site << ": forecasts " << plot.horizon
        << " frames (" << (plot.rate_hz > 0 ? plot.horizon / plot.rate_hz : 0.0)
        << " s) ahead against the log, " << plot.from_s << " to " << plot.to_s << " s ("
        << plot.points << " forecasts); key: mean squared error there, (m/s^2)^2";
  // One key for the three panels, above them: fixed margins keep the panels of one size, which
  // a key inside the first panel would not.
  gp << "set terminal pngcairo size 1400,1000 font 'sans,10'\n"
     << "set output " << gnuplot_quote(png) << "\n"
     << "set datafile separator ','\n"
     << "set multiplot layout 3,1 title " << gnuplot_quote(title.str())
     << " margins 0.07,0.98,0.06,0.87 spacing 0,0.035\n"
     << "set grid\nset xrange [" << plot.from_s << ":" << plot.to_s << "]\n";
  // Streaming methods solid in distinct colours, the baselines dashed and dotted: six lines stay
  // apart in the key and where they cross.
  static const char* kColours[] = {"#d62728", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"};
  const std::size_t n = plot.methods.size();
  const char* axes[] = {"ax", "ay", "az"};
  for (int a = 0; a < 3; ++a) {
    if (a == 0)
      gp << "set key at screen 0.5,0.935 center horizontal maxcols 3 samplen 3 spacing 1.1\n";
    else
      gp << "unset key\n";
    // Scaled to the log's range: a diverging forecast (constant velocity on accelerations)
    // would otherwise flatten the log into a line.
    const double pad = 0.15 * (plot.hi(a) - plot.lo(a)) + 1e-9;
    gp << "set yrange [" << plot.lo(a) - pad << ":" << plot.hi(a) + pad << "]\n"
       << "set ylabel '" << axes[a] << " (m/s^2)'\n";
    if (a == 2) gp << "set xlabel 'time the forecast is for (s)'\n";
    gp << "plot " << gnuplot_quote(data) << " using 1:" << 2 + a
       << " with lines lw 1.6 lc rgb 'black' title 'log'";
    for (std::size_t k = 0; k < n; ++k) {
      const std::string& m = plot.methods[k];
      std::ostringstream key;
      key << method_key_title(m) << " (" << std::setprecision(3) << plot.mse[k] << ")";
      gp << ", '' using 1:" << 5 + 3 * k + static_cast<std::size_t>(a) << " with lines ";
      if (m == "zero")
        gp << "lw 1 dt 2 lc rgb '#1f77b4'";
      else if (m == "cv")
        gp << "lw 1 dt 3 lc rgb '#2ca02c'";
      else
        gp << "lw 1.1 lc rgb '" << kColours[k % 5] << "'";
      gp << " title " << gnuplot_quote(key.str());
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

}  // namespace takens::cli
