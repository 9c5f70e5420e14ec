// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/io/link.hpp"

#include "takens/drivers/proto/hid_descriptor.hpp"

#include <filesystem>
#include <fstream>

namespace takens::drivers {

namespace fs = std::filesystem;

std::string LinkIdentity::text() const {
  if (!known()) return "unknown";
  std::string s = "USB";
  if (!usb_port_path.empty()) s += " " + usb_port_path;
  if (!usb_serial.empty()) s += " serial " + usb_serial;
  return s;
}

bool same_device(const LinkIdentity& first, const LinkIdentity& now) {
  if (!first.usb_port_path.empty() && !now.usb_port_path.empty() &&
      first.usb_port_path != now.usb_port_path)
    return false;
  if (!first.usb_serial.empty() && !now.usb_serial.empty() && first.usb_serial != now.usb_serial)
    return false;
  // A device known before that now says nothing (or the reverse) is not the same one either.
  return first.known() == now.known();
}

namespace {
std::string first_line(const fs::path& p) {
  std::ifstream in(p);
  std::string s;
  std::getline(in, s);
  return s;
}
}  // namespace

LinkIdentity usb_port_identity(const std::string& port_path, const std::string& sysfs) {
  LinkIdentity id;
  id.usb_port_path = port_path;
  id.usb_serial = first_line(fs::path(sysfs) / "bus/usb/devices" / port_path / "serial");
  return id;
}

LinkIdentity device_usb_identity(const std::string& dev_path, const std::string& cls,
                                 const std::string& sysfs) {
  LinkIdentity id;
  std::error_code ec;
  const fs::path dev = fs::canonical(dev_path, ec);
  if (ec) return id;
  fs::path p = fs::canonical(fs::path(sysfs) / "class" / cls / dev.filename() / "device", ec);
  if (ec) return id;
  // Up from the node's device (a USB interface "1-2:1.0", a tty port or a HID device below it)
  // to the first USB device: the directory with a `busnum`; its name is the port path.
  for (int up = 0; up < 6 && !p.empty() && p != p.root_path(); ++up, p = p.parent_path())
    if (fs::exists(p / "busnum", ec) && fs::exists(p / "devpath", ec)) {
      id.usb_port_path = p.filename().string();
      id.usb_serial = first_line(p / "serial");
      break;
    }
  return id;
}

Result<Link> Link::open(const DeviceSpec& spec) {
  Link link;
  if (spec.protocol == Protocol::kHid) {
    auto h = HidDevice::open(spec.path);
    if (!h) return h.error();
    hid::ReportLayout layout;
    const auto pr = hid::parse_report_descriptor(h->report_descriptor(), layout);
    hid::AccelerometerLayout acc;
    if (pr.status != hid::ParseStatus::kOk ||
        hid::find_accelerometer(layout, acc) != hid::FindStatus::kOk)
      return Error{Errc::kProtocol, 0,
                   "no HID sensor accelerometer (Accelerometer 3D with three axes) in its report "
                   "descriptor"};
    link.hid_layout_ = acc;
    link.hid_.emplace(std::move(*h));
    // hidapi's libusb paths name the port ("usb:1-3:1.0"); a hidraw node's is found in sysfs.
    if (spec.path.rfind("usb:", 0) == 0)
      link.identity_ = usb_port_identity(spec.path.substr(4, spec.path.find(':', 4) - 4));
    else
      link.identity_ = device_usb_identity(spec.path, "hidraw");
  } else if (spec.protocol == Protocol::kSuit && spec.usb) {
    auto ctx = UsbContext::create();
    if (!ctx) return ctx.error();
    auto u = UsbBulkDevice::open(*ctx, kSuitHubVendorId, kSuitHubProductId, spec.path);
    if (!u) return u.error();
    link.usb_ctx_.emplace(std::move(*ctx));
    link.usb_.emplace(std::move(*u));
    link.identity_ = usb_port_identity(spec.path);
  } else {
    SerialSettings ss;
    ss.baud = spec.baud;
    ss.flush_input = true;  // stale bytes from before (re)connection are not fresh samples
    auto s = SerialPort::open(spec.path, ss);
    if (!s) return s.error();
    link.serial_.emplace(std::move(*s));
    link.identity_ = tty_usb_identity(spec.path);
  }
  return link;
}

Result<std::size_t> Link::read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) {
  if (serial_) return serial_->read(out, timeout);
  if (hid_) return hid_->read(out, timeout);
  if (usb_) return usb_->read(out, timeout);
  return Error{Errc::kInvalidArgument, 0, "not open"};
}

Result<std::size_t> Link::write(std::span<const std::uint8_t> bytes,
                                std::chrono::milliseconds timeout) {
  if (serial_) return serial_->write(bytes, timeout);
  if (usb_) return usb_->write(bytes, timeout);
  return Error{Errc::kNotSupported, 0, "this link takes no writes"};
}

void Link::close() {
  serial_.reset();
  hid_.reset();
  usb_.reset();
  usb_ctx_.reset();
}

}  // namespace takens::drivers
