// SPDX-License-Identifier: Apache-2.0
// Xbus: the streaming decoder (byte accounting, every message verifies), MTData2 decoding of
// every message and of the raw input, and the configuration state machine driven by the
// decoded messages.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "fuzz_check.hpp"
#include "takens/drivers/proto/xbus.hpp"
#include "takens/drivers/proto/xbus_config.hpp"

namespace xb = takens::drivers::xbus;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::span<const std::uint8_t> all(data, size);
  xb::MtData2 md;
  (void)xb::decode_mtdata2(all, md);

  xb::Decoder d;
  xb::AccelerationPicker picker;
  xb::Configurator cfg(xb::acceleration_settings(100));
  cfg.start(0);
  std::uint64_t now = 0, bytes_in_messages = 0;
  auto on = [&](const xb::Message& m) {
    // The encoder picks the short length form whenever it can; a sender may use the long one.
    const std::size_t hs = m.data.size() >= 0xFF ? 6 : 4;
    FUZZ_CHECK(m.wire_size == hs + m.data.size() + 1 || m.wire_size == 6 + m.data.size() + 1);
    bytes_in_messages += m.wire_size;
    std::vector<std::uint8_t> again(m.data.size() + 7);
    const std::size_t n = xb::encode_message(m.mid, m.data, again);
    FUZZ_CHECK(n == hs + m.data.size() + 1);
    xb::Message back;
    std::size_t used = 0;
    FUZZ_CHECK(xb::parse_message(std::span(again).first(n), back, used) == xb::ParseStatus::kOk);
    if (m.is(xb::Mid::kMtData2)) {
      xb::MtData2 v;
      const auto st = xb::decode_mtdata2(m.data, v);
      FUZZ_CHECK(st.decoded + st.skipped + st.unknown + st.bad_size + st.non_finite == st.items);
      // What a recorder writes is Acceleration, finite, and a GNSS-only time never moves it.
      const auto p = picker.pick(v);
      if (p.action == xb::AccelerationPicker::Action::kRecord) {
        FUZZ_CHECK(p.quantity == xb::AccelQuantity::kAcceleration && v.acceleration_mps2);
        for (double a : p.accel_mps2) FUZZ_CHECK(std::isfinite(a));
      }
      FUZZ_CHECK(!(v.gnss_only && p.has_time));
    }
    cfg.on_message(m, now);
    now += 7;
    (void)cfg.poll(now);
  };
  const std::size_t split = size > 0 ? data[0] % (size + 1) : 0;
  for (auto part : {all.first(split), all.subspan(split)}) {
    while (auto m = d.next(part)) on(*m);
    FUZZ_CHECK(part.empty());
    now += 300;
    (void)cfg.poll(now);
  }
  FUZZ_CHECK(d.stats().bytes_in == size);
  FUZZ_CHECK(bytes_in_messages + d.stats().bytes_skipped + d.pending() == size);
  while (auto m = d.finish()) on(*m);
  FUZZ_CHECK(d.pending() == 0);
  FUZZ_CHECK(bytes_in_messages + d.stats().bytes_skipped == size);
  return 0;
}
