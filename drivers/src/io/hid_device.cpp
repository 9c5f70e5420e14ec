// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/io/hid_device.hpp"

#include <dirent.h>
#include <dlfcn.h>
#include <fcntl.h>
#include <hidapi/hidapi.h>
#include <linux/hidraw.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cwchar>
#include <fstream>
#include <iterator>
#include <mutex>
#include <utility>

#include "takens/drivers/io/usb.hpp"

namespace takens::drivers {

namespace {

std::string basename_of(const std::string& p) {
  const auto slash = p.rfind('/');
  return slash == std::string::npos ? p : p.substr(slash + 1);
}

std::string narrow(const wchar_t* w) {
  std::string s;
  if (!w) return s;
  for (; *w; ++w) s += (*w >= 0x20 && *w < 0x7F) ? static_cast<char>(*w) : '?';
  return s;
}

// One hidapi backend, loaded at run time (see the header: the two cannot share a link map).
struct Hidapi {
  const char* soname = nullptr;
  const char* package = nullptr;
  void* lib = nullptr;
  std::string load_error;
  int init_rc = 0;
  int (*init)() = nullptr;
  hid_device_info* (*enumerate)(unsigned short, unsigned short) = nullptr;
  void (*free_enumeration)(hid_device_info*) = nullptr;
  hid_device* (*open_path)(const char*) = nullptr;
  int (*read_timeout)(hid_device*, unsigned char*, size_t, int) = nullptr;
  void (*close)(hid_device*) = nullptr;
  const wchar_t* (*error)(hid_device*) = nullptr;
};

template <typename F>
bool bind(Hidapi& h, F& fn, const char* name) {
  fn = reinterpret_cast<F>(dlsym(h.lib, name));
  if (!fn) h.load_error = std::string(h.soname) + ": no symbol " + name;
  return fn != nullptr;
}

void load(Hidapi& h) {
  // RTLD_LOCAL: the library's own calls (hid_enumerate -> hid_init, hid_read -> hid_read_timeout)
  // bind inside it, not to the other backend's functions of the same names.
  h.lib = dlopen(h.soname, RTLD_NOW | RTLD_LOCAL);
  if (!h.lib) {
    const char* e = dlerror();
    h.load_error = std::string("cannot load ") + h.soname + " (Debian package " + h.package +
                   "): " + (e ? e : "dlopen failed");
    return;
  }
  if (!bind(h, h.init, "hid_init") || !bind(h, h.enumerate, "hid_enumerate") ||
      !bind(h, h.free_enumeration, "hid_free_enumeration") ||
      !bind(h, h.open_path, "hid_open_path") || !bind(h, h.read_timeout, "hid_read_timeout") ||
      !bind(h, h.close, "hid_close") || !bind(h, h.error, "hid_error")) {
    dlclose(h.lib);
    h.lib = nullptr;
    return;
  }
  h.init_rc = h.init();
}

// Loaded once per process and never unloaded (hidapi's libusb backend keeps a thread per open
// device and a libusb context).
Result<const Hidapi*> hidapi(HidBackend b) {
  static Hidapi backends[2];
  static std::once_flag once[2];
  const int i = b == HidBackend::kHidraw ? 0 : 1;
  Hidapi& h = backends[i];
  std::call_once(once[i], [&h, i] {
    h.soname = i == 0 ? "libhidapi-hidraw.so.0" : "libhidapi-libusb.so.0";
    h.package = i == 0 ? "libhidapi-hidraw0" : "libhidapi-libusb0";
    // Another file instead (tests of a missing library; a hidapi built elsewhere).
    if (const char* o = std::getenv(i == 0 ? "TAKENS_HIDAPI_HIDRAW" : "TAKENS_HIDAPI_LIBUSB");
        o && *o)
      h.soname = o;
    load(h);
  });
  if (!h.lib) return Error{Errc::kNotSupported, 0, h.load_error};
  if (h.init_rc != 0) {
    const wchar_t* m = h.error(nullptr);
    return error_from_hid(m ? m : L"", std::string("hid_init (") + h.soname + ")");
  }
  return &h;
}

bool is_usb_path(const std::string& path) {
  return path.rfind("usb:", 0) == 0;
}

// "1-3:1.0" -> port "1-3", interface 0; "1-3" -> port "1-3", interface -1 (any).
bool split_usb_path(const std::string& p, std::string& port, int& interface) {
  const auto colon = p.find(':');
  port = p.substr(0, colon);
  interface = -1;
  if (port.empty() || port.find('-') == std::string::npos ||
      port.find_first_not_of("0123456789-.") != std::string::npos)
    return false;
  if (colon == std::string::npos) return true;
  const std::string ci = p.substr(colon + 1);
  const auto dot = ci.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 >= ci.size() ||
      ci.find_first_not_of("0123456789.") != std::string::npos || ci.find('.', dot + 1) != ci.npos)
    return false;
  if (dot > 3 || ci.size() - dot - 1 > 3) return false;  // each 0..255
  interface = std::stoi(ci.substr(dot + 1));
  return interface <= 255 && std::stoi(ci.substr(0, dot)) <= 255;
}

// The HID devices (0003:VID:PID.NNNN) the kernel made under a USB interface's sysfs directory.
std::vector<std::string> hid_children(const std::string& usb_interface_dir) {
  std::vector<std::string> out;
  DIR* d = opendir(usb_interface_dir.c_str());
  if (!d) return out;
  while (const dirent* e = readdir(d)) {
    const std::string n = e->d_name;
    if (n.size() > 5 && n.compare(0, 5, "0003:") == 0) out.push_back(usb_interface_dir + "/" + n);
  }
  closedir(d);
  return out;
}

bool has_hidraw_node(const std::string& usb_interface_dir) {
  for (const auto& h : hid_children(usb_interface_dir)) {
    DIR* d = opendir((h + "/hidraw").c_str());
    if (!d) continue;
    bool any = false;
    while (const dirent* e = readdir(d))
      any = any || std::string(e->d_name).rfind("hidraw", 0) == 0;
    closedir(d);
    if (any) return true;
  }
  return false;
}

std::vector<std::uint8_t> read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return {};
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(f)),
                                   std::istreambuf_iterator<char>());
}

Result<std::vector<std::uint8_t>> usb_report_descriptor(const std::string& usb_path) {
  std::string port;
  int interface = -1;
  if (!split_usb_path(usb_path, port, interface) || interface < 0)
    return Error{Errc::kInvalidArgument, 0,
                 "HID device 'usb:" + usb_path + "': expected usb:BUS-PORT[.PORT...]:CONFIG.IFACE"};
  // A kernel HID driver bound to the interface (hid-sensor-hub, without a hidraw node) keeps a
  // copy in sysfs.
  const std::string dir = "/sys/bus/usb/devices/" + usb_path;
  for (const auto& h : hid_children(dir))
    if (auto d = read_file(h + "/report_descriptor"); !d.empty()) return d;
  auto ctx = UsbContext::create();
  if (!ctx) return ctx.error();
  return read_usb_hid_report_descriptor(*ctx, port, interface);
}

bool is_accelerometer(const std::vector<std::uint8_t>& desc) {
  hid::ReportLayout layout;
  hid::AccelerometerLayout accel;
  return hid::parse_report_descriptor(desc, layout).status == hid::ParseStatus::kOk &&
         hid::find_accelerometer(layout, accel) == hid::FindStatus::kOk;
}

// hidapi's libusb path of the first HID interface at `port` ("1-3" -> "1-3:1.0").
Result<std::string> resolve_usb_port(const Hidapi& api, const std::string& port) {
  hid_device_info* list = api.enumerate(0, 0);
  std::string found;
  for (hid_device_info* d = list; d && found.empty(); d = d->next) {
    const std::string p = d->path ? d->path : "";
    if (p.rfind(port + ":", 0) == 0) found = p;
  }
  api.free_enumeration(list);
  if (found.empty())
    return Error{Errc::kNotFound, 0, "open HID usb:" + port + ": no USB HID interface there"};
  return found;
}

}  // namespace

Outcome hid_backend_available(HidBackend backend) {
  auto h = hidapi(backend);
  if (!h) return h.error();
  return Ok{};
}

Result<std::vector<std::uint8_t>> read_report_descriptor(const std::string& path) {
  if (is_usb_path(path)) return usb_report_descriptor(path.substr(4));
  // sysfs
  if (auto d = read_file("/sys/class/hidraw/" + basename_of(path) + "/device/report_descriptor");
      !d.empty())
    return d;
  // ioctl
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return error_from_errno(errno, "open " + path);
  int size = 0;
  if (ioctl(fd, HIDIOCGRDESCSIZE, &size) < 0) {
    Error e = error_from_errno(errno, "HIDIOCGRDESCSIZE " + path);
    ::close(fd);
    return e;
  }
  hidraw_report_descriptor rd{};
  rd.size = static_cast<__u32>(size < 0                         ? 0
                               : size > HID_MAX_DESCRIPTOR_SIZE ? HID_MAX_DESCRIPTOR_SIZE
                                                                : size);
  if (ioctl(fd, HIDIOCGRDESC, &rd) < 0) {
    Error e = error_from_errno(errno, "HIDIOCGRDESC " + path);
    ::close(fd);
    return e;
  }
  ::close(fd);
  return std::vector<std::uint8_t>(rd.value, rd.value + rd.size);
}

Result<std::vector<HidDeviceInfo>> list_hid_devices(HidBackend backend) {
  auto api = hidapi(backend);
  if (!api) return api.error();
  hid_device_info* list = (*api)->enumerate(0, 0);
  std::vector<HidDeviceInfo> out;
  for (hid_device_info* d = list; d; d = d->next) {
    HidDeviceInfo info;
    info.backend = backend;
    const std::string p = d->path ? d->path : "";
    if (backend == HidBackend::kLibusb) {
      // Listed once: as hidraw when the kernel made a node for it.
      if (has_hidraw_node("/sys/bus/usb/devices/" + p)) continue;
      info.path = "usb:" + p;
    } else {
      info.path = p;
    }
    info.vendor_id = d->vendor_id;
    info.product_id = d->product_id;
    info.product = narrow(d->product_string);
    if (info.product.empty() && backend == HidBackend::kLibusb) {  // strings unreadable: sysfs
      const auto v = read_file("/sys/bus/usb/devices/" + p.substr(0, p.find(':')) + "/product");
      info.product.assign(v.begin(), v.end());
      while (!info.product.empty() && (info.product.back() == '\n' || info.product.back() == 0))
        info.product.pop_back();
    }
    info.usage_page = d->usage_page;
    info.usage = d->usage;
    if (auto desc = read_report_descriptor(info.path)) info.accelerometer = is_accelerometer(*desc);
    out.push_back(std::move(info));
  }
  (*api)->free_enumeration(list);
  return out;
}

Result<std::vector<HidDeviceInfo>> list_hid_devices() {
  auto raw = list_hid_devices(HidBackend::kHidraw);
  auto usb = list_hid_devices(HidBackend::kLibusb);
  if (!raw && !usb) return raw.error();
  std::vector<HidDeviceInfo> out;
  if (raw) out = std::move(*raw);
  if (usb) out.insert(out.end(), usb->begin(), usb->end());
  return out;
}

Result<HidDevice> HidDevice::open(const std::string& path) {
  const HidBackend backend = is_usb_path(path) ? HidBackend::kLibusb : HidBackend::kHidraw;
  auto api = hidapi(backend);
  if (!api) {
    Error e = api.error();
    e.message = "open HID " + path + ": " + e.message;
    return e;
  }
  std::string native = path;
  if (backend == HidBackend::kLibusb) {
    std::string port;
    int interface = -1;
    if (!split_usb_path(path.substr(4), port, interface))
      return Error{Errc::kInvalidArgument, 0,
                   "open HID " + path +
                       ": expected usb:BUS-PORT[.PORT...][:CONFIG.IFACE], e.g. usb:1-3:1.0"};
    if (interface < 0) {
      auto full = resolve_usb_port(**api, port);
      if (!full) return full.error();
      native = *full;
    } else {
      native = path.substr(4);
    }
  }
  HidDevice dev;
  dev.path_ = path;
  dev.backend_ = backend;
  dev.api_ = *api;
  // The descriptor first: through libusb it needs the interface, which hidapi then claims.
  auto desc = read_report_descriptor(backend == HidBackend::kLibusb ? "usb:" + native : path);
  if (!desc) return desc.error();
  dev.descriptor_ = std::move(*desc);
  dev.dev_ = (*api)->open_path(native.c_str());
  if (!dev.dev_) {
    if (backend == HidBackend::kLibusb)  // hidapi-libusb 0.13 keeps no error text
      return Error{Errc::kIo, 0,
                   "open HID " + path +
                       ": hidapi (libusb) could not open it or claim its interface (permissions "
                       "of /dev/bus/usb, or another program has it)"};
    const wchar_t* m = (*api)->error(nullptr);
    return error_from_hid(m ? m : L"", "open " + path);
  }
  return dev;
}

HidDevice::HidDevice(HidDevice&& o) noexcept
    : dev_(std::exchange(o.dev_, nullptr)),
      backend_(o.backend_),
      api_(o.api_),
      path_(std::move(o.path_)),
      descriptor_(std::move(o.descriptor_)) {}

HidDevice& HidDevice::operator=(HidDevice&& o) noexcept {
  if (this != &o) {
    close();
    dev_ = std::exchange(o.dev_, nullptr);
    backend_ = o.backend_;
    api_ = o.api_;
    path_ = std::move(o.path_);
    descriptor_ = std::move(o.descriptor_);
  }
  return *this;
}

HidDevice::~HidDevice() {
  close();
}

void HidDevice::close() {
  if (dev_) {
    static_cast<const Hidapi*>(api_)->close(dev_);
    dev_ = nullptr;
  }
}

Result<std::size_t> HidDevice::read(std::span<std::uint8_t> out,
                                    std::chrono::milliseconds timeout) {
  if (!dev_) return Error{Errc::kInvalidArgument, 0, "read " + path_ + ": device is closed"};
  const auto* api = static_cast<const Hidapi*>(api_);
  const int ms = timeout.count() < 0 ? -1 : static_cast<int>(timeout.count());
  const int n = api->read_timeout(dev_, out.data(), out.size(), ms);
  if (n < 0) {
    if (backend_ == HidBackend::kLibusb)  // its reader thread stopped: the device went away
      return Error{Errc::kDisconnected, 0, "read " + path_ + ": the USB HID device went away"};
    const wchar_t* m = api->error(dev_);
    Error e = error_from_hid(m ? m : L"", "read " + path_);
    if (e.code == Errc::kIo) e.code = Errc::kDisconnected;
    return e;
  }
  return static_cast<std::size_t>(n);
}

}  // namespace takens::drivers
