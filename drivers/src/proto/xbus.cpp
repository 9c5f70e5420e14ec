// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/proto/xbus.hpp"

#include <bit>
#include <cmath>
#include <cstring>

#include "takens/drivers/proto/detail/bytes.hpp"

namespace takens::drivers::xbus {

std::uint8_t checksum_for(std::span<const std::uint8_t> bytes) {
  unsigned sum = 0;
  for (std::uint8_t b : bytes) sum += b;
  return static_cast<std::uint8_t>((0x100u - (sum & 0xFFu)) & 0xFFu);
}

namespace {
// Header size and data length of a message whose first `n` bytes are at p (n >= 4);
// returns false when the extended length bytes are not there yet.
bool header(const std::uint8_t* p, std::size_t n, std::size_t& header_size, std::size_t& len) {
  if (p[3] != 0xFF) {
    header_size = 4;
    len = p[3];
    return true;
  }
  if (n < 6) return false;
  header_size = 6;
  len = detail::load_u16_be(p + 4);
  return true;
}
bool sum_is_zero(const std::uint8_t* p, std::size_t n) {
  unsigned sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += p[i];
  return (sum & 0xFFu) == 0;
}
}  // namespace

ParseStatus parse_message(std::span<const std::uint8_t> b, Message& out, std::size_t& consumed) {
  consumed = 0;
  if (b.size() >= 1 && b[0] != kPreamble) return ParseStatus::kBadPreamble;
  if (b.size() >= 2 && b[1] != kBusId) return ParseStatus::kBadPreamble;
  if (b.size() < 4) return ParseStatus::kTruncated;
  std::size_t hs = 0, len = 0;
  if (!header(b.data(), b.size(), hs, len)) return ParseStatus::kTruncated;
  if (len > kMaxDataLength) return ParseStatus::kTooLong;
  const std::size_t total = hs + len + 1;
  if (b.size() < total) return ParseStatus::kTruncated;
  if (!sum_is_zero(b.data() + 1, total - 1)) return ParseStatus::kBadChecksum;
  out.mid = b[2];
  out.data = b.subspan(hs, len);
  out.wire_size = total;
  consumed = total;
  return ParseStatus::kOk;
}

std::size_t Decoder::needed() const {
  if (n_ < 4) return 0;
  std::size_t hs = 0, len = 0;
  if (!header(buf_.data(), n_, hs, len)) return 0;
  return hs + len + 1;
}

// Whether buf_[start..start+len) can be the beginning of a message: 0 yes, 1 no (preamble or bus
// id), 2 no (announced length too long).
int Decoder::prefix_check(std::size_t start, std::size_t len) const {
  if (len >= 1 && buf_[start] != kPreamble) return 1;
  if (len >= 2 && buf_[start + 1] != kBusId) return 1;
  if (len >= 6 && buf_[start + 3] == 0xFF && detail::load_u16_be(&buf_[start + 4]) > kMaxDataLength)
    return 2;
  return 0;
}

void Decoder::resync() {
  std::size_t start = 1;
  while (start < n_ && prefix_check(start, n_ - start) != 0) ++start;
  stats_.bytes_skipped += start;
  skipped_since_ok_ = true;
  std::memmove(buf_.data(), buf_.data() + start, n_ - start);
  n_ -= start;
}

std::optional<Message> Decoder::examine() {
  for (;;) {
    if (n_ == 0) return std::nullopt;
    if (const int c = prefix_check(0, n_); c != 0) {
      if (c == 2) ++stats_.too_long;
      resync();
      continue;
    }
    const std::size_t want = needed();
    if (want == 0 || n_ < want) return std::nullopt;
    if (!sum_is_zero(buf_.data() + 1, want - 1)) {
      ++stats_.bad_checksum;
      resync();
      continue;
    }
    Message m;
    m.mid = buf_[2];
    const std::size_t hs = buf_[3] == 0xFF ? 6 : 4;
    m.data = std::span<const std::uint8_t>(buf_.data() + hs, want - hs - 1);
    m.wire_size = want;
    consumed_ = want;
    ++stats_.frames_ok;
    if (skipped_since_ok_) ++stats_.resyncs;
    skipped_since_ok_ = false;
    return m;
  }
}

std::optional<Message> Decoder::next(std::span<const std::uint8_t>& in) {
  if (consumed_ > 0) {  // drop the message returned by the previous call
    std::memmove(buf_.data(), buf_.data() + consumed_, n_ - consumed_);
    n_ -= consumed_;
    consumed_ = 0;
  }
  std::size_t used = 0;
  for (;;) {
    if (auto m = examine()) {
      in = in.subspan(used);
      return m;
    }
    if (used == in.size()) break;
    // Copy as much of a message's body as the input holds, or one header byte.
    const std::size_t want = needed();
    std::size_t take = want > n_ ? want - n_ : 1;
    if (take > in.size() - used) take = in.size() - used;
    std::memcpy(buf_.data() + n_, in.data() + used, take);
    n_ += take;
    used += take;
    stats_.bytes_in += take;
  }
  in = in.subspan(used);
  return std::nullopt;
}

std::optional<Message> Decoder::finish() {
  if (consumed_ > 0) {
    std::memmove(buf_.data(), buf_.data() + consumed_, n_ - consumed_);
    n_ -= consumed_;
    consumed_ = 0;
    if (auto m = examine()) return m;
  }
  // What is left is a partial message; drop it, but look for whole ones inside it.
  while (n_ > 0) {
    ++stats_.truncated;
    resync();
    if (auto m = examine()) return m;
  }
  return std::nullopt;
}

void Decoder::reset() {
  n_ = 0;
  consumed_ = 0;
  skipped_since_ok_ = false;
  stats_ = {};
}

// --- MTData2 -----------------------------------------------------------------------------

double fixed1220(const std::uint8_t* p) {
  return static_cast<std::int32_t>(detail::load_u32_be(p)) / 1048576.0;
}

double fixed1632(const std::uint8_t* p) {
  const std::uint32_t frac = detail::load_u32_be(p);
  const auto integer = static_cast<std::int16_t>(detail::load_u16_be(p + 4));
  return integer + frac / 4294967296.0;
}

namespace {

std::size_t width(Precision p) {
  switch (p) {
    case Precision::kFloat32:
    case Precision::kFixed1220:
      return 4;
    case Precision::kFixed1632:
      return 6;
    case Precision::kFloat64:
      return 8;
  }
  return 4;
}

double value_at(const std::uint8_t* p, Precision prec) {
  switch (prec) {
    case Precision::kFloat32:
      return detail::load_f32_be(p);
    case Precision::kFixed1220:
      return fixed1220(p);
    case Precision::kFixed1632:
      return fixed1632(p);
    case Precision::kFloat64:
      return detail::load_f64_be(p);
  }
  return 0.0;
}

enum class Item : std::uint8_t { kGood, kBadSize, kNonFinite };

template <std::size_t N>
Item decode_values(std::uint16_t id, std::span<const std::uint8_t> payload,
                   std::optional<Values<N>>& out) {
  Values<N> v;
  v.precision = static_cast<Precision>(id & 0x3u);
  const unsigned frame_bits = (id >> 2) & 0x3u;
  if (frame_bits == 3) return Item::kBadSize;  // reserved
  v.frame = static_cast<CoordinateFrame>(frame_bits);
  const std::size_t w = width(v.precision);
  if (payload.size() != N * w) return Item::kBadSize;
  for (std::size_t i = 0; i < N; ++i) {
    v.v[i] = value_at(payload.data() + i * w, v.precision);
    // A float NaN or inf is not a measurement: the item is dropped (counted), never passed on.
    if (!std::isfinite(v.v[i])) return Item::kNonFinite;
  }
  out = v;
  return Item::kGood;
}

Item sized(bool good) {
  return good ? Item::kGood : Item::kBadSize;
}

}  // namespace

const char* to_string(AccelQuantity q) {
  switch (q) {
    case AccelQuantity::kNone:
      return "none";
    case AccelQuantity::kAcceleration:
      return "Acceleration (0x4020)";
    case AccelQuantity::kAccelerationHr:
      return "AccelerationHR (0x4040)";
    case AccelQuantity::kFreeAcceleration:
      return "FreeAcceleration (0x4030)";
  }
  return "none";
}

AccelQuantity MtData2::accel_quantity() const {
  if (acceleration_mps2) return AccelQuantity::kAcceleration;
  if (acceleration_hr_mps2) return AccelQuantity::kAccelerationHr;
  if (free_acceleration_mps2) return AccelQuantity::kFreeAcceleration;
  return AccelQuantity::kNone;
}

MtData2Status decode_mtdata2(std::span<const std::uint8_t> data, MtData2& out) {
  MtData2Status st;
  bool gnss = false, inertial = false;
  std::size_t i = 0;
  while (i < data.size()) {
    if (data.size() - i < 3) {
      st.truncated = true;
      break;
    }
    const std::uint16_t id = detail::load_u16_be(&data[i]);
    const std::size_t size = data[i + 2];
    if (data.size() - i - 3 < size) {
      st.truncated = true;
      break;
    }
    const auto payload = data.subspan(i + 3, size);
    const std::uint8_t* p = payload.data();
    i += 3 + size;
    ++st.items;
    const std::uint16_t type = id & 0xFFF0u;
    // Orientation (0x2xxx), acceleration (0x4xxx), angular velocity (0x8xxx) and magnetic
    // (0xCxxx) items make a message an inertial one, whose SampleTimeFine is the sample's.
    const unsigned group = type >> 12;
    if (group == 0x2 || group == 0x4 || group == 0x8 || group == 0xC) inertial = true;
    bool known = true;
    Item r = Item::kGood;
    switch (type) {
      case data_id::kPacketCounter:
        if ((r = sized(size == 2)) == Item::kGood) out.packet_counter = detail::load_u16_be(p);
        break;
      case data_id::kSampleTimeFine:
        if ((r = sized(size == 4)) == Item::kGood) out.sample_time_fine = detail::load_u32_be(p);
        break;
      case data_id::kSampleTimeCoarse:
        if ((r = sized(size == 4)) == Item::kGood) out.sample_time_coarse = detail::load_u32_be(p);
        break;
      case data_id::kUtcTime:
        if ((r = sized(size == 12)) == Item::kGood)
          out.utc_time = UtcTime{detail::load_u32_be(p),
                                 detail::load_u16_be(p + 4),
                                 p[6],
                                 p[7],
                                 p[8],
                                 p[9],
                                 p[10],
                                 p[11]};
        break;
      case data_id::kBaroPressure:
        if ((r = sized(size == 4)) == Item::kGood) out.baro_pressure_pa = detail::load_u32_be(p);
        break;
      case data_id::kStatusWord:
        if ((r = sized(size == 4)) == Item::kGood) out.status_word = detail::load_u32_be(p);
        break;
      case data_id::kStatusByte:
        if ((r = sized(size == 1)) == Item::kGood) out.status_byte = p[0];
        break;
      case data_id::kGnssPvtData:
      case data_id::kGnssSatInfo:
        gnss = true;
        known = false;
        ++st.skipped;
        break;
      case data_id::kTemperature:
        r = decode_values(id, payload, out.temperature_degc);
        break;
      case data_id::kAcceleration:
        r = decode_values(id, payload, out.acceleration_mps2);
        break;
      case data_id::kFreeAcceleration:
        r = decode_values(id, payload, out.free_acceleration_mps2);
        break;
      case data_id::kAccelerationHr:
        r = decode_values(id, payload, out.acceleration_hr_mps2);
        break;
      case data_id::kRateOfTurn:
        r = decode_values(id, payload, out.rate_of_turn_radps);
        break;
      case data_id::kRateOfTurnHr:
        r = decode_values(id, payload, out.rate_of_turn_hr_radps);
        break;
      case data_id::kDeltaV:
        r = decode_values(id, payload, out.delta_v_mps);
        break;
      case data_id::kMagneticField:
        r = decode_values(id, payload, out.magnetic_field_au);
        break;
      case data_id::kQuaternion:
        r = decode_values(id, payload, out.quaternion);
        break;
      case data_id::kDeltaQ:
        r = decode_values(id, payload, out.delta_q);
        break;
      case data_id::kEulerAngles:
        r = decode_values(id, payload, out.euler_deg);
        break;
      case data_id::kRotationMatrix:
        r = decode_values(id, payload, out.rotation_matrix);
        break;
      case data_id::kLatLon:
        r = decode_values(id, payload, out.lat_lon_deg);
        break;
      case data_id::kAltitudeEllipsoid:
        r = decode_values(id, payload, out.altitude_ellipsoid_m);
        break;
      case data_id::kPositionEcef:
        r = decode_values(id, payload, out.position_ecef_m);
        break;
      case data_id::kVelocityXyz:
        r = decode_values(id, payload, out.velocity_mps);
        break;
      default:
        known = false;
        ++st.unknown;
        break;
    }
    if (!known) continue;
    if (r == Item::kGood)
      ++st.decoded;
    else if (r == Item::kBadSize)
      ++st.bad_size;
    else
      ++st.non_finite;
  }
  out.gnss_only = gnss && !inertial;
  return st;
}

AccelerationPicker::Pick AccelerationPicker::pick(const MtData2& m) {
  Pick out;
  out.quantity = m.accel_quantity();
  if (const auto t = m.clock_ticks()) {
    out.has_time = true;
    out.device_time_us = std::uint64_t{*t} * 100;
  }
  if (m.gnss_only) {
    ++skipped_gnss_;
    return out;
  }
  switch (out.quantity) {
    case AccelQuantity::kNone:
      return out;
    case AccelQuantity::kAcceleration:
      seen_acceleration_ = true;
      ++recorded_;
      out.action = Action::kRecord;
      out.accel_mps2 = m.acceleration_mps2->v;
      return out;
    case AccelQuantity::kAccelerationHr:
      ++skipped_hr_;
      break;
    case AccelQuantity::kFreeAcceleration:
      ++skipped_free_;
      break;
  }
  if (seen_acceleration_) return out;
  ++without_;
  bool refuse = without_ >= kRefuseAfterMessages;
  if (m.sample_time_fine) {  // device time, when there is one (unsigned: the clock's wrap)
    if (!first_without_ticks_) first_without_ticks_ = *m.sample_time_fine;
    refuse = *m.sample_time_fine - *first_without_ticks_ >= refuse_after_ticks_;
  }
  last_without_ = out.quantity;
  if (!refuse) return out;
  out.action = Action::kRefuse;
  out.message = refusal_message(out.quantity);
  return out;
}

const char* AccelerationPicker::refusal_message(AccelQuantity q) {
  return q == AccelQuantity::kFreeAcceleration
             ? "the device sends FreeAcceleration (0x4030: earth frame, gravity removed) and no "
               "Acceleration (0x4020): configure Acceleration output (takens record --configure "
               "does; or MT Manager, Device Settings, Output Configuration, Inertial Data, "
               "Acceleration); a log with frame 'sensor' never holds free acceleration"
             : "the device sends AccelerationHR (0x4040) and no Acceleration (0x4020): configure "
               "Acceleration output at the recording rate (takens record --configure does; or MT "
               "Manager, Device Settings, Output Configuration, Inertial Data, Acceleration)";
}

void AccelerationPicker::set_rate_hz(double rate_hz) {
  if (!(rate_hz > 0)) return;
  const double ticks = std::ceil(kRefuseAfterPeriods * 10000.0 / rate_hz);
  refuse_after_ticks_ = ticks >= kRefuseAfterTicks
                            ? kRefuseAfterTicks
                            : static_cast<std::uint32_t>(ticks < 1 ? 1 : ticks);
}

const char* AccelerationPicker::refusal_at_end() const {
  if (seen_acceleration_ || without_ == 0) return nullptr;
  return refusal_message(last_without_);
}

// --- Encoders ----------------------------------------------------------------------------

std::size_t encode_message(std::uint8_t mid, std::span<const std::uint8_t> data,
                           std::span<std::uint8_t> out) {
  if (data.size() > kMaxDataLength) return 0;
  const bool ext = data.size() >= 0xFF;
  const std::size_t hs = ext ? 6 : 4;
  const std::size_t total = hs + data.size() + 1;
  if (out.size() < total) return 0;
  out[0] = kPreamble;
  out[1] = kBusId;
  out[2] = mid;
  if (ext) {
    out[3] = 0xFF;
    detail::store_u16_be(&out[4], static_cast<std::uint16_t>(data.size()));
  } else {
    out[3] = static_cast<std::uint8_t>(data.size());
  }
  if (!data.empty()) std::memcpy(out.data() + hs, data.data(), data.size());
  out[total - 1] = checksum_for(out.subspan(1, total - 2));
  return total;
}

std::array<std::uint8_t, 5> go_to_config() {
  std::array<std::uint8_t, 5> m{};
  encode_message(static_cast<std::uint8_t>(Mid::kGoToConfig), {}, m);
  return m;
}

std::array<std::uint8_t, 5> go_to_measurement() {
  std::array<std::uint8_t, 5> m{};
  encode_message(static_cast<std::uint8_t>(Mid::kGoToMeasurement), {}, m);
  return m;
}

std::array<std::uint8_t, 5> req_did() {
  std::array<std::uint8_t, 5> m{};
  encode_message(static_cast<std::uint8_t>(Mid::kReqDid), {}, m);
  return m;
}

std::optional<DeviceId> device_id(const Message& m) {
  if (!m.is(Mid::kDeviceId) && !m.is(Mid::kInitMtResults)) return std::nullopt;
  if (m.data.size() != 4 && m.data.size() != 8) return std::nullopt;
  DeviceId id;
  id.size = static_cast<std::uint8_t>(m.data.size());
  std::memcpy(id.bytes.data(), m.data.data(), m.data.size());
  return id;
}

std::array<char, 17> device_id_text(const DeviceId& id) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::array<char, 17> t{};
  for (std::size_t i = 0; i < id.size && i < id.bytes.size(); ++i) {
    t[2 * i] = kHex[id.bytes[i] >> 4];
    t[2 * i + 1] = kHex[id.bytes[i] & 0x0F];
  }
  return t;
}

std::size_t encode_device_id(const DeviceId& id, std::span<std::uint8_t> out) {
  return encode_message(static_cast<std::uint8_t>(Mid::kDeviceId),
                        std::span<const std::uint8_t>(id.bytes.data(), id.size), out);
}

std::size_t encode_mtdata2_acceleration(std::uint16_t packet_counter,
                                        std::uint32_t sample_time_fine,
                                        const std::array<double, 3>& accel_mps2,
                                        std::span<std::uint8_t> out, std::uint16_t accel_id) {
  std::array<std::uint8_t, 5 + 7 + 15> d{};
  std::size_t i = 0;
  auto put16 = [&](std::uint16_t v) {
    detail::store_u16_be(&d[i], v);
    i += 2;
  };
  auto put32 = [&](std::uint32_t v) {
    put16(static_cast<std::uint16_t>(v >> 16));
    put16(static_cast<std::uint16_t>(v & 0xFFFFu));
  };
  put16(data_id::kPacketCounter);
  d[i++] = 2;
  put16(packet_counter);
  put16(data_id::kSampleTimeFine);
  d[i++] = 4;
  put32(sample_time_fine);
  put16(accel_id);
  d[i++] = 12;
  for (double a : accel_mps2) put32(std::bit_cast<std::uint32_t>(static_cast<float>(a)));
  return encode_message(static_cast<std::uint8_t>(Mid::kMtData2), d, out);
}

std::size_t set_output_configuration(std::span<const OutputSetting> settings,
                                     std::span<std::uint8_t> out) {
  const std::size_t len = settings.size() * 4;
  if (len > kMaxDataLength) return 0;
  const std::size_t hs = len >= 0xFF ? 6 : 4;
  if (out.size() < hs + len + 1) return 0;
  // Build the data in place after the header, then frame it.
  std::array<std::uint8_t, kMaxDataLength> data{};
  for (std::size_t i = 0; i < settings.size(); ++i) {
    detail::store_u16_be(&data[4 * i], settings[i].data_id);
    detail::store_u16_be(&data[4 * i + 2], settings[i].rate_hz);
  }
  return encode_message(static_cast<std::uint8_t>(Mid::kSetOutputConfiguration),
                        std::span<const std::uint8_t>(data.data(), len), out);
}

}  // namespace takens::drivers::xbus
