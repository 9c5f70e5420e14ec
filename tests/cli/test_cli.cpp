// The `takens` program end to end: its output as a user sees it.
#include "data_path.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace {

struct CliRun {
  int status = -1;
  std::string out;  // stdout (stderr goes to stderr_file)
  std::string err;
};

// Runs `takens ARGS` with the shell, capturing stdout and stderr.
CliRun takens(const std::string& args) {
  // One file per call and per test: CTest runs the tests of this binary in parallel processes.
  static int calls = 0;
  const auto* info = testing::UnitTest::GetInstance()->current_test_info();
  const std::string err_file =
      testing::TempDir() + "takens_cli_" + info->name() + "_" + std::to_string(++calls) + ".stderr";
  const std::string cmd = std::string("'") + TAKENS_BIN + "' " + args + " 2>'" + err_file + "'";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream e(err_file);
  std::stringstream ss;
  ss << e.rdbuf();
  r.err = ss.str();
  return r;
}

std::string first_line(const std::string& s) {
  return s.substr(0, s.find('\n'));
}
int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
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
                : c[0] == "robust"   ? robust
                : c[0] == "dmdd"     ? dmdd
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
  std::string header;
  std::getline(pc, header);
  EXPECT_EQ(header, "log,origin_frame,origin_t_s,method,site,axis,h,forecast,truth");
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
    EXPECT_NE(r.err.find("unknown method"), std::string::npos) << r.err;
  }
}

TEST(CliRealData, EvalCsvIsExactlyTheHeaderAndOneRowPerAction) {
  TAKENS_REQUIRE_SHARED("h36m/S5");
  CliRun r = takens("eval '" + (takens::test::shared_data() / "h36m/S5").string() +
                    "' --context 100 --delays 80 --format csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(first_line(r.out), "action,windows,h5,h10,h20");
  EXPECT_EQ(count_lines(r.out), 15);
  EXPECT_NE(r.out.find("\nDirections,46,"), std::string::npos);
  EXPECT_TRUE(r.err.empty()) << "stderr is not a terminal: no progress expected, got " << r.err;
  r = takens("eval '" + (takens::test::shared_data() / "h36m/S5").string() +
             "' --reconstruct --context 100 --delays 0 --format csv");
  EXPECT_EQ(first_line(r.out), "action,windows,mse");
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
