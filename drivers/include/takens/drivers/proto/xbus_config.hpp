// SPDX-License-Identifier: Apache-2.0
// The Xbus configuration sequence GoToConfig -> [ReqDID] -> [SetOutputConfiguration] ->
// GoToMeasurement as a pure state machine: it is fed decoded messages and the current time and
// says which bytes to send next. Each request waits for its acknowledgement (MID + 1) for
// `timeout_ms`, is re-sent up to `max_retries` times, and an Error message (0x42) ends the
// sequence with the device's code. ReqDID (asked for with request_device_id) is the exception:
// a device that does not answer it, or answers with an Error, has no known DeviceID and the
// sequence goes on, so that the device is always taken back to measurement. With no outputs the
// sequence only asks for the DeviceID (identify_settings()): what a session does at every
// opening of an MTi, to tell it from another MTi at the same name.
//
// Cost: no I/O, no allocation; the pending request (at most kMaxRequestSize bytes) is held inside.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "takens/drivers/proto/xbus.hpp"

namespace takens::drivers::xbus {

struct ConfiguratorSettings {
  static constexpr std::size_t kMaxOutputs = 16;
  std::array<OutputSetting, kMaxOutputs> outputs{};
  std::size_t output_count = 0;
  std::uint32_t timeout_ms = 500;  // per attempt
  std::uint8_t max_retries = 3;    // re-sends after the first attempt
  bool request_device_id = false;  // ReqDID in config mode (device_id() holds the answer)
};

// Acceleration (float32, ENU) at rate_hz plus PacketCounter and SampleTimeFine with every sample.
ConfiguratorSettings acceleration_settings(std::uint16_t rate_hz);
// Only the DeviceID: GoToConfig -> ReqDID -> GoToMeasurement, the output configuration left as
// the device has it.
ConfiguratorSettings identify_settings();

class Configurator {
 public:
  enum class State : std::uint8_t {
    kIdle,
    kAwaitConfigAck,
    kAwaitDeviceId,
    kAwaitOutputAck,
    kAwaitMeasurementAck,
    kDone,
    kFailed,
  };
  enum class Failure : std::uint8_t { kNone, kTimeout, kDeviceError, kBadSettings };
  static constexpr std::size_t kMaxRequestSize = 4 + ConfiguratorSettings::kMaxOutputs * 4 + 1;

  explicit Configurator(const ConfiguratorSettings& s) : settings_(s) {}

  // Begins (or restarts) the sequence at time now_ms; the first request is then due.
  void start(std::uint64_t now_ms);
  // Feeds one decoded message received at now_ms.
  void on_message(const Message& m, std::uint64_t now_ms);
  // Bytes to transmit now (empty: nothing to send). Call it regularly; it re-sends a request
  // whose acknowledgement did not come in time, and fails after max_retries re-sends.
  std::span<const std::uint8_t> poll(std::uint64_t now_ms);

  State state() const { return state_; }
  Failure failure() const { return failure_; }
  std::uint8_t device_error() const { return device_error_; }  // code of an Error (0x42)
  std::uint32_t retries() const { return retries_total_; }
  std::uint32_t ignored_messages() const { return ignored_; }  // e.g. MTData2 still streaming
  // Whether the device acknowledged GoToConfig (it speaks Xbus and is in config mode or was).
  bool config_acknowledged() const { return config_acked_; }
  // The DeviceID it answered to ReqDID (nullopt: not asked, not answered, or refused).
  const std::optional<DeviceId>& device_id() const { return device_id_; }
  // The OutputConfiguration the device acknowledged (its data echoes the settings it took).
  std::span<const std::uint8_t> acknowledged_output() const {
    return std::span(ack_output_.data(), ack_output_size_);
  }

 private:
  void enter(State s, std::uint64_t now_ms);
  State after_device_id() const;
  void fail(Failure f);
  ConfiguratorSettings settings_;
  State state_ = State::kIdle;
  Failure failure_ = Failure::kNone;
  std::uint8_t device_error_ = 0;
  std::array<std::uint8_t, kMaxRequestSize> request_{};
  std::size_t request_size_ = 0;
  bool send_due_ = false;
  std::uint64_t deadline_ms_ = 0;
  std::uint8_t attempts_ = 0;
  std::uint32_t retries_total_ = 0;
  std::uint32_t ignored_ = 0;
  bool config_acked_ = false;
  std::optional<DeviceId> device_id_;
  std::array<std::uint8_t, ConfiguratorSettings::kMaxOutputs * 4> ack_output_{};
  std::size_t ack_output_size_ = 0;
};

}  // namespace takens::drivers::xbus
