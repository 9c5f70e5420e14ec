// SPDX-License-Identifier: Apache-2.0
// Xsens MT Manager text exports: counter alignment, gaps as dropped samples, a real gait trial.
#include "takens/sim/xsens_text.hpp"

#include "data_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

using takens::sim::Failure;

std::filesystem::path temp_file(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("takens_test_xsens_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
          "_" + name);
}

// Writes an export with the given counters; Acc_X = counter, Acc_Y = 2 counter, Acc_Z = 9.81.
std::string export_file(const std::string& name, const std::vector<int>& counters,
                        const std::string& rate = "100") {
  const auto path = temp_file(name);
  std::ofstream f(path);
  f << "Acquisition frequency: " << rate << " Hz\n"
    << "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tMag_X\tMag_Y\tMag_Z\n";
  for (int c : counters)
    f << c << ".0\t" << c << "\t" << 2 * c << "\t9.81\t0.001\t0.002\t0.003\t-0.3\t0.07\t-0.8\n";
  return path.string();
}

struct TempFiles {
  std::vector<std::string> paths;
  ~TempFiles() {
    for (const auto& p : paths) std::filesystem::remove(p);
  }
};

TEST(XsensText, ReadsCountersAndAccelerations) {
  TempFiles t;
  t.paths.push_back(export_file("a.txt", {5, 6, 8, 9, 12}));
  const auto x = takens::sim::read_xsens_text(t.paths[0]);
  EXPECT_EQ(x.rate_hz, 100.0);
  EXPECT_EQ(x.counter, (std::vector<std::int64_t>{5, 6, 8, 9, 12}));
  EXPECT_EQ(x.gaps, 2);
  EXPECT_EQ(x.missing, 3);
  ASSERT_EQ(x.acc.cols(), 5);
  EXPECT_EQ(x.acc(0, 2), 8.0);
  EXPECT_EQ(x.acc(1, 2), 16.0);
  EXPECT_EQ(x.acc(2, 4), 9.81);
}

TEST(XsensText, CounterWrapsAt65536) {
  TempFiles t;
  t.paths.push_back(export_file("w.txt", {65533, 65534, 65535, 0, 2}));
  const auto x = takens::sim::read_xsens_text(t.paths[0]);
  EXPECT_EQ(x.counter, (std::vector<std::int64_t>{65533, 65534, 65535, 65536, 65538}));
  EXPECT_EQ(x.missing, 1);
  // Aligned with sensors whose files start after the wrap.
  t.paths.push_back(export_file("w2.txt", {0, 1, 2}));
  t.paths.push_back(export_file("w3.txt", {65535, 0, 1}));
  const auto log = takens::sim::xsens_mtw_to_log(t.paths[0], t.paths[1], t.paths[2]);
  ASSERT_EQ(log.samples(), 6);  // counters 65533 .. 65538
  EXPECT_EQ(log.header.get("first_packet_counter"), "65533");
  const bool expected[3][6] = {{true, true, true, true, false, true},
                               {false, false, false, true, true, true},
                               {false, false, true, true, true, false}};
  for (int s = 0; s < 3; ++s)
    for (int n = 0; n < 6; ++n) EXPECT_EQ(log.present(s, n), expected[s][n]) << s << "," << n;
  EXPECT_EQ(log.accel(3, 3), 0.0);  // left foot's counter 0 sits at 65536
  EXPECT_DOUBLE_EQ(log.t_s(5), 0.05);
}

TEST(XsensText, GapsBecomeEmptyCellsInTheLog) {
  TempFiles t;
  t.paths.push_back(export_file("lb.txt", {0, 1, 2, 3, 4}));
  t.paths.push_back(export_file("lf.txt", {0, 2, 3, 4}));
  t.paths.push_back(export_file("rf.txt", {1, 2, 3, 4, 5}));
  const auto out = temp_file("out.csv").string();
  t.paths.push_back(out);
  const auto stats = takens::sim::convert_xsens_mtw(t.paths[0], t.paths[1], t.paths[2], out);
  EXPECT_EQ(stats.rows, 6);
  EXPECT_EQ(stats.present, (std::vector<std::int64_t>{5, 4, 5}));
  EXPECT_EQ(stats.dropped, (std::vector<std::int64_t>{1, 2, 1}));
  std::ifstream f(out);
  std::string line, text;
  while (std::getline(f, line)) text += line + "\n";
  EXPECT_NE(text.find("# sites: Root,LeftFoot,RightFoot\n"), std::string::npos) << text;
  EXPECT_NE(text.find("# model: xsens-mtw\n"), std::string::npos);
  EXPECT_NE(text.find("# frame: sensor\n"), std::string::npos);
  EXPECT_NE(text.find("\n0.01,1,2,9.81,,,,1,2,9.81\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\n0.05,,,,,,,5,10,9.81\n"), std::string::npos) << text;
  const auto back = takens::sim::read_log(out);
  EXPECT_EQ(back.samples(), 6);
  EXPECT_EQ(back.dropped(), 4);
  EXPECT_TRUE(std::isnan(back.accel(3, 1)));
}

// A real MT Manager export repeats counter 308 with two different samples: the first is kept,
// the repeat dropped and counted (per sensor, in the log's header too), the file not refused.
TEST(XsensText, RepeatedCounterKeepsTheFirstSampleAndIsCounted) {
  TempFiles t;
  const auto lb = temp_file("rep_lb.txt").string();
  t.paths.push_back(lb);
  {
    std::ofstream f(lb);
    f << "Acquisition frequency: 100 Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\n"
      << "307.0\t1\t2\t3\n308.0\t4\t5\t6\n308.0\t7\t8\t9\n309.0\t10\t11\t12\n"
      << "309.0\t0\t0\t0\n309.0\t0\t0\t0\n311.0\t13\t14\t15\n";
  }
  const auto x = takens::sim::read_xsens_text(lb);
  EXPECT_EQ(x.counter, (std::vector<std::int64_t>{307, 308, 309, 311}));
  EXPECT_EQ(x.repeated, 3);
  EXPECT_EQ(x.first_repeat_line, 5);
  EXPECT_EQ(x.gaps, 1);
  EXPECT_EQ(x.missing, 1);
  ASSERT_EQ(x.acc.cols(), 4);
  EXPECT_EQ(x.acc(0, 1), 4.0);  // counter 308: the first sample, not the repeat's 7
  EXPECT_EQ(x.acc(0, 2), 10.0);
  EXPECT_EQ(x.acc(2, 3), 15.0);

  t.paths.push_back(export_file("rep_lf.txt", {307, 308, 309, 310, 311}));
  t.paths.push_back(export_file("rep_rf.txt", {307, 308, 308, 309, 310, 311}));
  const auto out = temp_file("rep.csv").string();
  t.paths.push_back(out);
  const auto stats = takens::sim::convert_xsens_mtw(lb, t.paths[1], t.paths[2], out);
  EXPECT_EQ(stats.rows, 5);
  EXPECT_EQ(stats.repeated, (std::vector<std::int64_t>{3, 0, 1}));
  EXPECT_EQ(stats.dropped, (std::vector<std::int64_t>{1, 0, 0}));
  const auto back = takens::sim::read_log(out);
  EXPECT_EQ(back.header.get("repeated_packets"), "3,0,1");
  EXPECT_EQ(back.samples(), 5);
  EXPECT_EQ(back.accel(0, 1), 4.0);
  EXPECT_EQ(back.accel(6, 1), 308.0);
}

TEST(XsensText, BadFilesAreErrorsWithTheLine) {
  TempFiles t;
  const auto bad = temp_file("bad.txt").string();
  t.paths.push_back(bad);
  auto expect_error = [&](const std::string& body, const std::string& where,
                          const std::string& words) {
    {
      std::ofstream f(bad);
      f << body;
    }
    try {
      takens::sim::read_xsens_text(bad);
      ADD_FAILURE() << "no error: " << words;
    } catch (const Failure& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(bad + ":" + where + ": ", 0), 0u) << what;
      EXPECT_NE(what.find(words), std::string::npos) << what;
    }
  };
  const std::string head = "Acquisition frequency: 100 Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\n";
  expect_error(head + "0.0\t1\t2\t3\n1.0\t1\tx\t3\n", "4", "bad number 'x'");
  expect_error(head + "0.0\t1\t2\t3\n1.0\t1\t2\n", "4", "expected at least 4");
  expect_error(head + "5.0\t1\t2\t3\n4.0\t1\t2\t3\n", "4", "PacketCounter goes back");
  expect_error(head + "5.0\t1\t2\t3\n6.0\t1\t2\t3\n6.0\t1\t2\t3\n5.0\t1\t2\t3\n", "6",
               "PacketCounter goes back from 6 to 5");
  expect_error(head + "5.0\t1\t2\t3\n5.0\t1\ty\t3\n", "4", "bad number 'y'");  // a repeat too
  expect_error(head + "0.5\t1\t2\t3\n", "3", "bad PacketCounter");
  expect_error("PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\n0.0\t1\t2\t3\n", "1",
               "expected 'Acquisition frequency");
  expect_error("Acquisition frequency: 100 Hz\nPacketCounter\tAcc_X\tAcc_Z\n", "2",
               "no column Acc_Y");
  expect_error(head, "2", "no data lines");
  EXPECT_THROW(takens::sim::read_xsens_text("/nonexistent/x.txt"), Failure);
  // Sensors at different rates cannot be aligned by counter.
  t.paths.push_back(export_file("r1.txt", {0, 1}));
  t.paths.push_back(export_file("r2.txt", {0, 1}, "60"));
  EXPECT_THROW(takens::sim::xsens_mtw_to_log(t.paths[1], t.paths[2], t.paths[1]), Failure);
}

TEST(XsensTextReal, GaitTrial) {
  TAKENS_REQUIRE_SHARED("xsens-mtw-gait");
  const auto dir = takens::test::shared_data() / "xsens-mtw-gait";
  const std::string lb = (dir / "1-1_lb.txt").string(), lf = (dir / "1-1_lf.txt").string(),
                    rf = (dir / "1-1_rf.txt").string();
  const auto x = takens::sim::read_xsens_text(lb);
  EXPECT_EQ(x.rate_hz, 100.0);
  EXPECT_EQ(x.counter.size(), 2913u);  // 2915 lines less the two header lines
  EXPECT_EQ(x.counter.front(), 0);
  EXPECT_EQ(x.counter.back(), 3036);
  EXPECT_EQ(x.gaps, 82);
  EXPECT_EQ(x.missing, 3036 + 1 - 2913);
  EXPECT_EQ(x.acc(0, 0), 8.225546);  // the first data line
  EXPECT_EQ(x.acc(2, 0), 5.899778);

  const auto out = temp_file("1-1.csv").string();
  TempFiles t;
  t.paths.push_back(out);
  const auto stats = takens::sim::convert_xsens_mtw(lb, lf, rf, out);
  // Counters 0 .. 3044 (the right foot's last); every sensor has 2913 packets.
  EXPECT_EQ(stats.rows, 3045);
  EXPECT_EQ(stats.present, (std::vector<std::int64_t>{2913, 2913, 2913}));
  EXPECT_EQ(stats.dropped, (std::vector<std::int64_t>{132, 132, 132}));
  EXPECT_EQ(stats.repeated, (std::vector<std::int64_t>{0, 0, 0}));

  // Stream it back: standing still at the start, each sensor reads about 1 g (these MTws read
  // 10.1-10.3 m/s^2 at rest: 3-5 % high).
  takens::sim::LogReader reader(out);
  EXPECT_EQ(reader.header().sites, (std::vector<std::string>{"Root", "LeftFoot", "RightFoot"}));
  EXPECT_EQ(reader.header().rate_hz, 100.0);
  takens::sim::LogRow row;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Vector3i count = Eigen::Vector3i::Zero();
  std::int64_t rows = 0, dropped = 0;
  double last_t = -1;
  while (reader.next(row)) {
    if (rows < 300)
      for (int s = 0; s < 3; ++s)
        if (row.present(s)) {
          sum(s) += row.accel.segment<3>(3 * s).norm();
          ++count(s);
        }
    dropped += static_cast<std::int64_t>((!row.present).count());
    last_t = row.t_s;
    ++rows;
  }
  EXPECT_FALSE(reader.truncated());
  EXPECT_EQ(rows, 3045);
  EXPECT_EQ(dropped, 3 * 132);
  EXPECT_DOUBLE_EQ(last_t, 30.44);
  for (int s = 0; s < 3; ++s) EXPECT_NEAR(sum(s) / count(s), 9.81, 0.6) << s;
  // The first row is the three first packets, exactly.
  takens::sim::LogReader again(out);
  ASSERT_TRUE(again.next(row));
  EXPECT_EQ(row.t_s, 0.0);
  EXPECT_EQ(row.accel(0), 8.225546);
}

TEST(XsensTextReal, AllTrialsConvert) {
  TAKENS_REQUIRE_SHARED("xsens-mtw-gait");
  const auto dir = takens::test::shared_data() / "xsens-mtw-gait";
  for (int trial = 1; trial <= 6; ++trial) {
    const std::string base = (dir / ("1-" + std::to_string(trial))).string();
    const auto log =
        takens::sim::xsens_mtw_to_log(base + "_lb.txt", base + "_lf.txt", base + "_rf.txt");
    SCOPED_TRACE(base);
    EXPECT_GT(log.samples(), 2800);
    // A dropped sample is NaN and marked; a present one is finite.
    for (int s = 0; s < 3; ++s)
      for (int n = 0; n < log.samples(); ++n)
        ASSERT_EQ(log.present(s, n), log.accel.col(n).segment<3>(3 * s).allFinite());
    if (trial == 4 || trial == 5) {
      EXPECT_EQ(log.dropped(), 0);  // these have no gaps
    } else {
      EXPECT_GT(log.dropped(), 0);
    }
  }
}

}  // namespace
