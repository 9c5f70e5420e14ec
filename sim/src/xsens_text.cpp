// SPDX-License-Identifier: Apache-2.0
// Xsens MT Manager text exports: see xsens_text.hpp.
#include "takens/sim/xsens_text.hpp"

#include "takens/sim/text_file.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>
#include <system_error>

namespace takens::sim {

namespace {

constexpr std::int64_t kCounterWrap = 65536;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

bool parse_double(std::string_view s, double& out) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc{} && ptr == s.data() + s.size() && std::isfinite(out);
}

std::vector<std::string_view> split_tabs(std::string_view line) {
  std::vector<std::string_view> out;
  for (;;) {
    const auto tab = line.find('\t');
    out.push_back(trim(line.substr(0, tab)));
    if (tab == std::string_view::npos) break;
    line.remove_prefix(tab + 1);
  }
  return out;
}

}  // namespace

XsensText read_xsens_text(const std::string& path) {
  std::istringstream in(read_text_file(path, "Xsens text export"));
  XsensText out;
  out.path = path;
  auto fail = [&](int line, const std::string& what) {
    throw Failure(path + ":" + std::to_string(line) + ": " + what);
  };
  std::string line;
  int line_no = 0;
  // Header: "Acquisition frequency: <f> Hz", then the column names.
  std::array<int, 4> col{-1, -1, -1, -1};  // PacketCounter, Acc_X, Acc_Y, Acc_Z
  std::size_t needed = 0;
  for (;;) {
    if (!std::getline(in, line)) {
      fail(std::max(line_no, 1), out.rate_hz > 0 ? "no column header (PacketCounter ...)"
                                                 : "no 'Acquisition frequency:' line");
    }
    ++line_no;
    const std::string_view l = trim(line);
    if (l.empty() || l.starts_with("//")) continue;
    constexpr std::string_view kFreq = "Acquisition frequency:";
    if (l.starts_with(kFreq)) {
      std::string_view v = trim(l.substr(kFreq.size()));
      if (v.ends_with("Hz")) v = trim(v.substr(0, v.size() - 2));
      if (!parse_double(v, out.rate_hz) || !(out.rate_hz > 0.0))
        fail(line_no, "bad acquisition frequency '" + std::string(l) + "'");
      continue;
    }
    if (out.rate_hz <= 0.0)
      fail(line_no, "expected 'Acquisition frequency: <f> Hz' before the data");
    const auto names = split_tabs(l);
    constexpr std::array<std::string_view, 4> kCols{"PacketCounter", "Acc_X", "Acc_Y", "Acc_Z"};
    for (std::size_t c = 0; c < names.size(); ++c)
      for (std::size_t k = 0; k < kCols.size(); ++k)
        if (names[c] == kCols[k]) col[k] = static_cast<int>(c);
    for (std::size_t k = 0; k < kCols.size(); ++k)
      if (col[k] < 0) fail(line_no, "no column " + std::string(kCols[k]) + " in the header");
    needed = static_cast<std::size_t>(*std::max_element(col.begin(), col.end())) + 1;
    break;
  }

  std::vector<double> acc;
  std::int64_t raw_prev = -1;
  std::int64_t unwrapped = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view l = trim(line);
    if (l.empty() || l.starts_with("//")) continue;
    const auto fields = split_tabs(l);
    if (fields.size() < needed)
      fail(line_no, "expected at least " + std::to_string(needed) +
                        " tab-separated fields, found " + std::to_string(fields.size()));
    double c = 0.0;
    if (!parse_double(fields[col[0]], c) || c != std::floor(c) || c < 0 || c >= kCounterWrap)
      fail(line_no, "bad PacketCounter '" + std::string(fields[col[0]]) + "'");
    const auto raw = static_cast<std::int64_t>(c);
    std::array<double, 3> a{};  // read first: a repeated packet's numbers must be numbers too
    for (int k = 1; k <= 3; ++k) {
      if (!parse_double(fields[col[k]], a[k - 1]))
        fail(line_no, "bad number '" + std::string(fields[col[k]]) + "' in column " +
                          std::to_string(col[k] + 1));
      // Named here, at its line, not later by the log writer at the output's name.
      if (!(std::abs(a[k - 1]) <= kLogMaxAbsAccel))
        fail(line_no, "acceleration '" + std::string(fields[col[k]]) + "' in column " +
                          std::to_string(col[k] + 1) + " is beyond +-" +
                          std::to_string(static_cast<long long>(kLogMaxAbsAccel)) + " m/s^2");
    }
    if (raw_prev < 0) {
      unwrapped = raw;
    } else {
      std::int64_t step = raw - raw_prev;
      if (step <= -kCounterWrap / 2) step += kCounterWrap;  // the 16-bit counter wrapped
      if (step < 0)
        fail(line_no, "PacketCounter goes back from " + std::to_string(raw_prev) + " to " +
                          std::to_string(raw));
      if (step == 0) {  // the same counter again: keep the first sample, count this one
        if (out.repeated++ == 0) out.first_repeat_line = line_no;
        continue;
      }
      if (step > 1) {
        ++out.gaps;
        out.missing += step - 1;
      }
      unwrapped += step;
    }
    raw_prev = raw;
    out.counter.push_back(unwrapped);
    acc.insert(acc.end(), a.begin(), a.end());
  }
  if (in.bad()) throw Failure(path + ": read error");
  if (out.counter.empty()) fail(line_no, "no data lines");
  out.acc = Eigen::Map<const Eigen::Matrix3Xd>(acc.data(), 3,
                                               static_cast<Eigen::Index>(out.counter.size()));
  return out;
}

namespace {

// The log of xsens_mtw_to_log, with each sensor's count of repeated counters.
AccelerometerLog align_mtw(const std::string& lower_back, const std::string& left_foot,
                           const std::string& right_foot, std::array<std::int64_t, 3>& repeated) {
  std::array<XsensText, 3> s{read_xsens_text(lower_back), read_xsens_text(left_foot),
                             read_xsens_text(right_foot)};
  for (int k = 0; k < 3; ++k) repeated[k] = s[k].repeated;
  for (int k = 1; k < 3; ++k) {
    if (s[k].rate_hz != s[0].rate_hz)
      throw Failure(s[k].path + ": acquisition frequency " + std::to_string(s[k].rate_hz) +
                    " Hz differs from " + s[0].path + "'s " + std::to_string(s[0].rate_hz) + " Hz");
    // Counters are unwrapped from each file's first value: bring them into one 16-bit turn.
    const std::int64_t d = s[k].counter.front() - s[0].counter.front();
    const std::int64_t shift = d > kCounterWrap / 2    ? -kCounterWrap
                               : d < -kCounterWrap / 2 ? kCounterWrap
                                                       : 0;
    for (auto& c : s[k].counter) c += shift;
  }
  std::int64_t first = s[0].counter.front(), last = s[0].counter.back();
  for (const auto& x : s) {
    first = std::min(first, x.counter.front());
    last = std::max(last, x.counter.back());
  }
  const auto N = static_cast<Eigen::Index>(last - first + 1);
  AccelerometerLog log;
  log.header.sites = {"Root", "LeftFoot", "RightFoot"};
  log.header.rate_hz = s[0].rate_hz;
  log.header.model = "xsens-mtw";
  log.header.frame = "sensor";
  log.header.source = lower_back + " " + left_foot + " " + right_foot;
  log.header.extra = {
      {"device", "Xsens MTw Awinda (MT Manager text export)"},
      {"first_packet_counter", std::to_string(first % kCounterWrap)},
      {"repeated_packets", std::to_string(s[0].repeated) + "," + std::to_string(s[1].repeated) +
                               "," + std::to_string(s[2].repeated)}};
  log.t_s.resize(N);
  for (Eigen::Index n = 0; n < N; ++n) log.t_s(n) = static_cast<double>(n) / s[0].rate_hz;
  log.accel.setConstant(9, N, std::numeric_limits<double>::quiet_NaN());
  log.present.setConstant(3, N, false);
  for (int k = 0; k < 3; ++k) {
    for (std::size_t i = 0; i < s[k].counter.size(); ++i) {
      const auto n = static_cast<Eigen::Index>(s[k].counter[i] - first);
      log.accel.block<3, 1>(3 * k, n) = s[k].acc.col(static_cast<Eigen::Index>(i));
      log.present(k, n) = true;
    }
  }
  return log;
}

}  // namespace

AccelerometerLog xsens_mtw_to_log(const std::string& lower_back, const std::string& left_foot,
                                  const std::string& right_foot) {
  std::array<std::int64_t, 3> repeated{};
  return align_mtw(lower_back, left_foot, right_foot, repeated);
}

XsensConvertStats convert_xsens_mtw(const std::string& lower_back, const std::string& left_foot,
                                    const std::string& right_foot, const std::string& out_path,
                                    const LogWriterSettings& options) {
  std::array<std::int64_t, 3> repeated{};
  const AccelerometerLog log = align_mtw(lower_back, left_foot, right_foot, repeated);
  write_log(out_path, log, options);
  XsensConvertStats stats;
  stats.rows = log.samples();
  for (Eigen::Index k = 0; k < 3; ++k) {
    stats.present.push_back(log.present.row(k).count());
    stats.dropped.push_back(stats.rows - stats.present.back());
  }
  stats.repeated.assign(repeated.begin(), repeated.end());
  return stats;
}

}  // namespace takens::sim
