// SPDX-License-Identifier: Apache-2.0
// HID: the first half of the input is a report descriptor, the second a stream of reports; checks
// the layout's invariants and decodes every report.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fuzz_check.hpp"
#include "takens/drivers/proto/hid_descriptor.hpp"
#include "takens/drivers/proto/hid_sensor.hpp"

namespace hid = takens::drivers::hid;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::size_t desc_len = (static_cast<std::size_t>(data[0]) << 8 | data[1]) % (size - 1);
  std::span<const std::uint8_t> desc(data + 2, desc_len);
  std::span<const std::uint8_t> reports = std::span(data, size).subspan(2 + desc_len);
  hid::ReportLayout l;
  const auto r = hid::parse_report_descriptor(desc, l);
  FUZZ_CHECK(r.offset <= desc.size());
  FUZZ_CHECK(l.fields.size() <= hid::kMaxFields);
  for (const auto& f : l.fields) {
    FUZZ_CHECK(f.bit_size <= 32);
    FUZZ_CHECK(f.usages.size() <= hid::kMaxUsagesPerField);
    FUZZ_CHECK(f.collection < static_cast<int>(l.collections.size()));
    std::int64_t v = 0;
    for (std::size_t i = 0; i < f.count && i < 4; ++i) (void)hid::extract(f, i, reports, v);
  }
  hid::AccelerometerLayout a;
  const auto found = hid::find_accelerometer(l, a);
  FUZZ_CHECK(hid::describe(found)[0] != '\0');
  if (found != hid::FindStatus::kOk) return 0;
  hid::AccelerometerDecoder dec(a);
  // Reports of the decoder's own size, back to back.
  const std::size_t step = a.report_size > 0 ? a.report_size : 1;
  std::uint64_t calls = 0;
  for (std::size_t i = 0; i < reports.size(); i += step, ++calls)
    if (auto v = dec.decode(reports.subspan(i, std::min(step, reports.size() - i))))
      for (double x : v->accel_mps2) FUZZ_CHECK(std::isfinite(x));
  const auto& s = dec.stats();
  FUZZ_CHECK(s.reports_ok + s.other_report_id + s.too_short + s.out_of_range == calls);
  return 0;
}
