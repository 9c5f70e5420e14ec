// SPDX-License-Identifier: Apache-2.0
// WitMotion serial protocol (WT901, JY901, HWT905 and kin): a streaming decoder of the 11-byte
// packets `55 5x d0..d7 SUM` and an encoder of the `FF AA reg lo hi` configuration writes.
//
// Cost: the decoder keeps one 11-byte buffer, allocates nothing and touches each input byte once
// (plus at most 10 re-examined bytes after a bad checksum). It never reads past the span it is
// given; bytes that are not part of a packet with a good checksum are counted in stats().
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace takens::drivers::witmotion {

inline constexpr std::size_t kPacketSize = 11;
inline constexpr std::uint8_t kHeader = 0x55;
inline constexpr double kStandardGravity_mps2 = 9.80665;

// The second byte of a packet.
enum class PacketType : std::uint8_t {
  kTime = 0x50,
  kAcceleration = 0x51,
  kAngularRate = 0x52,
  kAngle = 0x53,
  kMagneticField = 0x54,
  kPortStatus = 0x55,
  kPressure = 0x56,
  kGpsPosition = 0x57,
  kGpsSpeed = 0x58,
  kQuaternion = 0x59,
  kGpsAccuracy = 0x5A,
};

// One packet whose checksum verified: its type byte and its eight payload bytes.
struct Packet {
  std::uint8_t type = 0;                  // 0x50..0x5F
  std::array<std::uint8_t, 8> payload{};  // d0..d7
  // The four little-endian int16 words of the payload.
  std::int16_t word(std::size_t i) const;
  bool is(PacketType t) const { return type == static_cast<std::uint8_t>(t); }
};

struct Acceleration {
  std::array<double, 3> accel_mps2{};  // raw / 32768 * 16 g
  double temperature_degc = 0.0;       // raw / 100
};
struct AngularRate {
  std::array<double, 3> rate_dps{};  // raw / 32768 * 2000 deg/s
  double temperature_degc = 0.0;     // 4th word (temperature on WT901; voltage on some models)
};
struct Angle {
  std::array<double, 3> roll_pitch_yaw_deg{};  // raw / 32768 * 180 deg
  std::uint16_t version = 0;                   // 4th word: firmware version
};
struct Quaternion {
  std::array<double, 4> q{};  // q0 (w), q1, q2, q3: raw / 32768
};
// 0x54: the magnetometer, in the sensor's counts (the scale differs between models and is not
// in the packet), and the temperature.
struct MagneticField {
  std::array<std::int16_t, 3> raw{};
  double temperature_degc = 0.0;  // raw / 100
};
// 0x55: the four port (D0..D3) readings, as sent (analogue counts or digital levels by mode).
struct PortStatus {
  std::array<std::uint16_t, 4> port{};
};
// 0x56: barometric pressure (int32, Pa) and the altitude derived from it (int32, cm).
struct Pressure {
  double pressure_pa = 0.0;
  double altitude_m = 0.0;
};
// 0x5A: GPS accuracy: satellites in use and the dilutions of precision (raw / 100).
struct GpsAccuracy {
  std::uint16_t satellites = 0;
  double pdop = 0.0, hdop = 0.0, vdop = 0.0;
};
struct Time {
  std::uint8_t year = 0;  // 20YY
  std::uint8_t month = 0, day = 0, hour = 0, minute = 0, second = 0;
  std::uint16_t millisecond = 0;
};

// Each returns nullopt when the packet is of another type.
std::optional<Acceleration> as_acceleration(const Packet& p);
std::optional<AngularRate> as_angular_rate(const Packet& p);
std::optional<Angle> as_angle(const Packet& p);
std::optional<Quaternion> as_quaternion(const Packet& p);
std::optional<Time> as_time(const Packet& p);
std::optional<MagneticField> as_magnetic_field(const Packet& p);
std::optional<PortStatus> as_port_status(const Packet& p);
std::optional<Pressure> as_pressure(const Packet& p);
std::optional<GpsAccuracy> as_gps_accuracy(const Packet& p);
// The name of a packet type ("acceleration", "magnetic field", ..., "0x5F" when not known).
const char* type_name(std::uint8_t type);

// Encoders of sample packets (what a sensor sends; used by fake devices and round-trip tests).
// Values are rounded to the nearest count and clamped to the int16 range.
using PacketBytes = std::array<std::uint8_t, kPacketSize>;
PacketBytes encode_acceleration(const std::array<double, 3>& accel_mps2, double temperature_degc);
PacketBytes encode_angular_rate(const std::array<double, 3>& rate_dps, double temperature_degc);
PacketBytes encode_quaternion(const std::array<double, 4>& q);

// Checksum of a packet's first ten bytes: their sum mod 256.
std::uint8_t checksum(std::span<const std::uint8_t> first_ten);

struct Stats {
  std::uint64_t bytes_in = 0;             // every byte fed
  std::uint64_t bytes_skipped = 0;        // bytes thrown away: not part of any good packet
  std::uint64_t frames_ok = 0;            // packets with a good checksum (all types)
  std::uint64_t frames_unknown_type = 0;  // of frames_ok: a type the protocol does not name
  // 0x55 followed by a byte that is no packet type of this protocol (0x61, a newer sensor's
  // 20-byte packet; or garbage that holds 0x55): skipped, as bytes_skipped.
  std::uint64_t unknown_type_headers = 0;
  // Of frames_ok, per type: [type - 0x50] (name: type_name()); they sum to frames_ok.
  std::array<std::uint64_t, 16> frames_by_type{};
  std::uint64_t frames(PacketType t) const {
    return frames_by_type[static_cast<std::uint8_t>(t) - 0x50u];
  }
  std::uint64_t bad_checksum = 0;  // complete 11-byte candidates whose checksum failed
  std::uint64_t resyncs = 0;       // good packets that followed skipped bytes
  std::uint64_t truncated = 0;     // partial packets dropped by finish()
};

class Decoder {
 public:
  // Consumes bytes from the front of `in` until one good packet is complete (returned, `in`
  // advanced past it) or `in` is empty (nullopt). Bytes of a partial packet are kept for the
  // next call.
  std::optional<Packet> next(std::span<const std::uint8_t>& in);
  // End of stream: drops (and counts as truncated) a pending partial packet.
  void finish();
  void reset();
  const Stats& stats() const { return stats_; }
  std::size_t pending() const { return n_; }

 private:
  void resync();
  std::array<std::uint8_t, kPacketSize> buf_{};
  std::size_t n_ = 0;
  bool skipped_since_ok_ = false;
  Stats stats_;
};

// Configuration registers (`FF AA reg lo hi`).
enum class Register : std::uint8_t {
  kSave = 0x00,  // 0x0000 save, 0x0001 factory reset
  kCalibrate = 0x01,
  kOutputContent = 0x02,  // RSW bit mask: bit0 time, bit1 acc, bit2 gyro, bit3 angle, ...
  kOutputRate = 0x03,     // RRATE code (see rate_code)
  kBaudRate = 0x04,       // BAUD code (see baud_code)
  kUnlock = 0x69,         // write 0xB588 to unlock before any other write
};

using Command = std::array<std::uint8_t, 5>;
Command write_register(Register reg, std::uint16_t value);
Command unlock();  // FF AA 69 88 B5
Command save();    // FF AA 00 00 00
// Output content mask bits.
inline constexpr std::uint16_t kContentTime = 1u << 0, kContentAcceleration = 1u << 1,
                               kContentAngularRate = 1u << 2, kContentAngle = 1u << 3,
                               kContentMagnetic = 1u << 4, kContentQuaternion = 1u << 9;
Command set_output_content(std::uint16_t mask);
// The RRATE code for an output rate; nullopt for a rate the sensors do not offer
// (0.2, 0.5, 1, 2, 5, 10, 20, 50, 100 Hz: codes 0x01..0x09; 200 Hz: 0x0B).
std::optional<std::uint16_t> rate_code(double rate_hz);
std::optional<Command> set_output_rate(double rate_hz);
// The BAUD code (4800 = 0x01, 9600, 19200, 38400, 57600, 115200 = 0x06, 230400, 460800,
// 921600 = 0x09); nullopt for a baud rate not offered.
std::optional<std::uint16_t> baud_code(std::uint32_t baud);
std::optional<Command> set_baud_rate(std::uint32_t baud);

}  // namespace takens::drivers::witmotion
