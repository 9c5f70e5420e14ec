// SPDX-License-Identifier: Apache-2.0
// takens fake-device: a log streamed as a WitMotion, Xsens (Xbus) or suit-hub device would send
// it, through pseudo-terminals, at the log's rate: what `record` and `anticipate` run against
// without hardware. The encoding and the ports are drivers::FakeDevice (fake_device.hpp); this
// reads the log, keeps its time, and announces each pseudo-terminal on its own stdout line,
// "PATH<TAB>SPEC" (SPEC is what record/anticipate take), flushed before the first byte is sent
// (the first line's first field is the first path), and in the runtime directory for
// `takens devices`.
#include "commands.hpp"
#include "live.hpp"
#include "sites.hpp"

#include "takens/drivers/fake_device.hpp"
#include "takens/drivers/proto/suit.hpp"
#include "takens/sim/log.hpp"

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

namespace takens::cli {
namespace {

namespace td = takens::drivers;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

// --speed: a 100 Hz log at 1000 times is 100,000 rows/s, beyond what a pseudo-terminal carries.
constexpr double kMaxSpeed = 1000;
// --delay and --linger: an hour is more than any reader needs to open or drain a terminal.
constexpr double kMaxWaitS = 3600;

struct FakeArgs {
  std::string protocol;
  std::string log;
  bool loop = false;
  double speed = 1.0;
  std::string link;
  std::string sites;
  int batch = 1;
  double seconds = 0;
  double linger = 0.5;
  double delay = 0;
  std::string hub_serial = "FAKE0001";
  std::string device_id = "03F00001";
  bool free_acceleration = false;
};

// The directory where running fake devices announce themselves to `takens devices`.
fs::path runtime_dir() {
  if (const char* d = std::getenv("TAKENS_RUNTIME_DIR"); d && *d) return d;
  if (const char* d = std::getenv("XDG_RUNTIME_DIR"); d && *d) return d;
  return fs::temp_directory_path();
}

}  // namespace

void add_fake_device_command(CLI::App& app) {
  auto a = std::make_shared<FakeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "fake-device",
      "Stream a log through pseudo-terminals as a WitMotion, Xsens or suit-hub device would");
  cmd->add_option("LOG", a->log, "the log to stream")->required();
  cmd->add_option("--protocol", a->protocol, "witmotion, xbus or suit")
      ->required()
      ->check(CLI::IsMember({"witmotion", "xbus", "suit"}));
  cmd->add_flag("--loop", a->loop, "start over at the end (the device clock keeps counting)");
  cmd->add_option("--speed", a->speed, "play faster (2) or slower (0.5) than the log's time")
      ->check(number_in(0, kMaxSpeed, "times the log's speed", true))
      ->capture_default_str();
  cmd->add_option("--link", a->link,
                  "also make this symbolic link to the pseudo-terminal (PATH-<site> for each "
                  "site when there are several), so that a restarted fake device keeps its path");
  cmd->add_option("--sites", a->sites, "the sites to stream (M1/M5/M17 or names); default all");
  cmd->add_option("--batch", a->batch, "suit: samples per batch")
      ->check(number_in(1, static_cast<double>(drivers::suit::kMaxSamples), "samples"))
      ->capture_default_str();
  cmd->add_option("--hub-serial", a->hub_serial, "suit: the serial number the hub's Identity gives")
      ->capture_default_str();
  cmd->add_option("--device-id", a->device_id,
                  "xbus: the DeviceID (hex) the first port answers to ReqDID (port p: + p)")
      ->check([](const std::string& v) {
        const bool hex = !v.empty() && v.size() <= 8 &&
                         v.find_first_not_of("0123456789abcdefABCDEF") == std::string::npos;
        return hex ? std::string() : "expected 1 to 8 hex digits";
      })
      ->capture_default_str();
  cmd->add_flag("--free-acceleration", a->free_acceleration,
                "xbus: send FreeAcceleration (0x4030) in place of Acceleration, as an MTi "
                "configured for it does (a recorder must refuse it)");
  cmd->add_option("--seconds", a->seconds,
                  "stop after this long (0: at the log's end, or never "
                  "with --loop)")
      ->check(number_in(0, kMaxRunSeconds, "seconds"));
  cmd->add_option("--delay", a->delay,
                  "seconds between announcing the terminals and the first "
                  "sample (time for a reader to open them)")
      ->check(number_in(0, kMaxWaitS, "seconds"));
  cmd->add_option("--linger", a->linger, "seconds to keep the terminals open after the last byte")
      ->check(number_in(0, kMaxWaitS, "seconds"))
      ->capture_default_str();
  cmd->callback([a] {
    install_stop_signals();
    if (a->free_acceleration && a->protocol != "xbus")
      throw UsageError("--free-acceleration is an Xbus output (--protocol xbus)");
    auto reader = std::make_unique<sim::LogReader>(a->log);
    const sim::LogHeader header = reader->header();
    std::vector<std::size_t> chosen;
    if (a->sites.empty()) {
      for (std::size_t s = 0; s < header.sites.size(); ++s) chosen.push_back(s);
    } else {
      for (const auto& name : parse_sites(a->sites)) {
        auto it = std::find(header.sites.begin(), header.sites.end(), name);
        if (it == header.sites.end())
          throw sim::Failure("--sites: '" + name + "' is not in " + a->log);
        chosen.push_back(static_cast<std::size_t>(it - header.sites.begin()));
      }
    }
    const double rate = header.rate_hz;
    const auto period_us = static_cast<std::uint64_t>(std::llround(1e6 / rate / a->speed));
    td::FakeDeviceSettings fs_;
    fs_.protocol = a->protocol == "witmotion" ? td::Protocol::kWitmotion
                   : a->protocol == "xbus"    ? td::Protocol::kXbus
                                              : td::Protocol::kSuit;
    for (std::size_t s : chosen) fs_.sites.push_back(header.sites[s]);
    fs_.batch = a->batch;
    fs_.hub_serial = a->hub_serial;
    fs_.xbus_device_id = static_cast<std::uint32_t>(std::stoul(a->device_id, nullptr, 16));
    fs_.sample_period_us = static_cast<std::uint32_t>(period_us);
    fs_.xbus_free_acceleration = a->free_acceleration;
    auto dev = td::FakeDevice::open(fs_, a->link);
    if (!dev) throw sim::Failure(dev.error().message);
    td::FakeDevice& fake = *dev;
    // Announce: the links and the runtime entry are made (so a reader of the spec finds them, and
    // `devices` lists them), then the lines, flushed (stdout to a pipe holds them until then).
    const fs::path reg = runtime_dir() / ("takens-fake-" + std::to_string(getpid()) + ".txt");
    std::ofstream regf(reg);
    for (std::size_t p = 0; p < fake.ports(); ++p) {
      std::printf("%s\t%s\n", fake.port_path(p).c_str(), fake.port_spec(p).c_str());
      if (regf)
        regf << fake.port_spec(p) << "\tfake " << a->protocol << " device streaming " << a->log
             << "\n";
    }
    regf.close();
    std::fflush(stdout);

    auto service = [&] {
      if (auto r = fake.service(); !r) throw sim::Failure(r.error().message);
    };
    std::int64_t rows = 0;
    double loop_offset_s = 0, t_first = 0, t_last = 0;
    bool have_first = false;
    sim::LogRow row;
    std::vector<std::array<double, 3>> accel(chosen.size());
    std::unique_ptr<bool[]> present(new bool[chosen.size()]);
    service();
    for (int i = 0; i < static_cast<int>(a->delay * 100) && !stop_requested(); ++i) {
      std::this_thread::sleep_for(10ms);
      service();  // answers configuration requests meanwhile
    }
    const auto start = std::chrono::steady_clock::now();
    while (!stop_requested()) {
      if (!reader->next(row)) {
        if (!a->loop || rows == 0) break;
        loop_offset_s += t_last - t_first + 1.0 / rate;
        reader = std::make_unique<sim::LogReader>(a->log);
        continue;
      }
      if (!have_first) {
        t_first = row.t_s;
        have_first = true;
      }
      t_last = row.t_s;
      const double t = (row.t_s - t_first + loop_offset_s) / a->speed;  // device clock, s
      if (a->seconds > 0 && t > a->seconds) break;
      const auto device_us = static_cast<std::uint64_t>(std::llround(t * 1e6));
      std::this_thread::sleep_until(start + std::chrono::microseconds(device_us));
      ++rows;
      for (std::size_t s = 0; s < chosen.size(); ++s) {
        const auto site = static_cast<Eigen::Index>(chosen[s]);
        present[s] = row.present(site);
        for (Eigen::Index ax = 0; ax < 3; ++ax)
          accel[s][static_cast<std::size_t>(ax)] = row.accel(3 * site + ax);
      }
      fake.row(device_us, accel, std::span<const bool>(present.get(), chosen.size()));
      service();
    }
    service();
    for (int i = 0; i < static_cast<int>(a->linger * 100) && !stop_requested(); ++i)
      std::this_thread::sleep_for(10ms);
    fake.close();
    std::error_code ec;
    fs::remove(reg, ec);
    const std::uint64_t short_writes = fake.short_writes();
    if (!quiet())
      std::fprintf(
          stderr, "takens: fake %s device: sent %lld rows of %zu sites%s\n", a->protocol.c_str(),
          static_cast<long long>(rows), chosen.size(),
          short_writes
              ? (", " + std::to_string(short_writes) + " writes cut short (nobody reading)").c_str()
              : "");
  });
}

}  // namespace takens::cli
