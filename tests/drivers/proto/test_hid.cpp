// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "data_path.hpp"

#include "takens/drivers/proto/hid_descriptor.hpp"
#include "takens/drivers/proto/hid_sensor.hpp"
#include "test_util.hpp"

namespace hid = takens::drivers::hid;

namespace {

void put_i32(std::vector<std::uint8_t>& r, std::int32_t v) {
  for (int k = 0; k < 4; ++k)
    r.push_back(static_cast<std::uint8_t>(static_cast<std::uint32_t>(v) >> (8 * k)));
}

}  // namespace

TEST(HidDescriptor, RealAccelerometerDescriptorParses) {
  const auto d = takens::test::amd_accel_descriptor();
  ASSERT_EQ(d.size(), 358u);  // sanity: the whole array was transcribed
  hid::ReportLayout l;
  const auto r = hid::parse_report_descriptor(d, l);
  ASSERT_EQ(r.status, hid::ParseStatus::kOk) << "at " << r.offset;
  EXPECT_TRUE(l.uses_report_ids);
  ASSERT_GE(l.collections.size(), 1u);
  EXPECT_EQ(l.collections[0].usage, hid::kUsageAccelerometer3D);
  EXPECT_EQ(l.collections[0].type, static_cast<std::uint8_t>(hid::CollectionType::kPhysical));
  // 8 feature fields and 6 input fields.
  int inputs = 0, features = 0;
  for (auto& f : l.fields) {
    inputs += f.type == hid::ReportType::kInput;
    features += f.type == hid::ReportType::kFeature;
  }
  EXPECT_EQ(inputs, 6);
  EXPECT_EQ(features, 8);
  EXPECT_EQ(l.report_size(hid::ReportType::kInput, 1), 16u);
  EXPECT_EQ(l.report_size(hid::ReportType::kFeature, 1), 15u);
  // The sensor state input is an array of 7 selectors in a logical collection.
  EXPECT_FALSE(l.fields[8].is_variable());
  EXPECT_EQ(l.fields[8].usages.size(), 7u);
  EXPECT_EQ(l.fields[8].usages[1], 0x00200801u);
}

TEST(HidSensor, FindsAxesOfRealDescriptorAndDecodes) {
  hid::ReportLayout l;
  ASSERT_EQ(hid::parse_report_descriptor(takens::test::amd_accel_descriptor(), l).status,
            hid::ParseStatus::kOk);
  hid::AccelerometerLayout a;
  ASSERT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kOk);
  EXPECT_EQ(a.report_id, 1);
  EXPECT_EQ(a.report_size, 16u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a.axes[i].bit_offset, 16u + 32u * i);
    EXPECT_EQ(a.axes[i].bit_size, 32u);
    EXPECT_TRUE(a.axes[i].is_signed);
    EXPECT_DOUBLE_EQ(a.axes[i].scale_mps2, 9.80665 * 0.01);  // G, exponent 0x0E = -2
  }
  hid::AccelerometerDecoder dec(a);
  std::vector<std::uint8_t> report = {0x01, 0x02 /* ready */, 0x04 /* data updated */};
  put_i32(report, -981);  // -9.81 g
  put_i32(report, 25);
  put_i32(report, 100);
  report.push_back(0);
  auto s = dec.decode(report);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->raw[0], -981);
  EXPECT_NEAR(s->accel_mps2[0], -9.81 * 9.80665, 1e-9);
  EXPECT_NEAR(s->accel_mps2[1], 0.25 * 9.80665, 1e-12);
  EXPECT_NEAR(s->accel_mps2[2], 9.80665, 1e-12);
  // Another report id, and a truncated report: counted, nothing decoded.
  auto other = report;
  other[0] = 2;
  EXPECT_FALSE(dec.decode(other));
  EXPECT_FALSE(dec.decode(std::span(report).first(10)));
  EXPECT_FALSE(dec.decode({}));
  EXPECT_EQ(dec.stats().reports_ok, 1u);
  EXPECT_EQ(dec.stats().other_report_id, 2u);
  EXPECT_EQ(dec.stats().too_short, 1u);
}

// A descriptor written for this test: an application collection, no report ids, extended
// 32-bit usages, a usage range, Push/Pop, a 16-bit signed axis triple with the HID 1.11 unit
// cm/s^2 and a byte-sized exponent, 12-bit packed padding before it.
TEST(HidDescriptor, ExtendedUsagesRangesPushPopUnits) {
  const std::vector<std::uint8_t> d = {
      0x05, 0x20,                          // usage page sensors
      0x09, 0x73,                          // accelerometer 3D
      0xA1, 0x01,                          // collection application
      0xA4,                                //   push
      0x15, 0x00, 0x26, 0xFF, 0x0F,        // logical 0..4095
      0x75, 0x0C, 0x95, 0x01,              // 12 bits x 1
      0x0B, 0x01, 0x02, 0x20, 0x00,        // usage 0x00200201 (sensor state), extended
      0x81, 0x02,                          //   input
      0x75, 0x04, 0x95, 0x01, 0x81, 0x03,  // 4 bits constant padding
      0xB4,                                //   pop: logical range back to 0/0
      0x05, 0x01,  //   usage page generic desktop (ignored by extended usages below)
      0x16, 0x00, 0x80, 0x26, 0xFF, 0x7F,        // logical -32768..32767
      0x75, 0x10, 0x95, 0x03, 0x66, 0x11, 0xE0,  // unit 0xE011: m/s^2 on the Sensors page
      0x55, 0xFE,                    // unit exponent as a signed byte: -2 (so 0.01 m/s^2 per count)
      0x1B, 0x53, 0x04, 0x20, 0x00,  // usage minimum 0x00200453
      0x2B, 0x55, 0x04, 0x20, 0x00,  // usage maximum 0x00200455
      0x81, 0x02,                    //   input
      0xC0,
  };
  hid::ReportLayout l;
  auto r = hid::parse_report_descriptor(d, l);
  ASSERT_EQ(r.status, hid::ParseStatus::kOk) << r.offset;
  EXPECT_FALSE(l.uses_report_ids);
  ASSERT_EQ(l.fields.size(), 3u);
  EXPECT_EQ(l.fields[0].usages, (std::vector<std::uint32_t>{0x00200201}));
  EXPECT_EQ(l.fields[1].logical_max, 4095);  // constant field inside the push
  EXPECT_EQ(l.fields[2].usages, (std::vector<std::uint32_t>{0x00200453, 0x00200454, 0x00200455}));
  EXPECT_EQ(l.fields[2].unit_exponent, -2);
  EXPECT_EQ(l.report_size(hid::ReportType::kInput, 0), 8u);
  hid::AccelerometerLayout a;
  ASSERT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kOk);
  EXPECT_EQ(a.axes[0].bit_offset, 16u);
  EXPECT_DOUBLE_EQ(a.axes[1].scale_mps2, 0.01);  // HID 1.11's cm/s^2 reading gave 1e-4
  hid::AccelerometerDecoder dec(a);
  const std::vector<std::uint8_t> report = {0x01, 0x00, 0x10, 0x27, 0xF0, 0xD8, 0x00, 0x80};
  auto s = dec.decode(report);
  ASSERT_TRUE(s);
  EXPECT_DOUBLE_EQ(s->accel_mps2[0], 100.0);   // 10000 counts
  EXPECT_DOUBLE_EQ(s->accel_mps2[1], -100.0);  // -10000
  EXPECT_DOUBLE_EQ(s->accel_mps2[2], -327.68);
  std::int64_t state = 0;
  ASSERT_TRUE(hid::extract(l.fields[0], 0, report, state));
  EXPECT_EQ(state, 0x001);
}

TEST(HidDescriptor, ErrorsAreReportedWithOffsets) {
  hid::ReportLayout l;
  const std::vector<std::uint8_t> truncated = {0x05, 0x20, 0x27, 0xFF, 0xFF};
  auto r = hid::parse_report_descriptor(truncated, l);
  EXPECT_EQ(r.status, hid::ParseStatus::kTruncated);
  EXPECT_EQ(r.offset, 2u);
  EXPECT_EQ(hid::parse_report_descriptor(std::vector<std::uint8_t>{0xC0}, l).status,
            hid::ParseStatus::kUnbalancedCollection);
  EXPECT_EQ(hid::parse_report_descriptor(std::vector<std::uint8_t>{0xA1, 0x01}, l).status,
            hid::ParseStatus::kUnbalancedCollection);
  EXPECT_EQ(hid::parse_report_descriptor(std::vector<std::uint8_t>{0xB4}, l).status,
            hid::ParseStatus::kStackError);
  EXPECT_EQ(hid::parse_report_descriptor(std::vector<std::uint8_t>{0x75, 0x21}, l).status,
            hid::ParseStatus::kInvalidValue);
  EXPECT_EQ(hid::parse_report_descriptor(std::vector<std::uint8_t>{0x85, 0x00}, l).status,
            hid::ParseStatus::kInvalidValue);
  std::vector<std::uint8_t> deep(17, 0xA4);
  EXPECT_EQ(hid::parse_report_descriptor(deep, l).status, hid::ParseStatus::kStackError);
  // A long item is skipped by its size.
  const std::vector<std::uint8_t> long_item = {0xFE, 0x02, 0x10, 0xAA, 0xBB, 0x05, 0x20};
  EXPECT_EQ(hid::parse_report_descriptor(long_item, l).status, hid::ParseStatus::kOk);
}

TEST(HidSensor, FindStatuses) {
  hid::ReportLayout l;
  hid::AccelerometerLayout a;
  // A gamepad: no accelerometer.
  const std::vector<std::uint8_t> pad = {0x05, 0x01, 0x09, 0x05, 0xA1, 0x01, 0x09, 0x30,
                                         0x75, 0x08, 0x95, 0x01, 0x81, 0x02, 0xC0};
  ASSERT_EQ(hid::parse_report_descriptor(pad, l).status, hid::ParseStatus::kOk);
  EXPECT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kNoAccelerometer);
  // Only X and Y.
  const std::vector<std::uint8_t> two = {0x05, 0x20, 0x09, 0x73, 0xA1, 0x00, 0x0A, 0x53, 0x04, 0x0A,
                                         0x54, 0x04, 0x75, 0x10, 0x95, 0x02, 0x81, 0x02, 0xC0};
  ASSERT_EQ(hid::parse_report_descriptor(two, l).status, hid::ParseStatus::kOk);
  EXPECT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kMissingAxis);
  // Unit: lux (0x00E1 style values are not acceleration).
  const std::vector<std::uint8_t> lux = {0x05, 0x20, 0x09, 0x73, 0xA1, 0x00, 0x66, 0x01,
                                         0x10, 0x1A, 0x53, 0x04, 0x2A, 0x55, 0x04, 0x75,
                                         0x10, 0x95, 0x03, 0x81, 0x02, 0xC0};
  ASSERT_EQ(hid::parse_report_descriptor(lux, l).status, hid::ParseStatus::kOk);
  EXPECT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kUnsupportedUnit);
}

TEST(HidDescriptor, RandomAndMutatedDescriptorsNeverBreakInvariants) {
  const auto real = takens::test::amd_accel_descriptor();
  for (std::uint32_t seed = 1; seed <= 300; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> byte(0, 255);
    std::vector<std::uint8_t> d = real;
    for (int k = 0; k < 1 + byte(rng) % 8; ++k)
      d[static_cast<std::size_t>(byte(rng) * 7 % static_cast<int>(d.size()))] =
          static_cast<std::uint8_t>(byte(rng));
    if (seed % 3 == 0) d.resize(static_cast<std::size_t>(byte(rng)) % d.size());
    hid::ReportLayout l;
    auto r = hid::parse_report_descriptor(d, l);
    if (r.status != hid::ParseStatus::kOk) {
      EXPECT_LE(r.offset, d.size());
      continue;
    }
    for (auto& f : l.fields) {
      EXPECT_LE(f.bit_size, 32u);
      EXPECT_LE(f.usages.size(), hid::kMaxUsagesPerField);
      EXPECT_LT(f.collection, static_cast<int>(l.collections.size()));
    }
    hid::AccelerometerLayout a;
    if (hid::find_accelerometer(l, a) == hid::FindStatus::kOk) {
      hid::AccelerometerDecoder dec(a);
      std::vector<std::uint8_t> rep(static_cast<std::size_t>(byte(rng) % 40));
      for (auto& b : rep) b = static_cast<std::uint8_t>(byte(rng));
      dec.decode(rep);
      EXPECT_EQ(dec.stats().reports_ok + dec.stats().other_report_id + dec.stats().too_short, 1u);
    }
  }
}

// --- Units as the HID Sensor Usages document gives them --------------------------

namespace {

std::vector<std::uint8_t> read_descriptor(const std::filesystem::path& p) {
  std::vector<std::uint8_t> d;
  for (auto& line : takens::test::read_hex_lines(p)) d.insert(d.end(), line.begin(), line.end());
  return d;
}

std::vector<std::uint8_t> spec_accel3() {
  return read_descriptor(takens::test::drivers_data() / "sensor-usages-accel3.hex");
}

// The input report of the spec example: sensor state, event, X, Y, Z (int16 LE), motion.
std::vector<std::uint8_t> spec_report(std::int16_t x, std::int16_t y, std::int16_t z) {
  std::vector<std::uint8_t> r = {0x02, 0x01};
  for (std::int16_t v : {x, y, z}) {
    r.push_back(static_cast<std::uint8_t>(static_cast<std::uint16_t>(v) & 0xFF));
    r.push_back(static_cast<std::uint8_t>(static_cast<std::uint16_t>(v) >> 8));
  }
  r.push_back(0x01);
  return r;
}

}  // namespace

TEST(HidSensorSpec, Accelerometer3DExampleWithoutUnitIsG) {
  const auto d = spec_accel3();
  ASSERT_EQ(d.size(), 344u);
  hid::ReportLayout l;
  const auto r = hid::parse_report_descriptor(d, l);
  ASSERT_EQ(r.status, hid::ParseStatus::kOk) << r.offset;
  EXPECT_FALSE(l.uses_report_ids);
  hid::AccelerometerLayout a;
  ASSERT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kOk);
  EXPECT_EQ(a.report_size, 9u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a.axes[i].bit_offset, 16u + 16u * i);
    EXPECT_EQ(a.axes[i].bit_size, 16u);
    EXPECT_TRUE(a.axes[i].is_signed);
    EXPECT_DOUBLE_EQ(a.axes[i].scale_mps2, 9.80665 * 0.01);  // no unit: G; exponent 0x0E = -2
  }
  hid::AccelerometerDecoder dec(a);
  const auto s = dec.decode(spec_report(0, -100, 100));  // (0, -1 g, +1 g)
  ASSERT_TRUE(s);
  EXPECT_DOUBLE_EQ(s->accel_mps2[0], 0.0);
  EXPECT_DOUBLE_EQ(s->accel_mps2[1], -9.80665);
  EXPECT_DOUBLE_EQ(s->accel_mps2[2], 9.80665);
}

TEST(HidSensorSpec, UnitE011IsMetresPerSecondSquared) {
  // The example with the document's m/s^2 Unit item (66 11 E0) before the first axis.
  auto d = spec_accel3();
  const std::vector<std::uint8_t> x_axis = {0x0A, 0x53, 0x04};
  const auto at = std::search(d.begin(), d.end(), x_axis.begin(), x_axis.end());
  ASSERT_NE(at, d.end());
  d.insert(at, {0x66, 0x11, 0xE0});
  hid::ReportLayout l;
  ASSERT_EQ(hid::parse_report_descriptor(d, l).status, hid::ParseStatus::kOk);
  hid::AccelerometerLayout a;
  ASSERT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kOk);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(a.axes[i].scale_mps2, 0.01);  // not HID 1.11's cm/s^2 (1e-4)
  }
  hid::AccelerometerDecoder dec(a);
  const auto s = dec.decode(spec_report(0, -981, 981));
  ASSERT_TRUE(s);
  EXPECT_DOUBLE_EQ(s->accel_mps2[1], -9.81);
  EXPECT_DOUBLE_EQ(s->accel_mps2[2], 9.81);
  EXPECT_EQ(hid::acceleration_unit_mps2(0xE011), 1.0);
  EXPECT_EQ(hid::acceleration_unit_mps2(hid::kUnitNone), 9.80665);
  EXPECT_EQ(hid::acceleration_unit_mps2(hid::kUnitSensorG), 9.80665);
  EXPECT_FALSE(hid::acceleration_unit_mps2(0x11E0));  // the byte-swapped value is no unit
}

TEST(HidSensorSpec, BundledCopyMatchesSharedData) {
  TAKENS_REQUIRE_SHARED("hid");
  EXPECT_EQ(spec_accel3(),
            read_descriptor(takens::test::shared_data() / "hid" / "sensor-usages-accel3.hex"));
}

// Decision: acceleration usages declared Input(Const, Var, Abs) inside a vendor
// collection (as a real gamepad does) are not read: Constant says "not data", and the scale of
// such vendor counts is not in the descriptor. The status says so.
TEST(HidSensor, ConstantAxesInVendorCollectionAreNotRead) {
  const std::vector<std::uint8_t> pad = {
      0x06, 0x00, 0xFF,                                      // usage page vendor 0xFF00
      0x09, 0x01, 0xA1, 0x01,                                // usage 1, collection application
      0x05, 0x20,                                            //   usage page sensors
      0x0A, 0x53, 0x04, 0x0A, 0x54, 0x04, 0x0A, 0x55, 0x04,  // acceleration X, Y, Z
      0x16, 0x01, 0x80, 0x26, 0xFF, 0x7F,                    //   logical -32767..32767
      0x75, 0x10, 0x95, 0x03, 0x81, 0x03,  //   3 x 16 bits, Input(Const, Var, Abs)
      0xC0};
  hid::ReportLayout l;
  ASSERT_EQ(hid::parse_report_descriptor(pad, l).status, hid::ParseStatus::kOk);
  ASSERT_EQ(l.fields.size(), 1u);
  EXPECT_TRUE(l.fields[0].is_constant());
  hid::AccelerometerLayout a;
  EXPECT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kNotSensorData);
  EXPECT_NE(std::string(hid::describe(hid::FindStatus::kNotSensorData)).find("Constant"),
            std::string::npos);
  // The same fields as data inside a vendor collection: still not an Accelerometer 3D.
  auto data = pad;
  data[data.size() - 2] = 0x02;  // Input(Data, Var, Abs)
  ASSERT_EQ(hid::parse_report_descriptor(data, l).status, hid::ParseStatus::kOk);
  EXPECT_EQ(hid::find_accelerometer(l, a), hid::FindStatus::kNotSensorData);
}

namespace {

// A value outside the field's logical range is no reading (-32768 where the minimum is -32767:
// a sensor's invalid marker, which would read as -3213 m/s^2): counted, not decoded.
TEST(HidSensor, AValueOutsideTheLogicalRangeIsInvalid) {
  hid::AccelerometerLayout a;
  a.report_size = 6;
  for (std::uint32_t i = 0; i < 3; ++i)
    a.axes[i] = {16 * i, 16, true, 9.80665 / 100, -32767, 32767};
  hid::AccelerometerDecoder dec(a);
  const std::vector<std::uint8_t> invalid = {0x00, 0x80, 0x10, 0x00, 0x20, 0x00};
  EXPECT_FALSE(dec.decode(invalid));
  EXPECT_EQ(dec.stats().out_of_range, 1u);
  const std::vector<std::uint8_t> valid = {0x01, 0x80, 0x10, 0x00, 0x20, 0x00};  // -32767
  const auto s = dec.decode(valid);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->raw[0], -32767);
  EXPECT_EQ(dec.stats().reports_ok, 1u);
}

}  // namespace
