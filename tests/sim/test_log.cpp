// SPDX-License-Identifier: Apache-2.0
// Log format: round trips, the streaming reader on good, malformed and truncated logs.
#include "takens/sim/log.hpp"

#include "data_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <regex>
#include <sstream>
#include <string>

#include <unistd.h>

namespace {

using takens::sim::AccelerometerLog;
using takens::sim::Failure;
using takens::sim::LogHeader;
using takens::sim::LogReader;
using takens::sim::LogRow;
using takens::sim::LogWriter;

const double kNaN = std::numeric_limits<double>::quiet_NaN();

std::filesystem::path temp_file(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("takens_test_log_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
          "_" + name);
}

LogHeader two_sites() {
  LogHeader h;
  h.sites = {"RightHand", "Root"};
  h.rate_hz = 100.0;
  h.model = "imu";
  h.frame = "sensor";
  h.source = "walk.bvh";
  h.extra = {{"seed", "42"}, {"note", "two sites"}};
  return h;
}

// The text a writer makes, for the reader tests.
const std::string kHeaderText =
    "# format: takens-accel-log 1\n"
    "# sites: RightHand,Root\n"
    "# rate_hz: 100\n"
    "# units: t_s=s, accel=m/s^2\n"
    "# model: imu\n"
    "# frame: sensor\n"
    "# source: walk.bvh\n"
    "t_s,RightHand_ax,RightHand_ay,RightHand_az,Root_ax,Root_ay,Root_az\n";  // line 8

TEST(Log, WriterWritesTheDocumentedFormat) {
  std::ostringstream out;
  {
    LogHeader h = two_sites();
    h.extra.clear();
    LogWriter w(out, "mem", h);
    Eigen::VectorXd a(6);
    a << 0.5, -1.25, 9.80665, 0.1, 0.2, 0.3;
    w.write(0.01, a);
    a.segment<3>(3).setConstant(kNaN);  // Root dropped
    w.write(0.02, a);
    EXPECT_EQ(w.rows(), 2);
    w.close();
  }
  EXPECT_EQ(out.str(), kHeaderText +
                           "0.01,0.5,-1.25,9.80665,0.1,0.2,0.3\n"
                           "0.02,0.5,-1.25,9.80665,,,\n");
}

TEST(Log, RoundTripIsExactAndKeepsDrops) {
  AccelerometerLog log;
  log.header = two_sites();
  const int N = 500;
  log.t_s.resize(N);
  log.accel.resize(6, N);
  log.present.setConstant(2, N, true);
  for (int n = 0; n < N; ++n) {
    log.t_s(n) = (n + 1) / 100.0;
    for (int r = 0; r < 6; ++r) log.accel(r, n) = std::sin(0.37 * n + r) * 30.0 / (r + 1);
  }
  for (int n = 7; n < N; n += 13) {
    log.present(n % 2, n) = false;
    log.accel.block<3, 1>(3 * (n % 2), n).setConstant(kNaN);
  }
  const auto path = temp_file("roundtrip.csv");
  takens::sim::write_log(path.string(), log);
  const auto back = takens::sim::read_log(path.string());
  std::filesystem::remove(path);
  EXPECT_FALSE(back.truncated);
  EXPECT_EQ(back.header.sites, log.header.sites);
  EXPECT_EQ(back.header.rate_hz, 100.0);
  EXPECT_EQ(back.header.model, "imu");
  EXPECT_EQ(back.header.frame, "sensor");
  EXPECT_EQ(back.header.source, "walk.bvh");
  EXPECT_EQ(back.header.get("seed"), "42");
  EXPECT_EQ(back.header.get("note"), "two sites");
  EXPECT_EQ(back.header.get("absent", "none"), "none");
  ASSERT_EQ(back.samples(), N);
  EXPECT_EQ(back.t_s, log.t_s);
  EXPECT_TRUE((back.present == log.present).all());
  EXPECT_EQ(back.dropped(), log.dropped());
  EXPECT_GT(back.dropped(), 30);
  for (int n = 0; n < N; ++n)
    for (int s = 0; s < 2; ++s) {
      if (log.present(s, n)) {
        ASSERT_EQ(back.accel.col(n).segment<3>(3 * s), log.accel.col(n).segment<3>(3 * s)) << n;
      } else {
        ASSERT_TRUE(back.accel.col(n).segment<3>(3 * s).array().isNaN().all()) << n;
      }
    }
}

TEST(Log, ReaderStreamsRowByRow) {
  std::istringstream in(kHeaderText +
                        "0.01,1,2,3,4,5,6\n"
                        "0.02,,,,4.5,5.5,6.5\r\n"  // CRLF is fine
                        "0.03, 7 ,8,9,,,\n");
  LogReader r(in, "mem.csv");
  EXPECT_EQ(r.header().sites.size(), 2u);
  EXPECT_EQ(r.header().rate_hz, 100.0);
  LogRow row;
  ASSERT_TRUE(r.next(row));
  EXPECT_EQ(row.t_s, 0.01);
  EXPECT_EQ(row.accel(5), 6.0);
  EXPECT_TRUE(row.present.all());
  ASSERT_TRUE(r.next(row));
  EXPECT_FALSE(row.present(0));
  EXPECT_TRUE(std::isnan(row.accel(0)) && std::isnan(row.accel(1)) && std::isnan(row.accel(2)));
  EXPECT_TRUE(row.present(1));
  EXPECT_EQ(row.accel(3), 4.5);
  ASSERT_TRUE(r.next(row));
  EXPECT_EQ(row.accel(0), 7.0);
  EXPECT_FALSE(row.present(1));
  EXPECT_FALSE(r.next(row));
  EXPECT_FALSE(r.next(row));
  EXPECT_FALSE(r.truncated());
  EXPECT_EQ(r.rows(), 3);
}

// Expects reading `text` to throw at "mem.csv:<where>: ..." with `words` in the message.
void expect_error(const std::string& text, const std::string& where, const std::string& words) {
  std::istringstream in(text);
  try {
    LogReader r(in, "mem.csv");
    LogRow row;
    while (r.next(row)) {
    }
    ADD_FAILURE() << "no error; expected " << where << ": " << words;
  } catch (const Failure& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("mem.csv:" + where + ": ", 0), 0u) << what;
    EXPECT_NE(what.find(words), std::string::npos) << what;
  }
}

TEST(LogErrors, MalformedRowsNameLineAndColumn) {
  const std::string ok = "0.01,1,2,3,4,5,6\n";
  expect_error(kHeaderText + ok + "0.02,1,abc,3,4,5,6\n" + ok, "10:3", "not a number 'abc'");
  expect_error(kHeaderText + ok + "0.02,1,2,3,4,5,6e\n" + ok, "10:7", "not a number '6e'");
  expect_error(kHeaderText + ok + "0.02,1,2,3,nan,5,6\n" + ok, "10:5", "not a finite number");
  expect_error(kHeaderText + "0.01,1,2,3\n" + ok, "9:4", "expected 7 cells, found 4");
  expect_error(kHeaderText + "0.01,1,2,3,4,5,6,7\n" + ok, "9:8", "expected 7 cells, found 8");
  expect_error(kHeaderText + "0.01,1,,3,4,5,6\n" + ok, "9:3", "site RightHand: empty cell");
  expect_error(kHeaderText + ",1,2,3,4,5,6\n" + ok, "9:1", "empty timestamp");
  expect_error(kHeaderText + "0.02,1,2,3,4,5,6\n0.01,1,2,3,4,5,6\n", "10:1", "not after");
  expect_error(kHeaderText + "\n" + ok, "9:1", "empty line");
}

TEST(LogErrors, MalformedHeaders) {
  expect_error("hello,world\n", "1", "no '# format:' line");
  expect_error("# format: takens-accel-log 2\n", "1", "version 2 is newer");
  expect_error("# format: something-else 1\n", "1", "not a takens accelerometer log");
  std::string t = kHeaderText;
  expect_error(t.replace(t.find("m/s^2"), 5, "g"), "4", "unsupported units");
  t = kHeaderText;
  expect_error(t.replace(t.find("# rate_hz: 100"), 14, "# rate_hz: fast"), "3", "bad rate_hz");
  t = kHeaderText;
  expect_error(t.replace(t.find("# rate_hz: 100\n"), 15, ""), "7", "no '# rate_hz:' line");
  t = kHeaderText;
  expect_error(t.replace(t.find("Root_ay"), 7, "Root_y"), "8:6", "expected column 'Root_ay'");
  t = kHeaderText;
  expect_error(t.replace(t.find(",Root_az"), 8, ""), "8:7", "column header ends early");
  expect_error(kHeaderText.substr(0, kHeaderText.find("t_s,")), "7", "no column header line");
}

TEST(LogErrors, CorruptedLogsThrowErrorOrRead) {
  // Random cuts and byte changes of a good log: each reads (maybe truncated) or throws Failure
  // with a "name:line[:column]:" message; nothing else.
  std::string good = kHeaderText;
  for (int n = 1; n <= 40; ++n)
    good += std::to_string(n / 100.0) + ",1.5,-2,9.81," + (n % 7 ? "0.1,0.2,0.3\n" : ",,\n");
  std::mt19937_64 rng(11);
  const std::string junk = ",,\n#-.e+x0123456789 ";
  int errors = 0, truncated = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::string text = good;
    const std::size_t at = rng() % text.size();
    switch (rng() % 3) {
      case 0:
        text.resize(at);
        break;
      case 1:
        text[at] = junk[rng() % junk.size()];
        break;
      default:
        text.erase(at, 1 + rng() % 10);
        break;
    }
    std::istringstream in(text);
    try {
      LogReader r(in, "fuzz.csv");
      LogRow row;
      while (r.next(row)) {
        ASSERT_EQ(row.accel.size(), 6);
        for (int s = 0; s < 2; ++s)
          ASSERT_EQ(row.present(s), row.accel.segment<3>(3 * s).allFinite());
      }
      truncated += r.truncated();
    } catch (const Failure& e) {
      ++errors;
      ASSERT_TRUE(std::regex_search(e.what(), std::regex("^fuzz\\.csv:[0-9]+(:[0-9]+)?: ")))
          << e.what();
    }
  }
  EXPECT_GT(errors, 50);
  EXPECT_GT(truncated, 50);
}

TEST(LogTruncated, LastLineWithoutNewlineIsDroppedAndFlagged) {
  // A recorder killed mid-line: the last cell may be cut ("9.8" of "9.81"): never trusted.
  std::istringstream in(kHeaderText + "0.01,1,2,3,4,5,6\n0.02,1,2,3,4,5,9.8");
  LogReader r(in, "cut.csv");
  LogRow row;
  ASSERT_TRUE(r.next(row));
  EXPECT_FALSE(r.truncated());
  EXPECT_FALSE(r.next(row));
  EXPECT_TRUE(r.truncated());
  EXPECT_EQ(r.truncated_line(), 10);
  EXPECT_EQ(r.rows(), 1);
  EXPECT_FALSE(r.next(row));
}

TEST(LogTruncated, LastLineWithFewerCellsIsDroppedAndFlagged) {
  std::istringstream in(kHeaderText + "0.01,1,2,3,4,5,6\n0.02,1,2,3,4,5,6\n0.03,1,2\n");
  LogReader r(in, "short.csv");
  LogRow row;
  int n = 0;
  while (r.next(row)) ++n;
  EXPECT_EQ(n, 2);
  EXPECT_TRUE(r.truncated());
  EXPECT_EQ(r.truncated_line(), 11);
  // Even a half-written number there is no error: the row is simply not whole.
  std::istringstream in2(kHeaderText + "0.01,1,2,3,4,5,6\n0.02,1,2,3,4.");
  LogReader r2(in2, "half.csv");
  while (r2.next(row)) {
  }
  EXPECT_TRUE(r2.truncated());
  EXPECT_EQ(r2.rows(), 1);
  // read_log() says so too.
  const auto path = temp_file("trunc.csv");
  {
    std::ofstream f(path);
    f << kHeaderText << "0.01,1,2,3,4,5,6\n0.02,1,2,3,4";
  }
  const auto log = takens::sim::read_log(path.string());
  std::filesystem::remove(path);
  EXPECT_TRUE(log.truncated);
  EXPECT_EQ(log.samples(), 1);
  // A blank last line is just the end.
  std::istringstream in3(kHeaderText + "0.01,1,2,3,4,5,6\n\n");
  LogReader r3(in3, "blank.csv");
  while (r3.next(row)) {
  }
  EXPECT_FALSE(r3.truncated());
  EXPECT_EQ(r3.rows(), 1);
}

TEST(LogWriter, FlushEachRowMakesRowsVisibleWhileRecording) {
  const auto path = temp_file("live.csv");
  {
    takens::sim::LogWriterSettings o;
    o.flush_each_row = true;
    LogWriter w(path.string(), two_sites(), o);
    Eigen::VectorXd a = Eigen::VectorXd::LinSpaced(6, 1, 6);
    w.write(0.01, a);
    w.write(0.02, a);
    // The writer is still open: a reader sees both rows now.
    LogReader r(path.string());
    LogRow row;
    int n = 0;
    while (r.next(row)) ++n;
    EXPECT_EQ(n, 2);
    EXPECT_FALSE(r.truncated());
  }
  std::filesystem::remove(path);
}

TEST(LogWriter, RejectsWhatTheFormatCannotHold) {
  std::ostringstream out;
  LogHeader h = two_sites();
  h.sites = {"Right Hand"};
  EXPECT_THROW(LogWriter(out, "mem", h), Failure);
  h.sites = {"a,b"};
  EXPECT_THROW(LogWriter(out, "mem", h), Failure);
  h.sites = {};
  EXPECT_THROW(LogWriter(out, "mem", h), Failure);
  h = two_sites();
  h.rate_hz = 0;
  EXPECT_THROW(LogWriter(out, "mem", h), Failure);
  LogWriter w(out, "mem", two_sites());
  Eigen::VectorXd a = Eigen::VectorXd::Ones(6);
  Eigen::Array<bool, Eigen::Dynamic, 1> present = Eigen::Array<bool, 2, 1>(true, true);
  w.write(1.0, a, present);
  EXPECT_THROW(w.write(1.0, a, present), Failure);  // time must increase
  a(2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(w.write(2.0, a, present), Failure);  // present but not finite
  a(2) = kNaN;
  EXPECT_THROW(w.write(2.0, a, present), Failure);  // NaN marked present
  EXPECT_NO_THROW(w.write(2.0, a));               // NaN without a mask: dropped
  EXPECT_THROW(w.write(3.0, Eigen::VectorXd::Ones(5)), Failure);
  EXPECT_THROW(LogWriter("/nonexistent/dir/x.csv", two_sites()), Failure);
  EXPECT_THROW(LogReader("/nonexistent/x.csv"), Failure);
}

TEST(Log, DocumentedExampleReads) {
  // docs/log-format.md's example, read as a user would.
  const auto doc = takens::test::source_dir() / "docs/log-format.md";
  std::ifstream f(doc);
  ASSERT_TRUE(f) << doc;
  std::stringstream text;
  text << f.rdbuf();
  const std::string md = text.str();
  const auto start = md.find("```csv\n");
  ASSERT_NE(start, std::string::npos);
  const auto end = md.find("```", start + 7);
  std::istringstream in(md.substr(start + 7, end - start - 7));
  LogReader r(in, "example.csv");
  LogRow row;
  int n = 0, dropped = 0;
  while (r.next(row)) {
    ++n;
    dropped += static_cast<int>((!row.present).count());
  }
  EXPECT_GE(n, 3);
  EXPECT_GE(dropped, 1);
  EXPECT_FALSE(r.truncated());
}

}  // namespace

namespace {

// A UTF-8 byte-order mark (as Windows editors write) is not part of the log.
TEST(LogInput, AByteOrderMarkIsSkipped) {
  std::istringstream in("\xEF\xBB\xBF" + kHeaderText + "0.01,1,2,3,4,5,6\n");
  LogReader r(in, "bom.csv");
  EXPECT_EQ(r.header().sites, (std::vector<std::string>{"RightHand", "Root"}));
  LogRow row;
  ASSERT_TRUE(r.next(row));
  EXPECT_EQ(row.accel(5), 6.0);
}

// A file with CR-only line ends is one long line: the error says so, on one short line.
TEST(LogInput, CarriageReturnOnlyLineEndsGiveAOneLineError) {
  std::string text = kHeaderText + "0.01,1,2,3,4,5,6\n0.02,1,2,3,4,5,6\n";
  for (char& c : text)
    if (c == '\n') c = '\r';
  const auto path = temp_file("cr_only.csv");
  std::ofstream(path, std::ios::binary) << text;
  try {
    LogReader r(path.string());
    FAIL() << "a CR-only file was read";
  } catch (const Failure& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\r'), std::string::npos);
    EXPECT_EQ(what.find('\n'), std::string::npos);
    EXPECT_LT(what.size(), 300u) << what;
    EXPECT_NE(what.find(":1: carriage return"), std::string::npos) << what;
  }
  std::filesystem::remove(path);
}

// A value whose square overflows (or any beyond the documented bound) is refused where it is.
TEST(LogInput, AnAccelerationBeyondTheBoundIsRefusedWithLineAndColumn) {
  std::istringstream in(kHeaderText + "0.01,1,2,3,4,5,6\n0.02,1,2,3,4,1e300,6\n");
  LogReader r(in, "big.csv");
  LogRow row;
  ASSERT_TRUE(r.next(row));
  try {
    r.next(row);
    FAIL() << "1e300 was accepted";
  } catch (const Failure& e) {
    EXPECT_NE(std::string(e.what()).find("big.csv:10:6: acceleration '1e300'"), std::string::npos)
        << e.what();
  }
  std::istringstream ok(kHeaderText + "0.01,1,2,3,4,-1e6,6\n");
  LogReader r2(ok, "edge.csv");
  EXPECT_TRUE(r2.next(row));  // the bound itself is a value
  // and the writer will not write what the reader refuses
  std::ostringstream out;
  LogWriter w(out, "mem", two_sites());
  Eigen::VectorXd a = Eigen::VectorXd::Constant(6, 1.0);
  a(2) = 2e6;
  EXPECT_THROW(w.write(0.01, a), Failure);
}

// The reader reads a file of many buffers, and a pipe, once, in one pass.
TEST(LogInput, ReadsLargeFilesAndPipesInOnePass) {
  const auto path = temp_file("big_rows.csv");
  {
    std::ofstream out(path, std::ios::binary);
    out << kHeaderText;
    for (int n = 0; n < 200000; ++n) out << (n + 1) * 0.01 << "," << n % 7 << ",2.5,-3.25,,,\n";
  }
  const std::string cmd = "cat '" + path.string() + "'";
  for (const bool pipe : {false, true}) {
    FILE* p = pipe ? popen(cmd.c_str(), "r") : nullptr;
    const int saved = pipe ? dup(0) : -1;
    if (pipe) dup2(fileno(p), 0);
    LogReader r(pipe ? std::string("-") : path.string());
    LogRow row;
    std::int64_t n = 0;
    double sum = 0;
    while (r.next(row)) {
      sum += row.accel(0);
      EXPECT_FALSE(row.present(1));
      ++n;
    }
    if (pipe) {
      dup2(saved, 0);
      close(saved);
      pclose(p);
    }
    EXPECT_EQ(n, 200000) << (pipe ? "pipe" : "file");
    EXPECT_FALSE(r.truncated());
    double expect = 0;
    for (int k = 0; k < 200000; ++k) expect += k % 7;
    EXPECT_EQ(sum, expect);
  }
  std::filesystem::remove(path);
}

// write_log replaces a file whole: a failed write leaves the old one as it was.
TEST(LogInput, WriteLogLeavesTheOldFileWhenItFails) {
  const auto path = temp_file("keep.csv");
  std::ofstream(path) << "precious\n";
  AccelerometerLog log;
  log.header = two_sites();
  log.t_s = Eigen::VectorXd::LinSpaced(3, 0.01, 0.03);
  log.accel = Eigen::MatrixXd::Ones(6, 3);
  log.accel(0, 2) = 5e6;  // beyond the bound: the writer stops at row 3
  log.present.setConstant(2, 3, true);
  EXPECT_THROW(takens::sim::write_log(path.string(), log), Failure);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "precious");
  // and no temporary file is left beside it
  for (const auto& e : std::filesystem::directory_iterator(path.parent_path()))
    EXPECT_EQ(e.path().filename().string().find("." + path.filename().string() + ".takens-"),
              std::string::npos)
        << e.path();
  std::filesystem::remove(path);
}

}  // namespace
