// SPDX-License-Identifier: Apache-2.0
// The per-byte and per-report paths must not allocate: global operator new is counted here and
// each decoder's hot loop is run between two readings of the counter.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "takens/drivers/frame_assembler.hpp"
#include "takens/drivers/proto/hid_descriptor.hpp"
#include "takens/drivers/proto/hid_sensor.hpp"
#include "takens/drivers/proto/suit.hpp"
#include "takens/drivers/proto/witmotion.hpp"
#include "takens/drivers/proto/xbus.hpp"
#include "test_util.hpp"

// Under AddressSanitizer the runtime owns operator new/delete (replacing them here would mix
// its allocations with ours), so the counting test is skipped there.
#if defined(__SANITIZE_ADDRESS__)
#define TAKENS_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TAKENS_COUNT_ALLOCATIONS 0
#endif
#endif
#ifndef TAKENS_COUNT_ALLOCATIONS
#define TAKENS_COUNT_ALLOCATIONS 1
#endif

namespace {
std::atomic<std::uint64_t> g_allocations{0};
}

#if TAKENS_COUNT_ALLOCATIONS
// noinline: GCC otherwise pairs the inlined malloc/free with new/delete and warns
// (-Wmismatched-new-delete) although the replacement pair is consistent.
[[gnu::noinline]] void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept {
  std::free(p);
}
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
#endif

#define REQUIRE_COUNTING()                                                        \
  do {                                                                            \
    if (!TAKENS_COUNT_ALLOCATIONS)                                                \
      GTEST_SKIP() << "allocation counting is off under AddressSanitizer, which " \
                      "owns operator new";                                        \
  } while (0)

namespace td = takens::drivers;

TEST(NoAllocation, DecodersHotPaths) {
  REQUIRE_COUNTING();
  // Inputs are built before counting.
  const auto msgs =
      takens::test::read_hex_lines(takens::test::drivers_data() / "mti300-xbus-packets.hex");
  std::vector<std::uint8_t> xbus;
  for (auto& m : msgs) xbus.insert(xbus.end(), m.begin(), m.end());
  xbus.insert(xbus.end(), {0x12, 0xFA, 0xFF, 0x36, 0x05, 0x00});  // garbage and a truncation
  std::vector<std::uint8_t> wit;
  for (int i = 0; i < 50; ++i) {
    const std::uint8_t p[] = {0x55, 0x51, 0, 0, 0, 0, 0, 0x08, 0xC4, 0x09, 0x7B, 0x13};
    wit.insert(wit.end(), std::begin(p), std::end(p));
  }
  std::vector<std::uint8_t> desc;
  for (auto& l : takens::test::read_hex_lines(takens::test::drivers_data() /
                                              "amd-sfh-accel3-report-descriptor.hex"))
    desc.insert(desc.end(), l.begin(), l.end());
  td::hid::ReportLayout layout;
  ASSERT_EQ(td::hid::parse_report_descriptor(desc, layout).status, td::hid::ParseStatus::kOk);
  td::hid::AccelerometerLayout accel;
  ASSERT_EQ(td::hid::find_accelerometer(layout, accel), td::hid::FindStatus::kOk);
  const std::vector<std::uint8_t> report = {1, 2, 4, 100, 0, 0, 0, 0, 0, 0, 0, 100, 0, 0, 0, 0};
  std::vector<std::uint8_t> suit(td::suit::kMaxFrameSize);
  td::suit::SampleBatch batch;
  batch.sample_count = 4;
  batch.sensor_count = 5;
  suit.resize(td::suit::encode_batch({}, batch, suit));
  // M17 through one hub: 17 sensors x 8 samples (953 bytes), into a 17-sensor assembler.
  std::vector<std::uint8_t> suit17(td::suit::kMaxFrameSize);
  td::suit::SampleBatch batch17;
  batch17.sample_count = 8;
  batch17.sensor_count = 17;
  suit17.resize(td::suit::encode_batch({}, batch17, suit17));
  ASSERT_GT(suit17.size(), 953u);
  auto* suit_decoder = new td::suit::Decoder;
  auto* assembler = new td::FrameAssembler(td::AssemblerSettings{100, 3, 0, 100000, 1000});
  auto* assembler17 = new td::FrameAssembler(td::AssemblerSettings{100, 17, 0, 100000, 1000});
  td::witmotion::Decoder wd;
  td::xbus::Decoder xd;
  td::hid::AccelerometerDecoder hd(accel);

  const auto before = g_allocations.load();
  std::uint64_t out = 0;
  for (int rep = 0; rep < 10; ++rep) {
    std::span<const std::uint8_t> in = wit;
    while (auto p = wd.next(in)) out += td::witmotion::as_acceleration(*p).has_value();
    in = xbus;
    while (auto m = xd.next(in)) {
      td::xbus::MtData2 v;
      out += td::xbus::decode_mtdata2(m->data, v).decoded;
    }
    while (xd.finish()) ++out;
    out += hd.decode(report).has_value();
    in = suit;
    while (suit_decoder->next(in)) ++out;
    in = suit17;
    while (auto m = suit_decoder->next(in)) out += m->batch.sensor_count;
    std::array<std::uint8_t, td::suit::kMaxFrameSize> enc{};
    out += td::suit::encode_batch({}, batch, enc);
    for (std::uint64_t k = 0; k < 50; ++k) {
      const std::uint64_t t = 1000000 + static_cast<std::uint64_t>(rep) * 500000 + k * 10000;
      for (std::size_t s = 0; s < 3; ++s)
        assembler->push(s, td::TimedSample{t + 2000, true, t, {}});
      while (auto f = assembler->pop(t + 2000)) out += f->sensors;
      for (std::size_t s = 0; s < 17; ++s)
        assembler17->push(s, td::TimedSample{t + 2000, true, t, {}});
      while (auto f = assembler17->pop(t + 2000)) out += f->sensors;
    }
  }
  const auto after = g_allocations.load();
  EXPECT_EQ(after - before, 0u) << "the hot paths allocated";
  EXPECT_GT(out, 0u);
  delete suit_decoder;
  delete assembler;
  delete assembler17;
}

TEST(NoAllocation, TheCounterCounts) {
  REQUIRE_COUNTING();
  const auto before = g_allocations.load();
  auto* v = new std::vector<int>(100);
  EXPECT_GE(g_allocations.load() - before, 2u);
  delete v;
}
