// SPDX-License-Identifier: Apache-2.0
// Xsens Xbus protocol (MTi 1/10/100/600 series, MTw): a streaming decoder of the messages
// `FA FF MID LEN [LENH LENL when LEN = 0xFF] data CS`, a decoder of MTData2 (0x36) data items
// into SI values, and encoders of the configuration messages.
//
// Cost: the message decoder holds one buffer of kMaxDataLength + 7 bytes, allocates
// nothing and touches each byte once; after a bad checksum it re-scans the bytes it already holds
// for the next preamble (so a valid message hidden in a corrupt one is still found). A message's
// data span points into the decoder's buffer and is valid until the next call to next().
// decode_mtdata2() is a single pass over the data items, no allocation.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace takens::drivers::xbus {

inline constexpr std::uint8_t kPreamble = 0xFA;
inline constexpr std::uint8_t kBusId = 0xFF;         // master device
inline constexpr std::size_t kMaxDataLength = 2048;  // largest data field the decoder accepts
inline constexpr std::size_t kMaxMessageSize = kMaxDataLength + 7;

// Message identifiers used here (an acknowledgement is the request's MID + 1).
enum class Mid : std::uint8_t {
  kWakeUp = 0x3E,
  kGoToConfig = 0x30,
  kGoToConfigAck = 0x31,
  kGoToMeasurement = 0x10,
  kGoToMeasurementAck = 0x11,
  kReqDid = 0x00,
  kDeviceId = 0x01,
  kInitMt = 0x02,
  kInitMtResults = 0x03,
  kReqFwRev = 0x12,
  kFirmwareRev = 0x13,
  kSetOutputConfiguration = 0xC0,
  kOutputConfiguration = 0xC1,
  kError = 0x42,
  kMtData2 = 0x36,
};

struct Message {
  std::uint8_t mid = 0;
  std::span<const std::uint8_t> data;  // into the decoder's buffer (or the caller's bytes)
  std::size_t wire_size = 0;           // bytes on the wire, preamble to checksum
  bool is(Mid m) const { return mid == static_cast<std::uint8_t>(m); }
};

// Whether `m` acknowledges a request with MID `request` (acknowledgements are MID + 1).
inline bool is_ack(std::uint8_t request, const Message& m) {
  return m.mid == static_cast<std::uint8_t>(request + 1);
}
// The error code of an Error (0x42) message, if `m` is one (0 when it carries no byte).
inline std::optional<std::uint8_t> error_code(const Message& m) {
  if (!m.is(Mid::kError)) return std::nullopt;
  return m.data.empty() ? std::uint8_t{0} : m.data[0];
}

// Sum of the bytes after the preamble, excluding the checksum, negated: the checksum byte.
std::uint8_t checksum_for(std::span<const std::uint8_t> bid_to_last_data_byte);

enum class ParseStatus : std::uint8_t { kOk, kTruncated, kBadPreamble, kBadChecksum, kTooLong };
// Parses one whole message at the start of `bytes` (no resynchronisation). On kOk, `out` is the
// message and `consumed` its size in bytes.
ParseStatus parse_message(std::span<const std::uint8_t> bytes, Message& out, std::size_t& consumed);

struct Stats {
  std::uint64_t bytes_in = 0;
  std::uint64_t bytes_skipped = 0;  // bytes not part of any good message
  std::uint64_t frames_ok = 0;      // messages with a good checksum
  std::uint64_t bad_checksum = 0;
  std::uint64_t too_long = 0;   // announced data length > kMaxDataLength
  std::uint64_t resyncs = 0;    // good messages that followed skipped bytes
  std::uint64_t truncated = 0;  // partial messages dropped by finish()
};

class Decoder {
 public:
  // Consumes bytes from the front of `in` until one good message is complete (returned, `in`
  // advanced past it) or `in` is empty (nullopt).
  std::optional<Message> next(std::span<const std::uint8_t>& in);
  // End of stream: drops the partial message at the front (counted as truncated) and returns the
  // whole messages found in the bytes it held, one per call, until nullopt.
  std::optional<Message> finish();
  void reset();
  const Stats& stats() const { return stats_; }
  // Bytes held that are not yet part of a returned message.
  std::size_t pending() const { return n_ - consumed_; }

 private:
  // Bytes the message in buf_ needs in total, or 0 when the header is not complete yet.
  std::size_t needed() const;
  int prefix_check(std::size_t start, std::size_t len) const;
  void resync();
  std::optional<Message> examine();
  std::array<std::uint8_t, kMaxMessageSize> buf_{};
  std::size_t n_ = 0;
  std::size_t consumed_ = 0;  // size of the message returned last, still at the buffer's front
  bool skipped_since_ok_ = false;
  Stats stats_;
};

// --- MTData2 -----------------------------------------------------------------------------

// Data identifiers (group/type; the low nibble carries precision and coordinate frame).
namespace data_id {
inline constexpr std::uint16_t kTemperature = 0x0810;
inline constexpr std::uint16_t kUtcTime = 0x1010;
inline constexpr std::uint16_t kPacketCounter = 0x1020;
inline constexpr std::uint16_t kSampleTimeFine = 0x1060;
inline constexpr std::uint16_t kSampleTimeCoarse = 0x1070;
inline constexpr std::uint16_t kQuaternion = 0x2010;
inline constexpr std::uint16_t kRotationMatrix = 0x2020;
inline constexpr std::uint16_t kEulerAngles = 0x2030;
inline constexpr std::uint16_t kBaroPressure = 0x3010;
inline constexpr std::uint16_t kDeltaV = 0x4010;
inline constexpr std::uint16_t kAcceleration = 0x4020;      // sensor frame, gravity included
inline constexpr std::uint16_t kFreeAcceleration = 0x4030;  // earth frame, gravity removed
inline constexpr std::uint16_t kAccelerationHr = 0x4040;    // sensor frame, high rate
inline constexpr std::uint16_t kAltitudeEllipsoid = 0x5020;
inline constexpr std::uint16_t kPositionEcef = 0x5030;  // x, y, z in metres, earth-centred
inline constexpr std::uint16_t kLatLon = 0x5040;
inline constexpr std::uint16_t kGnssPvtData = 0x7010;  // skipped by name (94 bytes of u-blox PVT)
inline constexpr std::uint16_t kGnssSatInfo = 0x7020;  // skipped by name
inline constexpr std::uint16_t kRateOfTurn = 0x8020;
inline constexpr std::uint16_t kDeltaQ = 0x8030;
inline constexpr std::uint16_t kRateOfTurnHr = 0x8040;
inline constexpr std::uint16_t kMagneticField = 0xC020;
inline constexpr std::uint16_t kVelocityXyz = 0xD010;
inline constexpr std::uint16_t kStatusByte = 0xE010;
inline constexpr std::uint16_t kStatusWord = 0xE020;
}  // namespace data_id

enum class Precision : std::uint8_t { kFloat32 = 0, kFixed1220 = 1, kFixed1632 = 2, kFloat64 = 3 };
enum class CoordinateFrame : std::uint8_t { kEnu = 0, kNed = 1, kNwu = 2 };

template <std::size_t N>
struct Values {
  std::array<double, N> v{};
  Precision precision = Precision::kFloat32;
  CoordinateFrame frame = CoordinateFrame::kEnu;
};

// UtcTime (0x1010) as sent: nanoseconds within the second, date and time, validity flags.
struct UtcTime {
  std::uint32_t nanosecond = 0;
  std::uint16_t year = 0;
  std::uint8_t month = 0, day = 0, hour = 0, minute = 0, second = 0;
  std::uint8_t flags = 0;  // bit 0 valid date, 1 valid time of day, 2 fully resolved (UTC)
};

// Which acceleration a sample holds. Only kAcceleration and kAccelerationHr are what a log
// with `frame: sensor` means (sensor axes, gravity included); kFreeAcceleration is in the earth
// frame with gravity removed and must never be written as if it were.
enum class AccelQuantity : std::uint8_t {
  kNone,
  kAcceleration,      // 0x4020
  kAccelerationHr,    // 0x4040
  kFreeAcceleration,  // 0x4030
};
const char* to_string(AccelQuantity q);  // "Acceleration (0x4020)", ...

struct MtData2 {
  std::optional<std::uint16_t> packet_counter;
  std::optional<std::uint32_t> sample_time_fine;    // 10 kHz ticks
  std::optional<std::uint32_t> sample_time_coarse;  // seconds
  std::optional<UtcTime> utc_time;
  std::optional<Values<3>> acceleration_mps2;
  std::optional<Values<3>> free_acceleration_mps2;
  std::optional<Values<3>> acceleration_hr_mps2;
  std::optional<Values<3>> rate_of_turn_radps;
  std::optional<Values<3>> rate_of_turn_hr_radps;
  std::optional<Values<2>> lat_lon_deg;
  std::optional<Values<1>> altitude_ellipsoid_m;
  std::optional<Values<3>> position_ecef_m;
  std::optional<Values<3>> velocity_mps;  // VelocityXYZ, in the frame of its bits
  std::optional<Values<3>> delta_v_mps;
  std::optional<Values<3>> magnetic_field_au;  // arbitrary units (normalised to the field)
  std::optional<Values<4>> quaternion;         // q0 (w), q1, q2, q3
  std::optional<Values<4>> delta_q;
  std::optional<Values<3>> euler_deg;        // roll, pitch, yaw
  std::optional<Values<9>> rotation_matrix;  // column-major, as sent
  std::optional<Values<1>> temperature_degc;
  std::optional<std::uint32_t> baro_pressure_pa;
  std::optional<std::uint32_t> status_word;
  std::optional<std::uint8_t> status_byte;  // the low byte of StatusWord
  // GNSS data (GnssPvtData / GnssSatInfo) came with no inertial or orientation item. An MTi-G
  // sends these between its inertial messages with a SampleTimeFine of the GNSS epoch, which
  // goes back (by how much in the real captures: drivers/README.md): it is not the
  // time of an inertial sample and must not move a device clock (see clock_ticks()).
  bool gnss_only = false;

  // The acceleration this message holds, best first: Acceleration, AccelerationHR, then
  // FreeAcceleration.
  AccelQuantity accel_quantity() const;
  // SampleTimeFine when it is the time of an inertial sample: nullopt without it and for a
  // gnss_only message.
  std::optional<std::uint32_t> clock_ticks() const {
    return gnss_only ? std::nullopt : sample_time_fine;
  }
};

struct MtData2Status {
  std::uint16_t items = 0;       // items walked
  std::uint16_t decoded = 0;     // items decoded into MtData2
  std::uint16_t skipped = 0;     // ids known by name and skipped (GnssPvtData, GnssSatInfo)
  std::uint16_t unknown = 0;     // ids this decoder does not know (skipped by their size)
  std::uint16_t bad_size = 0;    // known ids whose size does not match their precision
  std::uint16_t non_finite = 0;  // float items holding NaN or inf (dropped, not decoded)
  bool truncated = false;        // the last item ran past the data (decoding stopped there)
  bool ok() const { return !truncated && bad_size == 0 && non_finite == 0; }
};

MtData2Status decode_mtdata2(std::span<const std::uint8_t> data, MtData2& out);

// --- What a recorder writes ---------------------------------------------------------------

// The recorder's choice for one MTData2 message, per device connection (reset() on a new one):
// a log of `frame: sensor` holds Acceleration (sensor axes, gravity included), never
// FreeAcceleration. Decision: a device that sends acceleration but no Acceleration is
// refused with a message saying what to configure, rather than recorded with another frame:
// one log has one frame for all its devices, and everything downstream (the simulator's imu
// model, the forecasts' scores) assumes gravity is in the values. AccelerationHR is sensor-frame
// acceleration too, at a higher rate and filtered differently: a message that has only
// AccelerationHR is skipped (with both configured, HR-only messages come between the
// Acceleration ones; writing both would mix two rates and two filters), and a device sending no
// Acceleration at all is refused. Cost: a few comparisons per message, no allocation.
class AccelerationPicker {
 public:
  enum class Action : std::uint8_t {
    kRecord,  // write `accel_mps2` at `device_time_us` (when has_time)
    kSkip,    // nothing to write from this message (no acceleration, gnss_only, HR or free only)
    kRefuse,  // the device is not configured to send Acceleration: stop with `message`
  };
  struct Pick {
    Action action = Action::kSkip;
    AccelQuantity quantity = AccelQuantity::kNone;  // what the message held
    std::array<double, 3> accel_mps2{};
    bool has_time = false;  // SampleTimeFine present and not gnss_only
    std::uint64_t device_time_us = 0;
    const char* frame = "sensor";  // the log's `frame` for what is recorded
    const char* message = "";      // for kRefuse: why, and what to configure
  };
  // Messages with acceleration but no Acceleration, spanning this much SampleTimeFine (this
  // many messages when they carry no time) with no Acceleration since reset(), refuse the
  // device: one second when the recording's rate is not known, so Acceleration at 1 Hz or more
  // beside faster HR or free output passes; kRefuseAfterPeriods frame periods of the recording
  // when it is (set_rate_hz): a recording needs Acceleration at its own rate, and a device that
  // sends none is refused within a few frames, not after a second of data.
  static constexpr std::uint32_t kRefuseAfterTicks = 10000;
  static constexpr std::uint32_t kRefuseAfterMessages = 100;
  static constexpr std::uint32_t kRefuseAfterPeriods = 5;
  void set_rate_hz(double rate_hz);

  Pick pick(const MtData2& m);
  // When the stream ends before the refusal's span: the refusal's message if every message with
  // acceleration held none of it as Acceleration (a short stream of FreeAcceleration is refused
  // too, not recorded as nothing); nullptr otherwise.
  const char* refusal_at_end() const;
  void reset() {
    const std::uint32_t window = refuse_after_ticks_;
    *this = AccelerationPicker{};
    refuse_after_ticks_ = window;
  }
  std::uint64_t recorded() const { return recorded_; }
  std::uint64_t skipped_free() const { return skipped_free_; }  // FreeAcceleration only
  std::uint64_t skipped_hr() const { return skipped_hr_; }      // AccelerationHR only
  std::uint64_t skipped_gnss() const { return skipped_gnss_; }  // gnss_only messages

 private:
  static const char* refusal_message(AccelQuantity q);
  std::uint32_t refuse_after_ticks_ = kRefuseAfterTicks;
  bool seen_acceleration_ = false;
  std::uint32_t without_ = 0;  // messages with acceleration, none of it Acceleration
  AccelQuantity last_without_ = AccelQuantity::kNone;  // what the last of them held
  std::optional<std::uint32_t> first_without_ticks_;
  std::uint64_t recorded_ = 0, skipped_free_ = 0, skipped_hr_ = 0, skipped_gnss_ = 0;
};

// Fixed-point conversions as the MTi sends them (big endian).
double fixed1220(const std::uint8_t* p);  // int32 / 2^20
double fixed1632(const std::uint8_t* p);  // 4 bytes fraction, then int16 integer part

// --- Encoders ----------------------------------------------------------------------------

// Writes FA FF mid len [ext] data cs into `out`; returns the size, or 0 when `out` is too small
// or data is longer than kMaxDataLength.
std::size_t encode_message(std::uint8_t mid, std::span<const std::uint8_t> data,
                           std::span<std::uint8_t> out);

std::array<std::uint8_t, 5> go_to_config();       // FA FF 30 00 D1
std::array<std::uint8_t, 5> go_to_measurement();  // FA FF 10 00 F1
std::array<std::uint8_t, 5> req_did();            // FA FF 00 00 01 (answered in config mode)

// --- Device identifier ---------------------------------------------------------------------

// What tells one MTi from another: its DeviceID, 4 bytes big endian (8 on the MTi 600 series
// and later), printed by MT Manager in upper-case hex ("037003F8"). An MTi sends it in a
// DeviceID message (0x01, the answer to ReqDID 0x00) and in InitMTResults (0x03).
struct DeviceId {
  std::array<std::uint8_t, 8> bytes{};
  std::uint8_t size = 0;  // 4 or 8
  bool operator==(const DeviceId&) const = default;
};
// The DeviceID that `m` carries, if it is a DeviceID or InitMTResults message of 4 or 8 bytes.
std::optional<DeviceId> device_id(const Message& m);
// As MT Manager prints it: "037003F8".
std::array<char, 17> device_id_text(const DeviceId& id);
// A DeviceID message (0x01) holding `id`; 0 when out is too small.
std::size_t encode_device_id(const DeviceId& id, std::span<std::uint8_t> out);

struct OutputSetting {
  std::uint16_t data_id = 0;  // with precision/frame bits
  std::uint16_t rate_hz = 0;  // 0xFFFF: every sample (counters, status)
};
// An MTData2 message as an MTi sends it in measurement mode: PacketCounter, SampleTimeFine
// (10 kHz ticks) and Acceleration (float32, ENU; or another 3-float item given as `accel_id`,
// e.g. data_id::kFreeAcceleration): 32 bytes on the wire; 0 when out is too small.
std::size_t encode_mtdata2_acceleration(std::uint16_t packet_counter,
                                        std::uint32_t sample_time_fine,
                                        const std::array<double, 3>& accel_mps2,
                                        std::span<std::uint8_t> out,
                                        std::uint16_t accel_id = data_id::kAcceleration);

// SetOutputConfiguration (0xC0) with (data id, rate) pairs; 0 when out is too small.
std::size_t set_output_configuration(std::span<const OutputSetting> settings,
                                     std::span<std::uint8_t> out);

}  // namespace takens::drivers::xbus
