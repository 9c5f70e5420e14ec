// SPDX-License-Identifier: Apache-2.0
// A live session: every device of the command line read on its own thread, its samples put on
// one clock and assembled into synchronous frames on the caller's thread.
//
// Per device: a Link (the transport), a SampleSource (bytes -> timed samples), a DeviceClock per
// sensor (a restarted device clock re-based) and a ReconnectPolicy: a device that vanishes is
// reported, closed and reopened with back-off, and frames go on meanwhile with its samples
// marked missing. A reopened device must be the one that was there (LinkIdentity: a USB
// adapter's port path and serial number; an MTi's DeviceID, asked for at every opening; a suit
// hub's Identity serial, checked when its Identity comes); another one is refused and reported,
// and the session keeps trying for the first. WitMotion carries no identity, so on a
// pseudo-terminal or a serial port that is not on USB nothing tells two WitMotion sensors apart
// (nor an MTi that does not answer ReqDID): `identity_checked()` says so, and `record` prints it.
//
// Cost: one thread per device, each with a 4 KB read buffer and its decoders; the caller's
// thread runs the frame assembler (allocated once; drivers/README.md, Sizes); samples cross threads
// through one mutex-guarded vector, swapped every 2 ms.
#pragma once

#include "takens/drivers/device_clock.hpp"
#include "takens/drivers/frame_assembler.hpp"
#include "takens/drivers/io/error.hpp"
#include "takens/drivers/io/link.hpp"
#include "takens/drivers/reconnect.hpp"
#include "takens/drivers/sample_source.hpp"
#include "takens/drivers/spec.hpp"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace takens::drivers {

std::uint64_t host_now_us();  // steady clock, microseconds

// Counters of one device, updated by its reader thread.
struct DeviceCounters {
  std::atomic<std::uint64_t> bytes{0};
  std::atomic<std::uint64_t> samples{0};
  std::atomic<std::uint64_t> checksum_errors{0};  // bad checksums / CRCs / COBS errors
  std::atomic<std::uint64_t> bytes_skipped{0};    // garbage the decoder threw away
  std::atomic<std::uint64_t> sequence_gaps{0};    // samples the device counted but never sent
  std::atomic<std::uint64_t> disconnects{0};
  std::atomic<std::uint64_t> reconnects{0};
  std::atomic<std::uint64_t> other_device{0};     // reopened, but another (or unproven) device
  std::atomic<std::uint64_t> foreign_samples{0};  // from another suit hub at the name: dropped
  // SampleSource::drops(), copied after every read.
  std::atomic<std::uint64_t> bad_size_items{0}, non_finite_items{0}, cut_off_messages{0},
      unknown_packets{0}, out_of_range_values{0};
  std::atomic<bool> connected{false};
};

struct SessionSettings {
  double rate_hz = 100.0;
  std::uint32_t max_latency_us = 100000;      // assembler: a frame waits at most this long
  std::uint32_t discovery_timeout_ms = 3000;  // a suit hub must send a batch within this
  std::uint32_t backoff_min_ms = 100, backoff_max_ms = 2000;
  // Configure the devices at every (re)connection: Xbus GoToConfig -> ReqDID ->
  // SetOutputConfiguration (PacketCounter, SampleTimeFine, Acceleration at rate_hz) ->
  // GoToMeasurement with acks and retries; WitMotion unlock, output content (time,
  // acceleration) and rate (no acks exist). Without it an MTi is still taken to config mode
  // and back at every opening, for its DeviceID (GoToConfig -> ReqDID -> GoToMeasurement).
  bool configure = false;
  // Set (by a signal handler, say) to end a suit hub's discovery or a configuration early.
  const std::atomic<bool>* cancel = nullptr;
  // Device events (disconnects, reconnects, refusals), called on the caller's thread in run().
  std::function<void(const std::string&)> on_event;
};

class Device;

class Session {
 public:
  // Opens every device (a suit hub is read until its first batch names its sensors). An Error
  // names the device that could not be opened, or says what is wrong with the settings.
  static Result<std::unique_ptr<Session>> open(const std::vector<DeviceSpec>& specs,
                                               const SessionSettings& settings);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // One name per sensor, in assembler order: the spec's =SITE, the hub's site ids, or
  // `fallback(i)` for sensor i (the caller's default naming).
  std::vector<std::string> site_names(
      const std::function<std::string(std::size_t)>& fallback) const;
  std::size_t sensors() const { return sensors_; }

  // Starts the readers and calls on_frame(frame, arrival_us) for every frame until `stop()`
  // returns true; arrival_us is the host time of the last sample that arrived before the frame
  // was released. `tick()` runs about every 2 ms (status lines). Readers are joined on return,
  // and every sample they received goes into the frames given before it returns.
  void run(const std::function<void(const Frame&, std::uint64_t arrival_us)>& on_frame,
           const std::function<bool()>& stop, const std::function<void()>& tick);

  // Why a device was refused (it sends no sensor-frame Acceleration: a configuration error, not
  // an outage), the first one: "SPEC: why"; empty while none was. Set by the readers during
  // run() and when they end; a recording of such a session is not a log of acceleration.
  std::string refusal() const;

  const AssemblerStats& assembler_stats() const { return assembler_->stats(); }
  std::uint64_t period_us() const { return assembler_->period_us(); }
  // Sums over the devices.
  std::uint64_t checksum_errors() const;
  std::uint64_t samples() const;
  std::uint64_t disconnects() const;
  std::uint64_t reconnects() const;
  std::uint64_t sequence_gaps() const;
  std::uint64_t other_devices() const;    // reopenings refused: another device at the name
  std::uint64_t foreign_samples() const;  // samples of another suit hub, dropped
  DecodeDrops decode_drops() const;       // what the decoders dropped inside good frames
  const std::vector<std::unique_ptr<Device>>& devices() const { return devices_; }

 private:
  friend class Device;
  explicit Session(const SessionSettings& settings) : settings_(settings) {}
  struct Queued {
    std::size_t sensor;
    TimedSample sample;
  };
  void post(std::size_t sensor, const TimedSample& s);
  void post_event(std::string text);
  void refuse(const std::string& why);
  void deliver_events();

  SessionSettings settings_;
  std::vector<std::unique_ptr<Device>> devices_;
  std::size_t sensors_ = 0;
  std::optional<FrameAssembler> assembler_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::string refusal_;
  std::vector<Queued> queue_;
  std::vector<std::string> events_;
};

// A device's reader (public for the counters and the name; made by Session).
class Device {
 public:
  Device(const DeviceSpec& spec, Session& session);
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;
  const DeviceSpec& spec() const { return spec_; }
  const DeviceCounters& counters() const { return counters_; }
  std::size_t sensors() const { return source_.sensors(); }
  const std::vector<std::uint8_t>& hub_site_ids() const { return source_.hub_site_ids(); }
  // What tells this device from another at its name: "USB 1-2 serial A1B2", "suit hub serial
  // FAKE0001", "MTi DeviceID 037003F8", or nullopt when nothing does (WitMotion, or an MTi that
  // gave no DeviceID, on a pty or a non-USB port).
  std::optional<std::string> identity() const;
  bool identity_checked() const { return identity().has_value(); }

 private:
  friend class Session;
  Outcome open_first();  // the first open, and a suit hub's discovery
  bool try_open(std::string& why);
  bool configure_witmotion(std::string& why);  // on the open serial link
  bool open_xbus(std::string& why);            // DeviceID (checked), configuration
  bool cancelled() const;
  void start();
  void stop();
  void loop();
  void wait_ms(std::uint32_t ms);
  void handle(std::span<const std::uint8_t> bytes, std::uint64_t arrival_us);
  void release(bool finish);

  DeviceSpec spec_;
  Session& session_;
  std::size_t base_ = 0;
  Link link_;
  SampleSource source_;
  LinkIdentity first_identity_;
  bool have_first_identity_ = false;
  IdentityCheck hub_serial_;        // suit: the first Identity's serial
  bool awaiting_identity_ = false;  // suit: another hub was here; take nothing until it is ours
  IdentityCheck device_id_;         // Xbus: the first DeviceID answered
  std::vector<DeviceClock> clocks_;
  std::vector<SourceSample> decoded_;
  std::vector<TimedSample> released_;
  DeviceCounters counters_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

}  // namespace takens::drivers
