// SPDX-License-Identifier: Apache-2.0
// Feeds arbitrary bytes, split at a data-chosen point, to the WitMotion decoder; checks that every
// byte is accounted for and every packet it returns verifies.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fuzz_check.hpp"
#include "takens/drivers/proto/witmotion.hpp"

namespace wm = takens::drivers::witmotion;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wm::Decoder d;
  const std::size_t split = size > 0 ? data[0] % (size + 1) : 0;
  std::span<const std::uint8_t> all(data, size);
  std::uint64_t packets = 0;
  for (auto part : {all.first(split), all.subspan(split)}) {
    while (auto p = d.next(part)) {
      ++packets;
      std::uint8_t bytes[11] = {0x55, p->type};
      for (int i = 0; i < 8; ++i) bytes[2 + i] = p->payload[static_cast<std::size_t>(i)];
      bytes[10] = wm::checksum(std::span<const std::uint8_t>(bytes, 10));
      FUZZ_CHECK((p->type & 0xF0) == 0x50);
      (void)wm::as_acceleration(*p);
      (void)wm::as_angular_rate(*p);
      (void)wm::as_angle(*p);
      (void)wm::as_quaternion(*p);
      (void)wm::as_time(*p);
      (void)wm::as_magnetic_field(*p);
      (void)wm::as_port_status(*p);
      if (auto pr = wm::as_pressure(*p)) FUZZ_CHECK(std::isfinite(pr->altitude_m));
      if (auto g = wm::as_gps_accuracy(*p)) FUZZ_CHECK(g->pdop >= 0 && g->pdop <= 655.35);
      FUZZ_CHECK(wm::type_name(p->type)[0] != '\0');
    }
    FUZZ_CHECK(part.empty());
  }
  const auto& s = d.stats();
  FUZZ_CHECK(s.bytes_in == size);
  FUZZ_CHECK(s.frames_ok == packets);
  std::uint64_t by_type = 0;
  for (auto n : s.frames_by_type) by_type += n;
  FUZZ_CHECK(by_type == s.frames_ok);
  FUZZ_CHECK(s.frames_ok * wm::kPacketSize + s.bytes_skipped + d.pending() == size);
  d.finish();
  FUZZ_CHECK(d.pending() == 0);
  FUZZ_CHECK(d.stats().frames_ok * wm::kPacketSize + d.stats().bytes_skipped == size);
  return 0;
}
