// SPDX-License-Identifier: Apache-2.0
// The pure pieces of the live path: device specs, device clock re-basing (with the
// frame assembler behind it), the reconnect policy, link identity, and the protocol
// glue (SampleSource) fed real captured bytes (Xbus MTi-300, the AMD SFH HID descriptor) and the
// fake device's encoders (WitMotion, suit), without pseudo-terminals.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cstring>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "data_path.hpp"
#include "takens/drivers/device_clock.hpp"
#include "takens/drivers/fake_device.hpp"
#include "takens/drivers/frame_assembler.hpp"
#include "takens/drivers/io/link.hpp"
#include "takens/drivers/proto/hid_descriptor.hpp"
#include "takens/drivers/proto/suit_sites.hpp"
#include "takens/drivers/proto/witmotion_time.hpp"
#include "takens/drivers/proto/xbus.hpp"
#include "takens/drivers/reconnect.hpp"
#include "takens/drivers/sample_source.hpp"
#include "takens/drivers/spec.hpp"
#include "test_util.hpp"

namespace td = takens::drivers;

namespace {

// --- specs -------------------------------------------------------------------------------

TEST(Spec, ParsesEveryForm) {
  auto w = td::parse_spec("witmotion:/dev/ttyUSB0@115200=RightHand");
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_EQ(w->protocol, td::Protocol::kWitmotion);
  EXPECT_EQ(w->path, "/dev/ttyUSB0");
  EXPECT_EQ(w->baud, 115200u);
  EXPECT_EQ(w->sites, std::vector<std::string>{"RightHand"});
  EXPECT_FALSE(w->usb);
  auto x = td::parse_spec("xbus:/dev/ttyUSB1");
  ASSERT_TRUE(x);
  EXPECT_EQ(x->baud, 921600u);  // the protocol's default
  EXPECT_TRUE(x->sites.empty());
  auto h = td::parse_spec("hid:usb:1-3:1.0");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->protocol, td::Protocol::kHid);
  EXPECT_EQ(h->path, "usb:1-3:1.0");
  EXPECT_EQ(h->baud, 0u);
  auto s = td::parse_spec("suit:usb:1-2=Root,Head,LeftHand");
  ASSERT_TRUE(s);
  EXPECT_TRUE(s->usb);
  EXPECT_EQ(s->path, "1-2");
  EXPECT_EQ(s->sites.size(), 3u);
  auto p = td::parse_spec("suit:/dev/pts/4@460800");
  ASSERT_TRUE(p);
  EXPECT_FALSE(p->usb);
  EXPECT_EQ(p->path, "/dev/pts/4");
  EXPECT_EQ(p->baud, 460800u);
  EXPECT_EQ(p->text, "suit:/dev/pts/4@460800");
}

TEST(Spec, MalformedSpecsSayWhat) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/dev/ttyUSB0", "expected PROTOCOL:PATH[@BAUD][=SITE]"},
      {"bogus:/dev/ttyUSB0", "unknown protocol 'bogus'"},
      {"hid:/dev/hidraw0@9600", "a HID device has no baud rate"},
      {"witmotion:/dev/ttyUSB0@fast", "bad baud rate 'fast'"},
      {"witmotion:/dev/ttyUSB0@0", "bad baud rate '0'"},
      {"witmotion:/dev/ttyUSB0@-5", "bad baud rate '-5'"},
      {"witmotion:/dev/ttyUSB0@115200x", "bad baud rate '115200x'"},
      {"witmotion:/dev/ttyUSB0@30000000", "bad baud rate '30000000'"},
      {"witmotion:/dev/ttyUSB0=A,B", "one site for a single sensor"},
      {"witmotion:/dev/ttyUSB0=", "empty site after '='"},
      {"suit:/dev/ttyACM0=A,,B", "bad site name ''"},
      {"witmotion:/dev/ttyUSB0=Right Hand", "bad site name 'Right Hand'"},
      {"xbus:", "no path"},
      {"xbus:@921600", "no path"},
  };
  for (const auto& [spec, message] : cases) {
    auto r = td::parse_spec(spec);
    ASSERT_FALSE(r) << spec;
    EXPECT_EQ(r.error().code, td::Errc::kInvalidArgument);
    EXPECT_NE(r.error().message.find(message), std::string::npos)
        << spec << ": " << r.error().message;
    EXPECT_NE(r.error().message.find("device '" + spec + "'"), std::string::npos);
  }
}

TEST(Spec, FormatIsParsedBack) {
  EXPECT_EQ(td::format_spec(td::Protocol::kWitmotion, "/dev/pts/3", 115200, "RightHand"),
            "witmotion:/dev/pts/3@115200=RightHand");
  EXPECT_EQ(td::format_spec(td::Protocol::kHid, "/dev/hidraw1", 9600), "hid:/dev/hidraw1");
  for (auto p : {td::Protocol::kWitmotion, td::Protocol::kXbus, td::Protocol::kSuit}) {
    const auto text = td::format_spec(p, "/tmp/x", td::default_baud(p), "A");
    auto r = td::parse_spec(text);
    ASSERT_TRUE(r) << text;
    EXPECT_EQ(r->protocol, p);
    EXPECT_EQ(r->path, "/tmp/x");
    EXPECT_EQ(r->baud, td::default_baud(p));
  }
}

TEST(SuitSites, NamesAndIdsAgree) {
  EXPECT_EQ(td::suit::site_name(9), "RightHand");
  EXPECT_EQ(td::suit::site_id("RightHand"), 9);
  EXPECT_EQ(td::suit::site_name(200), "Site200");
  EXPECT_EQ(td::suit::site_id("Elsewhere"), 0);
  for (std::uint8_t id = 1; id <= 26; ++id)
    EXPECT_EQ(td::suit::site_id(td::suit::site_name(id)), id);
}

// --- the device clock --------------------------------------------------------------------

td::TimedSample timed(std::uint64_t arrival_us, std::uint64_t device_us, double v = 0) {
  td::TimedSample s;
  s.arrival_us = arrival_us;
  s.has_device_time = true;
  s.device_time_us = device_us;
  s.accel_mps2 = {v, 0, 0};
  return s;
}

TEST(DeviceClock, ANormalClockPassesThrough) {
  td::DeviceClock c(10000, 50000);
  std::vector<td::TimedSample> out;
  for (std::uint64_t k = 0; k < 100; ++k)
    c.push(timed(5000000 + k * 10000 + k % 3 * 400, 777 + k * 10000), out);
  ASSERT_EQ(out.size(), 100u);
  for (std::uint64_t k = 0; k < 100; ++k) EXPECT_EQ(out[k].device_time_us, 777 + k * 10000);
  EXPECT_EQ(c.jumps(), 0u);
  td::TimedSample no_time;
  no_time.arrival_us = 42;
  c.push(no_time, out);
  EXPECT_EQ(out.back().arrival_us, 42u);
  EXPECT_FALSE(out.back().has_device_time);
}

// A clock that goes back (restarted) is held for settle_us, then continues on the old clock's
// envelope: the least-lag held sample's (arrival - device time) equals the old envelope.
TEST(DeviceClock, AJumpBackIsReBasedOntoTheEnvelope) {
  td::DeviceClock c(10000, 50000);
  std::vector<td::TimedSample> out;
  const std::uint64_t t0 = 1000000;
  for (std::uint64_t k = 0; k < 50; ++k)
    c.push(timed(t0 + k * 10000 + 300 + (49 - k) % 4 * 200, 2000000 + k * 10000), out);
  const std::int64_t env = c.envelope_us();
  EXPECT_EQ(env, static_cast<std::int64_t>(t0 + 300) - 2000000);
  ASSERT_EQ(out.size(), 50u);
  // An outage of 1.237 s, then the device clock starts at 0; the first samples come in a burst.
  const std::uint64_t r = t0 + 49 * 10000 + 1237000;
  out.clear();
  std::size_t in = 0;
  for (std::uint64_t k = 0; k < 20; ++k, ++in) {
    const std::uint64_t lag = k < 3 ? 6000 - k * 2000 : 300 + k % 3 * 500;  // burst, then steady
    c.push(timed(r + k * 10000 + lag, k * 10000), out);
    if (k * 10000 + lag < 50000) {
      EXPECT_TRUE(out.empty()) << "released while settling, k=" << k;
    }
  }
  EXPECT_EQ(c.jumps(), 1u);
  ASSERT_EQ(out.size(), in);
  std::int64_t min_d = INT64_MAX;
  for (std::size_t k = 0; k < out.size(); ++k) {
    if (k > 0) {
      EXPECT_EQ(out[k].device_time_us - out[k - 1].device_time_us, 10000u);
    }
    min_d = std::min(min_d, static_cast<std::int64_t>(out[k].arrival_us) -
                                static_cast<std::int64_t>(out[k].device_time_us));
  }
  EXPECT_EQ(min_d, env) << "the re-based clock's envelope moved";
  EXPECT_GT(out.front().device_time_us, 2000000 + 49 * 10000u);
}

TEST(DeviceClock, AJumpAheadIsReBasedAndNormalGapsAreNot) {
  td::DeviceClock c(10000, 50000);
  std::vector<td::TimedSample> out;
  for (std::uint64_t k = 0; k < 10; ++k) c.push(timed(k * 10000 + 500, k * 10000), out);
  // A 0.5 s gap in the stream with the clock advancing by as much: no jump.
  c.push(timed(10 * 10000 + 500000 + 500, 10 * 10000 + 500000), out);
  EXPECT_EQ(c.jumps(), 0u);
  EXPECT_EQ(out.size(), 11u);
  // The clock leaps an hour ahead: re-based next to the host's time.
  const std::uint64_t a = 700000;
  for (std::uint64_t k = 0; k < 10; ++k)
    c.push(timed(a + k * 10000 + 500, 3600000000ull + k * 10000), out);
  EXPECT_EQ(c.jumps(), 1u);
  ASSERT_EQ(out.size(), 21u);
  EXPECT_EQ(out[11].device_time_us, a);  // its arrival minus the envelope (500 us)
  EXPECT_LT(out.back().device_time_us, 1000000u);
}

TEST(DeviceClock, FinishReleasesWhatIsHeld) {
  td::DeviceClock c(10000, 50000);
  std::vector<td::TimedSample> out;
  c.push(timed(1000000, 5000000), out);
  c.push(timed(1010000, 10), out);  // back: held
  c.push(timed(1020000, 10010), out);
  EXPECT_EQ(out.size(), 1u);
  EXPECT_EQ(c.held(), 2u);
  c.finish(out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_GT(out[1].device_time_us, out[0].device_time_us);
  EXPECT_EQ(out[2].device_time_us - out[1].device_time_us, 10000u);
}

// One sensor at 100 Hz through its DeviceClock and the assembler, on for `samples` samples, then
// away for 1.3 s plus `phase_us`, four times (three restarts, the device clock starting at 0 at
// each); each sample's transport lag uniform in 200 us .. `max_lag_us`. The session's settings:
// the re-basing settles for half the latency bound.
struct Restarts {
  td::AssemblerStats stats;
  std::uint64_t sent = 0;
  std::size_t present = 0;       // frames with the sensor's sample
  std::size_t empty_within = 0;  // frames without it inside a stretch of connection
  bool in_order = true;          // the values come out in the order they were sent
};
Restarts restarts_through_the_assembler(std::uint64_t phase_us, int max_lag_us,
                                        std::uint64_t samples, std::uint32_t max_latency_us) {
  td::AssemblerSettings as;
  as.rate_hz = 100;
  as.sensors = 1;
  as.max_latency_us = max_latency_us;
  auto a = std::make_unique<td::FrameAssembler>(as);
  td::DeviceClock clock(10000, max_latency_us / 2);
  std::mt19937 rng(static_cast<unsigned>(phase_us + static_cast<std::uint64_t>(max_lag_us)));
  std::uniform_int_distribution<int> jitter(200, max_lag_us);
  std::vector<td::TimedSample> out;
  std::vector<td::Frame> frames;
  Restarts r;
  std::uint64_t device0 = 0;
  std::uint64_t t = 3000000;  // host time of the next sample's sending
  std::vector<std::pair<std::uint64_t, std::uint64_t>> on;  // host time of each stretch
  double value = 0;
  auto drain = [&](std::uint64_t now) {
    while (auto f = a->pop(now)) frames.push_back(*f);
  };
  for (int stretch = 0; stretch < 4; ++stretch) {
    const std::uint64_t begin = t;
    for (std::uint64_t k = 0; k < samples; ++k, t += 10000) {
      const std::uint64_t arrival = t + static_cast<std::uint64_t>(jitter(rng));
      out.clear();
      clock.push(timed(arrival, device0 + k * 10000, ++value), out);
      for (const auto& s : out) a->push(0, s);
      ++r.sent;
      drain(arrival);
    }
    on.push_back({begin, t});
    for (std::uint64_t w = t; w < t + 1300000 + phase_us; w += 10000) drain(w);
    t += 1300000 + phase_us;
    device0 = 0;
  }
  out.clear();
  clock.finish(out);
  for (const auto& s : out) a->push(0, s);
  drain(t + 10000000);
  r.stats = a->stats();
  double prev = 0;
  for (const auto& f : frames) {
    if (f.present[0]) {
      r.in_order = r.in_order && f.accel_mps2[0][0] > prev;
      prev = f.accel_mps2[0][0];
      ++r.present;
      continue;
    }
    for (const auto& [b, e] : on)
      if (f.time_us >= b + 60000 && f.time_us + 60000 < e) ++r.empty_within;
  }
  return r;
}

// A device restarted three times, at phases of the frame grid that made the old
// re-basing (its step rounded down to whole periods) leave the clock up to a period early; the
// assembler's offset then crept up at the drift allowance and every later sample slipped a frame.
// Now: every sample received is used, one per frame, none late, none unused, and within each
// stretch of connection no frame is empty. (9 s stretches: long enough for a creep of up to a
// period at 1000 ppm to show.)
TEST(DeviceClock, ThreeRestartsThroughTheAssemblerLoseNoSampleAndSlipNoFrame) {
  for (const std::uint64_t phase_us : {1000ull, 4000ull, 6000ull, 9000ull}) {
    const Restarts r = restarts_through_the_assembler(phase_us, 1500, 900, 100000);
    EXPECT_EQ(r.stats.samples_in, r.sent);
    EXPECT_EQ(r.stats.samples_used, r.sent) << "phase " << phase_us;
    EXPECT_EQ(r.stats.samples_late, 0u) << "phase " << phase_us;
    EXPECT_EQ(r.stats.samples_unused, 0u) << "phase " << phase_us;
    EXPECT_TRUE(r.in_order) << "phase " << phase_us;
    EXPECT_EQ(r.present, r.sent);
    EXPECT_EQ(r.empty_within, 0u) << "phase " << phase_us << ": frames slipped";
  }
}

// Restarts that put the device about half a period from the frame times (the phases add up:
// 5000 us puts the second and fourth stretches there), with the lag jittering by up to 1.3 ms and
// 4.8 ms, and the session's --max-latency 0.6. The re-based host times then sit within a few
// hundred microseconds of the midpoint between two frames; nearest-frame assignment alone moved
// them from one frame to the other and back (with 1.5 ms of lag jitter, 9 empty frames and 10
// unused samples of 1200). The assembler's hysteresis keeps each stretch on one frame per sample.
TEST(DeviceClock, RestartsHalfAPeriodFromTheFramesFlipNoSampleToAnotherFrame) {
  for (const int max_lag_us : {1500, 5000})
    for (const std::uint64_t phase_us : {4800ull, 5000ull, 5200ull}) {
      const Restarts r = restarts_through_the_assembler(phase_us, max_lag_us, 300, 600000);
      const std::string what =
          "phase " + std::to_string(phase_us) + " us, lag up to " + std::to_string(max_lag_us);
      EXPECT_EQ(r.stats.samples_in, r.sent) << what;
      EXPECT_EQ(r.stats.samples_used, r.sent) << what;
      EXPECT_EQ(r.stats.samples_late, 0u) << what;
      EXPECT_EQ(r.stats.samples_unused, 0u) << what;
      EXPECT_TRUE(r.in_order) << what;
      EXPECT_EQ(r.empty_within, 0u) << what << ": samples flipped to another frame";
    }
}

// --- the reconnect policy ----------------------------------------------------------------

TEST(ReconnectPolicy, DoublesToTheCapAndResetsOnConnection) {
  td::ReconnectPolicy p(100, 2000);
  EXPECT_EQ(p.on_disconnect(), 100u);
  std::vector<std::uint32_t> waits;
  std::vector<bool> reports;
  for (int i = 0; i < 7; ++i) {
    waits.push_back(p.on_failed_attempt());
    reports.push_back(p.report_failure());
  }
  EXPECT_EQ(waits, (std::vector<std::uint32_t>{100, 200, 400, 800, 1600, 2000, 2000}));
  EXPECT_EQ(reports, (std::vector<bool>{true, false, false, false, false, false, false}));
  p.on_connected();
  EXPECT_EQ(p.on_disconnect(), 100u);
  EXPECT_EQ(p.on_failed_attempt(), 100u);
  EXPECT_TRUE(p.report_failure());
  td::ReconnectPolicy odd(0, 0);  // degenerate settings still wait, and never overflow
  EXPECT_EQ(odd.on_failed_attempt(), 1u);
  td::ReconnectPolicy big(3000000000u, 4000000000u);
  big.on_failed_attempt();
  EXPECT_EQ(big.on_failed_attempt(), 4000000000u);
}

// --- link identity -----------------------------------------------------------------------

// The first identity given is the device's; after a reopening another one, or none
// where there was one, is refused (session.cpp: an MTi's DeviceID, a suit hub's serial).
TEST(IdentityCheck, TheFirstIsKeptAndLaterOnesAreJudgedAgainstIt) {
  using V = td::IdentityCheck::Verdict;
  td::IdentityCheck c;
  EXPECT_EQ(c.check(""), V::kUnknown);  // an MTi that answered nothing: nothing to check yet
  EXPECT_EQ(c.first(), "");
  EXPECT_EQ(c.check("0370AA01"), V::kFirst);
  EXPECT_EQ(c.first(), "0370AA01");
  EXPECT_EQ(c.check("0370AA01"), V::kSame);
  EXPECT_EQ(c.check("0370BB02"), V::kOther);
  EXPECT_EQ(c.check(""), V::kUnproven);
  EXPECT_EQ(c.first(), "0370AA01");  // never replaced
  EXPECT_EQ(c.check("0370AA01"), V::kSame);
}

TEST(LinkIdentity, SameDeviceWhereTheFieldsAgree) {
  const td::LinkIdentity a{"1-2", "A1B2"}, b{"1-2", "ZZZZ"}, c{"1-3", "A1B2"}, none{};
  EXPECT_TRUE(td::same_device(a, a));
  EXPECT_FALSE(td::same_device(a, b));  // another adapter in the same port
  EXPECT_FALSE(td::same_device(a, c));  // the same adapter moved to another port
  EXPECT_FALSE(td::same_device(a, none));
  EXPECT_TRUE(td::same_device(none, none));
  EXPECT_EQ(a.text(), "USB 1-2 serial A1B2");
  EXPECT_EQ(none.text(), "unknown");
}

TEST(LinkIdentity, ATtyUsbAdapterIsFoundInSysfs) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(testing::TempDir()) / ("sysfs_" + std::to_string(getpid()));
  fs::remove_all(root);
  const fs::path usb = root / "sys/devices/pci0000:00/usb1/1-2";
  fs::create_directories(usb / "1-2:1.0/ttyUSB0");
  std::ofstream(usb / "busnum") << "1\n";
  std::ofstream(usb / "devpath") << "2\n";
  std::ofstream(usb / "serial") << "A50285BI\n";
  fs::create_directories(root / "sys/class/tty/ttyUSB0");
  fs::create_directory_symlink(usb / "1-2:1.0", root / "sys/class/tty/ttyUSB0/device");
  fs::create_directories(root / "dev");
  std::ofstream(root / "dev/ttyUSB0") << "";
  fs::create_symlink(root / "dev/ttyUSB0", root / "dev/imu");  // a udev-style alias
  const auto id = td::tty_usb_identity((root / "dev/imu").string(), (root / "sys").string());
  EXPECT_EQ(id.usb_port_path, "1-2");
  EXPECT_EQ(id.usb_serial, "A50285BI");
  // A pty (no sysfs device): nothing known.
  std::ofstream(root / "dev/pts7") << "";
  EXPECT_FALSE(td::tty_usb_identity((root / "dev/pts7").string(), (root / "sys").string()).known());
  fs::remove_all(root);
}

// A hidraw node of a USB HID sensor (below the interface, its HID device, then hidraw/hidraw3)
// and a USB device named by its port path (a suit hub, hidapi's usb: paths) have theirs too.
TEST(LinkIdentity, AHidrawNodeAndAUsbPortAreFoundInSysfs) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(testing::TempDir()) / ("sysfs_hid_" + std::to_string(getpid()));
  fs::remove_all(root);
  const fs::path usb = root / "sys/devices/pci0000:00/usb3/3-1.4";
  const fs::path hid = usb / "3-1.4:1.0/0003:1022:0001.0007";
  fs::create_directories(hid / "hidraw/hidraw3");
  std::ofstream(usb / "busnum") << "3\n";
  std::ofstream(usb / "devpath") << "1.4\n";
  std::ofstream(usb / "serial") << "SH-0042\n";
  fs::create_directories(root / "sys/class/hidraw/hidraw3");
  fs::create_directory_symlink(hid, root / "sys/class/hidraw/hidraw3/device");
  fs::create_directories(root / "sys/bus/usb/devices");
  fs::create_directory_symlink(usb, root / "sys/bus/usb/devices/3-1.4");
  fs::create_directories(root / "dev");
  std::ofstream(root / "dev/hidraw3") << "";
  const auto id =
      td::device_usb_identity((root / "dev/hidraw3").string(), "hidraw", (root / "sys").string());
  EXPECT_EQ(id.usb_port_path, "3-1.4");
  EXPECT_EQ(id.usb_serial, "SH-0042");
  EXPECT_EQ(id.text(), "USB 3-1.4 serial SH-0042");
  const auto port = td::usb_port_identity("3-1.4", (root / "sys").string());
  EXPECT_EQ(port.usb_port_path, "3-1.4");
  EXPECT_EQ(port.usb_serial, "SH-0042");
  // Another hidraw node that sysfs does not put on USB (an I2C sensor hub): nothing known.
  std::ofstream(root / "dev/hidraw4") << "";
  EXPECT_FALSE(
      td::device_usb_identity((root / "dev/hidraw4").string(), "hidraw", (root / "sys").string())
          .known());
  fs::remove_all(root);
}

// --- the protocol glue -------------------------------------------------------------------

// Feeds `bytes` in chunks of 1..max_chunk with arrival time = byte offset (us).
std::vector<td::SourceSample> feed_chunked(td::SampleSource& src,
                                           const std::vector<std::uint8_t>& bytes, unsigned seed,
                                           int max_chunk = 97) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> len(1, max_chunk);
  std::vector<td::SourceSample> out;
  for (std::size_t i = 0; i < bytes.size();) {
    const std::size_t n = std::min(bytes.size() - i, static_cast<std::size_t>(len(rng)));
    src.feed(std::span<const std::uint8_t>(bytes.data() + i, n), i, out);
    i += n;
  }
  return out;
}

// The 16 real MTi-300 messages: every MTData2 with Acceleration (or FreeAcceleration) is one
// sample with SampleTimeFine x 100 us as device time, equal to what the Xbus decoder gives.
TEST(SampleSource, XbusRealMti300Capture) {
  const auto msgs =
      takens::test::read_hex_lines(takens::test::drivers_data() / "mti300-xbus-packets.hex");
  ASSERT_EQ(msgs.size(), 16u);
  std::vector<std::uint8_t> all;
  std::vector<takens::drivers::xbus::MtData2> expected;
  for (const auto& m : msgs) {
    all.insert(all.end(), m.begin(), m.end());
    if (m[2] != 0x36) continue;
    std::span<const std::uint8_t> in(m);
    takens::drivers::xbus::Decoder d;
    auto msg = d.next(in);
    ASSERT_TRUE(msg);
    takens::drivers::xbus::MtData2 v;
    takens::drivers::xbus::decode_mtdata2(msg->data, v);
    if (v.acceleration_mps2 || v.free_acceleration_mps2) expected.push_back(v);
  }
  ASSERT_EQ(expected.size(), 2u);  // the capture's MTData2 with an acceleration
  for (unsigned seed = 1; seed <= 20; ++seed) {
    td::SampleSource src(td::Protocol::kXbus);
    const auto got = feed_chunked(src, all, seed);
    ASSERT_EQ(got.size(), expected.size()) << "seed " << seed;
    for (std::size_t i = 0; i < got.size(); ++i) {
      const auto& e = expected[i];
      const auto& acc = e.acceleration_mps2 ? e.acceleration_mps2 : e.free_acceleration_mps2;
      EXPECT_EQ(got[i].sensor, 0u);
      for (std::size_t ax = 0; ax < 3; ++ax) EXPECT_EQ(got[i].sample.accel_mps2[ax], acc->v[ax]);
      EXPECT_EQ(got[i].sample.has_device_time, e.sample_time_fine.has_value());
      if (e.sample_time_fine) {
        EXPECT_EQ(got[i].sample.device_time_us, std::uint64_t{*e.sample_time_fine} * 100);
      }
    }
    EXPECT_EQ(src.checksum_errors(), 0u);
    EXPECT_EQ(src.bytes_skipped(), 0u);
  }
}

// Two real MTi-G-710 streams (einride/xsens-go testdata, MIT; ../shared/data/xsens/xsens-go):
// 100 MTData2 messages each, float32 and fixed 12.20, with GNSS messages between. One sample per
// message that carries an acceleration, equal to the decoder's; the GNSS-only messages (their
// SampleTimeFine jumps back) give none, so the device times given out only go forward.
TEST(SampleSource, XbusRealMtiG710Streams) {
  TAKENS_REQUIRE_SHARED("xsens/xsens-go");
  for (const char* set : {"1", "2"}) {
    std::ifstream f(takens::test::shared_data() / "xsens/xsens-go" / set / "output.bin",
                    std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)),
                                          std::istreambuf_iterator<char>());
    ASSERT_FALSE(bytes.empty()) << set;
    std::vector<std::array<double, 3>> expected;
    {
      takens::drivers::xbus::Decoder d;
      std::span<const std::uint8_t> in(bytes);
      while (auto m = d.next(in)) {
        if (!m->is(takens::drivers::xbus::Mid::kMtData2)) continue;
        takens::drivers::xbus::MtData2 v;
        takens::drivers::xbus::decode_mtdata2(m->data, v);
        // Only sensor-frame Acceleration is recorded, never FreeAcceleration.
        if (v.acceleration_mps2 && !v.gnss_only) expected.push_back(v.acceleration_mps2->v);
      }
    }
    ASSERT_GE(expected.size(), 50u) << set;
    td::SampleSource src(td::Protocol::kXbus);
    const auto got = feed_chunked(src, bytes, 11, 301);
    ASSERT_EQ(got.size(), expected.size()) << set;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].sample.accel_mps2, expected[i]) << set << " sample " << i;
      ASSERT_TRUE(got[i].sample.has_device_time);
      if (i > 0) {
        EXPECT_GT(got[i].sample.device_time_us, got[i - 1].sample.device_time_us)
            << set << " " << i;
      }
    }
    EXPECT_EQ(src.checksum_errors(), 0u) << set;
    std::printf("[ figures  ] xsens-go %s: %zu bytes, %zu samples\n", set, bytes.size(),
                got.size());
  }
}

// The WitMotion test vector of the vendor's protocol document (../shared/data/README.md): an
// acceleration packet of (0, 0, +1 g) with no time packet before it: a sample without device time.
TEST(SampleSource, WitmotionVendorTestVector) {
  const std::vector<std::uint8_t> v = {0x55, 0x51, 0x00, 0x00, 0x00, 0x00,
                                       0x00, 0x08, 0xC4, 0x09, 0x7B};
  td::SampleSource src(td::Protocol::kWitmotion);
  std::vector<td::SourceSample> out;
  src.feed(v, 99, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].sample.has_device_time);
  EXPECT_EQ(out[0].sample.arrival_us, 99u);
  EXPECT_EQ(out[0].sample.accel_mps2, (std::array<double, 3>{0, 0, 9.80665}));
}

// The real AMD SFH accelerometer descriptor (Linux): one input report, one sample, no device time.
TEST(SampleSource, HidRealAmdSfhDescriptor) {
  namespace hid = takens::drivers::hid;
  hid::ReportLayout l;
  ASSERT_EQ(hid::parse_report_descriptor(takens::test::amd_accel_descriptor(), l).status,
            hid::ParseStatus::kOk);
  hid::AccelerometerLayout acc;
  ASSERT_EQ(hid::find_accelerometer(l, acc), hid::FindStatus::kOk);
  td::SampleSource src(td::Protocol::kHid);
  src.set_hid_layout(acc);
  std::vector<std::uint8_t> report = {0x01, 0x02, 0x04};
  for (std::int32_t v : {-981, 25, 100})
    for (int b = 0; b < 4; ++b) report.push_back(static_cast<std::uint8_t>(v >> (8 * b)));
  report.push_back(0);
  std::vector<td::SourceSample> out;
  src.feed(report, 1234, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].sample.has_device_time);
  EXPECT_EQ(out[0].sample.arrival_us, 1234u);
  EXPECT_NEAR(out[0].sample.accel_mps2[0], -9.81 * 9.80665, 1e-9);
  EXPECT_NEAR(out[0].sample.accel_mps2[2], 9.80665, 1e-12);
  report[0] = 2;  // another report id: nothing
  src.feed(report, 1300, out);
  EXPECT_EQ(out.size(), 1u);
}

TEST(WitmotionTime, DecodeOfEncodeIsTheClockPlusADay) {
  for (std::uint64_t us : {0ull, 999000ull, 61234000ull, 86399999000ull, 27ull * 86400000000ull}) {
    const auto p = td::witmotion::encode_time(us);
    std::span<const std::uint8_t> in(p);
    td::witmotion::Decoder d;
    auto pk = d.next(in);
    ASSERT_TRUE(pk) << us;
    auto t = td::witmotion::as_time(*pk);
    ASSERT_TRUE(t);
    EXPECT_EQ(td::witmotion::time_us(*t), us + 86400000000ull) << us;  // day counts from 1
  }
  // The rows' millisecond resolution: sub-millisecond parts are cut.
  const auto p = td::witmotion::encode_time(1500);
  std::span<const std::uint8_t> in(p);
  td::witmotion::Decoder d;
  EXPECT_EQ(td::witmotion::time_us(*td::witmotion::as_time(*d.next(in))), 86400000000ull + 1000);
}

// The fake device's bytes through the glue: WitMotion (time packet then acceleration: a sample
// with device time; an acceleration alone: none), suit (batches, site ids, identity, missing).
TEST(SampleSource, WitmotionFromTheFakeEncoder) {
  td::FakeDeviceSettings fs;
  fs.protocol = td::Protocol::kWitmotion;
  fs.sites = {"RightHand"};
  td::FakeEncoder enc(fs);
  std::vector<std::array<double, 3>> a(1);
  bool present[1] = {true};
  for (int k = 0; k < 50; ++k) {
    a[0] = {0.1 * k, -0.2 * k, 9.8};
    enc.row(static_cast<std::uint64_t>(k) * 10000, a, present);
  }
  present[0] = false;
  enc.row(500000, a, present);  // not sent
  auto bytes = enc.bytes(0);
  // A lone acceleration packet (no time before it): a sample without device time.
  const auto lone = td::witmotion::encode_acceleration({1, 2, 3}, 25);
  bytes.insert(bytes.end(), lone.begin(), lone.end());
  td::SampleSource src(td::Protocol::kWitmotion);
  const auto got = feed_chunked(src, bytes, 7, 13);
  ASSERT_EQ(got.size(), 51u);
  const double step = 16 * td::witmotion::kStandardGravity_mps2 / 32768;
  for (int k = 0; k < 50; ++k) {
    EXPECT_TRUE(got[k].sample.has_device_time);
    EXPECT_EQ(got[k].sample.device_time_us, 86400000000ull + static_cast<std::uint64_t>(k) * 10000);
    EXPECT_NEAR(got[k].sample.accel_mps2[0], 0.1 * k, step / 2 + 1e-12);
    EXPECT_NEAR(got[k].sample.accel_mps2[1], -0.2 * k, step / 2 + 1e-12);
  }
  EXPECT_FALSE(got[50].sample.has_device_time);
  EXPECT_NEAR(got[50].sample.accel_mps2[2], 3, step);
}

TEST(SampleSource, SuitFromTheFakeEncoder) {
  td::FakeDeviceSettings fs;
  fs.protocol = td::Protocol::kSuit;
  fs.sites = {"RightHand", "Root", "Elsewhere"};
  fs.batch = 4;
  fs.sample_period_us = 10000;
  ASSERT_TRUE(td::FakeEncoder::check(fs));
  td::FakeEncoder enc(fs);
  EXPECT_EQ(enc.suit_site_ids(), (std::vector<std::uint8_t>{9, 1, 32}));
  std::vector<std::array<double, 3>> a(3);
  bool present[3] = {true, true, true};
  for (int k = 0; k < 800; ++k) {  // 8 s: the identity again at 5 s
    for (int s = 0; s < 3; ++s) a[s] = {0.01 * k + s, 1, -1};
    present[1] = k % 10 != 3;  // Root missing in some batches (flagged for the whole batch)
    enc.row(static_cast<std::uint64_t>(k) * 10000, a, present);
  }
  td::SampleSource src(td::Protocol::kSuit);
  const auto got = feed_chunked(src, enc.bytes(0), 3, 200);
  EXPECT_EQ(src.hub_site_ids(), (std::vector<std::uint8_t>{9, 1, 32}));
  EXPECT_EQ(src.sensors(), 3u);
  EXPECT_EQ(src.take_identity(), std::optional<std::string>("FAKE0001"));
  EXPECT_EQ(src.take_identity(), std::nullopt);
  std::vector<std::size_t> per(3);
  for (const auto& g : got) {
    ASSERT_LT(g.sensor, 3u);
    ++per[g.sensor];
    EXPECT_TRUE(g.sample.has_device_time);
    const auto k = static_cast<int>(g.sample.device_time_us / 10000);
    EXPECT_EQ(g.sample.device_time_us % 10000, 0u);
    EXPECT_NEAR(g.sample.accel_mps2[0], 0.01 * k + static_cast<double>(g.sensor), 0.0025);
  }
  EXPECT_EQ(per[0], 800u);
  EXPECT_EQ(per[1], 800u - 80u * 4u);  // the batches holding a missing sample are flagged whole
  EXPECT_EQ(per[2], 800u);
  EXPECT_EQ(src.checksum_errors(), 0u);
  EXPECT_EQ(src.sequence_gaps(), 0u);
  // A batch beyond the payload is refused by check().
  fs.sites.assign(17, "X");
  fs.batch = 10;
  EXPECT_FALSE(td::FakeEncoder::check(fs));
}

TEST(SampleSource, RenewDropsAPartialMessageAndKeepsTheCounts) {
  td::FakeDeviceSettings fs;
  fs.protocol = td::Protocol::kXbus;
  fs.sites = {"Root"};
  td::FakeEncoder enc(fs);
  std::vector<std::array<double, 3>> a(1, {1, 2, 3});
  bool present[1] = {true};
  enc.row(0, a, present);
  enc.row(10000, a, present);
  const auto bytes = enc.bytes(0);
  td::SampleSource src(td::Protocol::kXbus);
  std::vector<td::SourceSample> out;
  src.feed(std::span<const std::uint8_t>(bytes.data(), bytes.size() - 5), 0, out);
  EXPECT_EQ(out.size(), 1u);
  src.renew();  // the rest of the second message never comes: the next connection starts clean
  src.feed(std::span<const std::uint8_t>(bytes.data(), bytes.size() / 2), 1, out);
  EXPECT_EQ(out.size(), 2u);
  EXPECT_EQ(src.sequence_gaps(), 0u);
}

// An MTi configured for FreeAcceleration only (gravity removed, earth frame): nothing is recorded
// as sensor-frame acceleration, and after a second of its clock the glue says what to configure.
TEST(SampleSource, XbusFreeAccelerationOnlyIsRefusedNotRecorded) {
  std::vector<std::uint8_t> bytes;
  for (std::uint32_t k = 0; k < 150; ++k) {
    std::vector<std::uint8_t> data;
    auto put = [&](std::uint32_t v, int n) {
      for (int b = n - 1; b >= 0; --b) data.push_back(static_cast<std::uint8_t>(v >> (8 * b)));
    };
    put(0x1060, 2);  // SampleTimeFine, 10 kHz ticks
    put(4, 1);
    put(1000 + 100 * k, 4);
    put(0x4030, 2);  // FreeAcceleration, float32
    put(12, 1);
    for (float f : {0.1f, -0.2f, 0.3f}) {
      std::uint32_t u;
      std::memcpy(&u, &f, 4);
      put(u, 4);
    }
    std::array<std::uint8_t, 64> msg{};
    const std::size_t n = takens::drivers::xbus::encode_message(0x36, data, msg);
    ASSERT_GT(n, 0u);
    bytes.insert(bytes.end(), msg.begin(), msg.begin() + static_cast<long>(n));
  }
  td::SampleSource src(td::Protocol::kXbus);
  const auto got = feed_chunked(src, bytes, 5, 301);
  EXPECT_TRUE(got.empty());
  const auto why = src.take_refusal();
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("Acceleration"), std::string::npos) << *why;
  EXPECT_FALSE(src.take_refusal().has_value());  // said once
}

// Each fake MTi port answers ReqDID with its own DeviceID, in config mode only (the
// session asks for it after GoToConfig), so that a test can put another MTi at the same name.
TEST(FakeEncoder, XbusPortsAnswerReqDidWithTheirDeviceIdInConfigMode) {
  td::FakeDeviceSettings fs;
  fs.protocol = td::Protocol::kXbus;
  fs.sites = {"Root", "Head"};
  fs.xbus_device_id = 0x0370AA00;
  td::FakeEncoder enc(fs);
  auto answers = [&](std::size_t port, std::span<const std::uint8_t> req) {
    enc.bytes(port).clear();
    enc.host_bytes(port, req);
    td::xbus::Decoder dec;
    std::span<const std::uint8_t> in(enc.bytes(port));
    std::vector<std::pair<std::uint8_t, std::string>> got;
    while (auto m = dec.next(in)) {
      const auto id = td::xbus::device_id(*m);
      got.push_back({m->mid, id ? std::string(td::xbus::device_id_text(*id).data()) : ""});
    }
    return got;
  };
  const auto rdid = td::xbus::req_did();
  // Measuring: ReqDID is not answered with a DeviceID (an Error).
  auto a = answers(0, rdid);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].first, 0x42);
  for (std::size_t p = 0; p < 2; ++p) {
    answers(p, td::xbus::go_to_config());
    a = answers(p, rdid);
    ASSERT_EQ(a.size(), 1u);
    EXPECT_EQ(a[0].first, 0x01);
    EXPECT_EQ(a[0].second, p == 0 ? "0370AA00" : "0370AA01");
  }
}

}  // namespace
