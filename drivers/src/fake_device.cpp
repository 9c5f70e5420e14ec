// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/fake_device.hpp"

#include "takens/drivers/io/usb.hpp"
#include "takens/drivers/proto/suit_sites.hpp"
#include "takens/drivers/proto/witmotion.hpp"
#include "takens/drivers/proto/witmotion_time.hpp"

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

namespace takens::drivers {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {
constexpr std::uint64_t kIdentityPeriodUs = 5000000;  // docs/suit-protocol.md: every 5 s
template <class A>
void append(std::vector<std::uint8_t>& v, const A& a, std::size_t n) {
  v.insert(v.end(), a.begin(), a.begin() + static_cast<long>(n));
}
}  // namespace

Outcome FakeEncoder::check(const FakeDeviceSettings& s) {
  auto bad = [](const std::string& m) { return Error{Errc::kInvalidArgument, 0, m}; };
  if (s.protocol == Protocol::kHid) return bad("a fake device is witmotion, xbus or suit");
  if (s.protocol != Protocol::kSuit) return Ok{};
  if (s.batch < 1 || s.batch > static_cast<int>(suit::kMaxSamples))
    return bad("--batch: 1 to " + std::to_string(suit::kMaxSamples));
  if (s.sites.size() > suit::kMaxSensors)
    return bad("a suit hub carries at most " + std::to_string(suit::kMaxSensors) + " sensors");
  // A batch must fit the protocol's payload: 18 bytes + per sensor 7 + 6 per sample.
  if (const std::size_t bytes = 18 + s.sites.size() * (7 + 6 * static_cast<std::size_t>(s.batch));
      bytes > suit::kMaxPayload)
    return bad("--batch " + std::to_string(s.batch) + " with " + std::to_string(s.sites.size()) +
               " sensors is a " + std::to_string(bytes) +
               "-byte suit batch; the protocol's limit is " + std::to_string(suit::kMaxPayload) +
               " (use a smaller --batch)");
  return Ok{};
}

FakeEncoder::FakeEncoder(const FakeDeviceSettings& s) : s_(s) {
  scale_ = static_cast<float>(16 * witmotion::kStandardGravity_mps2 / 32768);
  if (s_.protocol == Protocol::kSuit) {
    ports_.resize(1);
    for (std::size_t i = 0; i < s_.sites.size(); ++i) ports_[0].sites.push_back(i);
    // Suit site ids: the protocol's where the name has one, 32.. for the others.
    std::uint8_t user = 32;
    for (const auto& name : s_.sites) {
      std::uint8_t id = suit::site_id(name);
      if (id == 0 || std::find(ids_.begin(), ids_.end(), id) != ids_.end()) id = user++;
      ids_.push_back(id);
    }
    // The Identity goes with the first batch (next_identity_us_ = 0), so that a reader that
    // opened the port before the first sample (fake-device --delay) reads it.
  } else {
    ports_.resize(s_.sites.size());
    for (std::size_t i = 0; i < s_.sites.size(); ++i) ports_[i].sites = {i};
  }
}

void FakeEncoder::identity(std::uint64_t device_us) {
  suit::Identity id;
  id.vendor_id = kSuitHubVendorId;
  id.product_id = kSuitHubProductId;
  id.firmware = {0, 1, 0};
  const std::size_t n = std::min(s_.hub_serial.size(), id.serial.size());
  std::copy(s_.hub_serial.begin(), s_.hub_serial.begin() + static_cast<long>(n), id.serial.begin());
  id.sensor_count = static_cast<std::uint8_t>(s_.sites.size());
  for (std::size_t s = 0; s < s_.sites.size(); ++s)
    id.sensors[s] = {ids_[s], suit::SensorKind::kAccelerometer, scale_};
  suit::Header h;
  h.type = suit::MessageType::kIdentity;
  h.sequence = sequence_++;
  h.timestamp_us = device_us;
  std::array<std::uint8_t, suit::kMaxFrameSize> f{};
  append(ports_[0].bytes, f, suit::encode_identity(h, id, f));
  next_identity_us_ = device_us + kIdentityPeriodUs;
}

void FakeEncoder::row(std::uint64_t device_us, std::span<const std::array<double, 3>> accel,
                      std::span<const bool> present) {
  ++rows_;
  if (s_.protocol == Protocol::kSuit) {
    const auto k = static_cast<std::size_t>((rows_ - 1) % static_cast<std::uint64_t>(s_.batch));
    if (k == 0) {
      batch_time_us_ = device_us;
      batch_.sample_period_us = s_.sample_period_us;
      batch_.sensor_count = static_cast<std::uint8_t>(s_.sites.size());
      for (std::size_t s = 0; s < s_.sites.size(); ++s) {
        batch_.sensors[s] = {};
        batch_.sensors[s].site_id = ids_[s];
        batch_.sensors[s].scale = scale_;
      }
    }
    for (std::size_t s = 0; s < s_.sites.size(); ++s) {
      if (!present[s]) batch_.sensors[s].flags |= suit::kFlagMissing;
      for (std::size_t ax = 0; ax < 3; ++ax) {
        const double v = present[s] ? accel[s][ax] / scale_ : 0.0;
        const double c = std::clamp(std::round(v), -32768.0, 32767.0);
        batch_.sensors[s].raw[k][ax] = static_cast<std::int16_t>(c);
        if (c != std::round(v)) batch_.sensors[s].flags |= suit::kFlagSaturated;
      }
    }
    if (k + 1 == static_cast<std::size_t>(s_.batch)) {
      if (batch_time_us_ >= next_identity_us_) identity(batch_time_us_);
      batch_.sample_count = static_cast<std::uint8_t>(s_.batch);
      suit::Header h;
      h.sequence = sequence_++;
      h.timestamp_us = batch_time_us_;
      std::array<std::uint8_t, suit::kMaxFrameSize> f{};
      append(ports_[0].bytes, f, suit::encode_batch(h, batch_, f));
    }
    return;
  }
  for (auto& p : ports_) {
    const std::size_t s = p.sites[0];
    const std::uint16_t counter = p.counter++;
    if (!present[s] || !p.measuring) continue;  // lost (Xbus: the counter advanced)
    if (s_.protocol == Protocol::kWitmotion) {
      const auto tp = witmotion::encode_time(device_us);
      const auto ap = witmotion::encode_acceleration(accel[s], 25.0);
      append(p.bytes, tp, tp.size());
      append(p.bytes, ap, ap.size());
    } else {
      std::array<std::uint8_t, 64> m{};
      append(p.bytes, m,
             xbus::encode_mtdata2_acceleration(
                 counter, static_cast<std::uint32_t>(device_us / 100), accel[s], m,
                 s_.xbus_free_acceleration ? xbus::data_id::kFreeAcceleration
                                           : xbus::data_id::kAcceleration));
    }
  }
}

void FakeEncoder::host_bytes(std::size_t port, std::span<const std::uint8_t> in) {
  if (s_.protocol != Protocol::kXbus) return;  // WitMotion's writes have no answer
  Port& p = ports_[port];
  while (auto m = p.host.next(in)) {
    std::array<std::uint8_t, xbus::kMaxMessageSize> out{};
    std::size_t n = 0;
    if (m->is(xbus::Mid::kGoToConfig)) {
      p.measuring = false;
      n = xbus::encode_message(static_cast<std::uint8_t>(xbus::Mid::kGoToConfigAck), {}, out);
    } else if (m->is(xbus::Mid::kGoToMeasurement)) {
      p.measuring = true;
      n = xbus::encode_message(static_cast<std::uint8_t>(xbus::Mid::kGoToMeasurementAck), {}, out);
    } else if (m->is(xbus::Mid::kReqDid) && !p.measuring) {
      const std::uint32_t id = s_.xbus_device_id + static_cast<std::uint32_t>(port);
      xbus::DeviceId d;
      d.size = 4;
      for (int i = 0; i < 4; ++i) d.bytes[i] = static_cast<std::uint8_t>(id >> (24 - 8 * i));
      n = xbus::encode_device_id(d, out);
    } else if (m->is(xbus::Mid::kSetOutputConfiguration)) {
      n = xbus::encode_message(static_cast<std::uint8_t>(xbus::Mid::kOutputConfiguration), m->data,
                               out);
    } else {
      const std::uint8_t code = 4;
      n = xbus::encode_message(static_cast<std::uint8_t>(xbus::Mid::kError),
                               std::span<const std::uint8_t>(&code, 1), out);
    }
    append(p.bytes, out, n);
  }
}

namespace {
// True when `path` is a symbolic link into /dev/pts: a fake device's own (one killed before it
// could remove it), the only thing a new link may replace; anything else there is the user's.
bool is_pty_link(const std::string& path) {
  std::error_code ec;
  if (!fs::is_symlink(fs::symlink_status(path, ec))) return false;
  const fs::path target = fs::read_symlink(path, ec);
  return !ec && target.string().starts_with("/dev/pts/");
}

// A symbolic link `link` -> `target`, replacing a stale pseudo-terminal link atomically (made
// beside it, then renamed); nothing else is replaced, and nothing is left behind on a failure.
Outcome make_link(const std::string& target, const std::string& link) {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(link, ec)) && !is_pty_link(link))
    return Error{Errc::kInvalidArgument, 0,
                 "--link " + link +
                     ": exists and is not a link to a pseudo-terminal; refusing to replace it"};
  const std::string tmp = link + ".tmp" + std::to_string(getpid());
  fs::create_symlink(target, tmp, ec);  // fails, and touches nothing, when tmp exists
  if (ec) return Error{Errc::kIo, ec.value(), "--link " + link + ": " + tmp + ": " + ec.message()};
  fs::rename(tmp, link, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    return Error{Errc::kIo, ec.value(), "--link " + link + ": " + ec.message()};
  }
  return Ok{};
}
}  // namespace

Result<FakeDevice> FakeDevice::open(const FakeDeviceSettings& s, const std::string& link) {
  if (auto c = FakeEncoder::check(s); !c) return c.error();
  FakeDevice d(s);
  for (std::size_t p = 0; p < d.enc_.ports(); ++p) {
    auto pty = PseudoTerminal::open();
    if (!pty) return pty.error();
    d.ptys_.push_back(std::move(*pty));
    std::string l;
    if (!link.empty())
      l = d.enc_.ports() == 1 ? link : link + "-" + s.sites[d.enc_.port_sites(p)[0]];
    if (!l.empty())
      if (auto r = make_link(d.ptys_.back().slave_path(), l); !r) return r.error();
    d.links_.push_back(l);
  }
  return d;
}

FakeDevice::~FakeDevice() {
  close();
}

void FakeDevice::close() {
  std::error_code ec;
  // Only a link that still points at this device's terminal: a fake device restarted at the same
  // link meanwhile owns it now.
  for (std::size_t p = 0; p < links_.size(); ++p)
    if (!links_[p].empty() && p < ptys_.size() && fs::read_symlink(links_[p], ec) == port_path(p))
      fs::remove(links_[p], ec);
  links_.clear();
}

std::string FakeDevice::port_spec(std::size_t p) const {
  std::string site;
  for (std::size_t s : enc_.port_sites(p)) site += (site.empty() ? "" : ",") + s_.sites[s];
  const std::string& path = p < links_.size() && !links_[p].empty() ? links_[p] : port_path(p);
  return format_spec(s_.protocol, path, default_baud(s_.protocol), site);
}

Outcome FakeDevice::flush(std::size_t p, bool count_short) {
  auto& bytes = enc_.bytes(p);
  if (bytes.empty()) return Ok{};
  auto w = ptys_[p].write(bytes, 20ms);
  if (!w) return w.error();
  if (count_short && *w < bytes.size()) ++short_writes_;  // nobody reading: the bytes are lost
  bytes.clear();
  return Ok{};
}

Outcome FakeDevice::service() {
  for (std::size_t p = 0; p < ptys_.size(); ++p)
    if (auto r = flush(p, true); !r) return r;
  for (std::size_t p = 0; p < ptys_.size(); ++p) {
    std::array<std::uint8_t, 256> in{};
    auto n = ptys_[p].read(in, 0ms);
    if (!n || *n == 0) continue;
    enc_.host_bytes(p, std::span<const std::uint8_t>(in.data(), *n));
    if (auto r = flush(p, false); !r) return r;
  }
  return Ok{};
}

}  // namespace takens::drivers
