// SPDX-License-Identifier: Apache-2.0
// A USB device for libusb under umockdev: the usbdevfs ioctls libusb's Linux backend makes on
// /dev/bus/usb/BBB/DDD (GET_CAPABILITIES, CLAIMINTERFACE, DISCONNECT_CLAIM, SUBMITURB,
// REAPURBNDELAY, DISCARDURB, ...) answered in the test process through umockdev's ioctl
// handler (umockdev >= 0.16, `umockdev_testbed_attach_ioctl`). Control URBs get the standard
// GET_DESCRIPTOR answers (device, configuration, strings, HID report descriptor); bulk and
// interrupt IN URBs complete with bytes the test queued on their endpoint; OUT URBs complete at
// once and their bytes are kept. unplug() makes it behave as a removed device: pending URBs
// complete with -ESHUTDOWN, then every ioctl fails with ENODEV.
//
// umockdev calls the handler on its worker thread; everything shared is behind `m`. libusb polls
// the device fd for POLLOUT, which umockdev's socket always is, so libusb reaps in a busy loop:
// REAPURBNDELAY answers EAGAIN until an IN URB has data.
#pragma once

#include <linux/usbdevice_fs.h>
#include <sys/ioctl.h>
#include <umockdev.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace takens::test {

class UsbfsEmulation {
 public:
  std::vector<std::uint8_t> device_descriptor;  // 18 bytes
  std::vector<std::uint8_t> config_descriptor;  // the whole configuration (wTotalLength)
  std::vector<std::string> strings;             // string descriptor i+1 (ASCII)
  std::vector<std::uint8_t> hid_report_descriptor;

  ~UsbfsEmulation() {
    std::lock_guard lock(m);
    for (auto& u : pending_) g_object_unref(u.urb);
    for (auto& u : done_) g_object_unref(u.urb);
  }

  // Bytes the device will send on IN endpoint `ep` (0x81...): one chunk per URB at most (a bulk
  // URB takes what fits and leaves the rest; an interrupt report is one chunk).
  void queue_in(std::uint8_t ep, std::vector<std::uint8_t> bytes) {
    std::lock_guard lock(m);
    in_[ep].push_back(std::move(bytes));
  }
  std::vector<std::uint8_t> take_out(std::uint8_t ep) {
    std::lock_guard lock(m);
    return std::exchange(out_[ep], {});
  }
  void unplug() {
    std::lock_guard lock(m);
    unplugged_ = true;
  }
  // Plugged in again: a fresh device (URBs of the old connection are dropped).
  void replug() {
    std::lock_guard lock(m);
    for (auto& u : pending_) g_object_unref(u.urb);
    for (auto& u : done_) g_object_unref(u.urb);
    pending_.clear();
    done_.clear();
    in_.clear();
    unplugged_ = false;
  }
  std::size_t queued_in(std::uint8_t ep) {
    std::lock_guard lock(m);
    std::size_t n = 0;
    for (auto& c : in_[ep]) n += c.size();
    return n;
  }
  // Counters, for the tests to check what libusb did.
  struct Counts {
    int submitted = 0, reaped = 0, discarded = 0, claimed = 0, released = 0, control = 0;
    int unknown = 0;
    unsigned long last_unknown = 0;
  };
  Counts counts() {
    std::lock_guard lock(m);
    return counts_;
  }

  // Connect to an ioctl handler before attaching it to the device node.
  void connect(UMockdevIoctlBase* handler) {
    g_signal_connect(handler, "handle-ioctl", G_CALLBACK(&UsbfsEmulation::on_ioctl), this);
  }

 private:
  struct Urb {
    UMockdevIoctlData* urb = nullptr;  // owned reference
    UMockdevIoctlData* buffer = nullptr;
  };
  std::mutex m;
  std::deque<Urb> pending_;  // submitted IN URBs waiting for data
  std::deque<Urb> done_;     // completed, to be reaped
  std::map<std::uint8_t, std::deque<std::vector<std::uint8_t>>> in_;
  std::map<std::uint8_t, std::vector<std::uint8_t>> out_;
  bool unplugged_ = false;
  Counts counts_;

  static usbdevfs_urb* as_urb(UMockdevIoctlData* d) {
    return reinterpret_cast<usbdevfs_urb*>(d->data);
  }

  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    static_cast<UsbfsEmulation*>(self)->handle(client);
    return TRUE;
  }

  void complete(UMockdevIoctlClient* c, long res, int err) {
    umockdev_ioctl_client_complete(c, res, err);
  }

  // The answer to a control request's data stage; false: stall.
  bool control_in(const std::uint8_t* setup, std::vector<std::uint8_t>& data) {
    const std::uint8_t type = setup[0], req = setup[1];
    const unsigned value = setup[2] | (setup[3] << 8);
    if (req == 0x06 && (type == 0x80 || type == 0x81)) {  // GET_DESCRIPTOR
      const unsigned kind = value >> 8, index = value & 0xFF;
      if (type == 0x80 && kind == 1)
        data = device_descriptor;
      else if (type == 0x80 && kind == 2 && index == 0)
        data = config_descriptor;
      else if (type == 0x80 && kind == 3 && index == 0)
        data = {4, 3, 0x09, 0x04};  // en-US
      else if (type == 0x80 && kind == 3 && index <= strings.size()) {
        const std::string& s = strings[index - 1];
        data = {static_cast<std::uint8_t>(2 + 2 * s.size()), 3};
        for (char ch : s) data.insert(data.end(), {static_cast<std::uint8_t>(ch), 0});
      } else if (type == 0x81 && kind == 0x22 && !hid_report_descriptor.empty())
        data = hid_report_descriptor;
      else
        return false;
      return true;
    }
    if (req == 0x08 && type == 0x80) {  // GET_CONFIGURATION
      data = {1};
      return true;
    }
    return false;
  }

  // Fills the oldest pending IN URBs that have data. Called with `m` held.
  void serve_pending() {
    for (auto it = pending_.begin(); it != pending_.end();) {
      usbdevfs_urb* u = as_urb(it->urb);
      if (unplugged_) {
        u->status = -ESHUTDOWN;
        u->actual_length = 0;
      } else {
        auto& q = in_[u->endpoint];
        if (q.empty()) {
          ++it;
          continue;
        }
        auto& chunk = q.front();
        const std::size_t n =
            std::min<std::size_t>(chunk.size(), static_cast<std::size_t>(u->buffer_length));
        if (n > 0) std::memcpy(it->buffer->data, chunk.data(), n);
        u->actual_length = static_cast<int>(n);
        u->status = 0;
        chunk.erase(chunk.begin(), chunk.begin() + static_cast<long>(n));
        if (chunk.empty()) q.pop_front();
      }
      done_.push_back(*it);
      it = pending_.erase(it);
    }
  }

  void handle(UMockdevIoctlClient* c) {
    const gulong req = umockdev_ioctl_client_get_request(c);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(c);
    GError* err = nullptr;
    std::lock_guard lock(m);
    if (req == USBDEVFS_REAPURBNDELAY || req == USBDEVFS_REAPURB) {
      serve_pending();
      if (done_.empty()) return complete(c, -1, unplugged_ ? ENODEV : EAGAIN);
      UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(void*), &err);
      if (!ptr) return complete(c, -1, EFAULT);
      Urb u = done_.front();
      done_.pop_front();
      umockdev_ioctl_data_set_ptr(ptr, 0, u.urb);  // the client's urb pointer, written back
      g_object_unref(u.urb);                       // `ptr` holds it now
      ++counts_.reaped;
      return complete(c, 0, 0);
    }
    if (req == USBDEVFS_DISCARDURB) {
      const gulong addr = *reinterpret_cast<gulong*>(arg->data);
      for (auto it = pending_.begin(); it != pending_.end(); ++it) {
        if (it->urb->client_addr != addr) continue;
        as_urb(it->urb)->status = -ENOENT;
        as_urb(it->urb)->actual_length = 0;
        done_.push_back(*it);
        pending_.erase(it);
        ++counts_.discarded;
        return complete(c, 0, 0);
      }
      return complete(c, -1, EINVAL);
    }
    if (unplugged_) return complete(c, -1, ENODEV);
    switch (req) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(std::uint32_t), &err);
        if (!d) return complete(c, -1, EFAULT);
        const std::uint32_t caps = USBDEVFS_CAP_ZERO_PACKET | USBDEVFS_CAP_BULK_CONTINUATION |
                                   USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                                   USBDEVFS_CAP_REAP_AFTER_DISCONNECT;
        std::memcpy(d->data, &caps, sizeof caps);
        return complete(c, 0, 0);
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_DISCONNECT_CLAIM:
        ++counts_.claimed;
        return complete(c, 0, 0);
      case USBDEVFS_RELEASEINTERFACE:
        ++counts_.released;
        return complete(c, 0, 0);
      case USBDEVFS_SETINTERFACE:
      case USBDEVFS_CLEAR_HALT:
      case USBDEVFS_RESETEP:
        return complete(c, 0, 0);
      case USBDEVFS_GETDRIVER:
      case USBDEVFS_IOCTL:  // connect/disconnect a kernel driver: none is bound
        return complete(c, -1, ENODATA);
      case USBDEVFS_SUBMITURB: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), &err);
        if (!d) return complete(c, -1, EFAULT);
        usbdevfs_urb* u = as_urb(d);
        if (u->buffer_length < 0 || u->buffer_length > (1 << 20)) return complete(c, -1, EINVAL);
        UMockdevIoctlData* buf = nullptr;
        if (u->buffer_length > 0) {
          buf = umockdev_ioctl_data_resolve(d, offsetof(usbdevfs_urb, buffer),
                                            static_cast<gsize>(u->buffer_length), &err);
          if (!buf) return complete(c, -1, EFAULT);
        }
        ++counts_.submitted;
        Urb urb{G_TYPE_CHECK_INSTANCE_CAST(g_object_ref(d), UMOCKDEV_TYPE_IOCTL_DATA,
                                           UMockdevIoctlData),
                buf};
        if (u->type == USBDEVFS_URB_TYPE_CONTROL) {
          ++counts_.control;
          std::vector<std::uint8_t> data;
          if (!buf || u->buffer_length < 8) {
            u->status = -EINVAL;
          } else if ((buf->data[0] & 0x80) == 0) {  // OUT (SET_IDLE and the like): accepted
            u->status = 0;
            u->actual_length = buf->data[6] | (buf->data[7] << 8);
          } else if (control_in(buf->data, data)) {
            const std::size_t want = buf->data[6] | (buf->data[7] << 8);
            const std::size_t n =
                std::min({data.size(), want, static_cast<std::size_t>(u->buffer_length - 8)});
            std::memcpy(buf->data + 8, data.data(), n);
            u->status = 0;
            u->actual_length = static_cast<int>(n);
          } else {
            u->status = -EPIPE;  // stall
            u->actual_length = 0;
          }
          done_.push_back(urb);
        } else if ((u->endpoint & 0x80) != 0) {
          pending_.push_back(urb);
        } else {
          auto& o = out_[u->endpoint];
          if (buf) o.insert(o.end(), buf->data, buf->data + u->buffer_length);
          u->status = 0;
          u->actual_length = u->buffer_length;
          done_.push_back(urb);
        }
        return complete(c, 0, 0);
      }
      default:
        ++counts_.unknown;
        counts_.last_unknown = req;
        return complete(c, -1, ENOTTY);
    }
  }
};

}  // namespace takens::test
