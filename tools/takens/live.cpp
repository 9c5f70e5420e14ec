// Live devices: specs, reader threads with reconnection, the session around the frame assembler.
#include "live.hpp"

#include "takens/drivers/hid_descriptor.hpp"
#include "takens/drivers/hid_device.hpp"
#include "takens/drivers/serial.hpp"
#include "takens/drivers/suit.hpp"
#include "takens/drivers/usb.hpp"
#include "takens/drivers/witmotion.hpp"
#include "takens/drivers/xbus.hpp"
#include "takens/drivers/xbus_config.hpp"
#include "takens/sim/motion.hpp"

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <sstream>

namespace takens::cli::live {

namespace td = takens::drivers;
using namespace std::chrono_literals;

// --- specs -------------------------------------------------------------------------------

const char* protocol_name(Protocol p) {
  switch (p) {
    case Protocol::kWitmotion:
      return "witmotion";
    case Protocol::kXbus:
      return "xbus";
    case Protocol::kHid:
      return "hid";
    case Protocol::kSuit:
      return "suit";
  }
  return "?";
}

std::uint32_t default_baud(Protocol p) {
  switch (p) {
    case Protocol::kWitmotion:
      return 115200;
    case Protocol::kXbus:
      return 921600;
    case Protocol::kSuit:
      return 921600;
    case Protocol::kHid:
      return 0;
  }
  return 0;
}

std::string format_spec(Protocol p, const std::string& path, std::uint32_t baud,
                        const std::string& site) {
  std::string s = std::string(protocol_name(p)) + ":" + path;
  if (p != Protocol::kHid && baud > 0) {
    s += '@';
    s += std::to_string(baud);
  }
  if (!site.empty()) {
    s += '=';
    s += site;
  }
  return s;
}

DeviceSpec parse_spec(const std::string& text) {
  DeviceSpec d;
  d.text = text;
  const auto colon = text.find(':');
  if (colon == std::string::npos)
    throw sim::Error("device '" + text +
                     "': expected PROTOCOL:PATH[@BAUD][=SITE] (witmotion, xbus, hid, suit)");
  const std::string proto = text.substr(0, colon);
  if (proto == "witmotion")
    d.protocol = Protocol::kWitmotion;
  else if (proto == "xbus")
    d.protocol = Protocol::kXbus;
  else if (proto == "hid")
    d.protocol = Protocol::kHid;
  else if (proto == "suit")
    d.protocol = Protocol::kSuit;
  else
    throw sim::Error("device '" + text + "': unknown protocol '" + proto +
                     "' (witmotion, xbus, hid, suit)");
  std::string rest = text.substr(colon + 1);
  if (const auto eq = rest.rfind('='); eq != std::string::npos) {
    std::stringstream in(rest.substr(eq + 1));
    for (std::string site; std::getline(in, site, ',');) {
      if (site.empty() || site.find_first_of(" \t#") != std::string::npos)
        throw sim::Error("device '" + text + "': bad site name '" + site + "'");
      d.sites.push_back(site);
    }
    if (d.sites.empty()) throw sim::Error("device '" + text + "': empty site after '='");
    rest = rest.substr(0, eq);
  }
  if (d.protocol == Protocol::kSuit && rest.rfind("usb:", 0) == 0) {
    d.usb = true;
    d.path = rest.substr(4);
  } else {
    d.path = rest;
    if (const auto at = rest.rfind('@'); at != std::string::npos) {
      if (d.protocol == Protocol::kHid)
        throw sim::Error("device '" + text + "': a HID device has no baud rate");
      const std::string b = rest.substr(at + 1);
      std::size_t used = 0;
      unsigned long v = 0;
      try {
        v = std::stoul(b, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != b.size() || v == 0 || v > 20000000)
        throw sim::Error("device '" + text + "': bad baud rate '" + b + "'");
      d.baud = static_cast<std::uint32_t>(v);
      d.path = rest.substr(0, at);
    }
  }
  if (d.baud == 0) d.baud = default_baud(d.protocol);
  if (d.path.empty()) throw sim::Error("device '" + text + "': no path");
  if (d.protocol != Protocol::kSuit && d.sites.size() > 1)
    throw sim::Error("device '" + text + "': one site for a single sensor");
  return d;
}

namespace {
struct SiteId {
  std::uint8_t id;
  const char* name;
};
// docs/suit-protocol.md, section 3.2 site ids; Takens' canonical names where it has one (16..26:
// the M17 joints the first fifteen lack).
constexpr SiteId kSuitSites[] = {
    {1, "Root"},           {2, "Spine1"},      {3, "Head"},          {4, "LeftArm"},
    {5, "LeftForeArm"},    {6, "LeftHand"},    {7, "RightArm"},      {8, "RightForeArm"},
    {9, "RightHand"},      {10, "LeftUpLeg"},  {11, "LeftLeg"},      {12, "LeftFoot"},
    {13, "RightUpLeg"},    {14, "RightLeg"},   {15, "RightFoot"},    {16, "RightHip"},
    {17, "RightKnee"},     {18, "LeftHip"},    {19, "LeftKnee"},     {20, "Spine"},
    {21, "Thorax"},        {22, "Neck"},       {23, "LeftShoulder"}, {24, "LeftElbow"},
    {25, "RightShoulder"}, {26, "RightElbow"},
};
}  // namespace

std::string suit_site_name(std::uint8_t id) {
  for (const auto& s : kSuitSites)
    if (s.id == id) return s.name;
  return "Site" + std::to_string(id);
}

std::uint8_t suit_site_id(const std::string& name) {
  for (const auto& s : kSuitSites)
    if (name == s.name) return s.id;
  return 0;
}

std::uint64_t now_us() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) {
  g_stop.store(true);
}
}  // namespace

void install_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

bool stop_requested() {
  return g_stop.load();
}

// --- a device ----------------------------------------------------------------------------

struct Device::Link {
  std::optional<td::SerialPort> serial;
  std::optional<td::HidDevice> hid;
  std::optional<td::UsbContext> usb_ctx;
  std::optional<td::UsbBulkDevice> usb;
  bool is_open() const { return serial || hid || usb; }
  td::Result<std::size_t> read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) {
    if (serial) return serial->read(out, timeout);
    if (hid) return hid->read(out, timeout);
    if (usb) return usb->read(out, timeout);
    return td::Error{td::Errc::kInvalidArgument, 0, "not open"};
  }
  void close() {
    serial.reset();
    hid.reset();
    usb.reset();
  }
};

struct Device::Decoders {
  td::witmotion::Decoder wit;
  bool wit_has_time = false;
  std::uint64_t wit_time_us = 0;
  td::xbus::Decoder xb;
  std::optional<std::uint16_t> xb_counter;
  td::suit::Decoder su;
  std::optional<td::hid::AccelerometerDecoder> hid;
  // Totals of decoders replaced at reconnection.
  std::uint64_t old_bad = 0, old_skipped = 0, old_gaps = 0, xb_gaps = 0;
  std::uint64_t bad() const {
    return old_bad + wit.stats().bad_checksum + xb.stats().bad_checksum + xb.stats().too_long +
           su.stats().bad_crc + su.stats().cobs_errors;
  }
  std::uint64_t skipped() const {
    return old_skipped + wit.stats().bytes_skipped + xb.stats().bytes_skipped +
           su.stats().bytes_skipped;
  }
  std::uint64_t gaps() const { return old_gaps + xb_gaps + su.stats().sequence_gaps; }
  void renew() {  // a new connection: partial frames of the old one are not continued
    old_bad = bad();
    old_skipped = skipped();
    old_gaps = gaps();
    xb_gaps = 0;
    wit = {};
    wit_has_time = false;
    xb = {};
    xb_counter.reset();
    su = {};
  }
};

Device::Device(const DeviceSpec& spec, Session& session)
    : spec_(spec),
      session_(session),
      link_(std::make_unique<Link>()),
      dec_(std::make_unique<Decoders>()) {}

Device::~Device() {
  stop();
}

bool Device::try_open(std::string& why) {
  link_->close();
  if (spec_.protocol == Protocol::kHid) {
    auto h = td::HidDevice::open(spec_.path);
    if (!h) {
      why = h.error().message;
      return false;
    }
    td::hid::ReportLayout layout;
    const auto pr = td::hid::parse_report_descriptor(h->report_descriptor(), layout);
    td::hid::AccelerometerLayout acc;
    if (pr.status != td::hid::ParseStatus::kOk ||
        td::hid::find_accelerometer(layout, acc) != td::hid::FindStatus::kOk) {
      why =
          "no HID sensor accelerometer (Accelerometer 3D with three axes) in its report descriptor";
      return false;
    }
    dec_->hid.emplace(acc);
    link_->hid.emplace(std::move(*h));
  } else if (spec_.protocol == Protocol::kSuit && spec_.usb) {
    auto ctx = td::UsbContext::create();
    if (!ctx) {
      why = ctx.error().message;
      return false;
    }
    auto u = td::UsbBulkDevice::open(*ctx, td::kSuitHubVendorId, td::kSuitHubProductId, spec_.path);
    if (!u) {
      why = u.error().message;
      return false;
    }
    link_->usb_ctx.emplace(std::move(*ctx));
    link_->usb.emplace(std::move(*u));
  } else {
    td::SerialSettings ss;
    ss.baud = spec_.baud;
    ss.flush_input = true;  // stale bytes from before (re)connection are not fresh samples
    auto s = td::SerialPort::open(spec_.path, ss);
    if (!s) {
      why = s.error().message;
      return false;
    }
    link_->serial.emplace(std::move(*s));
    if (session_.options_.configure && !configure(why)) {
      link_->close();
      return false;
    }
  }
  dec_->renew();
  counters_.connected = true;
  return true;
}

bool Device::configure(std::string& why) {
  td::SerialPort& port = *link_->serial;
  const double rate = session_.options_.rate_hz;
  if (spec_.protocol == Protocol::kWitmotion) {
    std::vector<td::witmotion::Command> cmds = {
        td::witmotion::unlock(),
        td::witmotion::set_output_content(td::witmotion::kContentTime |
                                          td::witmotion::kContentAcceleration)};
    if (auto r = td::witmotion::set_output_rate(rate)) cmds.push_back(*r);
    for (const auto& c : cmds)
      if (auto w = port.write(c, 200ms); !w) {
        why = w.error().message;
        return false;
      }
    return true;
  }
  if (spec_.protocol != Protocol::kXbus) return true;
  td::xbus::Configurator cfg(td::xbus::acceleration_settings(static_cast<std::uint16_t>(rate)));
  td::xbus::Decoder dec;
  auto now_ms = [] { return now_us() / 1000; };
  cfg.start(now_ms());
  std::array<std::uint8_t, 512> buf{};
  using State = td::xbus::Configurator::State;
  while (cfg.state() != State::kDone && cfg.state() != State::kFailed && !stop_ &&
         !stop_requested()) {
    if (const auto tx = cfg.poll(now_ms()); !tx.empty())
      if (auto w = port.write(tx, 200ms); !w) {
        why = w.error().message;
        return false;
      }
    auto n = port.read(buf, 20ms);
    if (!n) {
      why = n.error().message;
      return false;
    }
    std::span<const std::uint8_t> in(buf.data(), *n);
    while (auto m = dec.next(in)) cfg.on_message(*m, now_ms());
  }
  if (cfg.state() == State::kDone) {
    session_.post_event(spec_.text + ": configured (Xbus: PacketCounter, SampleTimeFine, " +
                        "Acceleration at " + std::to_string(static_cast<int>(rate)) +
                        " Hz acknowledged; " + std::to_string(cfg.retries()) + " re-sends)");
    return true;
  }
  using Failure = td::xbus::Configurator::Failure;
  why = cfg.failure() == Failure::kTimeout ? "Xbus configuration: no acknowledgement (time-out)"
        : cfg.failure() == Failure::kDeviceError
            ? "Xbus configuration: device error " + std::to_string(cfg.device_error())
            : "Xbus configuration failed";
  return false;
}

void Device::open_or_throw() {
  std::string why;
  if (!try_open(why)) throw sim::Error(spec_.text + ": " + why);
  if (spec_.protocol == Protocol::kSuit) {
    // The hub names its sensors in every batch: read until the first one.
    const std::uint64_t deadline = now_us() + session_.options_.discovery_timeout_ms * 1000ull;
    std::array<std::uint8_t, 4096> buf{};
    while (site_ids_.empty() && now_us() < deadline && !stop_requested()) {
      auto n = link_->read(buf, 50ms);
      if (!n) throw sim::Error(spec_.text + ": " + n.error().message);
      handle(buf.data(), *n, now_us(), true);
    }
    if (site_ids_.empty())
      throw sim::Error(spec_.text + ": no sample batch from the suit hub within " +
                       std::to_string(session_.options_.discovery_timeout_ms) + " ms");
    if (!spec_.sites.empty() && spec_.sites.size() != site_ids_.size())
      throw sim::Error(spec_.text + ": " + std::to_string(spec_.sites.size()) +
                       " site names for a hub with " + std::to_string(site_ids_.size()) +
                       " accelerometers");
  }
  if (clocks_.size() != sensors()) clocks_.assign(sensors(), Continuity{});
}

void Device::start() {
  thread_ = std::thread([this] { loop(); });
}

void Device::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void Device::emit(std::size_t local, std::uint64_t arrival_us, bool has_time,
                  std::uint64_t device_us, const std::array<double, 3>& a) {
  if (local >= clocks_.size()) return;
  td::TimedSample s;
  s.arrival_us = arrival_us;
  s.accel_mps2 = a;
  s.has_device_time = has_time;
  s.device_time_us = device_us;
  chunk_.push_back({local, s});
}

void Device::flush_chunk() {
  const auto period = static_cast<std::int64_t>(std::llround(1e6 / session_.options_.rate_hz));
  const auto settle_us = static_cast<std::int64_t>(session_.options_.max_latency_us / 2);
  for (auto& [local, s] : chunk_) {
    if (!s.has_device_time) {
      ++counters_.samples;
      session_.post(base_ + local, s);
      continue;
    }
    Continuity& c = clocks_[local];
    const auto dev = static_cast<std::int64_t>(s.device_time_us);
    const auto arr = static_cast<std::int64_t>(s.arrival_us);
    if (!c.init) {
      c.init = true;
      c.adjust_us = 0;
    } else if (!c.settling) {
      const std::int64_t v = dev + c.adjust_us;
      const std::int64_t elapsed = std::max<std::int64_t>(arr - c.last_arrival_us, 0);
      // A clock that went back (the device restarted) or leapt ahead: re-based below.
      if (v < c.last_virtual_us || v > c.last_virtual_us + elapsed + 1000000) {
        c.settling = true;
        c.settle_until_us = arr + settle_us;
        c.held.clear();
      }
    }
    if (c.settling) {
      // Held for half the assembler's latency bound, so that the new clock is anchored on the
      // sample that came with the least lag (a restarted device's first bytes often come in a
      // burst), then continued from the old clock by the host's elapsed time. The step is
      // rounded down to whole frame periods: the samples keep their phase on the frame grid
      // and are never put later than they arrived, so the clock-offset envelope does not move.
      c.held.push_back(s);
      if (arr < c.settle_until_us) continue;
      const td::TimedSample* best = &c.held.front();
      for (const auto& h : c.held)
        if (static_cast<std::int64_t>(h.arrival_us - h.device_time_us) <
            static_cast<std::int64_t>(best->arrival_us - best->device_time_us))
          best = &h;
      const std::int64_t raw = c.last_virtual_us +
                               (static_cast<std::int64_t>(best->arrival_us) - c.last_arrival_us) -
                               static_cast<std::int64_t>(best->device_time_us);
      const auto d0 = static_cast<std::int64_t>(c.held.front().device_time_us);
      const std::int64_t step = std::max<std::int64_t>((d0 + raw - c.last_virtual_us) / period, 1);
      c.adjust_us = c.last_virtual_us + step * period - d0;
      c.settling = false;
      for (auto h : c.held) {
        c.last_virtual_us = static_cast<std::int64_t>(h.device_time_us) + c.adjust_us;
        c.last_arrival_us = static_cast<std::int64_t>(h.arrival_us);
        h.device_time_us = static_cast<std::uint64_t>(c.last_virtual_us);
        ++counters_.samples;
        session_.post(base_ + local, h);
      }
      c.held.clear();
      continue;
    }
    c.last_virtual_us = dev + c.adjust_us;
    c.last_arrival_us = arr;
    s.device_time_us = static_cast<std::uint64_t>(c.last_virtual_us);
    ++counters_.samples;
    session_.post(base_ + local, s);
  }
  chunk_.clear();
}

void Device::handle(const std::uint8_t* data, std::size_t n, std::uint64_t arrival_us,
                    bool discover) {
  counters_.bytes += n;
  std::span<const std::uint8_t> in(data, n);
  Decoders& d = *dec_;
  switch (spec_.protocol) {
    case Protocol::kWitmotion:
      while (auto p = d.wit.next(in)) {
        if (const auto t = td::witmotion::as_time(*p)) {
          d.wit_time_us =
              ((((static_cast<std::uint64_t>(t->day) * 24 + t->hour) * 60 + t->minute) * 60 +
                t->second) *
                   1000 +
               t->millisecond) *
              1000;
          d.wit_has_time = true;
        } else if (const auto a = td::witmotion::as_acceleration(*p)) {
          if (!discover) emit(0, arrival_us, d.wit_has_time, d.wit_time_us, a->accel_mps2);
          d.wit_has_time = false;  // a time packet belongs to the one output cycle
        }
      }
      break;
    case Protocol::kXbus:
      while (auto m = d.xb.next(in)) {
        if (!m->is(td::xbus::Mid::kMtData2)) continue;
        td::xbus::MtData2 v;
        td::xbus::decode_mtdata2(m->data, v);
        const auto& acc = v.acceleration_mps2 ? v.acceleration_mps2 : v.free_acceleration_mps2;
        if (v.packet_counter) {
          if (d.xb_counter) {
            const auto gap = static_cast<std::uint16_t>(*v.packet_counter - *d.xb_counter - 1);
            if (gap < 0x8000) d.xb_gaps += gap;
          }
          d.xb_counter = v.packet_counter;
        }
        if (!acc || discover) continue;
        const bool has_time = v.sample_time_fine.has_value();
        emit(0, arrival_us, has_time, has_time ? std::uint64_t{*v.sample_time_fine} * 100 : 0,
             acc->v);
      }
      break;
    case Protocol::kSuit:
      while (const auto* m = d.su.next(in)) {
        if (m->header.type != td::suit::MessageType::kSampleBatch) continue;
        const auto& b = m->batch;
        if (discover && site_ids_.empty()) {
          // The first batch names the hub's sensors (and its samples are kept).
          for (std::size_t s = 0; s < b.sensor_count; ++s)
            if (b.sensors[s].kind == td::suit::SensorKind::kAccelerometer)
              site_ids_.push_back(b.sensors[s].site_id);
          clocks_.assign(site_ids_.size(), Continuity{});
        } else if (discover) {
          continue;
        }
        for (std::size_t s = 0; s < b.sensor_count; ++s) {
          const auto& blk = b.sensors[s];
          if (blk.kind != td::suit::SensorKind::kAccelerometer ||
              (blk.flags & td::suit::kFlagMissing))
            continue;
          const auto it = std::find(site_ids_.begin(), site_ids_.end(), blk.site_id);
          if (it == site_ids_.end()) continue;  // a sensor the hub did not have at the start
          const auto local = static_cast<std::size_t>(it - site_ids_.begin());
          for (std::size_t k = 0; k < b.sample_count; ++k)
            emit(local, arrival_us, true,
                 m->header.timestamp_us + k * std::uint64_t{b.sample_period_us},
                 {blk.value(k, 0), blk.value(k, 1), blk.value(k, 2)});
        }
      }
      break;
    case Protocol::kHid:
      if (d.hid && !discover)
        if (const auto a = d.hid->decode(in)) emit(0, arrival_us, false, 0, a->accel_mps2);
      break;
  }
  flush_chunk();
  counters_.checksum_errors = d.bad();
  counters_.bytes_skipped = d.skipped();
  counters_.sequence_gaps = d.gaps();
}

void Device::loop() {
  std::array<std::uint8_t, 4096> buf{};
  std::uint32_t backoff = session_.options_.backoff_min_ms;
  bool reported = false;
  while (!stop_) {
    if (!link_->is_open()) {
      std::string why;
      if (try_open(why)) {
        ++counters_.reconnects;
        session_.post_event(spec_.text + ": reconnected, resuming");
        backoff = session_.options_.backoff_min_ms;
        reported = false;
      } else {
        if (!reported)
          session_.post_event(spec_.text + ": cannot reopen (" + why + "); retrying with back-off");
        reported = true;
        for (std::uint32_t w = 0; w < backoff && !stop_; w += 10) std::this_thread::sleep_for(10ms);
        backoff = std::min(backoff * 2, session_.options_.backoff_max_ms);
        continue;
      }
    }
    auto n = link_->read(buf, 50ms);
    const std::uint64_t arrival = now_us();
    if (!n) {
      ++counters_.disconnects;
      counters_.connected = false;
      session_.post_event(
          spec_.text + ": " +
          (n.error().code == td::Errc::kDisconnected ? "disconnected" : "read failed") + " (" +
          n.error().message + "); retrying with back-off");
      link_->close();
      for (std::uint32_t w = 0; w < backoff && !stop_; w += 10) std::this_thread::sleep_for(10ms);
      continue;
    }
    if (*n > 0) handle(buf.data(), *n, arrival, false);
  }
  link_->close();
  // Samples held while a re-based clock settles are received too: anchor them on what came.
  for (std::size_t local = 0; local < clocks_.size(); ++local) {
    Continuity& c = clocks_[local];
    if (!c.settling || c.held.empty()) continue;
    c.settle_until_us = 0;
    td::TimedSample last = c.held.back();
    c.held.pop_back();
    chunk_.push_back({local, last});  // re-enters the settling branch, past its deadline
  }
  flush_chunk();
}

// --- the session -------------------------------------------------------------------------

Session::Session(const std::vector<DeviceSpec>& specs, const SessionOptions& options)
    : options_(options) {
  if (specs.empty()) throw sim::Error("no device given");
  for (const auto& s : specs) {
    devices_.push_back(std::make_unique<Device>(s, *this));
    devices_.back()->base_ = sensors_;  // a hub's first batch is queued during discovery
    devices_.back()->open_or_throw();
    sensors_ += devices_.back()->sensors();
  }
  if (sensors_ > td::AssemblerSettings::kMaxSensors)
    throw sim::Error(std::to_string(sensors_) + " sensors: the frame assembler takes at most " +
                     std::to_string(td::AssemblerSettings::kMaxSensors));
  if (!(options_.rate_hz > 0) || options_.rate_hz > 10000)
    throw sim::Error("--rate: expected a rate in Hz, 0 < rate <= 10000");
  td::AssemblerSettings as;
  as.rate_hz = options_.rate_hz;
  as.sensors = sensors_;
  as.max_latency_us = options_.max_latency_us;
  assembler_.emplace(as);
}

Session open_session(const std::vector<std::string>& specs, double rate_hz, double max_latency_s,
                     bool configure) {
  std::vector<DeviceSpec> parsed;
  for (const auto& s : specs) parsed.push_back(parse_spec(s));
  SessionOptions so;
  so.rate_hz = rate_hz;
  if (!(max_latency_s >= 0) || max_latency_s > 60)
    throw sim::Error("--max-latency: expected seconds, 0 to 60");
  so.max_latency_us = static_cast<std::uint32_t>(max_latency_s * 1e6);
  so.configure = configure;
  return Session(parsed, so);
}

Session::~Session() {
  stopping_ = true;
  for (auto& d : devices_) d->stop();
}

std::vector<std::string> Session::site_names(
    const std::function<std::string(std::size_t)>& fallback) const {
  std::vector<std::string> out;
  for (const auto& d : devices_) {
    const auto& ids = d->hub_site_ids();
    for (std::size_t k = 0; k < d->sensors(); ++k) {
      if (k < d->spec().sites.size())
        out.push_back(d->spec().sites[k]);
      else if (!ids.empty())
        out.push_back(suit_site_name(ids[k]));
      else
        out.push_back(fallback(out.size()));
    }
  }
  return out;
}

void Session::post(std::size_t sensor, const td::TimedSample& s) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    queue_.push_back({sensor, s});
  }
  cv_.notify_one();
}

void Session::post_event(std::string text) {
  std::lock_guard<std::mutex> lk(mutex_);
  events_.push_back(std::move(text));
}

void Session::print_events() {
  std::vector<std::string> ev;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    ev.swap(events_);
  }
  if (!options_.report_to_stderr) return;
  const bool tty = isatty(fileno(stderr)) != 0;
  for (const auto& e : ev) std::fprintf(stderr, "%stakens: %s\n", tty ? "\r\033[K" : "", e.c_str());
}

void Session::run(const std::function<void(const td::Frame&, std::uint64_t)>& on_frame,
                  const std::function<bool()>& stop, const std::function<void()>& tick) {
  for (auto& d : devices_) d->start();
  std::vector<Queued> batch;
  std::uint64_t last_arrival = 0;
  while (!stop()) {
    {
      std::unique_lock<std::mutex> lk(mutex_);
      cv_.wait_for(lk, 2ms, [&] { return !queue_.empty(); });
      batch.swap(queue_);
    }
    for (const auto& q : batch) {
      assembler_->push(q.sensor, q.sample);
      last_arrival = std::max(last_arrival, q.sample.arrival_us);
    }
    batch.clear();
    print_events();
    const std::uint64_t now = now_us();
    while (auto f = assembler_->pop(now)) on_frame(*f, last_arrival);
    if (tick) tick();
  }
  stopping_ = true;
  for (auto& d : devices_) d->stop();
  // Whatever arrived goes into frames: the samples still queued, then every frame that still has
  // a pending sample (its sensors that never delivered are missing).
  {
    std::lock_guard<std::mutex> lk(mutex_);
    batch.swap(queue_);
  }
  for (const auto& q : batch) {
    assembler_->push(q.sensor, q.sample);
    last_arrival = std::max(last_arrival, q.sample.arrival_us);
  }
  auto pending = [&] {
    const auto& st = assembler_->stats();
    return st.samples_in - st.samples_used - st.samples_unused - st.samples_late -
           st.queue_overflows - st.bad_sensor;
  };
  const std::uint64_t far = now_us() + 3600ull * 1000000;
  for (int k = 0; k < 100000 && pending() > 0; ++k)
    if (auto f = assembler_->pop(far)) on_frame(*f, last_arrival);
  print_events();
}

std::uint64_t Session::checksum_errors() const {
  std::uint64_t n = 0;
  for (const auto& d : devices_) n += d->counters().checksum_errors;
  return n;
}
std::uint64_t Session::samples() const {
  std::uint64_t n = 0;
  for (const auto& d : devices_) n += d->counters().samples;
  return n;
}
std::uint64_t Session::disconnects() const {
  std::uint64_t n = 0;
  for (const auto& d : devices_) n += d->counters().disconnects;
  return n;
}
std::uint64_t Session::reconnects() const {
  std::uint64_t n = 0;
  for (const auto& d : devices_) n += d->counters().reconnects;
  return n;
}
std::uint64_t Session::sequence_gaps() const {
  std::uint64_t n = 0;
  for (const auto& d : devices_) n += d->counters().sequence_gaps;
  return n;
}

}  // namespace takens::cli::live
