// SPDX-License-Identifier: Apache-2.0
// `takens eval --protocol h36m-mpjpe` end to end: on a small made-up subject (two takes of a
// walking skeleton written as HDF5), and on S5 where ../shared is present.
#include "cli_run.hpp"
#include "data_path.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

namespace {

using takens::test::CliRun;

CliRun takens(const std::string& args) {
  return takens::test::takens_env("", args);
}

// A take of `frames` frames at 50 Hz: 32 joints swinging about their parents on sines of
// their own phase, the body walking forward, 2 mm of marker noise (a noiseless periodic take
// makes the paper's DMDd rank-deficient, and its SVD fallback slow); written as
// `3D_positions`, shape (96, frames).
void write_take(const std::filesystem::path& file, int frames, double phase) {
  std::vector<double> rows(96 * static_cast<std::size_t>(frames));
  std::mt19937 gen(static_cast<std::uint32_t>(frames));
  std::normal_distribution<double> noise_mm(0.0, 2.0);
  const std::array<int, 32> parent = {-1, 0,  1,  2,  3,  4,  0,  6,  7,  8,  9,
                                      0,  11, 12, 13, 14, 12, 16, 17, 18, 19, 20,
                                      19, 22, 12, 24, 25, 26, 27, 28, 27, 30};
  for (int k = 0; k < frames; ++k) {
    const double t = k / 50.0;
    std::array<std::array<double, 3>, 32> p{};
    for (int j = 0; j < 32; ++j) {
      if (parent[j] < 0) {
        p[j] = {1000.0 * t, 50.0 * std::sin(t), 900.0};
        continue;
      }
      const double a = 0.5 * std::sin(2 * 3.14159 * 0.9 * t + phase + j), len = 50.0 + 7.0 * j;
      const auto& q = p[static_cast<std::size_t>(parent[j])];
      p[j] = {q[0] + len * std::sin(a), q[1] + len * std::cos(a) * (j % 2 ? 1 : -1),
              q[2] + (j < 11 ? -1 : 1) * len * std::cos(a)};
    }
    for (int j = 0; j < 32; ++j)
      for (int c = 0; c < 3; ++c)
        rows[static_cast<std::size_t>(3 * j + c) * frames + k] =
            p[j][static_cast<std::size_t>(c)] + noise_mm(gen);
  }
  const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hsize_t dims[2] = {96, static_cast<hsize_t>(frames)};
  const hid_t space = H5Screate_simple(2, dims, nullptr);
  const hid_t ds =
      H5Dcreate2(f, "3D_positions", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data());
  H5Dclose(ds);
  H5Sclose(space);
  H5Fclose(f);
}

std::filesystem::path made_up_subject() {
  const auto dir = std::filesystem::path(testing::TempDir()) / "takens_mpjpe_S9";
  std::filesystem::create_directories(dir);
  write_take(dir / "Walking.h5", 520, 0.0);
  write_take(dir / "Walking 1.h5", 600, 1.3);
  return dir;
}

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(EvalMpjpe, CsvHasTheFieldsColumnsAndARowPerMethodAndAction) {
  const auto dir = made_up_subject();
  const CliRun r =
      takens("eval '" + dir.string() + "' --protocol h36m-mpjpe --method all --format csv");
  ASSERT_EQ(r.status, 0) << r.err;
  // The metadata first, in comment lines (pandas: comment='#'), then the field's columns.
  EXPECT_EQ(r.out.rfind("# takens_version: ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("\n# units: mm\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\n# horizons_frames: 4,8,16,20,28,36,44,50\n"), std::string::npos) << r.out;
  std::vector<std::string> lines;
  for (const auto& l : lines_of(r.out))
    if (l.rfind('#', 0) != 0) lines.push_back(l);
  ASSERT_EQ(lines.size(), 1u + 5 * 2);  // 5 methods x (walking, average)
  EXPECT_EQ(lines[0],
            "method,action,mpjpe_80ms,mpjpe_160ms,mpjpe_320ms,mpjpe_400ms,mpjpe_560ms,"
            "mpjpe_720ms,mpjpe_880ms,mpjpe_1000ms");
  EXPECT_EQ(lines[1].rfind("zero,walking,", 0), 0u) << lines[1];
  EXPECT_EQ(lines[2].rfind("zero,average,", 0), 0u) << lines[2];
  for (std::size_t i = 1; i < lines.size(); ++i)
    EXPECT_EQ(std::count(lines[i].begin(), lines[i].end(), ','), 9) << lines[i];
  // The 14 absent actions are said once each on stderr, not hidden.
  EXPECT_NE(r.err.find("discussion: not in"), std::string::npos) << r.err;
}

TEST(EvalMpjpe, JsonSaysItsUnitsAndEveryFigure) {
  const auto dir = made_up_subject();
  const CliRun r =
      takens("eval '" + dir.string() +
             "' --protocol h36m-mpjpe --method dmdd --rate 25 --published --format json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["units"], "mm");
  EXPECT_EQ(j["command"], "eval");
  EXPECT_EQ(j["rate_hz"], 25);
  EXPECT_EQ(j["settings"]["context_frames"], 50);  // the 25 Hz defaults
  EXPECT_EQ(j["settings"]["delays"], 30);
  EXPECT_EQ(j["settings"]["methods"], nlohmann::json::array({"dmdd"}));
  EXPECT_EQ(j["horizons_frames"], nlohmann::json::array({2, 4, 8, 10, 14, 18, 22, 25}));
  ASSERT_EQ(j["horizons_s"].size(), 8u);
  EXPECT_DOUBLE_EQ(j["horizons_s"][0].get<double>(), 0.08);
  EXPECT_DOUBLE_EQ(j["horizons_s"][7].get<double>(), 1.0);
  EXPECT_EQ(j["inputs"].size(), 2u);  // the two takes of the one action
  ASSERT_EQ(j["rows"].size(), 2u);
  for (const auto& row : j["rows"]) {
    EXPECT_EQ(row["windows"], 256);
    for (const char* k : {"mean_mm", "median_mm", "worse_than_zero"})
      for (const auto& v : row[k]) EXPECT_TRUE(v.is_number()) << k;
  }
  EXPECT_GE(j["published"].size(), 4u);
}

TEST(EvalMpjpe, PlotIsAPngAndOptionsOfTheOtherProtocolAreRefused) {
  const auto dir = made_up_subject();
  const auto png = std::filesystem::path(testing::TempDir()) / "takens_mpjpe.png";
  std::filesystem::remove(png);
  CliRun r =
      takens("eval '" + dir.string() +
             "' --protocol h36m-mpjpe --method zero --published --plot '" + png.string() + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream in(png, std::ios::binary);
  std::string magic(8, '\0');
  in.read(magic.data(), 8);
  EXPECT_EQ(magic, "\x89PNG\r\n\x1a\n");
  for (const char* bad : {"--horizons 5", "--sites M5", "--metric pskl", "--reconstruct",
                          "--context 132", "--rate 30"}) {
    r = takens("eval '" + dir.string() + "' --protocol h36m-mpjpe " + bad);
    EXPECT_EQ(r.status, 2) << bad << ": " << r.err;
    EXPECT_EQ(r.err.rfind("takens: ", 0), 0u) << r.err;
  }
  r = takens("eval '" + dir.string() + "' --rate 25");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("--rate belongs to --protocol h36m-mpjpe"), std::string::npos) << r.err;
  // A plot over one of the takes is refused and the take kept.
  r = takens("eval '" + dir.string() + "' --protocol h36m-mpjpe --method zero --plot '" +
             (dir / "Walking.h5").string() + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("is also an input"), std::string::npos) << r.err;
}

// eval (both protocols) and replay write one JSON shape: the same metadata keys in the same
// order, the run's own fields, then "rows", a list of objects; the CSVs start with the same keys
// as comment lines. A reader of one reads the others.
TEST(EvalMpjpe, EvalAndReplayWriteOneJsonShape) {
  const auto dir = made_up_subject();
  const std::string log = (dir.parent_path() / "takens_mpjpe_walk.csv").string();
  ASSERT_EQ(
      takens("simulate '" + (dir / "Walking.h5").string() + "' --sites M5 -o '" + log + "'").status,
      0);
  const std::vector<std::string> runs = {
      "eval '" + dir.string() + "' --method zero --horizons 5,10",
      "eval '" + dir.string() + "' --protocol h36m-mpjpe --method zero --published",
      "replay '" + log + "' --horizons 5,10"};
  const std::vector<std::string> keys = {
      "takens_version",  "command",    "command_line", "inputs", "rate_hz",
      "horizons_frames", "horizons_s", "units",        "error",  "settings"};
  for (const auto& run : runs) {
    const CliRun r = takens(run + " --format json");
    ASSERT_EQ(r.status, 0) << run << ": " << r.err;
    const auto j = nlohmann::ordered_json::parse(r.out);
    ASSERT_TRUE(j.is_object()) << run;
    std::vector<std::string> got;
    for (const auto& [k, v] : j.items()) got.push_back(k);
    ASSERT_GT(got.size(), keys.size()) << run;
    EXPECT_EQ(std::vector<std::string>(got.begin(), got.begin() + 10), keys) << run;
    EXPECT_EQ(got.back(), "rows") << run;
    ASSERT_TRUE(j["rows"].is_array()) << run;
    ASSERT_FALSE(j["rows"].empty()) << run;
    for (const auto& row : j["rows"]) EXPECT_TRUE(row.is_object()) << run;
    EXPECT_EQ(j["horizons_frames"].size(), j["horizons_s"].size()) << run;
    EXPECT_TRUE(j["settings"].is_object()) << run;
    EXPECT_FALSE(j["inputs"].empty()) << run;
    const CliRun c = takens(run + " --format csv");
    ASSERT_EQ(c.status, 0) << run << ": " << c.err;
    std::size_t at = 0;
    for (std::size_t k = 0; k + 1 < keys.size(); ++k) {  // settings are written one per line
      const auto p = c.out.find("# " + keys[k] + ": ", at);
      ASSERT_NE(p, std::string::npos) << run << ": # " << keys[k] << "\n" << c.out;
      at = p;
    }
  }
  // The paper's eval: mm^2 at the files' 50 Hz.
  const auto j = nlohmann::json::parse(takens("eval '" + dir.string() +
                                              "' --method zero "
                                              "--horizons 5,10 --format json")
                                           .out);
  EXPECT_EQ(j["units"], "mm^2");
  EXPECT_EQ(j["rate_hz"], 50);
  EXPECT_EQ(j["horizons_s"], nlohmann::json::array({0.1, 0.2}));
  EXPECT_EQ(j["settings"]["method"], "zero");
  EXPECT_EQ(j["inputs"].size(), 2u);
  // Its table names the unit.
  const CliRun t = takens("eval '" + dir.string() + "' --method zero --horizons 5,10");
  EXPECT_EQ(t.out.rfind("mean squared error, mm^2, per action: zero", 0), 0u) << t.out;
}

TEST(EvalMpjpeRealData, S5TableNamesTheAbsentActionAndTheUnit) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const CliRun r = takens("eval '" + (takens::test::shared_data() / "h36m/S5").string() +
                          "' --protocol h36m-mpjpe --method zero");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Human3.6M MPJPE (mm), S5: 14 actions x 256 windows (absent: discussion)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("zero      average               23.77    44.31    76.02    88.20"),
            std::string::npos)
      << r.out;
}

}  // namespace
