// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/proto/hid_descriptor.hpp"

#include <algorithm>
#include <array>

namespace takens::drivers::hid {

namespace {

struct Globals {
  std::uint32_t usage_page = 0;
  std::int32_t logical_min = 0, logical_max = 0;
  std::int32_t physical_min = 0, physical_max = 0;
  std::int8_t unit_exponent = 0;
  std::uint32_t unit = 0;
  std::uint32_t report_size = 0;
  std::uint8_t report_id = 0;
  std::uint32_t report_count = 0;
};

struct Locals {
  std::vector<std::uint32_t> usages;
  bool have_min = false, have_max = false;
  std::uint32_t usage_min = 0, usage_max = 0;
  void clear() {
    usages.clear();
    have_min = have_max = false;
    usage_min = usage_max = 0;
  }
};

struct Offset {
  ReportType type;
  std::uint8_t id;
  std::uint32_t bits;
};

std::uint32_t unsigned_value(const std::uint8_t* p, std::size_t n) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}

std::int32_t signed_value(const std::uint8_t* p, std::size_t n) {
  const std::uint32_t v = unsigned_value(p, n);
  if (n == 1) return static_cast<std::int8_t>(v);
  if (n == 2) return static_cast<std::int16_t>(v);
  if (n == 4) return static_cast<std::int32_t>(v);
  return 0;
}

std::uint32_t extend_usage(std::uint32_t raw, std::size_t size, std::uint32_t page) {
  return size == 4 ? raw : (page << 16) | (raw & 0xFFFFu);
}

}  // namespace

std::size_t ReportLayout::report_size(ReportType t, std::uint8_t id) const {
  std::uint32_t bits = 0;
  for (const auto& f : fields)
    if (f.type == t && f.report_id == id)
      bits = std::max(bits, f.bit_offset + f.bit_size * f.count);
  return (bits + 7) / 8 + (uses_report_ids ? 1 : 0);
}

bool ReportLayout::within(int c, std::uint32_t usage) const {
  for (int guard = 0; c >= 0 && c < static_cast<int>(collections.size()) && guard < 1024; ++guard) {
    if (collections[static_cast<std::size_t>(c)].usage == usage) return true;
    c = collections[static_cast<std::size_t>(c)].parent;
  }
  return false;
}

ParseResult parse_report_descriptor(std::span<const std::uint8_t> d, ReportLayout& out) {
  out = ReportLayout{};
  ParseResult r;
  Globals g;
  std::array<Globals, kMaxStack> stack{};
  std::size_t depth = 0;
  Locals l;
  std::vector<int> open;  // collection indices
  std::vector<Offset> offsets;
  std::size_t i = 0;
  auto fail = [&](ParseStatus s, std::size_t at) {
    r.status = s;
    r.offset = at;
    return r;
  };
  while (i < d.size()) {
    const std::size_t at = i;
    const std::uint8_t prefix = d[i];
    if (prefix == 0xFE) {  // long item: FE size tag data...
      if (d.size() - i < 3) return fail(ParseStatus::kTruncated, at);
      const std::size_t size = d[i + 1];
      if (d.size() - i - 3 < size) return fail(ParseStatus::kTruncated, at);
      i += 3 + size;
      ++r.items;
      continue;
    }
    std::size_t size = prefix & 0x3u;
    if (size == 3) size = 4;
    const unsigned type = (prefix >> 2) & 0x3u;
    const unsigned tag = prefix >> 4;
    if (d.size() - i - 1 < size) return fail(ParseStatus::kTruncated, at);
    const std::uint8_t* p = d.data() + i + 1;
    const std::uint32_t uval = unsigned_value(p, size);
    const std::int32_t sval = signed_value(p, size);
    i += 1 + size;
    ++r.items;
    if (type == 0) {  // main
      switch (tag) {
        case 0x8:    // Input
        case 0x9:    // Output
        case 0xB: {  // Feature
          const ReportType rt = tag == 0x8   ? ReportType::kInput
                                : tag == 0x9 ? ReportType::kOutput
                                             : ReportType::kFeature;
          auto it = std::find_if(offsets.begin(), offsets.end(), [&](const Offset& o) {
            return o.type == rt && o.id == g.report_id;
          });
          if (it == offsets.end()) {
            offsets.push_back({rt, g.report_id, 0});
            it = offsets.end() - 1;
          }
          const std::uint64_t bits = static_cast<std::uint64_t>(g.report_size) * g.report_count;
          if (it->bits + bits > kMaxReportBits) return fail(ParseStatus::kTooLarge, at);
          if (out.fields.size() >= kMaxFields) return fail(ParseStatus::kTooLarge, at);
          Field f;
          f.type = rt;
          f.report_id = g.report_id;
          f.bit_offset = it->bits;
          f.bit_size = g.report_size;
          f.count = g.report_count;
          f.flags = uval;
          f.logical_min = g.logical_min;
          f.logical_max = g.logical_max;
          f.physical_min = g.physical_min;
          f.physical_max = g.physical_max;
          f.unit = g.unit;
          f.unit_exponent = g.unit_exponent;
          f.collection = open.empty() ? -1 : open.back();
          f.usages = l.usages;
          if (l.have_min && l.have_max && l.usage_min <= l.usage_max) {
            const std::uint32_t limit =
                f.is_variable() ? std::min<std::uint32_t>(g.report_count, kMaxUsagesPerField)
                                : static_cast<std::uint32_t>(kMaxUsagesPerField);
            for (std::uint32_t u = l.usage_min; u <= l.usage_max && f.usages.size() < limit; ++u) {
              f.usages.push_back(u);
              if (u == 0xFFFFFFFFu) break;
            }
          }
          if (f.usages.size() > kMaxUsagesPerField) f.usages.resize(kMaxUsagesPerField);
          if (f.is_variable() && !f.usages.empty()) {
            const std::size_t want = std::min<std::size_t>(g.report_count, kMaxUsagesPerField);
            if (f.usages.size() > want) f.usages.resize(want);
            while (f.usages.size() < want) f.usages.push_back(f.usages.back());
          }
          it->bits += static_cast<std::uint32_t>(bits);
          out.fields.push_back(std::move(f));
          break;
        }
        case 0xA: {  // Collection
          if (out.collections.size() >= kMaxCollections) return fail(ParseStatus::kTooLarge, at);
          Collection c;
          c.type = static_cast<std::uint8_t>(uval);
          c.usage = !l.usages.empty() ? l.usages.front() : (l.have_min ? l.usage_min : 0);
          c.parent = open.empty() ? -1 : open.back();
          out.collections.push_back(c);
          open.push_back(static_cast<int>(out.collections.size() - 1));
          break;
        }
        case 0xC:  // End Collection
          if (open.empty()) return fail(ParseStatus::kUnbalancedCollection, at);
          open.pop_back();
          break;
        default:
          break;  // reserved main items: ignored
      }
      l.clear();
    } else if (type == 1) {  // global
      switch (tag) {
        case 0x0:
          g.usage_page = uval & 0xFFFFu;
          break;
        case 0x1:
          g.logical_min = sval;
          break;
        case 0x2:
          g.logical_max = sval;
          break;
        case 0x3:
          g.physical_min = sval;
          break;
        case 0x4:
          g.physical_max = sval;
          break;
        case 0x5:  // Unit Exponent: a 4-bit signed nibble (some devices send a signed byte)
          g.unit_exponent = uval <= 0xF
                                ? static_cast<std::int8_t>(uval >= 8 ? static_cast<int>(uval) - 16
                                                                     : static_cast<int>(uval))
                                : static_cast<std::int8_t>(sval);
          break;
        case 0x6:
          g.unit = uval;
          break;
        case 0x7:
          if (uval == 0 || uval > 32) return fail(ParseStatus::kInvalidValue, at);
          g.report_size = uval;
          break;
        case 0x8:
          if (uval == 0 || uval > 255) return fail(ParseStatus::kInvalidValue, at);
          g.report_id = static_cast<std::uint8_t>(uval);
          out.uses_report_ids = true;
          break;
        case 0x9:
          if (uval > kMaxReportBits) return fail(ParseStatus::kTooLarge, at);
          g.report_count = uval;
          break;
        case 0xA:  // Push
          if (depth >= kMaxStack) return fail(ParseStatus::kStackError, at);
          stack[depth++] = g;
          break;
        case 0xB:  // Pop
          if (depth == 0) return fail(ParseStatus::kStackError, at);
          g = stack[--depth];
          break;
        default:
          break;
      }
    } else if (type == 2) {  // local
      switch (tag) {
        case 0x0:
          if (l.usages.size() >= kMaxUsagesPerField) return fail(ParseStatus::kTooLarge, at);
          l.usages.push_back(extend_usage(uval, size, g.usage_page));
          break;
        case 0x1:
          l.have_min = true;
          l.usage_min = extend_usage(uval, size, g.usage_page);
          break;
        case 0x2:
          l.have_max = true;
          l.usage_max = extend_usage(uval, size, g.usage_page);
          break;
        default:
          break;  // designators, strings, delimiters: not needed here
      }
    }
    // type 3 (reserved) is skipped by its size.
  }
  if (!open.empty()) return fail(ParseStatus::kUnbalancedCollection, d.size());
  return r;
}

bool extract(const Field& f, std::size_t index, std::span<const std::uint8_t> data,
             std::int64_t& value) {
  if (index >= f.count || f.bit_size == 0 || f.bit_size > 32) return false;
  const std::uint64_t start = f.bit_offset + static_cast<std::uint64_t>(f.bit_size) * index;
  const std::uint64_t end = start + f.bit_size;
  if ((end + 7) / 8 > data.size()) return false;
  // At most 5 bytes hold a field of up to 32 bits starting anywhere in a byte.
  const std::size_t first = static_cast<std::size_t>(start / 8);
  const std::size_t last = static_cast<std::size_t>((end - 1) / 8);
  std::uint64_t acc = 0;
  for (std::size_t b = last + 1; b-- > first;) acc = (acc << 8) | data[b];
  std::uint64_t v = (acc >> (start % 8)) & ((std::uint64_t{1} << f.bit_size) - 1);
  if (f.is_signed() && f.bit_size < 64 && ((v >> (f.bit_size - 1)) & 1u))
    v |= ~std::uint64_t{0} << f.bit_size;
  value = static_cast<std::int64_t>(v);
  return true;
}

}  // namespace takens::drivers::hid
