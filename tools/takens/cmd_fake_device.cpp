// takens fake-device: a log streamed as a WitMotion, Xsens (Xbus) or suit-hub device would send
// it, through pseudo-terminals, at the log's rate: what `record` and `anticipate` run against
// without hardware.
//
// WitMotion and Xbus sensors carry one site each, so every site of the log gets its own
// pseudo-terminal; a suit hub carries them all on one. Each pseudo-terminal is announced on its
// own stdout line, "PATH<TAB>SPEC" (SPEC is what record/anticipate take), flushed before the
// first byte is sent; the first line's first field is the first path. The device's own clock is
// the log's time (WitMotion: a 0x50 time packet before each 0x51 acceleration packet; Xbus:
// SampleTimeFine and PacketCounter; suit: the batch timestamp), so the host can line samples up
// without transport jitter. A sample missing in the log is not sent (WitMotion, Xbus: the packet
// counter still advances) or flagged missing (suit).
#include "commands.hpp"
#include "live.hpp"
#include "sites.hpp"

#include "takens/drivers/pty.hpp"
#include "takens/drivers/suit.hpp"
#include "takens/drivers/usb.hpp"
#include "takens/drivers/witmotion.hpp"
#include "takens/drivers/xbus.hpp"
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
};

// The directory where running fake devices announce themselves to `takens devices`.
fs::path runtime_dir() {
  if (const char* d = std::getenv("TAKENS_RUNTIME_DIR"); d && *d) return d;
  if (const char* d = std::getenv("XDG_RUNTIME_DIR"); d && *d) return d;
  return fs::temp_directory_path();
}

// A symbolic link `link` -> `target`, replacing what was there (atomically, by rename).
void make_link(const std::string& target, const std::string& link) {
  const std::string tmp = link + ".tmp" + std::to_string(getpid());
  std::error_code ec;
  fs::remove(tmp, ec);
  fs::create_symlink(target, tmp, ec);
  if (ec) throw sim::Error("--link " + link + ": " + ec.message());
  fs::rename(tmp, link, ec);
  if (ec) throw sim::Error("--link " + link + ": " + ec.message());
}

// WitMotion 0x50 time packet: YY MM DD hh mm ss ms(LE), the device clock at `us`.
td::witmotion::PacketBytes witmotion_time(std::uint64_t us) {
  std::uint64_t ms = us / 1000;
  const auto milli = static_cast<std::uint16_t>(ms % 1000);
  ms /= 1000;
  const auto sec = static_cast<std::uint8_t>(ms % 60);
  ms /= 60;
  const auto min = static_cast<std::uint8_t>(ms % 60);
  ms /= 60;
  const auto hour = static_cast<std::uint8_t>(ms % 24);
  const auto day = static_cast<std::uint8_t>(1 + (ms / 24) % 28);
  td::witmotion::PacketBytes p{0x55,
                               0x50,
                               26,
                               1,
                               day,
                               hour,
                               min,
                               sec,
                               static_cast<std::uint8_t>(milli & 0xFF),
                               static_cast<std::uint8_t>(milli >> 8),
                               0};
  p[10] = td::witmotion::checksum(std::span<const std::uint8_t>(p.data(), 10));
  return p;
}

struct Port {
  td::PseudoTerminal pty;
  std::string link;
  std::vector<std::size_t> sites;  // indices into the log's sites
  std::uint16_t counter = 0;       // Xbus packet counter
  std::vector<std::uint8_t> bytes;
  std::uint64_t short_writes = 0;
  td::xbus::Decoder host;  // Xbus: the host's configuration messages
  bool measuring = true;   // Xbus: MTData2 only in measurement mode
};

// An MTi's answers to the configuration sequence: GoToConfig and GoToMeasurement are
// acknowledged (MID + 1, no data), SetOutputConfiguration is answered with OutputConfiguration
// echoing the settings; anything else but a WakeUp ack gets Error 0x42 code 4 (invalid message).
void answer_xbus(Port& p, std::span<const std::uint8_t> in) {
  while (auto m = p.host.next(in)) {
    std::array<std::uint8_t, td::xbus::kMaxMessageSize> out{};
    std::size_t n = 0;
    if (m->is(td::xbus::Mid::kGoToConfig)) {
      p.measuring = false;
      n = td::xbus::encode_message(static_cast<std::uint8_t>(td::xbus::Mid::kGoToConfigAck), {},
                                   out);
    } else if (m->is(td::xbus::Mid::kGoToMeasurement)) {
      p.measuring = true;
      n = td::xbus::encode_message(static_cast<std::uint8_t>(td::xbus::Mid::kGoToMeasurementAck),
                                   {}, out);
    } else if (m->is(td::xbus::Mid::kSetOutputConfiguration)) {
      n = td::xbus::encode_message(static_cast<std::uint8_t>(td::xbus::Mid::kOutputConfiguration),
                                   m->data, out);
    } else {
      const std::uint8_t code = 4;
      n = td::xbus::encode_message(static_cast<std::uint8_t>(td::xbus::Mid::kError),
                                   std::span<const std::uint8_t>(&code, 1), out);
    }
    p.bytes.insert(p.bytes.end(), out.begin(), out.begin() + static_cast<long>(n));
  }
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
      ->capture_default_str();
  cmd->add_option("--link", a->link,
                  "also make this symbolic link to the pseudo-terminal (PATH-<site> for each "
                  "site when there are several), so that a restarted fake device keeps its path");
  cmd->add_option("--sites", a->sites, "the sites to stream (M1/M5/M17 or names); default all");
  cmd->add_option("--batch", a->batch, "suit: samples per batch")->capture_default_str();
  cmd->add_option("--seconds", a->seconds,
                  "stop after this long (0: at the log's end, or never "
                  "with --loop)");
  cmd->add_option("--delay", a->delay,
                  "seconds between announcing the terminals and the first "
                  "sample (time for a reader to open them)");
  cmd->add_option("--linger", a->linger, "seconds to keep the terminals open after the last byte")
      ->capture_default_str();
  cmd->callback([a] {
    live::install_stop_signals();
    const live::Protocol proto = a->protocol == "witmotion" ? live::Protocol::kWitmotion
                                 : a->protocol == "xbus"    ? live::Protocol::kXbus
                                                            : live::Protocol::kSuit;
    if (!(a->speed > 0)) throw sim::Error("--speed must be positive");
    if (a->batch < 1 || a->batch > static_cast<int>(td::suit::kMaxSamples))
      throw sim::Error("--batch: 1 to " + std::to_string(td::suit::kMaxSamples));
    auto reader = std::make_unique<sim::LogReader>(a->log);
    const sim::LogHeader header = reader->header();
    std::vector<std::size_t> chosen;
    if (a->sites.empty()) {
      for (std::size_t s = 0; s < header.sites.size(); ++s) chosen.push_back(s);
    } else {
      for (const auto& name : parse_sites(a->sites)) {
        auto it = std::find(header.sites.begin(), header.sites.end(), name);
        if (it == header.sites.end())
          throw sim::Error("--sites: '" + name + "' is not in " + a->log);
        chosen.push_back(static_cast<std::size_t>(it - header.sites.begin()));
      }
    }
    if (proto == live::Protocol::kSuit && chosen.size() > td::suit::kMaxSensors)
      throw sim::Error("a suit hub carries at most " + std::to_string(td::suit::kMaxSensors) +
                       " sensors");
    // A batch must fit the protocol's payload: 18 bytes + per sensor 7 + 6 per sample.
    if (const std::size_t bytes = 18 + chosen.size() * (7 + 6 * static_cast<std::size_t>(a->batch));
        proto == live::Protocol::kSuit && bytes > td::suit::kMaxPayload)
      throw sim::Error("--batch " + std::to_string(a->batch) + " with " +
                       std::to_string(chosen.size()) + " sensors is a " + std::to_string(bytes) +
                       "-byte suit batch; the protocol's limit is " +
                       std::to_string(td::suit::kMaxPayload) + " (use a smaller --batch)");
    // Suit site ids: the protocol's where the name has one, 32.. for the others.
    std::vector<std::uint8_t> ids;
    std::uint8_t user = 32;
    for (std::size_t s : chosen) {
      std::uint8_t id = live::suit_site_id(header.sites[s]);
      if (id == 0 || std::find(ids.begin(), ids.end(), id) != ids.end()) id = user++;
      ids.push_back(id);
    }

    std::vector<Port> ports;
    const std::size_t n_ports = proto == live::Protocol::kSuit ? 1 : chosen.size();
    for (std::size_t i = 0; i < n_ports; ++i) {
      auto pty = td::PseudoTerminal::open();
      if (!pty) throw sim::Error(pty.error().message);
      Port p{std::move(*pty), {}, {}, 0, {}, 0, {}, true};
      if (proto == live::Protocol::kSuit)
        p.sites = chosen;
      else
        p.sites = {chosen[i]};
      if (!a->link.empty())
        p.link = n_ports == 1 ? a->link : a->link + "-" + header.sites[chosen[i]];
      ports.push_back(std::move(p));
    }
    // Announce: links first (so a reader of the spec finds them), then the lines, flushed.
    const fs::path reg = runtime_dir() / ("takens-fake-" + std::to_string(getpid()) + ".txt");
    std::ofstream regf(reg);
    for (auto& p : ports) {
      if (!p.link.empty()) make_link(p.pty.slave_path(), p.link);
      std::string site;
      for (std::size_t s : p.sites) site += (site.empty() ? "" : ",") + header.sites[s];
      const std::string spec = live::format_spec(
          proto, p.link.empty() ? p.pty.slave_path() : p.link, live::default_baud(proto), site);
      std::printf("%s\t%s\n", p.pty.slave_path().c_str(), spec.c_str());
      if (regf) regf << spec << "\tfake " << a->protocol << " device streaming " << a->log << "\n";
    }
    std::fflush(stdout);
    regf.close();

    const double rate = header.rate_hz;
    const auto period_us = static_cast<std::uint64_t>(std::llround(1e6 / rate / a->speed));
    std::uint16_t sequence = 0;
    const float scale = static_cast<float>(16 * td::witmotion::kStandardGravity_mps2 / 32768);
    if (proto == live::Protocol::kSuit) {
      td::suit::Identity id;
      id.vendor_id = td::kSuitHubVendorId;
      id.product_id = td::kSuitHubProductId;
      id.firmware = {0, 1, 0};
      const char serial[] = "FAKE0001";
      std::copy(serial, serial + 8, id.serial.begin());
      id.sensor_count = static_cast<std::uint8_t>(chosen.size());
      for (std::size_t s = 0; s < chosen.size(); ++s)
        id.sensors[s] = {ids[s], td::suit::SensorKind::kAccelerometer, scale};
      td::suit::Header h;
      h.type = td::suit::MessageType::kIdentity;
      h.sequence = sequence++;
      std::array<std::uint8_t, td::suit::kMaxFrameSize> f{};
      const std::size_t n = td::suit::encode_identity(h, id, f);
      ports[0].bytes.assign(f.begin(), f.begin() + static_cast<long>(n));
    }
    td::suit::SampleBatch batch;
    batch.sample_period_us = static_cast<std::uint32_t>(period_us);
    batch.sensor_count = static_cast<std::uint8_t>(chosen.size());
    std::uint64_t batch_time_us = 0;

    std::int64_t rows = 0;
    double loop_offset_s = 0, t_first = 0, t_last = 0;
    bool have_first = false;
    sim::LogRow row;
    auto flush_ports = [&] {
      for (auto& p : ports) {
        if (p.bytes.empty()) continue;
        auto w = p.pty.write(p.bytes, 20ms);
        if (!w) throw sim::Error(w.error().message);
        if (*w < p.bytes.size()) ++p.short_writes;  // nobody reading: the bytes are lost
        p.bytes.clear();
      }
      for (auto& p : ports) {
        std::array<std::uint8_t, 256> in{};
        auto n = p.pty.read(in, 0ms);
        if (!n || *n == 0) continue;
        // Xbus: the configuration sequence is answered at once; WitMotion's writes (unlock,
        // content, rate) have no answer in the protocol and change nothing here.
        if (proto == live::Protocol::kXbus)
          answer_xbus(p, std::span<const std::uint8_t>(in.data(), *n));
        if (!p.bytes.empty()) {
          auto w = p.pty.write(p.bytes, 20ms);
          if (!w) throw sim::Error(w.error().message);
          p.bytes.clear();
        }
      }
    };
    flush_ports();
    for (int i = 0; i < static_cast<int>(a->delay * 100) && !live::stop_requested(); ++i) {
      std::this_thread::sleep_for(10ms);
      flush_ports();  // answers configuration requests meanwhile
    }
    const auto start = std::chrono::steady_clock::now();
    bool done = false;
    while (!done && !live::stop_requested()) {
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
      for (auto& p : ports) {
        if (proto == live::Protocol::kSuit) {
          const std::size_t k = static_cast<std::size_t>((rows - 1) % a->batch);
          if (k == 0) {
            batch_time_us = device_us;
            for (std::size_t s = 0; s < chosen.size(); ++s) {
              batch.sensors[s] = {};
              batch.sensors[s].site_id = ids[s];
              batch.sensors[s].scale = scale;
            }
          }
          for (std::size_t s = 0; s < chosen.size(); ++s) {
            const auto site = static_cast<Eigen::Index>(chosen[s]);
            if (!row.present(site)) batch.sensors[s].flags |= td::suit::kFlagMissing;
            for (Eigen::Index ax = 0; ax < 3; ++ax) {
              const double v = row.present(site) ? row.accel(3 * site + ax) / scale : 0.0;
              const double c = std::clamp(std::round(v), -32768.0, 32767.0);
              batch.sensors[s].raw[k][static_cast<std::size_t>(ax)] = static_cast<std::int16_t>(c);
              if (c != std::round(v)) batch.sensors[s].flags |= td::suit::kFlagSaturated;
            }
          }
          if (k + 1 == static_cast<std::size_t>(a->batch)) {
            batch.sample_count = static_cast<std::uint8_t>(a->batch);
            td::suit::Header h;
            h.sequence = sequence++;
            h.timestamp_us = batch_time_us;
            std::array<std::uint8_t, td::suit::kMaxFrameSize> f{};
            const std::size_t n = td::suit::encode_batch(h, batch, f);
            p.bytes.insert(p.bytes.end(), f.begin(), f.begin() + static_cast<long>(n));
          }
          continue;
        }
        const auto site = static_cast<Eigen::Index>(p.sites[0]);
        const std::uint16_t counter = p.counter++;
        if (!row.present(site) || !p.measuring) continue;  // lost (Xbus: the counter advanced)
        const std::array<double, 3> v{row.accel(3 * site), row.accel(3 * site + 1),
                                      row.accel(3 * site + 2)};
        if (proto == live::Protocol::kWitmotion) {
          const auto tp = witmotion_time(device_us);
          const auto ap = td::witmotion::encode_acceleration(v, 25.0);
          p.bytes.insert(p.bytes.end(), tp.begin(), tp.end());
          p.bytes.insert(p.bytes.end(), ap.begin(), ap.end());
        } else {
          std::array<std::uint8_t, 64> m{};
          const std::size_t n = td::xbus::encode_mtdata2_acceleration(
              counter, static_cast<std::uint32_t>(device_us / 100), v, m);
          p.bytes.insert(p.bytes.end(), m.begin(), m.begin() + static_cast<long>(n));
        }
      }
      flush_ports();
    }
    flush_ports();
    for (int i = 0; i < static_cast<int>(a->linger * 100) && !live::stop_requested(); ++i)
      std::this_thread::sleep_for(10ms);
    std::uint64_t short_writes = 0;
    std::error_code ec;
    for (auto& p : ports) {
      short_writes += p.short_writes;
      if (!p.link.empty()) fs::remove(p.link, ec);
    }
    fs::remove(reg, ec);
    std::fprintf(
        stderr, "takens: fake %s device: sent %lld rows of %zu sites%s\n", a->protocol.c_str(),
        static_cast<long long>(rows), chosen.size(),
        short_writes
            ? (", " + std::to_string(short_writes) + " writes cut short (nobody reading)").c_str()
            : "");
  });
}

}  // namespace takens::cli
