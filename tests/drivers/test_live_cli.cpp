// SPDX-License-Identifier: Apache-2.0
// The live subcommands end to end, without hardware: `takens fake-device` streams a simulated M5
// log of the bundled walk through pseudo-terminals as WitMotion, Xsens (Xbus) or suit-hub bytes;
// `takens record` of it gives the same samples back to the protocol's quantisation, `takens
// anticipate` prints forecasts from it, and killing and restarting the fake device mid-run
// loses nothing that was received. Every child process has a deadline and is killed after it.
#include "data_path.hpp"
#include "temp_files.hpp"

#include "takens/sim/log.hpp"
#include "takens/sim/motion.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

// A running `takens` child: stdout through a pipe (or a file), stderr into a file.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::string& err_file,
        const std::string& out_file = "", const std::vector<std::string>& env = {}) {
    int fds[2] = {-1, -1};
    if (out_file.empty() && pipe(fds) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      if (out_file.empty()) {
        dup2(fds[1], 1);
        close(fds[0]);
        close(fds[1]);
      } else {
        const int o = open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(o, 1);
        close(o);
      }
      const int e = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(e, 2);
      close(e);
      for (const auto& kv : env) putenv(const_cast<char*>(kv.c_str()));
      std::vector<char*> argv;
      std::string bin = TAKENS_BIN;
      argv.push_back(bin.data());
      std::vector<std::string> copy = args;
      for (auto& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(TAKENS_BIN, argv.data());
      _exit(127);
    }
    if (out_file.empty()) {
      close(fds[1]);
      out_ = fds[0];
    }
  }
  ~Child() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  // The next `n` lines of stdout, waiting at most `timeout` in all.
  std::vector<std::string> lines(std::size_t n, std::chrono::milliseconds timeout) {
    std::vector<std::string> out;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (out.size() < n) {
      const auto nl = buf_.find('\n');
      if (nl != std::string::npos) {
        out.push_back(buf_.substr(0, nl));
        buf_.erase(0, nl + 1);
        continue;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0 || out_ < 0) break;
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
      char b[4096];
      const ssize_t r = read(out_, b, sizeof b);
      if (r <= 0) break;
      buf_.append(b, static_cast<std::size_t>(r));
    }
    return out;
  }
  void signal(int sig) {
    if (pid_ > 0 && !exited_) kill(pid_, sig);
  }
  // Exit status, or -1 when it had to be killed at the deadline (or died of a signal).
  int wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int st = 0;
    while (!exited_) {
      const pid_t r = waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
        break;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
        exited_ = true;
        status_ = -1;
        break;
      }
      std::this_thread::sleep_for(10ms);
    }
    return status_;
  }
  bool started() const { return pid_ > 0; }

  // Reads what stdout has for at most `ms` into everything(): a child writing into a pipe nobody
  // drains would block.
  void pump(std::chrono::milliseconds ms) {
    if (out_ < 0) return;
    pollfd p{out_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(ms.count())) <= 0) return;
    char b[8192];
    const ssize_t r = read(out_, b, sizeof b);
    if (r <= 0) {
      close(out_);
      out_ = -1;
      return;
    }
    all_.append(b, static_cast<std::size_t>(r));
  }
  // Everything pump() read from stdout.
  const std::string& everything() const { return all_; }
  // Pumps stdout until `done()` is true (true) or `timeout` passes (false).
  template <typename Done>
  bool until(const Done& done, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!done()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      if (out_ >= 0)
        pump(20ms);
      else
        std::this_thread::sleep_for(20ms);
    }
    return true;
  }
  // Pumps stdout to its end (the child closed it), at most `timeout`.
  void drain(std::chrono::milliseconds timeout) {
    until([&] { return out_ < 0; }, timeout);
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  bool exited_ = false;
  int status_ = -1;
  std::string buf_, all_;
};

// The rows of a log's text (CSV) with at least one sample (not the header, not empty rows).
std::size_t rows_with_samples(const std::string& text) {
  std::size_t n = 0;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    const auto comma = line.find(',');
    n += comma != std::string::npos && line.find_first_not_of(',', comma) != std::string::npos;
  }
  return n;
}

// How often `what` occurs in `text`.
std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string tmp_prefix() {
  return takens::test::temp_prefix("live");
}
std::string tmp(const std::string& name) {
  return testing::TempDir() + tmp_prefix() + name;
}
[[maybe_unused]] testing::Environment* const kRemoveTemporaries =
    testing::AddGlobalTestEnvironment(new takens::test::RemoveTemporariesOnSuccess(tmp_prefix()));

int run(const std::vector<std::string>& args, std::string* out = nullptr,
        std::chrono::milliseconds timeout = 20s, const std::vector<std::string>& env = {}) {
  const std::string o = tmp("run.out"), e = tmp("run.err");
  Child c(args, e, o, env);
  const int st = c.wait(timeout);
  if (out) *out = slurp(o);
  if (st != 0) ADD_FAILURE() << "takens exited " << st << ": " << slurp(e);
  return st;
}

// A live command (`anticipate`, `record -o -`) run until its stdout holds `lines` lines, then
// ended as Ctrl-C ends it: the count, not a duration, decides how much it gives, so a loaded
// machine makes it take longer, not give less. Its exit status (-1: killed at a deadline) and
// stdout.
struct LiveRun {
  int status = -1;
  bool reached = false;  // the lines came within the timeout
  std::string out;
};
LiveRun run_until_lines(const std::vector<std::string>& args, const std::string& err_file,
                        std::size_t lines, std::chrono::milliseconds timeout = 60s) {
  LiveRun r;
  Child c(args, err_file);
  r.reached = c.until(
      [&] {
        const auto& all = c.everything();
        return static_cast<std::size_t>(std::count(all.begin(), all.end(), '\n')) >= lines;
      },
      timeout);
  c.signal(SIGINT);
  c.drain(20s);
  r.status = c.wait(20s);
  r.out = c.everything();
  return r;
}

// The simulated M5 log of the bundled walk (100 Hz, 10 Hz low-pass), made once per process.
const std::string& m5_log() {
  static const std::string path = [] {
    const std::string p = tmp("m5.csv");
    const std::string bvh =
        (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string();
    run({"simulate", bvh, "--sites", "M5", "--rate", "100", "--lowpass", "10", "-o", p});
    return p;
  }();
  return path;
}

// The paper's M17 site set (the 17 Human3.6M joints) on the bundled walk: the CMU skeleton's
// joints at the same places simulated (100 Hz, 10 Hz low-pass), the columns then given the M17
// names, so that `anticipate --config M17F17` finds its sites. Made once per process.
const std::vector<std::string>& m17_sites() {
  return takens::sim::site_names(takens::sim::SiteSet::kM17);
}
const std::string& m17_log() {
  static const std::string path = [] {
    const std::string cmu = tmp("m17_cmu.csv"), p = tmp("m17.csv");
    const std::string bvh =
        (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string();
    run({"simulate", bvh, "--sites",
         "Root,RightUpLeg,RightLeg,RightFoot,LeftUpLeg,LeftLeg,LeftFoot,Spine,Spine1,Neck,Head,"
         "LeftArm,LeftForeArm,LeftHand,RightArm,RightForeArm,RightHand",
         "--rate", "100", "--lowpass", "10", "-o", cmu});
    auto log = takens::sim::read_log(cmu);
    if (log.header.sites.size() == m17_sites().size()) log.header.sites = m17_sites();
    takens::sim::write_log(p, log);
    return p;
  }();
  return path;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, sep);) out.push_back(item);
  return out;
}

// Recorded rows matched to the source log: for each row with samples, the source row nearest
// (max abs difference over the present cells) and that difference.
struct Match {
  int row = 0;  // in the recording
  int source = -1;
  double error = 0;
  bool partial = false;
};
std::vector<Match> match(const takens::sim::AccelerometerLog& src,
                         const takens::sim::AccelerometerLog& rec) {
  std::vector<Match> out;
  for (int i = 0; i < rec.samples(); ++i) {
    if (!rec.present.col(i).any()) continue;
    Match m;
    m.row = i;
    m.partial = !rec.present.col(i).all();
    m.error = 1e300;
    for (int k = 0; k < src.samples(); ++k) {
      double e = 0;
      for (int s = 0; s < rec.sites(); ++s)
        if (rec.present(s, i) && src.present(s, k))
          for (int ax = 0; ax < 3; ++ax)
            e = std::max(e, std::abs(rec.accel(3 * s + ax, i) - src.accel(3 * s + ax, k)));
      if (e < m.error) {
        m.error = e;
        m.source = k;
      }
    }
    out.push_back(m);
  }
  return out;
}

// The log of sites `s` .. `s + count - 1` alone.
takens::sim::AccelerometerLog some_sites(const takens::sim::AccelerometerLog& log, int s,
                                         int count) {
  takens::sim::AccelerometerLog one = log;
  one.header.sites.assign(log.header.sites.begin() + s, log.header.sites.begin() + s + count);
  one.accel = log.accel.middleRows(3 * s, 3 * count);
  one.present = log.present.middleRows(s, count);
  return one;
}
takens::sim::AccelerometerLog one_site(const takens::sim::AccelerometerLog& log, int s) {
  return some_sites(log, s, 1);
}

// A recording of a looping source through `outages` outages that the test caused (a device
// killed and restarted: the restarted device starts the log over, at a row no test can
// foresee). The recording is cut at its `outages` longest runs of rows without a sample into
// connections; within each, from one row with a sample to the next, the source (modulo the
// log) advances as the rows do. A re-based clock that sits late puts a sample a frame after its
// place (the source falls behind the rows: never allowed). A clock offset whose estimate drops
// after frames are out (the first samples of a connection came with more lag than later ones,
// as when a loaded machine stalls the recorder at the start) maps the later samples onto frames
// already out: those are counted late or unused and the source runs ahead of the rows by as
// many frames, which the summary's counts must cover. A restarted device's samples fall at any
// phase of the frames; the assembler's hysteresis holds them on their frames against jitter of
// up to a quarter period, but an offset that moves further under load (past 5/8 of a period
// from the frame times) puts one on the next frame (an empty row, then the rows follow again):
// the kill tests allow and count that one frame (one_frame_behind), more is never allowed.
// (That a re-based clock does not creep a frame late on its own, and that a restart half a
// period from the frames flips nothing, are DeviceClock tests in test_live_path.cpp, with
// synthetic arrival times.)
struct Connections {
  std::vector<std::pair<std::size_t, std::size_t>> at;  // [first, last] indices into ms
  std::vector<int> empty_between;                       // rows without a sample at each outage
  int behind = 0;            // a sample more than a frame after its place
  int one_frame_behind = 0;  // a sample one frame after its place, an empty row before it
  long long ahead_rows = 0;  // source rows skipped within connections
};
Connections connections(const std::vector<Match>& ms, int source_rows, std::size_t outages) {
  Connections c;
  if (ms.empty()) return c;
  // The outages are where the source does not follow the rows (the restarted device started the
  // log over), the furthest first, then the longest runs of rows without a sample: a stall of a
  // loaded machine within a connection can leave a longer run of empty rows (samples counted
  // late) than an outage whose re-based samples fill most of it, but the source follows it.
  auto jump = [&](std::size_t i) {
    const int dr = ms[i].row - ms[i - 1].row;
    const int ds = ((ms[i].source - ms[i - 1].source) % source_rows + source_rows) % source_rows;
    const int d = ((ds - dr) % source_rows + source_rows) % source_rows;
    return std::min(d, source_rows - d);
  };
  std::vector<std::size_t> gaps;  // i: between ms[i - 1] and ms[i]
  for (std::size_t i = 1; i < ms.size(); ++i) gaps.push_back(i);
  std::stable_sort(gaps.begin(), gaps.end(), [&](std::size_t x, std::size_t y) {
    if (jump(x) != jump(y)) return jump(x) > jump(y);
    return ms[x].row - ms[x - 1].row > ms[y].row - ms[y - 1].row;
  });
  gaps.resize(std::min(gaps.size(), outages));
  std::sort(gaps.begin(), gaps.end());
  c.at.push_back({0, 0});
  for (std::size_t i = 1; i < ms.size(); ++i) {
    if (std::find(gaps.begin(), gaps.end(), i) != gaps.end()) {
      c.empty_between.push_back(ms[i].row - ms[i - 1].row - 1);
      c.at.push_back({i, i});
      continue;
    }
    c.at.back().second = i;
    const int dr = ms[i].row - ms[i - 1].row;
    const int ds = ((ms[i].source - ms[i - 1].source) % source_rows + source_rows) % source_rows;
    if (ds + 1 == dr) {
      ++c.one_frame_behind;
    } else if (ds < dr || ds > dr + source_rows / 2) {
      if (++c.behind <= 5)
        ADD_FAILURE() << "log row " << ms[i].row << " holds source row " << ms[i].source
                      << ", log row " << ms[i - 1].row << " held " << ms[i - 1].source;
    } else {
      c.ahead_rows += ds - dr;
    }
  }
  return c;
}

// A recording of a looping source (the fake device's --loop, the recording started and stopped
// anywhere in the log), checked per device (`sites_per_device` consecutive sites share one
// device and its clock: 1 for a sensor per port, all of them for a hub): from one row with the
// device's sample to the next the source (modulo the log) advances as the rows do, or further
// (connections(), no outage): a device never falls behind, not even by the one frame a restart
// may cost, and what it skips ahead (its clock offset's estimate dropped after frames were out,
// as when a loaded machine stalled the recorder at the start) is samples the summary counts late
// or unused, as every sample counted unused is a source row skipped. Every source row is
// recorded but for samples counted, every value is the source's to `tol`, and every sample
// received is written or counted with its reason; a sample counted late leaves its cell
// missing, never misplaced.
struct RoundTrip {
  std::size_t rows = 0;
  double worst = 0;  // max |recorded - source| over the present cells, m/s^2
};
long long summary_count(const std::string& err, const std::string& label);
RoundTrip expect_every_sample_modulo_the_log(const takens::sim::AccelerometerLog& src,
                                             const takens::sim::AccelerometerLog& got,
                                             const std::string& err, double tol,
                                             int sites_per_device) {
  RoundTrip rt;
  const int n = src.samples();
  const long long lost = summary_count(err, "samples lost by the devices");  // rows of a device
  const long long late = summary_count(err, "late"), unused = summary_count(err, "unused");
  for (int i = 0; i < got.samples(); ++i) rt.rows += got.present.col(i).any() ? 1 : 0;
  if (rt.rows == 0) {
    ADD_FAILURE() << "no row with a sample: " << err;
    return rt;
  }
  // Per device: never behind its place, what it skipped ahead, the source rows it never gave.
  long long ahead = 0, unrecorded = 0;
  for (int d = 0; d + sites_per_device <= got.sites(); d += sites_per_device) {
    const std::string device = got.header.sites[static_cast<std::size_t>(d)];
    const auto ms =
        match(some_sites(src, d, sites_per_device), some_sites(got, d, sites_per_device));
    const Connections c = connections(ms, n, 0);
    EXPECT_EQ(c.behind, 0) << device << ": " << err;
    EXPECT_EQ(c.one_frame_behind, 0) << device << ": a sample one frame after its place: " << err;
    ahead += c.ahead_rows * sites_per_device;
    std::vector<bool> recorded(static_cast<std::size_t>(n), false);
    for (const auto& m : ms) {
      recorded[static_cast<std::size_t>(m.source)] = true;
      rt.worst = std::max(rt.worst, m.error);
    }
    unrecorded += std::count(recorded.begin(), recorded.end(), false) * sites_per_device;
  }
  EXPECT_LE(ahead, late + unused) << err;
  EXPECT_LE(unused, ahead) << "samples counted unused that the log did not skip: " << err;
  // (A source row is missing only where its samples were skipped, counted late or lost.)
  EXPECT_LE(unrecorded, late + unused + lost * got.sites()) << err;
  EXPECT_LE(rt.worst, tol);
  // Per device (each a site): its sample in every row from the first row that has every
  // device's to the last (the devices are opened, and Xbus ones configured, one after the
  // other, so the first rows may lack the last ones), except for samples counted late or lost
  // by the device (a fake device stalled by a loaded machine catches up faster than the
  // pseudo-terminal takes, and counts what it could not send in its sequence numbers).
  const long long late_or_lost = late + lost * got.sites();
  int first_full = -1, last_full = -1;
  for (int i = 0; i < got.samples(); ++i)
    if (got.present.col(i).all()) {
      if (first_full < 0) first_full = i;
      last_full = i;
    }
  if (first_full < 0) {
    ADD_FAILURE() << "no row has every device's sample: " << err;
    return rt;
  }
  long long missing = 0;
  for (int s = 0; s < got.sites(); ++s) {
    int absent = 0;
    for (int i = first_full; i <= last_full; ++i) absent += got.present(s, i) ? 0 : 1;
    missing += absent;
    EXPECT_LE(absent, late_or_lost) << got.header.sites[static_cast<std::size_t>(s)] << ": " << err;
  }
  EXPECT_LE(missing, late_or_lost) << err;
  EXPECT_GE(last_full - first_full + lost, n) << err;
  // Every sample received is written or counted with its reason; a frame is cut (a checksum
  // error) only where the device lost samples.
  if (lost == 0) {
    EXPECT_EQ(summary_count(err, "checksum errors"), 0) << err;
  }
  EXPECT_EQ(summary_count(err, "samples received"),
            summary_count(err, "written") + summary_count(err, "late") +
                summary_count(err, "unused") + summary_count(err, "overflowed") +
                summary_count(err, "stale") + summary_count(err, "dropped at a closed output"))
      << err;
  return rt;
}

// A number from the summary line: the integer just before `label` (", 1420 samples received").
long long summary_count(const std::string& err, const std::string& label) {
  const auto p = err.rfind(" " + label);
  if (p == std::string::npos) return -1;
  auto b = err.rfind(' ', p - 1);
  return std::stoll(err.substr(b + 1, p - b - 1));
}

// The live score `anticipate` prints at the end: the DMDd's and zero-order hold's mean squared
// errors; NaNs when the line is not there.
std::pair<double, double> live_score(const std::string& err) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // "(m/s^2)^2: robust DMDd X, zero-order hold Y" (or "DMDd X" for --method paper)
  const auto s = err.find("(m/s^2)^2: ");
  if (s == std::string::npos) return {nan, nan};
  const auto p = err.find("DMDd ", s);
  if (p == std::string::npos) return {nan, nan};
  const auto q = err.find("zero-order hold ", p);
  if (q == std::string::npos) return {nan, nan};
  return {std::stod(err.substr(p + 5)), std::stod(err.substr(q + 16))};
}

const double kInt16Step = 16 * 9.80665 / 32768;  // WitMotion and the fake suit hub: +-16 g

}  // namespace

TEST(LiveCli, DevicesOnAnEmptyMachineIsAnEmptyTable) {
  const std::string dir = tmp("runtime_empty");
  fs::create_directories(dir);
  const std::vector<std::string> env = {"TAKENS_RUNTIME_DIR=" + dir};
  std::string out;
  ASSERT_EQ(run({"devices"}, &out, 20s, env), 0);
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out.rfind("kind", 0), 0u) << out;
  EXPECT_EQ(out.find("fake"), std::string::npos) << out;
  ASSERT_EQ(run({"devices", "--format", "json"}, &out, 20s, env), 0);
  EXPECT_EQ(out.front(), '[');
  EXPECT_EQ(out.substr(out.size() - 2), "]\n");
}

TEST(LiveCli, DevicesListsARunningFakeDeviceWithItsSpec) {
  const std::string dir = tmp("runtime_fake");
  fs::create_directories(dir);
  const std::vector<std::string> env = {"TAKENS_RUNTIME_DIR=" + dir};
  Child fake({"fake-device", "--protocol", "suit", "--loop", m5_log()}, tmp("fake.err"), "", env);
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("fake.err"));
  const auto cols = split(lines[0], '\t');
  ASSERT_EQ(cols.size(), 2u);
  EXPECT_EQ(cols[0].rfind("/dev/pts/", 0), 0u);
  EXPECT_EQ(cols[1], "suit:" + cols[0] + "@921600=RightHand,LeftHand,RightFoot,LeftFoot,Root");
  std::string out;
  ASSERT_EQ(run({"devices", "--format", "json"}, &out, 20s, env), 0);
  EXPECT_NE(out.find("\"spec\": \"" + cols[1] + "\""), std::string::npos) << out;
  fake.signal(SIGKILL);
  fake.wait(5s);
  ASSERT_EQ(run({"devices"}, &out, 20s, env), 0);
  EXPECT_EQ(out.find(cols[1]), std::string::npos) << "a killed fake device is still listed";
}

// A fake device is listed by `devices` as soon as its lines are out: it writes its entry in the
// runtime directory before it prints them. (Printed first, a `devices` run on a loaded machine
// right after the line found the entry still empty.) Its stdout here is a pipe already full, so
// its printing blocks where the lines would become visible: the entry must be whole by then.
TEST(LiveCli, AFakeDeviceIsListedBeforeItsLinesAreOut) {
  const std::string dir = tmp("runtime_full");
  fs::create_directories(dir);
  int fds[2] = {-1, -1};
  ASSERT_EQ(pipe(fds), 0);
  // Fill the pipe: in pages, then byte by byte, until not one more byte fits.
  ASSERT_EQ(fcntl(fds[1], F_SETFL, O_NONBLOCK), 0);
  const std::string page(4096, 'x');
  std::size_t filled = 0;
  while (write(fds[1], page.data(), page.size()) > 0) filled += page.size();
  while (write(fds[1], page.data(), 1) > 0) ++filled;
  ASSERT_EQ(fcntl(fds[1], F_SETFL, 0), 0);  // the device's writes block
  const std::string err = tmp("full_pipe_fake.err"), env = "TAKENS_RUNTIME_DIR=" + dir;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    close(fds[0]);
    close(fds[1]);
    const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(e, 2);
    close(e);
    putenv(const_cast<char*>(env.c_str()));
    std::vector<std::string> args = {TAKENS_BIN, "fake-device", "--protocol",
                                     "suit",     "--loop",      m5_log()};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(TAKENS_BIN, argv.data());
    _exit(127);
  }
  close(fds[1]);
  ASSERT_GT(pid, 0);
  const fs::path entry = fs::path(dir) / ("takens-fake-" + std::to_string(pid) + ".txt");
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  std::string listed;
  while (listed.find('\n') == std::string::npos && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(20ms);
    listed = slurp(entry.string());
  }
  EXPECT_NE(listed.find('\n'), std::string::npos)
      << "the device's entry is not whole while its line waits to be printed: " << slurp(err);
  // Its line, after the filler: the spec it lists.
  std::string out;
  char b[65536];
  while (out.find('\n', filled) == std::string::npos &&
         std::chrono::steady_clock::now() < deadline + 10s) {
    pollfd p{fds[0], POLLIN, 0};
    if (poll(&p, 1, 1000) <= 0) continue;
    const ssize_t r = read(fds[0], b, sizeof b);
    if (r <= 0) break;
    out.append(b, static_cast<std::size_t>(r));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  close(fds[0]);
  ASSERT_GT(out.size(), filled) << slurp(err);
  const auto cols = split(out.substr(filled, out.find('\n', filled) - filled), '\t');
  ASSERT_EQ(cols.size(), 2u) << out.substr(filled);
  EXPECT_EQ(listed.substr(0, listed.find('\t')), cols[1]);
}

class LiveRoundTrip : public testing::TestWithParam<const char*> {};

// The fake device loops over the log, and the recorder runs until it has written more rows than
// the log has and is then stopped (Ctrl-C): how much is recorded is decided by a count, not by a
// duration, and where in the log the recording starts does not matter, since the rows are
// matched to the source modulo its length. A frame waits up to 1 s for a late sample (the
// queues hold 1.28 s at 100 Hz), so that a stall of a loaded machine makes none late; if one
// does come too late all the same, it must be counted so, and its cell is then missing, never
// misplaced.
TEST_P(LiveRoundTrip, RecordGivesBackTheSamplesToTheProtocolsQuantisation) {
  const std::string proto = GetParam();
  const std::string rec = tmp(proto + "_rec.csv");
  Child fake({"fake-device", "--protocol", proto, "--loop", m5_log()}, tmp("fake.err"));
  const std::size_t ports = proto == "suit" ? 1 : 5;
  const auto lines = fake.lines(ports, 10s);
  ASSERT_EQ(lines.size(), ports) << slurp(tmp("fake.err"));
  const auto src = takens::sim::read_log(m5_log());
  const int n = src.samples();
  std::vector<std::string> args = {"record"};
  for (const auto& l : lines) args.push_back(split(l, '\t').at(1));
  // Xbus: the configuration sequence first (the fake MTi pauses its stream while configured).
  if (proto == "xbus") args.push_back("--configure");
  for (const char* a : {"--max-latency", "1", "-o", "-"}) args.push_back(a);
  const std::string err_file = tmp(proto + "_rec.err");
  Child record(args, err_file);
  // The whole log and a second of its next pass.
  ASSERT_TRUE(record.until(
      [&] { return rows_with_samples(record.everything()) >= static_cast<std::size_t>(n) + 100; },
      60s))
      << slurp(err_file);
  record.signal(SIGINT);
  record.drain(20s);
  ASSERT_EQ(record.wait(20s), 0) << slurp(err_file);
  fake.signal(SIGTERM);
  fake.wait(10s);
  std::ofstream(rec) << record.everything();
  const std::string err = slurp(err_file);
  const auto got = takens::sim::read_log(rec);
  EXPECT_FALSE(got.truncated);
  ASSERT_EQ(got.header.sites, src.header.sites);
  // WitMotion and suit: int16 counts of 16 g / 32768 (the suit scale is a float); Xbus: float32.
  const double tol =
      proto == "xbus" ? 1e-5 : static_cast<double>(static_cast<float>(kInt16Step)) / 2 + 1e-9;
  // A suit hub's sensors share its clock (one device); WitMotion and Xbus: a sensor per port.
  const int sites_per_device = proto == "suit" ? got.sites() : 1;
  const auto [rows, worst] =
      expect_every_sample_modulo_the_log(src, got, err, tol, sites_per_device);
  std::printf(
      "[ figures  ] %s: %zu rows, max |recorded - log| = %.3g m/s^2 (tolerance %.3g), %lld "
      "samples late\n",
      proto.c_str(), rows, worst, tol, summary_count(err, "late"));
  RecordProperty("max_error_mps2", std::to_string(worst));
  if (proto == "xbus") {
    EXPECT_EQ(occurrences(err, ": configured (Xbus"), 5u) << err;
  }
}

TEST(LiveCli, XbusConfigurationThatIsNeverAcknowledgedFails) {
  // A WitMotion stream read as Xbus: nothing acknowledges GoToConfig (4 attempts of 500 ms).
  Child fake({"fake-device", "--protocol", "witmotion", "--loop", "--sites", "Root", m5_log()},
             tmp("fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("fake.err"));
  const std::string path = split(lines[0], '\t').at(0);
  const std::string err_file = tmp("noack.err");
  Child record({"record", "xbus:" + path + "@921600=Root", "--configure", "--seconds", "1", "-o",
                tmp("noack.csv")},
               err_file, tmp("noack.out"));
  EXPECT_EQ(record.wait(15s), 1);
  EXPECT_NE(slurp(err_file).find("no acknowledgement (time-out)"), std::string::npos)
      << slurp(err_file);
}

// Without --configure an MTi is still asked for its DeviceID at the opening; a
// stream that acknowledges nothing (here WitMotion bytes read as Xbus) is not an error: it is
// recorded, and the summary says its identity was not checked.
TEST(LiveCli, AnXbusStreamThatAnswersNothingIsRecordedWithItsIdentityNotChecked) {
  Child fake({"fake-device", "--protocol", "witmotion", "--loop", "--sites", "Root", m5_log()},
             tmp("fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("fake.err"));
  const std::string path = split(lines[0], '\t').at(0);
  const std::string err_file = tmp("noid.err");
  Child record({"record", "xbus:" + path + "@921600=Root", "--seconds", "1", "-o", tmp("noid.csv")},
               err_file, tmp("noid.out"));
  EXPECT_EQ(record.wait(15s), 0) << slurp(err_file);
  EXPECT_NE(slurp(err_file).find("identity not checked (the MTi gave no DeviceID"),
            std::string::npos)
      << slurp(err_file);
}

INSTANTIATE_TEST_SUITE_P(Protocols, LiveRoundTrip, testing::Values("witmotion", "xbus", "suit"));

// anticipate runs until it has printed 200 forecasts (after its warm-up of a context, 1 s at
// 100 Hz) and is then stopped (Ctrl-C): a loaded machine makes it take longer, not print less.
TEST(LiveCli, AnticipatePrintsForecastsWithLatency) {
  Child fake({"fake-device", "--protocol", "suit", "--loop", m5_log()}, tmp("fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("fake.err"));
  const std::string err_file = tmp("ant.err");
  const auto r = run_until_lines({"anticipate", split(lines[0], '\t').at(1), "--config", "M5F5",
                                  "--horizon", "20", "--output", "csv", "--max-latency", "1"},
                                 err_file, 201);
  const std::string err = slurp(err_file);
  ASSERT_TRUE(r.reached) << err;
  ASSERT_EQ(r.status, 0) << err;
  const auto rows = split(r.out, '\n');
  ASSERT_GE(rows.size(), 201u) << err;
  EXPECT_EQ(rows[0].rfind("t_s,forecast_t_s,latency_us,frame_age_us,status,RightHand_ax,", 0), 0u);
  std::vector<double> latency;
  double spread = 0;
  std::vector<double> first;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto c = split(rows[i], ',');
    ASSERT_EQ(c.size(), 5u + 15u) << rows[i];
    EXPECT_NEAR(std::stod(c[1]) - std::stod(c[0]), 0.2, 1e-6);
    latency.push_back(std::stod(c[2]));
    std::vector<double> v;
    for (std::size_t k = 5; k < c.size(); ++k) {
      v.push_back(std::stod(c[k]));
      EXPECT_TRUE(std::isfinite(v.back()));
      EXPECT_LT(std::abs(v.back()), 1000.0);
    }
    if (first.empty()) first = v;
    for (std::size_t k = 0; k < v.size(); ++k) spread = std::max(spread, std::abs(v[k] - first[k]));
  }
  EXPECT_GT(spread, 0.1) << "the forecasts do not follow the motion";
  std::sort(latency.begin(), latency.end());
  const double median = latency[latency.size() / 2];
  EXPECT_GE(median, 0.0);
  EXPECT_LT(median, 50000.0);  // 50 ms on a loaded 2-core machine; measured ~50 us idle
  std::printf(
      "[ figures  ] anticipate M5F5 h=20: %zu forecasts, latency from sample arrival to "
      "forecast median %.0f us, max %.0f us\n",
      latency.size(), median, latency.back());
  EXPECT_NE(err.find("latency from sample arrival to forecast"), std::string::npos) << err;
  // The live score: DMDd beats holding the last frame 0.2 s ahead on the walk.
  const auto [dmdd, hold] = live_score(err);
  ASSERT_TRUE(std::isfinite(dmdd) && std::isfinite(hold)) << err;
  EXPECT_LT(dmdd, hold) << err;
  std::printf(
      "[ figures  ] anticipate live score h=20: DMDd %.4g, zero-order hold %.4g (m/s^2)^2\n", dmdd,
      hold);
}

// M17 live: 17 sensors on one suit hub, more than the 16 the assembler and the protocol once
// took. The spec is given without its =NAMES: the sites are named from the hub's site ids (the
// protocol has one for each M17 joint).
TEST(LiveCli, M17RecordThroughASuitHubGivesBackAll17Sites) {
  const std::string rec = tmp("m17_rec.csv");
  Child fake({"fake-device", "--protocol", "suit", "--loop", m17_log()}, tmp("fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("fake.err"));
  const std::string spec = split(split(lines[0], '\t').at(1), '=').at(0);
  EXPECT_EQ(spec, "suit:" + split(lines[0], '\t').at(0) + "@921600");
  const auto src = takens::sim::read_log(m17_log());
  ASSERT_EQ(src.header.sites, m17_sites());
  // Until the whole log and a second of its next pass are written (as in LiveRoundTrip: rows
  // with samples, since a stall of the fake hub is rows without).
  const std::string err_file = tmp("m17_rec.err");
  Child record({"record", spec, "--max-latency", "1", "-o", "-"}, err_file);
  ASSERT_TRUE(record.until(
      [&] {
        return rows_with_samples(record.everything()) >=
               static_cast<std::size_t>(src.samples()) + 100;
      },
      60s))
      << slurp(err_file);
  record.signal(SIGINT);
  record.drain(20s);
  ASSERT_EQ(record.wait(20s), 0) << slurp(err_file);
  std::ofstream(rec) << record.everything();
  const std::string err = slurp(err_file);
  const auto got = takens::sim::read_log(rec);
  EXPECT_FALSE(got.truncated);
  ASSERT_EQ(got.header.sites, m17_sites());
  const double tol = static_cast<double>(static_cast<float>(kInt16Step)) / 2 + 1e-9;
  const auto [rows, worst] = expect_every_sample_modulo_the_log(src, got, err, tol, got.sites());
  std::printf("[ figures  ] suit M17: %zu rows of 17 sites, max |recorded - log| = %.3g m/s^2\n",
              rows, worst);
}

// As AnticipatePrintsForecastsWithLatency: until 200 forecasts are out.
TEST(LiveCli, M17AnticipateM17F17PrintsFiniteForecasts) {
  Child fake({"fake-device", "--protocol", "suit", "--loop", m17_log()}, tmp("fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("fake.err"));
  const std::string err_file = tmp("ant_m17.err");
  const auto r = run_until_lines({"anticipate", split(lines[0], '\t').at(1), "--config", "M17F17",
                                  "--horizon", "20", "--max-latency", "1"},
                                 err_file, 201);
  const std::string err = slurp(err_file);
  ASSERT_TRUE(r.reached) << err;
  ASSERT_EQ(r.status, 0) << err;
  const auto rows = split(r.out, '\n');
  ASSERT_GE(rows.size(), 201u) << err;
  const auto head = split(rows[0], ',');
  ASSERT_EQ(head.size(), 5u + 51u) << rows[0];
  for (std::size_t s = 0; s < 17; ++s) EXPECT_EQ(head[5 + 3 * s], m17_sites()[s] + "_ax");
  std::size_t ok = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto c = split(rows[i], ',');
    ASSERT_EQ(c.size(), 5u + 51u) << rows[i];
    ok += c[4] == "ok" || c[4] == "bridged" ? 1 : 0;
    for (std::size_t k = 5; k < c.size(); ++k) {
      const double v = std::stod(c[k]);
      EXPECT_TRUE(std::isfinite(v)) << rows[i];
      EXPECT_LT(std::abs(v), 1000.0) << rows[i];
    }
  }
  EXPECT_EQ(ok, rows.size() - 1) << err;
  const auto [dmdd, hold] = live_score(err);
  ASSERT_TRUE(std::isfinite(dmdd) && std::isfinite(hold)) << err;
  EXPECT_LT(dmdd, hold) << err;
  std::printf(
      "[ figures  ] anticipate M17F17 h=20: %zu forecasts, live score DMDd %.4g, zero-order "
      "hold %.4g (m/s^2)^2\n",
      rows.size() - 1, dmdd, hold);
}

TEST(LiveCli, FakeSuitHubRejectsABatchBeyondThePayloadLimit) {
  // 17 sensors x 9 samples: 18 + 17 x 61 = 1055 bytes > 1024.
  const std::string err_file = tmp("batch.err");
  Child fake({"fake-device", "--protocol", "suit", "--batch", "9", m17_log()}, err_file,
             tmp("batch.out"));
  EXPECT_EQ(fake.wait(10s), 1);
  EXPECT_NE(slurp(err_file).find("1055-byte suit batch; the protocol's limit is 1024"),
            std::string::npos)
      << slurp(err_file);
}

// --link replaces only a stale link into /dev/pts (a killed fake device's): a file of the
// user's at the path, or at PATH-<site> with several sites, is refused and kept as it was, the
// links already made are removed, and no temporary link is left beside them.
TEST(LiveCli, FakeDeviceLinkReplacesOnlyItsOwnStaleLinks) {
  const std::string log = m5_log();
  const std::string before = slurp(log);
  auto leftovers = [](const std::string& prefix) {
    int n = 0;
    for (const auto& e : fs::directory_iterator(fs::path(prefix).parent_path()))
      if (e.path().filename().string().find(fs::path(prefix).filename().string() + ".tmp") == 0 ||
          e.path().filename().string().find(fs::path(prefix).filename().string() + "-") == 0)
        ++n;
    return n;
  };
  // `--link LOG LOG`: one port (--sites Root), the log itself at the link's path.
  const std::string err1 = tmp("link_self.err");
  Child self({"fake-device", "--protocol", "suit", "--link", log, "--seconds", "0.2", log}, err1,
             tmp("link_self.out"));
  EXPECT_EQ(self.wait(10s), 1);
  EXPECT_NE(slurp(err1).find("exists and is not a link to a pseudo-terminal"), std::string::npos)
      << slurp(err1);
  EXPECT_EQ(slurp(log), before);
  EXPECT_EQ(leftovers(log), 0);
  // Five ports: PATH-<site> for each; the third one's path is the user's file.
  const auto sites = takens::sim::read_log(log).header.sites;
  ASSERT_EQ(sites.size(), 5u);
  const std::string link = tmp("link_many");
  std::ofstream(link + "-" + sites[2]) << "mine\n";
  const std::string err2 = tmp("link_many.err");
  Child many({"fake-device", "--protocol", "witmotion", "--link", link, "--seconds", "0.2", log},
             err2, tmp("link_many.out"));
  EXPECT_EQ(many.wait(10s), 1);
  EXPECT_EQ(slurp(link + "-" + sites[2]), "mine\n");
  EXPECT_EQ(leftovers(link), 1) << "only the user's file is left";
  fs::remove(link + "-" + sites[2]);
  // A stale link into /dev/pts is taken over, and removed at the end.
  const std::string stale = tmp("link_stale");
  fs::create_symlink("/dev/pts/987654", stale);
  const std::string err3 = tmp("link_stale.err");
  Child taken({"fake-device", "--protocol", "suit", "--link", stale, "--seconds", "0.2", "--linger",
               "0", log},
              err3, tmp("link_stale.out"));
  EXPECT_EQ(taken.wait(10s), 0) << slurp(err3);
  EXPECT_FALSE(fs::exists(fs::symlink_status(stale)));
  EXPECT_EQ(leftovers(stale), 0);
}

// The summary's samples that were received and not written, with their reasons.
long long received_not_written(const std::string& err) {
  return summary_count(err, "late") + summary_count(err, "unused") +
         summary_count(err, "overflowed") + summary_count(err, "stale") +
         summary_count(err, "dropped at a closed output");
}

// What every kill/restart test asserts of its recording (`sites` sites sharing one clock, 0 for
// one device of several; `outages` outages):
// each connection follows the source, what it skipped is counted, every value is the source's
// to `tol`, each connection holds at least `rows` rows, the outages are rows without a sample,
// and every sample received is written or counted.
void expect_connections_follow_the_source(const Connections& c, int sites, std::size_t outages,
                                          std::size_t rows, const std::string& err) {
  ASSERT_EQ(c.at.size(), outages + 1) << err;
  EXPECT_EQ(c.behind, 0) << err;
  if (sites > 0) {  // else the caller adds up what its devices skipped
    EXPECT_LE(c.ahead_rows * sites, summary_count(err, "late") + summary_count(err, "unused"))
        << err;
  }
  for (const auto& [first, last] : c.at) EXPECT_GE(last - first + 1, rows) << err;
  for (int e : c.empty_between) EXPECT_GE(e, 1) << "an outage is no row without a sample: " << err;
  EXPECT_EQ(summary_count(err, "samples received"),
            summary_count(err, "written") + received_not_written(err))
      << err;
}

// Five WitMotion sensors killed at once and restarted at their links mid-recording: every
// sample received is in the log or counted, each device is reported gone and back, and within
// each connection the log follows the source row for row (connections()). Driven by events, not
// by sleeps: the rows the recorder writes to a pipe, its device events on stderr. The frames
// wait up to 1 s for a late sensor, so that most stalls of a loaded machine make no sample
// late. CTest runs this
// test alone (tests/drivers/CMakeLists.txt): the pty numbers freed by the kill must not go to
// another test's fake device.
TEST(LiveCli, KillingAndRestartingTheFakeDeviceLosesNothingReceived) {
  const std::string link = tmp("imu");
  auto start_fake = [&](int i) {
    return std::make_unique<Child>(
        std::vector<std::string>{"fake-device", "--protocol", "witmotion", "--loop", "--link", link,
                                 "--delay", "1", m5_log()},
        tmp("kill_fake" + std::to_string(i) + ".err"));
  };
  auto fake = start_fake(0);
  const auto lines = fake->lines(5, 10s);
  ASSERT_EQ(lines.size(), 5u) << slurp(tmp("kill_fake0.err"));
  std::vector<std::string> args = {"record"}, specs;
  for (const auto& l : lines) specs.push_back(split(l, '\t').at(1));
  EXPECT_EQ(specs[0], "witmotion:" + link + "-RightHand@115200=RightHand");
  args.insert(args.end(), specs.begin(), specs.end());
  for (const char* a : {"--max-latency", "1", "-o", "-"}) args.push_back(a);
  const std::string err_file = tmp("kill_rec.err");
  Child record(args, err_file);
  auto rows = [&] { return rows_with_samples(record.everything()); };
  ASSERT_TRUE(record.until([&] { return rows() >= 150; }, 30s)) << slurp(err_file);
  fake->signal(SIGKILL);
  fake->wait(5s);
  auto every = [&](const std::string& event) {
    const std::string err = slurp(err_file);
    for (const auto& spec : specs)
      if (err.find(spec + ": " + event) == std::string::npos) return false;
    return true;
  };
  ASSERT_TRUE(record.until([&] { return every("disconnected"); }, 20s)) << slurp(err_file);
  fake = start_fake(1);
  ASSERT_EQ(fake->lines(5, 10s).size(), 5u) << slurp(tmp("kill_fake1.err"));
  ASSERT_TRUE(record.until([&] { return every("reconnected, resuming"); }, 30s)) << slurp(err_file);
  const std::size_t at_reconnection = rows();
  ASSERT_TRUE(record.until([&] { return rows() >= at_reconnection + 150; }, 30s))
      << slurp(err_file);
  record.signal(SIGINT);
  record.drain(10s);
  ASSERT_EQ(record.wait(10s), 0) << slurp(err_file);
  fake->signal(SIGTERM);
  fake->wait(5s);
  const std::string err = slurp(err_file);
  const std::string rec = tmp("kill_rec.csv");
  std::ofstream(rec) << record.everything();
  const auto src = takens::sim::read_log(m5_log());
  const auto got = takens::sim::read_log(rec);
  EXPECT_FALSE(got.truncated);
  ASSERT_EQ(got.header.sites, src.header.sites);
  // Per device (five of them, each re-based on its own at its reconnection): before the kill
  // and after the restart its connections follow the source; the outage between is rows without
  // its sample. What they skipped together is counted late or unused.
  long long ahead = 0;
  std::vector<Connections> per_device;
  for (int s = 0; s < got.sites(); ++s) {
    const std::string& site = got.header.sites[static_cast<std::size_t>(s)];
    const auto ms = match(one_site(src, s), one_site(got, s));
    per_device.push_back(connections(ms, src.samples(), 1));
    const Connections& st = per_device.back();
    expect_connections_follow_the_source(st, 0, 1, 100, site + ": " + err);
    ahead += st.ahead_rows;
    double worst = 0;
    for (const auto& m : ms) worst = std::max(worst, m.error);
    EXPECT_LE(worst, kInt16Step / 2 + 1e-9) << site;
  }
  EXPECT_LE(ahead, summary_count(err, "late") + summary_count(err, "unused")) << err;
  ASSERT_EQ(per_device[0].at.size(), 2u);
  const Connections& st = per_device[0];
  const int empty_between = st.empty_between.at(0);
  EXPECT_GE(summary_count(err, "reconnects"), 5) << err;
  std::printf("[ figures  ] kill/restart: %zu rows before, %d empty rows, %zu rows after\n",
              st.at[0].second - st.at[0].first + 1, empty_between,
              st.at[1].second - st.at[1].first + 1);
}

// A suit hub killed and restarted three times on the same --link in one recording.
// Before the fix the re-based clock sat up to a period early, the assembler's offset crept up,
// and the samples slipped a frame (an empty row mid-stream; late or unused samples). Now within
// every connection no sample is ever a frame after its place, the log rows follow the source
// rows one for one but for frames whose samples the summary counts late or unused, and the
// summary's counts add up (on an idle machine: received = written, nothing late or unused).
// Driven by events (the rows on the recorder's stdout, its device events on stderr), the frames
// waiting up to 1 s for a late sensor.
TEST(LiveCli, ThreeOutagesOfASuitHubSlipNoSample) {
  const std::string link = tmp("hub");
  auto start_fake = [&](int i) {
    return std::make_unique<Child>(std::vector<std::string>{"fake-device", "--protocol", "suit",
                                                            "--loop", "--link", link, m5_log()},
                                   tmp("outage_fake" + std::to_string(i) + ".err"));
  };
  auto fake = start_fake(0);
  const auto lines = fake->lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("outage_fake0.err"));
  const std::string spec = split(lines[0], '\t').at(1);
  const std::string err_file = tmp("outage_rec.err");
  Child record({"record", spec, "--max-latency", "1", "-o", "-"}, err_file);
  auto rows = [&] { return rows_with_samples(record.everything()); };
  for (std::size_t i = 1; i <= 3; ++i) {
    const std::size_t before = rows();
    ASSERT_TRUE(record.until([&] { return rows() >= before + 100; }, 30s)) << slurp(err_file);
    fake->signal(SIGKILL);
    fake->wait(5s);
    ASSERT_TRUE(record.until(
        [&] { return occurrences(slurp(err_file), spec + ": disconnected") >= i; }, 20s))
        << slurp(err_file);
    fake = start_fake(static_cast<int>(i));
    ASSERT_EQ(fake->lines(1, 10s).size(), 1u)
        << slurp(tmp("outage_fake" + std::to_string(i) + ".err"));
    ASSERT_TRUE(record.until(
        [&] { return occurrences(slurp(err_file), spec + ": reconnected, resuming") >= i; }, 30s))
        << slurp(err_file);
  }
  const std::size_t before = rows();
  ASSERT_TRUE(record.until([&] { return rows() >= before + 100; }, 30s)) << slurp(err_file);
  record.signal(SIGINT);
  record.drain(10s);
  ASSERT_EQ(record.wait(10s), 0) << slurp(err_file);
  fake->signal(SIGTERM);
  fake->wait(5s);
  const std::string err = slurp(err_file);
  EXPECT_GE(summary_count(err, "reconnects"), 3) << err;
  const std::string rec = tmp("outage_rec.csv");
  std::ofstream(rec) << record.everything();
  const auto src = takens::sim::read_log(m5_log());
  const auto got = takens::sim::read_log(rec);
  const auto ms = match(src, got);
  int partial = 0;
  for (const auto& m : ms) {
    partial += m.partial ? 1 : 0;
    EXPECT_LE(m.error, kInt16Step / 2 + 1e-9);
  }
  // Within a connection the log row and the source row (modulo the looping log) advance
  // together, but for frames whose samples are counted late or unused; an outage is rows without
  // a sample. The hub's sensors share its clock: a row has all of them or none, but for samples
  // counted late.
  const Connections st = connections(ms, src.samples(), 3);
  expect_connections_follow_the_source(st, got.sites(), 3, 90, err);
  EXPECT_LE(partial, summary_count(err, "late")) << err;
  std::printf(
      "[ figures  ] three outages: %zu connections, %lld samples received, %lld written, %lld "
      "late, %d samples a frame behind their place\n",
      st.at.size(), summary_count(err, "samples received"), summary_count(err, "written"),
      summary_count(err, "late"), st.one_frame_behind);
}

// A failed write to stdout is an error (exit 1, said on stderr), for anticipate and
// for record's `-o -`.
TEST(LiveCli, WritingToAFullDeviceIsAnError) {
  Child fake({"fake-device", "--protocol", "suit", "--loop", m5_log()}, tmp("full_fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("full_fake.err"));
  const std::string spec = split(lines[0], '\t').at(1);
  Child ant({"anticipate", spec, "--seconds", "20"}, tmp("full_ant.err"), "/dev/full");
  EXPECT_EQ(ant.wait(15s), 1);
  EXPECT_NE(slurp(tmp("full_ant.err")).find("No space left on device"), std::string::npos)
      << slurp(tmp("full_ant.err"));
  Child rec({"record", spec, "--seconds", "20", "-o", "-"}, tmp("full_rec.err"), "/dev/full");
  EXPECT_EQ(rec.wait(15s), 1);
  EXPECT_NE(slurp(tmp("full_rec.err")).find("write failed"), std::string::npos)
      << slurp(tmp("full_rec.err"));
}

// `| head -3` ends anticipate (and record -o -) at once, exit 0, long before
// --seconds.
TEST(LiveCli, AClosedPipeEndsTheLiveCommandsAtOnce) {
  Child fake({"fake-device", "--protocol", "suit", "--loop", m5_log()}, tmp("pipe_fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("pipe_fake.err"));
  const std::string spec = split(lines[0], '\t').at(1);
  const std::vector<std::string> cmds = {"anticipate '" + spec + "' --seconds 60",
                                         "record '" + spec + "' --seconds 60 -o -"};
  for (const std::string& cmd : cmds) {
    const std::string out = tmp("pipe.out"), err = tmp("pipe.err");
    std::string sh = "'";  // appended piecewise: GCC 12 warns (-Wrestrict) on "'" + string
    sh += TAKENS_BIN;
    sh += "' " + cmd + " 2> '" + err + "' | head -3 > '" + out + "'; exit \\${PIPESTATUS[0]}";
    const auto t0 = std::chrono::steady_clock::now();
    const int st = system(("timeout 50 bash -c \"" + sh + "\"").c_str());
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_TRUE(WIFEXITED(st)) << cmd;
    EXPECT_EQ(WEXITSTATUS(st), 0) << cmd << ": " << slurp(err);
    EXPECT_LT(secs, 15.0) << cmd << " ran on after its output was closed";
    EXPECT_EQ(split(slurp(out), '\n').size(), 3u) << cmd;
    // The summary adds up when the reader went away: what was received and not written is
    // counted as dropped at the closed output.
    if (cmd.rfind("record", 0) == 0) {
      const std::string e = slurp(err);
      EXPECT_EQ(summary_count(e, "samples received"),
                summary_count(e, "written") + summary_count(e, "late") +
                    summary_count(e, "unused") + summary_count(e, "overflowed") +
                    summary_count(e, "stale") + summary_count(e, "dropped at a closed output"))
          << e;
    }
    std::printf("[ figures  ] %s | head -3: ended after %.1f s\n",
                cmd.substr(0, cmd.find(' ')).c_str(), secs);
  }
}

// Another suit hub (another serial) restarted on the same --link is not taken for
// the first: its Identity is checked, the reopening refused and said so, and nothing it sends
// after that Identity is written. (On a pseudo-terminal its power-up Identity is lost to the
// reopening's flush, so up to one Identity period, 5 s, of its samples come before it is known.)
// Driven by events: the first hub's rows on the recorder's stdout, the recorder's device events
// on stderr. The reopening after the refusal takes nothing until the other hub's next Identity
// (5 s on), which refuses it again: its samples between are dropped and counted.
TEST(LiveCli, AnotherSuitHubAtTheSameLinkIsRefused) {
  const std::string link = tmp("hub_id");
  auto fake = std::make_unique<Child>(
      std::vector<std::string>{"fake-device", "--protocol", "suit", "--loop", "--link", link,
                               "--delay", "1", m5_log()},
      tmp("identity_a.err"));
  const auto lines = fake->lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("identity_a.err"));
  const std::string spec = split(lines[0], '\t').at(1);
  // The first hub's Identity is read at the session's discovery (its --delay keeps it queued).
  const std::string err_file = tmp("identity_rec.err");
  Child record({"record", spec, "--max-latency", "0.6", "-o", "-"}, err_file);
  auto rows = [&] { return rows_with_samples(record.everything()); };
  auto said = [&](const std::string& what) { return occurrences(slurp(err_file), what); };
  ASSERT_TRUE(record.until([&] { return rows() >= 100; }, 30s)) << slurp(err_file);
  fake->signal(SIGKILL);
  fake->wait(5s);
  ASSERT_TRUE(record.until([&] { return said(spec + ": disconnected") >= 1; }, 20s))
      << slurp(err_file);
  fake = std::make_unique<Child>(
      std::vector<std::string>{"fake-device", "--protocol", "suit", "--loop", "--link", link,
                               "--hub-serial", "OTHER002", m5_log()},
      tmp("identity_b.err"));
  ASSERT_EQ(fake->lines(1, 10s).size(), 1u) << slurp(tmp("identity_b.err"));
  const std::string refused = "another suit hub (serial OTHER002, was FAKE0001)";
  ASSERT_TRUE(record.until([&] { return said(refused) >= 2; }, 30s)) << slurp(err_file);
  record.signal(SIGINT);
  record.drain(10s);
  ASSERT_EQ(record.wait(10s), 0) << slurp(err_file);
  fake->signal(SIGTERM);
  fake->wait(5s);
  const std::string err = slurp(err_file);
  EXPECT_GE(summary_count(err, "reopenings refused (another device)"), 2) << err;
  EXPECT_NE(err.find("is suit hub serial FAKE0001 (checked at every reconnection"),
            std::string::npos)
      << err;
  EXPECT_GT(summary_count(err, "samples of another device dropped)"), 0) << err;
  EXPECT_EQ(summary_count(err, "samples received"),
            summary_count(err, "written") + received_not_written(err))
      << err;
}

// Another MTi (another DeviceID) restarted on the same --link is refused at the
// reopening, before a sample of it is read, and the session waits for the first: when the first
// MTi comes back on the link it is reconnected and recorded. The other MTi streams another
// site's column, so a row of it in the log would be far from the recorded site's values.
TEST(LiveCli, AnotherMtiAtTheSameLinkIsRefusedAndTheFirstIsTakenBack) {
  const std::string link = tmp("mti_id");
  const std::string rec = tmp("mti_rec.csv");
  auto start_fake = [&](const char* device_id, const char* site, int i) {
    return std::make_unique<Child>(
        std::vector<std::string>{"fake-device", "--protocol", "xbus", "--loop", "--link", link,
                                 "--sites", site, "--device-id", device_id, m5_log()},
        tmp("mti_fake" + std::to_string(i) + ".err"));
  };
  auto fake = start_fake("0370AA01", "RightHand", 0);
  const auto lines = fake->lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("mti_fake0.err"));
  const std::string spec = split(lines[0], '\t').at(1);
  EXPECT_EQ(spec, "xbus:" + link + "@921600=RightHand");
  // Driven by events, as KillingAndRestartingTheFakeDeviceLosesNothingReceived: the rows on the
  // recorder's stdout, its device events on stderr.
  const std::string err_file = tmp("mti_rec.err");
  Child record({"record", spec, "--max-latency", "1", "-o", "-"}, err_file);
  auto rows = [&] { return rows_with_samples(record.everything()); };
  auto said = [&](const std::string& what) {
    return slurp(err_file).find(what) != std::string::npos;
  };
  ASSERT_TRUE(record.until([&] { return rows() >= 100; }, 30s)) << slurp(err_file);
  fake->signal(SIGKILL);
  fake->wait(5s);
  ASSERT_TRUE(record.until([&] { return said(spec + ": disconnected"); }, 20s)) << slurp(err_file);
  fake = start_fake("0370BB02", "LeftFoot", 1);  // another MTi at the name
  ASSERT_EQ(fake->lines(1, 10s).size(), 1u) << slurp(tmp("mti_fake1.err"));
  ASSERT_TRUE(
      record.until([&] { return said("another MTi (DeviceID 0370BB02, was 0370AA01)"); }, 30s))
      << slurp(err_file);
  fake->signal(SIGKILL);
  fake->wait(5s);
  fake = start_fake("0370AA01", "RightHand", 2);  // the first one again
  ASSERT_EQ(fake->lines(1, 10s).size(), 1u) << slurp(tmp("mti_fake2.err"));
  ASSERT_TRUE(record.until([&] { return said(spec + ": reconnected, resuming"); }, 30s))
      << slurp(err_file);
  const std::size_t at_reconnection = rows();
  ASSERT_TRUE(record.until([&] { return rows() >= at_reconnection + 100; }, 30s))
      << slurp(err_file);
  record.signal(SIGINT);
  record.drain(10s);
  ASSERT_EQ(record.wait(10s), 0) << slurp(err_file);
  std::ofstream(rec) << record.everything();
  fake->signal(SIGTERM);
  fake->wait(5s);
  const std::string err = slurp(tmp("mti_rec.err"));
  EXPECT_NE(err.find("another MTi (DeviceID 0370BB02, was 0370AA01)"), std::string::npos) << err;
  EXPECT_GE(summary_count(err, "reopenings refused (another device)"), 1) << err;
  EXPECT_NE(err.find("reconnected, resuming"), std::string::npos) << err;
  EXPECT_NE(err.find("is MTi DeviceID 0370AA01 (checked at every reconnection"), std::string::npos)
      << err;
  const auto all = takens::sim::read_log(m5_log());
  const auto got = takens::sim::read_log(rec);
  // The source's RightHand column alone (the recording's one site).
  const auto at = std::find(all.header.sites.begin(), all.header.sites.end(), "RightHand");
  ASSERT_NE(at, all.header.sites.end());
  const auto src = one_site(all, static_cast<int>(at - all.header.sites.begin()));
  const auto ms = match(src, got);
  // Two connections of the first MTi (before the kill, after its return), each following the
  // source (modulo the looping log), rows without a sample between.
  const Connections st = connections(ms, src.samples(), 1);
  expect_connections_follow_the_source(st, 1, 1, 90, err);
  double worst = 0;
  for (const auto& m : ms) worst = std::max(worst, m.error);
  EXPECT_LE(worst, 1e-5) << "a row of the other MTi (another site's values) was written";
}

// Ctrl-C once the recording is under way (its temporary beside the log holds 8 KB, some 60 rows:
// an event, not a duration): the log is complete to its last row, and every sample received is
// written or counted (none still pending is dropped at the end).
TEST(LiveCli, CtrlCEndsTheRecordingWithAWholeLastRow) {
  Child fake({"fake-device", "--protocol", "xbus", "--loop", "--sites", "RightHand,Root", m5_log()},
             tmp("fake.err"));
  const auto lines = fake.lines(2, 10s);
  ASSERT_EQ(lines.size(), 2u) << slurp(tmp("fake.err"));
  const std::string dir = tmp("sigint_dir");
  fs::create_directories(dir);
  const std::string rec = dir + "/rec.csv";
  Child record({"record", split(lines[0], '\t').at(1), split(lines[1], '\t').at(1), "--max-latency",
                "1", "-o", rec},
               tmp("sigint_rec.err"), tmp("sigint_rec.out"));
  auto written = [&] {  // the largest file in dir: the temporary, until the rename
    std::error_code ec;
    std::uintmax_t most = 0;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const auto n = fs::file_size(e.path(), ec);
      if (!ec) most = std::max(most, n);
    }
    return most;
  };
  ASSERT_TRUE(record.until([&] { return written() >= 8192; }, 30s)) << slurp(tmp("sigint_rec.err"));
  record.signal(SIGINT);
  ASSERT_EQ(record.wait(10s), 0) << slurp(tmp("sigint_rec.err"));
  const std::string text = slurp(rec);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  const auto got = takens::sim::read_log(rec);
  EXPECT_FALSE(got.truncated);
  EXPECT_GE(got.samples(), 50);
  EXPECT_EQ(got.header.sites, (std::vector<std::string>{"RightHand", "Root"}));
  const std::string err = slurp(tmp("sigint_rec.err"));
  EXPECT_NE(err.find("takens: wrote " + rec), std::string::npos) << err;
  EXPECT_EQ(summary_count(err, "samples received"),
            summary_count(err, "written") + received_not_written(err))
      << err;
}

TEST(LiveCli, RecordShowsLiveCountersWhenStderrIsATerminal) {
  if (system("command -v script > /dev/null 2>&1") != 0) GTEST_SKIP() << "needs script(1)";
  Child fake({"fake-device", "--protocol", "suit", "--loop", m5_log()}, tmp("fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("fake.err"));
  // script(1) gives the recorder a terminal; what it wrote there comes out on script's stdout.
  const std::string rec = tmp("tty_rec.csv");
  const std::string cmd = std::string("'") + TAKENS_BIN + "' record '" +
                          split(lines[0], '\t').at(1) + "' --seconds 2 -o '" + rec + "'";
  const std::string full =
      "script -q -e -c \"" + cmd + "\" /dev/null > '" + tmp("script.out") + "' 2>&1 < /dev/null";
  const int st = system(("timeout 20 " + full).c_str());
  ASSERT_EQ(WEXITSTATUS(st), 0) << slurp(tmp("script.out"));
  const std::string out = slurp(tmp("script.out"));
  EXPECT_NE(out.find("\r\033[K"), std::string::npos) << out;
  EXPECT_NE(out.find("rows/s, "), std::string::npos) << out;
  EXPECT_NE(out.find("checksum errors"), std::string::npos) << out;
  EXPECT_NE(out.find("takens: wrote " + rec), std::string::npos) << out;
}

TEST(LiveCli, BadSpecsAndAbsentDevicesAreErrors) {
  struct Case {
    std::string spec, message;
    int status;  // a malformed spec is a usage error (2), a device that is not there 1
  };
  const std::vector<Case> cases = {
      {"bogus:/dev/ttyUSB0", "unknown protocol 'bogus'", 2},
      {"/dev/ttyUSB0", "expected PROTOCOL:PATH[@BAUD][=SITE]", 2},
      {"hid:/dev/hidraw0@9600", "a HID device has no baud rate", 2},
      {"witmotion:/dev/ttyUSB0@fast", "bad baud rate 'fast'", 2},
      {"witmotion:/dev/ttyUSB0=A,B", "one site for a single sensor", 2},
      {"witmotion:" + tmp("absent-tty") + "@115200", "No such file or directory", 1},
      {"hid:" + tmp("absent-hidraw"), "hid:" + tmp("absent-hidraw") + ": ", 1},
  };
  for (const auto& c : cases) {
    const std::string err_file = tmp("bad.err");
    Child rec({"record", c.spec, "--seconds", "1", "-o", tmp("bad.csv")}, err_file, tmp("bad.out"));
    EXPECT_EQ(rec.wait(15s), c.status) << c.spec;
    const std::string err = slurp(err_file);
    EXPECT_NE(err.find(c.message), std::string::npos) << c.spec << ": " << err;
  }
  // An option of the paper's method given to the robust one is an error, not ignored.
  Child ant({"anticipate", "witmotion:" + tmp("absent-tty"), "--no-clamp", "--seconds", "1"},
            tmp("bad_ant.err"), tmp("bad_ant.out"));
  EXPECT_EQ(ant.wait(15s), 2);
  EXPECT_NE(slurp(tmp("bad_ant.err")).find("--no-clamp applies to --method paper"),
            std::string::npos)
      << slurp(tmp("bad_ant.err"));
}

// Every option of the live commands is range-checked (NaN and negatives included) before any
// device is opened: the devices here do not exist, so a check made after opening would say so
// and exit 1; each is a usage error (exit 2) naming the option.
TEST(LiveCli, OptionsAreCheckedBeforeAnyDeviceIsOpened) {
  const std::string absent = "witmotion:" + tmp("absent-tty");
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"record", absent, "--seconds", "-1", "-o", tmp("o.csv")}, "--seconds: expected seconds"},
      {{"record", absent, "--seconds", "nan", "-o", tmp("o.csv")}, "--seconds: expected seconds"},
      {{"record", absent, "--rate", "20000", "-o", tmp("o.csv")}, "--rate: expected Hz"},
      {{"record", absent, "--max-latency", "-1", "-o", tmp("o.csv")}, "--max-latency: expected"},
      {{"anticipate", absent, "--seconds", "nan"}, "--seconds: expected seconds"},
      {{"anticipate", absent, "--horizon", "0"}, "--horizon: expected frames, 1 to 500"},
      {{"anticipate", absent, "--rate", "0"}, "--rate: expected Hz, more than 0"},
      {{"anticipate", absent, "--refit", "0"}, "--refit: expected frames, 1 to"},
      {{"anticipate", absent, "--config", "M9F9"}, "--config: unknown site set 'M9'"},
      {{"anticipate", absent, "--context", "50", "--delays", "80"}, "80 delays do not fit"},
      {{"fake-device", "--protocol", "suit", "--speed", "0", m5_log()}, "--speed: expected"},
      {{"fake-device", "--protocol", "suit", "--delay", "-1", m5_log()}, "--delay: expected"},
      {{"fake-device", "--protocol", "suit", "--delay", "nan", m5_log()}, "--delay: expected"},
      {{"fake-device", "--protocol", "suit", "--linger", "-1", m5_log()}, "--linger: expected"},
  };
  for (const auto& c : cases) {
    Child child(c.args, tmp("opt.err"), tmp("opt.out"));
    EXPECT_EQ(child.wait(10s), 2) << c.args[0] << " " << c.says;
    const std::string err = slurp(tmp("opt.err"));
    EXPECT_EQ(err.rfind("takens: ", 0), 0u) << err;
    EXPECT_NE(err.find(c.says), std::string::npos) << err;
  }
}

// One device given twice (its pseudo-terminal and a link to it) would split its stream
// between two readers: refused by device number before it is opened.
TEST(LiveCli, OneDeviceGivenTwiceIsRefused) {
  Child fake({"fake-device", "--protocol", "witmotion", "--loop", "--sites", "Root", m5_log()},
             tmp("twice_fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("twice_fake.err"));
  const std::string pty = split(lines[0], '\t').at(0);
  const std::string link = tmp("twice_link");
  fs::remove(link);
  fs::create_symlink(pty, link);
  Child rec({"record", "witmotion:" + pty + "=A", "witmotion:" + link + "=B", "--seconds", "1",
             "-o", tmp("twice.csv")},
            tmp("twice.err"), tmp("twice.out"));
  EXPECT_EQ(rec.wait(10s), 2);
  EXPECT_NE(slurp(tmp("twice.err")).find("are one device"), std::string::npos)
      << slurp(tmp("twice.err"));
  fs::remove(link);
}

// record -o writes a temporary file beside the log and renames it at the end (SIGHUP too): the
// old file is whole until then, nothing is left beside it, and the device read is no output.
TEST(LiveCli, RecordReplacesItsOutputOnlyWhenItEnds) {
  Child fake({"fake-device", "--protocol", "suit", "--loop", m5_log()}, tmp("atomic_fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("atomic_fake.err"));
  const std::string pty = split(lines[0], '\t').at(0), spec = split(lines[0], '\t').at(1);
  const std::string dir = tmp("atomic_dir");
  fs::create_directories(dir);
  const std::string out = dir + "/rec.csv";
  { std::ofstream(out) << "the user's old log\n"; }
  Child rec({"record", spec, "-o", out}, tmp("atomic.err"), tmp("atomic.out"));
  // Under way: the temporary beside the log holds 16 KB (some 80 rows of 5 sites).
  auto temporary = [&] {
    std::error_code ec;
    std::uintmax_t most = 0;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path() != out) {
        const auto n = fs::file_size(e.path(), ec);
        if (!ec) most = std::max(most, n);
      }
    return most;
  };
  ASSERT_TRUE(rec.until([&] { return temporary() >= 16384; }, 30s)) << slurp(tmp("atomic.err"));
  EXPECT_EQ(slurp(out), "the user's old log\n") << "replaced before the recording ended";
  rec.signal(SIGHUP);
  ASSERT_EQ(rec.wait(10s), 0) << slurp(tmp("atomic.err"));
  const auto got = takens::sim::read_log(out);
  EXPECT_GE(got.samples(), 50);
  int others = 0;
  for (const auto& e : fs::directory_iterator(dir)) others += e.path() != out ? 1 : 0;
  EXPECT_EQ(others, 0) << "a temporary file was left beside the log";
  Child self({"record", spec, "--seconds", "1", "-o", pty}, tmp("atomic_self.err"),
             tmp("atomic_self.out"));
  EXPECT_EQ(self.wait(10s), 2);
  EXPECT_NE(slurp(tmp("atomic_self.err")).find("is also an input"), std::string::npos)
      << slurp(tmp("atomic_self.err"));
}

// anticipate --prior: the prior is read and matched to the stream before any device is opened
// (the device here does not exist): a prior for other sites, another rate or a shorter horizon
// is a usage error (exit 2) that says what differs; a file that is no prior is an error naming
// it (exit 1), not a device error.
TEST(LiveCli, APriorForAnotherStreamIsRefusedBeforeAnyDeviceIsOpened) {
  const std::string prior = tmp("m5.prior");
  // 2.8 s of walk: a short window and horizon (60 features, 250 origins).
  ASSERT_EQ(
      run({"train", m5_log(), "--window", "0.05", "--horizon", "0.3", "-o", prior}, nullptr, 60s),
      0);
  const std::string absent = "witmotion:" + tmp("absent-tty");
  struct Case {
    std::vector<std::string> args;
    int status;
    std::string says;
  };
  const std::string not_prior = m5_log();  // a log, not a prior
  const std::vector<Case> cases = {
      {{"--prior", prior, "--config", "M17F1"},
       2,
       "does not fit: it was trained for sites RightHand,LeftHand,RightFoot,LeftFoot,Root, the "
       "stream has Root,"},
      {{"--prior", prior, "--rate", "50"}, 2, "does not fit: it was trained at 100 Hz"},
      {{"--prior", prior, "--rate", "200"}, 2, "does not fit: it was trained at 100 Hz, --rate"},
      {{"--prior", prior, "--horizon", "40"}, 2, "--horizon 40 frames is beyond the prior's 30"},
      {{"--prior", prior, "--method", "robust"}, 2, "--prior is the prior of --method prior"},
      {{"--method", "prior"}, 2, "--method prior needs --prior FILE"},
      {{"--prior", not_prior}, 1, not_prior},
      {{"--prior", tmp("absent.prior")}, 1, tmp("absent.prior")},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = {"anticipate", absent};
    args.insert(args.end(), c.args.begin(), c.args.end());
    Child child(args, tmp("prior_opt.err"), tmp("prior_opt.out"));
    EXPECT_EQ(child.wait(20s), c.status) << c.says;
    const std::string err = slurp(tmp("prior_opt.err"));
    EXPECT_EQ(err.rfind("takens: ", 0), 0u) << err;
    EXPECT_NE(err.find(c.says), std::string::npos) << err;
    EXPECT_EQ(err.find("absent-tty"), std::string::npos) << "the device was opened: " << err;
  }
}

// A device left streaming unread sends its backlog once the port is read (the fake suit hub, as
// a device with its own buffer, catches up on the samples it could not send): a recording
// started then holds only what was sent from its start, and the backlog is counted as stale.
TEST(LiveCli, ARecordingStartedLateDropsTheDevicesStaleBacklog) {
  Child fake({"fake-device", "--protocol", "suit", "--loop", m5_log()}, tmp("stale_fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("stale_fake.err"));
  // Five sites of suit batches fill the unread pseudo-terminal within about 2 s.
  std::this_thread::sleep_for(4s);
  const std::string rec = tmp("stale_rec.csv");
  std::string out;
  ASSERT_EQ(run({"record", split(lines[0], '\t').at(1), "--seconds", "2", "--max-latency", "0.6",
                 "-o", rec},
                &out, 30s),
            0);
  const std::string err = slurp(tmp("run.err"));
  const auto got = takens::sim::read_log(rec);
  // 2 s at 100 Hz from the start, plus the frames the last samples complete and what of the
  // backlog a loaded machine read too late to tell (up to 80 rows seen under stress). Written
  // whole, the backlog the pseudo-terminal and the fake hub hold (about 2 s) would make some 400.
  EXPECT_LE(got.samples(), 320) << err;
  EXPECT_GE(got.samples(), 150) << err;
  EXPECT_GE(summary_count(err, "stale"), 5 * 60) << err;
  EXPECT_EQ(summary_count(err, "samples received"),
            summary_count(err, "written") + summary_count(err, "late") +
                summary_count(err, "unused") + summary_count(err, "overflowed") +
                summary_count(err, "stale") + summary_count(err, "dropped at a closed output"))
      << err;
  std::printf("[ figures  ] recording started after 4 s unread: %d rows in 2 s, %lld stale\n",
              got.samples(), summary_count(err, "stale"));
}

// An MTi that sends FreeAcceleration only (gravity removed, earth frame) is refused within a few
// frames of its first data, not after a second of it: exit 1, the reason on stderr, and no log
// (never one labelled `frame: sensor`). The fake MTi sends 0.5 s of data and then nothing more:
// a refusal that waited for a second of data would come only at the recording's end (20 s).
TEST(LiveCli, AnMtiSendingOnlyFreeAccelerationIsRefusedWithinAFewFrames) {
  Child fake({"fake-device", "--protocol", "xbus", "--sites", "Root", "--free-acceleration",
              "--delay", "1.5", "--seconds", "0.5", "--linger", "30", m5_log()},
             tmp("free_fake.err"));
  const auto lines = fake.lines(1, 10s);
  ASSERT_EQ(lines.size(), 1u) << slurp(tmp("free_fake.err"));
  const std::string rec = tmp("free_rec.csv");
  Child record({"record", split(lines[0], '\t').at(1), "--seconds", "20", "-o", rec},
               tmp("free_rec.err"), tmp("free_rec.out"));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(record.wait(12s), 1) << slurp(tmp("free_rec.err"));
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string err = slurp(tmp("free_rec.err"));
  EXPECT_NE(err.find("sends FreeAcceleration (0x4030: earth frame, gravity removed) and no "
                     "Acceleration"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("no log written"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(rec)) << slurp(rec);
  EXPECT_LT(secs, 10.0) << "refused only at the recording's end";
  std::printf(
      "[ figures  ] FreeAcceleration only: refused after %.1f s (1.5 s of it the fake's "
      "delay)\n",
      secs);
}
