// Live devices for `takens record` and `takens anticipate`: device specs, one reader thread per
// device (open, read, decode, reconnect with back-off), and a session that feeds every sensor's
// timestamped samples into the frame assembler and hands out synchronous frames.
//
// A spec addresses one device: `witmotion:/dev/ttyUSB0@115200`, `xbus:/dev/ttyUSB1@921600`,
// `hid:/dev/hidraw3`, `suit:usb:1-2` (the hub's USB port path), `suit:/dev/ttyACM0@921600`,
// optionally followed by `=SITE` (a suit hub: `=Site1,Site2,...` in the hub's sensor order).
//
// Threads: each device's reader decodes on its own thread and queues samples (with the host
// arrival time, and the device's own time where the protocol has one: WitMotion's 0x50 time
// packet before an acceleration packet, Xbus SampleTimeFine, the suit batch timestamp); the
// caller's thread runs the assembler. A device clock that jumps back (a device that restarted)
// or far ahead is re-based so that it continues from where it was by the host's elapsed time.
// A device that vanishes is reported, closed and reopened with back-off (0.1 s doubling to 2 s);
// frames go on meanwhile with its samples marked missing.
#pragma once

#include "takens/drivers/frame_assembler.hpp"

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

namespace takens::cli::live {

enum class Protocol { kWitmotion, kXbus, kHid, kSuit };

struct DeviceSpec {
  Protocol protocol = Protocol::kWitmotion;
  std::string path;        // serial or hidraw node; for a suit hub on USB, its port path "1-2"
  bool usb = false;        // suit:usb:PORT
  std::uint32_t baud = 0;  // serial only
  std::vector<std::string> sites;  // from =SITE (several for a suit hub); empty: not given
  std::string text;                // the spec as written
};

// Throws sim::Error on a malformed spec.
DeviceSpec parse_spec(const std::string& text);
const char* protocol_name(Protocol p);
std::uint32_t default_baud(Protocol p);
// "witmotion:/dev/pts/3@115200" (+ "=SITE" when site is not empty).
std::string format_spec(Protocol p, const std::string& path, std::uint32_t baud,
                        const std::string& site = "");

// The suit protocol's site ids (docs/suit-protocol.md) and Takens' site names.
std::string suit_site_name(std::uint8_t id);
// 0 when the name has no id (then the fake hub numbers it from 32 up).
std::uint8_t suit_site_id(const std::string& name);

std::uint64_t now_us();  // steady clock, microseconds

// SIGINT/SIGTERM set a flag (nothing else happens in the handler).
void install_stop_signals();
bool stop_requested();

// Counters of one device, updated by its reader thread.
struct DeviceCounters {
  std::atomic<std::uint64_t> bytes{0};
  std::atomic<std::uint64_t> samples{0};
  std::atomic<std::uint64_t> checksum_errors{0};  // bad checksums / CRCs / COBS errors
  std::atomic<std::uint64_t> bytes_skipped{0};    // garbage the decoder threw away
  std::atomic<std::uint64_t> sequence_gaps{0};    // samples the device counted but never sent
  std::atomic<std::uint64_t> disconnects{0};
  std::atomic<std::uint64_t> reconnects{0};
  std::atomic<bool> connected{false};
};

struct SessionOptions {
  double rate_hz = 100.0;
  std::uint32_t max_latency_us = 100000;      // assembler: a frame waits at most this long
  std::uint32_t discovery_timeout_ms = 3000;  // a suit hub must send a batch within this
  std::uint32_t backoff_min_ms = 100, backoff_max_ms = 2000;
  bool report_to_stderr = true;  // device events (disconnects, reconnects) as they happen
  // Configure the devices at every (re)connection: Xbus GoToConfig -> SetOutputConfiguration
  // (PacketCounter, SampleTimeFine, Acceleration at rate_hz) -> GoToMeasurement with acks and
  // retries; WitMotion unlock, output content (time, acceleration) and rate (no acks exist).
  bool configure = false;
};

class Device;

class Session {
 public:
  // Opens every device (a suit hub is read until its first batch names its sensors); throws
  // sim::Error when a device cannot be opened or a hub says nothing.
  Session(const std::vector<DeviceSpec>& specs, const SessionOptions& options);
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
  // was released. `tick()` runs about every 2 ms (status lines). Readers are joined on return.
  void run(const std::function<void(const drivers::Frame&, std::uint64_t arrival_us)>& on_frame,
           const std::function<bool()>& stop, const std::function<void()>& tick);

  const drivers::AssemblerStats& assembler_stats() const { return assembler_->stats(); }
  std::uint64_t period_us() const { return assembler_->period_us(); }
  // Sums over the devices.
  std::uint64_t checksum_errors() const;
  std::uint64_t samples() const;
  std::uint64_t disconnects() const;
  std::uint64_t reconnects() const;
  std::uint64_t sequence_gaps() const;
  const std::vector<std::unique_ptr<Device>>& devices() const { return devices_; }

 private:
  friend class Device;
  struct Queued {
    std::size_t sensor;
    drivers::TimedSample sample;
  };
  void post(std::size_t sensor, const drivers::TimedSample& s);
  void post_event(std::string text);
  void print_events();

  SessionOptions options_;
  std::vector<std::unique_ptr<Device>> devices_;
  std::size_t sensors_ = 0;
  std::optional<drivers::FrameAssembler> assembler_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Queued> queue_;
  std::vector<std::string> events_;
  std::atomic<bool> stopping_{false};
};

// The session `record` and `anticipate` open: the command line's specs parsed, then the devices
// opened at `rate_hz` frames per second, a frame waiting at most `max_latency_s` for a late
// sensor, configured at every connection when `configure`. Throws sim::Error on a malformed spec
// or a device that cannot be opened. (Returned by value: guaranteed copy elision, as Session
// cannot move.)
Session open_session(const std::vector<std::string>& specs, double rate_hz, double max_latency_s,
                     bool configure);

// A device's reader (public for the counters and the name; made by Session).
class Device {
 public:
  Device(const DeviceSpec& spec, Session& session);
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;
  const DeviceSpec& spec() const { return spec_; }
  const DeviceCounters& counters() const { return counters_; }
  std::size_t sensors() const { return site_ids_.empty() ? 1 : site_ids_.size(); }
  const std::vector<std::uint8_t>& hub_site_ids() const { return site_ids_; }

 private:
  friend class Session;
  struct Link;
  struct Decoders;
  void open_or_throw();  // the first open, and a suit hub's discovery
  bool try_open(std::string& why);
  bool configure(std::string& why);  // on the open serial link
  void start();
  void stop();
  void loop();
  void handle(const std::uint8_t* data, std::size_t n, std::uint64_t arrival_us, bool discover);
  // Samples of one read are collected, then re-based and queued together.
  void emit(std::size_t local, std::uint64_t arrival_us, bool has_time, std::uint64_t device_us,
            const std::array<double, 3>& a);
  void flush_chunk();

  DeviceSpec spec_;
  Session& session_;
  std::size_t base_ = 0;
  std::vector<std::uint8_t> site_ids_;  // suit hub: the sensors' site ids, in order
  std::unique_ptr<Link> link_;
  std::unique_ptr<Decoders> dec_;
  struct Continuity {
    bool init = false;
    std::int64_t adjust_us = 0, last_virtual_us = 0, last_arrival_us = 0;
    bool settling = false;  // re-basing: samples held until settle_until_us
    std::int64_t settle_until_us = 0;
    std::vector<drivers::TimedSample> held;
  };
  std::vector<Continuity> clocks_;
  struct ChunkSample {
    std::size_t local;
    drivers::TimedSample s;
  };
  std::vector<ChunkSample> chunk_;
  DeviceCounters counters_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

}  // namespace takens::cli::live
