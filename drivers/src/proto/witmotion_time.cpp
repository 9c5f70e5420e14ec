// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/proto/witmotion_time.hpp"

namespace takens::drivers::witmotion {

std::uint64_t time_us(const Time& t) {
  return ((((static_cast<std::uint64_t>(t.day) * 24 + t.hour) * 60 + t.minute) * 60 + t.second) *
              1000 +
          t.millisecond) *
         1000;
}

PacketBytes encode_time(std::uint64_t us) {
  std::uint64_t ms = us / 1000;
  const auto milli = static_cast<std::uint16_t>(ms % 1000);
  ms /= 1000;
  const auto sec = static_cast<std::uint8_t>(ms % 60);
  ms /= 60;
  const auto min = static_cast<std::uint8_t>(ms % 60);
  ms /= 60;
  const auto hour = static_cast<std::uint8_t>(ms % 24);
  const auto day = static_cast<std::uint8_t>(1 + (ms / 24) % 28);
  PacketBytes p{kHeader,
                static_cast<std::uint8_t>(PacketType::kTime),
                26,
                1,
                day,
                hour,
                min,
                sec,
                static_cast<std::uint8_t>(milli & 0xFF),
                static_cast<std::uint8_t>(milli >> 8),
                0};
  p[10] = checksum(std::span<const std::uint8_t>(p.data(), 10));
  return p;
}

}  // namespace takens::drivers::witmotion
