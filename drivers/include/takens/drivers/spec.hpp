// SPDX-License-Identifier: Apache-2.0
// Device specs: the text that addresses one device on the command line, parsed and formatted.
//
// `witmotion:/dev/ttyUSB0@115200`, `xbus:/dev/ttyUSB1@921600`, `hid:/dev/hidraw3`,
// `hid:usb:1-3:1.0`, `suit:usb:1-2` (the hub's USB port path), `suit:/dev/ttyACM0@921600`,
// optionally followed by `=SITE` (a suit hub: `=Site1,Site2,...` in the hub's sensor order).
//
// Cost: pure; a spec allocates its strings when parsed (once per device, off the sample path).
#pragma once

#include "takens/drivers/io/error.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace takens::drivers {

enum class Protocol { kWitmotion, kXbus, kHid, kSuit };

struct DeviceSpec {
  Protocol protocol = Protocol::kWitmotion;
  std::string path;        // serial or hidraw node; for a suit hub on USB, its port path "1-2"
  bool usb = false;        // suit:usb:PORT
  std::uint32_t baud = 0;  // serial only; the protocol's default when not given
  std::vector<std::string> sites;  // from =SITE (several for a suit hub); empty: not given
  std::string text;                // the spec as written
};

// A malformed spec is an Error (kInvalidArgument) whose message names the spec and the fault.
Result<DeviceSpec> parse_spec(std::string_view text);
// Two specs that name one device (the same path, a symbolic link to it, the same character
// device): a message naming both; empty when every spec is its own device. A device opened twice
// would split its stream between two readers. Paths that do not exist are compared as written.
std::string repeated_device(const std::vector<DeviceSpec>& specs);
const char* protocol_name(Protocol p);
std::uint32_t default_baud(Protocol p);
// "witmotion:/dev/pts/3@115200" (+ "=SITE" when site is not empty; no baud for hid).
std::string format_spec(Protocol p, const std::string& path, std::uint32_t baud,
                        const std::string& site = "");

}  // namespace takens::drivers
