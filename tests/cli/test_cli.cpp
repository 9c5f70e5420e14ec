// SPDX-License-Identifier: Apache-2.0
// The `takens` program end to end: its output as a user sees it.
#include "cli_run.hpp"
#include "data_path.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using takens::test::CliRun;
using takens::test::takens_env;

CliRun takens(const std::string& args) {
  return takens_env("", args);
}

std::string first_line(const std::string& s) {
  return s.substr(0, s.find('\n'));
}
int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}
// A CSV output without its leading "# key: value" metadata lines, as pandas reads it with
// comment='#'; none of them may come after the column header.
std::string csv_body(const std::string& s) {
  std::istringstream in(s);
  std::string body;
  bool header_seen = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind('#', 0) == 0) {
      EXPECT_FALSE(header_seen) << "a comment line after the column header: " << line;
      continue;
    }
    header_seen = true;
    body += line + "\n";
  }
  return body;
}

std::string sample() {
  return (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string();
}

TEST(Cli, SimulateAndReplayTheBundledWalk) {
  const std::string log = testing::TempDir() + "cli_walk.csv";
  CliRun s = takens("simulate '" + sample() +
                    "' --sites M5 --model ideal --rate 100 --lowpass 10 -o '" + log + "'");
  ASSERT_EQ(s.status, 0) << s.err;
  CliRun r = takens("replay '" + log + "' --config M5F5 --method all --format csv");
  ASSERT_EQ(r.status, 0) << r.err;
  r.out = csv_body(r.out);
  EXPECT_EQ(first_line(r.out),
            "method,site,origins,mean_h5,mean_h10,mean_h20,median_h5,median_h10,median_h20,"
            "worst_vs_zero_h5,worst_vs_zero_h10,worst_vs_zero_h20");
  // 5 methods x (5 sites + all) rows and the header, nothing else on stdout.
  EXPECT_EQ(count_lines(r.out), 1 + 5 * 6);
  // The three DMDds beat zero-order hold on every channel pooled ("all"), at every horizon.
  std::istringstream in(r.out);
  std::string line;
  std::vector<double> adaptive, robust, dmdd, zero;
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) c.push_back(cell);
    if (c.size() > 1 && c[1] == "all") {
      auto& v = c[0] == "adaptive" ? adaptive
                : c[0] == "robust" ? robust
                : c[0] == "dmdd"   ? dmdd
                                   : zero;
      if (c[0] == "adaptive" || c[0] == "robust" || c[0] == "dmdd" || c[0] == "zero")
        v = {std::stod(c[3]), std::stod(c[4]), std::stod(c[5])};
    }
  }
  ASSERT_EQ(dmdd.size(), 3u);
  ASSERT_EQ(robust.size(), 3u);
  ASSERT_EQ(adaptive.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(adaptive[k], zero[k]) << "horizon " << k;
    EXPECT_LT(dmdd[k], zero[k]) << "horizon " << k;
    EXPECT_LT(robust[k], zero[k]) << "horizon " << k;
  }
}

TEST(Cli, ReplayWritesPredictionsAndAPlot) {
  const std::string log = testing::TempDir() + "cli_walk2.csv";
  ASSERT_EQ(takens("simulate '" + sample() + "' --sites RightHand,Root --rate 100 -o '" + log + "'")
                .status,
            0);
  const std::string png = testing::TempDir() + "cli_walk2.png";
  const std::string pred = testing::TempDir() + "cli_walk2_pred.csv";
  std::remove(png.c_str());
  CliRun r = takens("replay '" + log + "' --horizons 10 --stride 20 --predictions '" + pred +
                    "' --plot '" + png + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream p(png, std::ios::binary);
  char magic[4] = {};
  p.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  std::ifstream pc(pred);
  std::stringstream pred_text;
  pred_text << pc.rdbuf();
  EXPECT_EQ(first_line(csv_body(pred_text.str())),
            "log,origin_frame,origin_t_s,method,site,axis,h,forecast,truth");
}

TEST(Cli, BadArgumentsGiveOneLineErrors) {
  CliRun r = takens("eval /nonexistent/folder");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("no such folder"), std::string::npos) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;

  const std::string empty = testing::TempDir() + "cli_empty_dir";
  std::filesystem::create_directories(empty);
  r = takens("eval '" + empty + "'");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("no *.h5"), std::string::npos) << r.err;

  r = takens("simulate '" + sample() + "' --sites M6 -o /dev/null");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("unknown site set"), std::string::npos) << r.err;

  const std::string bad = testing::TempDir() + "cli_bad.bvh";
  std::ofstream(bad) << "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n";
  r = takens("simulate '" + bad + "' -o /dev/null");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("cli_bad.bvh:"), std::string::npos) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
}

TEST(Cli, DelaysThatDoNotFitTheContext) {
  const std::string log = testing::TempDir() + "cli_walk3.csv";
  ASSERT_EQ(takens("simulate '" + sample() + "' --rate 100 -o '" + log + "'").status, 0);
  CliRun r = takens("replay '" + log + "' --context 50 --delays 80");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("80 delays do not fit a context of 50 frames"), std::string::npos) << r.err;
  if (!takens::test::shared_data().empty()) {
    r = takens("eval '" + (takens::test::shared_data() / "h36m/S5").string() +
               "' --context 50 --delays 80");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.err.find("do not fit"), std::string::npos) << r.err;
    r = takens("eval '" + (takens::test::shared_data() / "h36m/S5").string() + "' --method nope");
    EXPECT_NE(r.err.find("--method"), std::string::npos) << r.err;
    EXPECT_EQ(r.status, 2);
  }
}

TEST(CliRealData, EvalCsvIsExactlyTheHeaderAndOneRowPerAction) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  CliRun r = takens("eval '" + (takens::test::shared_data() / "h36m/S5").string() +
                    "' --context 100 --delays 80 --format csv");
  ASSERT_EQ(r.status, 0) << r.err;
  r.out = csv_body(r.out);
  EXPECT_EQ(first_line(r.out), "action,windows,h5,h10,h20");
  EXPECT_EQ(count_lines(r.out), 15);
  EXPECT_NE(r.out.find("\nDirections,46,"), std::string::npos);
  EXPECT_TRUE(r.err.empty()) << "stderr is not a terminal: no progress expected, got " << r.err;
  r = takens("eval '" + (takens::test::shared_data() / "h36m/S5").string() +
             "' --reconstruct --context 100 --delays 0 --format csv");
  EXPECT_EQ(first_line(csv_body(r.out)), "action,windows,mse");
}

}  // namespace

namespace {

// eval's last table line: each method's worst window against holding; holding itself is 1.
TEST(Cli, EvalReportsTheWorstWindowAgainstHolding) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  const std::string s5 = (takens::test::shared_data() / "h36m/S5").string();
  CliRun r = takens("eval '" + s5 + "' --method zero --horizons 5,20");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto p = r.out.find("worst / zero-order hold");
  ASSERT_NE(p, std::string::npos) << r.out;
  std::istringstream in(r.out.substr(p + 23));
  double a = 0, b = 0;
  in >> a >> b;
  EXPECT_EQ(a, 1.0);
  EXPECT_EQ(b, 1.0);
  r = takens("eval '" + s5 + "' --method robust --horizons 20");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto q = r.out.find("worst / zero-order hold");
  ASSERT_NE(q, std::string::npos) << r.out;
  std::istringstream rin(r.out.substr(q + 23));
  rin >> a;
  EXPECT_GT(a, 1.0);  // no extrapolator beats holding on every window
  EXPECT_LT(a, 1e3);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Outputs, write errors, nothing scored, JSON, pipes, limits and conventions.

#include <nlohmann/json.hpp>

#include <regex>

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A small simulated walk log in its own folder (tests run in parallel processes).
std::string walk_log(const std::string& dir_name) {
  const std::string dir = testing::TempDir() + dir_name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string log = dir + "/w.csv";
  EXPECT_EQ(takens("simulate '" + sample() + "' --sites RightHand,Root --rate 100 -o '" + log + "'")
                .status,
            0);
  return log;
}

// (1) An output that is one of the inputs is refused, whatever path names it.
TEST(CliConventions, AnOutputThatIsAnInputIsRefused) {
  const std::string log = walk_log("cli13_same");
  const std::string before = slurp(log);
  const std::string dir = std::filesystem::path(log).parent_path().string();
  std::filesystem::create_symlink(log, dir + "/link.csv");
  for (const std::string& out : {log, dir + "/link.csv", dir + "/../cli13_same/w.csv"}) {
    for (const char* opt : {"--predictions", "--plot"}) {
      CliRun r = takens("replay '" + log + "' --horizons 10 " + opt + " '" + out + "'");
      EXPECT_EQ(r.status, 1) << opt << " " << out;
      EXPECT_NE(r.err.find("is also an input"), std::string::npos) << r.err;
      EXPECT_EQ(slurp(log), before) << opt << " " << out;
    }
  }
  const std::string bvh = dir + "/walk.bvh";
  std::filesystem::copy_file(sample(), bvh);
  CliRun r = takens("simulate '" + bvh + "' -o '" + bvh + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(slurp(bvh), slurp(sample()));
  r = takens("convert xsens-mtw '" + log + "' '" + bvh + "' '" + bvh + "' -o '" + bvh + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("is also an input"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(bvh), slurp(sample()));
}

// (1) --plot leaves nothing but the picture, and paths with spaces and quotes work.
TEST(CliConventions, PlotKeepsScratchFilesOutOfTheUsersFolders) {
  const std::string log = walk_log("cli13_plot");
  const std::string dir = std::filesystem::path(log).parent_path().string() + "/q dir";
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/mylog.csv") << "mine\n";
  const std::string scratch = testing::TempDir() + "cli13_plot/tmp";
  std::filesystem::create_directories(scratch);
  CliRun r;
  r = takens_env("TMPDIR='" + scratch + "'",
                 "replay '" + log + "' --horizons 10 --plot '" + dir + "/it'\\''s \"x\".png'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(slurp(dir + "/it's \"x\".png").substr(1, 3), "PNG");
  r = takens("replay '" + log + "' --horizons 10 --plot '" + dir + "/mylog'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(slurp(dir + "/mylog.csv"), "mine\n");
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"it's \"x\".png", "mylog", "mylog.csv"}));
  // the private scratch directory (under TMPDIR) is removed on exit
  EXPECT_TRUE(std::filesystem::is_empty(scratch));
}

// (2) A failed write is an error, exit 1.
TEST(CliConventions, FailedWritesAreErrors) {
  const std::string log = walk_log("cli13_full");
  CliRun r = takens("replay '" + log + "' > /dev/full");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("takens: error: standard output: write failed"), std::string::npos) << r.err;
  r = takens("replay '" + log + "' --format json > /dev/full");
  EXPECT_EQ(r.status, 1);
  r = takens("replay '" + log + "' --predictions /dev/full");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("/dev/full: write failed"), std::string::npos) << r.err;
  r = takens("replay '" + log + "' --plot /dev/full");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err.find("wrote"), std::string::npos) << r.err;
  r = takens("simulate '" + sample() + "' -o - > /dev/full");
  EXPECT_EQ(r.status, 1);
  r = takens("simulate '" + sample() + "' -o /dev/full");
  EXPECT_EQ(r.status, 1);
}

// (3) Nothing scored is not success.
TEST(CliConventions, NothingScoredIsAnError) {
  const std::string log = walk_log("cli13_empty");
  std::string text = slurp(log);
  const std::string header_only = log + ".header.csv";
  std::ofstream(header_only) << text.substr(0, text.find("\n0") + 1);
  CliRun r = takens("replay '" + header_only + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("no forecast origin scored: 0 frames read"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  // 110 rows: context 100 and horizon 20 need 120
  std::istringstream in(text);
  std::string line, shorter;
  int rows = -1;  // the column header line comes first
  while (rows < 110 && std::getline(in, line)) {
    shorter += line + "\n";
    if (line[0] != '#') ++rows;
  }
  std::ofstream(log + ".short.csv") << shorter;
  r = takens("replay '" + log + ".short.csv'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("no forecast origin scored: 110 frames read"), std::string::npos) << r.err;
}

// (4) JSON through a JSON library: valid, names escaped; CSV names quoted.
TEST(CliConventions, JsonIsValidAndNamesAreEscaped) {
  const std::string dir = testing::TempDir() + "cli13_json";
  std::filesystem::create_directories(dir);
  const std::string log = dir + "/q.csv";
  {
    std::ofstream out(log);
    out << "# format: takens-accel-log 1\n# sites: R\"H\n# rate_hz: 100\n"
           "# units: t_s=s, accel=m/s^2\nt_s,R\"H_ax,R\"H_ay,R\"H_az\n";
    for (int n = 0; n < 200; ++n)
      out << n * 0.01 << "," << std::sin(0.1 * n) << "," << std::cos(0.13 * n) << ","
          << std::sin(0.05 * n + 1) << "\n";
  }
  CliRun r = takens("replay '" + log + "' --context 60 --delays 20 --format json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);  // throws on invalid JSON
  EXPECT_EQ(j["rows"][0]["site"], "R\"H");
  EXPECT_TRUE(j["rows"][0]["mean"][0].is_number());
  r = takens("replay '" + log + "' --context 60 --delays 20 --format csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find(",\"R\"\"H\",121,"), std::string::npos) << r.out;
  if (!takens::test::shared_data().empty() &&
      std::filesystem::exists(takens::test::shared_data() / "h36m/S5/Walking 1.h5")) {
    const std::string h5 = dir + "/h5";
    std::filesystem::create_directories(h5);
    std::filesystem::remove(h5 + "/Wa\"lk,1.h5");
    std::filesystem::create_symlink(takens::test::shared_data() / "h36m/S5/Walking 1.h5",
                                    h5 + "/Wa\"lk,1.h5");
    r = takens("eval '" + h5 + "' --format json");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["rows"][0]["action"], "Wa\"lk,1");
    r = takens("eval '" + h5 + "' --format csv");
    EXPECT_NE(r.out.find("\n\"Wa\"\"lk,1\","), std::string::npos) << r.out;
  }
}

// (5) A log is read once: from a pipe too.
TEST(CliConventions, ReplayReadsAPipe) {
  CliRun r = takens("simulate '" + sample() + "' --sites M5 --rate 100 -o - | '" +
                    std::string(TAKENS_BIN) + "' replay - --format csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count_lines(csv_body(r.out)), 1 + 3 * 6);  // robust, zero, cv x (5 sites + all)
  r = takens("replay - - < /dev/null");
  EXPECT_EQ(r.status, 2);  // a usage error, found before standard input is read
}

// (7) Usage errors exit 2, runtime errors 1, both prefixed "takens:", no binary path.
TEST(CliConventions, UsageErrorsExitTwoAndRuntimeErrorsOne) {
  const std::string log = walk_log("cli13_usage");
  struct Case {
    std::string args;
    std::string says;
  };
  const std::vector<Case> usage = {
      {"frobnicate", "unknown subcommand 'frobnicate'"},
      {"replay '" + log + "' --bogus", "--bogus"},
      {"replay '" + log + "' --context -5", "--context"},
      {"replay '" + log + "' --method nope", "--method"},
      {"replay '" + log + "' --horizons 5,5", "--horizons: 5 is given twice"},
      {"replay '" + log + "' --stride 0", "--stride"},
      {"eval /nowhere --threads -3", "--threads"},
      {"eval /nowhere --delays 0", "--delays 0"},
      {"eval /nowhere --method nope", "--method"},
      {"eval /nowhere --horizons 0", "--horizons"},
      {"simulate '" + sample() + "' --rate 1e9 -o /dev/null", "--rate"},
  };
  for (const auto& c : usage) {
    CliRun r = takens(c.args);
    EXPECT_EQ(r.status, 2) << c.args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("takens: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find(TAKENS_BIN), std::string::npos) << r.err;
  }
  CliRun r = takens("replay /nonexistent.csv");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err.rfind("takens: error: /nonexistent.csv", 0), 0u) << r.err;
  r = takens("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.out.find(TAKENS_BIN), std::string::npos);
}

// (7) The version printed is project(VERSION) of CMakeLists.txt, then the build: the commit (as
// git names it, when the sources are a checkout), the compiler and the build type.
TEST(CliConventions, VersionComesFromTheProject) {
  const std::string cmake = slurp((takens::test::source_dir() / "CMakeLists.txt").string());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(cmake, m, std::regex(R"(project\(takens VERSION ([0-9.]+))")));
  CliRun r = takens("--version");
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(std::regex_match(r.out, std::regex("takens " + m[1].str() +
                                                 "\ncommit: ([0-9a-f]{7,40}(-dirty)?|unknown)"
                                                 "\ncompiler: (GNU|Clang|AppleClang) [0-9.]+"
                                                 "\nbuild type: [A-Za-z]+\n")))
      << r.out;
  // The same text when --version follows other words (CLI11's flag, not the early exit).
  CliRun late = takens("--version eval");
  EXPECT_EQ(late.status, 0);
  EXPECT_EQ(late.out, r.out);
}

// (7) A log with a UTF-8 byte-order mark replays; a CR-only one gives a one-line error.
TEST(CliConventions, ByteOrderMarkAndCarriageReturns) {
  const std::string log = walk_log("cli13_bom");
  const std::string text = slurp(log);
  std::ofstream(log + ".bom.csv", std::ios::binary) << "\xEF\xBB\xBF" << text;
  CliRun r = takens("replay '" + log + ".bom.csv' --horizons 10 --format csv");
  EXPECT_EQ(r.status, 0) << r.err;
  std::string cr = text;
  for (char& c : cr)
    if (c == '\n') c = '\r';
  std::ofstream(log + ".cr.csv", std::ios::binary) << cr;
  r = takens("replay '" + log + ".cr.csv'");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_LT(r.err.size(), 400u) << r.err;
  EXPECT_NE(r.err.find("carriage return"), std::string::npos) << r.err;
}

}  // namespace

namespace {

// HDF5 (and the tens of libraries it pulls in: libcurl, TLS, Kerberos) is loaded when a
// Human3.6M take is read, not at every start of the program.
TEST(CliStartup, HdfFiveIsNotLoadedAtStart) {
  FILE* p = popen((std::string("ldd '") + TAKENS_BIN + "'").c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  for (std::size_t n; (n = fread(buf.data(), 1, buf.size(), p)) > 0;) out.append(buf.data(), n);
  pclose(p);
  EXPECT_EQ(out.find("hdf5"), std::string::npos) << out;
  EXPECT_EQ(out.find("libcurl"), std::string::npos) << out;
  EXPECT_LT(count_lines(out), 16) << out;
  // and it still reads takes when asked to
  if (!takens::test::shared_data().empty() &&
      std::filesystem::exists(takens::test::shared_data() / "h36m/S5/Walking 1.h5")) {
    CliRun r =
        takens("simulate '" + (takens::test::shared_data() / "h36m/S5/Walking 1.h5").string() +
               "' --sites M5 -o /dev/null");
    EXPECT_EQ(r.status, 0) << r.err;
  }
}

}  // namespace

namespace {

// Every ordinary file directly in `dir` whose name starts with '.' (OutputFile's temporaries).
int hidden_files(const std::string& dir) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    n += e.path().filename().string().rfind('.', 0) == 0 ? 1 : 0;
  return n;
}

// Standard input and output are compared with every input and output, as named paths are: a
// log read through `<` is not overwritten, and one appended to through `>>` is not corrupted.
TEST(CliHardening, StandardInputAndOutputAreComparedWithTheFiles) {
  const std::string log = walk_log("cli_std_identity");
  const std::string before = slurp(log);
  const std::string bvh = testing::TempDir() + "cli_std_identity/walk.bvh";
  std::filesystem::copy_file(sample(), bvh, std::filesystem::copy_options::overwrite_existing);
  const std::string bvh_before = slurp(bvh);
  const std::vector<std::string> cases = {
      "replay - --predictions '" + log + "' < '" + log + "'",
      "replay - --plot '" + log + "' < '" + log + "'",
      "replay '" + log + "' --predictions - >> '" + log + "'",
      "replay '" + log + "' >> '" + log + "'",
      "simulate '" + bvh + "' -o - >> '" + bvh + "'",
  };
  for (const auto& c : cases) {
    CliRun r = takens(c);
    EXPECT_EQ(r.status, 1) << c << ": " << r.err;
    EXPECT_NE(r.err.find("is also an input"), std::string::npos) << c << ": " << r.err;
  }
  EXPECT_EQ(slurp(log), before);
  EXPECT_EQ(slurp(bvh), bvh_before);
  // A log through a pipe, or a terminal-like stdin/stdout, is no file to protect.
  CliRun r = takens("replay - --horizons 5 --format csv < '" + log + "' > /dev/null");
  EXPECT_EQ(r.status, 0) << r.err;
  r = takens("replay - --horizons 5 --format csv --predictions /dev/null < '" + log + "'");
  EXPECT_EQ(r.status, 0) << r.err;
}

// gnuplot's pngcairo exits 0 on a full disk with the image cut off: the PNG is checked before
// it replaces the old one (exit 1, old file kept), and a failing gnuplot is an error too.
TEST(CliHardening, APlotCutOffOrFailedKeepsTheOldFile) {
  const std::string log = walk_log("cli_plot_cut");
  const std::string dir = testing::TempDir() + "cli_plot_cut";
  const std::string png = dir + "/old.png";
  { std::ofstream(png) << "the user's old picture"; }
  const std::string bin = dir + "/bin";
  std::filesystem::create_directories(bin);
  // A gnuplot that writes the first bytes of a PNG to the script's output and exits 0.
  {
    std::ofstream g(bin + "/gnuplot");
    g << "#!/bin/sh\n"
         "out=$(sed -n \"s/^set output '\\(.*\\)'$/\\1/p\")\n"
         "printf '\\211PNG\\r\\n\\032\\n\\000\\000\\000\\rIHDR' > \"$out\"\nexit 0\n";
  }
  std::filesystem::permissions(bin + "/gnuplot", std::filesystem::perms::owner_all);
  CliRun r = takens_env("PATH='" + bin + "':\"$PATH\"",
                        "replay '" + log + "' --horizons 5 --stride 20 --plot '" + png + "'");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("--plot: gnuplot's image is cut off"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(png), "the user's old picture");
  { std::ofstream(bin + "/gnuplot") << "#!/bin/sh\ncat > /dev/null\nexit 3\n"; }
  r = takens_env("PATH='" + bin + "':\"$PATH\"",
                 "replay '" + log + "' --horizons 5 --stride 20 --plot '" + png + "'");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("gnuplot failed"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(png), "the user's old picture");
  EXPECT_EQ(hidden_files(dir), 0);
}

// SIGINT or SIGTERM in the middle of a replay removes its temporary files (the predictions'
// beside the target, gnuplot's folder) and exits 130 or 143.
TEST(CliHardening, AnInterruptedReplayLeavesNoTemporaryFiles) {
  const std::string log = walk_log("cli_replay_signal");
  const std::string dir = testing::TempDir() + "cli_replay_signal";
  const std::string scratch = dir + "/tmp";
  std::filesystem::create_directories(scratch);
  for (const auto& [sig, status] : {std::pair{"INT", 130}, std::pair{"TERM", 143}}) {
    // --realtime paces the log at its 100 Hz: the signal comes in the middle.
    const std::string cmd = "TMPDIR='" + scratch + "' '" + std::string(TAKENS_BIN) + "' replay '" +
                            log + "' --realtime --predictions '" + dir + "/p.csv' --plot '" + dir +
                            "/p.png' 2>/dev/null & pid=\\$!; sleep 1.5; kill -" + sig +
                            " \\$pid; wait \\$pid";
    const int st = std::system(("bash -c \"" + cmd + "\"").c_str());
    EXPECT_TRUE(WIFEXITED(st));
    EXPECT_EQ(WEXITSTATUS(st), status) << sig;
    EXPECT_EQ(hidden_files(dir), 0) << sig;
    EXPECT_TRUE(std::filesystem::is_empty(scratch)) << sig;
    EXPECT_FALSE(std::filesystem::exists(dir + "/p.csv")) << sig;
  }
}

// Readers of whole files are bounded: a device that never ends, or binary data, is an error
// at once, naming the file (and the line), not memory without bound.
TEST(CliHardening, EndlessOrBinaryInputsAreRefusedAtOnce) {
  const std::string dir = testing::TempDir() + "cli_endless";
  std::filesystem::create_directories(dir);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"simulate /dev/zero -o '" + dir + "/z.csv'", "/dev/zero:1: a NUL byte"},
      {"simulate /dev/urandom -o '" + dir + "/u.csv'", "/dev/urandom:"},
      {"convert xsens-mtw /dev/zero /dev/zero /dev/zero -o '" + dir + "/x.csv'",
       "/dev/zero:1: a NUL byte"},
  };
  for (const auto& [args, says] : cases) {
    const auto t0 = std::chrono::steady_clock::now();
    CliRun r = takens(args);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.status, 1) << args;
    EXPECT_NE(r.err.find(says), std::string::npos) << args << ": " << r.err;
    EXPECT_LT(s, 5.0) << args;
  }
  // A line of a megabyte with no NUL in it (a text file of one endless line).
  const std::string wide = dir + "/wide.bvh";
  { std::ofstream(wide) << std::string((1 << 20) + 10, 'x'); }
  CliRun r = takens("simulate '" + wide + "' -o '" + dir + "/w.csv'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("wide.bvh:1: line longer than 1048576 bytes"), std::string::npos) << r.err;
}

// Every numeric option is range-checked while parsing, NaN included, before any file or device
// is opened: exit 2 with a message naming the option and its range in plain numbers.
TEST(CliHardening, OutOfRangeOptionsAreUsageErrorsNamingTheOption) {
  const std::string log = walk_log("cli_ranges");
  struct Case {
    std::string args, says;
  };
  const std::vector<Case> cases = {
      {"replay '" + log + "' --stride 0", "--stride: expected frames, 1 to 1000000000"},
      {"replay '" + log + "' --delays 100000", "--delays: expected delays, 0 to 1000"},
      {"replay '" + log + "' --context 1000 --delays 10",
       "a context of 1000 frames with 10 delays gives 990 delay vectors (context - delays); the "
       "streaming methods take at most 160"},
      {"replay - -", "standard input ('-') can be read once only"},
      {"replay '" + log + "' --predictions ''", "--predictions: an empty file name"},
      {"replay '" + log + "' --plot ''", "--plot: an empty file name"},
      {"replay '" + log + "' --config M9F9", "--config: unknown site set 'M9'"},
      {"eval /nowhere --delays 2000000", "--delays: expected delays, 0 to 1000000"},
      {"eval /nowhere --delays 100000", "100000 delays do not fit a context of 100 frames"},
      {"eval /nowhere --context 50 --delays 80", "80 delays do not fit a context of 50 frames"},
  };
  for (const auto& c : cases) {
    CliRun r = takens(c.args);
    EXPECT_EQ(r.status, 2) << c.args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("takens: " + c.says, 0), 0u) << c.args << ": " << r.err;
    EXPECT_LT(r.err.size(), 300u) << "no 300-digit range: " << r.err;
  }
}

// Replay pools the origins of logs of one rate only, and scores no forecast across a time jump.
TEST(CliHardening, ReplayRefusesMixedRatesAndTakesAJumpForAGap) {
  const std::string dir = testing::TempDir() + "cli_rates";
  std::filesystem::create_directories(dir);
  const std::string a = dir + "/a100.csv", b = dir + "/b50.csv";
  ASSERT_EQ(
      takens("simulate '" + sample() + "' --sites RightHand,Root --rate 100 -o '" + a + "'").status,
      0);
  ASSERT_EQ(
      takens("simulate '" + sample() + "' --sites RightHand,Root --rate 50 -o '" + b + "'").status,
      0);
  CliRun r = takens("replay '" + a + "' '" + b + "'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("b50.csv: 50"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("replay pools logs of one rate"), std::string::npos) << r.err;
  // The same log with a jump of 100,000 s in the middle: one gap, and fewer origins scored.
  const std::string jumped = dir + "/jump.csv";
  {
    std::ifstream in(a);
    std::ofstream out(jumped);
    int data_row = 0;
    for (std::string line; std::getline(in, line);) {
      if (!line.empty() && line[0] != '#' && line.rfind("t_s", 0) != 0 && ++data_row > 150) {
        const auto comma = line.find(',');
        line = std::to_string(std::stod(line.substr(0, comma)) + 100000.0) + line.substr(comma);
      }
      out << line << "\n";
    }
  }
  CliRun plain = takens("replay '" + a + "' --format json --horizons 5");
  CliRun jump = takens("replay '" + jumped + "' --format json --horizons 5");
  ASSERT_EQ(plain.status, 0) << plain.err;
  ASSERT_EQ(jump.status, 0) << jump.err;
  auto number = [](const std::string& json, const std::string& key) {
    const auto p = json.find("\"" + key + "\": ");
    return p == std::string::npos ? -1LL : std::stoll(json.substr(p + key.size() + 4));
  };
  EXPECT_EQ(number(plain.out, "gaps"), 0);
  EXPECT_EQ(number(jump.out, "gaps"), 1);
  // The origins whose context or future spans the jump: context + 5 - 1 of them fewer.
  EXPECT_EQ(number(plain.out, "origins_scored") - number(jump.out, "origins_scored"), 100 + 5 - 1)
      << plain.out << jump.out;
}

// Convert names the input's line for a value no accelerometer reads (the writer would name the
// output file).
TEST(CliHardening, ConvertNamesTheInputLineOfABadValue) {
  const std::string dir = testing::TempDir() + "cli_convert_line";
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& acc_x) {
    std::ofstream f(dir + "/" + name);
    f << "Acquisition frequency: 100 Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\n"
      << "1\t0\t0\t9.8\n2\t" << acc_x << "\t0\t9.8\n";
  };
  write("lb.txt", "1e300");
  write("lf.txt", "0");
  write("rf.txt", "0");
  CliRun r = takens("convert xsens-mtw '" + dir + "/lb.txt' '" + dir + "/lf.txt' '" + dir +
                    "/rf.txt' -o '" + dir + "/out.csv'");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("lb.txt:4: acceleration '1e300' in column 2 is beyond"), std::string::npos)
      << r.err;
}

}  // namespace
