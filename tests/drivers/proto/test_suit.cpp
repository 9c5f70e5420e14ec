// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "takens/drivers/proto/suit.hpp"

namespace suit = takens::drivers::suit;

namespace {

suit::SampleBatch make_batch(std::mt19937& rng, std::uint8_t sensors, std::uint8_t samples) {
  std::uniform_int_distribution<int> v(-32768, 32767);
  suit::SampleBatch b;
  b.sample_period_us = 10000;
  b.sensor_count = sensors;
  b.sample_count = samples;
  for (std::uint8_t s = 0; s < sensors; ++s) {
    auto& blk = b.sensors[s];
    blk.site_id = static_cast<std::uint8_t>(s * 3 + 1);
    blk.kind = suit::SensorKind::kAccelerometer;
    blk.flags = s == 2 ? suit::kFlagSaturated : 0;
    blk.scale = 16.0f * 9.80665f / 32768.0f;
    for (std::size_t k = 0; k < samples; ++k)
      for (auto& a : blk.raw[k]) a = static_cast<std::int16_t>(v(rng));
  }
  return b;
}

void expect_same(const suit::SampleBatch& a, const suit::SampleBatch& b) {
  ASSERT_EQ(a.sensor_count, b.sensor_count);
  ASSERT_EQ(a.sample_count, b.sample_count);
  EXPECT_EQ(a.sample_period_us, b.sample_period_us);
  for (std::size_t s = 0; s < a.sensor_count; ++s) {
    EXPECT_EQ(a.sensors[s].site_id, b.sensors[s].site_id);
    EXPECT_EQ(a.sensors[s].kind, b.sensors[s].kind);
    EXPECT_EQ(a.sensors[s].flags, b.sensors[s].flags);
    EXPECT_EQ(a.sensors[s].scale, b.sensors[s].scale);
    for (std::size_t k = 0; k < a.sample_count; ++k)
      EXPECT_EQ(a.sensors[s].raw[k], b.sensors[s].raw[k]);
  }
}

}  // namespace

TEST(Suit, Crc16CcittFalseCheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(suit::crc16_ccitt_false(std::span(reinterpret_cast<const std::uint8_t*>(s), 9)),
            0x29B1);
  EXPECT_EQ(suit::crc16_ccitt_false({}), 0xFFFF);
}

TEST(Suit, CobsKnownVectorsAndRoundTrip) {
  struct V {
    std::vector<std::uint8_t> in, enc;
  };
  const std::vector<V> vs = {
      {{0x00}, {0x01, 0x01}},
      {{0x00, 0x00}, {0x01, 0x01, 0x01}},
      {{0x11, 0x22, 0x00, 0x33}, {0x03, 0x11, 0x22, 0x02, 0x33}},
      {{0x11, 0x00, 0x00, 0x00}, {0x02, 0x11, 0x01, 0x01, 0x01}},
  };
  for (auto& v : vs) {
    std::array<std::uint8_t, 16> out{};
    const auto n = suit::cobs_encode(v.in, out);
    EXPECT_EQ(std::vector<std::uint8_t>(out.begin(), out.begin() + static_cast<long>(n)), v.enc);
    std::array<std::uint8_t, 16> back{};
    const auto m = suit::cobs_decode(v.enc, back);
    EXPECT_EQ(std::vector<std::uint8_t>(back.begin(), back.begin() + static_cast<long>(m)), v.in);
  }
  std::mt19937 rng(7);
  for (std::size_t len : {1u, 253u, 254u, 255u, 508u, 1000u}) {
    std::vector<std::uint8_t> in(len);
    for (auto& b : in) b = static_cast<std::uint8_t>(rng() % 3 == 0 ? 0 : 1 + rng() % 255);
    if (len >= 254) std::fill(in.begin(), in.begin() + 254, 0x5A);  // a full 254-byte run
    std::vector<std::uint8_t> enc(len + len / 254 + 2), dec(len);
    const auto n = suit::cobs_encode(in, enc);
    ASSERT_GT(n, 0u);
    EXPECT_EQ(std::count(enc.begin(), enc.begin() + static_cast<long>(n), 0), 0);
    EXPECT_EQ(suit::cobs_decode(std::span(enc).first(n), dec), len);
    EXPECT_EQ(dec, in);
  }
  std::array<std::uint8_t, 4> tiny{};
  const std::uint8_t five[] = {1, 2, 3, 4, 5};
  EXPECT_EQ(suit::cobs_encode(five, tiny), 0u);
  const std::uint8_t bad[] = {0x05, 0x11, 0x22};  // run longer than the input
  EXPECT_EQ(suit::cobs_decode(bad, tiny), 0u);
}

TEST(Suit, RoundTripEveryMessageType) {
  std::array<std::uint8_t, suit::kMaxFrameSize> buf{};
  std::vector<std::uint8_t> stream;
  suit::Header h;
  h.sequence = 65534;  // wraps during the test
  h.timestamp_us = 0x0123456789ABull;
  suit::Identity id;
  id.vendor_id = 0x1209;
  id.product_id = 0x7A4B;
  id.firmware = {1, 2, 3};
  std::memcpy(id.serial.data(), "TK-000042", 9);
  id.sensor_count = 5;
  for (std::uint8_t s = 0; s < 5; ++s)
    id.sensors[s] = {static_cast<std::uint8_t>(s + 1), suit::SensorKind::kAccelerometer,
                     0.0047884f};
  std::size_t n = suit::encode_identity(h, id, buf);
  ASSERT_GT(n, 0u);
  EXPECT_EQ(buf[n - 1], 0x00);
  EXPECT_EQ(std::count(buf.begin(), buf.begin() + static_cast<long>(n - 1), 0), 0);
  stream.insert(stream.end(), buf.begin(), buf.begin() + static_cast<long>(n));
  std::mt19937 rng(3);
  const auto batch = make_batch(rng, 5, 4);
  h.sequence = 65535;
  h.timestamp_us += 40000;
  n = suit::encode_batch(h, batch, buf);
  ASSERT_GT(n, 0u);
  stream.insert(stream.end(), buf.begin(), buf.begin() + static_cast<long>(n));
  h.sequence = 0;
  suit::Configuration cfg{100, 4, 0x3E, 16};
  n = suit::encode_configuration(h, cfg, buf);
  stream.insert(stream.end(), buf.begin(), buf.begin() + static_cast<long>(n));
  h.sequence = 1;
  suit::DeviceError err;
  err.code = 3;
  err.detail = 0x0102;
  const std::string text = "site 4: no answer";
  err.text_length = static_cast<std::uint8_t>(text.size());
  std::memcpy(err.text.data(), text.data(), text.size());
  n = suit::encode_error(h, err, buf);
  stream.insert(stream.end(), buf.begin(), buf.begin() + static_cast<long>(n));

  suit::Decoder d;
  std::span<const std::uint8_t> in = stream;
  const suit::Message* m = d.next(in);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->header.type, suit::MessageType::kIdentity);
  EXPECT_EQ(m->header.sequence, 65534);
  EXPECT_EQ(m->header.timestamp_us, 0x0123456789ABull);
  EXPECT_EQ(m->identity.vendor_id, 0x1209);
  EXPECT_EQ(m->identity.firmware, id.firmware);
  EXPECT_EQ(m->identity.serial, id.serial);
  EXPECT_EQ(m->identity.sensor_count, 5);
  EXPECT_EQ(m->identity.sensors[4].site_id, 5);
  EXPECT_EQ(m->identity.sensors[4].scale, 0.0047884f);
  m = d.next(in);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->header.type, suit::MessageType::kSampleBatch);
  expect_same(m->batch, batch);
  EXPECT_NEAR(m->batch.sensors[0].value(1, 2), batch.sensors[0].raw[1][2] * (16 * 9.80665 / 32768),
              1e-5);
  m = d.next(in);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->header.type, suit::MessageType::kConfiguration);
  EXPECT_EQ(m->configuration.rate_hz, 100);
  EXPECT_EQ(m->configuration.sensor_mask, 0x3Eu);
  EXPECT_EQ(m->configuration.accel_range_g, 16);
  m = d.next(in);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->header.type, suit::MessageType::kError);
  EXPECT_EQ(std::string(m->device_error.text.data(), m->device_error.text_length), text);
  EXPECT_EQ(m->device_error.detail, 0x0102);
  EXPECT_FALSE(d.next(in));
  EXPECT_EQ(d.stats().frames_ok, 4u);
  EXPECT_EQ(d.stats().sequence_gaps, 0u);  // 65534, 65535, 0, 1
  EXPECT_EQ(d.stats().bytes_skipped, 0u);
}

TEST(Suit, EncoderRejectsOutOfRange) {
  std::array<std::uint8_t, suit::kMaxFrameSize> buf{};
  std::mt19937 rng(1);
  suit::Header h;
  auto b = make_batch(rng, 16, 32);  // 16 * (7 + 192) bytes > kMaxPayload
  EXPECT_EQ(suit::encode_batch(h, b, buf), 0u);
  b = make_batch(rng, 5, 32);  // 12 + 6 + 5 * 199 = 1013 bytes: fits
  EXPECT_GT(suit::encode_batch(h, b, buf), 1013u);
  b.sample_count = 0;
  EXPECT_EQ(suit::encode_batch(h, b, buf), 0u);
  b = make_batch(rng, 2, 2);
  std::array<std::uint8_t, 20> small{};
  EXPECT_EQ(suit::encode_batch(h, b, small), 0u);
}

// Every kind of damage, counted exactly: a seeded sweep.
TEST(Suit, CorruptionSweepExactCounts) {
  for (std::uint32_t seed = 1; seed <= 25; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> byte(1, 255), pick(0, 9);
    std::vector<std::uint8_t> stream = {0x00};  // a leading delimiter, as the spec asks
    std::vector<suit::SampleBatch> kept;
    std::uint64_t lost = 0, garbage_frames = 0, too_long = 0, lost_before_last_good = 0;
    std::uint64_t pending_lost = 0;
    std::array<std::uint8_t, suit::kMaxFrameSize> buf{};
    for (std::uint16_t seq = 0; seq < 150; ++seq) {
      auto b = make_batch(rng, static_cast<std::uint8_t>(1 + pick(rng) % 5),
                          static_cast<std::uint8_t>(1 + pick(rng) % 8));
      suit::Header h;
      h.sequence = seq;
      h.timestamp_us = 1000000ull + seq * 10000ull;
      const std::size_t n = suit::encode_batch(h, b, buf);
      ASSERT_GT(n, 0u);
      std::vector<std::uint8_t> f(buf.begin(), buf.begin() + static_cast<long>(n));
      const int kind = pick(rng);
      bool good = true;
      if (kind == 0) {  // garbage glued to the front: the frame is lost with it
        for (int k = 1 + pick(rng); k > 0; --k)
          f.insert(f.begin(), static_cast<std::uint8_t>(byte(rng)));
        good = false;
      } else if (kind == 1) {  // garbage, then a delimiter: the garbage is a bad frame of its own
        std::vector<std::uint8_t> g;
        for (int k = 1 + pick(rng); k > 0; --k) g.push_back(static_cast<std::uint8_t>(byte(rng)));
        g.push_back(0x00);
        f.insert(f.begin(), g.begin(), g.end());
        ++garbage_frames;
      } else if (kind == 2) {  // one bit flipped (never into a 0x00)
        std::size_t at = static_cast<std::size_t>(byte(rng)) % (f.size() - 1);
        std::uint8_t mask = static_cast<std::uint8_t>(1u << (pick(rng) % 8));
        if ((f[at] ^ mask) == 0) mask = static_cast<std::uint8_t>(mask << 1 | mask >> 7);
        f[at] ^= mask;
        good = false;
      } else if (kind == 3) {  // truncated: the tail is lost, the delimiter arrives
        f.erase(f.end() - 1 - (1 + pick(rng) % 4), f.end() - 1);
        good = false;
      } else if (kind == 4 && pick(rng) < 3) {  // an over-long run without delimiter first
        std::vector<std::uint8_t> g(suit::kMaxEncodedSize + 10, 0x42);
        g.push_back(0x00);
        f.insert(f.begin(), g.begin(), g.end());
        ++too_long;
      }
      stream.insert(stream.end(), f.begin(), f.end());
      if (good) {
        kept.push_back(b);
        lost_before_last_good += pending_lost;
        pending_lost = 0;
      } else {
        ++lost;
        if (!kept.empty()) ++pending_lost;
      }
    }
    suit::Decoder d;
    std::vector<suit::SampleBatch> got;
    std::size_t pos = 0;
    while (pos < stream.size()) {
      const std::size_t n =
          std::min<std::size_t>(stream.size() - pos, static_cast<std::size_t>(byte(rng)));
      std::span<const std::uint8_t> chunk(stream.data() + pos, n);
      while (const auto* m = d.next(chunk)) got.push_back(m->batch);
      pos += n;
    }
    d.finish();
    ASSERT_EQ(got.size(), kept.size()) << "seed " << seed;
    for (std::size_t i = 0; i < got.size(); ++i) expect_same(got[i], kept[i]);
    const auto& st = d.stats();
    EXPECT_EQ(st.frames_ok, kept.size());
    EXPECT_EQ(st.too_long, too_long) << "seed " << seed;
    EXPECT_EQ(st.cobs_errors + st.bad_crc + st.too_short + st.malformed + st.bad_version +
                  st.unknown_type,
              lost + garbage_frames)
        << "seed " << seed;
    EXPECT_EQ(st.sequence_gaps, lost_before_last_good) << "seed " << seed;
    EXPECT_EQ(st.truncated, 0u);
    EXPECT_EQ(st.bytes_in, stream.size());
  }
}

TEST(Suit, TruncatedAtEndOfStreamAndBadVersion) {
  std::array<std::uint8_t, suit::kMaxFrameSize> buf{};
  std::mt19937 rng(5);
  suit::Header h;
  const auto b = make_batch(rng, 2, 2);
  const std::size_t n = suit::encode_batch(h, b, buf);
  suit::Decoder d;
  std::span<const std::uint8_t> part(buf.data(), n - 5);
  EXPECT_FALSE(d.next(part));
  EXPECT_EQ(d.pending(), n - 5);
  d.finish();
  EXPECT_EQ(d.stats().truncated, 1u);
  EXPECT_EQ(d.stats().bytes_skipped, n - 5);
  // A frame of a future version is rejected and counted.
  std::array<std::uint8_t, 32> payload{};
  payload[0] = 2;
  payload[1] = 0x03;
  const auto crc = suit::crc16_ccitt_false(std::span(payload.data(), 20));
  payload[20] = static_cast<std::uint8_t>(crc);
  payload[21] = static_cast<std::uint8_t>(crc >> 8);
  std::array<std::uint8_t, 40> enc{};
  const auto e = suit::cobs_encode(std::span(payload.data(), 22), enc);
  enc[e] = 0;
  std::span<const std::uint8_t> in(enc.data(), e + 1);
  EXPECT_FALSE(d.next(in));
  EXPECT_EQ(d.stats().bad_version, 1u);
}

// The example frames of docs/suit-protocol.md section 4 (computed there by an independent
// Python implementation of COBS and the CRC).
TEST(Suit, DocumentedExampleFrames) {
  std::array<std::uint8_t, suit::kMaxFrameSize> buf{};
  suit::Header h;
  h.sequence = 7;
  h.timestamp_us = 1000000;
  std::size_t n = suit::encode_configuration(h, suit::Configuration{100, 4, 0x3E, 16}, buf);
  const std::vector<std::uint8_t> cfg = {0x04, 0x01, 0x03, 0x07, 0x04, 0x40, 0x42, 0x0F,
                                         0x01, 0x01, 0x01, 0x01, 0x02, 0x64, 0x03, 0x04,
                                         0x3E, 0x01, 0x01, 0x04, 0x10, 0x48, 0x64, 0x00};
  EXPECT_EQ(std::vector<std::uint8_t>(buf.begin(), buf.begin() + static_cast<long>(n)), cfg);
  suit::SampleBatch b;
  b.sample_period_us = 10000;
  b.sample_count = 2;
  b.sensor_count = 1;
  b.sensors[0].site_id = 3;
  b.sensors[0].kind = suit::SensorKind::kAccelerometer;
  b.sensors[0].scale = static_cast<float>(16 * 9.80665 / 32768);
  b.sensors[0].raw[0] = {0, 0, 2048};
  b.sensors[0].raw[1] = {-2048, 0, 2048};
  h.sequence = 8;
  h.timestamp_us = 1040000;
  n = suit::encode_batch(h, b, buf);
  const std::vector<std::uint8_t> batch = {
      0x04, 0x01, 0x02, 0x08, 0x04, 0x80, 0xDE, 0x0F, 0x01, 0x01, 0x01, 0x01, 0x03, 0x10,
      0x27, 0x01, 0x05, 0x02, 0x01, 0x03, 0x01, 0x05, 0x0A, 0xE8, 0x9C, 0x3B, 0x01, 0x01,
      0x01, 0x01, 0x02, 0x08, 0x02, 0xF8, 0x01, 0x01, 0x04, 0x08, 0x7A, 0x2A, 0x00};
  EXPECT_EQ(std::vector<std::uint8_t>(buf.begin(), buf.begin() + static_cast<long>(n)), batch);
  suit::Decoder d;
  std::span<const std::uint8_t> in = batch;
  const auto* m = d.next(in);
  ASSERT_TRUE(m);
  EXPECT_NEAR(m->batch.sensors[0].value(1, 0), -9.80665, 1e-5);
}
