// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/proto/hid_sensor.hpp"

#include <cmath>

namespace takens::drivers::hid {

std::optional<double> acceleration_unit_mps2(std::uint32_t unit) {
  switch (unit) {
    case kUnitNone:
    case kUnitSensorG:
      return 9.80665;
    case kUnitSensorMps2:
      return 1.0;
    case kUnitEnglishInPerS2:
      return 0.0254;
    default:
      return std::nullopt;
  }
}

const char* describe(FindStatus s) {
  switch (s) {
    case FindStatus::kOk:
      return "an Accelerometer 3D with three axes";
    case FindStatus::kNoAccelerometer:
      return "no HID sensor accelerometer (Accelerometer 3D, usage page 0x20) in the descriptor";
    case FindStatus::kMissingAxis:
      return "the Accelerometer 3D has fewer than three acceleration axes in its input reports";
    case FindStatus::kAxesInDifferentReports:
      return "the accelerometer's axes are in different reports";
    case FindStatus::kUnsupportedUnit:
      return "the accelerometer's Unit is not an acceleration (G, m/s^2 0xE011, in/s^2 0xE013)";
    case FindStatus::kNotSensorData:
      return "acceleration usages only in Constant fields or outside an Accelerometer 3D "
             "collection (a vendor report, e.g. a gamepad's): not read, their scale is not given";
  }
  return "unknown status";
}

namespace {
bool is_acceleration_usage(const Field& f) {
  for (std::size_t e = 0; e < f.usages.size() && e < f.count; ++e)
    if (f.usages[e] >= kUsageAccelerationX && f.usages[e] <= kUsageAccelerationZ) return true;
  return false;
}
}  // namespace

FindStatus find_accelerometer(const ReportLayout& layout, AccelerometerLayout& out) {
  const std::uint32_t want[3] = {kUsageAccelerationX, kUsageAccelerationY, kUsageAccelerationZ};
  const Field* found[3] = {nullptr, nullptr, nullptr};
  std::size_t element[3] = {0, 0, 0};
  bool any = false, not_data = false;
  for (const auto& f : layout.fields) {
    if (f.type != ReportType::kInput) continue;
    if (f.is_constant() || !f.is_variable() ||
        !layout.within(f.collection, kUsageAccelerometer3D)) {
      // Declared, but not as sensor data: not read (see the header).
      not_data = not_data || is_acceleration_usage(f);
      continue;
    }
    any = true;
    for (std::size_t a = 0; a < 3; ++a) {
      if (found[a]) continue;
      for (std::size_t e = 0; e < f.usages.size() && e < f.count; ++e)
        if (f.usages[e] == want[a]) {
          found[a] = &f;
          element[a] = e;
          break;
        }
    }
  }
  if (!any) return not_data ? FindStatus::kNotSensorData : FindStatus::kNoAccelerometer;
  if (!found[0] || !found[1] || !found[2]) return FindStatus::kMissingAxis;
  if (found[0]->report_id != found[1]->report_id || found[0]->report_id != found[2]->report_id)
    return FindStatus::kAxesInDifferentReports;
  AccelerometerLayout l;
  l.report_id = found[0]->report_id;
  l.uses_report_ids = layout.uses_report_ids;
  l.report_size = layout.report_size(ReportType::kInput, l.report_id);
  for (std::size_t a = 0; a < 3; ++a) {
    const Field& f = *found[a];
    const auto unit = acceleration_unit_mps2(f.unit);
    if (!unit) return FindStatus::kUnsupportedUnit;
    l.axes[a].bit_offset = f.bit_offset + f.bit_size * static_cast<std::uint32_t>(element[a]);
    l.axes[a].bit_size = f.bit_size;
    l.axes[a].is_signed = f.is_signed();
    l.axes[a].logical_min = f.logical_min;
    l.axes[a].logical_max = f.logical_max;
    l.axes[a].scale_mps2 = *unit * std::pow(10.0, f.unit_exponent);
  }
  out = l;
  return FindStatus::kOk;
}

std::optional<AccelSample> AccelerometerDecoder::decode(std::span<const std::uint8_t> report) {
  std::span<const std::uint8_t> data = report;
  if (layout_.uses_report_ids) {
    if (report.empty() || report[0] != layout_.report_id) {
      ++stats_.other_report_id;
      return std::nullopt;
    }
    data = report.subspan(1);
  }
  if (report.size() < layout_.report_size) {
    ++stats_.too_short;
    return std::nullopt;
  }
  AccelSample s;
  for (std::size_t a = 0; a < 3; ++a) {
    const AxisField& ax = layout_.axes[a];
    const std::uint64_t start = ax.bit_offset, end = start + ax.bit_size;
    if (ax.bit_size == 0 || ax.bit_size > 32 || (end + 7) / 8 > data.size()) {
      ++stats_.too_short;
      return std::nullopt;
    }
    const std::size_t first = static_cast<std::size_t>(start / 8);
    const std::size_t last = static_cast<std::size_t>((end - 1) / 8);
    std::uint64_t acc = 0;
    for (std::size_t b = last + 1; b-- > first;) acc = (acc << 8) | data[b];
    std::uint64_t v = (acc >> (start % 8)) & ((std::uint64_t{1} << ax.bit_size) - 1);
    if (ax.is_signed && ((v >> (ax.bit_size - 1)) & 1u)) v |= ~std::uint64_t{0} << ax.bit_size;
    s.raw[a] = static_cast<std::int64_t>(v);
    // A range bounds only when it is one: not 0..0 (none given), nor a signed range ending below
    // zero (the AMD SFH descriptor declares X and Y with Logical Maximum 0xFFFFFFFF, read as -1).
    const bool ranged =
        ax.logical_min < ax.logical_max && (ax.logical_min >= 0 || ax.logical_max > 0);
    if (ranged && (s.raw[a] < ax.logical_min || s.raw[a] > ax.logical_max)) {
      ++stats_.out_of_range;
      return std::nullopt;
    }
    s.accel_mps2[a] = static_cast<double>(s.raw[a]) * ax.scale_mps2;
  }
  ++stats_.reports_ok;
  return s;
}

}  // namespace takens::drivers::hid
