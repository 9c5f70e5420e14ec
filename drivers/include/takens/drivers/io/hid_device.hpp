// SPDX-License-Identifier: Apache-2.0
// HID devices through hidapi, either backend: hidraw (/dev/hidrawN nodes) and libusb (USB HID
// interfaces with no hidraw node, such as a sensor hub whose kernel driver, hid-sensor-hub,
// starts the device without hidraw). Enumeration recognises the accelerometers by parsing each
// report descriptor; a handle reads input reports.
//
// Both hidapi libraries (Debian 12: libhidapi-hidraw0 and libhidapi-libusb0, 0.13.1) export the
// same symbols and call their own exported functions through the PLT, so neither is linked: each
// is loaded with dlopen(RTLD_LOCAL) on first use, where its calls bind to itself. A library that
// is absent gives Errc::kNotSupported naming the file and the package; the other backend still
// works. $TAKENS_HIDAPI_HIDRAW / $TAKENS_HIDAPI_LIBUSB name another file to load instead.
//
// A device's `path` is what follows "hid:" in a device spec: "/dev/hidraw3" (hidraw), or
// "usb:1-3:1.0" (libusb: bus-port[.port...]:configuration.interface, hidapi's libusb path;
// "usb:1-3" opens the first HID interface at that port).
//
// hidapi 0.13.1 has no hid_get_report_descriptor, so the descriptor comes from sysfs
// (/sys/class/hidraw/hidrawN/device/report_descriptor, or the HID device under the USB
// interface) or, failing that, from the HIDIOCGRDESCSIZE/HIDIOCGRDESC ioctls (hidraw) or a
// GET_DESCRIPTOR(Report) control request through libusb on the claimed interface (libusb; it
// fails with Errc::kBusy when a kernel driver holds the interface and sysfs had no copy).
//
// Cost: open/enumerate allocate and make system calls; read() makes one hid_read_timeout (hidraw:
// poll + read; libusb: a wait on the reports hidapi's thread queued) and allocates nothing.
// Movable, not copyable, closed by the destructor.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "takens/drivers/io/error.hpp"
#include "takens/drivers/proto/hid_sensor.hpp"

struct hid_device_;

namespace takens::drivers {

enum class HidBackend { kHidraw, kLibusb };

struct HidDeviceInfo {
  std::string path;  // /dev/hidrawN, or usb:1-3:1.0 (see above)
  HidBackend backend = HidBackend::kHidraw;
  std::uint16_t vendor_id = 0, product_id = 0;
  std::string product;  // from the USB strings
  std::uint16_t usage_page = 0, usage = 0;
  bool accelerometer = false;  // the descriptor has an Accelerometer 3D with three axes
};

// Both backends: the hidraw nodes, then the USB HID interfaces that have no hidraw node (those
// that have one are listed once, as hidraw). A backend whose library is absent is skipped; an
// error only when neither could be loaded.
Result<std::vector<HidDeviceInfo>> list_hid_devices();
// One backend. Errc::kNotSupported when its library is absent.
Result<std::vector<HidDeviceInfo>> list_hid_devices(HidBackend backend);

// Whether a backend's library loads here (the reason in the error when not).
Outcome hid_backend_available(HidBackend backend);

// The report descriptor of a device by path (see above): sysfs first, then the ioctls (hidraw)
// or a control request (libusb).
Result<std::vector<std::uint8_t>> read_report_descriptor(const std::string& path);

class HidDevice {
 public:
  // "/dev/hidrawN" through hidraw, "usb:..." through libusb (hidapi claims the interface,
  // detaching a kernel driver that holds it, and reads it on its own thread).
  static Result<HidDevice> open(const std::string& path);

  HidDevice(HidDevice&& o) noexcept;
  HidDevice& operator=(HidDevice&& o) noexcept;
  HidDevice(const HidDevice&) = delete;
  HidDevice& operator=(const HidDevice&) = delete;
  ~HidDevice();

  // One input report (with the report id byte first when the device uses ids); 0 on time-out.
  // A negative timeout blocks until a report arrives.
  Result<std::size_t> read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout);
  void close();
  const std::vector<std::uint8_t>& report_descriptor() const { return descriptor_; }
  const std::string& path() const { return path_; }
  HidBackend backend() const { return backend_; }

 private:
  HidDevice() = default;
  hid_device_* dev_ = nullptr;
  HidBackend backend_ = HidBackend::kHidraw;
  const void* api_ = nullptr;  // the loaded backend's functions
  std::string path_;
  std::vector<std::uint8_t> descriptor_;
};

}  // namespace takens::drivers
