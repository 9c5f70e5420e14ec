// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/proto/xbus_config.hpp"

#include <algorithm>
#include <cstring>

namespace takens::drivers::xbus {

ConfiguratorSettings acceleration_settings(std::uint16_t rate_hz) {
  ConfiguratorSettings s;
  s.outputs[0] = {data_id::kPacketCounter, 0xFFFF};
  s.outputs[1] = {data_id::kSampleTimeFine, 0xFFFF};
  s.outputs[2] = {data_id::kAcceleration, rate_hz};
  s.output_count = 3;
  return s;
}

ConfiguratorSettings identify_settings() {
  ConfiguratorSettings s;
  s.request_device_id = true;
  return s;
}

void Configurator::fail(Failure f) {
  state_ = State::kFailed;
  failure_ = f;
  send_due_ = false;
}

void Configurator::enter(State s, std::uint64_t now_ms) {
  state_ = s;
  attempts_ = 0;
  send_due_ = true;
  deadline_ms_ = now_ms;
  switch (s) {
    case State::kAwaitConfigAck: {
      const auto m = go_to_config();
      std::memcpy(request_.data(), m.data(), m.size());
      request_size_ = m.size();
      break;
    }
    case State::kAwaitDeviceId: {
      const auto m = req_did();
      std::memcpy(request_.data(), m.data(), m.size());
      request_size_ = m.size();
      break;
    }
    case State::kAwaitOutputAck:
      request_size_ = set_output_configuration(
          std::span<const OutputSetting>(settings_.outputs.data(), settings_.output_count),
          request_);
      if (request_size_ == 0) fail(Failure::kBadSettings);
      break;
    case State::kAwaitMeasurementAck: {
      const auto m = go_to_measurement();
      std::memcpy(request_.data(), m.data(), m.size());
      request_size_ = m.size();
      break;
    }
    default:
      send_due_ = false;
      request_size_ = 0;
      break;
  }
}

Configurator::State Configurator::after_device_id() const {
  return settings_.output_count > 0 ? State::kAwaitOutputAck : State::kAwaitMeasurementAck;
}

void Configurator::start(std::uint64_t now_ms) {
  failure_ = Failure::kNone;
  config_acked_ = false;
  device_id_.reset();
  device_error_ = 0;
  ack_output_size_ = 0;
  retries_total_ = 0;
  ignored_ = 0;
  if ((settings_.output_count == 0 && !settings_.request_device_id) ||
      settings_.output_count > ConfiguratorSettings::kMaxOutputs) {
    fail(Failure::kBadSettings);
    return;
  }
  enter(State::kAwaitConfigAck, now_ms);
}

void Configurator::on_message(const Message& m, std::uint64_t now_ms) {
  if (state_ == State::kIdle || state_ == State::kDone || state_ == State::kFailed) {
    ++ignored_;
    return;
  }
  if (state_ == State::kAwaitDeviceId && (m.is(Mid::kError) || m.is(Mid::kDeviceId))) {
    device_id_ = xbus::device_id(m);  // an Error, or a malformed answer: no DeviceID, go on
    enter(after_device_id(), now_ms);
    return;
  }
  if (m.is(Mid::kError)) {
    device_error_ = m.data.empty() ? 0 : m.data[0];
    fail(Failure::kDeviceError);
    return;
  }
  switch (state_) {
    case State::kAwaitConfigAck:
      if (m.is(Mid::kGoToConfigAck)) {
        config_acked_ = true;
        enter(settings_.request_device_id ? State::kAwaitDeviceId : after_device_id(), now_ms);
        return;
      }
      break;
    case State::kAwaitOutputAck:
      if (m.is(Mid::kOutputConfiguration)) {
        ack_output_size_ = std::min(m.data.size(), ack_output_.size());
        if (ack_output_size_ > 0) std::memcpy(ack_output_.data(), m.data.data(), ack_output_size_);
        enter(State::kAwaitMeasurementAck, now_ms);
        return;
      }
      break;
    case State::kAwaitMeasurementAck:
      if (m.is(Mid::kGoToMeasurementAck)) {
        enter(State::kDone, now_ms);
        return;
      }
      break;
    default:
      break;
  }
  ++ignored_;
}

std::span<const std::uint8_t> Configurator::poll(std::uint64_t now_ms) {
  if (state_ != State::kAwaitConfigAck && state_ != State::kAwaitDeviceId &&
      state_ != State::kAwaitOutputAck && state_ != State::kAwaitMeasurementAck)
    return {};
  if (!send_due_) {
    if (now_ms < deadline_ms_) return {};
    if (attempts_ <= settings_.max_retries) {
      ++retries_total_;
    } else if (state_ == State::kAwaitDeviceId) {
      enter(after_device_id(), now_ms);  // no DeviceID: the sequence goes on without it
    } else {
      fail(Failure::kTimeout);
      return {};
    }
  }
  ++attempts_;
  send_due_ = false;
  deadline_ms_ = now_ms + settings_.timeout_ms;
  return std::span<const std::uint8_t>(request_.data(), request_size_);
}

}  // namespace takens::drivers::xbus
