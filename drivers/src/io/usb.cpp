// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/io/usb.hpp"

#include <libusb.h>
#include <sys/time.h>

#include <cstdio>
#include <utility>

namespace takens::drivers {

UsbKind identify_usb(std::uint16_t vid, std::uint16_t pid) {
  switch (vid) {
    case 0x0403:
      return (pid == 0x6001 || pid == 0x6010 || pid == 0x6014 || pid == 0x6015)
                 ? UsbKind::kFtdiSerial
                 : UsbKind::kUnknown;
    case 0x10C4:
      return pid == 0xEA60 ? UsbKind::kCp210xSerial : UsbKind::kUnknown;
    case 0x1A86:
      return pid == 0x7523 ? UsbKind::kCh340Serial : UsbKind::kUnknown;
    case 0x2639:
      return UsbKind::kXsens;
    case kSuitHubVendorId:
      return pid == kSuitHubProductId ? UsbKind::kTakensSuitHub : UsbKind::kUnknown;
    default:
      return UsbKind::kUnknown;
  }
}

std::string_view to_string(UsbKind k) {
  switch (k) {
    case UsbKind::kFtdiSerial:
      return "FTDI serial adapter";
    case UsbKind::kCp210xSerial:
      return "CP210x serial adapter";
    case UsbKind::kCh340Serial:
      return "CH340 serial adapter";
    case UsbKind::kXsens:
      return "Xsens device";
    case UsbKind::kTakensSuitHub:
      return "Takens suit hub";
    case UsbKind::kUnknown:
      break;
  }
  return "unknown";
}

namespace {

bool describe(libusb_device* dev, UsbDeviceInfo& info) {
  libusb_device_descriptor d{};
  if (libusb_get_device_descriptor(dev, &d) != LIBUSB_SUCCESS) return false;
  info.bus = libusb_get_bus_number(dev);
  info.address = libusb_get_device_address(dev);
  info.vendor_id = d.idVendor;
  info.product_id = d.idProduct;
  info.kind = identify_usb(d.idVendor, d.idProduct);
  std::uint8_t ports[8];
  const int n = libusb_get_port_numbers(dev, ports, sizeof ports);
  info.port_path = std::to_string(info.bus);
  for (int i = 0; i < n; ++i) {
    info.port_path.push_back(i == 0 ? '-' : '.');
    info.port_path.append(std::to_string(ports[i]));
  }
  return true;
}

}  // namespace

struct HotplugRegistration::State {
  UsbContext::HotplugCallback cb;
  libusb_hotplug_callback_handle handle = 0;
};

HotplugRegistration::HotplugRegistration(std::shared_ptr<libusb_context> ctx,
                                         std::unique_ptr<State> s)
    : ctx_(std::move(ctx)), state_(std::move(s)) {}
HotplugRegistration::HotplugRegistration(HotplugRegistration&& o) noexcept
    : ctx_(std::move(o.ctx_)), state_(std::move(o.state_)) {}
HotplugRegistration& HotplugRegistration::operator=(HotplugRegistration&& o) noexcept {
  if (this != &o) {
    release();
    ctx_ = std::move(o.ctx_);
    state_ = std::move(o.state_);
  }
  return *this;
}
HotplugRegistration::~HotplugRegistration() {
  release();
}
void HotplugRegistration::release() {
  if (ctx_ && state_) libusb_hotplug_deregister_callback(ctx_.get(), state_->handle);
  ctx_.reset();
  state_.reset();
}

Result<UsbContext> UsbContext::create() {
  libusb_context* raw = nullptr;
  if (int r = libusb_init(&raw); r != LIBUSB_SUCCESS) return error_from_libusb(r, "libusb_init");
  UsbContext c;
  c.ctx_ = std::shared_ptr<libusb_context>(raw, [](libusb_context* p) { libusb_exit(p); });
  return c;
}

Result<std::vector<UsbDeviceInfo>> UsbContext::list_devices() const {
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx_.get(), &list);
  if (n < 0) return error_from_libusb(static_cast<int>(n), "libusb_get_device_list");
  std::vector<UsbDeviceInfo> out;
  for (ssize_t i = 0; i < n; ++i) {
    UsbDeviceInfo info;
    if (describe(list[i], info)) out.push_back(std::move(info));
  }
  libusb_free_device_list(list, 1);
  return out;
}

Result<std::vector<UsbDeviceInfo>> UsbContext::list_imu_adapters() const {
  auto all = list_devices();
  if (!all) return all.error();
  std::vector<UsbDeviceInfo> out;
  for (auto& d : *all)
    if (d.kind != UsbKind::kUnknown) out.push_back(d);
  return out;
}

bool UsbContext::has_hotplug() const {
  return libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) != 0;
}

namespace {
int LIBUSB_CALL hotplug_trampoline(libusb_context*, libusb_device* dev, libusb_hotplug_event ev,
                                   void* user) {
  auto* cb = static_cast<UsbContext::HotplugCallback*>(user);
  UsbDeviceInfo info;
  if (describe(dev, info) && info.kind != UsbKind::kUnknown)
    (*cb)(info, ev == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED);
  return 0;  // stay registered
}
}  // namespace

Result<HotplugRegistration> UsbContext::on_hotplug(HotplugCallback cb, bool enumerate_existing) {
  if (!has_hotplug())
    return Error{Errc::kNotSupported, LIBUSB_ERROR_NOT_SUPPORTED,
                 "hot-plug: not supported by libusb on this platform"};
  auto state = std::make_unique<HotplugRegistration::State>();
  state->cb = std::move(cb);
  const int flags = enumerate_existing ? LIBUSB_HOTPLUG_ENUMERATE : 0;
  const int r = libusb_hotplug_register_callback(
      ctx_.get(),
      static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                        LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
      static_cast<libusb_hotplug_flag>(flags), LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
      LIBUSB_HOTPLUG_MATCH_ANY, hotplug_trampoline, &state->cb, &state->handle);
  if (r != LIBUSB_SUCCESS) return error_from_libusb(r, "libusb_hotplug_register_callback");
  return HotplugRegistration(ctx_, std::move(state));
}

Outcome UsbContext::handle_events(std::chrono::milliseconds timeout) {
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(timeout.count() / 1000);
  tv.tv_usec = static_cast<suseconds_t>((timeout.count() % 1000) * 1000);
  if (int r = libusb_handle_events_timeout_completed(ctx_.get(), &tv, nullptr); r != LIBUSB_SUCCESS)
    return error_from_libusb(r, "libusb_handle_events");
  return Ok{};
}

// --- HID report descriptor over a control request -----------------------------------------

namespace {
// The device at `port_path`, referenced (nullptr when absent).
libusb_device* find_by_port(libusb_context* ctx, std::string_view port_path) {
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  if (n < 0) return nullptr;
  libusb_device* found = nullptr;
  for (ssize_t i = 0; i < n && !found; ++i) {
    UsbDeviceInfo info;
    if (describe(list[i], info) && info.port_path == port_path) found = libusb_ref_device(list[i]);
  }
  libusb_free_device_list(list, 1);
  return found;
}
}  // namespace

Result<std::vector<std::uint8_t>> read_usb_hid_report_descriptor(const UsbContext& ctx,
                                                                 std::string_view port_path,
                                                                 int interface) {
  const std::string what =
      "HID report descriptor of USB " + std::string(port_path) + ":" + std::to_string(interface);
  libusb_device* dev = find_by_port(ctx.ctx_.get(), port_path);
  if (!dev) return Error{Errc::kNotFound, LIBUSB_ERROR_NOT_FOUND, what + ": no such device"};
  // wDescriptorLength of the report descriptor, from the HID descriptor (type 0x21) that follows
  // the interface descriptor.
  int length = 4096;
  bool is_hid = false;
  libusb_config_descriptor* cfg = nullptr;
  int r = libusb_get_active_config_descriptor(dev, &cfg);
  if (r == LIBUSB_SUCCESS) {
    for (int i = 0; i < cfg->bNumInterfaces; ++i) {
      const libusb_interface& itf = cfg->interface[i];
      if (itf.num_altsetting < 1 || itf.altsetting[0].bInterfaceNumber != interface) continue;
      const libusb_interface_descriptor& alt = itf.altsetting[0];
      is_hid = alt.bInterfaceClass == LIBUSB_CLASS_HID;
      const unsigned char* x = alt.extra;
      for (int at = 0; x && at + 2 <= alt.extra_length && x[at] >= 2; at += x[at]) {
        if (x[at + 1] != 0x21 || at + 9 > alt.extra_length || x[at] < 9) continue;
        const int count = x[at + 5];
        for (int k = 0; k < count && at + 9 + 3 * k <= alt.extra_length && 9 + 3 * k <= x[at]; ++k)
          if (x[at + 6 + 3 * k] == 0x22) length = x[at + 7 + 3 * k] | (x[at + 8 + 3 * k] << 8);
      }
    }
    libusb_free_config_descriptor(cfg);
  }
  if (r != LIBUSB_SUCCESS) {
    libusb_unref_device(dev);
    return error_from_libusb(r, what + ": config descriptor");
  }
  if (!is_hid) {
    libusb_unref_device(dev);
    return Error{Errc::kNotFound, 0, what + ": not a HID interface"};
  }
  if (length <= 0) length = 4096;
  libusb_device_handle* h = nullptr;
  r = libusb_open(dev, &h);
  libusb_unref_device(dev);
  if (r != LIBUSB_SUCCESS) return error_from_libusb(r, what + ": open");
  r = libusb_claim_interface(h, interface);
  if (r != LIBUSB_SUCCESS) {
    libusb_close(h);
    return error_from_libusb(r, what + ": claim interface (a kernel driver may hold it)");
  }
  std::vector<std::uint8_t> d(static_cast<std::size_t>(length));
  r = libusb_control_transfer(
      h, 0x81 /* IN | standard | interface */, LIBUSB_REQUEST_GET_DESCRIPTOR, 0x2200,
      static_cast<std::uint16_t>(interface), d.data(), static_cast<std::uint16_t>(d.size()), 1000);
  libusb_release_interface(h, interface);
  libusb_close(h);
  if (r < 0) return error_from_libusb(r, what + ": GET_DESCRIPTOR");
  if (r == 0) return Error{Errc::kProtocol, 0, what + ": empty"};
  d.resize(static_cast<std::size_t>(r));
  return d;
}

// --- bulk device ---------------------------------------------------------------------------

Result<UsbBulkDevice> UsbBulkDevice::open(const UsbContext& ctx, std::uint16_t vid,
                                          std::uint16_t pid, std::string_view port_path,
                                          int interface) {
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx.ctx_.get(), &list);
  if (n < 0) return error_from_libusb(static_cast<int>(n), "libusb_get_device_list");
  libusb_device* found = nullptr;
  for (ssize_t i = 0; i < n && !found; ++i) {
    UsbDeviceInfo info;
    if (describe(list[i], info) && info.vendor_id == vid && info.product_id == pid &&
        (port_path.empty() || info.port_path == port_path))
      found = libusb_ref_device(list[i]);
  }
  libusb_free_device_list(list, 1);
  char what[64];
  std::snprintf(what, sizeof what, "open USB %04x:%04x", vid, pid);
  if (!found)
    return Error{Errc::kNotFound, LIBUSB_ERROR_NOT_FOUND, std::string(what) + ": no such device"};

  UsbBulkDevice d;
  d.ctx_ = ctx.ctx_;
  d.interface_ = interface;
  libusb_config_descriptor* cfg = nullptr;
  int r = libusb_get_active_config_descriptor(found, &cfg);
  if (r == LIBUSB_SUCCESS) {
    for (int i = 0; i < cfg->bNumInterfaces; ++i) {
      const libusb_interface& itf = cfg->interface[i];
      if (itf.num_altsetting < 1 || itf.altsetting[0].bInterfaceNumber != interface) continue;
      const libusb_interface_descriptor& alt = itf.altsetting[0];
      for (int e = 0; e < alt.bNumEndpoints; ++e) {
        const libusb_endpoint_descriptor& ep = alt.endpoint[e];
        if ((ep.bmAttributes & 0x3) != LIBUSB_TRANSFER_TYPE_BULK) continue;
        if ((ep.bEndpointAddress & LIBUSB_ENDPOINT_IN) != 0) {
          if (!d.ep_in_) d.ep_in_ = ep.bEndpointAddress;
        } else if (!d.ep_out_) {
          d.ep_out_ = ep.bEndpointAddress;
        }
      }
    }
    libusb_free_config_descriptor(cfg);
  }
  if (r != LIBUSB_SUCCESS) {
    libusb_unref_device(found);
    return error_from_libusb(r, std::string(what) + ": config descriptor");
  }
  if (!d.ep_in_) {
    libusb_unref_device(found);
    return Error{Errc::kProtocol, 0, std::string(what) + ": interface has no bulk IN endpoint"};
  }
  r = libusb_open(found, &d.handle_);
  libusb_unref_device(found);
  if (r != LIBUSB_SUCCESS) {
    d.handle_ = nullptr;
    return error_from_libusb(r, what);
  }
  libusb_set_auto_detach_kernel_driver(d.handle_, 1);
  r = libusb_claim_interface(d.handle_, interface);
  if (r != LIBUSB_SUCCESS) {
    libusb_close(d.handle_);
    d.handle_ = nullptr;
    return error_from_libusb(r, std::string(what) + ": claim interface");
  }
  return d;
}

UsbBulkDevice::UsbBulkDevice(UsbBulkDevice&& o) noexcept
    : ctx_(std::move(o.ctx_)),
      handle_(std::exchange(o.handle_, nullptr)),
      interface_(o.interface_),
      ep_in_(o.ep_in_),
      ep_out_(o.ep_out_) {}

UsbBulkDevice& UsbBulkDevice::operator=(UsbBulkDevice&& o) noexcept {
  if (this != &o) {
    close();
    ctx_ = std::move(o.ctx_);
    handle_ = std::exchange(o.handle_, nullptr);
    interface_ = o.interface_;
    ep_in_ = o.ep_in_;
    ep_out_ = o.ep_out_;
  }
  return *this;
}

UsbBulkDevice::~UsbBulkDevice() {
  close();
}

void UsbBulkDevice::close() {
  if (handle_) {
    libusb_release_interface(handle_, interface_);
    libusb_close(handle_);
    handle_ = nullptr;
  }
  ctx_.reset();
}

Result<std::size_t> UsbBulkDevice::read(std::span<std::uint8_t> out,
                                        std::chrono::milliseconds timeout) {
  if (!handle_) return Error{Errc::kInvalidArgument, 0, "bulk read: device is closed"};
  int got = 0;
  const int r = libusb_bulk_transfer(handle_, ep_in_, out.data(), static_cast<int>(out.size()),
                                     &got, static_cast<unsigned>(timeout.count()));
  if (r == LIBUSB_SUCCESS || r == LIBUSB_ERROR_TIMEOUT) return static_cast<std::size_t>(got);
  return error_from_libusb(r, "bulk read");
}

Result<std::size_t> UsbBulkDevice::write(std::span<const std::uint8_t> bytes,
                                         std::chrono::milliseconds timeout) {
  if (!handle_ || !ep_out_) return Error{Errc::kInvalidArgument, 0, "bulk write: no OUT endpoint"};
  int sent = 0;
  // libusb takes a non-const buffer but does not write to an OUT transfer's data.
  const int r = libusb_bulk_transfer(handle_, ep_out_, const_cast<std::uint8_t*>(bytes.data()),
                                     static_cast<int>(bytes.size()), &sent,
                                     static_cast<unsigned>(timeout.count()));
  if (r == LIBUSB_SUCCESS || (r == LIBUSB_ERROR_TIMEOUT && sent > 0))
    return static_cast<std::size_t>(sent);
  return error_from_libusb(r, "bulk write");
}

}  // namespace takens::drivers
