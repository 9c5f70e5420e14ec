// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/io/pty.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace takens::drivers {

Result<PseudoTerminal> PseudoTerminal::open() {
  PseudoTerminal p;
  char name[256] = {};
  termios raw{};
  cfmakeraw(&raw);
  if (openpty(&p.master_, &p.slave_, name, &raw, nullptr) != 0)
    return error_from_errno(errno, "openpty");
  p.path_ = name;
  const int flags = fcntl(p.master_, F_GETFL);
  if (flags < 0 || fcntl(p.master_, F_SETFL, flags | O_NONBLOCK) != 0)
    return error_from_errno(errno, "fcntl O_NONBLOCK on the pty master");
  return p;
}

PseudoTerminal::PseudoTerminal(PseudoTerminal&& o) noexcept
    : master_(std::exchange(o.master_, -1)),
      slave_(std::exchange(o.slave_, -1)),
      path_(std::move(o.path_)) {}

PseudoTerminal& PseudoTerminal::operator=(PseudoTerminal&& o) noexcept {
  if (this != &o) {
    close();
    master_ = std::exchange(o.master_, -1);
    slave_ = std::exchange(o.slave_, -1);
    path_ = std::move(o.path_);
  }
  return *this;
}

PseudoTerminal::~PseudoTerminal() {
  close();
}

void PseudoTerminal::close() {
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
  master_ = slave_ = -1;
}

Result<std::size_t> PseudoTerminal::write(std::span<const std::uint8_t> bytes,
                                          std::chrono::milliseconds timeout) {
  if (master_ < 0) return Error{Errc::kInvalidArgument, 0, "pty write: closed"};
  std::size_t done = 0;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (done < bytes.size()) {
    const ssize_t n = ::write(master_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) return error_from_errno(errno, "pty write");
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{master_, POLLOUT, 0};
    ::poll(&p, 1, static_cast<int>(left.count()));
  }
  return done;
}

Result<std::size_t> PseudoTerminal::read(std::span<std::uint8_t> out,
                                         std::chrono::milliseconds timeout) {
  if (master_ < 0) return Error{Errc::kInvalidArgument, 0, "pty read: closed"};
  pollfd p{master_, POLLIN, 0};
  const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
  if (r <= 0) return std::size_t{0};
  const ssize_t n = ::read(master_, out.data(), out.size());
  if (n < 0) {
    if (errno == EAGAIN || errno == EINTR) return std::size_t{0};
    return error_from_errno(errno, "pty read");
  }
  return static_cast<std::size_t>(n);
}

}  // namespace takens::drivers
