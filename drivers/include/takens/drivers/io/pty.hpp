// SPDX-License-Identifier: Apache-2.0
// A pseudo-terminal for fake devices: the master end is written with a protocol's bytes as a
// sensor would send them; the slave path (/dev/pts/N) is what `record` or `anticipate` open as a
// serial port (through SerialPort's termios fallback). The slave is put in raw mode and kept open
// here, so a reader may close and reopen it without the master seeing a hang-up.
//
// Cost: open() makes a few system calls; write() and read() one poll() and one write()/read().
// Movable, not copyable, closed by the destructor.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "takens/drivers/io/error.hpp"

namespace takens::drivers {

class PseudoTerminal {
 public:
  static Result<PseudoTerminal> open();
  PseudoTerminal(PseudoTerminal&& o) noexcept;
  PseudoTerminal& operator=(PseudoTerminal&& o) noexcept;
  PseudoTerminal(const PseudoTerminal&) = delete;
  PseudoTerminal& operator=(const PseudoTerminal&) = delete;
  ~PseudoTerminal();

  const std::string& slave_path() const { return path_; }
  // Writes all bytes to the master end, waiting up to `timeout` for room.
  Result<std::size_t> write(std::span<const std::uint8_t> bytes, std::chrono::milliseconds timeout);
  // Reads what the other side sent (configuration commands), 0 on time-out.
  Result<std::size_t> read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout);
  void close();

 private:
  PseudoTerminal() = default;
  int master_ = -1, slave_ = -1;
  std::string path_;
};

}  // namespace takens::drivers
