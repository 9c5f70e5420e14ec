// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/io/serial.hpp"

#include <fcntl.h>
#include <libserialport.h>
#include <linux/serial.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <fstream>
#include <utility>

namespace takens::drivers {

namespace {

Error sp_error(sp_return r, const std::string& what) {
  if (r == SP_ERR_FAIL) {
    char* msg = sp_last_error_message();
    Error e = error_from_sp(r, sp_last_error_code(), msg ? msg : "", what);
    sp_free_error_message(msg);
    return e;
  }
  return error_from_sp(r, 0, "", what);
}

speed_t termios_speed(std::uint32_t baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 2000000:
      return B2000000;
    default:
      return B0;
  }
}

std::string basename_of(const std::string& p) {
  const auto slash = p.rfind('/');
  return slash == std::string::npos ? p : p.substr(slash + 1);
}

}  // namespace

std::string ftdi_latency_timer_path(const std::string& tty_path) {
  return "/sys/bus/usb-serial/devices/" + basename_of(tty_path) + "/latency_timer";
}

Result<std::vector<SerialPortInfo>> list_serial_ports() {
  sp_port** ports = nullptr;
  if (sp_return r = sp_list_ports(&ports); r != SP_OK) return sp_error(r, "list serial ports");
  std::vector<SerialPortInfo> out;
  for (sp_port** p = ports; *p; ++p) {
    SerialPortInfo info;
    info.path = sp_get_port_name(*p);
    if (const char* d = sp_get_port_description(*p)) info.description = d;
    if (sp_get_port_transport(*p) == SP_TRANSPORT_USB) {
      int vid = 0, pid = 0;
      if (sp_get_port_usb_vid_pid(*p, &vid, &pid) == SP_OK) {
        info.usb_vid = static_cast<std::uint16_t>(vid);
        info.usb_pid = static_cast<std::uint16_t>(pid);
      }
      if (const char* s = sp_get_port_usb_serial(*p)) info.usb_serial = s;
    }
    out.push_back(std::move(info));
  }
  sp_free_port_list(ports);
  return out;
}

Result<SerialPort> SerialPort::open(const std::string& path, const SerialSettings& s) {
  SerialPort port;
  port.path_ = path;
  // 1. libserialport.
  sp_port* sp = nullptr;
  std::string sp_failure;
  if (sp_return r = sp_get_port_by_name(path.c_str(), &sp); r == SP_OK) {
    r = sp_open(sp, SP_MODE_READ_WRITE);
    if (r == SP_OK) {
      r = sp_set_baudrate(sp, static_cast<int>(s.baud));
      if (r == SP_OK) r = sp_set_bits(sp, 8);
      if (r == SP_OK) r = sp_set_parity(sp, SP_PARITY_NONE);
      if (r == SP_OK) r = sp_set_stopbits(sp, 1);
      if (r == SP_OK) r = sp_set_flowcontrol(sp, SP_FLOWCONTROL_NONE);
      int fd = -1;
      if (r == SP_OK) r = sp_get_port_handle(sp, &fd);
      if (r == SP_OK) {
        port.sp_ = sp;
        port.fd_ = fd;
        port.backend_ = Backend::kLibserialport;
        if (s.low_latency) port.apply_low_latency();
        if (s.flush_input) tcflush(fd, TCIFLUSH);
        return port;
      }
      sp_failure = sp_error(r, "configure " + path).message;
      sp_close(sp);
    } else {
      sp_failure = sp_error(r, "open " + path).message;
    }
    sp_free_port(sp);
  } else {
    sp_failure = sp_error(r, "find " + path).message;
  }
  // 2. POSIX termios (pseudo-terminals, ports libserialport does not know).
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    Error e = error_from_errno(errno, "open " + path);
    e.message += " (libserialport: " + sp_failure + ")";
    return e;
  }
  termios t{};
  if (tcgetattr(fd, &t) != 0) {
    Error e = error_from_errno(errno, "tcgetattr " + path + " (not a terminal?)");
    ::close(fd);
    return e;
  }
  cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  if (const speed_t sp_speed = termios_speed(s.baud); sp_speed != B0) {
    cfsetispeed(&t, sp_speed);
    cfsetospeed(&t, sp_speed);
  } else {
    ::close(fd);
    return Error{Errc::kInvalidArgument, 0,
                 "open " + path + ": baud rate not supported by termios"};
  }
  if (tcsetattr(fd, TCSANOW, &t) != 0) {
    Error e = error_from_errno(errno, "tcsetattr " + path);
    ::close(fd);
    return e;
  }
  port.fd_ = fd;
  port.backend_ = Backend::kTermios;
  if (s.low_latency) port.apply_low_latency();
  if (s.flush_input) tcflush(fd, TCIFLUSH);
  return port;
}

void SerialPort::apply_low_latency() {
  serial_struct ss{};
  if (ioctl(fd_, TIOCGSERIAL, &ss) == 0) {
    ss.flags |= ASYNC_LOW_LATENCY;
    async_low_latency_ = ioctl(fd_, TIOCSSERIAL, &ss) == 0;
  }
  const std::string timer = ftdi_latency_timer_path(path_);
  std::ifstream in(timer);
  int ms = 0;
  if (in >> ms) {
    in.close();
    if (ms > 1) {
      std::ofstream outf(timer);
      outf << 1 << '\n';
      outf.close();
      std::ifstream again(timer);
      if (again >> ms) ftdi_latency_ms_ = ms;
    } else {
      ftdi_latency_ms_ = ms;
    }
  }
}

SerialPort::SerialPort(SerialPort&& o) noexcept
    : sp_(std::exchange(o.sp_, nullptr)),
      fd_(std::exchange(o.fd_, -1)),
      backend_(o.backend_),
      path_(std::move(o.path_)),
      async_low_latency_(o.async_low_latency_),
      ftdi_latency_ms_(o.ftdi_latency_ms_) {}

SerialPort& SerialPort::operator=(SerialPort&& o) noexcept {
  if (this != &o) {
    close();
    sp_ = std::exchange(o.sp_, nullptr);
    fd_ = std::exchange(o.fd_, -1);
    backend_ = o.backend_;
    path_ = std::move(o.path_);
    async_low_latency_ = o.async_low_latency_;
    ftdi_latency_ms_ = o.ftdi_latency_ms_;
  }
  return *this;
}

SerialPort::~SerialPort() {
  close();
}

void SerialPort::close() {
  if (sp_) {
    sp_close(sp_);
    sp_free_port(sp_);
    sp_ = nullptr;
    fd_ = -1;
  } else if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

Result<std::size_t> SerialPort::read(std::span<std::uint8_t> out,
                                     std::chrono::milliseconds timeout) {
  if (fd_ < 0) return Error{Errc::kInvalidArgument, 0, "read " + path_ + ": port is closed"};
  pollfd p{fd_, POLLIN, 0};
  const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
  if (r < 0) {
    if (errno == EINTR) return std::size_t{0};
    return error_from_errno(errno, "poll " + path_);
  }
  if (r == 0) return std::size_t{0};
  if (p.revents & (POLLERR | POLLNVAL))
    return Error{Errc::kDisconnected, 0, "read " + path_ + ": device error or hang-up"};
  const ssize_t n = ::read(fd_, out.data(), out.size());
  if (n < 0) {
    if (errno == EAGAIN || errno == EINTR) return std::size_t{0};
    return error_from_errno(errno, "read " + path_);
  }
  if (n == 0 && (p.revents & POLLHUP))
    return Error{Errc::kDisconnected, 0, "read " + path_ + ": hang-up"};
  return static_cast<std::size_t>(n);
}

Result<std::size_t> SerialPort::write(std::span<const std::uint8_t> bytes,
                                      std::chrono::milliseconds timeout) {
  if (fd_ < 0) return Error{Errc::kInvalidArgument, 0, "write " + path_ + ": port is closed"};
  std::size_t done = 0;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR)
      return error_from_errno(errno, "write " + path_);
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{fd_, POLLOUT, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) < 0 && errno != EINTR)
      return error_from_errno(errno, "poll " + path_);
  }
  if (done < bytes.size() && done == 0)
    return Error{Errc::kTimeout, 0, "write " + path_ + ": timed out"};
  return done;
}

}  // namespace takens::drivers
