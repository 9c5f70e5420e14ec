// SPDX-License-Identifier: Apache-2.0
// What the subcommands print and draw: CSV fields, JSON, gnuplot.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <filesystem>
#include <iosfwd>
#include <string>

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

// replay --plot: the gnuplot script drawing `data` (CSV: time, then truth, the streaming method,
// zero-order hold and constant velocity, three axes each) into `png`, `horizon` frames ahead;
// lo/hi: the truth's range per axis (the y ranges).
std::string replay_plot_script(const std::string& png, const std::string& data,
                               const std::string& site, int horizon, double rate_hz,
                               const Eigen::Array3d& lo, const Eigen::Array3d& hi,
                               const std::string& method);

}  // namespace takens::cli
