// SPDX-License-Identifier: Apache-2.0
// Accelerometer logs: one CSV format for every source (simulator, recorder, converters).
//
// A log is a self-describing header of '#' comment lines (format version, sites, rate, units,
// sensor model, frame, source, free key/value lines), a column header
// `t_s,<site>_ax,<site>_ay,<site>_az,...`, then one row per time step: the timestamp in seconds
// and, per site, the three accelerations in m/s^2. A dropped sample is three empty cells, never a
// filled-in value. docs/log-format.md is the specification.
//
// LogWriter writes row by row (optionally flushing each row, for a recorder that may be killed);
// LogReader streams row by row and never holds more than one line, so a log of hours costs the
// memory of one row; it reads a file, "-" (standard input) or a pipe once, front to back, in one
// pass (read(2) into a buffer, std::from_chars). Malformed input throws takens::sim::Failure
// "file:line:column: problem" (the column is the 1-based cell number; a bad cell is quoted, cut to
// 40 characters). A UTF-8 byte-order mark before the first line is skipped; CRLF line ends are
// read, a CR inside a line (CR-only line ends) is an error. A last line cut off mid-row (no final
// newline, or fewer cells than the header) is not an error: the reader stops before it and
// truncated() says so. read_log()/write_log() are whole-log conveniences built on them; write_log()
// writes a temporary file and renames it into place when whole (output_file.hpp).
#pragma once

#include "takens/sim/motion.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace takens::sim {

inline constexpr int kLogFormatVersion = 1;
// The largest acceleration a log holds, m/s^2 (about 100,000 g, the top of shock accelerometers):
// the writer refuses a larger value and the reader reports it as file:line:column, so that no
// squared error or mean overflows to inf.
inline constexpr double kLogMaxAbsAccel = 1e6;

struct LogHeader {
  std::vector<std::string> sites;  // site names, in column order
  double rate_hz = 0.0;            // nominal sample rate (the timestamps are authoritative)
  std::string model;               // how the values were made: "ideal", "imu", "xsens-mtw", ...
  std::string frame;               // axes of the values: "world" or "sensor"
  std::string source;              // where they came from (a file, a device)
  // Further "# key: value" lines, in file order (e.g. "seed", "noise_density_ug").
  std::vector<std::pair<std::string, std::string>> extra;
  int version = kLogFormatVersion;

  int channels() const { return 3 * static_cast<int>(sites.size()); }
  // Value of an extra key, or `fallback` when absent.
  std::string get(const std::string& key, const std::string& fallback = "") const;
};

// One time step. accel has 3 values per site (ax, ay, az); a dropped site's three are NaN and its
// present flag is false.
struct LogRow {
  double t_s = 0.0;
  Eigen::VectorXd accel;                          // 3 S, m/s^2
  Eigen::Array<bool, Eigen::Dynamic, 1> present;  // S
};

// A whole log in memory (what the simulator and converters produce).
struct AccelerometerLog {
  LogHeader header;
  Eigen::VectorXd t_s;                                         // N timestamps, s
  Eigen::MatrixXd accel;                                       // 3 S x N, m/s^2, NaN = dropped
  Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> present;  // S x N
  bool truncated = false;  // read_log(): the file's last line was cut off and skipped

  int samples() const { return static_cast<int>(t_s.size()); }
  int sites() const { return static_cast<int>(header.sites.size()); }
  // Dropped samples (site x time steps marked absent) over the whole log.
  std::int64_t dropped() const;
};

struct LogWriterSettings {
  bool flush_each_row = false;  // flush after every row (a recorder that may be killed)
  // Significant digits of the accelerations; 0 writes the shortest text that reads back to the
  // same double (exact round trip).
  int precision = 0;
};

// Writes a log row by row. Cost: one formatted line per row, no other memory. Throws Failure on a
// bad header (no sites, a site name with ',' or whitespace, rate <= 0), on a row of the wrong
// size, a non-finite value marked present, a timestamp not after the previous one, and on I/O
// failure. Not copyable; movable.
class LogWriter {
 public:
  // Creates (truncates) `path`; "-" writes to standard output.
  LogWriter(const std::string& path, const LogHeader& header, const LogWriterSettings& options = {});
  // Writes to a stream the caller keeps alive; `name` stands for it in error messages.
  LogWriter(std::ostream& out, const std::string& name, const LogHeader& header,
            const LogWriterSettings& options = {});
  LogWriter(LogWriter&&) noexcept;
  LogWriter& operator=(LogWriter&&) noexcept;
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;
  ~LogWriter();  // flushes; never throws (call close() to see errors)

  // One row: 3 S accelerations; a site with present[s] == false is written as empty cells.
  void write(double t_s, const Eigen::Ref<const Eigen::VectorXd>& accel,
             const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& present);
  // The same, a site being dropped when any of its three values is NaN.
  void write(double t_s, const Eigen::Ref<const Eigen::VectorXd>& accel);
  void write(const LogRow& row) { write(row.t_s, row.accel, row.present); }
  // Flushes; throws Failure if anything failed to reach the file.
  void close();
  std::int64_t rows() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Streams a log row by row. The constructor reads and checks the header; next() reads one row.
// Cost per row: one line's parse, no allocation once the row's vectors have their size.
class LogReader {
 public:
  explicit LogReader(const std::string& path);  // "-" reads standard input
  // Reads from a stream the caller keeps alive; `name` stands for it in error messages.
  LogReader(std::istream& in, const std::string& name);
  LogReader(LogReader&&) noexcept;
  LogReader& operator=(LogReader&&) noexcept;
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;
  ~LogReader();

  const LogHeader& header() const;
  // Reads the next whole row into `row`; false at the end (or before a cut-off last line).
  // Throws Failure "name:line:column: problem" on a malformed row.
  bool next(LogRow& row);
  // True once next() has met a cut-off last line (no final newline, or fewer cells) and stopped
  // before it; truncated_line() is its line number (0 when not truncated).
  bool truncated() const;
  int truncated_line() const;
  std::int64_t rows() const;  // whole rows returned so far
  int line() const;           // line number of the last line read

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Whole-log conveniences (memory: 3 S + S/8 doubles per row).
AccelerometerLog read_log(const std::string& path);
void write_log(const std::string& path, const AccelerometerLog& log,
               const LogWriterSettings& options = {});

}  // namespace takens::sim
