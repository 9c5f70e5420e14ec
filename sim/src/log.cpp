// SPDX-License-Identifier: Apache-2.0
// Accelerometer log writer and streaming reader: see log.hpp and docs/log-format.md.
#include "takens/sim/log.hpp"

#include "takens/sim/output_file.hpp"
#include "takens/sim/text_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <string_view>
#include <system_error>

namespace takens::sim {

namespace {

constexpr std::string_view kFormatName = "takens-accel-log";
constexpr std::string_view kUnits = "t_s=s, accel=m/s^2";
constexpr const char* kAxes[3] = {"_ax", "_ay", "_az"};
// The header keys the writer writes itself (and the reader reads as fields, not as extra).
constexpr std::string_view kFieldKeys[] = {"format", "sites", "rate_hz", "units",
                                           "model",  "frame", "source"};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::string no_spaces(std::string_view s) {
  std::string out;
  for (char c : s)
    if (c != ' ' && c != '\t') out += c;
  return out;
}

bool parse_double(std::string_view s, double& out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc{} && ptr == s.data() + s.size();
}

void append_number(std::string& line, double v, int precision) {
  char buf[64];
  const auto res =
      precision > 0 ? std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision)
                    : std::to_chars(buf, buf + sizeof buf, v);
  line.append(buf, res.ptr);
}

std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

void check_header(const LogHeader& h, const std::string& name) {
  if (h.sites.empty()) throw Failure(name + ": a log needs at least one site");
  for (const auto& s : h.sites) {
    if (s.empty() || s.find_first_of(", \t\r\n#") != std::string::npos)
      throw Failure(name + ": bad site name '" + s + "' (no commas, spaces or '#')");
  }
  for (std::size_t i = 0; i < h.sites.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (h.sites[i] == h.sites[k]) throw Failure(name + ": site '" + h.sites[i] + "' twice");
  if (!(h.rate_hz > 0.0) || !std::isfinite(h.rate_hz))
    throw Failure(name + ": bad rate " + std::to_string(h.rate_hz) + " Hz");
  for (const auto& [k, v] : h.extra) {
    if (k.empty() || k.find_first_of(":\r\n") != std::string::npos || k != trim(k))
      throw Failure(name + ": bad header key '" + k + "'");
    if (std::find(std::begin(kFieldKeys), std::end(kFieldKeys), k) != std::end(kFieldKeys)) {
      std::string fields;
      for (std::string_view f : kFieldKeys) fields += (fields.empty() ? "" : ", ") + std::string(f);
      throw Failure(name + ": extra header key '" + k + "' is one of the log's own fields (" +
                    fields + ")");
    }
  }
}

}  // namespace

std::string LogHeader::get(const std::string& key, const std::string& fallback) const {
  for (const auto& [k, v] : extra)
    if (k == key) return v;
  return fallback;
}

std::int64_t AccelerometerLog::dropped() const {
  return static_cast<std::int64_t>(present.size()) - present.count();
}

// ---------------------------------------------------------------------------------------------
// Writer

struct LogWriter::Impl {
  std::unique_ptr<std::ofstream> owned;
  std::ostream* out = nullptr;
  std::string name;
  LogHeader header;
  LogWriterSettings options;
  std::int64_t rows = 0;
  double last_t = -std::numeric_limits<double>::infinity();
  std::string line;
  Eigen::Array<bool, Eigen::Dynamic, 1> present;

  void start() {
    check_header(header, name);
    line = "# format: " + std::string(kFormatName) + " " + std::to_string(kLogFormatVersion) +
           "\n# sites: ";
    for (std::size_t s = 0; s < header.sites.size(); ++s) line += (s ? "," : "") + header.sites[s];
    line += "\n# rate_hz: ";
    append_number(line, header.rate_hz, 0);
    line += "\n# units: " + std::string(kUnits) + "\n";
    line += "# model: " + one_line(header.model.empty() ? "unknown" : header.model) + "\n";
    line += "# frame: " + one_line(header.frame.empty() ? "unknown" : header.frame) + "\n";
    line += "# source: " + one_line(header.source) + "\n";
    for (const auto& [k, v] : header.extra) line += "# " + k + ": " + one_line(v) + "\n";
    line += "t_s";
    for (const auto& s : header.sites)
      for (const char* axis : kAxes) line += "," + s + axis;
    line += "\n";
    *out << line;
    if (!*out) throw Failure(name + ": write failed");
    present.resize(static_cast<Eigen::Index>(header.sites.size()));
  }
};

LogWriter::LogWriter(const std::string& path, const LogHeader& header,
                     const LogWriterSettings& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->name = path;
  impl_->header = header;
  impl_->options = options;
  if (path == "-") {
    impl_->out = &std::cout;
  } else {
    check_header(header, path);
    impl_->owned = std::make_unique<std::ofstream>(path, std::ios::binary | std::ios::trunc);
    if (!*impl_->owned) throw Failure(path + ": cannot create log file");
    impl_->out = impl_->owned.get();
  }
  impl_->start();
}

LogWriter::LogWriter(std::ostream& out, const std::string& name, const LogHeader& header,
                     const LogWriterSettings& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->name = name;
  impl_->header = header;
  impl_->options = options;
  impl_->out = &out;
  impl_->start();
}

LogWriter::LogWriter(LogWriter&&) noexcept = default;
LogWriter& LogWriter::operator=(LogWriter&&) noexcept = default;

LogWriter::~LogWriter() {
  if (impl_ && impl_->out) impl_->out->flush();
}

std::int64_t LogWriter::rows() const {
  return impl_->rows;
}

void LogWriter::write(double t_s, const Eigen::Ref<const Eigen::VectorXd>& accel,
                      const Eigen::Ref<const Eigen::Array<bool, Eigen::Dynamic, 1>>& present) {
  Impl& w = *impl_;
  const Eigen::Index S = static_cast<Eigen::Index>(w.header.sites.size());
  if (accel.size() != 3 * S || present.size() != S)
    throw Failure(w.name + ": row of " + std::to_string(accel.size()) + " values and " +
                  std::to_string(present.size()) + " flags for " + std::to_string(S) + " sites");
  if (!std::isfinite(t_s) || !(t_s > w.last_t))
    throw Failure(w.name + ": timestamp " + std::to_string(t_s) + " s is not after the previous " +
                  std::to_string(w.last_t) + " s");
  w.line.clear();
  append_number(w.line, t_s, 0);
  for (Eigen::Index s = 0; s < S; ++s) {
    if (!present(s)) {
      w.line += ",,,";
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const double v = accel(3 * s + k);
      if (!std::isfinite(v))
        throw Failure(w.name + ": non-finite value for present site " + w.header.sites[s] +
                      " at t = " + std::to_string(t_s) + " s");
      if (!(std::abs(v) <= kLogMaxAbsAccel))
        throw Failure(w.name + ": acceleration " + std::to_string(v) + " m/s^2 of site " +
                      w.header.sites[s] + " at t = " + std::to_string(t_s) + " s is beyond +-" +
                      std::to_string(static_cast<long long>(kLogMaxAbsAccel)));
      w.line += ',';
      append_number(w.line, v, w.options.precision);
    }
  }
  w.line += '\n';
  *w.out << w.line;
  if (w.options.flush_each_row) w.out->flush();
  if (!*w.out) throw Failure(w.name + ": write failed");
  w.last_t = t_s;
  ++w.rows;
}

void LogWriter::write(double t_s, const Eigen::Ref<const Eigen::VectorXd>& accel) {
  Impl& w = *impl_;
  const Eigen::Index S = static_cast<Eigen::Index>(w.header.sites.size());
  if (accel.size() != 3 * S)
    throw Failure(w.name + ": row of " + std::to_string(accel.size()) + " values for " +
                  std::to_string(S) + " sites");
  for (Eigen::Index s = 0; s < S; ++s)
    w.present(s) =
        !(std::isnan(accel(3 * s)) || std::isnan(accel(3 * s + 1)) || std::isnan(accel(3 * s + 2)));
  write(t_s, accel, w.present);
}

void LogWriter::close() {
  impl_->out->flush();
  if (!*impl_->out) throw Failure(impl_->name + ": write failed");
  if (impl_->owned) {
    impl_->owned->close();
    if (impl_->owned->fail()) throw Failure(impl_->name + ": write failed on close");
    impl_->owned.reset();
    impl_->out = nullptr;
  }
}

// ---------------------------------------------------------------------------------------------
// Reader: one pass over a buffer refilled with read(2) (or istream::read), lines and cells as
// views into it, numbers by std::from_chars: no per-row string and no allocation once the row's
// vectors have their size.

namespace {
constexpr std::size_t kReadChunk = 1 << 20;  // bytes per read
constexpr std::size_t kQuoteChars = 40;      // of a bad cell, in an error message

// A cell quoted in an error message: one line, at most kQuoteChars characters.
std::string quote(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, kQuoteChars))
    out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
  if (s.size() > kQuoteChars) out += "...";
  return out;
}
}  // namespace

struct LogReader::Impl {
  std::istream* in = nullptr;  // the stream constructor's
  int fd = -1;
  bool own_fd = false;
  std::string name;
  LogHeader header;
  std::vector<char> buf;
  std::size_t begin = 0, end = 0;  // unread bytes: buf[begin, end)
  bool eof = false;
  std::string_view line;
  int line_no = 0;
  std::int64_t rows = 0;
  bool truncated = false;
  int truncated_line = 0;
  bool done = false;
  double last_t = -std::numeric_limits<double>::infinity();
  std::vector<std::string_view> cells;

  ~Impl() {
    if (own_fd && fd >= 0) ::close(fd);
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw Failure(name + ":" + std::to_string(std::max(line_no, 1)) + ": " + what);
  }
  [[noreturn]] void fail(std::size_t column, const std::string& what) const {
    throw Failure(name + ":" + std::to_string(line_no) + ":" + std::to_string(column) + ": " +
                  what);
  }
  // Moves the unread bytes to the front and reads more after them; false at the end of input.
  bool fill() {
    if (eof) return false;
    if (begin > 0) {
      std::memmove(buf.data(), buf.data() + begin, end - begin);
      end -= begin;
      begin = 0;
    }
    if (buf.size() - end < kReadChunk / 2) buf.resize(end + kReadChunk);
    std::size_t got = 0;
    if (in) {
      in->read(buf.data() + end, static_cast<std::streamsize>(buf.size() - end));
      got = static_cast<std::size_t>(in->gcount());
      if (in->bad()) throw Failure(name + ": read error");
    } else {
      for (;;) {
        const ssize_t n = ::read(fd, buf.data() + end, buf.size() - end);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) throw Failure(name + ": read error: " + std::strerror(errno));
        got = static_cast<std::size_t>(n);
        break;
      }
    }
    if (got == 0) eof = true;
    end += got;
    return got > 0;
  }
  // True when no byte follows the line just read.
  bool at_end() {
    if (begin < end) return false;
    return !fill();
  }
  // Reads a line into `line`; false at the end of input. `terminated` tells whether it ended
  // with '\n'. The view lives until the next get() or at_end().
  bool get(bool& terminated) {
    for (;;) {
      const char* from = buf.data() + begin;
      // (memchr of nothing: buf may not be allocated yet, and a null pointer is UB even then)
      const auto* nl =
          end > begin ? static_cast<const char*>(std::memchr(from, '\n', end - begin)) : nullptr;
      if (nl) {
        line = std::string_view(from, static_cast<std::size_t>(nl - from));
        begin += line.size() + 1;
        terminated = true;
        break;
      }
      if (end - begin > kMaxLineBytes) {
        ++line_no;
        fail("line longer than " + std::to_string(kMaxLineBytes) + " bytes: not a log row");
      }
      if (!fill()) {
        if (begin == end) return false;
        line = std::string_view(buf.data() + begin, end - begin);
        begin = end;
        terminated = false;
        break;
      }
    }
    ++line_no;
    if (line_no == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);  // UTF-8 BOM
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.find('\r') != std::string_view::npos)
      fail(
          "carriage return inside a line: lines must end with LF or CRLF (a file with CR-only "
          "line ends, as old Mac OS wrote, needs converting)");
    return true;
  }
  void split() {
    cells.clear();
    std::string_view rest(line);
    for (;;) {
      const auto comma = rest.find(',');
      cells.push_back(trim(rest.substr(0, comma)));
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
    }
  }
  void read_header();
};

void LogReader::Impl::read_header() {
  bool have_format = false, have_sites = false, have_rate = false, have_units = false;
  bool terminated = true;
  for (;;) {
    if (!get(terminated)) fail("no column header line: not a takens accelerometer log");
    if (line.empty() || line[0] != '#') break;
    std::string_view body = trim(line.substr(1));
    const auto colon = body.find(':');
    if (colon == std::string_view::npos) continue;  // a free comment
    const std::string key(trim(body.substr(0, colon)));
    const std::string value(trim(body.substr(colon + 1)));
    if (key == "format") {
      const auto space = value.rfind(' ');
      double v = 0;
      if (space == std::string::npos ||
          trim(std::string_view(value).substr(0, space)) != kFormatName ||
          !parse_double(std::string_view(value).substr(space + 1), v) || v != std::floor(v) ||
          v < 1)
        fail("not a takens accelerometer log: format '" + quote(value) + "'");
      if (v > kLogFormatVersion)
        fail("log format version " + quote(value.substr(space + 1)) +
             " is newer than this reader's " + std::to_string(kLogFormatVersion));
      header.version = static_cast<int>(v);
      have_format = true;
    } else if (key == "sites") {
      header.sites.clear();
      std::string_view rest(value);
      for (;;) {
        const auto comma = rest.find(',');
        header.sites.emplace_back(trim(rest.substr(0, comma)));
        if (header.sites.back().empty()) fail("empty site name in '# sites:'");
        if (comma == std::string_view::npos) break;
        rest.remove_prefix(comma + 1);
      }
      have_sites = true;
    } else if (key == "rate_hz") {
      if (!parse_double(value, header.rate_hz) || !(header.rate_hz > 0.0) ||
          !std::isfinite(header.rate_hz))
        fail("bad rate_hz '" + quote(value) + "'");
      have_rate = true;
    } else if (key == "units") {
      if (no_spaces(value) != no_spaces(kUnits))
        fail("unsupported units '" + quote(value) + "' (expected '" + std::string(kUnits) + "')");
      have_units = true;
    } else if (key == "model") {
      header.model = value;
    } else if (key == "frame") {
      header.frame = value;
    } else if (key == "source") {
      header.source = value;
    } else {
      header.extra.emplace_back(key, value);  // any other key is kept, in file order
    }
  }
  if (!have_format) fail("not a takens accelerometer log: no '# format:' line before the columns");
  if (!have_sites) fail("no '# sites:' line in the header");
  if (!have_rate) fail("no '# rate_hz:' line in the header");
  if (!have_units) fail("no '# units:' line in the header");
  split();
  std::vector<std::string> expected{"t_s"};
  for (const auto& s : header.sites)
    for (const char* axis : kAxes) expected.push_back(s + axis);
  for (std::size_t c = 0; c < std::max(expected.size(), cells.size()); ++c) {
    if (c >= cells.size())
      fail(cells.size() + 1, "column header ends early: expected '" + expected[c] + "'");
    if (c >= expected.size())
      fail(c + 1, "column '" + quote(cells[c]) + "' is not one of the sites' columns");
    if (cells[c] != expected[c])
      fail(c + 1, "expected column '" + expected[c] + "', found '" + quote(cells[c]) + "'");
  }
}

LogReader::LogReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->name = path;
  if (path == "-") {
    impl_->fd = STDIN_FILENO;
  } else {
    impl_->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (impl_->fd < 0) throw Failure(path + ": cannot open log file: " + std::strerror(errno));
    impl_->own_fd = true;
    struct stat st {};
    if (::fstat(impl_->fd, &st) == 0 && S_ISDIR(st.st_mode))
      throw Failure(path + ": is a folder, not a log file");
  }
  impl_->read_header();
}

LogReader::LogReader(std::istream& in, const std::string& name) : impl_(std::make_unique<Impl>()) {
  impl_->name = name;
  impl_->in = &in;
  impl_->read_header();
}

LogReader::LogReader(LogReader&&) noexcept = default;
LogReader& LogReader::operator=(LogReader&&) noexcept = default;
LogReader::~LogReader() = default;

const LogHeader& LogReader::header() const {
  return impl_->header;
}
bool LogReader::truncated() const {
  return impl_->truncated;
}
int LogReader::truncated_line() const {
  return impl_->truncated_line;
}
std::int64_t LogReader::rows() const {
  return impl_->rows;
}
int LogReader::line() const {
  return impl_->line_no;
}

bool LogReader::next(LogRow& row) {
  Impl& r = *impl_;
  if (r.done) return false;
  bool terminated = true;
  if (!r.get(terminated)) {
    r.done = true;
    return false;
  }
  const std::size_t S = r.header.sites.size();
  const std::size_t n_cells = 1 + 3 * S;
  auto cut_off = [&] {
    r.truncated = true;
    r.truncated_line = r.line_no;
    r.done = true;
    return false;
  };
  if (!terminated) return cut_off();  // a recorder killed mid-line: never trust its last cell
  if (trim(r.line).empty()) {
    if (!r.at_end()) r.fail(1, "empty line");
    r.done = true;  // a blank last line ends the log
    return false;
  }
  r.split();
  if (r.cells.size() < n_cells) {
    const std::size_t found = r.cells.size();
    if (r.at_end()) return cut_off();
    r.fail(found, "expected " + std::to_string(n_cells) + " cells, found " + std::to_string(found));
  }
  if (r.cells.size() > n_cells)
    r.fail(n_cells + 1, "expected " + std::to_string(n_cells) + " cells, found " +
                            std::to_string(r.cells.size()));

  row.accel.resize(static_cast<Eigen::Index>(3 * S));
  row.present.resize(static_cast<Eigen::Index>(S));
  if (r.cells[0].empty()) r.fail(1, "empty timestamp");
  if (!parse_double(r.cells[0], row.t_s)) r.fail(1, "not a number '" + quote(r.cells[0]) + "'");
  if (!std::isfinite(row.t_s)) r.fail(1, "not a finite number '" + quote(r.cells[0]) + "'");
  if (!(row.t_s > r.last_t))
    r.fail(1, "timestamp " + quote(r.cells[0]) + " is not after the previous row's");
  for (std::size_t s = 0; s < S; ++s) {
    const std::size_t c0 = 1 + 3 * s;
    const int empty =
        int(r.cells[c0].empty()) + int(r.cells[c0 + 1].empty()) + int(r.cells[c0 + 2].empty());
    const auto i = static_cast<Eigen::Index>(s);
    if (empty == 3) {
      row.present(i) = false;
      row.accel.segment<3>(3 * i).setConstant(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    if (empty != 0) {
      std::size_t c = c0;
      while (!r.cells[c].empty()) ++c;
      r.fail(c + 1, "site " + r.header.sites[s] +
                        ": empty cell beside numbers (a dropped sample leaves all three empty)");
    }
    row.present(i) = true;
    for (std::size_t k = 0; k < 3; ++k) {
      const std::string_view cell = r.cells[c0 + k];
      double v = 0.0;
      if (!parse_double(cell, v)) r.fail(c0 + k + 1, "not a number '" + quote(cell) + "'");
      if (!std::isfinite(v)) r.fail(c0 + k + 1, "not a finite number '" + quote(cell) + "'");
      if (!(std::abs(v) <= kLogMaxAbsAccel))
        r.fail(c0 + k + 1, "acceleration '" + quote(cell) + "' m/s^2 is beyond +-" +
                               std::to_string(static_cast<long long>(kLogMaxAbsAccel)) +
                               " (no accelerometer reads it; its squared error would overflow)");
      row.accel(3 * i + static_cast<Eigen::Index>(k)) = v;
    }
  }
  r.last_t = row.t_s;
  ++r.rows;
  return true;
}

// ---------------------------------------------------------------------------------------------

AccelerometerLog read_log(const std::string& path) {
  LogReader reader(path);
  AccelerometerLog log;
  log.header = reader.header();
  const Eigen::Index S = log.sites();
  std::vector<double> t, a;
  std::vector<bool> p;
  LogRow row;
  while (reader.next(row)) {
    t.push_back(row.t_s);
    a.insert(a.end(), row.accel.data(), row.accel.data() + row.accel.size());
    for (Eigen::Index s = 0; s < S; ++s) p.push_back(row.present(s));
  }
  const auto N = static_cast<Eigen::Index>(t.size());
  log.t_s = Eigen::Map<const Eigen::VectorXd>(t.data(), N);
  log.accel = Eigen::Map<const Eigen::MatrixXd>(a.data(), 3 * S, N);
  log.present.resize(S, N);
  for (Eigen::Index n = 0; n < N; ++n)
    for (Eigen::Index s = 0; s < S; ++s) log.present(s, n) = p[n * S + s];
  log.truncated = reader.truncated();
  return log;
}

void write_log(const std::string& path, const AccelerometerLog& log,
               const LogWriterSettings& options) {
  const Eigen::Index S = log.sites();
  if (log.accel.rows() != 3 * S || log.accel.cols() != log.t_s.size() || log.present.rows() != S ||
      log.present.cols() != log.t_s.size())
    throw Failure(path + ": log of inconsistent shape (" + std::to_string(log.accel.rows()) + "x" +
                  std::to_string(log.accel.cols()) + " values, " + std::to_string(S) + " sites, " +
                  std::to_string(log.t_s.size()) + " timestamps)");
  // Into a temporary file renamed into place when whole: a failure leaves the old file as it was.
  OutputFile file(path);
  {
    LogWriter writer(file.stream(), path == "-" ? "standard output" : path, log.header, options);
    Eigen::Array<bool, Eigen::Dynamic, 1> present(S);
    for (Eigen::Index n = 0; n < log.t_s.size(); ++n) {
      present = log.present.col(n);
      writer.write(log.t_s(n), log.accel.col(n), present);
    }
    writer.close();
  }
  file.commit();
}

}  // namespace takens::sim
