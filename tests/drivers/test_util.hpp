// SPDX-License-Identifier: Apache-2.0
// Helpers for the driver tests: reading hex files, building streams.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace takens::test {

inline std::filesystem::path drivers_data() {
  return TAKENS_DRIVERS_TEST_DATA;
}

// One vector of bytes per non-empty line of whitespace-separated hex; '#' starts a comment line.
inline std::vector<std::vector<std::uint8_t>> read_hex_lines(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::vector<std::vector<std::uint8_t>> out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::vector<std::uint8_t> bytes;
    std::string tok;
    while (ss >> tok) bytes.push_back(static_cast<std::uint8_t>(std::stoul(tok, nullptr, 16)));
    if (!bytes.empty()) out.push_back(std::move(bytes));
  }
  return out;
}

inline std::vector<std::uint8_t> parse_hex(const std::string& s) {
  std::istringstream ss(s);
  std::vector<std::uint8_t> bytes;
  std::string tok;
  while (ss >> tok) bytes.push_back(static_cast<std::uint8_t>(std::stoul(tok, nullptr, 16)));
  return bytes;
}

// The real accelerometer report descriptor of the HID golden tests (AMD SFH, see
// drivers/README.md).
inline std::vector<std::uint8_t> amd_accel_descriptor() {
  std::vector<std::uint8_t> d;
  for (auto& line : read_hex_lines(drivers_data() / "amd-sfh-accel3-report-descriptor.hex"))
    d.insert(d.end(), line.begin(), line.end());
  return d;
}

// Bytes as upper-case hex digits without separators (umockdev's sysfs attribute values).
inline std::string hex_string(const std::vector<std::uint8_t>& b) {
  static const char* digits = "0123456789ABCDEF";
  std::string s;
  for (auto x : b) {
    s += digits[x >> 4];
    s += digits[x & 15];
  }
  return s;
}

}  // namespace takens::test
