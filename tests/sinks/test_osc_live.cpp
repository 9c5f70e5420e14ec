// SPDX-License-Identifier: Apache-2.0
// `takens anticipate --osc` end to end: a fake suit hub streams the simulated walk, anticipate
// sends every forecast as OSC to a UDP socket of this test on 127.0.0.1, and what arrives must be
// the CSV that the same run printed: one bundle per row, with /takens/frame, and per site
// /takens/measured/<Site> and /takens/forecast/<Site> (dfff) equal to the row to float32 and CSV
// precision, /takens/score matching the final live score, and /takens/status for the device.
// The bundles are split here and their messages decoded by liblo (lo_message_deserialise); the
// socket is the test's own, bound to 127.0.0.1, because liblo 0.31's UDP server binds every
// interface. (osc_bundle_test.py reads the same with python3-liblo.)
#include "data_path.hpp"
#include "temp_files.hpp"

#include <gtest/gtest.h>
#include <lo/lo.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

using namespace std::chrono_literals;

namespace {

std::string tmp_prefix() {
  return takens::test::temp_prefix("osc");
}
std::string tmp(const std::string& name) {
  return testing::TempDir() + tmp_prefix() + name;
}
[[maybe_unused]] testing::Environment* const kRemoveTemporaries =
    testing::AddGlobalTestEnvironment(new takens::test::RemoveTemporariesOnSuccess(tmp_prefix()));

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, sep);) out.push_back(item);
  return out;
}

// `takens ARGS` with stdout to out_file (or a pipe when empty) and stderr to err_file; killed
// when it outlives the test.
class Child {
 public:
  Child(std::vector<std::string> args, const std::string& err_file, const std::string& out_file) {
    int fds[2] = {-1, -1};
    if (out_file.empty() && pipe(fds) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      const int o =
          out_file.empty() ? fds[1] : open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(o, 1);
      const int e = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(e, 2);
      std::vector<char*> argv;
      std::string bin = TAKENS_BIN;
      argv.push_back(bin.data());
      for (auto& a : args) argv.push_back(a.data());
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
    if (pid_ > 0 && !done_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  std::string line(std::chrono::milliseconds timeout) {
    std::string s;
    char c = 0;
    pollfd p{out_, POLLIN, 0};
    while (out_ >= 0 && poll(&p, 1, static_cast<int>(timeout.count())) > 0 &&
           read(out_, &c, 1) == 1 && c != '\n')
      s += c;
    return s;
  }
  int wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int st = 0;
    while (std::chrono::steady_clock::now() < deadline)
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        done_ = true;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      } else {
        std::this_thread::sleep_for(10ms);
      }
    return -1;
  }
  void signal(int sig) {
    if (pid_ > 0 && !done_) kill(pid_, sig);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  bool done_ = false;
};

// Waits up to `timeout` for `done()`; whether it came.
template <typename Done>
bool wait_for(const Done& done, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

// The lines in a file so far.
std::size_t lines_in(const std::string& path) {
  const std::string text = slurp(path);
  return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
}

// anticipate, its CSV into a file, run until the file holds `lines` lines and then stopped as
// Ctrl-C stops it: the count, not a duration, decides how many forecasts it makes, so a loaded
// machine makes it take longer, not give less. Its exit status (-1: not ended in time).
int anticipate_until_lines(Child& ant, const std::string& csv, std::size_t lines,
                           std::chrono::milliseconds timeout = 60s) {
  const bool reached = wait_for([&] { return lines_in(csv) >= lines; }, timeout);
  ant.signal(SIGINT);
  int st = ant.wait(20s);
  if (st == -1) {  // not ended: killed, so that nothing waits on its streams
    ant.signal(SIGKILL);
    ant.wait(5s);
  }
  EXPECT_TRUE(reached) << lines_in(csv) << " lines of " << lines;
  return reached ? st : -1;
}

// The datagrams anticipate says it sent ("OSC: N bundles and messages sent"); -1 if not said.
long sent_datagrams(const std::string& err) {
  const auto p = err.rfind(" bundles and messages sent");
  if (p == std::string::npos || p == 0) return -1;
  const auto b = err.rfind(' ', p - 1);
  return b == std::string::npos ? -1 : std::atol(err.c_str() + b + 1);
}

// One OSC message: its numbers in order (float32, double, int32, int64 alike), its strings,
// and the bundle it came in (-1: none) with that bundle's timetag.
struct OscMessage {
  std::string path, types;
  std::vector<double> v;
  std::vector<std::string> s;
  long bundle = -1;
  std::uint32_t tt_sec = 0, tt_frac = 0;
};

std::uint32_t be32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return std::uint32_t{u[0]} << 24 | std::uint32_t{u[1]} << 16 | std::uint32_t{u[2]} << 8 | u[3];
}

// Decodes one datagram (a message, or a bundle of messages: "#bundle", the timetag, then each
// element's size and bytes) with liblo's message decoder; false when any part is not OSC.
bool decode(const char* data, std::size_t n, long bundle, std::vector<OscMessage>& out) {
  if (n >= 16 && std::memcmp(data, "#bundle", 8) == 0) {
    const std::uint32_t sec = be32(data + 8), frac = be32(data + 12);
    for (std::size_t at = 16; at < n;) {
      if (at + 4 > n) return false;
      const std::size_t size = be32(data + at);
      if (at + 4 + size > n) return false;
      const std::size_t first = out.size();
      if (!decode(data + at + 4, size, bundle, out)) return false;
      for (std::size_t k = first; k < out.size(); ++k) {
        out[k].tt_sec = sec;
        out[k].tt_frac = frac;
      }
      at += 4 + size;
    }
    return true;
  }
  int err = 0;
  lo_message m = lo_message_deserialise(const_cast<char*>(data), n, &err);
  if (!m) return false;
  OscMessage o;
  o.path = lo_get_path(const_cast<char*>(data), static_cast<ssize_t>(n));
  o.types = lo_message_get_types(m);
  o.bundle = bundle;
  lo_arg** argv = lo_message_get_argv(m);
  for (std::size_t k = 0; k < o.types.size(); ++k) {
    if (o.types[k] == 'f') o.v.push_back(argv[k]->f);
    if (o.types[k] == 'd') o.v.push_back(argv[k]->d);
    if (o.types[k] == 'i') o.v.push_back(argv[k]->i);
    if (o.types[k] == 'h') o.v.push_back(static_cast<double>(argv[k]->h));
    if (o.types[k] == 's') o.s.push_back(&argv[k]->s);
  }
  lo_message_free(m);
  out.push_back(std::move(o));
  return true;
}

// OSC datagrams to a UDP socket on 127.0.0.1 (any free port), decoded on a thread of their own
// until stop(). (The socket is the test's own: liblo 0.31's UDP server binds every interface.)
class OscReceiver {
 public:
  OscReceiver() {
    sock_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (bind(sock_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) return;
    socklen_t len = sizeof a;
    getsockname(sock_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] {
      std::vector<char> buf(65536);
      long datagrams = 0;
      while (!stop_) {
        pollfd p{sock_, POLLIN, 0};
        if (poll(&p, 1, 50) <= 0) continue;
        const ssize_t n = recv(sock_, buf.data(), buf.size(), 0);
        if (n <= 0) continue;
        const bool bundle = n >= 8 && std::memcmp(buf.data(), "#bundle", 8) == 0;
        if (bundle) ++bundles_;
        if (!decode(buf.data(), static_cast<std::size_t>(n), bundle ? datagrams : -1, got_))
          ++undecodable_;
        ++datagrams;
        datagrams_ = datagrams;
      }
    });
  }
  ~OscReceiver() {
    stop();
    if (sock_ >= 0) close(sock_);
  }
  OscReceiver(const OscReceiver&) = delete;
  OscReceiver& operator=(const OscReceiver&) = delete;
  int port() const { return port_; }
  // Stops reading; the messages are then got().
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  const std::vector<OscMessage>& got() const { return got_; }
  std::size_t undecodable() const { return undecodable_; }
  std::size_t bundles() const { return bundles_; }
  // Datagrams received so far (read while the receiver runs).
  long datagrams() const { return datagrams_; }
  // Waits up to `timeout` for `n` datagrams in all; whether they came.
  bool wait_for_datagrams(long n, std::chrono::milliseconds timeout) const {
    return n >= 0 && wait_for([&] { return datagrams_ >= n; }, timeout);
  }

 private:
  int sock_ = -1, port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::vector<OscMessage> got_;
  std::atomic<std::size_t> undecodable_{0}, bundles_{0};
  std::atomic<long> datagrams_{0};
};

}  // namespace

TEST(OscLive, TheMessagesAreTheCsvOfTheSameRun) {
  OscReceiver osc;
  ASSERT_GT(osc.port(), 0);
  const int port = osc.port();

  const std::string log = tmp("walk.csv");
  {
    Child sim(
        {"simulate", (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string(),
         "--sites", "M5", "--rate", "100", "--lowpass", "10", "-o", log},
        tmp("sim.err"), tmp("sim.out"));
    ASSERT_EQ(sim.wait(30s), 0) << slurp(tmp("sim.err"));
  }
  Child fake({"fake-device", "--protocol", "suit", "--loop", log}, tmp("fake.err"), "");
  const auto cols = split(fake.line(10s), '\t');
  ASSERT_EQ(cols.size(), 2u) << slurp(tmp("fake.err"));
  const std::string csv = tmp("ant.csv"), err = tmp("ant.err");
  // Until 200 forecasts are out (after the context's 1 s of warm-up at 100 Hz).
  Child ant(
      {"anticipate", cols[1], "--osc", "127.0.0.1:" + std::to_string(port), "--max-latency", "1"},
      err, csv);
  ASSERT_EQ(anticipate_until_lines(ant, csv, 201), 0) << slurp(err);
  // Every datagram sent has come (UDP on loopback loses none while the receiver keeps up).
  EXPECT_TRUE(osc.wait_for_datagrams(sent_datagrams(slurp(err)), 10s))
      << osc.datagrams() << " datagrams received: " << slurp(err);
  osc.stop();
  const auto& got = osc.got();

  const auto rows = split(slurp(csv), '\n');
  ASSERT_GE(rows.size(), 201u) << slurp(err);
  const auto head = split(rows[0], ',');
  std::vector<std::string> sites;
  for (std::size_t k = 5; k + 2 < head.size(); k += 3)
    sites.push_back(head[k].substr(0, head[k].size() - 3));
  ASSERT_EQ(sites,
            (std::vector<std::string>{"RightHand", "LeftHand", "RightFoot", "LeftFoot", "Root"}));
  EXPECT_EQ(osc.undecodable(), 0u);
  // One bundle per forecast (CSV row).
  EXPECT_EQ(osc.bundles(), rows.size() - 1);

  // Forecast messages by site, in order of arrival (UDP on loopback keeps the order); each in a
  // bundle after its frame's /takens/frame, beside the measured values.
  std::map<std::string, std::vector<const OscMessage*>> by_site, measured_by_site;
  std::vector<const OscMessage*> scores;
  std::size_t devices_up = 0, connected = 0, frames = 0;
  for (const auto& m : got) {
    const bool bundled = m.path != "/takens/device" && m.path != "/takens/status";
    EXPECT_EQ(m.bundle >= 0, bundled) << m.path;
    if (m.path == "/takens/frame") {
      EXPECT_EQ(m.types, "hd");
      ++frames;
    } else if (m.path.rfind("/takens/forecast/", 0) == 0) {
      EXPECT_EQ(m.types, "dfff") << m.path;
      by_site[m.path.substr(17)].push_back(&m);
    } else if (m.path.rfind("/takens/measured/", 0) == 0) {
      EXPECT_EQ(m.types, "dfff") << m.path;
      measured_by_site[m.path.substr(17)].push_back(&m);
    } else if (m.path == "/takens/score") {
      EXPECT_EQ(m.types, "dff");
      scores.push_back(&m);
    } else if (m.path == "/takens/device") {
      EXPECT_EQ(m.types, "si");
      EXPECT_EQ(m.s.at(0), cols[1]);
      devices_up += m.v.at(0) == 1 ? 1 : 0;
    } else if (m.path == "/takens/status") {
      EXPECT_EQ(m.types, "ss");
      connected += m.s.at(0) == "connected" && m.s.at(1) == cols[1] ? 1 : 0;
    } else {
      ADD_FAILURE() << "unexpected OSC address " << m.path;
    }
  }
  EXPECT_EQ(devices_up, 1u);
  EXPECT_EQ(connected, 1u);
  EXPECT_EQ(frames, rows.size() - 1);
  ASSERT_EQ(by_site.size(), sites.size());
  double worst = 0;
  for (std::size_t s = 0; s < sites.size(); ++s) {
    const auto& ms = by_site[sites[s]];
    ASSERT_EQ(ms.size(), rows.size() - 1) << sites[s] << ": one message per CSV row";
    for (std::size_t r = 1; r < rows.size(); ++r) {
      const auto c = split(rows[r], ',');
      const OscMessage& m = *ms[r - 1];
      EXPECT_NEAR(m.v[0], std::stod(c[1]), 1e-4) << "t of row " << r;
      EXPECT_NEAR(measured_by_site[sites[s]].at(r - 1)->v[0], std::stod(c[0]), 1e-4);
      for (int ax = 0; ax < 3; ++ax) {
        const double want = std::stod(c[5 + 3 * s + static_cast<std::size_t>(ax)]);
        const double diff = std::abs(m.v[static_cast<std::size_t>(1 + ax)] - want);
        worst = std::max(worst, diff / std::max(1.0, std::abs(want)));
        // CSV: 6 significant digits; OSC: float32.
        EXPECT_LE(diff, 1e-5 * std::abs(want) + 1e-6) << sites[s] << " row " << r;
      }
    }
  }
  std::printf("[ figures  ] %zu CSV rows, %zu OSC messages; worst relative difference %.2g\n",
              rows.size() - 1, got.size(), worst);
  // The score: once a forecast is scored (20 frames after the first), each row; the last equals
  // the live score printed at the end ("adaptive DMDd X, zero-order hold Y", %.4g: the default).
  ASSERT_GE(scores.size(), rows.size() - 1 - 25);
  EXPECT_LE(scores.size(), rows.size() - 1);
  const std::string e = slurp(err);
  const auto p = e.find("adaptive DMDd "), q = e.find("zero-order hold ", p);
  ASSERT_NE(q, std::string::npos) << e;
  const double model = std::stod(e.substr(p + 14)), hold = std::stod(e.substr(q + 16));
  EXPECT_NEAR(scores.back()->v[1], model, 1e-3 * model);
  EXPECT_NEAR(scores.back()->v[2], hold, 1e-3 * hold);
  std::size_t datagrams = osc.bundles();
  for (const auto& m : got) datagrams += m.bundle < 0 ? 1 : 0;
  EXPECT_NE(e.find("OSC: " + std::to_string(datagrams) + " bundles and messages sent, 0 failed"),
            std::string::npos)
      << e;
}

TEST(OscLive, BadAddressesAreClearErrors) {
  const std::string log = tmp("walk2.csv");
  {
    Child sim(
        {"simulate", (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string(),
         "--sites", "M5", "--rate", "100", "--lowpass", "10", "-o", log},
        tmp("sim2.err"), tmp("sim2.out"));
    ASSERT_EQ(sim.wait(30s), 0) << slurp(tmp("sim2.err"));
  }
  Child fake({"fake-device", "--protocol", "suit", "--loop", log}, tmp("fake2.err"), "");
  const auto cols = split(fake.line(10s), '\t');
  ASSERT_EQ(cols.size(), 2u) << slurp(tmp("fake2.err"));
  // A port this test holds on 127.0.0.1.
  const int sock = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  ASSERT_EQ(bind(sock, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(listen(sock, 1), 0);
  socklen_t len = sizeof a;
  getsockname(sock, reinterpret_cast<sockaddr*>(&a), &len);
  const std::string held = "127.0.0.1:" + std::to_string(ntohs(a.sin_port));
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--serve", "8080"}, "'8080': expected HOST:PORT (no port)"},
      {{"--serve", ":8080"}, "no host; 127.0.0.1 is this machine only"},
      {{"--osc", "127.0.0.1:http"}, "'127.0.0.1:http': expected HOST:PORT"},
      {{"--serve", held}, held + ": cannot listen: Address already in use"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = {"anticipate", cols[1], "--seconds", "1"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    Child ant(args, tmp("bad.err"), tmp("bad.out"));
    EXPECT_EQ(ant.wait(20s), 1) << c.args[1];
    EXPECT_NE(slurp(tmp("bad.err")).find(c.message), std::string::npos)
        << c.args[1] << ": " << slurp(tmp("bad.err"));
  }
  close(sock);
}

namespace {

// The port of the live view from anticipate's stderr ("live view at http://127.0.0.1:PORT/"),
// waiting up to `timeout` for the line; 0 when it does not come.
int live_view_port(const std::string& err_file, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const std::string mark = "live view at http://127.0.0.1:";
  while (std::chrono::steady_clock::now() < deadline) {
    const std::string e = slurp(err_file);
    if (const auto p = e.find(mark);
        p != std::string::npos && e.find('/', p + mark.size()) != std::string::npos)
      return std::atoi(e.c_str() + p + mark.size());
    std::this_thread::sleep_for(20ms);
  }
  return 0;
}

// GET /events on 127.0.0.1:port, read until the server closes the stream or `timeout`: the
// JSON of every `data:` line.
std::vector<std::string> read_events(int port, std::chrono::milliseconds timeout) {
  std::vector<std::string> events;
  const int s = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  if (connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(s);
    return events;
  }
  const std::string req = "GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  if (write(s, req.data(), req.size()) != static_cast<ssize_t>(req.size())) {
    close(s);
    return events;
  }
  std::string buf;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  char b[8192];
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{s, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = read(s, b, sizeof b);
    if (n <= 0) break;
    buf.append(b, static_cast<std::size_t>(n));
  }
  close(s);
  for (std::size_t at = buf.find("data: "); at != std::string::npos;
       at = buf.find("data: ", at + 1)) {
    const auto nl = buf.find('\n', at);
    if (nl == std::string::npos) break;
    events.push_back(buf.substr(at + 6, nl - at - 6));
  }
  return events;
}

}  // namespace

// `anticipate --prior`: a prior trained (`takens train`) on the simulated walk, the fake suit
// hub streaming the same walk; the page's events and OSC say which expert the gate trusts, per
// site and over every site, at the horizon forecast: three shares summing to 1, the same in
// both, and the final shares on stderr equal to the last ones sent.
TEST(OscLive, MethodPriorShowsWhichExpertTheGateTrusts) {
  const std::string log = tmp("walk3.csv"), prior = tmp("walk3.prior");
  {
    Child sim(
        {"simulate", (takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh").string(),
         "--sites", "M5", "--rate", "100", "--lowpass", "10", "-o", log},
        tmp("sim3.err"), tmp("sim3.out"));
    ASSERT_EQ(sim.wait(30s), 0) << slurp(tmp("sim3.err"));
    // 2.8 s of walk: a short window and horizon (60 features, 250 origins).
    Child train({"train", log, "--window", "0.05", "--horizon", "0.3", "-o", prior},
                tmp("train3.err"), tmp("train3.out"));
    ASSERT_EQ(train.wait(60s), 0) << slurp(tmp("train3.err"));
  }
  Child fake({"fake-device", "--protocol", "suit", "--loop", log}, tmp("fake3.err"), "");
  const auto cols = split(fake.line(10s), '\t');
  ASSERT_EQ(cols.size(), 2u) << slurp(tmp("fake3.err"));
  OscReceiver osc;
  ASSERT_GT(osc.port(), 0);
  const std::string csv = tmp("ant3.csv"), err = tmp("ant3.err");
  // Until 200 forecasts are out, as TheMessagesAreTheCsvOfTheSameRun; the page's events are
  // read meanwhile, until anticipate ends and closes their stream.
  Child ant({"anticipate", cols[1], "--prior", prior, "--horizon", "20", "--serve", "127.0.0.1:0",
             "--osc", "127.0.0.1:" + std::to_string(osc.port()), "--max-latency", "1"},
            err, csv);
  const int port = live_view_port(err, 10s);
  ASSERT_GT(port, 0) << slurp(err);
  auto reading = std::async(std::launch::async, [port] { return read_events(port, 90s); });
  const int status = anticipate_until_lines(ant, csv, 201);
  const auto events = reading.get();
  ASSERT_EQ(status, 0) << slurp(err);
  EXPECT_TRUE(osc.wait_for_datagrams(sent_datagrams(slurp(err)), 10s))
      << osc.datagrams() << " datagrams received: " << slurp(err);
  osc.stop();
  const std::string e = slurp(err);

  const std::vector<std::string> sites = {"RightHand", "LeftHand", "RightFoot", "LeftFoot", "Root"};
  const std::vector<std::string> experts = {"prior", "adaptive", "hold"};
  std::size_t forecasts = 0, moved = 0;
  std::vector<double> last_all;
  for (const auto& text : events) {
    const auto j = nlohmann::json::parse(text);
    if (j["type"] != "forecast") continue;
    ++forecasts;
    EXPECT_EQ(j["score"]["method"], "prior, gated");
    ASSERT_TRUE(j.contains("gate")) << text;
    EXPECT_EQ(j["gate"]["horizon_frames"], 20);
    EXPECT_EQ(j["gate"]["experts"], experts);
    std::vector<std::string> keys = sites;
    keys.push_back("all");
    for (const auto& site : keys) {
      const auto& shares = j["gate"]["trust"][site];
      ASSERT_TRUE(shares.is_object()) << site << ": " << text;
      double sum = 0;
      for (const auto& x : experts) {
        ASSERT_TRUE(shares[x].is_number()) << site << " " << x << ": " << text;
        const double w = shares[x];
        EXPECT_GE(w, 0.0);
        EXPECT_LE(w, 1.0);
        sum += w;
      }
      EXPECT_NEAR(sum, 1.0, 1e-9) << site;
    }
    last_all.clear();
    for (const auto& x : experts) last_all.push_back(j["gate"]["trust"]["all"][x]);
    // Once errors are known the shares are no longer a third each.
    moved += std::abs(last_all[0] - 1.0 / 3) > 1e-3 ? 1 : 0;
  }
  ASSERT_GE(forecasts, 100u) << e;
  EXPECT_GT(moved, forecasts / 2) << "the gate never weighed its experts by their errors";

  // OSC: per forecast one /takens/trust/<Site> per site and one /takens/trust, each t_s and the
  // three shares (float32).
  EXPECT_EQ(osc.undecodable(), 0u);
  std::map<std::string, std::size_t> trust_messages;
  const OscMessage* last = nullptr;
  for (const auto& m : osc.got()) {
    if (m.path.rfind("/takens/trust", 0) != 0) continue;
    EXPECT_EQ(m.types, "dfff") << m.path;
    if (m.v.size() != 4) continue;
    ++trust_messages[m.path];
    EXPECT_NEAR(m.v[1] + m.v[2] + m.v[3], 1.0, 1e-5) << m.path;
    if (m.path == "/takens/trust") last = &m;
  }
  const std::size_t rows = split(slurp(csv), '\n').size() - 1;
  EXPECT_EQ(trust_messages["/takens/trust"], rows);
  for (const auto& site : sites) EXPECT_EQ(trust_messages["/takens/trust/" + site], rows) << site;
  ASSERT_NE(last, nullptr);
  // The shares printed at the end (%.3f) are the last ones sent.
  const auto p = e.find("over every site: prior ");
  ASSERT_NE(p, std::string::npos) << e;
  double prior_w = 0, adaptive_w = 0, hold_w = 0;
  ASSERT_EQ(std::sscanf(e.c_str() + p, "over every site: prior %lf, adaptive %lf, hold %lf",
                        &prior_w, &adaptive_w, &hold_w),
            3)
      << e;
  EXPECT_NEAR(last->v[1], prior_w, 6e-4);
  EXPECT_NEAR(last->v[2], adaptive_w, 6e-4);
  EXPECT_NEAR(last->v[3], hold_w, 6e-4);
  ASSERT_FALSE(last_all.empty());
  EXPECT_NEAR(last_all[0], prior_w, 6e-4);
  std::printf(
      "[ figures  ] method prior live: %zu forecasts; the gate's shares at the end "
      "(h=20): prior %.3f, adaptive %.3f, hold %.3f\n",
      forecasts, prior_w, adaptive_w, hold_w);
}
