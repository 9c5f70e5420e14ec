// SPDX-License-Identifier: Apache-2.0
// The trained prior on real accelerometers, end to end as a user runs it: the Xsens MTw gait
// recordings converted (`takens convert xsens-mtw`), a prior trained on four subjects
// (`takens train`), the fifth replayed with it (`takens replay --prior`, the setting of
// docs/results.md). The prior's row must beat holding and constant velocity on all six numbers
// (mean and median at 0.1 / 0.2 / 0.4 s) and the unsupervised default on the means, with no
// origin worse than 8x holding's: on a person it was trained without. Needs
// ../shared/data/xsens-mtw-gait (skipped without).
#include "cli/cli_run.hpp"
#include "data_path.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using takens::test::CliRun;

CliRun takens(const std::string& args) {
  return takens::test::takens_env("", args);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string f; std::getline(ss, f, sep);) out.push_back(f);
  return out;
}

// replay's CSV (comment lines skipped): method -> column -> value, for site "all".
std::map<std::string, std::map<std::string, double>> all_rows(const std::string& csv) {
  std::map<std::string, std::map<std::string, double>> rows;
  std::vector<std::string> names;
  std::stringstream ss(csv);
  for (std::string line; std::getline(ss, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto f = split(line, ',');
    if (names.empty()) {
      names = f;
      continue;
    }
    if (f.size() != names.size() || f[1] != "all") continue;
    for (std::size_t i = 2; i < f.size(); ++i) rows[f[0]][names[i]] = std::stod(f[i]);
  }
  return rows;
}

TEST(PriorGait, TrainedOnFourSubjectsItBeatsHoldingAndTheDefaultOnTheFifth) {
  TAKENS_REQUIRE_SHARED("xsens-mtw-gait");
  const fs::path gait = takens::test::shared_data() / "xsens-mtw-gait";
  const fs::path dir = fs::path(testing::TempDir()) / "takens_prior_gait";
  fs::remove_all(dir);
  // Trials "S-N" of subjects 1..5, each into its subject's folder (a folder is one person).
  int trials = 0;
  for (const auto& e : fs::directory_iterator(gait)) {
    const std::string name = e.path().filename().string();
    const std::string suffix = "_lb.txt";
    if (name.size() <= suffix.size() || name.substr(name.size() - suffix.size()) != suffix)
      continue;
    const std::string trial = name.substr(0, name.size() - suffix.size());
    const fs::path out = dir / split(trial, '-').at(0) / (trial + ".csv");
    fs::create_directories(out.parent_path());
    const std::string base = (gait / trial).string();
    const CliRun r = takens("convert xsens-mtw '" + base + "_lb.txt' '" + base + "_lf.txt' '" +
                            base + "_rf.txt' -o '" + out.string() + "'");
    ASSERT_EQ(r.status, 0) << trial << ": " << r.err;
    ++trials;
  }
  ASSERT_GE(trials, 5);
  ASSERT_TRUE(fs::exists(dir / "5"));
  const std::string prior = (dir / "1-4.prior").string();
  std::string train = "train";
  for (const char* s : {"1", "2", "3", "4"}) train += " '" + (dir / s).string() + "'";
  const CliRun t = takens(train + " -o '" + prior + "'");
  ASSERT_EQ(t.status, 0) << t.err;
  EXPECT_NE(t.err.find("in 4 groups"), std::string::npos) << t.err;
  std::string replay = "replay";
  for (const auto& e : fs::directory_iterator(dir / "5")) replay += " '" + e.path().string() + "'";
  const CliRun r = takens(replay + " --prior '" + prior +
                          "' --stride 240 --context 200 --delays 160 --horizons 10,20,40"
                          " --format csv");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = all_rows(r.out);
  ASSERT_TRUE(rows.count("prior") && rows.count("zero") && rows.count("cv") &&
              rows.count("adaptive"))
      << r.out;
  const auto& prior_row = rows.at("prior");
  for (const char* h : {"h10", "h20", "h40"}) {
    const std::string mean = std::string("mean_") + h, median = std::string("median_") + h;
    for (const char* base : {"zero", "cv"}) {
      EXPECT_LT(prior_row.at(mean), rows.at(base).at(mean)) << base << " " << mean;
      EXPECT_LT(prior_row.at(median), rows.at(base).at(median)) << base << " " << median;
    }
    EXPECT_LT(prior_row.at(mean), rows.at("adaptive").at(mean)) << mean;
    EXPECT_LE(prior_row.at(std::string("worst_vs_zero_") + h), 8.0) << h;
  }
  std::printf(
      "[ figures  ] gait subject 5, prior of 1-4: mean %.2f / %.2f / %.2f, hold %.2f / "
      "%.2f / %.2f (m/s^2)^2\n",
      prior_row.at("mean_h10"), prior_row.at("mean_h20"), prior_row.at("mean_h40"),
      rows.at("zero").at("mean_h10"), rows.at("zero").at("mean_h20"),
      rows.at("zero").at("mean_h40"));
  fs::remove_all(dir);
}

}  // namespace
