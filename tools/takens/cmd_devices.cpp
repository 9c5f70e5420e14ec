// SPDX-License-Identifier: Apache-2.0
// takens devices: the serial ports, HID accelerometers and suit hubs of this machine (and the
// running fake devices), each with the spec that addresses it in `record` and `anticipate`.
//
// The protocol of a serial port is a guess from its USB ids: an Xsens id is Xbus, the suit hub's
// id is the suit protocol, any other adapter (FTDI, CP210x, CH340, ...) is taken as WitMotion;
// nothing is written to a port to find out. Baud rates are the protocols' usual ones. HID
// accelerometers come from both hidapi backends (hidraw nodes; USB HID interfaces with no hidraw
// node through libusb), suit hubs on USB from libusb enumeration (spec suit:usb:B-P).
#include "commands.hpp"
#include "takens/drivers/spec.hpp"

#include "takens/drivers/io/hid_device.hpp"
#include "takens/drivers/io/serial.hpp"
#include "takens/drivers/io/usb.hpp"

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace takens::cli {
namespace {

namespace td = takens::drivers;
namespace fs = std::filesystem;

struct Entry {
  std::string kind;  // serial, hid, usb, fake
  std::string spec;
  std::string path;
  std::string usb_id;  // "0403:6001"
  std::string description;
};

std::string hex4(std::uint16_t v) {
  std::ostringstream s;
  s << std::hex << std::setw(4) << std::setfill('0') << v;
  return s.str();
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\')
      o += '\\', o += c;
    else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else
      o += c;
  }
  return o + "\"";
}

fs::path runtime_dir() {
  if (const char* d = std::getenv("TAKENS_RUNTIME_DIR"); d && *d) return d;
  if (const char* d = std::getenv("XDG_RUNTIME_DIR"); d && *d) return d;
  return fs::temp_directory_path();
}

std::vector<Entry> collect(std::vector<std::string>& notes) {
  std::vector<Entry> out;
  if (auto ports = td::list_serial_ports()) {
    for (const auto& p : *ports) {
      Entry e;
      e.kind = "serial";
      e.path = p.path;
      e.description = p.description;
      td::Protocol proto = td::Protocol::kWitmotion;
      if (p.usb_vid && p.usb_pid) {
        e.usb_id = hex4(*p.usb_vid) + ":" + hex4(*p.usb_pid);
        const td::UsbKind k = td::identify_usb(*p.usb_vid, *p.usb_pid);
        if (k == td::UsbKind::kXsens) proto = td::Protocol::kXbus;
        if (k == td::UsbKind::kTakensSuitHub) proto = td::Protocol::kSuit;
        if (!p.usb_serial.empty() && e.description.find(p.usb_serial) == std::string::npos)
          e.description += " (serial " + p.usb_serial + ")";
      } else if (p.path.rfind("/dev/ttyS", 0) == 0) {
        continue;  // built-in UARTs: not an IMU unless the user says so
      }
      e.spec = td::format_spec(proto, p.path, td::default_baud(proto));
      out.push_back(e);
    }
  } else {
    notes.push_back("serial ports: " + ports.error().message);
  }
  // HID accelerometers through hidapi's hidraw backend, then the USB HID interfaces without a
  // hidraw node through its libusb backend (spec hid:usb:B-P:C.I).
  for (const td::HidBackend b : {td::HidBackend::kHidraw, td::HidBackend::kLibusb}) {
    auto hid = td::list_hid_devices(b);
    if (!hid) {
      notes.push_back(std::string(b == td::HidBackend::kHidraw ? "HID (hidraw)" : "HID (libusb)") +
                      ": " + hid.error().message);
      continue;
    }
    for (const auto& h : *hid) {
      if (!h.accelerometer) continue;
      std::string what = h.product.empty() ? "HID sensor accelerometer" : h.product;
      if (b == td::HidBackend::kLibusb) what += " (USB, no hidraw node)";
      out.push_back({"hid", td::format_spec(td::Protocol::kHid, h.path, 0), h.path,
                     hex4(h.vendor_id) + ":" + hex4(h.product_id), what});
    }
  }
  if (auto ctx = td::UsbContext::create()) {
    if (auto usb = ctx->list_imu_adapters()) {
      for (const auto& u : *usb) {
        if (u.kind != td::UsbKind::kTakensSuitHub) continue;
        out.push_back({"usb", "suit:usb:" + u.port_path, "usb:" + u.port_path,
                       hex4(u.vendor_id) + ":" + hex4(u.product_id), "Takens suit hub (bulk)"});
      }
    } else {
      notes.push_back("USB: " + usb.error().message);
    }
  } else {
    notes.push_back("USB: " + ctx.error().message);
  }
  // Fake devices announce themselves in the runtime directory while they run.
  std::error_code ec;
  for (const auto& f : fs::directory_iterator(runtime_dir(), ec)) {
    const std::string name = f.path().filename().string();
    if (name.rfind("takens-fake-", 0) != 0 || f.path().extension() != ".txt") continue;
    const std::string pid_text = name.substr(12, name.size() - 12 - 4);
    const long pid = std::strtol(pid_text.c_str(), nullptr, 10);
    if (pid <= 0 || kill(static_cast<pid_t>(pid), 0) != 0) continue;  // gone (killed)
    std::ifstream in(f.path());
    for (std::string line; std::getline(in, line);) {
      const auto tab = line.find('\t');
      if (tab == std::string::npos) continue;
      Entry e;
      e.kind = "fake";
      e.spec = line.substr(0, tab);
      e.description = line.substr(tab + 1) + " (pid " + pid_text + ")";
      const auto colon = e.spec.find(':');
      e.path = e.spec.substr(colon + 1, e.spec.find_first_of("@=", colon) - colon - 1);
      out.push_back(e);
    }
  }
  return out;
}

}  // namespace

void add_devices_command(CLI::App& app) {
  auto format = std::make_shared<std::string>("table");
  CLI::App* cmd = app.add_subcommand(
      "devices", "List serial ports, HID accelerometers and suit hubs, with their specs");
  cmd->add_option("--format", *format, "table or json")
      ->check(CLI::IsMember({"table", "json"}))
      ->capture_default_str();
  cmd->callback([format] {
    std::vector<std::string> notes;
    const std::vector<Entry> entries = collect(notes);
    for (const auto& n : notes) std::cerr << "takens: " << n << "\n";
    if (*format == "json") {
      std::cout << "[";
      for (std::size_t i = 0; i < entries.size(); ++i) {
        const auto& e = entries[i];
        std::cout << (i ? ",\n " : "\n ") << "{\"kind\": " << json_string(e.kind)
                  << ", \"spec\": " << json_string(e.spec) << ", \"path\": " << json_string(e.path)
                  << ", \"usb_id\": " << json_string(e.usb_id)
                  << ", \"description\": " << json_string(e.description) << "}";
      }
      std::cout << (entries.empty() ? "]\n" : "\n]\n");
      return;
    }
    std::size_t wk = 4, ws = 4, wu = 6;
    for (const auto& e : entries) {
      wk = std::max(wk, e.kind.size());
      ws = std::max(ws, e.spec.size());
      wu = std::max(wu, e.usb_id.size());
    }
    std::cout << std::left << std::setw(static_cast<int>(wk) + 2) << "kind"
              << std::setw(static_cast<int>(ws) + 2) << "spec"
              << std::setw(static_cast<int>(wu) + 2) << "usb id"
              << "description\n";
    for (const auto& e : entries)
      std::cout << std::setw(static_cast<int>(wk) + 2) << e.kind
                << std::setw(static_cast<int>(ws) + 2) << e.spec
                << std::setw(static_cast<int>(wu) + 2) << (e.usb_id.empty() ? "-" : e.usb_id)
                << e.description << "\n";
  });
}

}  // namespace takens::cli
