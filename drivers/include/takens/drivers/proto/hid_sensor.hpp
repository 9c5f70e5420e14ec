// SPDX-License-Identifier: Apache-2.0
// HID sensor accelerometers (HID Sensor Usage Tables: usage page 0x20, Accelerometer 3D 0x73,
// Acceleration Axis X/Y/Z 0x0453..0x0455): finds the three axes in a parsed report descriptor
// and decodes input reports to m/s^2. Units follow the HID Sensor Usages document, not HID
// 1.11's unit table, on the Sensors page: no Unit item means the usage's default (G for
// acceleration), and Unit 0xE011 (bytes 66 11 E0, which HID 1.11 would read as SI-linear
// cm/s^2) is m/s^2, as Linux's hid-sensor drivers read it. The Unit Exponent scales by a power of
// ten (often 0x0E = -2).
//
// Only data fields are read: an acceleration usage in a Constant field, or outside an
// Accelerometer 3D collection (a gamepad's vendor collection declaring Input(Const, Var, Abs)),
// is not read (kNotSensorData): Constant tells a host the field is not data, and such fields
// carry vendor raw counts whose scale the descriptor does not give.
//
// Cost: find_accelerometer() walks the layout once. AccelerometerDecoder::decode() reads three
// fields of one report: no allocation, a few dozen operations, never past the report.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "takens/drivers/proto/hid_descriptor.hpp"

namespace takens::drivers::hid {

inline constexpr std::uint32_t kUsageAccelerometer3D = 0x00200073;
inline constexpr std::uint32_t kUsageAccelerationX = 0x00200453;
inline constexpr std::uint32_t kUsageAccelerationY = 0x00200454;
inline constexpr std::uint32_t kUsageAccelerationZ = 0x00200455;

// Units understood for acceleration on the Sensors page.
inline constexpr std::uint32_t kUnitNone = 0;                 // the usage's default: G
inline constexpr std::uint32_t kUnitSensorG = 0x1A;           // HID_USAGE_SENSOR_UNITS_DEPRECATED_G
inline constexpr std::uint32_t kUnitSensorMps2 = 0xE011;      // Sensor Usages: m/s^2 (66 11 E0)
inline constexpr std::uint32_t kUnitEnglishInPerS2 = 0xE013;  // English linear, L T^-2: in/s^2
// m/s^2 per unit (before the exponent) of a Sensors-page acceleration field, or nullopt for a
// unit that is not an acceleration.
std::optional<double> acceleration_unit_mps2(std::uint32_t unit);

struct AxisField {
  std::uint32_t bit_offset = 0;  // of the element, in the report data after the id byte
  std::uint32_t bit_size = 0;
  bool is_signed = false;
  double scale_mps2 = 0.0;  // m/s^2 per count: unit * 10^exponent
  // The field's Logical Minimum and Maximum: a value outside them is no reading (a sensor's
  // "invalid" marker, -32768 beside a minimum of -32767), as Android's HID sensor HAL treats it.
  std::int64_t logical_min = 0, logical_max = 0;
};

struct AccelerometerLayout {
  std::uint8_t report_id = 0;
  bool uses_report_ids = false;
  std::size_t report_size = 0;  // bytes, including the id byte when ids are used
  std::array<AxisField, 3> axes{};
};

enum class FindStatus : std::uint8_t {
  kOk,
  kNoAccelerometer,  // no Accelerometer 3D collection with input fields
  kMissingAxis,      // fewer than three acceleration axes in input reports
  kAxesInDifferentReports,
  kUnsupportedUnit,
  kNotSensorData,  // acceleration usages only in Constant fields or outside Accelerometer 3D
};
// What a status means, for a message to the user.
const char* describe(FindStatus s);

FindStatus find_accelerometer(const ReportLayout& layout, AccelerometerLayout& out);

struct AccelSample {
  std::array<double, 3> accel_mps2{};
  std::array<std::int64_t, 3> raw{};
};

struct AccelStats {
  std::uint64_t reports_ok = 0;
  std::uint64_t other_report_id = 0;  // reports of other ids (other sensors, feature replies)
  std::uint64_t too_short = 0;        // the accelerometer's id but fewer bytes than its layout
  std::uint64_t out_of_range = 0;     // an axis outside its logical range: no sample
};

class AccelerometerDecoder {
 public:
  explicit AccelerometerDecoder(const AccelerometerLayout& l) : layout_(l) {}
  // One input report as read from hidraw/hidapi (with the id byte first when ids are used).
  std::optional<AccelSample> decode(std::span<const std::uint8_t> report);
  const AccelStats& stats() const { return stats_; }
  const AccelerometerLayout& layout() const { return layout_; }

 private:
  AccelerometerLayout layout_;
  AccelStats stats_;
};

}  // namespace takens::drivers::hid
