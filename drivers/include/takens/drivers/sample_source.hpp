// SPDX-License-Identifier: Apache-2.0
// The protocol glue: bytes from one device, with their host arrival time, in; timed
// accelerometer samples out, one per sensor per output cycle. One class for the four protocols:
// WitMotion (a 0x50 time packet before a 0x51 acceleration packet gives the sample its device
// time; a time packet belongs to one output cycle), Xbus (MTData2 Acceleration only, never
// FreeAcceleration: xbus::AccelerationPicker; SampleTimeFine as device time; PacketCounter gaps
// counted), the suit hub (sample batches: the first one names the hub's sensors by site id,
// every sample gets the batch timestamp + k * sample period; Identity messages give the hub's
// serial) and HID (one input report per read, no device time).
//
// Cost: pure (no I/O, no clock); the decoders' fixed state (mostly the suit decoder's frame
// buffer and message; sizes in drivers/README.md, Sizes); feed() appends to the caller's vector
// and allocates only when it grows.
#pragma once

#include "takens/drivers/frame_assembler.hpp"
#include "takens/drivers/proto/hid_sensor.hpp"
#include "takens/drivers/proto/suit.hpp"
#include "takens/drivers/proto/witmotion.hpp"
#include "takens/drivers/proto/xbus.hpp"
#include "takens/drivers/spec.hpp"

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace takens::drivers {

struct DecodeDrops {
  std::uint64_t bad_size_items = 0;       // Xbus
  std::uint64_t non_finite_items = 0;     // Xbus
  std::uint64_t cut_off_messages = 0;     // Xbus: an item ran past the message
  std::uint64_t unknown_packets = 0;      // WitMotion: headers of an unknown packet type
  std::uint64_t out_of_range_values = 0;  // HID: reports with an axis outside its logical range
};

struct SourceSample {
  std::size_t sensor = 0;  // the device's own sensor index (0 but for a suit hub)
  TimedSample sample;
};

class SampleSource {
 public:
  explicit SampleSource(Protocol p) : protocol_(p) {}

  // HID: the accelerometer found in the device's report descriptor (before feed()).
  void set_hid_layout(const hid::AccelerometerLayout& layout) {
    if (hid_) old_drops_.out_of_range_values += hid_->stats().out_of_range;
    hid_.emplace(layout);
  }
  // A new connection: partial messages of the old one are not continued (the counters carry on;
  // a suit hub keeps the sensors its first batch named).
  void renew();
  // The recording's frame rate: an Xbus device that sends no Acceleration is refused within a
  // few frames of it (xbus::AccelerationPicker::set_rate_hz).
  void set_rate_hz(double rate_hz) { xb_pick_.set_rate_hz(rate_hz); }
  void feed(std::span<const std::uint8_t> bytes, std::uint64_t arrival_us,
            std::vector<SourceSample>& out);

  Protocol protocol() const { return protocol_; }
  // The sensors this device has: 1, or the accelerometers of the suit hub's first batch (0 until
  // one came).
  std::size_t sensors() const;
  // Suit: the site ids of the hub's accelerometers, in its order (empty until the first batch).
  const std::vector<std::uint8_t>& hub_site_ids() const { return site_ids_; }
  // Suit: the serial of an Identity message that came since the last call (trailing zeros cut);
  // nullopt when none did.
  std::optional<std::string> take_identity();
  // Set once an Xbus device proves to send no sensor-frame Acceleration (only FreeAcceleration
  // or AccelerationHR: xbus::AccelerationPicker): why, and what to configure. The device must
  // be given up, not reconnected.
  std::optional<std::string> take_refusal();
  // At the end of the stream: the refusal the device earned so far without reaching its span
  // (only FreeAcceleration or AccelerationHR came, for less than a second); nullopt otherwise.
  std::optional<std::string> refusal_at_end() const;

  // Totals over every connection.
  std::uint64_t checksum_errors() const;  // bad checksums / CRCs / COBS errors / too long
  std::uint64_t bytes_skipped() const;    // garbage the decoders threw away
  std::uint64_t sequence_gaps() const;    // samples the device counted but never sent
  // Suit: accelerometer blocks of a site the first batch did not have (not used, counted).
  std::uint64_t unknown_sites() const { return unknown_sites_; }
  // What the decoders dropped inside good frames, over every connection: Xbus items of a wrong
  // size, not finite (NaN, inf) or running past their message (the message is then not
  // recorded: its items may be shifted), WitMotion packet headers of an unknown type, HID
  // values outside their logical range.
  DecodeDrops drops() const;

 private:
  Protocol protocol_;
  witmotion::Decoder wit_;
  bool wit_has_time_ = false;
  std::uint64_t wit_time_us_ = 0;
  xbus::Decoder xb_;
  std::optional<std::uint16_t> xb_counter_;
  suit::Decoder su_;
  std::optional<hid::AccelerometerDecoder> hid_;
  std::vector<std::uint8_t> site_ids_;
  std::optional<std::string> identity_;
  xbus::AccelerationPicker xb_pick_;
  std::optional<std::string> refusal_;
  // Totals of decoders replaced at reconnection.
  std::uint64_t old_bad_ = 0, old_skipped_ = 0, old_gaps_ = 0, xb_gaps_ = 0;
  std::uint64_t unknown_sites_ = 0;
  DecodeDrops xbus_drops_;  // Xbus's (per message status, not decoder stats), all connections
  DecodeDrops old_drops_;   // WitMotion's and HID's of decoders replaced at reconnection
};

}  // namespace takens::drivers
