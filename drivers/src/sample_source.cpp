// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/sample_source.hpp"

#include "takens/drivers/proto/witmotion_time.hpp"

#include <algorithm>

namespace takens::drivers {

std::size_t SampleSource::sensors() const {
  return protocol_ == Protocol::kSuit ? site_ids_.size() : 1;
}

std::uint64_t SampleSource::checksum_errors() const {
  return old_bad_ + wit_.stats().bad_checksum + xb_.stats().bad_checksum + xb_.stats().too_long +
         su_.stats().bad_crc + su_.stats().cobs_errors;
}

std::uint64_t SampleSource::bytes_skipped() const {
  return old_skipped_ + wit_.stats().bytes_skipped + xb_.stats().bytes_skipped +
         su_.stats().bytes_skipped;
}

std::uint64_t SampleSource::sequence_gaps() const {
  return old_gaps_ + xb_gaps_ + su_.stats().sequence_gaps;
}

std::optional<std::string> SampleSource::take_identity() {
  auto id = std::move(identity_);
  identity_.reset();
  return id;
}

std::optional<std::string> SampleSource::take_refusal() {
  auto r = std::move(refusal_);
  refusal_.reset();
  return r;
}

std::optional<std::string> SampleSource::refusal_at_end() const {
  if (const char* why = xb_pick_.refusal_at_end()) return why;
  return std::nullopt;
}

DecodeDrops SampleSource::drops() const {
  DecodeDrops d = xbus_drops_;
  d.unknown_packets = old_drops_.unknown_packets + wit_.stats().unknown_type_headers;
  d.out_of_range_values = old_drops_.out_of_range_values + (hid_ ? hid_->stats().out_of_range : 0);
  return d;
}

void SampleSource::renew() {
  old_bad_ = checksum_errors();
  old_skipped_ = bytes_skipped();
  old_gaps_ = sequence_gaps();
  old_drops_.unknown_packets += wit_.stats().unknown_type_headers;
  xb_gaps_ = 0;
  wit_ = {};
  wit_has_time_ = false;
  xb_ = {};
  xb_counter_.reset();
  xb_pick_.reset();
  su_ = {};
}

void SampleSource::feed(std::span<const std::uint8_t> in, std::uint64_t arrival_us,
                        std::vector<SourceSample>& out) {
  auto emit = [&](std::size_t sensor, bool has_time, std::uint64_t device_us,
                  const std::array<double, 3>& a) {
    SourceSample s;
    s.sensor = sensor;
    s.sample.arrival_us = arrival_us;
    s.sample.accel_mps2 = a;
    s.sample.has_device_time = has_time;
    s.sample.device_time_us = device_us;
    out.push_back(s);
  };
  switch (protocol_) {
    case Protocol::kWitmotion:
      while (auto p = wit_.next(in)) {
        if (const auto t = witmotion::as_time(*p)) {
          wit_time_us_ = witmotion::time_us(*t);
          wit_has_time_ = true;
        } else if (const auto a = witmotion::as_acceleration(*p)) {
          emit(0, wit_has_time_, wit_time_us_, a->accel_mps2);
          wit_has_time_ = false;  // a time packet belongs to the one output cycle
        }
      }
      break;
    case Protocol::kXbus:
      while (auto m = xb_.next(in)) {
        if (!m->is(xbus::Mid::kMtData2)) continue;
        xbus::MtData2 v;
        const xbus::MtData2Status status = xbus::decode_mtdata2(m->data, v);
        xbus_drops_.bad_size_items += status.bad_size;
        xbus_drops_.non_finite_items += status.non_finite;
        if (status.truncated) {
          ++xbus_drops_.cut_off_messages;
          continue;
        }
        if (v.packet_counter) {
          if (xb_counter_) {
            const auto gap = static_cast<std::uint16_t>(*v.packet_counter - *xb_counter_ - 1);
            if (gap < 0x8000) xb_gaps_ += gap;
          }
          xb_counter_ = v.packet_counter;
        }
        // Only sensor-frame Acceleration is recorded: FreeAcceleration (gravity removed, earth
        // frame) and AccelerationHR are other quantities (xbus.hpp, AccelerationPicker).
        const auto p = xb_pick_.pick(v);
        if (p.action == xbus::AccelerationPicker::Action::kRecord)
          emit(0, p.has_time, p.device_time_us, p.accel_mps2);
        else if (p.action == xbus::AccelerationPicker::Action::kRefuse && !refusal_)
          refusal_ = p.message;
      }
      break;
    case Protocol::kSuit:
      while (const auto* m = su_.next(in)) {
        if (m->header.type == suit::MessageType::kIdentity) {
          const auto& sr = m->identity.serial;
          const auto end = std::find(sr.begin(), sr.end(), '\0');
          identity_ = std::string(sr.begin(), end);
          continue;
        }
        if (m->header.type != suit::MessageType::kSampleBatch) continue;
        const auto& b = m->batch;
        if (site_ids_.empty())  // the first batch names the hub's sensors
          for (std::size_t s = 0; s < b.sensor_count; ++s)
            if (b.sensors[s].kind == suit::SensorKind::kAccelerometer)
              site_ids_.push_back(b.sensors[s].site_id);
        for (std::size_t s = 0; s < b.sensor_count; ++s) {
          const auto& blk = b.sensors[s];
          if (blk.kind != suit::SensorKind::kAccelerometer || (blk.flags & suit::kFlagMissing))
            continue;
          const auto it = std::find(site_ids_.begin(), site_ids_.end(), blk.site_id);
          if (it == site_ids_.end()) {  // a sensor the hub did not have at the start
            ++unknown_sites_;
            continue;
          }
          const auto local = static_cast<std::size_t>(it - site_ids_.begin());
          for (std::size_t k = 0; k < b.sample_count; ++k)
            emit(local, true, m->header.timestamp_us + k * std::uint64_t{b.sample_period_us},
                 {blk.value(k, 0), blk.value(k, 1), blk.value(k, 2)});
        }
      }
      break;
    case Protocol::kHid:
      if (hid_)
        if (const auto a = hid_->decode(in)) emit(0, false, 0, a->accel_mps2);
      break;
  }
}

}  // namespace takens::drivers
