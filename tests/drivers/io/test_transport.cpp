// SPDX-License-Identifier: Apache-2.0
// Transport tests without hardware: umockdev stands in for a ttyUSB serial port (an FTDI adapter)
// and a hidraw accelerometer. They need the umockdev preload library, so they skip unless run
// under `umockdev-wrapper` (CTest does that: test drivers.transport.umockdev). The pure error
// mapping and USB identification tests run everywhere.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/hidraw.h>
#include <pty.h>
#include <umockdev.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "takens/drivers/io/error.hpp"
#include "takens/drivers/io/hid_device.hpp"
#include "takens/drivers/io/serial.hpp"
#include "takens/drivers/io/usb.hpp"
#include "takens/drivers/proto/hid_descriptor.hpp"
#include "takens/drivers/proto/witmotion.hpp"
#include "test_util.hpp"

namespace td = takens::drivers;
using namespace std::chrono_literals;

#define REQUIRE_UMOCKDEV()                                                              \
  do {                                                                                  \
    if (!umockdev_in_mock_environment())                                                \
      GTEST_SKIP() << "needs the umockdev preload library: run under umockdev-wrapper " \
                      "(ctest runs drivers.transport.umockdev)";                        \
  } while (0)

namespace {

struct Testbed {
  UMockdevTestbed* tb = umockdev_testbed_new();
  ~Testbed() { g_object_unref(tb); }
  std::string sys() const {
    gchar* s = umockdev_testbed_get_sys_dir(tb);
    std::string r = s;
    g_free(s);
    return r;
  }
};

// An FTDI FT232R at 1-2 with its ttyUSB0, described in umockdev's record format as
// umockdev-record prints a real one (the tty, then its parents). The path must contain "usb":
// libserialport decides the transport from it; "N:" makes umockdev back /dev/ttyUSB0 by a pty.
constexpr const char* kFtdiTty =
    R"(P: /devices/pci0000:00/0000:00:14.0/usb1/1-2/1-2:1.0/ttyUSB0/tty/ttyUSB0
N: ttyUSB0
E: DEVNAME=/dev/ttyUSB0
E: MAJOR=188
E: MINOR=0
E: SUBSYSTEM=tty
A: dev=188:0
L: device=../../../ttyUSB0

P: /devices/pci0000:00/0000:00:14.0/usb1/1-2/1-2:1.0/ttyUSB0
E: DRIVER=ftdi_sio
E: SUBSYSTEM=usb-serial
A: latency_timer=16
A: port_number=0

P: /devices/pci0000:00/0000:00:14.0/usb1/1-2/1-2:1.0
E: DEVTYPE=usb_interface
E: DRIVER=ftdi_sio
E: SUBSYSTEM=usb
A: bInterfaceNumber=00
A: interface=FT232R USB UART

P: /devices/pci0000:00/0000:00:14.0/usb1/1-2
N: bus/usb/001/005
E: BUSNUM=001
E: DEVNAME=/dev/bus/usb/001/005
E: DEVNUM=005
E: DEVTYPE=usb_device
E: DRIVER=usb
E: SUBSYSTEM=usb
A: busnum=1
A: devnum=5
A: idProduct=6001
A: idVendor=0403
A: manufacturer=FTDI
A: product=FT232R USB UART
A: serial=A50285BI
A: speed=12
A: devpath=2
H: descriptors=1201000200000008030401600006010203010902200001010000A02D0904000002FFFFFF020705810240000007050202400000

P: /devices/pci0000:00/0000:00:14.0/usb1
N: bus/usb/001/001
E: BUSNUM=001
E: DEVNAME=/dev/bus/usb/001/001
E: DEVNUM=001
E: DEVTYPE=usb_device
E: DRIVER=usb
E: SUBSYSTEM=usb
A: busnum=1
A: devnum=1
A: idProduct=0002
A: idVendor=1d6b
A: speed=480
A: devpath=0
H: descriptors=12010002090001406B1D020006050302010109021900010100E0000904000001090000000705810304000C

)";

std::string add_ftdi(Testbed& t) {
  GError* err = nullptr;
  if (!umockdev_testbed_add_from_string(t.tb, kFtdiTty, &err)) {
    ADD_FAILURE() << "umockdev: " << (err ? err->message : "?");
    if (err) g_error_free(err);
    return {};
  }
  return t.sys() + "/devices/pci0000:00/0000:00:14.0/usb1/1-2/1-2:1.0/ttyUSB0";
}

// A hidraw node of a sensor hub exposing the AMD SFH accelerometer descriptor, on USB.
std::string hidraw_description(const std::vector<std::uint8_t>& desc) {
  const std::string hid = "/devices/pci0000:00/0000:00:14.0/usb1/1-3/1-3:1.0/0003:1022:0001.0001";
  return "P: " + hid +
         "/hidraw/hidraw0\nN: hidraw0\nE: DEVNAME=/dev/hidraw0\nE: MAJOR=241\n"
         "E: MINOR=0\nE: SUBSYSTEM=hidraw\nA: dev=241:0\nL: device=../../../0003:1022:0001.0001\n\n"
         "P: " +
         hid +
         "\nE: DRIVER=hid-sensor-hub\nE: HID_ID=0003:00001022:00000001\n"
         "E: HID_NAME=AMD Sensor Fusion Hub\nE: HID_PHYS=usb-0000:00:14.0-3/input0\n"
         "E: HID_UNIQ=SFH0001\nE: MODALIAS=hid:b0003g0001v00001022p00000001\nE: SUBSYSTEM=hid\n"
         "H: report_descriptor=" +
         takens::test::hex_string(desc) +
         "\n\n"
         "P: /devices/pci0000:00/0000:00:14.0/usb1/1-3/1-3:1.0\nE: DEVTYPE=usb_interface\n"
         "E: DRIVER=usbhid\nE: SUBSYSTEM=usb\nA: bInterfaceNumber=00\nA: bInterfaceClass=03\n\n"
         "P: /devices/pci0000:00/0000:00:14.0/usb1/1-3\nN: bus/usb/001/006\nE: DEVTYPE=usb_device\n"
         "E: DRIVER=usb\nE: SUBSYSTEM=usb\nA: busnum=1\nA: devnum=6\nA: idProduct=0001\n"
         "A: idVendor=1022\nA: manufacturer=AMD\nA: product=Sensor Fusion Hub\nA: "
         "serial=SFH0001\n\n";
}

// Answers the hidraw ioctls hidapi and read_report_descriptor() make, and serves queued input
// reports to read(), one report per read as the kernel does.
struct HidrawEmulation {
  std::vector<std::uint8_t> descriptor;
  std::mutex m;
  std::deque<std::vector<std::uint8_t>> reports;
  int ioctls = 0;

  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self_) {
    auto* self = static_cast<HidrawEmulation*>(self_);
    const gulong req = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    GError* err = nullptr;
    if (req == HIDIOCGRDESCSIZE) {
      UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(int), &err);
      if (!d) return FALSE;
      const int size = static_cast<int>(self->descriptor.size());
      std::memcpy(d->data, &size, sizeof size);
      ++self->ioctls;
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    if (req == HIDIOCGRDESC) {
      UMockdevIoctlData* d =
          umockdev_ioctl_data_resolve(arg, 0, sizeof(hidraw_report_descriptor), &err);
      if (!d) return FALSE;
      hidraw_report_descriptor rd{};
      rd.size = static_cast<__u32>(self->descriptor.size());
      std::memcpy(rd.value, self->descriptor.data(), self->descriptor.size());
      std::memcpy(d->data, &rd, sizeof rd);
      ++self->ioctls;
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    if (req == HIDIOCGRAWINFO) {
      UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(hidraw_devinfo), &err);
      if (!d) return FALSE;
      hidraw_devinfo info{3 /* BUS_USB */, 0x1022, 0x0001};
      std::memcpy(d->data, &info, sizeof info);
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    umockdev_ioctl_client_complete(client, -1, ENOTTY);
    return TRUE;
  }

  static gboolean on_read(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self_) {
    auto* self = static_cast<HidrawEmulation*>(self_);
    UMockdevIoctlData* buf = umockdev_ioctl_client_get_arg(client);
    std::lock_guard lock(self->m);
    if (self->reports.empty()) {
      umockdev_ioctl_client_complete(client, -1, EAGAIN);
      return TRUE;
    }
    auto r = std::move(self->reports.front());
    self->reports.pop_front();
    const std::size_t n = std::min<std::size_t>(r.size(), static_cast<std::size_t>(buf->data_len));
    std::memcpy(buf->data, r.data(), n);
    umockdev_ioctl_client_complete(client, static_cast<glong>(n), 0);
    return TRUE;
  }
};

}  // namespace

TEST(TransportErrors, EachLibraryMapsIntoOneType) {
  auto e = td::error_from_sp(-2, ENOENT, "No such file or directory", "open /dev/ttyUSB9");
  EXPECT_EQ(e.code, td::Errc::kNotFound);
  EXPECT_EQ(e.native, ENOENT);
  EXPECT_EQ(e.message, "open /dev/ttyUSB9: No such file or directory");
  EXPECT_EQ(td::error_from_sp(-1, 0, "", "x").code, td::Errc::kInvalidArgument);
  EXPECT_EQ(td::error_from_sp(-4, 0, "", "x").code, td::Errc::kNotSupported);
  EXPECT_EQ(td::error_from_sp(-2, EACCES, "Permission denied", "x").code,
            td::Errc::kPermissionDenied);
  EXPECT_EQ(td::error_from_libusb(-4, "read").code, td::Errc::kDisconnected);
  EXPECT_EQ(td::error_from_libusb(-3, "open").message, "open: LIBUSB_ERROR_ACCESS");
  EXPECT_EQ(td::error_from_libusb(-7, "bulk").code, td::Errc::kTimeout);
  EXPECT_EQ(td::error_from_libusb(-99, "x").code, td::Errc::kIo);
  auto h = td::error_from_hid(
      L"Failed to open a device with path '/dev/hidraw7': Permission denied", "open");
  EXPECT_EQ(h.code, td::Errc::kPermissionDenied);
  EXPECT_NE(h.message.find("/dev/hidraw7"), std::string::npos);
  EXPECT_EQ(td::error_from_errno(ENODEV, "read").code, td::Errc::kDisconnected);
}

TEST(TransportUsb, IdentifiesImuAdapters) {
  EXPECT_EQ(td::identify_usb(0x0403, 0x6001), td::UsbKind::kFtdiSerial);
  EXPECT_EQ(td::identify_usb(0x0403, 0x6015), td::UsbKind::kFtdiSerial);
  EXPECT_EQ(td::identify_usb(0x0403, 0x1234), td::UsbKind::kUnknown);
  EXPECT_EQ(td::identify_usb(0x10C4, 0xEA60), td::UsbKind::kCp210xSerial);
  EXPECT_EQ(td::identify_usb(0x1A86, 0x7523), td::UsbKind::kCh340Serial);
  EXPECT_EQ(td::identify_usb(0x2639, 0x0017), td::UsbKind::kXsens);
  EXPECT_EQ(td::identify_usb(0x1209, 0x7A4B), td::UsbKind::kTakensSuitHub);
  EXPECT_EQ(td::identify_usb(0x046D, 0xC52B), td::UsbKind::kUnknown);
}

TEST(TransportUsb, ContextListsAndHotplugIsHonest) {
  auto ctx = td::UsbContext::create();
  if (!ctx) GTEST_SKIP() << "libusb_init failed here: " << ctx.error().message;
  auto list = ctx->list_devices();
  ASSERT_TRUE(list) << list.error().message;
  for (auto& d : *list) EXPECT_EQ(d.kind, td::identify_usb(d.vendor_id, d.product_id));
  auto reg = ctx->on_hotplug([](const td::UsbDeviceInfo&, bool) {});
  if (ctx->has_hotplug()) {
    EXPECT_TRUE(reg) << reg.error().message;
  } else {
    EXPECT_EQ(reg.error().code, td::Errc::kNotSupported);
  }
  EXPECT_TRUE(ctx->handle_events(1ms));
  // The registration keeps the context alive: destroying the context first is safe.
  {
    td::UsbContext moved = std::move(*ctx);
    EXPECT_NE(moved.native(), nullptr);
  }
}

TEST(TransportUsb, UmockdevEnumeratesAndIdentifiesTheFtdiAdapter) {
  Testbed t;
  REQUIRE_UMOCKDEV();
  ASSERT_FALSE(add_ftdi(t).empty());
  auto ctx = td::UsbContext::create();
  ASSERT_TRUE(ctx) << ctx.error().message;
  auto all = ctx->list_devices();
  ASSERT_TRUE(all) << all.error().message;
  EXPECT_EQ(all->size(), 2u);  // the root hub and the adapter
  auto imu = ctx->list_imu_adapters();
  ASSERT_TRUE(imu);
  ASSERT_EQ(imu->size(), 1u);
  EXPECT_EQ((*imu)[0].vendor_id, 0x0403);
  EXPECT_EQ((*imu)[0].product_id, 0x6001);
  EXPECT_EQ((*imu)[0].kind, td::UsbKind::kFtdiSerial);
  EXPECT_EQ((*imu)[0].bus, 1);
  EXPECT_EQ((*imu)[0].address, 5);
  EXPECT_EQ((*imu)[0].port_path, "1-2");
  // The bulk interface is found from the (mocked) descriptors: endpoints 0x81 and 0x02; opening
  // then goes to usbfs, which umockdev does not emulate without an ioctl script.
  auto wrong_port = td::UsbBulkDevice::open(*ctx, 0x0403, 0x6001, "1-3");
  ASSERT_FALSE(wrong_port);
  EXPECT_EQ(wrong_port.error().code, td::Errc::kNotFound);
}

TEST(TransportUsb, SuitHubBulkOpenWithoutHubIsNotFound) {
  auto ctx = td::UsbContext::create();
  if (!ctx) GTEST_SKIP() << "libusb_init failed here: " << ctx.error().message;
  auto hub = td::UsbBulkDevice::open(*ctx, td::kSuitHubVendorId, td::kSuitHubProductId);
  ASSERT_FALSE(hub);
  EXPECT_EQ(hub.error().code, td::Errc::kNotFound);
  EXPECT_EQ(hub.error().message, "open USB 1209:7a4b: no such device");
}

TEST(TransportSerial, PseudoTerminalThroughTermiosFallback) {
  int master = -1, slave = -1;
  char name[128] = {};
  ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
  ::close(slave);
  auto port = td::SerialPort::open(name, {921600, true});
  ASSERT_TRUE(port) << port.error().message;
  EXPECT_EQ(port->backend(), td::SerialPort::Backend::kTermios);
  const std::vector<std::uint8_t> pkt = takens::test::parse_hex("55 51 00 00 00 00 00 08 C4 09 7B");
  ASSERT_EQ(::write(master, pkt.data(), pkt.size()), static_cast<ssize_t>(pkt.size()));
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 64> buf{};
  for (int i = 0; i < 20 && got.size() < pkt.size(); ++i) {
    auto n = port->read(buf, 50ms);
    ASSERT_TRUE(n) << n.error().message;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<long>(*n));
  }
  EXPECT_EQ(got, pkt);
  const auto cmd = td::witmotion::unlock();
  auto w = port->write(cmd, 100ms);
  ASSERT_TRUE(w);
  EXPECT_EQ(*w, cmd.size());
  std::array<std::uint8_t, 5> echo{};
  ASSERT_EQ(::read(master, echo.data(), echo.size()), 5);
  EXPECT_EQ(echo, cmd);
  // Moving keeps the one descriptor; the moved-from handle is closed.
  td::SerialPort other = std::move(*port);
  EXPECT_FALSE(port->is_open());
  EXPECT_TRUE(other.is_open());
  ::close(master);
  // The other end went away: reads report a disconnect rather than blocking or spinning.
  auto after = other.read(buf, 100ms);
  EXPECT_FALSE(after);
  if (!after) {
    EXPECT_EQ(after.error().code, td::Errc::kDisconnected);
  }
}

TEST(TransportSerial, MissingPortIsNotFound) {
  auto port = td::SerialPort::open("/dev/ttyDOESNOTEXIST");
  ASSERT_FALSE(port);
  EXPECT_EQ(port.error().code, td::Errc::kNotFound);
  EXPECT_NE(port.error().message.find("libserialport"), std::string::npos);
}

TEST(TransportSerial, UmockdevFtdiTtyUsbUnderLibserialport) {
  Testbed t;  // sets $UMOCKDEV_DIR; the preload library then redirects /sys and /dev
  REQUIRE_UMOCKDEV();
  const std::string sys = add_ftdi(t);
  ASSERT_FALSE(sys.empty());
  // Enumeration: libserialport reads the (mocked) sysfs.
  auto ports = td::list_serial_ports();
  ASSERT_TRUE(ports) << ports.error().message;
  const td::SerialPortInfo* found = nullptr;
  for (auto& p : *ports)
    if (p.path == "/dev/ttyUSB0") found = &p;
  ASSERT_NE(found, nullptr) << "libserialport did not list the mocked /dev/ttyUSB0";
  EXPECT_EQ(found->usb_vid, 0x0403);
  EXPECT_EQ(found->usb_pid, 0x6001);
  EXPECT_EQ(found->usb_serial, "A50285BI");
  EXPECT_EQ(td::identify_usb(*found->usb_vid, *found->usb_pid), td::UsbKind::kFtdiSerial);
  // Open it and stream WitMotion packets through it.
  auto port = td::SerialPort::open("/dev/ttyUSB0", {115200, true});
  ASSERT_TRUE(port) << port.error().message;
  RecordProperty("backend", port->backend() == td::SerialPort::Backend::kLibserialport
                                ? "libserialport"
                                : "termios");
  std::printf("  /dev/ttyUSB0 opened through %s\n",
              port->backend() == td::SerialPort::Backend::kLibserialport ? "libserialport"
                                                                         : "the termios fallback");
  const int master = umockdev_testbed_get_dev_fd(t.tb, "/dev/ttyUSB0");
  ASSERT_GE(master, 0);
  std::vector<std::uint8_t> stream;
  for (int i = 0; i < 50; ++i) {
    auto p = takens::test::parse_hex("55 51 00 00 00 00 00 08 C4 09 7B");
    stream.insert(stream.end(), p.begin(), p.end());
  }
  ASSERT_EQ(::write(master, stream.data(), stream.size()), static_cast<ssize_t>(stream.size()));
  td::witmotion::Decoder dec;
  std::array<std::uint8_t, 256> buf{};
  int packets = 0;
  for (int i = 0; i < 100 && packets < 50; ++i) {
    auto n = port->read(buf, 20ms);
    ASSERT_TRUE(n) << n.error().message;
    std::span<const std::uint8_t> in(buf.data(), *n);
    while (auto pk = dec.next(in)) {
      auto a = td::witmotion::as_acceleration(*pk);
      ASSERT_TRUE(a);
      EXPECT_DOUBLE_EQ(a->accel_mps2[2], 9.80665);
      ++packets;
    }
  }
  EXPECT_EQ(packets, 50);
  EXPECT_EQ(dec.stats().bytes_skipped, 0u);
  // The FTDI latency timer was lowered to 1 ms through (mocked) sysfs.
  ASSERT_TRUE(port->ftdi_latency_timer_ms().has_value());
  EXPECT_EQ(*port->ftdi_latency_timer_ms(), 1);
  std::ifstream timer(sys + "/latency_timer");
  int ms = 0;
  timer >> ms;
  EXPECT_EQ(ms, 1);
}

TEST(TransportHid, UmockdevHidrawAccelerometerUnderHidapi) {
  Testbed t;
  REQUIRE_UMOCKDEV();
  HidrawEmulation emu;
  emu.descriptor = takens::test::amd_accel_descriptor();
  GError* err = nullptr;
  ASSERT_TRUE(
      umockdev_testbed_add_from_string(t.tb, hidraw_description(emu.descriptor).c_str(), &err))
      << (err ? err->message : "?");
  UMockdevIoctlBase* handler = umockdev_ioctl_base_new();
  g_signal_connect(handler, "handle-ioctl", G_CALLBACK(HidrawEmulation::on_ioctl), &emu);
  g_signal_connect(handler, "handle-read", G_CALLBACK(HidrawEmulation::on_read), &emu);
  ASSERT_TRUE(umockdev_testbed_attach_ioctl(t.tb, "/dev/hidraw0", handler, &err))
      << (err ? err->message : "?");

  // The descriptor through sysfs, and through the ioctls.
  auto sysfs = td::read_report_descriptor("/dev/hidraw0");
  ASSERT_TRUE(sysfs) << sysfs.error().message;
  EXPECT_EQ(*sysfs, emu.descriptor);

  // Enumeration through hidapi (udev on the mocked sysfs) finds it and recognises an accelerometer.
  // (hidraw only: hidapi-libusb keeps the libusb context of its first use, whose device list
  // would then be this testbed's in the libusb-backend tests of test_usb_umockdev.cpp.)
  auto list = td::list_hid_devices(td::HidBackend::kHidraw);
  ASSERT_TRUE(list) << list.error().message;
  const td::HidDeviceInfo* found = nullptr;
  for (auto& d : *list)
    if (d.path == "/dev/hidraw0") found = &d;
  ASSERT_NE(found, nullptr) << "hidapi did not enumerate the mocked /dev/hidraw0";
  EXPECT_EQ(found->vendor_id, 0x1022);
  EXPECT_EQ(found->product_id, 0x0001);
  EXPECT_TRUE(found->accelerometer);
  EXPECT_EQ(found->usage_page, 0x20);  // (hidapi's own usage pick is 0x0202: the descriptor's
                                       // top collection is Physical, not Application)

  // Open it through hidapi and decode its input reports to m/s^2.
  auto dev = td::HidDevice::open("/dev/hidraw0");
  ASSERT_TRUE(dev) << dev.error().message;
  EXPECT_GE(emu.ioctls, 1);  // hidapi checked it is a hidraw node
  EXPECT_EQ(dev->report_descriptor(), emu.descriptor);
  takens::drivers::hid::ReportLayout layout;
  ASSERT_EQ(takens::drivers::hid::parse_report_descriptor(dev->report_descriptor(), layout).status,
            takens::drivers::hid::ParseStatus::kOk);
  takens::drivers::hid::AccelerometerLayout accel;
  ASSERT_EQ(takens::drivers::hid::find_accelerometer(layout, accel),
            takens::drivers::hid::FindStatus::kOk);
  takens::drivers::hid::AccelerometerDecoder dec(accel);
  {
    std::lock_guard lock(emu.m);
    for (int i = 0; i < 10; ++i) {
      std::vector<std::uint8_t> r = {0x01, 0x02, 0x04};
      for (std::int32_t v : {i * 10, -i * 10, 100})
        for (int k = 0; k < 4; ++k)
          r.push_back(static_cast<std::uint8_t>(static_cast<std::uint32_t>(v) >> (8 * k)));
      r.push_back(0);
      emu.reports.push_back(r);
    }
  }
  std::array<std::uint8_t, 64> buf{};
  int got = 0;
  // Blocking reads: umockdev serves read() on an emulated node but its socket never polls
  // readable, so hidapi's poll-then-read path (any timeout >= 0) would only time out here.
  for (int i = 0; i < 50 && got < 10; ++i) {
    auto n = dev->read(buf, -1ms);
    ASSERT_TRUE(n) << n.error().message;
    if (*n == 0) continue;
    auto s = dec.decode(std::span(buf.data(), *n));
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->accel_mps2[0], got * 0.1 * 9.80665, 1e-9);
    EXPECT_NEAR(s->accel_mps2[1], -got * 0.1 * 9.80665, 1e-9);
    EXPECT_NEAR(s->accel_mps2[2], 9.80665, 1e-9);
    ++got;
  }
  EXPECT_EQ(got, 10);
  EXPECT_EQ(dec.stats().reports_ok, 10u);
  dev->close();
  g_object_unref(handler);
}

TEST(TransportHid, UmockdevDescriptorThroughIoctlWhenSysfsHasNone) {
  Testbed t;
  REQUIRE_UMOCKDEV();
  HidrawEmulation emu;
  emu.descriptor = takens::test::amd_accel_descriptor();
  std::string desc = hidraw_description(emu.descriptor);
  const auto h = desc.find("H: report_descriptor=");
  desc.erase(h, desc.find('\n', h) - h + 1);  // no sysfs copy of the descriptor
  GError* err = nullptr;
  ASSERT_TRUE(umockdev_testbed_add_from_string(t.tb, desc.c_str(), &err))
      << (err ? err->message : "?");
  UMockdevIoctlBase* handler = umockdev_ioctl_base_new();
  g_signal_connect(handler, "handle-ioctl", G_CALLBACK(HidrawEmulation::on_ioctl), &emu);
  ASSERT_TRUE(umockdev_testbed_attach_ioctl(t.tb, "/dev/hidraw0", handler, &err));
  auto d = td::read_report_descriptor("/dev/hidraw0");
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(*d, emu.descriptor);
  EXPECT_EQ(emu.ioctls, 2);  // HIDIOCGRDESCSIZE, HIDIOCGRDESC
  g_object_unref(handler);
}
