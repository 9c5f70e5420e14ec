// SPDX-License-Identifier: Apache-2.0
// The suit hub over USB without hardware: umockdev describes the hub in sysfs and the test
// process answers libusb's usbdevfs ioctls (usbfs_emulation.hpp), so libusb enumerates it,
// UsbBulkDevice claims its interface and reads its bulk IN endpoint, and the bytes (suit-protocol
// frames encoded here by the project's encoder) go through the suit decoder. Skips unless run
// under umockdev-wrapper (CTest: drivers.transport.umockdev).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <umockdev.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "takens/drivers/io/hid_device.hpp"
#include "takens/drivers/io/usb.hpp"
#include "takens/drivers/proto/hid_descriptor.hpp"
#include "takens/drivers/proto/hid_sensor.hpp"
#include "takens/drivers/proto/suit.hpp"
#include "test_util.hpp"
#include "usbfs_emulation.hpp"

namespace td = takens::drivers;
namespace suit = takens::drivers::suit;
using namespace std::chrono_literals;

#define REQUIRE_UMOCKDEV()                                                              \
  do {                                                                                  \
    if (!umockdev_in_mock_environment())                                                \
      GTEST_SKIP() << "needs the umockdev preload library: run under umockdev-wrapper " \
                      "(ctest runs drivers.transport.umockdev)";                        \
  } while (0)

namespace {

// Device descriptor: USB 2.0, class per interface, EP0 64 bytes, 1209:7a4b, bcdDevice 1.00,
// strings 1-3, one configuration. Configuration: one vendor-specific interface (class 0xFF) with
// bulk IN 0x81 and bulk OUT 0x01, 64-byte packets.
constexpr const char* kHubDescriptors =
    "12010002000000400912"
    "4B7A0001010203"
    "01"
    "0902200001010080"
    "32"
    "090400000"
    "2FF000000"
    "0705810240"
    "0000"
    "0705010240"
    "0000";

const std::string kHubSys = "/devices/pci0000:00/0000:00:14.0/usb1/1-4";

// The hub alone (hub_description() adds the root hub, which add_again() must not add twice).
std::string hub_only_description();

std::string hub_description() {
  return hub_only_description() +
         "P: /devices/pci0000:00/0000:00:14.0/usb1\nN: bus/usb/001/001\nE: BUSNUM=001\n"
         "E: DEVNAME=/dev/bus/usb/001/001\nE: DEVNUM=001\nE: DEVTYPE=usb_device\nE: DRIVER=usb\n"
         "E: SUBSYSTEM=usb\nA: busnum=1\nA: devnum=1\nA: idProduct=0002\nA: idVendor=1d6b\n"
         "A: speed=480\nA: devpath=0\nA: bConfigurationValue=1\n"
         "H: descriptors=12010002090001406B1D020006050302010109021900010100E0000904000001090000000"
         "705810304000C\n\n";
}

std::string hub_only_description() {
  return "P: " + kHubSys +
         "\nN: bus/usb/001/007\nE: BUSNUM=001\nE: DEVNAME=/dev/bus/usb/001/007\nE: DEVNUM=007\n"
         "E: DEVTYPE=usb_device\nE: DRIVER=usb\nE: SUBSYSTEM=usb\nA: busnum=1\nA: devnum=7\n"
         "A: idProduct=7a4b\nA: idVendor=1209\nA: manufacturer=Takens\nA: product=Suit hub\n"
         "A: serial=HUB0001\nA: speed=12\nA: devpath=4\nA: bConfigurationValue=1\n"
         "H: descriptors=" +
         std::string(kHubDescriptors) + "\n\n";
}

std::vector<std::uint8_t> unhex(const std::string& s) {
  std::vector<std::uint8_t> b;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2)
    b.push_back(static_cast<std::uint8_t>(std::stoul(s.substr(i, 2), nullptr, 16)));
  return b;
}

// A testbed with one mocked USB device whose usbfs node is served by a UsbfsEmulation.
struct MockUsbDevice {
  UMockdevTestbed* tb = umockdev_testbed_new();
  UMockdevIoctlBase* handler = umockdev_ioctl_base_new();
  takens::test::UsbfsEmulation emu;
  bool ok = false;
  MockUsbDevice() = default;
  MockUsbDevice(const MockUsbDevice&) = delete;
  MockUsbDevice& operator=(const MockUsbDevice&) = delete;
  ~MockUsbDevice() {
    g_object_unref(handler);
    g_object_unref(tb);
  }
  // Adds the device's umockdev description and serves its usbfs node; sets ok.
  void plug(const std::string& description, const char* usbfs_node) {
    GError* err = nullptr;
    if (!umockdev_testbed_add_from_string(tb, description.c_str(), &err)) {
      ADD_FAILURE() << "umockdev: " << (err ? err->message : "?");
      return;
    }
    emu.connect(handler);
    if (!umockdev_testbed_attach_ioctl(tb, usbfs_node, handler, &err)) {
      ADD_FAILURE() << "umockdev attach_ioctl: " << (err ? err->message : "?");
      return;
    }
    ok = true;
  }
};

struct MockHub : MockUsbDevice {
  MockHub() {
    emu.device_descriptor = unhex(std::string(kHubDescriptors).substr(0, 36));
    emu.config_descriptor = unhex(std::string(kHubDescriptors).substr(36));
    emu.strings = {"Takens", "Suit hub", "HUB0001"};
    plug(hub_description(), "/dev/bus/usb/001/007");
  }
  // Back after remove(): described and attached again, a fresh device to libusb.
  bool add_again() {
    GError* err = nullptr;
    umockdev_testbed_detach_ioctl(tb, "/dev/bus/usb/001/007", nullptr);
    emu.replug();
    if (!umockdev_testbed_add_from_string(tb, hub_only_description().c_str(), &err)) return false;
    if (!umockdev_testbed_attach_ioctl(tb, "/dev/bus/usb/001/007", handler, &err)) return false;
    umockdev_testbed_uevent(tb, ("/sys" + kHubSys).c_str(), "add");
    return true;
  }
  void remove() {
    umockdev_testbed_uevent(tb, ("/sys" + kHubSys).c_str(), "remove");
    umockdev_testbed_remove_device(tb, ("/sys" + kHubSys).c_str());
  }
};

// `n` sample batches of 5 accelerometers x 4 samples with seeded random raw values, sequence
// numbers from `seq0`, timestamps 40 ms apart.
std::vector<suit::SampleBatch> make_batches(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> raw(-32768, 32767);
  std::vector<suit::SampleBatch> out(static_cast<std::size_t>(n));
  for (auto& b : out) {
    b.sample_period_us = 10000;
    b.sample_count = 4;
    b.sensor_count = 5;
    for (std::size_t s = 0; s < 5; ++s) {
      auto& blk = b.sensors[s];
      blk.site_id = static_cast<std::uint8_t>(s + 1);
      blk.kind = suit::SensorKind::kAccelerometer;
      blk.scale = 16.0f * 9.80665f / 32768.0f;
      for (std::size_t k = 0; k < 4; ++k)
        for (auto& v : blk.raw[k]) v = static_cast<std::int16_t>(raw(rng));
    }
  }
  return out;
}

std::vector<std::uint8_t> encode_stream(const std::vector<suit::SampleBatch>& batches,
                                        std::uint16_t seq0) {
  std::vector<std::uint8_t> stream;
  std::vector<std::uint8_t> frame(suit::kMaxFrameSize);
  suit::Header h;
  h.type = suit::MessageType::kIdentity;
  h.sequence = seq0;
  suit::Identity id;
  id.vendor_id = td::kSuitHubVendorId;
  id.product_id = td::kSuitHubProductId;
  id.sensor_count = 5;
  for (std::size_t s = 0; s < 5; ++s)
    id.sensors[s] = {static_cast<std::uint8_t>(s + 1), suit::SensorKind::kAccelerometer,
                     16.0f * 9.80665f / 32768.0f};
  std::size_t n = suit::encode_identity(h, id, frame);
  EXPECT_GT(n, 0u);
  stream.insert(stream.end(), frame.begin(), frame.begin() + static_cast<long>(n));
  h.type = suit::MessageType::kSampleBatch;
  for (std::size_t i = 0; i < batches.size(); ++i) {
    h.sequence = static_cast<std::uint16_t>(seq0 + 1 + i);
    h.timestamp_us = 1000000 + 40000 * i;
    n = suit::encode_batch(h, batches[i], frame);
    EXPECT_GT(n, 0u);
    stream.insert(stream.end(), frame.begin(), frame.begin() + static_cast<long>(n));
  }
  return stream;
}

}  // namespace

TEST(TransportUsbSuitHub, UmockdevHubEnumeratedAndIdentified) {
  MockHub hub;  // sets $UMOCKDEV_DIR: the preload library then redirects /sys and /dev
  REQUIRE_UMOCKDEV();
  ASSERT_TRUE(hub.ok);
  auto ctx = td::UsbContext::create();
  ASSERT_TRUE(ctx) << ctx.error().message;
  auto imu = ctx->list_imu_adapters();
  ASSERT_TRUE(imu) << imu.error().message;
  ASSERT_EQ(imu->size(), 1u);
  EXPECT_EQ((*imu)[0].kind, td::UsbKind::kTakensSuitHub);
  EXPECT_EQ((*imu)[0].port_path, "1-4");
  EXPECT_EQ((*imu)[0].bus, 1);
  EXPECT_EQ((*imu)[0].address, 7);
}

// Identity + 200 batches (about 25 kB) from the bulk IN endpoint, queued in uneven chunks, read
// through UsbBulkDevice into the suit decoder: every batch back, in order, bit for bit.
TEST(TransportUsbSuitHub, UmockdevBulkStreamDecodesToWhatWasEncoded) {
  MockHub hub;  // sets $UMOCKDEV_DIR: the preload library then redirects /sys and /dev
  REQUIRE_UMOCKDEV();
  ASSERT_TRUE(hub.ok);
  auto ctx = td::UsbContext::create();
  ASSERT_TRUE(ctx) << ctx.error().message;
  auto dev = td::UsbBulkDevice::open(*ctx, td::kSuitHubVendorId, td::kSuitHubProductId, "1-4");
  ASSERT_TRUE(dev) << dev.error().message;
  EXPECT_EQ(dev->endpoint_in(), 0x81);
  EXPECT_EQ(dev->endpoint_out(), 0x01);
  EXPECT_EQ(hub.emu.counts().claimed, 1);

  constexpr int kBatches = 200;
  constexpr std::uint16_t kSeq0 = 65500;  // the sequence number wraps in the middle
  const auto batches = make_batches(kBatches, 12345);
  const auto stream = encode_stream(batches, kSeq0);
  // Uneven chunks (1..700 bytes): frames split across URBs and several frames in one.
  std::mt19937 rng(7);
  for (std::size_t at = 0; at < stream.size();) {
    const std::size_t n = std::min<std::size_t>(stream.size() - at, 1 + rng() % 700);
    hub.emu.queue_in(
        0x81, {stream.begin() + static_cast<long>(at), stream.begin() + static_cast<long>(at + n)});
    at += n;
  }

  suit::Decoder dec;
  std::vector<std::uint8_t> buf(512);
  int identities = 0, got = 0, mismatches = 0;
  std::size_t bytes = 0;
  for (int tries = 0; tries < 2000 && got < kBatches; ++tries) {
    auto n = dev->read(buf, 100ms);
    ASSERT_TRUE(n) << n.error().message;
    bytes += *n;
    std::span<const std::uint8_t> in(buf.data(), *n);
    while (const suit::Message* m = dec.next(in)) {
      if (m->header.type == suit::MessageType::kIdentity) {
        ++identities;
        EXPECT_EQ(m->header.sequence, kSeq0);
        EXPECT_EQ(m->identity.sensor_count, 5);
        continue;
      }
      ASSERT_EQ(m->header.type, suit::MessageType::kSampleBatch);
      ASSERT_LT(got, kBatches);
      const auto& want = batches[static_cast<std::size_t>(got)];
      EXPECT_EQ(m->header.sequence, static_cast<std::uint16_t>(kSeq0 + 1 + got));
      EXPECT_EQ(m->header.timestamp_us, 1000000u + 40000u * static_cast<unsigned>(got));
      EXPECT_EQ(m->batch.sample_count, 4);
      EXPECT_EQ(m->batch.sensor_count, 5);
      EXPECT_EQ(m->batch.sample_period_us, 10000u);
      for (std::size_t s = 0; s < 5; ++s) {
        EXPECT_EQ(m->batch.sensors[s].site_id, want.sensors[s].site_id);
        EXPECT_EQ(m->batch.sensors[s].scale, want.sensors[s].scale);
        for (std::size_t k = 0; k < 4; ++k)
          if (m->batch.sensors[s].raw[k] != want.sensors[s].raw[k]) ++mismatches;
      }
      ++got;
    }
  }
  EXPECT_EQ(identities, 1);
  EXPECT_EQ(got, kBatches);
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(bytes, stream.size());
  EXPECT_EQ(dec.stats().frames_ok, static_cast<std::uint64_t>(kBatches + 1));
  EXPECT_EQ(dec.stats().bytes_skipped, 0u);
  EXPECT_EQ(dec.stats().sequence_gaps, 0u);
  EXPECT_EQ(hub.emu.queued_in(0x81), 0u);
  std::printf("  %zu bytes, %d batches through libusb bulk IN; %d URBs submitted\n", bytes, got,
              hub.emu.counts().submitted);

  // Nothing more queued: a read times out with 0 bytes (libusb discards the URB).
  const auto t0 = std::chrono::steady_clock::now();
  auto idle = dev->read(buf, 50ms);
  ASSERT_TRUE(idle) << idle.error().message;
  EXPECT_EQ(*idle, 0u);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 45ms);
  EXPECT_GE(hub.emu.counts().discarded, 1);

  // The OUT endpoint: a Configuration message written reaches the device whole.
  std::vector<std::uint8_t> frame(suit::kMaxFrameSize);
  suit::Header h;
  h.type = suit::MessageType::kConfiguration;
  h.sequence = 3;
  suit::Configuration cfg{100, 4, 0x3E, 16};
  const std::size_t fn = suit::encode_configuration(h, cfg, frame);
  ASSERT_GT(fn, 0u);
  auto w = dev->write(std::span(frame.data(), fn), 100ms);
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_EQ(*w, fn);
  const auto sent = hub.emu.take_out(0x01);
  ASSERT_EQ(sent.size(), fn);
  suit::Decoder back;
  std::span<const std::uint8_t> sin(sent);
  const suit::Message* m = back.next(sin);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->header.type, suit::MessageType::kConfiguration);
  EXPECT_EQ(m->configuration.rate_hz, 100);
  EXPECT_EQ(m->configuration.sensor_mask, 0x3Eu);

  dev->close();
  EXPECT_EQ(hub.emu.counts().released, 1);
}

// Unplugged mid-stream: the bytes before come through, then read() reports kDisconnected (the
// pending URB completes with -ESHUTDOWN as the kernel does, later submissions fail with ENODEV),
// and keeps reporting it; reopening finds no device.
TEST(TransportUsbSuitHub, UmockdevUnplugMidStreamIsReportedAsDisconnected) {
  MockHub hub;  // sets $UMOCKDEV_DIR: the preload library then redirects /sys and /dev
  REQUIRE_UMOCKDEV();
  ASSERT_TRUE(hub.ok);
  auto ctx = td::UsbContext::create();
  ASSERT_TRUE(ctx) << ctx.error().message;
  auto dev = td::UsbBulkDevice::open(*ctx, td::kSuitHubVendorId, td::kSuitHubProductId, "1-4");
  ASSERT_TRUE(dev) << dev.error().message;
  const auto batches = make_batches(20, 99);
  const auto stream = encode_stream(batches, 0);
  const std::size_t half = stream.size() / 2;
  hub.emu.queue_in(0x81, {stream.begin(), stream.begin() + static_cast<long>(half)});

  suit::Decoder dec;
  std::vector<std::uint8_t> buf(4096);
  std::size_t bytes = 0;
  int batches_got = 0;
  for (int i = 0; i < 100 && bytes < half; ++i) {
    auto n = dev->read(buf, 50ms);
    ASSERT_TRUE(n) << n.error().message;
    bytes += *n;
    std::span<const std::uint8_t> in(buf.data(), *n);
    while (const suit::Message* m = dec.next(in))
      if (m->header.type == suit::MessageType::kSampleBatch) ++batches_got;
  }
  EXPECT_EQ(bytes, half);
  EXPECT_GT(batches_got, 5);

  // A read in progress when the hub goes.
  std::thread unplugger([&] {
    std::this_thread::sleep_for(100ms);
    hub.emu.unplug();
    hub.remove();
  });
  const auto t0 = std::chrono::steady_clock::now();
  auto gone = dev->read(buf, 5000ms);
  unplugger.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 4000ms) << "the unplug was not noticed";
  ASSERT_FALSE(gone) << "read after unplug returned " << *gone << " bytes";
  EXPECT_EQ(gone.error().code, td::Errc::kDisconnected) << gone.error().message;
  auto again = dev->read(buf, 50ms);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, td::Errc::kDisconnected) << again.error().message;
  dev->close();
  // As the live reader reconnects: a new context, which scans the (mocked) sysfs again.
  auto ctx2 = td::UsbContext::create();
  ASSERT_TRUE(ctx2) << ctx2.error().message;
  auto reopen = td::UsbBulkDevice::open(*ctx2, td::kSuitHubVendorId, td::kSuitHubProductId, "1-4");
  ASSERT_FALSE(reopen);
  EXPECT_EQ(reopen.error().code, td::Errc::kNotFound);
}

// --- hidapi's libusb backend -------------------------------------------------------------------

namespace {

// A USB HID sensor hub at 1-5 with the AMD SFH accelerometer report descriptor and no hidraw
// node: interface 0 class HID, HID descriptor (report descriptor 358 bytes), interrupt IN 0x81.
constexpr const char* kSensorHubDescriptors =
    "120100020000004022100100000101020301"
    "090222000101008032"
    "090400000103000000"
    "092111010001226601"
    "07058103400001";

const std::string kSensorHubSys = "/devices/pci0000:00/0000:00:14.0/usb1/1-5";

std::string sensor_hub_description(const std::string& hid_child) {
  return "P: " + kSensorHubSys + "/1-5:1.0" + hid_child +
         "\nE: DEVTYPE=usb_interface\nE: SUBSYSTEM=usb\nA: bInterfaceNumber=00\n"
         "A: bInterfaceClass=03\nA: bAlternateSetting=0\nA: bNumEndpoints=01\n\n"
         "P: " +
         kSensorHubSys +
         "\nN: bus/usb/001/008\nE: BUSNUM=001\nE: DEVNAME=/dev/bus/usb/001/008\nE: DEVNUM=008\n"
         "E: DEVTYPE=usb_device\nE: DRIVER=usb\nE: SUBSYSTEM=usb\nA: busnum=1\nA: devnum=8\n"
         "A: idProduct=0001\nA: idVendor=1022\nA: manufacturer=AMD\nA: product=Sensor Hub\n"
         "A: serial=SH0001\nA: speed=12\nA: devpath=5\nA: bConfigurationValue=1\n"
         "H: descriptors=" +
         std::string(kSensorHubDescriptors) +
         "\n\n"
         "P: /devices/pci0000:00/0000:00:14.0/usb1\nN: bus/usb/001/001\nE: BUSNUM=001\n"
         "E: DEVNAME=/dev/bus/usb/001/001\nE: DEVNUM=001\nE: DEVTYPE=usb_device\nE: DRIVER=usb\n"
         "E: SUBSYSTEM=usb\nA: busnum=1\nA: devnum=1\nA: idProduct=0002\nA: idVendor=1d6b\n"
         "A: speed=480\nA: devpath=0\nA: bConfigurationValue=1\n"
         "H: descriptors=12010002090001406B1D020006050302010109021900010100E0000904000001090000000"
         "705810304000C\n\n";
}

struct MockSensorHub : MockUsbDevice {
  // sysfs_descriptor: a kernel HID driver (hid-sensor-hub) bound, its copy of the descriptor in
  // sysfs and no hidraw node; otherwise no driver, and the descriptor only over the control pipe.
  explicit MockSensorHub(bool sysfs_descriptor) {
    const std::string all = kSensorHubDescriptors;
    emu.device_descriptor = unhex(all.substr(0, 36));
    emu.config_descriptor = unhex(all.substr(36));
    emu.strings = {"AMD", "Sensor Hub", "SH0001"};
    emu.hid_report_descriptor = takens::test::amd_accel_descriptor();
    std::string desc = sensor_hub_description("");
    if (sysfs_descriptor) {
      desc = "P: " + kSensorHubSys + "/1-5:1.0/0003:1022:0001.0002\nE: DRIVER=hid-sensor-hub\n" +
             "E: HID_ID=0003:00001022:00000001\nE: SUBSYSTEM=hid\nH: report_descriptor=" +
             takens::test::hex_string(emu.hid_report_descriptor) + "\n\n" + desc;
    }
    plug(desc, "/dev/bus/usb/001/008");
  }
};

std::vector<std::uint8_t> accel_report(std::int32_t x, std::int32_t y, std::int32_t z) {
  std::vector<std::uint8_t> r = {0x01, 0x02, 0x04};
  for (std::int32_t v : {x, y, z})
    for (int k = 0; k < 4; ++k)
      r.push_back(static_cast<std::uint8_t>(static_cast<std::uint32_t>(v) >> (8 * k)));
  r.push_back(0);
  return r;
}

void stream_reports_through(bool sysfs_descriptor) {
  MockSensorHub hub(sysfs_descriptor);
  if (!umockdev_in_mock_environment())
    GTEST_SKIP() << "needs the umockdev preload library: run under umockdev-wrapper";
  ASSERT_TRUE(hub.ok);
  ASSERT_TRUE(td::hid_backend_available(td::HidBackend::kLibusb))
      << td::hid_backend_available(td::HidBackend::kLibusb).error().message;

  // Enumeration: hidapi-libusb finds the interface; no hidraw node, so it is listed as usb:.
  auto list = td::list_hid_devices(td::HidBackend::kLibusb);
  ASSERT_TRUE(list) << list.error().message;
  const td::HidDeviceInfo* found = nullptr;
  for (auto& d : *list)
    if (d.path == "usb:1-5:1.0") found = &d;
  ASSERT_NE(found, nullptr) << "hidapi-libusb did not list the mocked sensor hub";
  EXPECT_EQ(found->backend, td::HidBackend::kLibusb);
  EXPECT_EQ(found->vendor_id, 0x1022);
  EXPECT_EQ(found->product_id, 0x0001);
  EXPECT_EQ(found->product, "Sensor Hub");
  EXPECT_TRUE(found->accelerometer);
  const int control_before = hub.emu.counts().control;

  // Open by port only: the first HID interface there.
  auto dev = td::HidDevice::open("usb:1-5");
  ASSERT_TRUE(dev) << dev.error().message;
  EXPECT_EQ(dev->backend(), td::HidBackend::kLibusb);
  EXPECT_EQ(dev->report_descriptor(), hub.emu.hid_report_descriptor);
  // Through the control pipe when sysfs has no copy; not at all when it has.
  if (!sysfs_descriptor) {
    EXPECT_GT(hub.emu.counts().control, control_before);
  }

  takens::drivers::hid::ReportLayout layout;
  ASSERT_EQ(takens::drivers::hid::parse_report_descriptor(dev->report_descriptor(), layout).status,
            takens::drivers::hid::ParseStatus::kOk);
  takens::drivers::hid::AccelerometerLayout accel;
  ASSERT_EQ(takens::drivers::hid::find_accelerometer(layout, accel),
            takens::drivers::hid::FindStatus::kOk);
  takens::drivers::hid::AccelerometerDecoder dec(accel);
  constexpr int kReports = 50;
  for (int i = 0; i < kReports; ++i) hub.emu.queue_in(0x81, accel_report(i * 10, -i * 7, 100));
  std::array<std::uint8_t, 64> buf{};
  int got = 0;
  for (int tries = 0; tries < 500 && got < kReports; ++tries) {
    auto n = dev->read(buf, 100ms);
    ASSERT_TRUE(n) << n.error().message;
    if (*n == 0) continue;
    auto s = dec.decode(std::span(buf.data(), *n));
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->accel_mps2[0], got * 10 * 0.01 * 9.80665, 1e-9);
    EXPECT_NEAR(s->accel_mps2[1], -got * 7 * 0.01 * 9.80665, 1e-9);
    EXPECT_NEAR(s->accel_mps2[2], 9.80665, 1e-9);
    ++got;
  }
  EXPECT_EQ(got, kReports);
  EXPECT_EQ(dec.stats().reports_ok, static_cast<std::uint64_t>(kReports));
  // Nothing queued: a time-out, 0 bytes.
  auto idle = dev->read(buf, 50ms);
  ASSERT_TRUE(idle) << idle.error().message;
  EXPECT_EQ(*idle, 0u);
  // Unplugged: hidapi's reader sees the transfer end with NO_DEVICE; read reports it.
  hub.emu.unplug();
  bool disconnected = false;
  for (int i = 0; i < 40 && !disconnected; ++i) {
    auto n = dev->read(buf, 50ms);
    if (!n) {
      EXPECT_EQ(n.error().code, td::Errc::kDisconnected) << n.error().message;
      disconnected = true;
    }
  }
  EXPECT_TRUE(disconnected) << "the unplug was not reported";
  dev->close();
}

}  // namespace

TEST(TransportHidLibusb, UmockdevSensorHubDescriptorOverControlPipe) {
  stream_reports_through(false);
}

TEST(TransportHidLibusb, UmockdevSensorHubDescriptorFromSysfs) {
  stream_reports_through(true);
}

TEST(TransportHidLibusb, BadUsbPathsAreClearErrors) {
  for (const char* p : {"usb:", "usb:abc", "usb:1-3:1", "usb:1-3:x.0", "usb:1-3:1.0.2",
                        "usb:1-3:1.99999999999999999999", "usb:1-3:1.256", "usb:1-3:.0"}) {
    auto d = td::HidDevice::open(p);
    ASSERT_FALSE(d) << p;
    if (td::hid_backend_available(td::HidBackend::kLibusb)) {
      EXPECT_EQ(d.error().code, td::Errc::kInvalidArgument) << p << ": " << d.error().message;
      EXPECT_NE(d.error().message.find("expected usb:BUS-PORT"), std::string::npos)
          << d.error().message;
    }
  }
}

TEST(TransportHidLibusb, AbsentUsbHidDeviceIsNotFound) {
  if (!td::hid_backend_available(td::HidBackend::kLibusb))
    GTEST_SKIP() << td::hid_backend_available(td::HidBackend::kLibusb).error().message;
  auto d = td::HidDevice::open("usb:9-9");
  ASSERT_FALSE(d);
  EXPECT_EQ(d.error().code, td::Errc::kNotFound) << d.error().message;
  auto d2 = td::HidDevice::open("usb:9-9:1.0");
  ASSERT_FALSE(d2);
  EXPECT_EQ(d2.error().code, td::Errc::kNotFound) << d2.error().message;
}

// Run by CTest drivers.transport.hidapi_libusb_absent with $TAKENS_HIDAPI_LIBUSB naming a file
// that does not exist: the libusb backend is a clear error, hidraw still works.
TEST(TransportHidLibusb, AbsentLibraryIsAClearError) {
  const char* lib = std::getenv("TAKENS_HIDAPI_LIBUSB");
  if (!lib || !*lib) GTEST_SKIP() << "set TAKENS_HIDAPI_LIBUSB to a missing file (CTest does)";
  const auto st = td::hid_backend_available(td::HidBackend::kLibusb);
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, td::Errc::kNotSupported);
  EXPECT_NE(st.error().message.find(std::string("cannot load ") + lib), std::string::npos)
      << st.error().message;
  EXPECT_NE(st.error().message.find("Debian package libhidapi-libusb0"), std::string::npos)
      << st.error().message;
  auto open = td::HidDevice::open("usb:1-3:1.0");
  ASSERT_FALSE(open);
  EXPECT_EQ(open.error().code, td::Errc::kNotSupported);
  EXPECT_EQ(open.error().message.rfind("open HID usb:1-3:1.0: cannot load ", 0), 0u)
      << open.error().message;
  auto usb = td::list_hid_devices(td::HidBackend::kLibusb);
  ASSERT_FALSE(usb);
  EXPECT_EQ(usb.error().code, td::Errc::kNotSupported);
  EXPECT_TRUE(td::hid_backend_available(td::HidBackend::kHidraw));
  EXPECT_TRUE(td::list_hid_devices());  // hidraw alone
}

TEST(TransportHidLibusb, BothBackendsLoadAndEnumerate) {
  if (const char* lib = std::getenv("TAKENS_HIDAPI_LIBUSB"); lib && *lib)
    GTEST_SKIP() << "TAKENS_HIDAPI_LIBUSB is set";
  // Debian 12's libhidapi-dev depends on both runtime packages (scripts/setup.sh installs them).
  ASSERT_TRUE(td::hid_backend_available(td::HidBackend::kHidraw))
      << td::hid_backend_available(td::HidBackend::kHidraw).error().message;
  ASSERT_TRUE(td::hid_backend_available(td::HidBackend::kLibusb))
      << td::hid_backend_available(td::HidBackend::kLibusb).error().message;
  auto raw = td::list_hid_devices(td::HidBackend::kHidraw);
  ASSERT_TRUE(raw) << raw.error().message;
  for (auto& d : *raw) EXPECT_EQ(d.backend, td::HidBackend::kHidraw);
  auto usb = td::list_hid_devices(td::HidBackend::kLibusb);
  ASSERT_TRUE(usb) << usb.error().message;
  for (auto& d : *usb) {
    EXPECT_EQ(d.backend, td::HidBackend::kLibusb);
    EXPECT_EQ(d.path.rfind("usb:", 0), 0u) << d.path;
  }
}

// --- `takens record` of the mocked hub -----------------------------------------------------------

#ifdef TAKENS_BIN
namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  out.push_back(cell);
  return out;
}

// `takens ARGS...` as a child process (stderr to `err`), inheriting the environment: under
// umockdev-wrapper the preload library and $UMOCKDEV_DIR, so that its usbdevfs ioctls come to
// this process's handler.
struct TakensChild {
  pid_t pid = -1;
  std::string err;
  TakensChild(std::vector<std::string> args, std::string err_file, const std::string& out_file = "")
      : err(std::move(err_file)) {
    args.insert(args.begin(), TAKENS_BIN);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (!out_file.empty())
      posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                       0644);
    if (posix_spawn(&pid, TAKENS_BIN, &fa, nullptr, argv.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~TakensChild() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  // Waits up to `timeout` for a clean exit; the child's stderr in `text`.
  bool finish(std::chrono::milliseconds timeout, std::string& text) {
    int status = 0;
    bool done = false;
    for (auto t = 0ms; t < timeout && !done; t += 50ms) {
      done = waitpid(pid, &status, WNOHANG) == pid;
      if (!done) std::this_thread::sleep_for(50ms);
    }
    std::ifstream e(err);
    text.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
    if (!done) {
      text = "takens did not end; stderr: " + text;
      return false;
    }
    pid = -1;
    return WIFEXITED(status) && WEXITSTATUS(status) == 0;
  }
};

}  // namespace

// The whole live path: a `takens record` child process (it inherits the preload library and
// $UMOCKDEV_DIR, and its usbdevfs ioctls come to this process's handler) reads the mocked hub
// over libusb while this process queues one batch every 40 ms in real time. Every recorded
// value must be one of the encoded samples, in order, with none skipped.
TEST(TransportUsbSuitHub, UmockdevTakensRecordGetsTheEncodedSamples) {
  MockHub hub;
  REQUIRE_UMOCKDEV();
  ASSERT_TRUE(hub.ok);
  constexpr int kBatches = 60;  // 4 samples each at 100 Hz: 2.4 s
  const auto batches = make_batches(kBatches, 2024);
  std::vector<std::uint8_t> frame(suit::kMaxFrameSize);
  std::vector<std::vector<std::uint8_t>> frames;
  {
    const auto all = encode_stream(batches, 0);  // identity, then the batches
    std::size_t at = 0;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (all[i] != 0) continue;
      frames.emplace_back(all.begin() + static_cast<long>(at),
                          all.begin() + static_cast<long>(i + 1));
      at = i + 1;
    }
  }
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kBatches + 1));
  char dir_template[] = "/tmp/takens-usb-record-XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::string dir = dir_template;
  const std::string log = dir + "/rec.csv", err = dir + "/rec.err";

  const std::string sites = "RightHand,LeftHand,RightFoot,LeftFoot,Root";
  // --max-latency 1: a frame waits up to 1 s for its batch (4 frames every 40 ms), so a starved
  // machine delays rows instead of writing them empty, as in the live tests.
  TakensChild rec(
      {"record", "suit:usb:1-4=" + sites, "--seconds", "4", "--max-latency", "1", "-o", log}, err);
  ASSERT_GT(rec.pid, 0);
  std::this_thread::sleep_for(500ms);  // the recorder opens the hub
  for (const auto& f : frames) {
    hub.emu.queue_in(0x81, f);
    std::this_thread::sleep_for(40ms);
  }
  std::string err_text;
  ASSERT_TRUE(rec.finish(10s, err_text)) << err_text;

  // The encoded values, per site and axis, in time order.
  const float scale = batches[0].sensors[0].scale;
  std::vector<std::array<std::vector<double>, 3>> want(5);
  for (const auto& b : batches)
    for (std::size_t s = 0; s < 5; ++s)
      for (std::size_t k = 0; k < 4; ++k)
        for (std::size_t a = 0; a < 3; ++a)
          want[s][a].push_back(static_cast<double>(b.sensors[s].raw[k][a]) *
                               static_cast<double>(scale));
  std::ifstream in(log);
  ASSERT_TRUE(in) << err_text;
  std::string line, header;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header.empty()) {
      header = line;
      continue;
    }
    rows.push_back(split_csv(line));
  }
  EXPECT_EQ(header,
            "t_s,RightHand_ax,RightHand_ay,RightHand_az,LeftHand_ax,LeftHand_ay,LeftHand_az,"
            "RightFoot_ax,RightFoot_ay,RightFoot_az,LeftFoot_ax,LeftFoot_ay,LeftFoot_az,"
            "Root_ax,Root_ay,Root_az");
  // Rows with samples: consecutive samples of the stream, starting anywhere (the first row the
  // assembler writes), none missing in between.
  std::size_t first = 0, full_rows = 0, max_err_count = 0;
  double max_err = 0;
  bool anchored = false;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 16u) << "a row of " << r.size() << " cells";
    if (r[1].empty()) continue;
    const double v = std::stod(r[1]);
    if (!anchored) {
      for (first = 0; first < want[0][0].size() && std::abs(want[0][0][first] - v) > 1e-6;) ++first;
      ASSERT_LT(first, want[0][0].size()) << "the first recorded value is no encoded sample";
      anchored = true;
    }
    const std::size_t i = first + full_rows;
    ASSERT_LT(i, want[0][0].size()) << "more rows than samples";
    for (std::size_t s = 0; s < 5; ++s)
      for (std::size_t a = 0; a < 3; ++a) {
        const std::string& cell = r[1 + 3 * s + a];
        ASSERT_FALSE(cell.empty()) << "row " << i << ": a site missing";
        const double e = std::abs(std::stod(cell) - want[s][a][i]);
        if (e > max_err) max_err = e;
        if (e > 1e-6) ++max_err_count;
      }
    ++full_rows;
  }
  std::printf(
      "  takens record: %zu rows with samples of %zu sent (from sample %zu), max |err| %.3g\n",
      full_rows, want[0][0].size(), first, max_err);
  EXPECT_EQ(max_err_count, 0u);
  EXPECT_GE(full_rows, want[0][0].size() * 3 / 4) << err_text;
  std::filesystem::remove_all(dir);
}
#endif

#ifdef TAKENS_BIN
// `takens record hid:usb:1-5` of the mocked USB sensor hub (no hidraw node): hidapi's libusb
// backend in the child, input reports queued here every 10 ms. HID reports carry no device
// time, so the frames follow arrival times: every recorded value must be an encoded sample, in
// order, and nearly all of them must be there.
TEST(TransportHidLibusb, UmockdevTakensRecordGetsTheReports) {
  MockSensorHub hub(true);
  if (!umockdev_in_mock_environment())
    GTEST_SKIP() << "needs the umockdev preload library: run under umockdev-wrapper";
  ASSERT_TRUE(hub.ok);
  char dir_template[] = "/tmp/takens-hid-record-XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::string dir = dir_template;
  const std::string log = dir + "/rec.csv";
  TakensChild rec({"record", "hid:usb:1-5=RightHand", "--seconds", "3", "-o", log},
                  dir + "/rec.err");
  ASSERT_GT(rec.pid, 0);
  std::this_thread::sleep_for(500ms);
  constexpr int kReports = 200;
  std::vector<double> want;
  for (int i = 0; i < kReports; ++i) {
    const std::int32_t x = (i * 37) % 1000 - 500;  // distinct along the stream
    hub.emu.queue_in(0x81, accel_report(i, x, 100));
    want.push_back(i * 0.01 * 9.80665);
    std::this_thread::sleep_for(10ms);
  }
  std::string err_text;
  ASSERT_TRUE(rec.finish(10s, err_text)) << err_text;
  std::ifstream in(log);
  ASSERT_TRUE(in) << err_text;
  std::string line;
  bool header = false;
  std::size_t next = 0, got = 0, not_encoded = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      EXPECT_EQ(line, "t_s,RightHand_ax,RightHand_ay,RightHand_az");
      header = true;
      continue;
    }
    const auto cells = split_csv(line);
    ASSERT_EQ(cells.size(), 4u);
    if (cells[1].empty()) continue;
    const double v = std::stod(cells[1]);
    std::size_t i = next;
    while (i < want.size() && std::abs(want[i] - v) > 1e-9) ++i;
    if (i == want.size()) {
      ++not_encoded;
      continue;
    }
    EXPECT_NEAR(std::stod(cells[3]), 9.80665, 1e-9);
    next = i + 1;
    ++got;
  }
  std::printf("  takens record hid:usb: %zu of %d reports written, in order\n", got, kReports);
  EXPECT_EQ(not_encoded, 0u);
  EXPECT_GE(got, static_cast<std::size_t>(kReports * 3 / 4)) << err_text;
  std::filesystem::remove_all(dir);
}
#endif

#ifdef TAKENS_BIN
// The hub unplugged for 0.6 s in the middle of `takens record`, then plugged in again: the
// recorder reports the disconnect, reopens the hub (a new libusb context finds it again) and
// resumes; everything received before and after is in the log, in order, nothing invented.
TEST(TransportUsbSuitHub, UmockdevTakensRecordResumesAfterUnplug) {
  MockHub hub;
  REQUIRE_UMOCKDEV();
  ASSERT_TRUE(hub.ok);
  constexpr int kBatches = 60;
  const auto batches = make_batches(kBatches, 77);
  // A hub that loses power restarts: after the replug its clock and sequence numbers start
  // again, and it sends its identity first. Frames: identity + batches 0..29, then identity +
  // batches 30..59 with the timestamps and sequence numbers of a fresh start.
  const auto split_frames = [](const std::vector<std::uint8_t>& all) {
    std::vector<std::vector<std::uint8_t>> out;
    std::size_t at = 0;
    for (std::size_t i = 0; i < all.size(); ++i)
      if (all[i] == 0) {
        out.emplace_back(all.begin() + static_cast<long>(at),
                         all.begin() + static_cast<long>(i + 1));
        at = i + 1;
      }
    return out;
  };
  const auto before_frames =
      split_frames(encode_stream({batches.begin(), batches.begin() + kBatches / 2}, 0));
  const auto after_frames =
      split_frames(encode_stream({batches.begin() + kBatches / 2, batches.end()}, 0));
  ASSERT_EQ(before_frames.size() + after_frames.size(), static_cast<std::size_t>(kBatches + 2));
  char dir_template[] = "/tmp/takens-usb-replug-XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::string dir = dir_template;
  const std::string log = dir + "/rec.csv";
  TakensChild rec({"record", "suit:usb:1-4=RightHand,LeftHand,RightFoot,LeftFoot,Root", "--seconds",
                   "5", "-o", log},
                  dir + "/rec.err");
  ASSERT_GT(rec.pid, 0);
  std::this_thread::sleep_for(500ms);
  for (const auto& f : before_frames) {
    hub.emu.queue_in(0x81, f);
    std::this_thread::sleep_for(40ms);
  }
  std::this_thread::sleep_for(100ms);
  hub.emu.unplug();
  hub.remove();
  std::this_thread::sleep_for(600ms);
  ASSERT_TRUE(hub.add_again());
  std::this_thread::sleep_for(600ms);  // the recorder's back-off (0.1 s doubling) finds it
  for (const auto& f : after_frames) {
    hub.emu.queue_in(0x81, f);
    std::this_thread::sleep_for(40ms);
  }
  std::string err_text;
  ASSERT_TRUE(rec.finish(15s, err_text)) << err_text;
  EXPECT_NE(err_text.find("1 disconnects, 1 reconnects"), std::string::npos) << err_text;

  std::vector<double> want;  // RightHand x, in time order
  for (const auto& b : batches)
    for (std::size_t k = 0; k < 4; ++k)
      want.push_back(static_cast<double>(b.sensors[0].raw[k][0]) *
                     static_cast<double>(b.sensors[0].scale));
  std::ifstream in(log);
  ASSERT_TRUE(in) << err_text;
  std::string line;
  bool header = false;
  std::size_t next = 0, before = 0, after = 0, not_encoded = 0, empty = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      header = true;
      continue;
    }
    const auto cells = split_csv(line);
    ASSERT_EQ(cells.size(), 16u);
    if (cells[1].empty()) {
      ++empty;
      continue;
    }
    const double v = std::stod(cells[1]);
    std::size_t i = next;
    while (i < want.size() && std::abs(want[i] - v) > 1e-6) ++i;
    if (i == want.size()) {
      ++not_encoded;
      continue;
    }
    (i < 120 ? before : after)++;
    next = i + 1;
  }
  std::printf("  unplug/replug: %zu samples before, %zu empty rows, %zu samples after\n", before,
              empty, after);
  EXPECT_EQ(not_encoded, 0u);
  EXPECT_GE(before, 110u) << err_text;  // of the 120 sent before the unplug
  EXPECT_GE(after, 100u) << err_text;   // of the 120 sent after
  EXPECT_GT(empty, 0u);                 // the outage, as empty cells
  std::filesystem::remove_all(dir);
}
#endif

#ifdef TAKENS_BIN
// `takens anticipate` M5F5 on the mocked hub: the sites from the config, forecasts 20 frames
// ahead once 100 frames (1 s) of context are held, one CSV row per frame after that.
TEST(TransportUsbSuitHub, UmockdevTakensAnticipateForecasts) {
  MockHub hub;
  REQUIRE_UMOCKDEV();
  ASSERT_TRUE(hub.ok);
  constexpr int kBatches = 60;  // 240 frames
  // A smooth motion (so that the forecasts are of something): sines per site and axis.
  std::vector<suit::SampleBatch> batches = make_batches(kBatches, 5);
  for (int b = 0; b < kBatches; ++b)
    for (std::size_t s = 0; s < 5; ++s)
      for (std::size_t k = 0; k < 4; ++k)
        for (std::size_t a = 0; a < 3; ++a)
          batches[static_cast<std::size_t>(b)].sensors[s].raw[k][a] =
              static_cast<std::int16_t>(4000 * std::sin(0.05 * (4 * b + static_cast<int>(k)) *
                                                            (1 + 0.3 * static_cast<double>(a)) +
                                                        static_cast<double>(s)));
  std::vector<std::vector<std::uint8_t>> frames;
  {
    const auto all = encode_stream(batches, 0);
    std::size_t at = 0;
    for (std::size_t i = 0; i < all.size(); ++i)
      if (all[i] == 0) {
        frames.emplace_back(all.begin() + static_cast<long>(at),
                            all.begin() + static_cast<long>(i + 1));
        at = i + 1;
      }
  }
  char dir_template[] = "/tmp/takens-usb-anticipate-XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::string dir = dir_template;
  TakensChild ant({"anticipate", "suit:usb:1-4=RightHand,LeftHand,RightFoot,LeftFoot,Root",
                   "--config", "M5F5", "--horizon", "20", "--seconds", "4", "--max-latency", "1"},
                  dir + "/ant.err", dir + "/ant.csv");
  ASSERT_GT(ant.pid, 0);
  std::this_thread::sleep_for(500ms);
  for (const auto& f : frames) {
    hub.emu.queue_in(0x81, f);
    std::this_thread::sleep_for(40ms);
  }
  std::string err_text;
  ASSERT_TRUE(ant.finish(15s, err_text)) << err_text;
  std::ifstream in(dir + "/ant.csv");
  std::string line;
  ASSERT_TRUE(std::getline(in, line)) << err_text;
  EXPECT_EQ(line.rfind("t_s,forecast_t_s,latency_us,frame_age_us,status,", 0), 0u) << line;
  const std::size_t columns = split_csv(line).size();
  EXPECT_EQ(columns, 5u + 15u);
  std::size_t rows = 0, finite = 0;
  while (std::getline(in, line)) {
    const auto cells = split_csv(line);
    ASSERT_EQ(cells.size(), columns) << line;
    ++rows;
    bool ok = true;
    for (std::size_t c = 5; c < cells.size(); ++c)
      ok = ok && !cells[c].empty() && std::isfinite(std::stod(cells[c]));
    finite += ok ? 1 : 0;
  }
  std::printf("  takens anticipate suit:usb: %zu forecasts (%zu finite)\n", rows, finite);
  std::printf("  %s", err_text.substr(err_text.rfind("takens:")).c_str());
  // 240 frames, forecasts from frame 100 on: 141 when every frame is released.
  EXPECT_GE(rows, 130u) << err_text;
  EXPECT_EQ(finite, rows);
  std::filesystem::remove_all(dir);
}
#endif
