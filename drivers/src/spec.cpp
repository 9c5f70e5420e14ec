// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/spec.hpp"

#include <sys/stat.h>

#include <exception>
#include <sstream>

namespace takens::drivers {

std::string repeated_device(const std::vector<DeviceSpec>& specs) {
  // What one device is: its device number for a character device (whatever node or link names
  // it), its file otherwise, its path as written when it cannot be seen (a USB port path).
  auto same = [](const DeviceSpec& a, const DeviceSpec& b) {
    if (a.usb != b.usb) return false;
    struct stat sa {
    }, sb{};
    if (a.usb || ::stat(a.path.c_str(), &sa) != 0 || ::stat(b.path.c_str(), &sb) != 0)
      return a.path == b.path;
    if (S_ISCHR(sa.st_mode) && S_ISCHR(sb.st_mode)) return sa.st_rdev == sb.st_rdev;
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  };
  for (std::size_t i = 0; i < specs.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (same(specs[k], specs[i]))
        return specs[k].text + " and " + specs[i].text +
               " are one device: each device is given once (two readers would split its stream)";
  return {};
}

const char* protocol_name(Protocol p) {
  switch (p) {
    case Protocol::kWitmotion:
      return "witmotion";
    case Protocol::kXbus:
      return "xbus";
    case Protocol::kHid:
      return "hid";
    case Protocol::kSuit:
      return "suit";
  }
  return "?";
}

std::uint32_t default_baud(Protocol p) {
  switch (p) {
    case Protocol::kWitmotion:
      return 115200;
    case Protocol::kXbus:
    case Protocol::kSuit:
      return 921600;
    case Protocol::kHid:
      return 0;
  }
  return 0;
}

std::string format_spec(Protocol p, const std::string& path, std::uint32_t baud,
                        const std::string& site) {
  std::string s = std::string(protocol_name(p)) + ":" + path;
  if (p != Protocol::kHid && baud > 0) {
    s += '@';
    s += std::to_string(baud);
  }
  if (!site.empty()) {
    s += '=';
    s += site;
  }
  return s;
}

namespace {
Error bad(const std::string& text, const std::string& what) {
  return Error{Errc::kInvalidArgument, 0, "device '" + text + "': " + what};
}
}  // namespace

Result<DeviceSpec> parse_spec(std::string_view text_view) {
  const std::string text(text_view);
  DeviceSpec d;
  d.text = text;
  const auto colon = text.find(':');
  if (colon == std::string::npos)
    return bad(text, "expected PROTOCOL:PATH[@BAUD][=SITE] (witmotion, xbus, hid, suit)");
  const std::string proto = text.substr(0, colon);
  if (proto == "witmotion")
    d.protocol = Protocol::kWitmotion;
  else if (proto == "xbus")
    d.protocol = Protocol::kXbus;
  else if (proto == "hid")
    d.protocol = Protocol::kHid;
  else if (proto == "suit")
    d.protocol = Protocol::kSuit;
  else
    return bad(text, "unknown protocol '" + proto + "' (witmotion, xbus, hid, suit)");
  std::string rest = text.substr(colon + 1);
  if (const auto eq = rest.rfind('='); eq != std::string::npos) {
    std::stringstream in(rest.substr(eq + 1));
    for (std::string site; std::getline(in, site, ',');) {
      if (site.empty() || site.find_first_of(" \t#") != std::string::npos)
        return bad(text, "bad site name '" + site + "'");
      d.sites.push_back(site);
    }
    if (d.sites.empty()) return bad(text, "empty site after '='");
    rest = rest.substr(0, eq);
  }
  if (d.protocol == Protocol::kSuit && rest.rfind("usb:", 0) == 0) {
    d.usb = true;
    d.path = rest.substr(4);
  } else {
    d.path = rest;
    if (const auto at = rest.rfind('@'); at != std::string::npos) {
      if (d.protocol == Protocol::kHid) return bad(text, "a HID device has no baud rate");
      const std::string b = rest.substr(at + 1);
      std::size_t used = 0;
      unsigned long v = 0;
      try {
        v = std::stoul(b, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != b.size() || v == 0 || v > 20000000)
        return bad(text, "bad baud rate '" + b + "'");
      d.baud = static_cast<std::uint32_t>(v);
      d.path = rest.substr(0, at);
    }
  }
  if (d.baud == 0) d.baud = default_baud(d.protocol);
  if (d.path.empty()) return bad(text, "no path");
  if (d.protocol != Protocol::kSuit && d.sites.size() > 1)
    return bad(text, "one site for a single sensor");
  return d;
}

}  // namespace takens::drivers
