// SPDX-License-Identifier: Apache-2.0
// The Takens suit protocol (docs/suit-protocol.md): a hub streams several body-worn sensors in
// sync over USB bulk or a serial line. Frames are COBS-encoded (payload + CRC-16/CCITT-FALSE)
// and end with a 0x00 delimiter; the payload is a 12-byte header (version, type, sequence number,
// device timestamp in microseconds) and a body: identity, sample batch, configuration or error.
// Here: COBS and the CRC, one encoder per message type, and a streaming decoder.
//
// Cost: the decoder holds one encoded-frame buffer (kMaxEncodedSize bytes) and one decoded
// Message (fixed capacity: kMaxSensors sensors x kMaxSamples samples); no
// allocation; each byte is copied once into the buffer and decoded once at its delimiter. A
// frame spoiled by garbage or corruption is lost whole and the decoder resynchronises at the
// next 0x00. Encoders write into caller-provided spans and allocate nothing.
#pragma once

#include "takens/drivers/limits.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace takens::drivers::suit {

inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderSize = 12;
inline constexpr std::size_t kMaxPayload = 1024;  // header + body, without the CRC
inline constexpr std::size_t kCrcSize = 2;
// COBS adds one byte per 254 plus one; then the delimiter.
inline constexpr std::size_t kMaxEncodedSize =
    kMaxPayload + kCrcSize + (kMaxPayload + kCrcSize) / 254 + 2;
inline constexpr std::size_t kMaxFrameSize = kMaxEncodedSize + 1;  // with the delimiter
using drivers::kMaxSensors;  // limits.hpp: M17 (17 joints) with margin; see the doc
inline constexpr std::size_t kMaxSamples = 32;
inline constexpr std::size_t kMaxErrorText = 64;

enum class MessageType : std::uint8_t {
  kIdentity = 0x01,
  kSampleBatch = 0x02,
  kConfiguration = 0x03,
  kError = 0x04,
};

enum class SensorKind : std::uint8_t {
  kAccelerometer = 1,  // scale in m/s^2 per count
  kGyroscope = 2,      // rad/s per count
  kMagnetometer = 3,   // microtesla per count
};

struct Header {
  std::uint8_t version = kVersion;
  MessageType type = MessageType::kSampleBatch;
  std::uint16_t sequence = 0;      // per direction, +1 per frame, wraps at 65536
  std::uint64_t timestamp_us = 0;  // device clock, microseconds (of sample 0 in a batch)
};

struct SensorInfo {
  std::uint8_t site_id = 0;  // body site (see docs), unique within a hub
  SensorKind kind = SensorKind::kAccelerometer;
  float scale = 0.0f;  // SI units per count
};

struct Identity {
  std::uint16_t vendor_id = 0, product_id = 0;
  std::array<std::uint8_t, 3> firmware{};  // major, minor, patch
  std::array<char, 16> serial{};           // ASCII, zero padded
  std::uint8_t sensor_count = 0;
  std::array<SensorInfo, kMaxSensors> sensors{};
};

inline constexpr std::uint8_t kFlagSaturated = 1u << 0;  // some sample hit the sensor's range
inline constexpr std::uint8_t kFlagMissing = 1u << 1;    // the sensor did not answer: no samples

struct SensorBlock {
  std::uint8_t site_id = 0;
  SensorKind kind = SensorKind::kAccelerometer;
  std::uint8_t flags = 0;
  float scale = 0.0f;  // SI units per count
  std::array<std::array<std::int16_t, 3>, kMaxSamples> raw{};
  double value(std::size_t sample, std::size_t axis) const {
    return static_cast<double>(raw[sample][axis]) * static_cast<double>(scale);
  }
};

struct SampleBatch {
  std::uint32_t sample_period_us = 0;
  std::uint8_t sample_count = 0;  // per sensor, 1..kMaxSamples
  std::uint8_t sensor_count = 0;  // 1..kMaxSensors
  std::array<SensorBlock, kMaxSensors> sensors{};
};

struct Configuration {
  std::uint16_t rate_hz = 0;
  std::uint8_t batch_size = 0;     // samples per batch
  std::uint32_t sensor_mask = 0;   // bit i: site id i enabled
  std::uint8_t accel_range_g = 0;  // 2, 4, 8, 16
};

// An Error message (0x04) as the hub sent it: a device's report, not a failure of this library
// (that is drivers::Error).
struct DeviceError {
  std::uint8_t code = 0;
  std::uint16_t detail = 0;
  std::uint8_t text_length = 0;
  std::array<char, kMaxErrorText> text{};
};

// A decoded message: header, and the body named by header.type (the others are left as they were).
struct Message {
  Header header;
  Identity identity;
  SampleBatch batch;
  Configuration configuration;
  DeviceError device_error;
};

// CRC-16/CCITT-FALSE: polynomial 0x1021, initial 0xFFFF, no reflection, no final xor
// (check value for "123456789": 0x29B1).
std::uint16_t crc16_ccitt_false(std::span<const std::uint8_t> bytes);

// COBS. Both return the output size, or 0 when `out` is too small (or, decoding, the input is not
// valid COBS). The delimiter is not part of either.
std::size_t cobs_encode(std::span<const std::uint8_t> in, std::span<std::uint8_t> out);
std::size_t cobs_decode(std::span<const std::uint8_t> in, std::span<std::uint8_t> out);

// Encoders: write one whole frame (COBS, CRC, trailing 0x00) into `out` and return its size;
// 0 when a count is out of range, the payload would exceed kMaxPayload, or `out` is too small.
std::size_t encode_identity(const Header& h, const Identity& id, std::span<std::uint8_t> out);
std::size_t encode_batch(const Header& h, const SampleBatch& b, std::span<std::uint8_t> out);
std::size_t encode_configuration(const Header& h, const Configuration& c,
                                 std::span<std::uint8_t> out);
std::size_t encode_error(const Header& h, const DeviceError& e, std::span<std::uint8_t> out);

struct Stats {
  std::uint64_t bytes_in = 0;
  std::uint64_t bytes_skipped = 0;  // bytes of frames that were thrown away (delimiters excluded)
  std::uint64_t frames_ok = 0;
  std::uint64_t empty_frames = 0;  // 0x00 0x00: allowed (a sender flushes with a 0x00)
  std::uint64_t cobs_errors = 0;
  std::uint64_t bad_crc = 0;
  std::uint64_t too_short = 0;  // fewer bytes than a header and CRC
  std::uint64_t too_long = 0;   // no delimiter within kMaxEncodedSize bytes
  std::uint64_t bad_version = 0;
  std::uint64_t unknown_type = 0;
  std::uint64_t malformed = 0;      // body length or counts inconsistent with the type
  std::uint64_t sequence_gaps = 0;  // frames missing between good frames, by sequence number
  std::uint64_t truncated = 0;      // partial frame dropped by finish()
};

class Decoder {
 public:
  // Consumes bytes until one good frame is decoded (returned; valid until the next call) or
  // `in` is empty (nullptr).
  const Message* next(std::span<const std::uint8_t>& in);
  void finish();
  void reset();
  const Stats& stats() const { return stats_; }
  std::size_t pending() const { return n_; }

 private:
  bool decode_frame();  // raw_[0..n_) -> msg_
  std::array<std::uint8_t, kMaxEncodedSize> raw_{};
  std::array<std::uint8_t, kMaxEncodedSize> frame_{};
  std::size_t n_ = 0;
  bool overflow_ = false;  // discarding until the next delimiter
  bool have_sequence_ = false;
  std::uint16_t last_sequence_ = 0;
  Message msg_;
  Stats stats_;
};

}  // namespace takens::drivers::suit
