// SPDX-License-Identifier: Apache-2.0
// The transport of one live device, whichever it is: a serial port (WitMotion, Xbus, a suit hub
// on a serial line; ptys of fake devices), a HID device (hidraw or hidapi's libusb backend) or
// the suit hub's USB bulk interface. Opened from a spec; read with a time-out; closed. A link
// knows what it is connected to where the transport says (LinkIdentity), so that a reconnection
// can refuse another device that took the same name.
//
// Cost: one open transport (a file descriptor or a libusb handle); reads go straight to it.
#pragma once

#include "takens/drivers/io/error.hpp"
#include "takens/drivers/io/hid_device.hpp"
#include "takens/drivers/io/serial.hpp"
#include "takens/drivers/io/usb.hpp"
#include "takens/drivers/proto/hid_sensor.hpp"
#include "takens/drivers/spec.hpp"

#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace takens::drivers {

// What a transport tells of the physical device behind a name: the USB port path ("1-2.3") and
// the USB serial number string of a serial adapter or of the suit hub; empty where there is none
// (a pseudo-terminal, a serial port that is not on USB).
struct LinkIdentity {
  std::string usb_port_path;
  std::string usb_serial;
  bool known() const { return !usb_port_path.empty() || !usb_serial.empty(); }
  std::string text() const;  // "USB 1-2 serial A1B2" (or "unknown")
};
// Whether `now` may be the device that `first` was: every field both know must agree.
bool same_device(const LinkIdentity& first, const LinkIdentity& now);

// The USB identity of a device node of sysfs class `cls` ("tty": /dev/ttyUSB0; "hidraw":
// /dev/hidraw3; or a symbolic link to one): the USB device above /sys/class/CLS/NAME/device and
// its `serial`; empty fields when there is none (a pty, an I2C sensor hub). `sysfs` is the root
// (umockdev's testbed puts it elsewhere).
LinkIdentity device_usb_identity(const std::string& dev_path, const std::string& cls,
                                 const std::string& sysfs = "/sys");
inline LinkIdentity tty_usb_identity(const std::string& tty_path,
                                     const std::string& sysfs = "/sys") {
  return device_usb_identity(tty_path, "tty", sysfs);
}
// The USB device at a port path ("1-2.3"): the path and its `serial` from sysfs.
LinkIdentity usb_port_identity(const std::string& port_path, const std::string& sysfs = "/sys");

class Link {
 public:
  Link() = default;
  // Serial ports are opened with flush_input: bytes from before the (re)connection are stale.
  // HID: the report descriptor must hold an Accelerometer 3D (hid_layout()).
  static Result<Link> open(const DeviceSpec& spec);

  bool is_open() const { return serial_ || hid_ || usb_; }
  Result<std::size_t> read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout);
  // Serial links only (configuration writes).
  Result<std::size_t> write(std::span<const std::uint8_t> bytes, std::chrono::milliseconds timeout);
  bool is_serial() const { return serial_.has_value(); }
  void close();

  const LinkIdentity& identity() const { return identity_; }
  const std::optional<hid::AccelerometerLayout>& hid_layout() const { return hid_layout_; }

 private:
  std::optional<SerialPort> serial_;
  std::optional<HidDevice> hid_;
  std::optional<UsbContext> usb_ctx_;
  std::optional<UsbBulkDevice> usb_;
  LinkIdentity identity_;
  std::optional<hid::AccelerometerLayout> hid_layout_;
};

}  // namespace takens::drivers
