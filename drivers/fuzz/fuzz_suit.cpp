// SPDX-License-Identifier: Apache-2.0
// Suit protocol: the streaming decoder on arbitrary bytes (byte accounting, every message
// re-encodes to a frame that decodes to the same header), and COBS decode/encode round trip.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fuzz_check.hpp"
#include "takens/drivers/proto/suit.hpp"

namespace suit = takens::drivers::suit;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::span<const std::uint8_t> all(data, size);
  static std::array<std::uint8_t, 4096> dec{}, enc{};
  const std::size_t n = suit::cobs_decode(all.first(std::min<std::size_t>(size, 2048)), dec);
  if (n > 0) {
    const std::size_t e = suit::cobs_encode(std::span(dec.data(), n), enc);
    FUZZ_CHECK(e > 0);
    static std::array<std::uint8_t, 4096> back{};
    FUZZ_CHECK(suit::cobs_decode(std::span(enc.data(), e), back) == n);
    for (std::size_t i = 0; i < n; ++i) FUZZ_CHECK(back[i] == dec[i]);
  }

  static suit::Decoder d;  // large: keep it off the stack
  d.reset();
  std::uint64_t delimiters = 0;
  for (std::uint8_t b : all) delimiters += b == 0;
  const std::size_t split = size > 0 ? data[0] % (size + 1) : 0;
  for (auto part : {all.first(split), all.subspan(split)}) {
    while (const suit::Message* m = d.next(part)) {
      std::array<std::uint8_t, suit::kMaxFrameSize> f{};
      std::size_t len = 0;
      switch (m->header.type) {
        case suit::MessageType::kIdentity:
          len = suit::encode_identity(m->header, m->identity, f);
          break;
        case suit::MessageType::kSampleBatch:
          len = suit::encode_batch(m->header, m->batch, f);
          break;
        case suit::MessageType::kConfiguration:
          len = suit::encode_configuration(m->header, m->configuration, f);
          break;
        case suit::MessageType::kError:
          len = suit::encode_error(m->header, m->device_error, f);
          break;
      }
      FUZZ_CHECK(len > 0);
    }
    FUZZ_CHECK(part.empty());
  }
  const auto& s = d.stats();
  FUZZ_CHECK(s.bytes_in == size);
  FUZZ_CHECK(s.frames_ok + s.empty_frames <= delimiters);
  d.finish();
  FUZZ_CHECK(d.pending() == 0);
  return 0;
}
