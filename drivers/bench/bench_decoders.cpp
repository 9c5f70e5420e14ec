// SPDX-License-Identifier: Apache-2.0
// Throughput of the protocol decoders on realistic byte streams (bytes/s and messages/s), and of
// the frame assembler. Run: takens_bench_decoders [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <array>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "takens/drivers/frame_assembler.hpp"
#include "takens/drivers/proto/hid_descriptor.hpp"
#include "takens/drivers/proto/hid_sensor.hpp"
#include "takens/drivers/proto/suit.hpp"
#include "takens/drivers/proto/witmotion.hpp"
#include "takens/drivers/proto/xbus.hpp"

namespace td = takens::drivers;

namespace {

std::vector<std::vector<std::uint8_t>> hex_lines(const std::string& file) {
  std::ifstream f(std::string(TAKENS_DRIVERS_TEST_DATA) + "/" + file);
  std::vector<std::vector<std::uint8_t>> out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::vector<std::uint8_t> b;
    std::string t;
    while (ss >> t) b.push_back(static_cast<std::uint8_t>(std::stoul(t, nullptr, 16)));
    out.push_back(b);
  }
  return out;
}

std::vector<std::uint8_t> witmotion_stream(double corrupt_fraction) {
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> b(0, 255);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<std::uint8_t> s;
  for (int i = 0; i < 100000; ++i) {
    std::array<std::uint8_t, 11> p{0x55, static_cast<std::uint8_t>(0x51 + i % 3)};
    for (int k = 2; k < 10; ++k) p[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(b(rng));
    p[10] = td::witmotion::checksum(std::span(p.data(), 10));
    if (u(rng) < corrupt_fraction) p[static_cast<std::size_t>(b(rng) % 11)] ^= 0x10;
    s.insert(s.end(), p.begin(), p.end());
  }
  return s;
}

void BM_WitMotion(benchmark::State& state) {
  const auto s = witmotion_stream(static_cast<double>(state.range(0)) / 100.0);
  std::uint64_t packets = 0;
  double sum = 0;
  for (auto _ : state) {
    td::witmotion::Decoder d;
    std::span<const std::uint8_t> in = s;
    while (auto p = d.next(in)) {
      ++packets;
      if (auto a = td::witmotion::as_acceleration(*p)) sum += a->accel_mps2[2];
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * s.size()));
  state.SetItemsProcessed(static_cast<std::int64_t>(packets));
  state.SetLabel(std::to_string(state.range(0)) + "% corrupted packets");
}
BENCHMARK(BM_WitMotion)->Arg(0)->Arg(5);

void BM_XbusMtData2(benchmark::State& state) {
  const auto msgs = hex_lines("mti300-xbus-packets.hex");
  std::vector<std::uint8_t> s;
  for (int r = 0; r < 2000; ++r)
    for (std::size_t i = 7; i < msgs.size(); ++i) s.insert(s.end(), msgs[i].begin(), msgs[i].end());
  std::uint64_t n = 0;
  for (auto _ : state) {
    td::xbus::Decoder d;
    std::span<const std::uint8_t> in = s;
    while (auto m = d.next(in)) {
      td::xbus::MtData2 v;
      benchmark::DoNotOptimize(td::xbus::decode_mtdata2(m->data, v));
      ++n;
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * s.size()));
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
}
BENCHMARK(BM_XbusMtData2);

void BM_XbusFramingOnly(benchmark::State& state) {
  const auto msgs = hex_lines("mti300-xbus-packets.hex");
  std::vector<std::uint8_t> s;
  for (int r = 0; r < 2000; ++r)
    for (const auto& m : msgs) s.insert(s.end(), m.begin(), m.end());
  std::uint64_t n = 0;
  for (auto _ : state) {
    td::xbus::Decoder d;
    std::span<const std::uint8_t> in = s;
    while (auto m = d.next(in)) {
      benchmark::DoNotOptimize(m->mid);
      ++n;
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * s.size()));
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
}
BENCHMARK(BM_XbusFramingOnly);

std::vector<std::uint8_t> amd_descriptor() {
  std::vector<std::uint8_t> d;
  for (auto& l : hex_lines("amd-sfh-accel3-report-descriptor.hex"))
    d.insert(d.end(), l.begin(), l.end());
  return d;
}

void BM_HidParseDescriptor(benchmark::State& state) {
  const auto d = amd_descriptor();
  for (auto _ : state) {
    td::hid::ReportLayout l;
    benchmark::DoNotOptimize(td::hid::parse_report_descriptor(d, l));
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * d.size()));
}
BENCHMARK(BM_HidParseDescriptor);

void BM_HidDecodeReport(benchmark::State& state) {
  td::hid::ReportLayout l;
  td::hid::parse_report_descriptor(amd_descriptor(), l);
  td::hid::AccelerometerLayout a;
  td::hid::find_accelerometer(l, a);
  td::hid::AccelerometerDecoder dec(a);
  std::array<std::uint8_t, 16> r{1, 2, 4, 100, 0, 0, 0, 0x9C, 0xFF, 0xFF, 0xFF, 0x64, 0, 0, 0, 0};
  for (auto _ : state) {
    auto s = dec.decode(r);
    benchmark::DoNotOptimize(s);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * r.size()));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_HidDecodeReport);

std::vector<std::uint8_t> suit_stream(std::uint8_t sensors, std::uint8_t samples) {
  std::mt19937 rng(2);
  std::uniform_int_distribution<int> v(-32768, 32767);
  std::vector<std::uint8_t> s;
  std::array<std::uint8_t, td::suit::kMaxFrameSize> buf{};
  td::suit::SampleBatch b;
  b.sample_period_us = 10000;
  b.sensor_count = sensors;
  b.sample_count = samples;
  for (std::size_t i = 0; i < sensors; ++i) {
    b.sensors[i].site_id = static_cast<std::uint8_t>(i + 1);
    b.sensors[i].scale = 0.0047884f;
  }
  for (std::uint16_t seq = 0; seq < 2000; ++seq) {
    for (std::size_t i = 0; i < sensors; ++i)
      for (std::size_t k = 0; k < samples; ++k)
        for (auto& a : b.sensors[i].raw[k]) a = static_cast<std::int16_t>(v(rng));
    td::suit::Header h;
    h.sequence = seq;
    h.timestamp_us = seq * 10000ull * samples;
    const auto n = td::suit::encode_batch(h, b, buf);
    s.insert(s.end(), buf.begin(), buf.begin() + static_cast<long>(n));
  }
  return s;
}

void BM_SuitDecode(benchmark::State& state) {
  const auto s = suit_stream(5, static_cast<std::uint8_t>(state.range(0)));
  std::uint64_t n = 0;
  static td::suit::Decoder d;
  for (auto _ : state) {
    d.reset();
    std::span<const std::uint8_t> in = s;
    while (const auto* m = d.next(in)) {
      benchmark::DoNotOptimize(m->batch.sensors[0].raw[0][0]);
      ++n;
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * s.size()));
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
  state.SetLabel("5 sensors x " + std::to_string(state.range(0)) + " samples per batch");
}
BENCHMARK(BM_SuitDecode)->Arg(1)->Arg(4)->Arg(32);

void BM_SuitEncode(benchmark::State& state) {
  td::suit::SampleBatch b;
  b.sample_period_us = 10000;
  b.sensor_count = 5;
  b.sample_count = 4;
  std::array<std::uint8_t, td::suit::kMaxFrameSize> buf{};
  std::size_t bytes = 0;
  for (auto _ : state) {
    td::suit::Header h;
    bytes = td::suit::encode_batch(h, b, buf);
    benchmark::DoNotOptimize(buf.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_SuitEncode);

void BM_FrameAssembler(benchmark::State& state) {
  td::AssemblerSettings s;
  s.sensors = 5;
  s.rate_hz = 100;
  std::uint64_t frames = 0;
  for (auto _ : state) {
    td::FrameAssembler a(s);
    for (std::uint64_t k = 0; k < 1000; ++k) {
      const std::uint64_t t = 1000000 + k * 10000;
      for (std::size_t i = 0; i < 5; ++i) {
        td::TimedSample x;
        x.has_device_time = true;
        x.device_time_us = t + i * 100;
        x.arrival_us = t + 2000 + (k * 7919 + i * 104729) % 3000;
        a.push(i, x);
      }
      while (auto f = a.pop(t + 5000)) {
        benchmark::DoNotOptimize(f->accel_mps2[0][0]);
        ++frames;
      }
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * 5000));
  state.SetLabel("items = samples pushed (5 sensors, 100 Hz)");
  benchmark::DoNotOptimize(frames);
}
BENCHMARK(BM_FrameAssembler);

}  // namespace

BENCHMARK_MAIN();
