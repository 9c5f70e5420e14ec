// SPDX-License-Identifier: Apache-2.0
// A fake device: rows of accelerometer samples in, the bytes a WitMotion sensor, an Xsens MTi
// (Xbus) or a suit hub would send out, through pseudo-terminals; what `takens fake-device`
// serves and what `record` and `anticipate` are tested against without hardware.
//
// WitMotion and Xbus sensors carry one site each, so every site gets its own port; a suit hub
// carries them all on one. The device clock is the caller's (device_us): WitMotion sends a 0x50
// time packet before each 0x51 acceleration packet, Xbus MTData2 with PacketCounter and
// SampleTimeFine, the suit hub sample batches stamped with their first sample's time, and an
// Identity before the first batch and every 5 s of device time (docs/suit-protocol.md). A sample
// missing in the row is not sent (WitMotion, Xbus: the packet counter still advances) or flagged
// missing (suit). The Xbus port answers the configuration sequence (GoToConfig,
// SetOutputConfiguration, GoToMeasurement acknowledged; ReqDID in config mode answered with its
// DeviceID; anything else: Error 0x42 code 4) and sends MTData2 only in measurement mode;
// WitMotion's configuration writes have no answer in the protocol.
//
// It sits beside session.hpp, not in io/ or proto/: like the session it joins the two (the
// protocols' encoders, proto/, on pseudo-terminals, io/pty), in the other direction.
//
// Cost: one pseudo-terminal per port and a byte buffer each; encoding is pure (FakeEncoder).
#pragma once

#include "takens/drivers/io/error.hpp"
#include "takens/drivers/io/pty.hpp"
#include "takens/drivers/proto/suit.hpp"
#include "takens/drivers/proto/xbus.hpp"
#include "takens/drivers/spec.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace takens::drivers {

struct FakeDeviceSettings {
  Protocol protocol = Protocol::kWitmotion;   // witmotion, xbus or suit
  std::vector<std::string> sites;             // the site of each sample column
  int batch = 1;                              // suit: samples per batch
  std::uint32_t sample_period_us = 10000;     // suit: the batches' sample period
  std::string hub_serial = "FAKE0001";        // suit: the Identity's serial
  std::uint32_t xbus_device_id = 0x03F00001;  // Xbus: port p answers ReqDID with this + p
  // Xbus: FreeAcceleration (0x4030) in place of Acceleration, as an MTi configured for it sends
  // (whatever a SetOutputConfiguration asks): a device a recorder must refuse.
  bool xbus_free_acceleration = false;
};

// The pure half: rows in, each port's bytes out. Its errors (too many sites, a batch beyond the
// suit payload) come from check().
class FakeEncoder {
 public:
  explicit FakeEncoder(const FakeDeviceSettings& s);
  static Outcome check(const FakeDeviceSettings& s);
  std::size_t ports() const { return ports_.size(); }
  // The site indices port p carries.
  const std::vector<std::size_t>& port_sites(std::size_t p) const { return ports_[p].sites; }
  // One row: accel_mps2[s] and present[s] for every site s, at device time device_us.
  void row(std::uint64_t device_us, std::span<const std::array<double, 3>> accel_mps2,
           std::span<const bool> present);
  // Bytes the host sent to port p (Xbus configuration): the answers are queued.
  void host_bytes(std::size_t p, std::span<const std::uint8_t> in);
  // The bytes queued for port p (taken: the queue is emptied).
  std::vector<std::uint8_t>& bytes(std::size_t p) { return ports_[p].bytes; }
  const std::vector<std::uint8_t>& suit_site_ids() const { return ids_; }

 private:
  struct Port {
    std::vector<std::size_t> sites;
    std::uint16_t counter = 0;  // Xbus packet counter
    std::vector<std::uint8_t> bytes;
    xbus::Decoder host;     // Xbus: the host's configuration messages
    bool measuring = true;  // Xbus: MTData2 only in measurement mode
  };
  void identity(std::uint64_t device_us);
  FakeDeviceSettings s_;
  std::vector<Port> ports_;
  std::vector<std::uint8_t> ids_;  // suit site ids: the protocol's, or 32.. for other names
  std::uint16_t sequence_ = 0;
  std::uint64_t rows_ = 0, next_identity_us_ = 0, batch_time_us_ = 0;
  suit::SampleBatch batch_;
  float scale_ = 0;
};

// The I/O half: the encoder's ports on pseudo-terminals (and symbolic links to them).
class FakeDevice {
 public:
  // link: also make this symbolic link to the port (LINK-<site> per port when there are several),
  // so that a restarted fake device keeps its address.
  static Result<FakeDevice> open(const FakeDeviceSettings& s, const std::string& link);
  FakeDevice(FakeDevice&&) = default;
  ~FakeDevice();
  std::size_t ports() const { return ptys_.size(); }
  const std::string& port_path(std::size_t p) const { return ptys_[p].slave_path(); }
  // The spec a reader gives for port p (through its link when there is one).
  std::string port_spec(std::size_t p) const;
  void row(std::uint64_t device_us, std::span<const std::array<double, 3>> accel_mps2,
           std::span<const bool> present) {
    enc_.row(device_us, accel_mps2, present);
  }
  // Writes what is queued (bytes nobody reads are lost and counted), reads the host's bytes and
  // answers them.
  Outcome service();
  std::uint64_t short_writes() const { return short_writes_; }
  // Removes the links.
  void close();

 private:
  FakeDevice(const FakeDeviceSettings& s) : s_(s), enc_(s) {}
  Outcome flush(std::size_t p, bool count_short);
  FakeDeviceSettings s_;
  FakeEncoder enc_;
  std::vector<PseudoTerminal> ptys_;
  std::vector<std::string> links_;
  std::uint64_t short_writes_ = 0;
};

}  // namespace takens::drivers
