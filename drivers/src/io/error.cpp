// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/io/error.hpp"

#include <cerrno>
#include <cstring>

namespace takens::drivers {

std::string_view to_string(Errc e) {
  switch (e) {
    case Errc::kInvalidArgument:
      return "invalid argument";
    case Errc::kNotFound:
      return "not found";
    case Errc::kPermissionDenied:
      return "permission denied";
    case Errc::kBusy:
      return "busy";
    case Errc::kTimeout:
      return "timeout";
    case Errc::kDisconnected:
      return "disconnected";
    case Errc::kNotSupported:
      return "not supported";
    case Errc::kNoMemory:
      return "out of memory";
    case Errc::kIo:
      return "I/O error";
    case Errc::kProtocol:
      return "protocol error";
  }
  return "unknown";
}

namespace {
std::string join(std::string_view what, std::string_view msg) {
  std::string s(what);
  if (!msg.empty()) {
    s += ": ";
    s += msg;
  }
  return s;
}
Errc errc_of_errno(int err) {
  switch (err) {
    case EINVAL:
      return Errc::kInvalidArgument;
    case ENOENT:
    case ENXIO:
      return Errc::kNotFound;
    case EACCES:
    case EPERM:
      return Errc::kPermissionDenied;
    case EBUSY:
      return Errc::kBusy;
    case ETIMEDOUT:
      return Errc::kTimeout;
    case ENODEV:
    case EIO:
    case EPIPE:
      return Errc::kDisconnected;
    case ENOTTY:
    case ENOSYS:
    case EOPNOTSUPP:
      return Errc::kNotSupported;
    case ENOMEM:
      return Errc::kNoMemory;
    default:
      return Errc::kIo;
  }
}
}  // namespace

Error error_from_errno(int err, std::string_view what) {
  return {errc_of_errno(err), err, join(what, std::strerror(err))};
}

Error error_from_sp(int ret, int os_code, std::string_view os_message, std::string_view what) {
  switch (ret) {
    case -1:  // SP_ERR_ARG
      return {Errc::kInvalidArgument, ret, join(what, "invalid argument (libserialport)")};
    case -2:  // SP_ERR_FAIL: the OS said why
      return {errc_of_errno(os_code), os_code, join(what, os_message)};
    case -3:  // SP_ERR_MEM
      return {Errc::kNoMemory, ret, join(what, "out of memory (libserialport)")};
    case -4:  // SP_ERR_SUPP
      return {Errc::kNotSupported, ret, join(what, "not supported by libserialport")};
    default:
      return {Errc::kIo, ret, join(what, "unexpected libserialport result")};
  }
}

Error error_from_hid(std::wstring_view hid_message, std::string_view what) {
  // hidapi reports failures as text only; keep it, and recognise the common OS causes in it.
  std::string msg;
  msg.reserve(hid_message.size());
  for (wchar_t c : hid_message) msg += (c >= 0x20 && c < 0x7F) ? static_cast<char>(c) : '?';
  Errc code = Errc::kIo;
  if (msg.find("Permission denied") != std::string::npos)
    code = Errc::kPermissionDenied;
  else if (msg.find("No such file") != std::string::npos ||
           msg.find("No such device") != std::string::npos)
    code = Errc::kNotFound;
  else if (msg.find("not a HIDRAW device") != std::string::npos ||
           msg.find("Inappropriate ioctl") != std::string::npos)
    code = Errc::kNotSupported;
  else if (msg.find("Input/output error") != std::string::npos)
    code = Errc::kDisconnected;
  return {code, -1, join(what, msg)};
}

Error error_from_libusb(int code, std::string_view what) {
  Errc e = Errc::kIo;
  const char* name = "LIBUSB_ERROR_OTHER";
  switch (code) {
    case -1:
      e = Errc::kIo, name = "LIBUSB_ERROR_IO";
      break;
    case -2:
      e = Errc::kInvalidArgument, name = "LIBUSB_ERROR_INVALID_PARAM";
      break;
    case -3:
      e = Errc::kPermissionDenied, name = "LIBUSB_ERROR_ACCESS";
      break;
    case -4:
      e = Errc::kDisconnected, name = "LIBUSB_ERROR_NO_DEVICE";
      break;
    case -5:
      e = Errc::kNotFound, name = "LIBUSB_ERROR_NOT_FOUND";
      break;
    case -6:
      e = Errc::kBusy, name = "LIBUSB_ERROR_BUSY";
      break;
    case -7:
      e = Errc::kTimeout, name = "LIBUSB_ERROR_TIMEOUT";
      break;
    case -8:
      e = Errc::kProtocol, name = "LIBUSB_ERROR_OVERFLOW";
      break;
    case -9:
      e = Errc::kProtocol, name = "LIBUSB_ERROR_PIPE";
      break;
    case -10:
      e = Errc::kIo, name = "LIBUSB_ERROR_INTERRUPTED";
      break;
    case -11:
      e = Errc::kNoMemory, name = "LIBUSB_ERROR_NO_MEM";
      break;
    case -12:
      e = Errc::kNotSupported, name = "LIBUSB_ERROR_NOT_SUPPORTED";
      break;
    default:
      break;
  }
  return {e, code, join(what, name)};
}

}  // namespace takens::drivers
