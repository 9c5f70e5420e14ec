// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/proto/witmotion.hpp"

#include <cmath>
#include <cstring>

#include "takens/drivers/proto/detail/bytes.hpp"

namespace takens::drivers::witmotion {

std::int16_t Packet::word(std::size_t i) const {
  return detail::load_i16_le(&payload[2 * i]);
}

std::uint8_t checksum(std::span<const std::uint8_t> first_ten) {
  unsigned sum = 0;
  for (std::uint8_t b : first_ten) sum += b;
  return static_cast<std::uint8_t>(sum & 0xFFu);
}

std::optional<Acceleration> as_acceleration(const Packet& p) {
  if (!p.is(PacketType::kAcceleration)) return std::nullopt;
  Acceleration a;
  for (std::size_t i = 0; i < 3; ++i)
    a.accel_mps2[i] = p.word(i) / 32768.0 * 16.0 * kStandardGravity_mps2;
  a.temperature_degc = p.word(3) / 100.0;
  return a;
}

std::optional<AngularRate> as_angular_rate(const Packet& p) {
  if (!p.is(PacketType::kAngularRate)) return std::nullopt;
  AngularRate r;
  for (std::size_t i = 0; i < 3; ++i) r.rate_dps[i] = p.word(i) / 32768.0 * 2000.0;
  r.temperature_degc = p.word(3) / 100.0;
  return r;
}

std::optional<Angle> as_angle(const Packet& p) {
  if (!p.is(PacketType::kAngle)) return std::nullopt;
  Angle a;
  for (std::size_t i = 0; i < 3; ++i) a.roll_pitch_yaw_deg[i] = p.word(i) / 32768.0 * 180.0;
  a.version = static_cast<std::uint16_t>(p.word(3));
  return a;
}

std::optional<Quaternion> as_quaternion(const Packet& p) {
  if (!p.is(PacketType::kQuaternion)) return std::nullopt;
  Quaternion q;
  for (std::size_t i = 0; i < 4; ++i) q.q[i] = p.word(i) / 32768.0;
  return q;
}

std::optional<Time> as_time(const Packet& p) {
  if (!p.is(PacketType::kTime)) return std::nullopt;
  Time t;
  t.year = p.payload[0];
  t.month = p.payload[1];
  t.day = p.payload[2];
  t.hour = p.payload[3];
  t.minute = p.payload[4];
  t.second = p.payload[5];
  t.millisecond = detail::load_u16_le(&p.payload[6]);
  return t;
}

std::optional<MagneticField> as_magnetic_field(const Packet& p) {
  if (!p.is(PacketType::kMagneticField)) return std::nullopt;
  MagneticField m;
  for (std::size_t i = 0; i < 3; ++i) m.raw[i] = p.word(i);
  m.temperature_degc = p.word(3) / 100.0;
  return m;
}

std::optional<PortStatus> as_port_status(const Packet& p) {
  if (!p.is(PacketType::kPortStatus)) return std::nullopt;
  PortStatus s;
  for (std::size_t i = 0; i < 4; ++i) s.port[i] = detail::load_u16_le(&p.payload[2 * i]);
  return s;
}

std::optional<Pressure> as_pressure(const Packet& p) {
  if (!p.is(PacketType::kPressure)) return std::nullopt;
  const auto i32 = [&](std::size_t at) {
    return static_cast<std::int32_t>(
        std::uint32_t{p.payload[at]} | std::uint32_t{p.payload[at + 1]} << 8 |
        std::uint32_t{p.payload[at + 2]} << 16 | std::uint32_t{p.payload[at + 3]} << 24);
  };
  Pressure r;
  r.pressure_pa = i32(0);
  r.altitude_m = i32(4) / 100.0;
  return r;
}

std::optional<GpsAccuracy> as_gps_accuracy(const Packet& p) {
  if (!p.is(PacketType::kGpsAccuracy)) return std::nullopt;
  GpsAccuracy a;
  a.satellites = detail::load_u16_le(&p.payload[0]);
  a.pdop = detail::load_u16_le(&p.payload[2]) / 100.0;
  a.hdop = detail::load_u16_le(&p.payload[4]) / 100.0;
  a.vdop = detail::load_u16_le(&p.payload[6]) / 100.0;
  return a;
}

const char* type_name(std::uint8_t type) {
  static constexpr const char* kNames[16] = {
      "time",     "acceleration", "angular rate", "angle",      "magnetic field", "port status",
      "pressure", "gps position", "gps speed",    "quaternion", "gps accuracy",   "0x5B",
      "0x5C",     "0x5D",         "0x5E",         "0x5F"};
  return (type & 0xF0u) == 0x50u ? kNames[type & 0x0Fu] : "not a packet type";
}

namespace {
std::int16_t to_count(double v) {
  const double r = std::nearbyint(v);
  if (!(r > -32768.0)) return -32768;  // also NaN
  if (r > 32767.0) return 32767;
  return static_cast<std::int16_t>(r);
}
PacketBytes packet(std::uint8_t type, std::array<std::int16_t, 4> w) {
  PacketBytes p{kHeader, type};
  for (std::size_t i = 0; i < 4; ++i) {
    const auto u = static_cast<std::uint16_t>(w[i]);
    p[2 + 2 * i] = static_cast<std::uint8_t>(u & 0xFFu);
    p[3 + 2 * i] = static_cast<std::uint8_t>(u >> 8);
  }
  p[10] = checksum(std::span<const std::uint8_t>(p.data(), 10));
  return p;
}
bool known_type(std::uint8_t t) {  // named by the protocol (type_name()): 0x50 to 0x5A
  return t >= 0x50 && t <= 0x5A;
}
}  // namespace

PacketBytes encode_acceleration(const std::array<double, 3>& a, double temperature_degc) {
  const double k = 32768.0 / (16.0 * kStandardGravity_mps2);
  return packet(0x51, {to_count(a[0] * k), to_count(a[1] * k), to_count(a[2] * k),
                       to_count(temperature_degc * 100.0)});
}

PacketBytes encode_angular_rate(const std::array<double, 3>& r, double temperature_degc) {
  const double k = 32768.0 / 2000.0;
  return packet(0x52, {to_count(r[0] * k), to_count(r[1] * k), to_count(r[2] * k),
                       to_count(temperature_degc * 100.0)});
}

PacketBytes encode_quaternion(const std::array<double, 4>& q) {
  return packet(0x59, {to_count(q[0] * 32768.0), to_count(q[1] * 32768.0), to_count(q[2] * 32768.0),
                       to_count(q[3] * 32768.0)});
}

// Drops buf_[0] and then every byte up to the next position that can start a packet.
void Decoder::resync() {
  std::size_t start = 1;
  while (start < n_) {
    if (buf_[start] == kHeader && (start + 1 >= n_ || (buf_[start + 1] & 0xF0u) == 0x50u)) break;
    ++start;
  }
  stats_.bytes_skipped += start;
  skipped_since_ok_ = true;
  std::memmove(buf_.data(), buf_.data() + start, n_ - start);
  n_ -= start;
}

std::optional<Packet> Decoder::next(std::span<const std::uint8_t>& in) {
  std::size_t used = 0;
  while (used < in.size()) {
    buf_[n_++] = in[used++];
    ++stats_.bytes_in;
    if (n_ == 1) {
      if (buf_[0] != kHeader) {
        n_ = 0;
        ++stats_.bytes_skipped;
        skipped_since_ok_ = true;
      }
      continue;
    }
    if (n_ == 2) {
      if ((buf_[1] & 0xF0u) != 0x50u) {
        // 0x55 then a type byte of no 11-byte packet (0x61: a newer sensor's combined packet):
        // its length is not known, so its bytes are skipped as garbage, and it is counted.
        ++stats_.unknown_type_headers;
        resync();
      }
      continue;
    }
    if (n_ < kPacketSize) continue;
    if (checksum(std::span(buf_.data(), 10)) != buf_[10]) {
      ++stats_.bad_checksum;
      resync();
      continue;
    }
    Packet p;
    p.type = buf_[1];
    std::memcpy(p.payload.data(), buf_.data() + 2, 8);
    n_ = 0;
    ++stats_.frames_ok;
    ++stats_.frames_by_type[p.type & 0x0Fu];  // the type byte is 0x5X (checked at n_ == 2)
    if (!known_type(p.type)) ++stats_.frames_unknown_type;
    if (skipped_since_ok_) ++stats_.resyncs;
    skipped_since_ok_ = false;
    in = in.subspan(used);
    return p;
  }
  in = in.subspan(used);
  return std::nullopt;
}

void Decoder::finish() {
  if (n_ > 0) {
    ++stats_.truncated;
    stats_.bytes_skipped += n_;
    n_ = 0;
    skipped_since_ok_ = true;
  }
}

void Decoder::reset() {
  n_ = 0;
  skipped_since_ok_ = false;
  stats_ = {};
}

Command write_register(Register reg, std::uint16_t value) {
  return {0xFF, 0xAA, static_cast<std::uint8_t>(reg), static_cast<std::uint8_t>(value & 0xFFu),
          static_cast<std::uint8_t>(value >> 8)};
}
Command unlock() {
  return write_register(Register::kUnlock, 0xB588);
}
Command save() {
  return write_register(Register::kSave, 0x0000);
}
Command set_output_content(std::uint16_t mask) {
  return write_register(Register::kOutputContent, mask);
}

std::optional<std::uint16_t> rate_code(double rate_hz) {
  static constexpr struct {
    double hz;
    std::uint16_t code;
  } kRates[] = {{0.2, 0x01}, {0.5, 0x02}, {1, 0x03},  {2, 0x04},   {5, 0x05},
                {10, 0x06},  {20, 0x07},  {50, 0x08}, {100, 0x09}, {200, 0x0B}};
  for (const auto& r : kRates)
    if (std::fabs(r.hz - rate_hz) < 1e-9) return r.code;
  return std::nullopt;
}

std::optional<Command> set_output_rate(double rate_hz) {
  auto c = rate_code(rate_hz);
  if (!c) return std::nullopt;
  return write_register(Register::kOutputRate, *c);
}

std::optional<std::uint16_t> baud_code(std::uint32_t baud) {
  static constexpr std::uint32_t kBauds[] = {4800,   9600,   19200,  38400, 57600,
                                             115200, 230400, 460800, 921600};
  for (std::uint16_t i = 0; i < 9; ++i)
    if (kBauds[i] == baud) return static_cast<std::uint16_t>(i + 1);
  return std::nullopt;
}

std::optional<Command> set_baud_rate(std::uint32_t baud) {
  auto c = baud_code(baud);
  if (!c) return std::nullopt;
  return write_register(Register::kBaudRate, *c);
}

}  // namespace takens::drivers::witmotion
