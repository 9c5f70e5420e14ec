// SPDX-License-Identifier: Apache-2.0
// A USB HID report descriptor parser (HID 1.11 section 6.2.2): main, global and local items,
// usage pages and extended 32-bit usages, usage ranges, report ids, report size and count,
// logical and physical ranges, units and unit exponents, push/pop, collections, long items.
// It produces the layout of every field of every report (bit offset, size, count, usages, range,
// unit, enclosing collections), which hid_sensor.hpp uses to find accelerometer axes.
//
// Cost: runs once per device; allocates (vectors of fields, usages, collections) proportional to
// the descriptor, with hard caps (kMaxFields, kMaxUsagesPerField, kMaxCollections, stack depth)
// so a hostile descriptor cannot make it allocate without bound. Never reads past its input.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace takens::drivers::hid {

enum class ReportType : std::uint8_t { kInput, kOutput, kFeature };

enum class CollectionType : std::uint8_t {
  kPhysical = 0,
  kApplication = 1,
  kLogical = 2,
  kReport = 3,
  kNamedArray = 4,
  kUsageSwitch = 5,
  kUsageModifier = 6,
};

struct Collection {
  std::uint8_t type = 0;    // CollectionType, or a reserved/vendor value as found
  std::uint32_t usage = 0;  // extended usage (page << 16 | id), 0 if none was given
  int parent = -1;          // index into ReportLayout::collections, -1 at top level
};

// Main item data bits.
inline constexpr std::uint32_t kFlagConstant = 1u << 0;
inline constexpr std::uint32_t kFlagVariable = 1u << 1;  // else an array
inline constexpr std::uint32_t kFlagRelative = 1u << 2;

struct Field {
  ReportType type = ReportType::kInput;
  std::uint8_t report_id = 0;    // 0 when the descriptor uses no report ids
  std::uint32_t bit_offset = 0;  // from the start of the report data, after the report id byte
  std::uint32_t bit_size = 0;    // Report Size, per element
  std::uint32_t count = 0;       // Report Count
  std::uint32_t flags = 0;       // main item data (kFlag*)
  std::int32_t logical_min = 0, logical_max = 0;
  std::int32_t physical_min = 0, physical_max = 0;
  std::uint32_t unit = 0;         // HID unit (system and exponents in nibbles), 0 = none
  std::int8_t unit_exponent = 0;  // power of ten
  // Variable fields: usage of each element (the last usage repeats when fewer were given).
  // Array fields: the usages the array can report.
  std::vector<std::uint32_t> usages;
  int collection = -1;  // innermost enclosing collection
  bool is_signed() const { return logical_min < 0; }
  bool is_constant() const { return (flags & kFlagConstant) != 0; }
  bool is_variable() const { return (flags & kFlagVariable) != 0; }
};

struct ReportLayout {
  std::vector<Field> fields;
  std::vector<Collection> collections;
  bool uses_report_ids = false;
  // Size in bytes of a report of this type and id as it arrives (including the id byte when the
  // descriptor uses report ids).
  std::size_t report_size(ReportType t, std::uint8_t id) const;
  // Whether collection `c` is, or is inside, a collection with usage `usage`.
  bool within(int c, std::uint32_t usage) const;
};

enum class ParseStatus : std::uint8_t {
  kOk,
  kTruncated,             // an item's data runs past the end
  kUnbalancedCollection,  // End Collection without Collection, or Collections left open
  kStackError,            // Pop without Push, or Push deeper than kMaxStack
  kInvalidValue,          // Report Size > 32, report id 0, ...
  kTooLarge,  // more fields/usages/collections than the caps, or reports > kMaxReportBits
};

inline constexpr std::size_t kMaxFields = 1024;
inline constexpr std::size_t kMaxUsagesPerField = 1024;
inline constexpr std::size_t kMaxCollections = 256;
inline constexpr std::size_t kMaxStack = 16;
inline constexpr std::uint32_t kMaxReportBits = 8 * 4096;

struct ParseResult {
  ParseStatus status = ParseStatus::kOk;
  std::size_t offset = 0;  // of the item where parsing stopped (on error)
  std::size_t items = 0;   // items parsed
};

ParseResult parse_report_descriptor(std::span<const std::uint8_t> descriptor, ReportLayout& out);

// Reads element `index` of a field from a report's data (after the report id byte); sign-extends
// when the field is signed. Returns false when the report is too short.
bool extract(const Field& f, std::size_t index, std::span<const std::uint8_t> data,
             std::int64_t& value);

}  // namespace takens::drivers::hid
