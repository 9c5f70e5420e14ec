// SPDX-License-Identifier: Apache-2.0
// USB through libusb-1.0: enumeration of the devices IMUs come through, identified by vendor and
// product id (FTDI, CP210x, CH340 serial adapters, Xsens devices, the Takens suit hub), and
// hot-plug notifications where the platform supports them.
//
// Cost: enumeration allocates and makes system calls; identify() is a table look-up. UsbContext
// and HotplugRegistration are movable, not copyable, and released by their destructors; a
// registration keeps the libusb context alive, so either may be destroyed first. Hot-plug
// callbacks run inside UsbContext::handle_events(), on the caller's thread.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "takens/drivers/io/error.hpp"

struct libusb_context;
struct libusb_device_handle;

namespace takens::drivers {

enum class UsbKind {
  kUnknown,
  kFtdiSerial,     // 0403:6001 6010 6014 6015
  kCp210xSerial,   // 10c4:ea60
  kCh340Serial,    // 1a86:7523
  kXsens,          // 2639:xxxx (MTi, MTw Awinda dongle/station)
  kTakensSuitHub,  // 1209:7a4b (pid.codes test range, until the hub has its own ids)
};

inline constexpr std::uint16_t kSuitHubVendorId = 0x1209;
inline constexpr std::uint16_t kSuitHubProductId = 0x7A4B;

UsbKind identify_usb(std::uint16_t vid, std::uint16_t pid);
std::string_view to_string(UsbKind k);

struct UsbDeviceInfo {
  std::uint8_t bus = 0, address = 0;
  std::string port_path;  // "1-2.3": bus, then the port numbers, as in sysfs
  std::uint16_t vendor_id = 0, product_id = 0;
  UsbKind kind = UsbKind::kUnknown;
};

class UsbContext;

class HotplugRegistration {
 public:
  HotplugRegistration(HotplugRegistration&& o) noexcept;
  HotplugRegistration& operator=(HotplugRegistration&& o) noexcept;
  HotplugRegistration(const HotplugRegistration&) = delete;
  HotplugRegistration& operator=(const HotplugRegistration&) = delete;
  ~HotplugRegistration();

 private:
  friend class UsbContext;
  struct State;
  HotplugRegistration(std::shared_ptr<libusb_context> ctx, std::unique_ptr<State> s);
  void release();
  std::shared_ptr<libusb_context> ctx_;
  std::unique_ptr<State> state_;
};

class UsbContext {
 public:
  static Result<UsbContext> create();
  UsbContext(UsbContext&&) noexcept = default;
  UsbContext& operator=(UsbContext&&) noexcept = default;
  UsbContext(const UsbContext&) = delete;
  UsbContext& operator=(const UsbContext&) = delete;
  ~UsbContext() = default;

  Result<std::vector<UsbDeviceInfo>> list_devices() const;
  // Only the devices identify_usb() knows.
  Result<std::vector<UsbDeviceInfo>> list_imu_adapters() const;

  bool has_hotplug() const;
  using HotplugCallback = std::function<void(const UsbDeviceInfo&, bool arrived)>;
  // Calls `cb` for every arrival/departure of a device identify_usb() knows (and, with
  // enumerate_existing, once for each one already there). Errc::kNotSupported without hot-plug.
  Result<HotplugRegistration> on_hotplug(HotplugCallback cb, bool enumerate_existing = false);
  // Processes pending events (hot-plug callbacks) for up to `timeout`.
  Outcome handle_events(std::chrono::milliseconds timeout);

  libusb_context* native() const { return ctx_.get(); }

 private:
  friend class UsbBulkDevice;
  friend Result<std::vector<std::uint8_t>> read_usb_hid_report_descriptor(const UsbContext&,
                                                                          std::string_view, int);
  UsbContext() = default;
  std::shared_ptr<libusb_context> ctx_;  // libusb_exit when the last holder goes
};

// The HID report descriptor of `interface` of the USB device at `port_path` ("1-3"), through a
// GET_DESCRIPTOR(Report) control request on the claimed interface; nothing is detached, so a
// kernel driver (or another program) holding the interface gives Errc::kBusy. The length asked
// for is the HID class descriptor's wDescriptorLength (4096 when the interface has none).
Result<std::vector<std::uint8_t>> read_usb_hid_report_descriptor(const UsbContext& ctx,
                                                                 std::string_view port_path,
                                                                 int interface);

// A vendor-specific bulk interface, such as the suit hub's (docs/suit-protocol.md): the first
// bulk IN and bulk OUT endpoints of `interface`, read and written as a byte stream.
class UsbBulkDevice {
 public:
  // The first device with vid:pid (and, if given, at port path "1-2.3"); claims the interface,
  // detaching a kernel driver if one has it.
  static Result<UsbBulkDevice> open(const UsbContext& ctx, std::uint16_t vid, std::uint16_t pid,
                                    std::string_view port_path = {}, int interface = 0);
  UsbBulkDevice(UsbBulkDevice&& o) noexcept;
  UsbBulkDevice& operator=(UsbBulkDevice&& o) noexcept;
  UsbBulkDevice(const UsbBulkDevice&) = delete;
  UsbBulkDevice& operator=(const UsbBulkDevice&) = delete;
  ~UsbBulkDevice();

  // Bytes received within `timeout` (0 when none came); Errc::kDisconnected when it went away.
  Result<std::size_t> read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout);
  Result<std::size_t> write(std::span<const std::uint8_t> bytes, std::chrono::milliseconds timeout);
  void close();
  std::uint8_t endpoint_in() const { return ep_in_; }
  std::uint8_t endpoint_out() const { return ep_out_; }

 private:
  UsbBulkDevice() = default;
  std::shared_ptr<libusb_context> ctx_;
  libusb_device_handle* handle_ = nullptr;
  int interface_ = 0;
  std::uint8_t ep_in_ = 0, ep_out_ = 0;
};

}  // namespace takens::drivers
