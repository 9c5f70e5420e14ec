// SPDX-License-Identifier: Apache-2.0
// The whole driver stack without hardware: a fake sensor writes WitMotion, Xbus and suit bytes
// into a pseudo-terminal (with garbage and a corrupted packet), SerialPort reads the slave end,
// the decoders turn the bytes back into samples (to the protocol's quantisation) and the frame
// assembler lines them up.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "takens/drivers/frame_assembler.hpp"
#include "takens/drivers/io/pty.hpp"
#include "takens/drivers/io/serial.hpp"
#include "takens/drivers/proto/suit.hpp"
#include "takens/drivers/proto/witmotion.hpp"
#include "takens/drivers/proto/xbus.hpp"

namespace td = takens::drivers;
using namespace std::chrono_literals;

namespace {

std::array<double, 3> signal(std::size_t sensor, std::uint64_t k) {
  const double t = static_cast<double>(k) / 100.0;
  return {3.0 * std::sin(2 * M_PI * 1.3 * t + static_cast<double>(sensor)),
          1.5 * std::cos(2 * M_PI * 0.7 * t), 9.80665 + 0.5 * std::sin(2 * M_PI * 2.1 * t)};
}

// Reads everything the fake device sent until `done()` or a time-out.
template <class Done, class Feed>
void pump(td::SerialPort& port, Feed feed, Done done) {
  std::array<std::uint8_t, 512> buf{};
  for (int i = 0; i < 400 && !done(); ++i) {
    auto n = port.read(buf, 10ms);
    ASSERT_TRUE(n) << n.error().message;
    feed(std::span<const std::uint8_t>(buf.data(), *n));
  }
}

}  // namespace

TEST(EndToEnd, WitMotionThroughAPtyIntoFrames) {
  auto pty = td::PseudoTerminal::open();
  ASSERT_TRUE(pty) << pty.error().message;
  auto port = td::SerialPort::open(pty->slave_path(), {115200, true});
  ASSERT_TRUE(port) << port.error().message;
  constexpr std::uint64_t kSamples = 300;
  std::vector<std::uint8_t> bytes = {0x00, 0x55, 0x99};  // line noise before the first packet
  for (std::uint64_t k = 0; k < kSamples; ++k) {
    auto p = td::witmotion::encode_acceleration(signal(0, k), 24.0);
    if (k == 100) p[5] ^= 0x01;  // one corrupted packet
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  std::thread writer([&] {
    for (std::size_t i = 0; i < bytes.size(); i += 110) {  // 10 packets per 10 ms write
      const std::size_t n = std::min<std::size_t>(110, bytes.size() - i);
      auto w = pty->write(std::span(bytes).subspan(i, n), 1000ms);
      std::this_thread::sleep_for(2ms);
      if (!w) return;
    }
  });
  td::witmotion::Decoder dec;
  td::AssemblerSettings s;
  s.sensors = 1;
  s.rate_hz = 100;
  td::FrameAssembler fa(s);
  std::vector<td::Frame> frames;
  std::uint64_t k = 0;
  pump(
      *port,
      [&](std::span<const std::uint8_t> in) {
        while (auto p = dec.next(in)) {
          const auto a = td::witmotion::as_acceleration(*p);
          ASSERT_TRUE(a);
          // No device clock in WitMotion's 0x51: sample times are counted at the nominal rate.
          td::TimedSample ts{1000000 + k * 10000, true, k * 10000, a->accel_mps2};
          fa.push(0, ts);
          ++k;
          while (auto f = fa.pop(1000000 + k * 10000)) frames.push_back(*f);
        }
      },
      [&] { return dec.stats().bytes_in >= bytes.size(); });
  writer.join();
  EXPECT_EQ(dec.stats().bytes_in, bytes.size());
  EXPECT_EQ(dec.stats().frames_ok, kSamples - 1);
  EXPECT_EQ(dec.stats().bad_checksum, 1u);
  EXPECT_EQ(dec.stats().bytes_skipped, 3u + 11u);
  const double lsb = 16 * 9.80665 / 32768;
  std::size_t checked = 0;
  for (const auto& f : frames) {
    ASSERT_TRUE(f.present[0]);
    // Frame index = sample index, except that sample 100 never arrived (so frames shift by one
    // after it: the counting here is per packet received, as a host without device time sees it).
    const std::uint64_t src = f.index < 100 ? f.index : f.index + 1;
    const auto want = signal(0, src);
    for (std::size_t ax = 0; ax < 3; ++ax)
      EXPECT_NEAR(f.accel_mps2[0][ax], want[ax], lsb / 2 + 1e-9);
    ++checked;
  }
  EXPECT_GE(checked, kSamples - 20);
}

TEST(EndToEnd, XbusAndSuitStreamsThroughAPty) {
  auto pty = td::PseudoTerminal::open();
  ASSERT_TRUE(pty) << pty.error().message;
  auto port = td::SerialPort::open(pty->slave_path(), {921600, true});
  ASSERT_TRUE(port) << port.error().message;
  // Xbus: 200 MTData2 messages.
  std::vector<std::uint8_t> xb;
  for (std::uint16_t k = 0; k < 200; ++k) {
    std::array<std::uint8_t, 64> m{};
    const auto n = td::xbus::encode_mtdata2_acceleration(k, 1000u + k * 100u, signal(1, k), m);
    xb.insert(xb.end(), m.begin(), m.begin() + static_cast<long>(n));
  }
  ASSERT_TRUE(pty->write(xb, 1000ms));
  td::xbus::Decoder xd;
  std::uint16_t next = 0;
  pump(
      *port,
      [&](std::span<const std::uint8_t> in) {
        while (auto m = xd.next(in)) {
          td::xbus::MtData2 v;
          ASSERT_TRUE(td::xbus::decode_mtdata2(m->data, v).ok());
          ASSERT_EQ(v.packet_counter, next);
          const auto want = signal(1, next);
          for (std::size_t ax = 0; ax < 3; ++ax)
            EXPECT_NEAR(v.acceleration_mps2->v[ax], want[ax], 1e-5);  // float32
          ++next;
        }
      },
      [&] { return next == 200; });
  EXPECT_EQ(next, 200);
  // Suit: 50 batches of 5 sensors x 4 samples.
  std::vector<std::uint8_t> su = {0x00};
  const float scale = static_cast<float>(16 * 9.80665 / 32768);
  for (std::uint16_t b = 0; b < 50; ++b) {
    td::suit::SampleBatch batch;
    batch.sample_period_us = 10000;
    batch.sample_count = 4;
    batch.sensor_count = 5;
    for (std::size_t s = 0; s < 5; ++s) {
      batch.sensors[s].site_id = static_cast<std::uint8_t>(s + 1);
      batch.sensors[s].scale = scale;
      for (std::size_t k = 0; k < 4; ++k) {
        const auto v = signal(s, b * 4u + k);
        for (std::size_t ax = 0; ax < 3; ++ax)
          batch.sensors[s].raw[k][ax] = static_cast<std::int16_t>(std::lround(v[ax] / scale));
      }
    }
    td::suit::Header h;
    h.sequence = b;
    h.timestamp_us = b * 40000ull;
    std::array<std::uint8_t, td::suit::kMaxFrameSize> f{};
    const auto n = td::suit::encode_batch(h, batch, f);
    su.insert(su.end(), f.begin(), f.begin() + static_cast<long>(n));
  }
  ASSERT_TRUE(pty->write(su, 1000ms));
  static td::suit::Decoder sd;
  int batches = 0;
  pump(
      *port,
      [&](std::span<const std::uint8_t> in) {
        while (const auto* m = sd.next(in)) {
          ASSERT_EQ(m->header.sequence, batches);
          for (std::size_t s = 0; s < 5; ++s)
            for (std::size_t k = 0; k < 4; ++k) {
              const auto want = signal(s, static_cast<std::uint64_t>(batches) * 4 + k);
              for (std::size_t ax = 0; ax < 3; ++ax)
                EXPECT_NEAR(m->batch.sensors[s].value(k, ax), want[ax], scale / 2 + 1e-6);
            }
          ++batches;
        }
      },
      [&] { return batches == 50; });
  EXPECT_EQ(batches, 50);
  EXPECT_EQ(sd.stats().sequence_gaps, 0u);
  // The host can talk back (configuration commands reach the fake device).
  const auto cmd = td::xbus::go_to_config();
  ASSERT_TRUE(port->write(cmd, 100ms));
  std::array<std::uint8_t, 16> got{};
  auto n = pty->read(got, 500ms);
  ASSERT_TRUE(n);
  ASSERT_EQ(*n, cmd.size());
  EXPECT_TRUE(std::equal(cmd.begin(), cmd.end(), got.begin()));
}
