// SPDX-License-Identifier: Apache-2.0
// The files people read: replay's CSV and JSON say what they hold (units, rate, horizons in
// frames and seconds, method and settings, version, inputs), numpy reads the CSV past its
// comment lines, --plot draws what was asked, -q and -v, and the help texts.
#include "cli_run.hpp"
#include "data_path.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace {

using takens::test::CliRun;

CliRun takens(const std::string& args) {
  return takens::test::takens_env("", args);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string project_version() {
  const std::string cmake = read_file((takens::test::source_dir() / "CMakeLists.txt").string());
  std::smatch m;
  if (!std::regex_search(cmake, m, std::regex(R"(project\(takens VERSION ([0-9.]+))"))) return "";
  return m[1].str();
}

// A 100 Hz simulated walk of five sites, in its own folder (tests run in parallel processes).
std::string walk_log(const std::string& name) {
  const std::string dir = testing::TempDir() + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string log = dir + "/walk.csv";
  const std::string bvh = (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string();
  const CliRun s = takens("simulate '" + bvh + "' --sites M5 --rate 100 -o '" + log + "'");
  EXPECT_EQ(s.status, 0) << s.err;
  return log;
}

// The leading "# key: value" lines of a CSV; `body` gets the rest. A comment line after the
// column header fails the test (pandas would skip it, a plain CSV reader would not).
std::map<std::string, std::string> csv_metadata(const std::string& csv, std::string* body) {
  std::map<std::string, std::string> meta;
  std::istringstream in(csv);
  bool header_seen = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# ", 0) == 0) {
      EXPECT_FALSE(header_seen) << "a comment line after the column header: " << line;
      const auto colon = line.find(": ");
      if (colon != std::string::npos) meta[line.substr(2, colon - 2)] = line.substr(colon + 2);
      continue;
    }
    header_seen = true;
    *body += line + "\n";
  }
  return meta;
}

// The keys every results file starts with, in this order (eval, replay, eval h36m-mpjpe).
const std::vector<std::string> kMetadataKeys = {
    "takens_version",  "command",    "command_line", "inputs", "rate_hz",
    "horizons_frames", "horizons_s", "units",        "error",  "settings"};

TEST(CliOutputs, ReplayCsvSaysWhatItHolds) {
  const std::string log = walk_log("out_csv");
  const CliRun r = takens("replay '" + log + "' --horizons 5,10 --method both --format csv");
  ASSERT_EQ(r.status, 0) << r.err;
  std::string body;
  const auto meta = csv_metadata(r.out, &body);
  EXPECT_EQ(r.out.rfind("# takens_version: " + project_version() + "\n", 0), 0u) << r.out;
  EXPECT_EQ(meta.at("command"), "replay");
  EXPECT_NE(meta.at("command_line").find("takens replay "), std::string::npos);
  EXPECT_EQ(meta.at("inputs"), log);
  EXPECT_EQ(meta.at("rate_hz"), "100.0");
  EXPECT_EQ(meta.at("horizons_frames"), "5,10");
  EXPECT_EQ(meta.at("horizons_s"), "0.05,0.1");
  EXPECT_EQ(meta.at("units"), "(m/s^2)^2");
  EXPECT_EQ(meta.at("methods"), "robust,dmdd,zero,cv");
  EXPECT_EQ(meta.at("context_frames"), "100");
  EXPECT_EQ(meta.at("delays"), "80");
  EXPECT_EQ(meta.at("sites"), "RightHand,LeftHand,RightFoot,LeftFoot,Root");
  EXPECT_FALSE(meta.at("error").empty());
  EXPECT_EQ(body.substr(0, body.find('\n')),
            "method,site,origins,mean_h5,mean_h10,median_h5,median_h10,worst_vs_zero_h5,"
            "worst_vs_zero_h10");
  // The predictions file says the same of itself, in m/s^2.
  const std::string pred = log + ".pred.csv";
  ASSERT_EQ(
      takens("replay '" + log + "' --horizons 5 --stride 50 --predictions '" + pred + "'").status,
      0);
  std::string pred_body;
  const auto pred_meta = csv_metadata(read_file(pred), &pred_body);
  EXPECT_EQ(pred_meta.at("units"), "m/s^2");
  EXPECT_EQ(pred_meta.at("rate_hz"), "100.0");
  EXPECT_EQ(pred_body.substr(0, pred_body.find('\n')),
            "log,origin_frame,origin_t_s,method,site,axis,h,forecast,truth");
}

TEST(CliOutputs, ReplayJsonSaysTheSameAsItsCsv) {
  const std::string log = walk_log("out_json");
  const CliRun csv = takens("replay '" + log + "' --horizons 5,20 --stride 3 --format csv");
  const CliRun js = takens("replay '" + log + "' --horizons 5,20 --stride 3 --format json");
  ASSERT_EQ(csv.status, 0) << csv.err;
  ASSERT_EQ(js.status, 0) << js.err;
  const auto j = nlohmann::ordered_json::parse(js.out);
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  ASSERT_GE(keys.size(), kMetadataKeys.size());
  EXPECT_EQ(std::vector<std::string>(keys.begin(), keys.begin() + 10), kMetadataKeys);
  EXPECT_EQ(keys.back(), "rows");
  EXPECT_EQ(j["takens_version"], project_version());
  EXPECT_EQ(j["inputs"], nlohmann::json::array({log}));
  EXPECT_EQ(j["rate_hz"], 100);
  EXPECT_EQ(j["horizons_frames"], nlohmann::json::array({5, 20}));
  EXPECT_EQ(j["horizons_s"], nlohmann::json::array({0.05, 0.2}));
  EXPECT_EQ(j["settings"]["stride_frames"], 3);
  EXPECT_EQ(j["settings"]["methods"], nlohmann::json::array({"adaptive", "zero", "cv"}));
  std::string body;
  const auto meta = csv_metadata(csv.out, &body);
  EXPECT_EQ(meta.at("units"), j["units"]);
  EXPECT_EQ(meta.at("error"), j["error"]);
  EXPECT_EQ(std::stoll(meta.at("origins_scored")), j["origins_scored"].get<long long>());
  ASSERT_TRUE(j["rows"].is_array());
  EXPECT_EQ(j["rows"].size() + 1,
            static_cast<std::size_t>(std::count(body.begin(), body.end(), '\n')));
}

// numpy's reader skips the comment lines and finds one table: the header and rows of equal width.
TEST(CliOutputs, NumpyReadsTheCsvPastItsComments) {
  if (std::system("/usr/bin/python3 -c 'import numpy' 2>/dev/null") != 0)
    GTEST_SKIP() << "/usr/bin/python3 with numpy not found";
  const std::string log = walk_log("out_numpy");
  const std::string csv = log + ".replay.csv";
  ASSERT_EQ(takens("replay '" + log + "' --horizons 5,10 --format csv > '" + csv + "'").status, 0);
  const std::string script =
      "import numpy as np, sys\n"
      "a = np.genfromtxt(sys.argv[1], delimiter=',', comments='#', dtype=str)\n"
      "print(a.shape[0], a.shape[1], a[0][0], a[0][3], a[6][1], float(a[6][3]) > 0)\n";
  const std::string py = log + ".read.py";
  std::ofstream(py) << script;
  FILE* p = popen(("/usr/bin/python3 '" + py + "' '" + csv + "' 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[512] = {};
  const std::size_t n = fread(buf, 1, sizeof buf - 1, p);
  pclose(p);
  // 3 methods x (5 sites + all) rows under the header, 3 + 3 x 2 columns.
  EXPECT_EQ(std::string(buf, n), "19 9 method mean_h5 all True\n");
}

// -q leaves standard error empty on a clean run that otherwise says what it wrote; -v adds the
// settings and each input.
TEST(CliOutputs, QuietSilencesStandardErrorAndVerboseEchoesTheSettings) {
  const std::string log = walk_log("out_quiet");
  const std::string dir = std::filesystem::path(log).parent_path().string();
  const std::string bvh = (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string();
  const std::vector<std::string> cases = {
      "simulate '" + bvh + "' --sites M5 -o '" + dir + "/again.csv'",
      "replay '" + log + "' --horizons 10 --plot '" + dir + "/p.png' > /dev/null",
      "train '" + log + "' --window 0.05 --horizon 0.1 -o '" + dir + "/prior'",
  };
  for (const auto& c : cases) {
    const CliRun normal = takens(c);
    ASSERT_EQ(normal.status, 0) << c << ": " << normal.err;
    EXPECT_NE(normal.err.find("takens: wrote "), std::string::npos) << c << ": " << normal.err;
    for (const char* q : {" -q", " --quiet"}) {
      const CliRun quiet = takens(c + q);
      EXPECT_EQ(quiet.status, 0) << c << q;
      EXPECT_EQ(quiet.err, "") << c << q;
    }
  }
  const CliRun v = takens("replay '" + log + "' --horizons 10 -v --format csv");
  ASSERT_EQ(v.status, 0) << v.err;
  EXPECT_NE(v.err.find("takens: reading " + log + "\n"), std::string::npos) << v.err;
  EXPECT_NE(v.err.find("takens: context_frames: 100\n"), std::string::npos) << v.err;
  EXPECT_NE(v.err.find("takens: horizons_s: 0.1\n"), std::string::npos) << v.err;
  // stdout is the same with or without -v, but for the command line it names
  const std::string plain = takens("replay '" + log + "' --horizons 10 --format csv").out;
  EXPECT_EQ(v.out.substr(v.out.find("# inputs:")), plain.substr(plain.find("# inputs:")));
  EXPECT_EQ(takens("replay '" + log + "' -q -v").status, 2);  // one or the other
  // An error is still said under -q.
  const CliRun e = takens("replay /nonexistent.csv -q");
  EXPECT_EQ(e.status, 1);
  EXPECT_NE(e.err.find("takens: error: /nonexistent.csv"), std::string::npos) << e.err;
}

// Every subcommand's help: -q and -v, no CLI11 "{false}", and every numeric option says its
// range (number_in's "expected <unit>, lo to hi", a list of values, or "lo to hi" in its text).
TEST(CliOutputs, HelpTextsHaveRangesAndNoFalseDefaults) {
  std::vector<std::string> subs = {"eval",   "simulate", "convert", "convert xsens-mtw",
                                   "replay", "train"};
  const CliRun all = takens("--help");
  if (all.out.find("anticipate") != std::string::npos)
    for (const char* s : {"devices", "record", "anticipate", "fake-device"}) subs.push_back(s);
  for (const auto& s : subs) {
    const CliRun r = takens(s + " --help");
    ASSERT_EQ(r.status, 0) << s;
    EXPECT_EQ(r.out.find("{false}"), std::string::npos) << s << ":\n" << r.out;
    EXPECT_EQ(r.out.find("{true}"), std::string::npos) << s << ":\n" << r.out;
    EXPECT_NE(r.out.find("-q,--quiet"), std::string::npos) << s;
    EXPECT_NE(r.out.find("-v,--verbose"), std::string::npos) << s;
    // An option and its text: the option's line and, when CLI11 wraps, the next one.
    std::vector<std::string> lines;
    std::istringstream in(r.out);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    const std::regex numeric(R"(^\s+(-\S+) (INT|UINT|FLOAT)\b)");
    for (std::size_t i = 0; i < lines.size(); ++i) {
      std::smatch m;
      if (!std::regex_search(lines[i], m, numeric)) continue;
      const std::string text = lines[i] + (i + 1 < lines.size() ? lines[i + 1] : "");
      const bool ranged = text.find(":expected ") != std::string::npos ||
                          text.find(":{") != std::string::npos ||
                          std::regex_search(text, std::regex(R"(\b[0-9.]+ to [0-9.]+)"));
      EXPECT_TRUE(ranged) << s << " " << m[1] << ": no range in\n" << text;
    }
  }
  EXPECT_NE(takens("replay --help").out.find("- reads one from standard input"), std::string::npos);
}

}  // namespace

namespace {

// replay --plot draws every method scored, at the horizon and over the window asked for, each
// line's error in one key: the script gnuplot is given, caught by a gnuplot on PATH that keeps
// it and hands it to the real one.
TEST(CliOutputs, PlotDrawsEveryMethodAtTheHorizonAndWindowAsked) {
  if (std::system("command -v gnuplot > /dev/null") != 0) GTEST_SKIP() << "no gnuplot";
  const std::string log = walk_log("out_plot");
  const std::string dir = std::filesystem::path(log).parent_path().string();
  const std::string bin = dir + "/bin";
  std::filesystem::create_directories(bin);
  FILE* which = popen("command -v gnuplot", "r");
  char real[512] = {};
  const std::size_t n = fread(real, 1, sizeof real - 1, which);
  pclose(which);
  const std::string gnuplot(real, n > 0 ? n - 1 : 0);
  {
    std::ofstream g(bin + "/gnuplot");
    g << "#!/bin/sh\ntee '" << dir << "/script.gp' | '" << gnuplot << "'\n";
  }
  std::filesystem::permissions(bin + "/gnuplot", std::filesystem::perms::owner_all);
  const std::string png = dir + "/p.png";
  CliRun r = takens::test::takens_env(
      "PATH='" + bin + "':\"$PATH\"",
      "replay '" + log + "' --method all --horizons 5,20 --plot '" + png +
          "' --plot-site LeftFoot --plot-horizon 5 --plot-from 1.5 --plot-to 2.5 > /dev/null");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read_file(png).substr(1, 3), "PNG");
  const std::string gp = read_file(dir + "/script.gp");
  EXPECT_NE(gp.find("site LeftFoot: forecasts 5 frames (0.05 s) ahead"), std::string::npos) << gp;
  EXPECT_NE(gp.find("set xrange [1.5:2.5]"), std::string::npos) << gp;
  // one key: set once, unset for the other two panels
  std::size_t keys = 0, unset = 0;
  for (auto p = gp.find("set key"); p != std::string::npos; p = gp.find("set key", p + 1)) ++keys;
  for (auto p = gp.find("unset key"); p != std::string::npos; p = gp.find("unset key", p + 1))
    ++unset;
  EXPECT_EQ(keys - unset, 1u) << gp;
  EXPECT_EQ(unset, 2u) << gp;
  // every method's line with its error, in the first panel's key
  for (const char* title : {"adaptive DMDd (", "robust DMDd (", "DMDd (paper) (",
                            "zero-order hold (", "constant velocity ("}) {
    const auto p = gp.find(std::string("title '") + title);
    ASSERT_NE(p, std::string::npos) << title << "\n" << gp;
    const double mse = std::strtod(gp.c_str() + p + 7 + std::strlen(title), nullptr);
    EXPECT_GT(mse, 0.0) << title;
  }
  // 1 s of forecasts at 100 Hz (an end may fall between two in floating point)
  std::smatch m;
  ASSERT_TRUE(std::regex_search(gp, m, std::regex(R"(\(([0-9]+) forecasts\))"))) << gp;
  EXPECT_GE(std::stoi(m[1].str()), 100);
  EXPECT_LE(std::stoi(m[1].str()), 101);

  // Asking for what was not forecast, or plot options without a plot, are usage errors.
  for (const auto& [args, says] : std::vector<std::pair<std::string, std::string>>{
           {"--horizons 5 --plot '" + png + "' --plot-horizon 6", "--plot-horizon 6"},
           {"--plot-horizon 5", "--plot-horizon needs --plot FILE"},
           {"--plot '" + png + "' --plot-from 2 --plot-to 1", "--plot-to must be after"},
           {"--plot '" + png + "' --plot-from -1", "--plot-from: expected seconds"}}) {
    r = takens("replay '" + log + "' " + args);
    EXPECT_EQ(r.status, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << args << ": " << r.err;
  }
  r = takens("replay '" + log + "' --plot '" + png + "' --plot-from 100 --plot-to 200");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("no forecast between --plot-from and --plot-to"), std::string::npos)
      << r.err;
}

}  // namespace
