// SPDX-License-Identifier: Apache-2.0
// What the subcommands print and draw: CSV fields, JSON, gnuplot.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

namespace takens::sim {
class OutputFile;
}

namespace takens::cli {

// Standard output's reader closed its end (EPIPE, `| head`): the command that saw it ends, and
// main() then exits 0 instead of reporting the failed write.
inline bool& stdout_closed() {
  static bool closed = false;
  return closed;
}

// A CSV field per RFC 4180: as is, or in double quotes (inner quotes doubled) when it holds a
// comma, a quote, CR or LF.
std::string csv_field(const std::string& s);

// JSON as nlohmann-json writes it, two-space indent, one final newline: names escaped, NaN and
// infinities as null, invalid UTF-8 replaced by U+FFFD.
void print_json(std::ostream& out, const nlohmann::json& value);
void print_json(std::ostream& out, const nlohmann::ordered_json& value);

// The command line the program was started with, kept by main() for the metadata below.
void set_command_line(int argc, const char* const* argv);
// It as a shell would take it back: words with spaces or quotes in single quotes.
std::string command_line();

// What a results file of eval or replay holds, said in the file itself: a reader needs neither
// the command that wrote it nor these docs to know the unit, the rate or the horizons.
struct OutputMeta {
  std::string command;               // the subcommand: "eval", "replay"
  std::vector<std::string> inputs;   // the files read ("-": standard input)
  double rate_hz = 0;                // of the frames the horizons count
  std::vector<int> horizons_frames;  // empty when there is none (eval --reconstruct)
  std::string units;                 // of the error columns: "mm^2", "mm", "(m/s^2)^2"
  std::string error;                 // what one error figure is, in a sentence
  // The method(s) and their settings, in the order the options are written.
  nlohmann::ordered_json settings = nlohmann::ordered_json::object();
};

// The JSON document of eval and replay, one shape for both: takens_version, command,
// command_line, inputs, rate_hz, horizons_frames, horizons_s, units, error, settings; the caller
// adds its summary fields and "rows" (a list of objects, one per table row).
nlohmann::ordered_json json_document(const OutputMeta& meta);
// The same facts as leading "# key: value" lines of a CSV (pandas: comment='#'; numpy:
// genfromtxt(comments='#')), the settings one per line; `extra` (summary fields of the run)
// after them. Values with a line break are written as JSON strings, so each stays one line.
void write_csv_metadata(std::ostream& out, const OutputMeta& meta,
                        const nlohmann::ordered_json& extra = nlohmann::ordered_json::object());
// -v: the same lines on standard error ("takens: key: value"), but the inputs, which -v names
// one by one as they are read.
void echo_settings(const OutputMeta& meta);

// Runs gnuplot with `script` on its standard input: no shell, so no quoting of paths beyond the
// script's own (gnuplot_quote). Throws takens::sim::Failure when gnuplot is missing or fails.
void run_gnuplot(const std::string& script);
// Throws takens::sim::Failure unless `path` is a whole PNG (its signature, and the IEND chunk at
// its end): gnuplot's pngcairo exits 0 on a full disk and leaves the image cut off.
void check_png(const std::string& path);
// The PNG gnuplot drew at `drawn` (check_png) copied into `png` and committed; else a Failure
// and `png`'s old file is kept.
void commit_drawn_png(sim::OutputFile& png, const std::string& drawn);
// A gnuplot single-quoted string: 'it''s' for it's.
std::string gnuplot_quote(const std::string& s);

// replay --plot: one site's three axes over a time window, the log and every method's
// forecast `horizon` frames ahead, each line's error in the one legend.
struct ReplayPlot {
  std::string site;
  int horizon = 1;  // frames ahead
  double rate_hz = 0;
  double from_s = 0, to_s = 0;  // the window drawn: the times the forecasts are for
  Eigen::Array3d lo, hi;        // the log's range per axis in the window (the y ranges)
  // The data's methods in column order: the streaming methods' labels, then "zero", "cv".
  std::vector<std::string> methods;
  // Per method: mean squared error `horizon` frames ahead over the window and the three axes.
  std::vector<double> mse;
  std::size_t points = 0;  // forecast origins drawn
};
// The rows of `all` (as replay_plot_script's data) in plot.from_s..to_s copied into `window`, and
// plot's lo, hi, mse and points from them. Throws sim::Failure when none is in the window.
ReplayPlot window_of_plot(const std::filesystem::path& all, const std::filesystem::path& window,
                          ReplayPlot plot);
// The gnuplot script drawing `data` (CSV: time; the log's three axes; then each method's three)
// into `png`.
std::string replay_plot_script(const std::string& png, const std::string& data,
                               const ReplayPlot& plot);
// A method's name in a figure key: "adaptive DMDd", "zero-order hold", ...
std::string method_key_title(const std::string& label);

}  // namespace takens::cli
