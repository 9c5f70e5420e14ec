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

CliRun takens(const std::string& args) { return takens::test::takens_env("", args); }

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
  const auto lines = lines_of(r.out);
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
  EXPECT_EQ(j["unit"], "mm");
  EXPECT_EQ(j["rate_hz"], 25);
  EXPECT_EQ(j["context_frames"], 50);  // the 25 Hz defaults
  EXPECT_EQ(j["delays"], 30);
  EXPECT_EQ(j["horizons_ms"].size(), 8u);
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
