// SPDX-License-Identifier: Apache-2.0
// Serial ports: listing (with USB ids and description) and a byte-stream handle. Opening goes
// through libserialport; when libserialport cannot open the port (pseudo-terminals: 0.1.1 fails
// on them) it falls back to plain POSIX termios. A low-latency option asks the kernel for
// ASYNC_LOW_LATENCY (TIOCSSERIAL) and sets an FTDI adapter's latency timer to 1 ms through sysfs
// (its default of 16 ms is a known cause of bursty delivery).
//
// Cost: open/list allocate and make system calls; read() and write() make one poll() and one
// read()/write() each and allocate nothing. A SerialPort is movable, not copyable, and closed by
// its destructor. Not thread-safe: one thread per port.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "takens/drivers/io/error.hpp"

struct sp_port;

namespace takens::drivers {

struct SerialSettings {
  std::uint32_t baud = 115200;
  bool low_latency = true;  // ASYNC_LOW_LATENCY and the FTDI latency timer, where present
  // Discard what the port received before it was opened (tcflush TCIFLUSH): bytes a device sent
  // while nobody read, which a reconnecting reader would otherwise take as fresh.
  bool flush_input = false;
};

struct SerialPortInfo {
  std::string path;         // /dev/ttyUSB0
  std::string description;  // from the USB strings, or the driver
  std::optional<std::uint16_t> usb_vid, usb_pid;
  std::string usb_serial;
};

// Ports the system knows (libserialport's enumeration via sysfs).
Result<std::vector<SerialPortInfo>> list_serial_ports();

class SerialPort {
 public:
  enum class Backend { kLibserialport, kTermios };

  static Result<SerialPort> open(const std::string& path, const SerialSettings& s = {});

  SerialPort(SerialPort&& o) noexcept;
  SerialPort& operator=(SerialPort&& o) noexcept;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;
  ~SerialPort();

  // Waits up to `timeout` for bytes and reads what is there (0 bytes on time-out). A vanished
  // device gives Errc::kDisconnected.
  Result<std::size_t> read(std::span<std::uint8_t> out, std::chrono::milliseconds timeout);
  // Writes all of `bytes` (waiting up to `timeout` in total).
  Result<std::size_t> write(std::span<const std::uint8_t> bytes, std::chrono::milliseconds timeout);
  void close();

  bool is_open() const { return fd_ >= 0; }
  Backend backend() const { return backend_; }
  const std::string& path() const { return path_; }
  // What the low-latency request achieved (false where the port has no such setting).
  bool async_low_latency() const { return async_low_latency_; }
  std::optional<int> ftdi_latency_timer_ms() const { return ftdi_latency_ms_; }

 private:
  SerialPort() = default;
  void apply_low_latency();
  sp_port* sp_ = nullptr;
  int fd_ = -1;
  Backend backend_ = Backend::kTermios;
  std::string path_;
  bool async_low_latency_ = false;
  std::optional<int> ftdi_latency_ms_;
};

// The sysfs latency_timer of a ttyUSB device, if it has one (FTDI adapters).
std::string ftdi_latency_timer_path(const std::string& tty_path);

}  // namespace takens::drivers
