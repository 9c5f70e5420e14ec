// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/proto/suit.hpp"

#include <algorithm>
#include <cstring>

#include "takens/drivers/proto/detail/bytes.hpp"

namespace takens::drivers::suit {

using namespace takens::drivers::detail;

namespace {
constexpr std::array<std::uint16_t, 256> make_crc_table() {
  std::array<std::uint16_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    auto crc = static_cast<std::uint16_t>(i << 8);
    for (int k = 0; k < 8; ++k)
      crc = static_cast<std::uint16_t>((crc & 0x8000u) ? (crc << 1) ^ 0x1021u : crc << 1);
    t[i] = crc;
  }
  return t;
}
constexpr auto kCrcTable = make_crc_table();
}  // namespace

std::uint16_t crc16_ccitt_false(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = 0xFFFF;
  for (std::uint8_t b : bytes)
    crc = static_cast<std::uint16_t>((crc << 8) ^ kCrcTable[((crc >> 8) ^ b) & 0xFFu]);
  return crc;
}

std::size_t cobs_encode(std::span<const std::uint8_t> in, std::span<std::uint8_t> out) {
  std::size_t o = 1, code_at = 0;
  std::uint8_t code = 1;
  if (out.empty()) return 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      code = 1;
      code_at = o++;
      if (code_at >= out.size()) return 0;
    } else {
      if (o >= out.size()) return 0;
      out[o++] = in[i];
      if (++code == 0xFF) {
        out[code_at] = code;
        code = 1;
        code_at = o++;
        if (code_at >= out.size()) return 0;
      }
    }
  }
  out[code_at] = code;
  return o;
}

std::size_t cobs_decode(std::span<const std::uint8_t> in, std::span<std::uint8_t> out) {
  std::size_t i = 0, o = 0;
  while (i < in.size()) {
    const std::uint8_t code = in[i++];
    if (code == 0) return 0;
    const std::size_t run = code - 1u;
    if (run > in.size() - i || run > out.size() - o) return 0;
    for (std::size_t k = 0; k < run; ++k) {
      if (in[i] == 0) return 0;
      out[o++] = in[i++];
    }
    if (code != 0xFF && i < in.size()) {
      if (o >= out.size()) return 0;
      out[o++] = 0;
    }
  }
  return o;
}

namespace {

struct Writer {
  std::array<std::uint8_t, kMaxPayload + kCrcSize> buf{};
  std::size_t n = 0;
  bool ok = true;
  void u8(std::uint8_t v) {
    if (n + 1 > kMaxPayload) {
      ok = false;
      return;
    }
    buf[n++] = v;
  }
  void u16(std::uint16_t v) {
    if (n + 2 > kMaxPayload) {
      ok = false;
      return;
    }
    store_u16_le(&buf[n], v);
    n += 2;
  }
  void u32(std::uint32_t v) {
    if (n + 4 > kMaxPayload) {
      ok = false;
      return;
    }
    store_u32_le(&buf[n], v);
    n += 4;
  }
  void u64(std::uint64_t v) {
    if (n + 8 > kMaxPayload) {
      ok = false;
      return;
    }
    store_u64_le(&buf[n], v);
    n += 8;
  }
  void f32(float v) { u32(std::bit_cast<std::uint32_t>(v)); }
  void header(const Header& h, MessageType t) {
    u8(kVersion);
    u8(static_cast<std::uint8_t>(t));
    u16(h.sequence);
    u64(h.timestamp_us);
  }
  // Appends the CRC, COBS-encodes into out and adds the delimiter.
  std::size_t finish(std::span<std::uint8_t> out) {
    if (!ok) return 0;
    store_u16_le(&buf[n], crc16_ccitt_false(std::span(buf.data(), n)));
    const std::size_t enc = cobs_encode(std::span(buf.data(), n + kCrcSize), out);
    if (enc == 0 || enc >= out.size()) return 0;
    out[enc] = 0x00;
    return enc + 1;
  }
};

struct Reader {
  std::span<const std::uint8_t> b;
  std::size_t i = 0;
  bool ok = true;
  bool need(std::size_t k) {
    if (b.size() - i < k) ok = false;
    return ok;
  }
  std::uint8_t u8() { return need(1) ? b[i++] : 0; }
  std::uint16_t u16() {
    if (!need(2)) return 0;
    const auto v = load_u16_le(&b[i]);
    i += 2;
    return v;
  }
  std::uint32_t u32() {
    if (!need(4)) return 0;
    const auto v = load_u32_le(&b[i]);
    i += 4;
    return v;
  }
  std::uint64_t u64() {
    if (!need(8)) return 0;
    const auto v = load_u64_le(&b[i]);
    i += 8;
    return v;
  }
  float f32() { return std::bit_cast<float>(u32()); }
  bool done() const { return ok && i == b.size(); }
};

bool valid_kind(std::uint8_t k) {
  return k >= 1 && k <= 3;
}

}  // namespace

std::size_t encode_identity(const Header& h, const Identity& id, std::span<std::uint8_t> out) {
  if (id.sensor_count > kMaxSensors) return 0;
  Writer w;
  w.header(h, MessageType::kIdentity);
  w.u16(id.vendor_id);
  w.u16(id.product_id);
  for (auto b : id.firmware) w.u8(b);
  for (char c : id.serial) w.u8(static_cast<std::uint8_t>(c));
  w.u8(id.sensor_count);
  for (std::size_t s = 0; s < id.sensor_count; ++s) {
    w.u8(id.sensors[s].site_id);
    w.u8(static_cast<std::uint8_t>(id.sensors[s].kind));
    w.f32(id.sensors[s].scale);
  }
  return w.finish(out);
}

std::size_t encode_batch(const Header& h, const SampleBatch& b, std::span<std::uint8_t> out) {
  if (b.sample_count == 0 || b.sample_count > kMaxSamples || b.sensor_count == 0 ||
      b.sensor_count > kMaxSensors)
    return 0;
  Writer w;
  w.header(h, MessageType::kSampleBatch);
  w.u32(b.sample_period_us);
  w.u8(b.sample_count);
  w.u8(b.sensor_count);
  for (std::size_t s = 0; s < b.sensor_count; ++s) {
    const auto& blk = b.sensors[s];
    w.u8(blk.site_id);
    w.u8(static_cast<std::uint8_t>(blk.kind));
    w.u8(blk.flags);
    w.f32(blk.scale);
    for (std::size_t k = 0; k < b.sample_count; ++k)
      for (std::size_t a = 0; a < 3; ++a) w.u16(static_cast<std::uint16_t>(blk.raw[k][a]));
  }
  return w.finish(out);
}

std::size_t encode_configuration(const Header& h, const Configuration& c,
                                 std::span<std::uint8_t> out) {
  Writer w;
  w.header(h, MessageType::kConfiguration);
  w.u16(c.rate_hz);
  w.u8(c.batch_size);
  w.u32(c.sensor_mask);
  w.u8(c.accel_range_g);
  return w.finish(out);
}

std::size_t encode_error(const Header& h, const DeviceError& e, std::span<std::uint8_t> out) {
  if (e.text_length > kMaxErrorText) return 0;
  Writer w;
  w.header(h, MessageType::kError);
  w.u8(e.code);
  w.u16(e.detail);
  w.u8(e.text_length);
  for (std::size_t i = 0; i < e.text_length; ++i) w.u8(static_cast<std::uint8_t>(e.text[i]));
  return w.finish(out);
}

bool Decoder::decode_frame() {
  const std::size_t len = cobs_decode(std::span(raw_.data(), n_), frame_);
  if (len == 0) {
    ++stats_.cobs_errors;
    return false;
  }
  if (len < kHeaderSize + kCrcSize) {
    ++stats_.too_short;
    return false;
  }
  if (len > kMaxPayload + kCrcSize) {
    ++stats_.too_long;
    return false;
  }
  const std::size_t plen = len - kCrcSize;
  if (crc16_ccitt_false(std::span(frame_.data(), plen)) != load_u16_le(&frame_[plen])) {
    ++stats_.bad_crc;
    return false;
  }
  Reader r{std::span<const std::uint8_t>(frame_.data(), plen)};
  Header h;
  h.version = r.u8();
  const std::uint8_t type = r.u8();
  h.sequence = r.u16();
  h.timestamp_us = r.u64();
  if (h.version != kVersion) {
    ++stats_.bad_version;
    return false;
  }
  switch (type) {
    case static_cast<std::uint8_t>(MessageType::kIdentity): {
      Identity& id = msg_.identity;
      id.vendor_id = r.u16();
      id.product_id = r.u16();
      id.firmware[0] = r.u8();
      id.firmware[1] = r.u8();
      id.firmware[2] = r.u8();
      for (auto& c : id.serial) c = static_cast<char>(r.u8());
      id.sensor_count = r.u8();
      if (id.sensor_count > kMaxSensors) {
        ++stats_.malformed;
        return false;
      }
      for (std::size_t s = 0; s < id.sensor_count; ++s) {
        id.sensors[s].site_id = r.u8();
        const std::uint8_t k = r.u8();
        id.sensors[s].scale = r.f32();
        if (!valid_kind(k)) r.ok = false;
        id.sensors[s].kind = static_cast<SensorKind>(k);
      }
      break;
    }
    case static_cast<std::uint8_t>(MessageType::kSampleBatch): {
      SampleBatch& b = msg_.batch;
      b.sample_period_us = r.u32();
      b.sample_count = r.u8();
      b.sensor_count = r.u8();
      if (b.sample_count == 0 || b.sample_count > kMaxSamples || b.sensor_count == 0 ||
          b.sensor_count > kMaxSensors) {
        ++stats_.malformed;
        return false;
      }
      for (std::size_t s = 0; s < b.sensor_count && r.ok; ++s) {
        auto& blk = b.sensors[s];
        blk.site_id = r.u8();
        const std::uint8_t k = r.u8();
        blk.flags = r.u8();
        blk.scale = r.f32();
        if (!valid_kind(k)) r.ok = false;
        blk.kind = static_cast<SensorKind>(k);
        if (!r.need(6u * b.sample_count)) break;
        for (std::size_t k2 = 0; k2 < b.sample_count; ++k2)
          for (std::size_t a = 0; a < 3; ++a) blk.raw[k2][a] = static_cast<std::int16_t>(r.u16());
      }
      break;
    }
    case static_cast<std::uint8_t>(MessageType::kConfiguration): {
      Configuration& c = msg_.configuration;
      c.rate_hz = r.u16();
      c.batch_size = r.u8();
      c.sensor_mask = r.u32();
      c.accel_range_g = r.u8();
      break;
    }
    case static_cast<std::uint8_t>(MessageType::kError): {
      DeviceError& e = msg_.device_error;
      e.code = r.u8();
      e.detail = r.u16();
      e.text_length = r.u8();
      if (e.text_length > kMaxErrorText) {
        ++stats_.malformed;
        return false;
      }
      for (std::size_t i = 0; i < e.text_length; ++i) e.text[i] = static_cast<char>(r.u8());
      break;
    }
    default:
      ++stats_.unknown_type;
      return false;
  }
  if (!r.done()) {
    ++stats_.malformed;
    return false;
  }
  h.type = static_cast<MessageType>(type);
  msg_.header = h;
  if (have_sequence_) {
    const auto gap = static_cast<std::uint16_t>(h.sequence - last_sequence_ - 1u);
    if (gap < 0x8000u) stats_.sequence_gaps += gap;  // a backwards jump (hub restart) adds none
  }
  have_sequence_ = true;
  last_sequence_ = h.sequence;
  return true;
}

const Message* Decoder::next(std::span<const std::uint8_t>& in) {
  std::size_t used = 0;
  while (used < in.size()) {
    const std::uint8_t b = in[used++];
    ++stats_.bytes_in;
    if (b != 0x00) {
      if (overflow_) {
        ++stats_.bytes_skipped;
      } else if (n_ == raw_.size()) {
        ++stats_.too_long;
        stats_.bytes_skipped += n_ + 1;
        n_ = 0;
        overflow_ = true;
      } else {
        raw_[n_++] = b;
      }
      continue;
    }
    // Delimiter.
    if (overflow_) {
      overflow_ = false;
      continue;
    }
    if (n_ == 0) {
      ++stats_.empty_frames;
      continue;
    }
    const bool ok = decode_frame();
    if (!ok) stats_.bytes_skipped += n_;
    n_ = 0;
    if (ok) {
      ++stats_.frames_ok;
      in = in.subspan(used);
      return &msg_;
    }
  }
  in = in.subspan(used);
  return nullptr;
}

void Decoder::finish() {
  if (n_ > 0 || overflow_) {
    ++stats_.truncated;
    stats_.bytes_skipped += n_;
  }
  n_ = 0;
  overflow_ = false;
}

void Decoder::reset() {
  n_ = 0;
  overflow_ = false;
  have_sequence_ = false;
  stats_ = {};
}

}  // namespace takens::drivers::suit
