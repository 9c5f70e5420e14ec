// SPDX-License-Identifier: Apache-2.0
// One small error type for every transport: a closed enum of what went wrong, the library's or
// OS's own code, and its message kept verbatim. One function per library maps into it
// (libserialport's sp_return + sp_last_error_message, hidapi's -1 + hid_error, libusb's codes,
// errno); Result<T> carries a value or an Error.
//
// Cost: an Error holds a std::string (it allocates when built); errors are off the per-sample path.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace takens::drivers {

enum class Errc {
  kInvalidArgument,   // the caller's bug (SP_ERR_ARG, LIBUSB_ERROR_INVALID_PARAM, EINVAL)
  kNotFound,          // no such device or port (ENOENT, LIBUSB_ERROR_NOT_FOUND)
  kPermissionDenied,  // EACCES, LIBUSB_ERROR_ACCESS: a udev rule or group grants access
  kBusy,              // another process has it (EBUSY, LIBUSB_ERROR_BUSY)
  kTimeout,
  kDisconnected,  // the device went away (ENODEV, EIO on a tty, LIBUSB_ERROR_NO_DEVICE)
  kNotSupported,  // SP_ERR_SUPP, LIBUSB_ERROR_NOT_SUPPORTED, ENOTTY
  kNoMemory,
  kIo,        // any other OS failure (SP_ERR_FAIL, LIBUSB_ERROR_IO, ...)
  kProtocol,  // the device answered, but not as expected
};

std::string_view to_string(Errc e);

struct Error {
  Errc code = Errc::kIo;
  int native = 0;       // the library's or OS's own code (errno for the OS)
  std::string message;  // what the library or OS said, plus what we were doing
};

// Mapping functions: `what` says what was being done ("open /dev/ttyUSB0").
Error error_from_errno(int err, std::string_view what);
// libserialport: ret is the sp_return value; for SP_ERR_FAIL pass sp_last_error_code() and
// sp_last_error_message() (the caller owns freeing it).
Error error_from_sp(int ret, int os_code, std::string_view os_message, std::string_view what);
// hidapi: a failed call returns -1 (or NULL); pass hid_error()'s text.
Error error_from_hid(std::wstring_view hid_message, std::string_view what);
// libusb: a negative libusb_error.
Error error_from_libusb(int code, std::string_view what);

template <class T>
class Result {
 public:
  Result(T v) : v_(std::move(v)) {}
  Result(Error e) : v_(std::move(e)) {}
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() { return std::get<0>(v_); }
  const T& value() const { return std::get<0>(v_); }
  T& operator*() { return value(); }
  T* operator->() { return &value(); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

struct Ok {};
// Success or an Error (named apart from takens::Status, the core library's error code).
using Outcome = Result<Ok>;

}  // namespace takens::drivers
