// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "takens/drivers/proto/witmotion.hpp"
#include "test_util.hpp"

namespace wm = takens::drivers::witmotion;
using takens::test::parse_hex;

namespace {

std::vector<std::uint8_t> make_packet(std::uint8_t type, std::array<std::int16_t, 4> w) {
  std::vector<std::uint8_t> p{0x55, type};
  for (auto v : w) {
    p.push_back(static_cast<std::uint8_t>(static_cast<std::uint16_t>(v) & 0xFF));
    p.push_back(static_cast<std::uint8_t>(static_cast<std::uint16_t>(v) >> 8));
  }
  p.push_back(wm::checksum(p));
  return p;
}

std::vector<wm::Packet> decode_all(wm::Decoder& d, std::span<const std::uint8_t> bytes) {
  std::vector<wm::Packet> out;
  while (auto p = d.next(bytes)) out.push_back(*p);
  return out;
}

// The plain reference: at each position, take a packet if one verifies there, else skip a byte.
std::vector<std::array<std::uint8_t, 11>> reference(std::span<const std::uint8_t> b,
                                                    std::size_t& skipped) {
  std::vector<std::array<std::uint8_t, 11>> out;
  skipped = 0;
  std::size_t i = 0;
  while (i < b.size()) {
    if (b.size() - i >= 11 && b[i] == 0x55 && (b[i + 1] & 0xF0) == 0x50 &&
        wm::checksum(b.subspan(i, 10)) == b[i + 10]) {
      std::array<std::uint8_t, 11> a;
      std::copy_n(b.begin() + static_cast<std::ptrdiff_t>(i), 11, a.begin());
      out.push_back(a);
      i += 11;
    } else {
      ++skipped;
      ++i;
    }
  }
  return out;
}

}  // namespace

TEST(WitMotion, GoldenAccelerationVectorFromVendorDocs) {
  const auto bytes = parse_hex("55 51 00 00 00 00 00 08 C4 09 7B");
  wm::Decoder d;
  auto pk = decode_all(d, bytes);
  ASSERT_EQ(pk.size(), 1u);
  auto a = wm::as_acceleration(pk[0]);
  ASSERT_TRUE(a);
  EXPECT_DOUBLE_EQ(a->accel_mps2[0], 0.0);
  EXPECT_DOUBLE_EQ(a->accel_mps2[1], 0.0);
  EXPECT_DOUBLE_EQ(a->accel_mps2[2], 9.80665);
  EXPECT_DOUBLE_EQ(a->temperature_degc, 25.00);
  EXPECT_EQ(d.stats().frames_ok, 1u);
  EXPECT_EQ(d.stats().bytes_skipped, 0u);
  EXPECT_FALSE(wm::as_angular_rate(pk[0]));
}

TEST(WitMotion, OtherTypesScaleAsDocumented) {
  wm::Decoder d;
  std::vector<std::uint8_t> s;
  for (auto& p :
       {make_packet(0x52, {16384, -16384, 0, 2512}),
        make_packet(0x53, {-16384, 8192, 32767, 0x1234}),
        make_packet(0x59, {32767, 0, -32768, 16384}),
        make_packet(0x50, {0x0318, 0x0c0d, 0x0e22, 500}), make_packet(0x54, {1, 2, 3, 4})})
    s.insert(s.end(), p.begin(), p.end());
  auto pk = decode_all(d, s);
  ASSERT_EQ(pk.size(), 5u);
  auto g = wm::as_angular_rate(pk[0]);
  ASSERT_TRUE(g);
  EXPECT_DOUBLE_EQ(g->rate_dps[0], 1000.0);
  EXPECT_DOUBLE_EQ(g->rate_dps[1], -1000.0);
  EXPECT_DOUBLE_EQ(g->temperature_degc, 25.12);
  auto an = wm::as_angle(pk[1]);
  ASSERT_TRUE(an);
  EXPECT_DOUBLE_EQ(an->roll_pitch_yaw_deg[0], -90.0);
  EXPECT_DOUBLE_EQ(an->roll_pitch_yaw_deg[1], 45.0);
  EXPECT_NEAR(an->roll_pitch_yaw_deg[2], 180.0, 0.006);
  EXPECT_EQ(an->version, 0x1234);
  auto q = wm::as_quaternion(pk[2]);
  ASSERT_TRUE(q);
  EXPECT_DOUBLE_EQ(q->q[2], -1.0);
  EXPECT_DOUBLE_EQ(q->q[3], 0.5);
  auto t = wm::as_time(pk[3]);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->year, 0x18);
  EXPECT_EQ(t->month, 3);
  EXPECT_EQ(t->day, 0x0d);
  EXPECT_EQ(t->hour, 0x0c);
  EXPECT_EQ(t->millisecond, 500);
  EXPECT_EQ(d.stats().frames_ok, 5u);
  EXPECT_EQ(d.stats().frames_unknown_type, 0u);  // 0x54 magnetic is decoded
}

// Real WitMotion output interleaves magnetometer, port status, pressure and GPS accuracy
// packets with the acceleration: each is decoded and counted by type, none as unknown.
TEST(WitMotion, InterleavedPacketTypesAreDecodedAndCountedByName) {
  wm::Decoder d;
  std::vector<std::uint8_t> s;
  auto add = [&](const std::vector<std::uint8_t>& p) { s.insert(s.end(), p.begin(), p.end()); };
  for (int k = 0; k < 3; ++k) {
    add(make_packet(0x51, {0, 0, 2048, 2500}));
    add(make_packet(0x54, {-1200, 340, 5600, 2712}));
    add(make_packet(0x55, {1023, 0, -1, 2}));
  }
  // Pressure 101325 Pa = 0x00018BCD, altitude 12345 cm = 0x00003039 (int32 little endian).
  add(make_packet(0x56, {static_cast<std::int16_t>(0x8BCD), 0x0001, 0x3039, 0}));
  add(make_packet(0x56, {-100, -1, -250, -1}));  // -100 Pa (nonsense but decoded), -2.5 m
  add(make_packet(0x5A, {9, 150, 90, 120}));
  add(make_packet(0x57, {0, 0, 0, 0}));  // GPS position: not decoded, counted by type
  add(make_packet(0x5F, {0, 0, 0, 0}));
  const auto pk = decode_all(d, s);
  ASSERT_EQ(pk.size(), 14u);
  const auto m = wm::as_magnetic_field(pk[1]);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->raw, (std::array<std::int16_t, 3>{-1200, 340, 5600}));
  EXPECT_DOUBLE_EQ(m->temperature_degc, 27.12);
  const auto ps = wm::as_port_status(pk[2]);
  ASSERT_TRUE(ps);
  EXPECT_EQ(ps->port, (std::array<std::uint16_t, 4>{1023, 0, 65535, 2}));
  const auto pr = wm::as_pressure(pk[9]);
  ASSERT_TRUE(pr);
  EXPECT_DOUBLE_EQ(pr->pressure_pa, 101325.0);
  EXPECT_DOUBLE_EQ(pr->altitude_m, 123.45);
  const auto pr2 = wm::as_pressure(pk[10]);
  ASSERT_TRUE(pr2);
  EXPECT_DOUBLE_EQ(pr2->pressure_pa, -100.0);
  EXPECT_DOUBLE_EQ(pr2->altitude_m, -2.5);
  const auto g = wm::as_gps_accuracy(pk[11]);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->satellites, 9u);
  EXPECT_DOUBLE_EQ(g->pdop, 1.5);
  EXPECT_DOUBLE_EQ(g->hdop, 0.9);
  EXPECT_DOUBLE_EQ(g->vdop, 1.2);
  EXPECT_FALSE(wm::as_pressure(pk[0]));
  EXPECT_FALSE(wm::as_acceleration(pk[1]));

  const auto& st = d.stats();
  EXPECT_EQ(st.frames_ok, 14u);
  EXPECT_EQ(st.frames(wm::PacketType::kAcceleration), 3u);
  EXPECT_EQ(st.frames(wm::PacketType::kMagneticField), 3u);
  EXPECT_EQ(st.frames(wm::PacketType::kPortStatus), 3u);
  EXPECT_EQ(st.frames(wm::PacketType::kPressure), 2u);
  EXPECT_EQ(st.frames(wm::PacketType::kGpsAccuracy), 1u);
  EXPECT_EQ(st.frames(wm::PacketType::kGpsPosition), 1u);
  EXPECT_EQ(st.frames_by_type[0xF], 1u);
  EXPECT_EQ(st.frames_unknown_type, 1u);  // 0x5F (0x57, GPS position, is a named type)
  std::uint64_t sum = 0;
  for (auto n : st.frames_by_type) sum += n;
  EXPECT_EQ(sum, st.frames_ok);
  EXPECT_STREQ(wm::type_name(0x54), "magnetic field");
  EXPECT_STREQ(wm::type_name(0x55), "port status");
  EXPECT_STREQ(wm::type_name(0x56), "pressure");
  EXPECT_STREQ(wm::type_name(0x5A), "gps accuracy");
  EXPECT_STREQ(wm::type_name(0x5F), "0x5F");
}

TEST(WitMotion, ConfigurationCommands) {
  EXPECT_EQ(wm::unlock(), (wm::Command{0xFF, 0xAA, 0x69, 0x88, 0xB5}));
  EXPECT_EQ(wm::save(), (wm::Command{0xFF, 0xAA, 0x00, 0x00, 0x00}));
  EXPECT_EQ(*wm::set_output_rate(10), (wm::Command{0xFF, 0xAA, 0x03, 0x06, 0x00}));
  EXPECT_EQ(*wm::set_output_rate(100), (wm::Command{0xFF, 0xAA, 0x03, 0x09, 0x00}));
  EXPECT_EQ(*wm::set_output_rate(200), (wm::Command{0xFF, 0xAA, 0x03, 0x0B, 0x00}));
  EXPECT_FALSE(wm::set_output_rate(150));
  EXPECT_EQ(*wm::set_baud_rate(115200), (wm::Command{0xFF, 0xAA, 0x04, 0x06, 0x00}));
  EXPECT_EQ(*wm::set_baud_rate(9600), (wm::Command{0xFF, 0xAA, 0x04, 0x02, 0x00}));
  EXPECT_FALSE(wm::set_baud_rate(1000000));
  EXPECT_EQ(wm::set_output_content(wm::kContentAcceleration | wm::kContentQuaternion),
            (wm::Command{0xFF, 0xAA, 0x02, 0x02, 0x02}));
}

TEST(WitMotion, ByteAtATimeEqualsBulk) {
  std::vector<std::uint8_t> s = {0x00, 0x55, 0x12};
  for (int i = 0; i < 20; ++i) {
    auto p = make_packet(0x51, {static_cast<std::int16_t>(i * 100), 1, 2, 2500});
    s.insert(s.end(), p.begin(), p.end());
  }
  wm::Decoder bulk, single;
  auto a = decode_all(bulk, s);
  std::vector<wm::Packet> b;
  for (std::uint8_t x : s) {
    std::span<const std::uint8_t> one(&x, 1);
    while (auto p = single.next(one)) b.push_back(*p);
  }
  ASSERT_EQ(a.size(), 20u);
  ASSERT_EQ(b.size(), 20u);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].payload, b[i].payload);
  EXPECT_EQ(bulk.stats().bytes_skipped, 3u);
  EXPECT_EQ(single.stats().bytes_skipped, 3u);
  EXPECT_EQ(bulk.stats().resyncs, 1u);
}

TEST(WitMotion, GarbageBetweenFramesExactCounts) {
  std::mt19937 rng(1234);
  std::uniform_int_distribution<int> byte(0, 255), glen(0, 30);
  std::vector<std::uint8_t> s;
  std::size_t garbage = 0, packets = 0, gaps = 0;
  bool gap = false;
  for (int i = 0; i < 500; ++i) {
    const int n = glen(rng);
    for (int k = 0; k < n; ++k) {
      std::uint8_t g;
      do g = static_cast<std::uint8_t>(byte(rng));
      while (g == 0x55);  // garbage that cannot start a packet: counts are exact
      s.push_back(g);
    }
    garbage += static_cast<std::size_t>(n);
    gap = gap || n > 0;
    std::array<std::int16_t, 4> w;
    for (auto& v : w) {
      do v = static_cast<std::int16_t>(byte(rng) | (byte(rng) << 8));
      while ((v & 0xFF) == 0x55 || ((v >> 8) & 0xFF) == 0x55);
    }
    auto p = make_packet(0x51, w);
    if (p[10] == 0x55) continue;
    s.insert(s.end(), p.begin(), p.end());
    ++packets;
    if (gap) ++gaps;
    gap = false;
  }
  wm::Decoder d;
  auto pk = decode_all(d, s);
  EXPECT_EQ(pk.size(), packets);
  EXPECT_EQ(d.stats().bytes_skipped, garbage);
  EXPECT_EQ(d.stats().bad_checksum, 0u);
  EXPECT_EQ(d.stats().resyncs, gaps);
  EXPECT_EQ(d.stats().bytes_in, s.size());
}

TEST(WitMotion, WrongChecksumDropsExactlyThatPacket) {
  auto good = make_packet(0x51, {1, 2, 3, 4});
  auto bad = good;
  bad[10] = static_cast<std::uint8_t>(bad[10] + 1);
  std::vector<std::uint8_t> s;
  for (auto* p : {&good, &bad, &good, &bad, &bad, &good}) s.insert(s.end(), p->begin(), p->end());
  wm::Decoder d;
  auto pk = decode_all(d, s);
  EXPECT_EQ(pk.size(), 3u);
  EXPECT_EQ(d.stats().bad_checksum, 3u);
  EXPECT_EQ(d.stats().bytes_skipped, 33u);
  EXPECT_EQ(d.stats().resyncs, 2u);
}

TEST(WitMotion, TruncatedAndOverlongFrames) {
  auto good = make_packet(0x51, {100, 200, 300, 2500});
  std::vector<std::uint8_t> s(good.begin(), good.begin() + 6);  // truncated
  s.insert(s.end(), good.begin(), good.end());
  auto longer = good;
  longer.insert(longer.begin() + 5, 0x01);  // one byte too many
  s.insert(s.end(), longer.begin(), longer.end());
  s.insert(s.end(), good.begin(), good.end());
  s.insert(s.end(), good.begin(), good.begin() + 4);  // truncated at the end of the stream
  wm::Decoder d;
  auto pk = decode_all(d, s);
  EXPECT_EQ(pk.size(), 2u);
  EXPECT_EQ(d.pending(), 4u);
  d.finish();
  EXPECT_EQ(d.stats().truncated, 1u);
  EXPECT_EQ(d.stats().frames_ok * 11 + d.stats().bytes_skipped, s.size());
  for (auto& p : pk) EXPECT_EQ(wm::as_acceleration(p)->temperature_degc, 25.0);
}

TEST(WitMotion, SeededBitFlipSweepMatchesReference) {
  for (std::uint32_t seed = 1; seed <= 40; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> byte(0, 255);
    std::vector<std::uint8_t> s;
    for (int i = 0; i < 200; ++i) {
      const int kind = byte(rng) % 8;
      auto p = make_packet(
          static_cast<std::uint8_t>(0x50 + byte(rng) % 10),
          {static_cast<std::int16_t>(byte(rng) << 7), static_cast<std::int16_t>(byte(rng)),
           static_cast<std::int16_t>(byte(rng) * 100), static_cast<std::int16_t>(byte(rng))});
      if (kind == 0)
        p[static_cast<std::size_t>(byte(rng) % 11)] ^=
            static_cast<std::uint8_t>(1u << (byte(rng) % 8));
      if (kind == 1) p.resize(static_cast<std::size_t>(byte(rng) % 11));
      if (kind == 2) p.insert(p.begin() + byte(rng) % 11, static_cast<std::uint8_t>(byte(rng)));
      if (kind == 3)
        for (int k = byte(rng) % 5; k > 0; --k) s.push_back(static_cast<std::uint8_t>(byte(rng)));
      s.insert(s.end(), p.begin(), p.end());
    }
    std::size_t ref_skipped = 0;
    auto ref = reference(s, ref_skipped);
    wm::Decoder d;
    // Feed in random chunk sizes.
    std::vector<wm::Packet> got;
    std::size_t pos = 0;
    while (pos < s.size()) {
      std::size_t n =
          std::min<std::size_t>(s.size() - pos, static_cast<std::size_t>(1 + byte(rng) % 40));
      std::span<const std::uint8_t> chunk(s.data() + pos, n);
      while (auto p = d.next(chunk)) got.push_back(*p);
      pos += n;
    }
    d.finish();
    ASSERT_EQ(got.size(), ref.size()) << "seed " << seed;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].type, ref[i][1]);
      EXPECT_TRUE(std::equal(got[i].payload.begin(), got[i].payload.end(), ref[i].begin() + 2));
    }
    EXPECT_EQ(d.stats().bytes_skipped, ref_skipped) << "seed " << seed;
    EXPECT_EQ(d.stats().frames_ok * 11 + d.stats().bytes_skipped, s.size());
  }
}

TEST(WitMotion, EncodersRoundTripToTheProtocolsQuantisation) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> acc(-150, 150), gyr(-1900, 1900), q(-1, 0.999);
  wm::Decoder d;
  for (int i = 0; i < 1000; ++i) {
    const std::array<double, 3> a{acc(rng), acc(rng), acc(rng)};
    const std::array<double, 3> g{gyr(rng), gyr(rng), gyr(rng)};
    const std::array<double, 4> qq{q(rng), q(rng), q(rng), q(rng)};
    std::vector<std::uint8_t> s;
    for (const auto& p : {wm::encode_acceleration(a, 31.5), wm::encode_angular_rate(g, -5.25),
                          wm::encode_quaternion(qq)})
      s.insert(s.end(), p.begin(), p.end());
    auto pk = decode_all(d, s);
    ASSERT_EQ(pk.size(), 3u);
    const double acc_lsb = 16 * 9.80665 / 32768, gyr_lsb = 2000.0 / 32768;
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_NEAR(wm::as_acceleration(pk[0])->accel_mps2[k], a[k], acc_lsb / 2 + 1e-12);
      EXPECT_NEAR(wm::as_angular_rate(pk[1])->rate_dps[k], g[k], gyr_lsb / 2 + 1e-12);
    }
    EXPECT_DOUBLE_EQ(wm::as_acceleration(pk[0])->temperature_degc, 31.5);
    EXPECT_DOUBLE_EQ(wm::as_angular_rate(pk[1])->temperature_degc, -5.25);
    for (std::size_t k = 0; k < 4; ++k)
      EXPECT_NEAR(wm::as_quaternion(pk[2])->q[k], qq[k], 0.5 / 32768 + 1e-12);
  }
  // Beyond +-16 g the sensor saturates; so does the encoder.
  auto sat = wm::encode_acceleration({200, -200, 0}, 20);
  wm::Decoder d2;
  auto p = decode_all(d2, sat);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].word(0), 32767);
  EXPECT_EQ(p[0].word(1), -32768);
  EXPECT_EQ(d.stats().bad_checksum, 0u);
}

namespace {

// GPS position and speed (0x57, 0x58) are packet types the protocol names: not unknown. A
// header of a type outside 0x50..0x5F (0x61, a newer sensor's 20-byte packet) is counted.
TEST(WitmotionDecoder, NamedTypesAreKnownAndUnknownHeadersCounted) {
  std::vector<std::uint8_t> bytes;
  for (const std::uint8_t type : {std::uint8_t{0x57}, std::uint8_t{0x58}}) {
    std::array<std::uint8_t, 11> p{0x55, type, 1, 2, 3, 4, 5, 6, 7, 8, 0};
    p[10] = wm::checksum(std::span<const std::uint8_t>(p.data(), 10));
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  const std::vector<std::uint8_t> other = {0x55, 0x61, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  bytes.insert(bytes.end(), other.begin(), other.end());
  wm::Decoder d;
  std::span<const std::uint8_t> in(bytes);
  int packets = 0;
  while (d.next(in)) ++packets;
  EXPECT_EQ(packets, 2);
  EXPECT_EQ(d.stats().frames_unknown_type, 0u);
  EXPECT_EQ(d.stats().unknown_type_headers, 1u);
}

}  // namespace
