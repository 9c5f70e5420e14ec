// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "data_path.hpp"
#include "takens/drivers/proto/xbus.hpp"
#include "takens/drivers/proto/xbus_config.hpp"
#include "takens/drivers/sample_source.hpp"
#include "test_util.hpp"

namespace xb = takens::drivers::xbus;
using takens::test::parse_hex;

namespace {

std::vector<std::vector<std::uint8_t>> golden() {
  return takens::test::read_hex_lines(takens::test::drivers_data() / "mti300-xbus-packets.hex");
}

std::vector<std::uint8_t> wrap(std::uint8_t mid, const std::vector<std::uint8_t>& data) {
  std::vector<std::uint8_t> out(data.size() + 7);
  out.resize(xb::encode_message(mid, data, out));
  return out;
}

xb::MtData2 decode(const std::vector<std::uint8_t>& msg, xb::MtData2Status* st = nullptr) {
  xb::Message m;
  std::size_t used = 0;
  EXPECT_EQ(xb::parse_message(msg, m, used), xb::ParseStatus::kOk);
  EXPECT_TRUE(m.is(xb::Mid::kMtData2));
  xb::MtData2 d;
  auto s = xb::decode_mtdata2(m.data, d);
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(s.unknown, 0u);
  if (st) *st = s;
  return d;
}

template <std::size_t N>
void expect_values(const std::optional<xb::Values<N>>& v, std::array<double, N> want,
                   double tol = 5.1e-9) {
  ASSERT_TRUE(v.has_value());
  for (std::size_t i = 0; i < N; ++i)
    EXPECT_NEAR(v->v[i], want[i], std::max(tol, std::fabs(want[i]) * 1e-7)) << i;
}

// The values MT Manager printed ("Decoded Info" in mti300-decoded.md). The per-item hex dumps in
// that file were re-typed and disagree with the raw bytes in places; the Decoded Info lines and
// the raw bytes agree, so those are what is checked.
struct Expected {
  std::uint16_t counter;
  std::uint32_t stf;
  std::array<double, 4> quat;
  std::optional<std::array<double, 3>> acc, dv, free_acc, gyr, mag;
  std::optional<std::array<double, 4>> dq;
  std::optional<double> temp;
  std::optional<std::uint32_t> pressure;
  std::uint32_t status;
};

void check(const xb::MtData2& d, const Expected& e) {
  EXPECT_EQ(d.packet_counter, e.counter);
  EXPECT_EQ(d.sample_time_fine, e.stf);
  expect_values(d.quaternion, e.quat);
  EXPECT_EQ(d.quaternion->frame, xb::CoordinateFrame::kEnu);
  EXPECT_EQ(d.quaternion->precision, xb::Precision::kFloat32);
  auto opt3 = [](const auto& got, const std::optional<std::array<double, 3>>& want) {
    EXPECT_EQ(got.has_value(), want.has_value());
    if (want) expect_values(got, *want);
  };
  opt3(d.acceleration_mps2, e.acc);
  opt3(d.delta_v_mps, e.dv);
  opt3(d.free_acceleration_mps2, e.free_acc);
  opt3(d.rate_of_turn_radps, e.gyr);
  opt3(d.magnetic_field_au, e.mag);
  EXPECT_EQ(d.delta_q.has_value(), e.dq.has_value());
  if (e.dq) expect_values(d.delta_q, *e.dq);
  EXPECT_EQ(d.temperature_degc.has_value(), e.temp.has_value());
  if (e.temp) {
    EXPECT_DOUBLE_EQ(d.temperature_degc->v[0], *e.temp);
  }
  EXPECT_EQ(d.baro_pressure_pa, e.pressure);
  EXPECT_EQ(d.status_word, e.status);
}

const Expected kExample4{37261,
                         20332454,
                         {0.71045315, 0.69453555, -0.07777759, -0.08262789},
                         std::array<double, 3>{-0.05550629, 9.81465530, 0.21842313},
                         std::array<double, 3>{-0.00013867, 0.02453661, 0.00054736},
                         std::array<double, 3>{-0.01142347, 0.01110744, 0.02007198},
                         std::array<double, 3>{0.02131760, -0.00327826, -0.00163019},
                         std::array<double, 3>{-0.49215657, 0.70221740, -1.25496686},
                         std::array<double, 4>{1.00000000, 0.00002665, -0.00000410, -0.00000204},
                         37.625,
                         100065u,
                         0b00000000010000000000000000000011u};
const Expected kExample5{64389,
                         27564254,
                         {0.66437358, -0.42175028, 0.02720882, 0.61643654},
                         std::array<double, 3>{-30.28455162, -29.60960007, -71.76024628},
                         std::array<double, 3>{-0.07186279, -0.07130830, -0.18206376},
                         std::array<double, 3>{52.39491272, -62.83823395, -25.59408188},
                         std::array<double, 3>{4.16570139, -10.33340263, -4.51734877},
                         std::array<double, 3>{0.43057421, -0.23942292, 1.37189472},
                         std::array<double, 4>{0.99988699, 0.00520693, -0.01291627, -0.00564647},
                         std::nullopt,
                         100062u,
                         0b00000000010010000001010000000001u};
const Expected kExample6{
    18050,        29686846,     {0.94455600, -0.32308814, 0.01374718, -0.05691256},
    std::nullopt, std::nullopt, std::nullopt,
    std::nullopt, std::nullopt, std::nullopt,
    std::nullopt, std::nullopt, 0b00000000010000000000000000000011u};

double orthonormality_error(const std::array<double, 9>& r) {
  double err = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = 0;
      for (int k = 0; k < 3; ++k)
        dot += r[static_cast<std::size_t>(3 * i + k)] * r[static_cast<std::size_t>(3 * j + k)];
      err = std::max(err, std::fabs(dot - (i == j ? 1.0 : 0.0)));
    }
  return err;
}

}  // namespace

TEST(Xbus, AllSixteenRealMessagesVerify) {
  auto msgs = golden();
  ASSERT_EQ(msgs.size(), 16u);
  std::vector<std::uint8_t> stream;
  int mtdata2 = 0;
  for (auto& m : msgs) {
    xb::Message out;
    std::size_t used = 0;
    ASSERT_EQ(xb::parse_message(m, out, used), xb::ParseStatus::kOk);
    EXPECT_EQ(used, m.size());
    EXPECT_EQ(out.wire_size, m.size());
    if (out.is(xb::Mid::kMtData2)) ++mtdata2;
    stream.insert(stream.end(), m.begin(), m.end());
  }
  EXPECT_EQ(mtdata2, 9);
  xb::Decoder d;
  std::span<const std::uint8_t> in = stream;
  std::vector<std::uint8_t> mids;
  while (auto m = d.next(in)) mids.push_back(m->mid);
  EXPECT_EQ(mids, (std::vector<std::uint8_t>{0x31, 0x8F, 0xC1, 0x03, 0x0D, 0x13, 0x11, 0x36, 0x36,
                                             0x36, 0x36, 0x36, 0x36, 0x36, 0x36, 0x36}));
  EXPECT_EQ(d.stats().frames_ok, 16u);
  EXPECT_EQ(d.stats().bytes_skipped, 0u);
  EXPECT_EQ(d.pending(), 0u);
}

TEST(Xbus, BundledCopyMatchesSharedData) {
  TAKENS_REQUIRE_SHARED("xsens");
  auto shared = takens::test::read_hex_lines(takens::test::shared_data() / "xsens" /
                                             "mti300-xbus-packets.hex");
  EXPECT_EQ(shared, golden());
}

TEST(Xbus, RealMtData2DecodeToMtManagerValues) {
  auto msgs = golden();
  check(decode(msgs[7]), kExample6);
  check(decode(msgs[8]), kExample5);
  check(decode(msgs[9]), kExample4);
}

TEST(Xbus, RealMtData2WithFixedPointAndFloat64) {
  auto msgs = golden();
  // Message 11: Euler angles fixed 12.20, DeltaQ fixed 16.32, magnetic field float64, temperature.
  auto m11 = decode(msgs[10]);
  EXPECT_EQ(m11.packet_counter, 15325);
  ASSERT_TRUE(m11.euler_deg);
  EXPECT_EQ(m11.euler_deg->precision, xb::Precision::kFixed1220);
  EXPECT_NEAR(m11.euler_deg->v[0], -0.98261547, 1e-6);  // raw FFF04735 / 2^20
  EXPECT_NEAR(m11.euler_deg->v[2], 115.70063019, 1e-6);
  ASSERT_TRUE(m11.delta_q);
  EXPECT_EQ(m11.delta_q->precision, xb::Precision::kFixed1632);
  double n = 0;
  for (double q : m11.delta_q->v) n += q * q;
  EXPECT_NEAR(n, 1.0, 1e-6);  // a unit quaternion: the 16.32 layout is right
  ASSERT_TRUE(m11.magnetic_field_au);
  EXPECT_EQ(m11.magnetic_field_au->precision, xb::Precision::kFloat64);
  EXPECT_DOUBLE_EQ(m11.temperature_degc->v[0], 27.4375);
  // Message 12: magnetic field fixed 12.20, temperature fixed 16.32 (24.375 exactly).
  auto m12 = decode(msgs[11]);
  EXPECT_EQ(m12.packet_counter, 65144);
  EXPECT_EQ(m12.temperature_degc->precision, xb::Precision::kFixed1632);
  EXPECT_DOUBLE_EQ(m12.temperature_degc->v[0], 24.375);
  EXPECT_EQ(m12.magnetic_field_au->precision, xb::Precision::kFixed1220);
  // Messages 13-16: the same rotation matrix in the four precisions, taken moments apart.
  const xb::Precision precs[] = {xb::Precision::kFloat32, xb::Precision::kFixed1220,
                                 xb::Precision::kFixed1632, xb::Precision::kFloat64};
  std::array<double, 9> first{};
  for (int k = 0; k < 4; ++k) {
    auto d = decode(msgs[static_cast<std::size_t>(12 + k)]);
    ASSERT_TRUE(d.rotation_matrix);
    EXPECT_EQ(d.rotation_matrix->precision, precs[k]);
    EXPECT_LT(orthonormality_error(d.rotation_matrix->v), 2e-5) << k;
    if (k == 0) first = d.rotation_matrix->v;
    for (std::size_t i = 0; i < 9; ++i) EXPECT_NEAR(d.rotation_matrix->v[i], first[i], 0.02);
  }
}

TEST(Xbus, DocumentedPayloadsWithoutHeaderDecodeToo) {
  // Example 6's raw data block is message 8's payload; wrapping it gives the same message.
  auto msgs = golden();
  auto ex6 = parse_hex(
      "10 20 02 46 82 10 60 04 01 C4 FC 3E 20 10 10 3F 71 CE 6C BE A5 6B CF 3C 61 3B D8 BD 69 1D "
      "25 E0 20 04 00 40 00 03");
  EXPECT_EQ(wrap(0x36, ex6), msgs[7]);
  // Example 3 (no mag, no temp), only documented as a payload.
  auto ex3 = parse_hex(
      "10 20 02 8D 90 10 60 04 00 54 DB F1 20 10 10 3F 7F 89 11 BC 11 1D FA 3B A0 CE F0 BD 73 25 "
      "73 40 20 0C BD DC F9 D0 BE 3C 86 19 41 1D 0B 47 40 10 0C B9 8D B0 00 B9 F1 48 00 3C C9 04 "
      "30 40 30 0C BC B9 89 2E BB 09 8C 00 3C A7 08 00 80 20 0C BA 63 BC 01 BC 04 D6 3F BB 6D E3 "
      "FE 80 30 10 3F 80 00 01 B5 91 C0 00 B7 2A 08 00 B6 98 40 00 E0 20 04 00 40 00 03");
  ASSERT_EQ(ex3.size(), 117u);
  check(decode(wrap(0x36, ex3)),
        Expected{36240,
                 5561329,
                 {0.99818522, -0.00885724, 0.00490748, -0.05936189},
                 std::array<double, 3>{-0.10789835, -0.18410529, 9.81525326},
                 std::array<double, 3>{-0.00027025, -0.00046021, 0.02453813},
                 std::array<double, 3>{-0.02264842, -0.00209880, 0.02038956},
                 std::array<double, 3>{-0.00086874, -0.00810772, -0.00362992},
                 std::nullopt,
                 std::array<double, 4>{1.00000012, -0.00000109, -0.00001013, -0.00000454},
                 std::nullopt,
                 std::nullopt,
                 0b00000000010000000000000000000011u});
}

TEST(Xbus, EncodersMatchMtManagerBytes) {
  EXPECT_EQ(xb::go_to_config(), (std::array<std::uint8_t, 5>{0xFA, 0xFF, 0x30, 0x00, 0xD1}));
  EXPECT_EQ(xb::go_to_measurement(), (std::array<std::uint8_t, 5>{0xFA, 0xFF, 0x10, 0x00, 0xF1}));
  // The SetOutputConfiguration MT Manager wrote (mti300-decoded.md): checksum 0x99.
  const std::vector<xb::OutputSetting> cfg = {{0x1020, 0xFFFF}, {0x1060, 0xFFFF}, {0x2010, 400},
                                              {0x4020, 400},    {0x4010, 400},    {0x4030, 400},
                                              {0x8020, 400},    {0x8030, 400},    {0xC020, 100},
                                              {0x0810, 10},     {0x3010, 50},     {0xE020, 0xFFFF}};
  std::array<std::uint8_t, 64> out{};
  const auto n = xb::set_output_configuration(cfg, out);
  ASSERT_EQ(n, 5u + 48u);
  auto want = parse_hex(
      "FA FF C0 30 10 20 FF FF 10 60 FF FF 20 10 01 90 40 20 01 90 40 10 01 90 40 30 01 90 80 20 "
      "01 90 80 30 01 90 C0 20 00 64 08 10 00 0A 30 10 00 32 E0 20 FF FF 99");
  EXPECT_EQ(std::vector<std::uint8_t>(out.begin(), out.begin() + static_cast<long>(n)), want);
  std::array<std::uint8_t, 10> small{};
  EXPECT_EQ(xb::set_output_configuration(cfg, small), 0u);
}

TEST(Xbus, ExtendedLengthRoundTripAndTooLong) {
  std::vector<std::uint8_t> data(300);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(i * 7);
  auto msg = wrap(0x36, data);
  ASSERT_EQ(msg.size(), 300u + 7u);
  EXPECT_EQ(msg[3], 0xFF);
  EXPECT_EQ(msg[4], 0x01);
  EXPECT_EQ(msg[5], 0x2C);
  xb::Decoder d;
  std::vector<std::uint8_t> s = {0xFA, 0xFF, 0x36, 0xFF, 0x0B, 0xB8};  // 3000 bytes announced
  s.insert(s.end(), msg.begin(), msg.end());
  std::span<const std::uint8_t> in = s;
  auto m = d.next(in);
  ASSERT_TRUE(m);
  EXPECT_TRUE(std::equal(m->data.begin(), m->data.end(), data.begin(), data.end()));
  EXPECT_EQ(d.stats().too_long, 1u);
  EXPECT_EQ(d.stats().bytes_skipped, 6u);
  xb::Message pm;
  std::size_t used = 0;
  EXPECT_EQ(xb::parse_message(std::span(s).first(6), pm, used), xb::ParseStatus::kTooLong);
  EXPECT_EQ(xb::parse_message(std::span(msg).first(100), pm, used), xb::ParseStatus::kTruncated);
  auto bad = msg;
  bad[50] ^= 0x10;
  EXPECT_EQ(xb::parse_message(bad, pm, used), xb::ParseStatus::kBadChecksum);
}

TEST(Xbus, PrecisionAndFrameBits) {
  // Acceleration float64 in NED, rate of turn float32 NWU, free acceleration with reserved frame.
  std::vector<std::uint8_t> data = {0x40, 0x27, 24};
  const double acc[3] = {1.5, -2.25, 9.75};
  for (double a : acc) {
    std::uint64_t u;
    std::memcpy(&u, &a, 8);
    for (int k = 7; k >= 0; --k) data.push_back(static_cast<std::uint8_t>(u >> (8 * k)));
  }
  const std::uint8_t gyr[] = {0x80, 0x28, 12, 0x3F, 0x80, 0, 0, 0x40, 0, 0, 0, 0xC0, 0x40, 0, 0};
  data.insert(data.end(), std::begin(gyr), std::end(gyr));
  const std::uint8_t reserved[] = {0x40, 0x3C, 12, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  data.insert(data.end(), std::begin(reserved), std::end(reserved));
  const std::uint8_t unknown[] = {0x71, 0x10, 2, 0xAB, 0xCD};
  data.insert(data.end(), std::begin(unknown), std::end(unknown));
  const std::uint8_t badsize[] = {0x40, 0x20, 8, 0, 0, 0, 0, 0, 0, 0, 0};
  data.insert(data.end(), std::begin(badsize), std::end(badsize));
  xb::MtData2 d;
  auto st = xb::decode_mtdata2(data, d);
  EXPECT_EQ(st.items, 5u);
  EXPECT_EQ(st.decoded, 2u);
  EXPECT_EQ(st.unknown, 1u);
  EXPECT_EQ(st.bad_size, 2u);  // reserved frame, and acceleration with 8 bytes
  EXPECT_FALSE(st.truncated);
  ASSERT_TRUE(d.acceleration_mps2);
  EXPECT_EQ(d.acceleration_mps2->frame, xb::CoordinateFrame::kNed);
  EXPECT_EQ(d.acceleration_mps2->precision, xb::Precision::kFloat64);
  EXPECT_DOUBLE_EQ(d.acceleration_mps2->v[1], -2.25);
  ASSERT_TRUE(d.rate_of_turn_radps);
  EXPECT_EQ(d.rate_of_turn_radps->frame, xb::CoordinateFrame::kNwu);
  EXPECT_FLOAT_EQ(static_cast<float>(d.rate_of_turn_radps->v[2]), -3.0f);
  // Truncated item.
  data.push_back(0x10);
  data.push_back(0x20);
  data.push_back(2);
  data.push_back(0);
  st = xb::decode_mtdata2(data, d);
  EXPECT_TRUE(st.truncated);
  EXPECT_FALSE(st.ok());
}

namespace {
// Reference scan: take a message where one verifies, else skip one byte.
std::size_t reference_count(std::span<const std::uint8_t> b, std::size_t& skipped) {
  std::size_t i = 0, n = 0;
  skipped = 0;
  while (i < b.size()) {
    xb::Message m;
    std::size_t used = 0;
    if (xb::parse_message(b.subspan(i), m, used) == xb::ParseStatus::kOk) {
      ++n;
      i += used;
    } else {
      ++skipped;
      ++i;
    }
  }
  return n;
}
}  // namespace

TEST(Xbus, GarbageBitFlipsTruncationSweepMatchesReference) {
  auto msgs = golden();
  for (std::uint32_t seed = 1; seed <= 30; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> byte(0, 255);
    std::vector<std::uint8_t> s;
    std::size_t intact = 0;
    for (int i = 0; i < 120; ++i) {
      auto m = msgs[static_cast<std::size_t>(byte(rng)) % msgs.size()];
      const int kind = byte(rng) % 6;
      if (kind == 0)
        m[static_cast<std::size_t>(byte(rng)) % m.size()] ^=
            static_cast<std::uint8_t>(1u << (byte(rng) % 8));
      if (kind == 1) m.resize(static_cast<std::size_t>(byte(rng)) % m.size());
      if (kind == 2)
        m.insert(m.begin() + 4 + byte(rng) % static_cast<int>(m.size() - 4),
                 static_cast<std::uint8_t>(byte(rng)));
      if (kind == 3) {
        for (int k = byte(rng) % 9; k > 0; --k) s.push_back(static_cast<std::uint8_t>(byte(rng)));
        s.push_back(0xFA);  // a lone preamble now and then
      }
      if (kind >= 3) ++intact;
      s.insert(s.end(), m.begin(), m.end());
    }
    std::size_t ref_skipped = 0;
    const std::size_t ref = reference_count(s, ref_skipped);
    xb::Decoder d;
    std::size_t got = 0, pos = 0;
    while (pos < s.size()) {
      const std::size_t n =
          std::min<std::size_t>(s.size() - pos, static_cast<std::size_t>(1 + byte(rng) % 64));
      std::span<const std::uint8_t> chunk(s.data() + pos, n);
      while (auto m = d.next(chunk)) {
        xb::Message check;
        std::size_t used = 0;
        // Whatever comes out verifies on its own.
        std::vector<std::uint8_t> again(m->data.size() + 7);
        again.resize(xb::encode_message(m->mid, m->data, again));
        EXPECT_EQ(xb::parse_message(again, check, used), xb::ParseStatus::kOk);
        ++got;
      }
      pos += n;
    }
    while (d.finish()) ++got;
    EXPECT_GE(got, intact) << "seed " << seed;
    EXPECT_EQ(got, ref) << "seed " << seed;
    EXPECT_EQ(d.stats().frames_ok, got);
    EXPECT_EQ(d.stats().bytes_in, s.size());
    EXPECT_EQ(d.stats().bytes_skipped, ref_skipped) << "seed " << seed;
    EXPECT_EQ(d.pending(), 0u);
  }
}

// --- Configuration state machine -----------------------------------------------------------

namespace {
xb::Message msg(std::uint8_t mid, std::span<const std::uint8_t> data = {}) {
  return {mid, data};
}
}  // namespace

TEST(XbusConfigurator, HappyPath) {
  xb::Configurator c(xb::acceleration_settings(100));
  c.start(0);
  const auto gtc = xb::go_to_config();
  const auto gtm = xb::go_to_measurement();
  auto tx = c.poll(0);
  EXPECT_TRUE(std::equal(tx.begin(), tx.end(), gtc.begin(), gtc.end()));
  EXPECT_TRUE(c.poll(10).empty());  // nothing new until an ack or a time-out
  const std::uint8_t mtdata[] = {0x10, 0x20, 0x02, 0x00, 0x01};
  c.on_message(msg(0x36, mtdata), 20);  // the device still streams: ignored
  EXPECT_EQ(c.ignored_messages(), 1u);
  c.on_message(msg(0x31), 30);
  EXPECT_EQ(c.state(), xb::Configurator::State::kAwaitOutputAck);
  tx = c.poll(30);
  ASSERT_EQ(tx.size(), 5u + 12u);
  EXPECT_EQ(tx[2], 0xC0);
  EXPECT_EQ(tx[12], 0x40);  // third pair: acceleration at 100 Hz
  EXPECT_EQ(tx[13], 0x20);
  EXPECT_EQ(tx[15], 100);
  const std::uint8_t echo[] = {0x10, 0x20, 0xFF, 0xFF};
  c.on_message(msg(0xC1, echo), 40);
  EXPECT_EQ(c.acknowledged_output().size(), 4u);
  tx = c.poll(40);
  EXPECT_TRUE(std::equal(tx.begin(), tx.end(), gtm.begin(), gtm.end()));
  c.on_message(msg(0x11), 50);
  EXPECT_EQ(c.state(), xb::Configurator::State::kDone);
  EXPECT_TRUE(c.poll(5000).empty());
  EXPECT_EQ(c.retries(), 0u);
}

TEST(XbusConfigurator, RetriesThenTimesOut) {
  auto s = xb::acceleration_settings(400);
  s.timeout_ms = 100;
  s.max_retries = 2;
  xb::Configurator c(s);
  c.start(1000);
  EXPECT_FALSE(c.poll(1000).empty());
  EXPECT_TRUE(c.poll(1099).empty());
  EXPECT_FALSE(c.poll(1100).empty());  // retry 1
  EXPECT_FALSE(c.poll(1200).empty());  // retry 2
  EXPECT_EQ(c.retries(), 2u);
  EXPECT_TRUE(c.poll(1300).empty());
  EXPECT_EQ(c.state(), xb::Configurator::State::kFailed);
  EXPECT_EQ(c.failure(), xb::Configurator::Failure::kTimeout);
}

TEST(XbusConfigurator, RetryThenAckContinues) {
  auto s = xb::acceleration_settings(100);
  s.timeout_ms = 100;
  xb::Configurator c(s);
  c.start(0);
  c.poll(0);
  c.on_message(msg(0x31), 10);
  c.poll(10);
  EXPECT_FALSE(c.poll(110).empty());  // SetOutputConfiguration re-sent
  EXPECT_EQ(c.retries(), 1u);
  c.on_message(msg(0xC1), 120);
  EXPECT_EQ(c.state(), xb::Configurator::State::kAwaitMeasurementAck);
}

TEST(XbusConfigurator, DeviceErrorStops) {
  xb::Configurator c(xb::acceleration_settings(100));
  c.start(0);
  c.poll(0);
  c.on_message(msg(0x31), 1);
  c.poll(1);
  const std::uint8_t code[] = {0x20};  // "invalid period"
  c.on_message(msg(0x42, code), 2);
  EXPECT_EQ(c.state(), xb::Configurator::State::kFailed);
  EXPECT_EQ(c.failure(), xb::Configurator::Failure::kDeviceError);
  EXPECT_EQ(c.device_error(), 0x20);
  EXPECT_TRUE(c.poll(10000).empty());
}

TEST(XbusConfigurator, RejectsEmptySettings) {
  xb::Configurator c(xb::ConfiguratorSettings{});
  c.start(0);
  EXPECT_EQ(c.failure(), xb::Configurator::Failure::kBadSettings);
  EXPECT_TRUE(c.poll(0).empty());
}

// The DeviceID tells one MTi from another at a reconnection.
TEST(XbusConfigurator, IdentifyOnlyAsksForTheDeviceIdAndReturnsToMeasurement) {
  xb::Configurator c(xb::identify_settings());
  c.start(0);
  const auto gtc = xb::go_to_config(), rdid = xb::req_did(), gtm = xb::go_to_measurement();
  auto tx = c.poll(0);
  EXPECT_TRUE(std::equal(tx.begin(), tx.end(), gtc.begin(), gtc.end()));
  c.on_message(msg(0x31), 5);
  EXPECT_TRUE(c.config_acknowledged());
  EXPECT_EQ(c.state(), xb::Configurator::State::kAwaitDeviceId);
  tx = c.poll(5);
  EXPECT_TRUE(std::equal(tx.begin(), tx.end(), rdid.begin(), rdid.end()));
  const std::uint8_t id[] = {0x03, 0x70, 0x03, 0xF8};
  c.on_message(msg(0x01, id), 6);
  tx = c.poll(6);  // no output configuration: straight back to measurement
  EXPECT_TRUE(std::equal(tx.begin(), tx.end(), gtm.begin(), gtm.end()));
  c.on_message(msg(0x11), 7);
  EXPECT_EQ(c.state(), xb::Configurator::State::kDone);
  ASSERT_TRUE(c.device_id());
  EXPECT_STREQ(xb::device_id_text(*c.device_id()).data(), "037003F8");
}

TEST(XbusConfigurator, AnUnansweredOrRefusedReqDidStillEndsInMeasurement) {
  for (const bool refused : {false, true}) {
    auto s = xb::identify_settings();
    s.timeout_ms = 100;
    s.max_retries = 1;
    xb::Configurator c(s);
    c.start(0);
    c.poll(0);
    c.on_message(msg(0x31), 1);
    EXPECT_EQ(c.poll(1)[2], 0x00);  // ReqDID
    if (refused) {
      const std::uint8_t code[] = {0x04};
      c.on_message(msg(0x42, code), 2);
    } else {
      EXPECT_EQ(c.poll(101)[2], 0x00);  // re-sent once
      EXPECT_TRUE(c.poll(150).empty());
    }
    const auto tx = c.poll(refused ? 2 : 201);  // given up: GoToMeasurement, no failure
    ASSERT_EQ(tx.size(), 5u) << refused;
    EXPECT_EQ(tx[2], 0x10) << refused;
    c.on_message(msg(0x11), 210);
    EXPECT_EQ(c.state(), xb::Configurator::State::kDone) << refused;
    EXPECT_FALSE(c.device_id()) << refused;
  }
}

TEST(XbusConfigurator, FullConfigurationWithTheDeviceId) {
  auto s = xb::acceleration_settings(100);
  s.request_device_id = true;
  xb::Configurator c(s);
  c.start(0);
  c.poll(0);
  c.on_message(msg(0x31), 1);
  EXPECT_EQ(c.poll(1)[2], 0x00);
  const std::uint8_t id[] = {0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF};  // 8 bytes
  c.on_message(msg(0x01, id), 2);
  EXPECT_EQ(c.poll(2)[2], 0xC0);
  c.on_message(msg(0xC1), 3);
  EXPECT_EQ(c.poll(3)[2], 0x10);
  c.on_message(msg(0x11), 4);
  EXPECT_EQ(c.state(), xb::Configurator::State::kDone);
  ASSERT_TRUE(c.device_id());
  EXPECT_STREQ(xb::device_id_text(*c.device_id()).data(), "0123456789ABCDEF");
}

TEST(XbusConfigurator, NoAnswerToGoToConfigIsATimeOutBeforeConfigMode) {
  auto s = xb::identify_settings();
  s.timeout_ms = 100;
  s.max_retries = 0;
  xb::Configurator c(s);
  c.start(0);
  c.poll(0);
  EXPECT_TRUE(c.poll(100).empty());
  EXPECT_EQ(c.failure(), xb::Configurator::Failure::kTimeout);
  EXPECT_FALSE(c.config_acknowledged());
}

// The real MTi-300's InitMTResults (0x03) holds the DeviceID that MT Manager shows
// ("Device ID: 037003F8" in ../shared/data/xsens/mti300-decoded.md); DeviceID (0x01) carries it
// the same way; ReqDID is the 5-byte request.
TEST(XbusDeviceId, RealMti300InitMtResultsAndTheDeviceIdMessage) {
  const auto lines = golden();
  std::optional<xb::DeviceId> id;
  for (const auto& l : lines) {
    xb::Message m;
    std::size_t used = 0;
    if (xb::parse_message(l, m, used) == xb::ParseStatus::kOk && m.is(xb::Mid::kInitMtResults))
      id = xb::device_id(m);
  }
  ASSERT_TRUE(id) << "no InitMTResults in the capture";
  EXPECT_STREQ(xb::device_id_text(*id).data(), "037003F8");
  std::array<std::uint8_t, 16> buf{};
  const std::size_t n = xb::encode_device_id(*id, buf);
  EXPECT_EQ(takens::test::hex_string({buf.begin(), buf.begin() + static_cast<long>(n)}),
            "FAFF0104037003F88E");
  xb::Message m;
  std::size_t used = 0;
  ASSERT_EQ(xb::parse_message(std::span(buf.data(), n), m, used), xb::ParseStatus::kOk);
  EXPECT_EQ(xb::device_id(m), id);
  const auto rd = xb::req_did();
  EXPECT_EQ(takens::test::hex_string({rd.begin(), rd.end()}), "FAFF000001");
  const std::uint8_t three[] = {1, 2, 3};  // neither 4 nor 8 bytes: not a DeviceID
  EXPECT_FALSE(xb::device_id(msg(0x01, three)));
  EXPECT_FALSE(xb::device_id(msg(0x36, std::span(buf.data() + 4, 4))));
}

// Found by fuzz_xbus: the long length form may announce fewer than 255 bytes; it is legal and
// its wire size is reported as sent.
TEST(Xbus, LongLengthFormWithShortData) {
  std::vector<std::uint8_t> m = {0xFA, 0xFF, 0x02, 0xFF, 0x00, 0x01, 0x5A};
  m.push_back(xb::checksum_for(std::span(m).subspan(1)));
  xb::Message out;
  std::size_t used = 0;
  ASSERT_EQ(xb::parse_message(m, out, used), xb::ParseStatus::kOk);
  EXPECT_EQ(out.wire_size, 8u);
  EXPECT_EQ(out.data.size(), 1u);
  xb::Decoder d;
  std::span<const std::uint8_t> in = m;
  auto got = d.next(in);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->wire_size, 8u);
  EXPECT_EQ(got->data[0], 0x5A);
}

TEST(Xbus, AcksErrorsAndMtData2EncoderRoundTrip) {
  const std::uint8_t code[] = {0x04};
  EXPECT_TRUE(xb::is_ack(0x30, xb::Message{0x31, {}}));
  EXPECT_FALSE(xb::is_ack(0x30, xb::Message{0x30, {}}));
  EXPECT_TRUE(xb::is_ack(0xC0, xb::Message{0xC1, {}}));
  EXPECT_EQ(xb::error_code(xb::Message{0x42, code}), 0x04);
  EXPECT_FALSE(xb::error_code(xb::Message{0x36, code}));
  std::array<std::uint8_t, 64> out{};
  const std::size_t n =
      xb::encode_mtdata2_acceleration(65535, 123456789, {0.125, -9.80665, 3.3}, out);
  ASSERT_EQ(n, 5u + 27u);
  xb::Decoder d;
  std::span<const std::uint8_t> in(out.data(), n);
  auto m = d.next(in);
  ASSERT_TRUE(m);
  xb::MtData2 v;
  EXPECT_TRUE(xb::decode_mtdata2(m->data, v).ok());
  EXPECT_EQ(v.packet_counter, 65535);
  EXPECT_EQ(v.sample_time_fine, 123456789u);
  ASSERT_TRUE(v.acceleration_mps2);
  EXPECT_EQ(v.acceleration_mps2->v[0], 0.125);
  EXPECT_EQ(v.acceleration_mps2->v[1], static_cast<double>(static_cast<float>(-9.80665)));
  std::array<std::uint8_t, 20> small{};
  EXPECT_EQ(xb::encode_mtdata2_acceleration(1, 2, {0, 0, 0}, small), 0u);
}

// --- What real MTi output carries, and which acceleration a sample is ------------

namespace {

std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// output.golden of einride/xsens-go: blocks separated by blank lines; in a block, "Name:" lines
// followed by indented "  value" or "  Key:value" lines.
using GoldenBlock =
    std::vector<std::pair<std::string, std::vector<std::pair<std::string, std::string>>>>;
std::vector<GoldenBlock> read_golden(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::vector<GoldenBlock> out(1);
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty()) {
      if (!out.back().empty()) out.emplace_back();
      continue;
    }
    if (line.rfind("  ", 0) == 0) {
      const std::string v = line.substr(2);
      const auto colon = v.find(':');
      // "2019-01-20T13:47:24.1219Z" has colons too: a Key starts with a letter.
      const bool keyed =
          colon != std::string::npos && std::isalpha(static_cast<unsigned char>(v[0]));
      out.back().back().second.emplace_back(keyed ? v.substr(0, colon) : "",
                                            keyed ? v.substr(colon + 1) : v);
    } else {
      out.back().emplace_back(line.substr(0, line.size() - 1), decltype(GoldenBlock{}[0].second){});
    }
  }
  if (out.back().empty()) out.pop_back();
  return out;
}

std::string bits(std::uint32_t v, int n) {
  std::string s;
  for (int k = n - 1; k >= 0; --k) s += ((v >> k) & 1u) ? '1' : '0';
  return s;
}

// Go's RFC 3339 with nanoseconds, trailing zeros of the fraction trimmed.
std::string iso(const xb::UtcTime& t) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04u-%02u-%02uT%02u:%02u:%02u", unsigned{t.year},
                unsigned{t.month}, unsigned{t.day}, unsigned{t.hour}, unsigned{t.minute},
                unsigned{t.second});
  std::string s = buf;
  if (t.nanosecond != 0) {
    std::snprintf(buf, sizeof buf, ".%09u", static_cast<unsigned>(t.nanosecond));
    std::string frac = buf;
    while (frac.back() == '0') frac.pop_back();
    s += frac;
  }
  return s + "Z";
}

struct RealCapture {
  std::vector<xb::MtData2> msgs;
  std::vector<xb::MtData2Status> status;
};

RealCapture decode_capture(const std::string& dir) {
  const auto bytes = read_bytes(takens::test::drivers_data() / "xsens-go" / dir / "output.bin");
  EXPECT_GT(bytes.size(), 14000u);
  RealCapture c;
  xb::Decoder dec;
  std::span<const std::uint8_t> in(bytes);
  while (auto m = dec.next(in)) {
    EXPECT_TRUE(m->is(xb::Mid::kMtData2));
    c.msgs.emplace_back();
    c.status.push_back(xb::decode_mtdata2(m->data, c.msgs.back()));
  }
  EXPECT_EQ(dec.stats().bytes_skipped, 0u);
  EXPECT_EQ(dec.stats().bad_checksum, 0u);
  EXPECT_EQ(dec.pending(), 0u);
  return c;
}

template <std::size_t N>
void expect_golden(const std::optional<xb::Values<N>>& v,
                   const std::vector<std::pair<std::string, std::string>>& g,
                   const std::string& what) {
  ASSERT_TRUE(v.has_value()) << what;
  ASSERT_EQ(g.size(), N) << what;
  // Exact: the golden numbers are the shortest text of the same doubles (float32 widened, or
  // the 12.20 fixed-point value).
  for (std::size_t i = 0; i < N; ++i) EXPECT_EQ(v->v[i], std::stod(g[i].second)) << what << i;
}

void check_against_golden(const std::string& dir, xb::Precision precision) {
  const auto c = decode_capture(dir);
  const auto golden =
      read_golden(takens::test::drivers_data() / "xsens-go" / dir / "output.golden");
  ASSERT_EQ(c.msgs.size(), 100u);
  ASSERT_EQ(golden.size(), 100u);
  int gnss = 0, fields = 0;
  for (std::size_t k = 0; k < c.msgs.size(); ++k) {
    SCOPED_TRACE("message " + std::to_string(k));
    const auto& m = c.msgs[k];
    const auto& st = c.status[k];
    EXPECT_TRUE(st.ok());
    EXPECT_EQ(st.unknown, 0u);
    EXPECT_EQ(st.decoded + st.skipped, st.items);
    EXPECT_EQ(st.items, golden[k].size());  // every item of the message is in the golden block
    for (const auto& [name, g] : golden[k]) {
      ++fields;
      const std::string base = name.substr(0, name.find('('));
      if (name.find('(') != std::string::npos) {
        EXPECT_NE(name.find(precision == xb::Precision::kFloat32 ? "Float32" : "FP1220"),
                  std::string::npos)
            << name;
      }
      if (base == "PacketCounter") {
        ASSERT_TRUE(m.packet_counter);
        EXPECT_EQ(std::to_string(*m.packet_counter), g.at(0).second);
      } else if (base == "SampleTimeFine") {
        ASSERT_TRUE(m.sample_time_fine);
        EXPECT_EQ(std::to_string(*m.sample_time_fine), g.at(0).second);
      } else if (base == "UTCTime") {
        ASSERT_TRUE(m.utc_time);
        EXPECT_EQ(iso(*m.utc_time), g.at(0).second);
      } else if (base == "StatusWord") {
        ASSERT_TRUE(m.status_word);
        EXPECT_EQ(bits(*m.status_word, 32), g.at(0).second);
      } else if (base == "StatusByte") {
        ASSERT_TRUE(m.status_byte);
        EXPECT_EQ(bits(*m.status_byte, 8), g.at(0).second);
      } else if (base == "EulerAngles") {
        expect_golden(m.euler_deg, g, name);
        EXPECT_EQ(m.euler_deg->frame, xb::CoordinateFrame::kEnu);
        EXPECT_EQ(m.euler_deg->precision, precision);
      } else if (base == "Acceleration") {
        expect_golden(m.acceleration_mps2, g, name);
        EXPECT_EQ(m.acceleration_mps2->precision, precision);
      } else if (base == "DeltaV") {
        expect_golden(m.delta_v_mps, g, name);
      } else if (base == "RateOfTurn") {
        expect_golden(m.rate_of_turn_radps, g, name);
      } else if (base == "DeltaQ") {
        expect_golden(m.delta_q, g, name);
      } else if (base == "LatLon") {
        expect_golden(m.lat_lon_deg, g, name);
      } else if (base == "AltitudeEllipsoid") {
        expect_golden(m.altitude_ellipsoid_m, g, name);
      } else if (base == "VelocityXYZ") {
        expect_golden(m.velocity_mps, g, name);
        EXPECT_EQ(m.velocity_mps->frame, xb::CoordinateFrame::kEnu);
      } else if (base == "GNSSPVTData") {
        ++gnss;
        EXPECT_TRUE(m.gnss_only);  // skipped by name, and the message marked
        EXPECT_EQ(st.skipped, 1u);
      } else {
        ADD_FAILURE() << "golden field not checked: " << name;
      }
    }
    EXPECT_EQ(m.gnss_only, st.skipped == 1);
    EXPECT_FALSE(m.free_acceleration_mps2);
  }
  EXPECT_EQ(gnss, 4);
  EXPECT_GT(fields, 900);
}

}  // namespace

TEST(XbusRealMti, Float32CaptureDecodesToGoldenValues) {
  check_against_golden("1", xb::Precision::kFloat32);
}

TEST(XbusRealMti, Fixed1220CaptureDecodesToGoldenValues) {
  check_against_golden("2", xb::Precision::kFixed1220);
}

TEST(XbusRealMti, BundledCopiesMatchSharedData) {
  TAKENS_REQUIRE_SHARED("xsens/xsens-go");
  for (const char* d : {"1", "2"})
    for (const char* f : {"output.bin", "output.golden"})
      EXPECT_EQ(read_bytes(takens::test::drivers_data() / "xsens-go" / d / f),
                read_bytes(takens::test::shared_data() / "xsens" / "xsens-go" / d / f))
          << d << "/" << f;
}

// The GNSS-only messages' SampleTimeFine goes back; the inertial ones' is a 100 Hz clock. The
// picker records the 96 Acceleration samples at their device times and never the GNSS time.
TEST(XbusRealMti, GnssOnlyMessagesDoNotMoveTheClock) {
  for (const char* dir : {"1", "2"}) {
    SCOPED_TRACE(dir);
    const auto c = decode_capture(dir);
    std::optional<std::uint32_t> last;
    int backwards = 0;
    std::uint32_t worst_back = 0;
    xb::AccelerationPicker picker;
    std::uint64_t last_us = 0;
    for (const auto& m : c.msgs) {
      ASSERT_TRUE(m.sample_time_fine);
      if (last && *m.sample_time_fine < *last) {
        ++backwards;
        worst_back = std::max(worst_back, *last - *m.sample_time_fine);
        EXPECT_TRUE(m.gnss_only);  // only GNSS messages go back
      }
      if (m.gnss_only) {
        EXPECT_FALSE(m.clock_ticks());
      } else {
        ASSERT_TRUE(m.clock_ticks());
        if (last) {
          EXPECT_EQ(*m.clock_ticks() - *last, 100u);  // 10 kHz ticks at 100 Hz
        }
        last = m.clock_ticks();
      }
      const auto p = picker.pick(m);
      if (m.gnss_only) {
        EXPECT_EQ(p.action, xb::AccelerationPicker::Action::kSkip);
        EXPECT_FALSE(p.has_time);
      } else {
        ASSERT_EQ(p.action, xb::AccelerationPicker::Action::kRecord);
        EXPECT_EQ(p.quantity, xb::AccelQuantity::kAcceleration);
        EXPECT_STREQ(p.frame, "sensor");
        EXPECT_EQ(p.accel_mps2, m.acceleration_mps2->v);
        ASSERT_TRUE(p.has_time);
        EXPECT_GT(p.device_time_us, last_us);
        last_us = p.device_time_us;
      }
    }
    EXPECT_EQ(backwards, 4);  // every GNSS message of the capture
    EXPECT_EQ(worst_back, std::string(dir) == "1" ? 419u : 462u);  // ticks: 0.042, 0.046 s
    EXPECT_EQ(picker.recorded(), 96u);
    EXPECT_EQ(picker.skipped_gnss(), 4u);
  }
}

namespace {
void put_item(std::vector<std::uint8_t>& d, std::uint16_t id, std::vector<std::uint8_t> bytes) {
  d.push_back(static_cast<std::uint8_t>(id >> 8));
  d.push_back(static_cast<std::uint8_t>(id & 0xFF));
  d.push_back(static_cast<std::uint8_t>(bytes.size()));
  d.insert(d.end(), bytes.begin(), bytes.end());
}
std::vector<std::uint8_t> f32x3(float a, float b, float c) {
  std::vector<std::uint8_t> out;
  for (float f : {a, b, c}) {
    const auto u = std::bit_cast<std::uint32_t>(f);
    for (int k = 3; k >= 0; --k) out.push_back(static_cast<std::uint8_t>(u >> (8 * k)));
  }
  return out;
}
std::vector<std::uint8_t> be32(std::uint32_t u) {
  return {static_cast<std::uint8_t>(u >> 24), static_cast<std::uint8_t>(u >> 16),
          static_cast<std::uint8_t>(u >> 8), static_cast<std::uint8_t>(u)};
}
}  // namespace

TEST(Xbus, TimeStatusAndHighRateItemsDecode) {
  std::vector<std::uint8_t> d;
  put_item(d, xb::data_id::kUtcTime, {0x07, 0x44, 0x0B, 0xE0, 0x07, 0xE3, 1, 20, 13, 47, 24, 0x37});
  put_item(d, xb::data_id::kSampleTimeCoarse, be32(5170));
  put_item(d, xb::data_id::kStatusByte, {0x05});
  put_item(d, xb::data_id::kAccelerationHr, f32x3(0.5f, -9.75f, 1.25f));
  put_item(d, xb::data_id::kRateOfTurnHr, f32x3(0.125f, 0.25f, -0.5f));
  xb::MtData2 m;
  const auto st = xb::decode_mtdata2(d, m);
  EXPECT_EQ(st.items, 5u);
  EXPECT_EQ(st.decoded, 5u);
  EXPECT_EQ(st.unknown, 0u);
  ASSERT_TRUE(m.utc_time);
  EXPECT_EQ(iso(*m.utc_time), "2019-01-20T13:47:24.1219Z");
  EXPECT_EQ(m.utc_time->flags, 0x37);
  EXPECT_EQ(m.sample_time_coarse, 5170u);
  EXPECT_EQ(m.status_byte, 0x05);
  ASSERT_TRUE(m.acceleration_hr_mps2);
  EXPECT_EQ(m.acceleration_hr_mps2->v, (std::array<double, 3>{0.5, -9.75, 1.25}));
  ASSERT_TRUE(m.rate_of_turn_hr_radps);
  EXPECT_EQ(m.rate_of_turn_hr_radps->v[2], -0.5);
  EXPECT_FALSE(m.acceleration_mps2);
  EXPECT_EQ(m.accel_quantity(), xb::AccelQuantity::kAccelerationHr);
  EXPECT_FALSE(m.gnss_only);
  // Wrong sizes are counted, not decoded.
  std::vector<std::uint8_t> bad;
  put_item(bad, xb::data_id::kUtcTime, {1, 2, 3});
  put_item(bad, xb::data_id::kStatusByte, {1, 2});
  xb::MtData2 b;
  EXPECT_EQ(xb::decode_mtdata2(bad, b).bad_size, 2u);
  EXPECT_FALSE(b.utc_time);
  EXPECT_FALSE(b.status_byte);
}

TEST(Xbus, NonFiniteValuesAreDroppedAndCounted) {
  std::vector<std::uint8_t> d;
  put_item(d, xb::data_id::kAcceleration,
           f32x3(1.0f, std::numeric_limits<float>::quiet_NaN(), 2.0f));
  put_item(d, xb::data_id::kRateOfTurn, f32x3(std::numeric_limits<float>::infinity(), 0, 0));
  xb::MtData2 m;
  const auto st = xb::decode_mtdata2(d, m);
  EXPECT_EQ(st.non_finite, 2u);
  EXPECT_EQ(st.decoded, 0u);
  EXPECT_FALSE(st.ok());
  EXPECT_FALSE(m.acceleration_mps2);
  EXPECT_FALSE(m.rate_of_turn_radps);
}

// FreeAcceleration (earth frame, gravity removed) is never what is recorded as acceleration;
// a device sending it without Acceleration is refused after 1 s of its clock, saying what to
// configure.
TEST(XbusAccelerationPicker, FreeAccelerationOnlyIsRefusedNeverRecorded) {
  xb::AccelerationPicker picker;
  using A = xb::AccelerationPicker::Action;
  int skipped = 0;
  xb::AccelerationPicker::Pick p;
  for (std::uint32_t k = 0; k < 200; ++k) {
    std::vector<std::uint8_t> d;
    put_item(d, xb::data_id::kSampleTimeFine, be32(4294967000u + 100 * k));  // wraps at 2^32
    put_item(d, xb::data_id::kFreeAcceleration, f32x3(0.1f, 0.2f, 0.3f));
    xb::MtData2 m;
    ASSERT_TRUE(xb::decode_mtdata2(d, m).ok());
    EXPECT_EQ(m.accel_quantity(), xb::AccelQuantity::kFreeAcceleration);
    EXPECT_FALSE(m.acceleration_mps2);  // never filled from 0x4030
    p = picker.pick(m);
    ASSERT_NE(p.action, A::kRecord);
    if (p.action == A::kRefuse) break;
    ++skipped;
  }
  EXPECT_EQ(p.action, A::kRefuse);
  EXPECT_EQ(skipped, 100);  // messages 0..99 span 0.99 s; the 101st makes 1 s
  EXPECT_NE(std::string(p.message).find("FreeAcceleration (0x4030"), std::string::npos);
  EXPECT_NE(std::string(p.message).find("configure Acceleration"), std::string::npos);
  EXPECT_EQ(picker.recorded(), 0u);
  EXPECT_EQ(picker.skipped_free(), 101u);
  picker.reset();
  EXPECT_EQ(picker.skipped_free(), 0u);
}

// With the recording's rate known, a device without Acceleration is refused within
// kRefuseAfterPeriods frames (at 100 Hz: 500 ticks, the 6th message of 100 Hz free output),
// while Acceleration at the recording's rate beside 1 kHz AccelerationHR (at 100 Hz and at 10 Hz)
// is never refused.
TEST(XbusAccelerationPicker, KnowingTheRateRefusesWithinAFewFrames) {
  using A = xb::AccelerationPicker::Action;
  xb::AccelerationPicker picker;
  picker.set_rate_hz(100);
  int skipped = 0;
  xb::AccelerationPicker::Pick p;
  for (std::uint32_t k = 0; k < 200 && p.action != A::kRefuse; ++k) {
    std::vector<std::uint8_t> d;
    put_item(d, xb::data_id::kSampleTimeFine, be32(1000 + 100 * k));
    put_item(d, xb::data_id::kFreeAcceleration, f32x3(0.1f, 0.2f, 0.3f));
    xb::MtData2 m;
    ASSERT_TRUE(xb::decode_mtdata2(d, m).ok());
    p = picker.pick(m);
    if (p.action != A::kRefuse) ++skipped;
  }
  EXPECT_EQ(p.action, A::kRefuse);
  EXPECT_EQ(skipped, 5);
  picker.reset();  // a new connection: the window stays the recording's
  EXPECT_EQ(picker.pick(xb::MtData2{}).action, A::kSkip);
  for (const double rate : {100.0, 10.0}) {
    xb::AccelerationPicker hr;
    hr.set_rate_hz(rate);
    const auto every = static_cast<std::uint32_t>(1000 / rate);  // HR-only messages between
    for (std::uint32_t k = 0; k < 5000; ++k) {
      std::vector<std::uint8_t> d;
      put_item(d, xb::data_id::kSampleTimeFine, be32(10 * k + 5));
      put_item(d, xb::data_id::kAccelerationHr, f32x3(1, 2, 3));
      if (k % every == every - 1) put_item(d, xb::data_id::kAcceleration, f32x3(4, 5, 6));
      xb::MtData2 m;
      ASSERT_TRUE(xb::decode_mtdata2(d, m).ok());
      ASSERT_NE(hr.pick(m).action, A::kRefuse) << rate << " Hz, message " << k;
    }
    EXPECT_EQ(hr.recorded(), 5000u / every);
  }
}

TEST(XbusAccelerationPicker, HighRateBesideAccelerationRecordsOnlyAcceleration) {
  // 1 kHz AccelerationHR with Acceleration in every 10th message (as an MTi interleaves them):
  // only the Acceleration samples are recorded, the HR-only ones skipped and counted, no refusal.
  xb::AccelerationPicker picker;
  using A = xb::AccelerationPicker::Action;
  for (std::uint32_t k = 0; k < 5000; ++k) {
    std::vector<std::uint8_t> d;
    put_item(d, xb::data_id::kSampleTimeFine, be32(10 * k + 5));
    put_item(d, xb::data_id::kAccelerationHr, f32x3(1, 2, 3));
    if (k % 10 == 9) put_item(d, xb::data_id::kAcceleration, f32x3(4, 5, 6));
    xb::MtData2 m;
    ASSERT_TRUE(xb::decode_mtdata2(d, m).ok());
    const auto p = picker.pick(m);
    ASSERT_NE(p.action, A::kRefuse) << k;
    if (k % 10 == 9) {
      ASSERT_EQ(p.action, A::kRecord);
      EXPECT_EQ(p.quantity, xb::AccelQuantity::kAcceleration);
      EXPECT_EQ(p.accel_mps2, (std::array<double, 3>{4, 5, 6}));
      EXPECT_EQ(p.device_time_us, std::uint64_t{10 * k + 5} * 100);
    } else {
      EXPECT_EQ(p.action, A::kSkip);
      EXPECT_EQ(p.quantity, xb::AccelQuantity::kAccelerationHr);
    }
  }
  EXPECT_EQ(picker.recorded(), 500u);
  EXPECT_EQ(picker.skipped_hr(), 4500u);
  // Only HR, and no device time: refused after 100 messages, naming AccelerationHR.
  picker.reset();
  xb::AccelerationPicker::Pick p;
  int n = 0;
  do {
    std::vector<std::uint8_t> d;
    put_item(d, xb::data_id::kAccelerationHr, f32x3(1, 2, 3));
    xb::MtData2 m;
    xb::decode_mtdata2(d, m);
    p = picker.pick(m);
    ++n;
  } while (p.action == A::kSkip && n < 1000);
  EXPECT_EQ(p.action, A::kRefuse);
  EXPECT_EQ(n, 100);
  EXPECT_NE(std::string(p.message).find("AccelerationHR (0x4040)"), std::string::npos);
  EXPECT_FALSE(p.has_time);
}

// A short stream of FreeAcceleration only (a real capture: 100 messages over 0.91 s) ends before
// the refusal's one second: refused at its end all the same, never taken for nothing to record.
TEST(XbusAccelerationPicker, AShortFreeAccelerationStreamIsRefusedAtItsEnd) {
  xb::AccelerationPicker picker;
  EXPECT_EQ(picker.refusal_at_end(), nullptr);  // nothing came: nothing to refuse
  for (std::uint32_t k = 0; k < 100; ++k) {
    std::vector<std::uint8_t> d;
    put_item(d, xb::data_id::kSampleTimeFine, be32(1000 + 91 * k));  // 0.9 s in all
    put_item(d, xb::data_id::kFreeAcceleration, f32x3(0.1f, 0.2f, 0.3f));
    xb::MtData2 m;
    ASSERT_TRUE(xb::decode_mtdata2(d, m).ok());
    ASSERT_EQ(picker.pick(m).action, xb::AccelerationPicker::Action::kSkip);
  }
  ASSERT_NE(picker.refusal_at_end(), nullptr);
  EXPECT_NE(std::string(picker.refusal_at_end()).find("FreeAcceleration (0x4030"),
            std::string::npos);
  // One Acceleration among them and the device is fine.
  std::vector<std::uint8_t> d;
  put_item(d, xb::data_id::kAcceleration, f32x3(0.0f, 0.0f, 9.8f));
  xb::MtData2 m;
  ASSERT_TRUE(xb::decode_mtdata2(d, m).ok());
  EXPECT_EQ(picker.pick(m).action, xb::AccelerationPicker::Action::kRecord);
  EXPECT_EQ(picker.refusal_at_end(), nullptr);
}

// What the decoder drops inside a good message is counted by the sample source: a NaN in
// Acceleration, an item of the wrong size (12 -> 8 bytes), and an item running past its message,
// whose message is then not recorded at all (its Acceleration, read before, included).
TEST(XbusSampleSource, DroppedItemsAreCountedAndACutOffMessageIsNotRecorded) {
  auto message = [](const std::vector<std::uint8_t>& data) {
    std::vector<std::uint8_t> out(data.size() + 8);
    out.resize(xb::encode_message(static_cast<std::uint8_t>(xb::Mid::kMtData2), data, out));
    return out;
  };
  std::vector<std::uint8_t> stream;
  auto add = [&](const std::vector<std::uint8_t>& data) {
    const auto m = message(data);
    stream.insert(stream.end(), m.begin(), m.end());
  };
  std::vector<std::uint8_t> good;
  put_item(good, xb::data_id::kAcceleration, f32x3(0.0f, 0.0f, 9.8f));
  add(good);
  std::vector<std::uint8_t> nan;
  put_item(nan, xb::data_id::kAcceleration, f32x3(0.0f, std::nanf(""), 9.8f));
  add(nan);
  std::vector<std::uint8_t> short_item;
  auto eight = f32x3(0.0f, 0.0f, 9.8f);
  eight.resize(8);
  put_item(short_item, xb::data_id::kAcceleration, eight);
  add(short_item);
  std::vector<std::uint8_t> cut = good;
  put_item(cut, xb::data_id::kRateOfTurn, f32x3(1, 2, 3));
  cut.resize(cut.size() - 4);  // the item says 12 bytes, 8 follow
  add(cut);
  std::vector<std::uint8_t> ecef;
  put_item(ecef, xb::data_id::kPositionEcef, f32x3(4.0e6f, 1.0e5f, 4.9e6f));
  xb::MtData2 decoded;
  const auto st = xb::decode_mtdata2(ecef, decoded);
  EXPECT_EQ(st.unknown, 0u);
  ASSERT_TRUE(decoded.position_ecef_m);
  EXPECT_FLOAT_EQ(static_cast<float>(decoded.position_ecef_m->v[0]), 4.0e6f);

  takens::drivers::SampleSource src(takens::drivers::Protocol::kXbus);
  std::vector<takens::drivers::SourceSample> out;
  src.feed(stream, 0, out);
  EXPECT_EQ(out.size(), 1u);  // the good message only
  const auto drops = src.drops();
  EXPECT_EQ(drops.non_finite_items, 1u);
  EXPECT_EQ(drops.bad_size_items, 1u);
  EXPECT_EQ(drops.cut_off_messages, 1u);
}
