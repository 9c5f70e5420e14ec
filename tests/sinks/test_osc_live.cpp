// SPDX-License-Identifier: Apache-2.0
// `takens anticipate --osc` end to end: a fake suit hub streams the simulated walk, anticipate
// sends every forecast as OSC to a UDP socket of this test on 127.0.0.1, and what arrives must be
// the CSV that the same run printed: one /takens/forecast/<Site> ffff message per site and row,
// equal to the row to float32 and CSV precision, and /takens/score matching the final live score.
// The messages are decoded by liblo (lo_message_deserialise); the socket is the test's own, bound
// to 127.0.0.1, because liblo 0.31's UDP server binds every interface.
#include "data_path.hpp"

#include <gtest/gtest.h>
#include <lo/lo.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using namespace std::chrono_literals;

namespace {

std::string tmp(const std::string& name) {
  return testing::TempDir() + "osc_" + std::to_string(getpid()) + "_" + name;
}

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
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  bool done_ = false;
};

struct OscMessage {
  std::string path, types;
  std::vector<float> f;
  std::vector<int> i;
  std::vector<std::string> s;
};

}  // namespace

TEST(OscLive, TheMessagesAreTheCsvOfTheSameRun) {
  // The receiver: UDP on 127.0.0.1, any free port.
  const int sock = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  ASSERT_EQ(bind(sock, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  getsockname(sock, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  std::vector<OscMessage> got;
  std::size_t undecodable = 0;
  std::atomic<bool> stop{false};
  std::thread receiver([&] {
    std::vector<char> buf(65536);
    while (!stop) {
      pollfd p{sock, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = recv(sock, buf.data(), buf.size(), 0);
      if (n <= 0) continue;
      int err = 0;
      lo_message m = lo_message_deserialise(buf.data(), static_cast<std::size_t>(n), &err);
      if (!m) {
        ++undecodable;
        continue;
      }
      OscMessage o;
      o.path = lo_get_path(buf.data(), static_cast<ssize_t>(n));
      o.types = lo_message_get_types(m);
      lo_arg** argv = lo_message_get_argv(m);
      for (std::size_t k = 0; k < o.types.size(); ++k) {
        if (o.types[k] == 'f') o.f.push_back(argv[k]->f);
        if (o.types[k] == 'i') o.i.push_back(argv[k]->i);
        if (o.types[k] == 's') o.s.push_back(&argv[k]->s);
      }
      lo_message_free(m);
      got.push_back(std::move(o));
    }
  });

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
  Child ant({"anticipate", cols[1], "--osc", "127.0.0.1:" + std::to_string(port), "--seconds", "3"},
            err, csv);
  ASSERT_EQ(ant.wait(30s), 0) << slurp(err);
  std::this_thread::sleep_for(300ms);  // the last datagrams
  stop = true;
  receiver.join();
  close(sock);

  const auto rows = split(slurp(csv), '\n');
  ASSERT_GE(rows.size(), 100u) << slurp(err);
  const auto head = split(rows[0], ',');
  std::vector<std::string> sites;
  for (std::size_t k = 5; k + 2 < head.size(); k += 3)
    sites.push_back(head[k].substr(0, head[k].size() - 3));
  ASSERT_EQ(sites,
            (std::vector<std::string>{"RightHand", "LeftHand", "RightFoot", "LeftFoot", "Root"}));
  EXPECT_EQ(undecodable, 0u);

  // Forecast messages by site, in order of arrival (UDP on loopback keeps the order).
  std::map<std::string, std::vector<const OscMessage*>> by_site;
  std::vector<const OscMessage*> scores;
  std::size_t devices_up = 0;
  for (const auto& m : got) {
    if (m.path.rfind("/takens/forecast/", 0) == 0) {
      EXPECT_EQ(m.types, "ffff") << m.path;
      by_site[m.path.substr(17)].push_back(&m);
    } else if (m.path == "/takens/score") {
      EXPECT_EQ(m.types, "fff");
      scores.push_back(&m);
    } else if (m.path == "/takens/device") {
      EXPECT_EQ(m.types, "si");
      EXPECT_EQ(m.s.at(0), cols[1]);
      devices_up += m.i.at(0) == 1 ? 1 : 0;
    } else {
      ADD_FAILURE() << "unexpected OSC address " << m.path;
    }
  }
  EXPECT_EQ(devices_up, 1u);
  ASSERT_EQ(by_site.size(), sites.size());
  double worst = 0;
  for (std::size_t s = 0; s < sites.size(); ++s) {
    const auto& ms = by_site[sites[s]];
    ASSERT_EQ(ms.size(), rows.size() - 1) << sites[s] << ": one message per CSV row";
    for (std::size_t r = 1; r < rows.size(); ++r) {
      const auto c = split(rows[r], ',');
      const OscMessage& m = *ms[r - 1];
      EXPECT_NEAR(m.f[0], std::stod(c[1]), 1e-4) << "t of row " << r;
      for (int ax = 0; ax < 3; ++ax) {
        const double want = std::stod(c[5 + 3 * s + static_cast<std::size_t>(ax)]);
        const double diff =
            std::abs(static_cast<double>(m.f[static_cast<std::size_t>(1 + ax)]) - want);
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
  EXPECT_NEAR(scores.back()->f[1], model, 1e-3 * model);
  EXPECT_NEAR(scores.back()->f[2], hold, 1e-3 * hold);
  EXPECT_NE(e.find("OSC: " + std::to_string(got.size()) + " messages sent, 0 failed"),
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
