// SPDX-License-Identifier: Apache-2.0
// fw_reference: the host side of firmware.qemu. Runs the firmware's workload (walk_run.hpp:
// the same anticipator types, configs and frames) with the host compiler and compares it with
// the firmware's output (what QEMU's semihosting console wrote):
//   fw_reference fw-output.txt
// For every run (method, refit period) it checks that each forecast frame is there with the
// same statuses and counters and that each value agrees within kTolerance relative, relative
// to max(|host value|, 1 m/s^2) (a value crossing zero has no meaningful relative error;
// 1 m/s^2 is a tenth of g). It also checks the instruction bars of kRuns (QEMU -icount counts
// are exact, so this cannot flake). Prints, per run, one line
//   firmware: method=.. default=0|1 config=M5F5 scalar=float accum=.. refit=N
//             instructions_per_frame=N max_instructions_per_frame=N ram_bytes=N flash_bytes=N
//             max_rel_diff=X
// (ram_bytes: the image's RAM with this method's core in the shared storage, i.e. what an image
// holding this method alone reserves; flash_bytes: the whole image, every method), then the
// details; exits 0 when all holds.
#include "walk_run.hpp"

#include <bit>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <zlib.h>

namespace {

constexpr double kTolerance = 1e-4;
constexpr double kFloor = 1.0;  // m/s^2

struct Forecast {
  int frame = 0;
  int push = 0, forecast = 0;
  std::vector<float> values;
};

struct Run {
  int method = -1, refit = 0;
  double core_bytes = 0;
  std::vector<Forecast> forecasts;
  std::string stats, perf;
};

struct Memory {
  double ram = 0, flash = 0, storage = 0;
};

// Value of `key=` in a line, or -1.
double field(const std::string& line, const char* key) {
  const std::string k = std::string(" ") + key + "=";
  const auto at = line.find(k);
  if (at == std::string::npos) return -1;
  return std::strtod(line.c_str() + at + k.size(), nullptr);
}

Forecast parse_forecast(std::string& line) {
  Forecast f;
  char* e = nullptr;
  f.frame = static_cast<int>(std::strtol(line.data() + 2, &e, 10));
  f.push = static_cast<int>(std::strtol(e, &e, 10));
  f.forecast = static_cast<int>(std::strtol(e, &e, 10));
  for (;;) {
    char* next = nullptr;
    const unsigned long bits = std::strtoul(e, &next, 16);
    if (next == e) break;
    f.values.push_back(std::bit_cast<float>(static_cast<std::uint32_t>(bits)));
    e = next;
  }
  return f;
}

// Compares one run with the reference; prints its figures. False on any disagreement.
template <typename Core>
bool check_run(const Run& fw, const takens::fw::RunSpec& spec, double insns_per_tick,
               const Memory& mem) {
  using namespace takens::fw;
  bool ok = true;
  static Core core;
  if (core.configure(walk_config<Core>(fw.refit)) != takens::Status::kOk) return false;
  float out[kOutputs];
  std::size_t next = 0;
  double worst_rel = 0, worst_abs = 0;
  long differing = 0, status_mismatch = 0, short_lines = 0;
  int worst_frame = -1;
  const char* name = method_name(spec.method);
  for (int k = 0; k < kWalkFrames; ++k) {
    const takens::Status push = core.push(kWalk[k]);
    if (!core.ready()) continue;
    const takens::Status fc = core.forecast(kHorizon, out);
    if (next >= fw.forecasts.size() || fw.forecasts[next].frame != k) {
      std::printf("FAIL: %s refit %d: no firmware forecast for frame %d\n", name, fw.refit, k);
      return false;
    }
    const Forecast& f = fw.forecasts[next++];
    if (f.push != static_cast<int>(push) || f.forecast != static_cast<int>(fc)) ++status_mismatch;
    if (f.values.size() != static_cast<std::size_t>(kOutputs)) ++short_lines;
    for (std::size_t i = 0; i < f.values.size() && i < static_cast<std::size_t>(kOutputs); ++i) {
      const double h = out[i], d = f.values[i];
      const double diff = std::fabs(d - h);
      const double rel = std::isfinite(diff) ? diff / std::fmax(std::fabs(h), kFloor) : INFINITY;
      if (diff != 0) ++differing;
      worst_abs = std::fmax(worst_abs, diff);
      if (!(rel <= worst_rel)) {
        worst_rel = rel;
        worst_frame = k;
      }
    }
  }
  if (next != fw.forecasts.size()) {
    std::printf("FAIL: %s refit %d: %zu firmware forecasts, %zu in the reference\n", name, fw.refit,
                fw.forecasts.size(), next);
    ok = false;
  }
  if (status_mismatch > 0 || short_lines > 0) {
    std::printf("FAIL: %s refit %d: %ld frames with other statuses, %ld lines without %d values\n",
                name, fw.refit, status_mismatch, short_lines, kOutputs);
    ok = false;
  }
  if (!(worst_rel <= kTolerance)) {
    std::printf("FAIL: %s refit %d: max relative difference %.3g (frame %d) > %.1g\n", name,
                fw.refit, worst_rel, worst_frame, kTolerance);
    ok = false;
  }
  std::uint64_t st[kMaxStats];
  const int n = stats_values(core.stats(), st);
  char buf[32];
  std::string host_stats = "stats";
  for (int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof(buf), " %" PRIu64, st[i]);
    host_stats.append(buf);
  }
  if (host_stats != fw.stats) {
    std::printf("FAIL: %s refit %d: counters differ: host '%s', firmware '%s'\n", name, fw.refit,
                host_stats.c_str(), fw.stats.c_str());
    ok = false;
  }
  const double frames = field(fw.perf, "frames"), ticks = field(fw.perf, "ticks");
  if (!(frames > 0 && ticks > 0 && insns_per_tick > 0 && mem.ram > 0)) {
    std::printf("FAIL: %s refit %d: no timing or memory in the firmware output\n", name, fw.refit);
    return false;
  }
  const double avg = ticks * insns_per_tick / frames;
  const double push = field(fw.perf, "push_ticks") * insns_per_tick / frames;
  const double max = field(fw.perf, "max_ticks") * insns_per_tick;
  const double ram = mem.ram - mem.storage + static_cast<double>(sizeof(Core));
  std::printf(
      "firmware: method=%s default=%d config=M5F5 scalar=float accum=%s refit=%d "
      "instructions_per_frame=%.0f max_instructions_per_frame=%.0f ram_bytes=%.0f "
      "flash_bytes=%.0f max_rel_diff=%.3g\n",
      name, is_default(spec.method) ? 1 : 0, accum_name(spec.method), fw.refit, avg, max, ram,
      mem.flash, worst_rel);
  std::printf(
      "  %zu forecasts x %d values, %ld differ from the host's; max absolute difference "
      "%.3g m/s^2 (tolerance %.1g relative)\n  host %s\n  fw   %s\n",
      next, kOutputs, differing, worst_abs, kTolerance, host_stats.c_str(), fw.stats.c_str());
  std::printf(
      "  instructions per frame (push + refit + forecast %d): push + refit %.0f, "
      "forecast %.0f; core %zu B\n",
      kHorizon, push, avg - push, sizeof(Core));
  if (spec.average_bar && !(avg < kInstructionBar)) {
    std::printf("FAIL: %s refit %d: %.0f instructions per frame, bar %.0f\n", name, fw.refit, avg,
                kInstructionBar);
    ok = false;
  }
  if (spec.max_bar && !(max < kMaxInstructionBar)) {
    std::printf("FAIL: %s refit %d: a frame of %.0f instructions, bar %.0f\n", name, fw.refit, max,
                kMaxInstructionBar);
    ok = false;
  }
  return ok;
}

// The prior file the table was generated from (make_prior_table.cmake checked its sizes): its
// CRC-32, as `takens` checks it when it reads a prior, so a corrupt file cannot pass as a table.
bool prior_file_intact(const char* path) {
  std::FILE* f = std::fopen(path, "rb");
  if (f == nullptr) {
    std::printf("FAIL: cannot open the prior %s\n", path);
    return false;
  }
  std::vector<unsigned char> bytes(static_cast<std::size_t>(takens::fw::kPriorFileBytes) + 1);
  const std::size_t n = std::fread(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
  if (n != static_cast<std::size_t>(takens::fw::kPriorFileBytes)) {
    std::printf("FAIL: the prior %s has %zu bytes, the table was made from %ld\n", path, n,
                takens::fw::kPriorFileBytes);
    return false;
  }
  const unsigned char* tail = bytes.data() + n - 4;
  const std::uint32_t stored =
      tail[0] | tail[1] << 8 | tail[2] << 16 | static_cast<std::uint32_t>(tail[3]) << 24;
  const auto crc = static_cast<std::uint32_t>(crc32(0, bytes.data(), static_cast<uInt>(n - 4)));
  if (crc != stored) {
    std::printf("FAIL: the prior %s is corrupt (CRC-32 %08x, the file says %08x)\n", path, crc,
                stored);
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace takens::fw;
  if (argc != 2) {
    std::fprintf(stderr, "usage: fw_reference FIRMWARE_OUTPUT\n");
    return 2;
  }
  std::FILE* in = std::fopen(argv[1], "r");
  if (in == nullptr) {
    std::fprintf(stderr, "fw_reference: cannot open %s\n", argv[1]);
    return 2;
  }
  std::vector<Run> runs;
  std::string header, calib, mem;
  bool ended = false;
  std::vector<char> buf(1 << 16);
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), in) != nullptr) {
    std::string line(buf.data());
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    const bool in_run = !runs.empty();
    if (line.rfind("f ", 0) == 0 && in_run) {
      runs.back().forecasts.push_back(parse_forecast(line));
    } else if (line.rfind("run ", 0) == 0) {
      runs.push_back(Run{static_cast<int>(field(line, "method")),
                         static_cast<int>(field(line, "refit")),
                         field(line, "core_bytes"),
                         {},
                         {},
                         {}});
    } else if (line.rfind("stats ", 0) == 0 && in_run) {
      runs.back().stats = line;
    } else if (line.rfind("perf ", 0) == 0 && in_run) {
      runs.back().perf = line;
    } else if (line.rfind("takens-fw ", 0) == 0) {
      header = line;
    } else if (line.rfind("calib ", 0) == 0) {
      calib = line;
    } else if (line.rfind("mem ", 0) == 0) {
      mem = line;
    } else if (line == "end") {
      ended = true;
    } else if (!line.empty()) {
      std::printf("firmware: %s\n", line.c_str());  // a fault message, for instance
    }
  }
  std::fclose(in);
  bool ok = prior_file_intact(TAKENS_FW_PRIOR_FILE);
  const std::string want_accum = std::string("adaptive_accum=") + TAKENS_FW_ADAPTIVE_ACCUM_NAME;
  if (!ended || header.find(want_accum) == std::string::npos ||
      static_cast<int>(field(header, "frames")) != kWalkFrames) {
    std::printf("FAIL: firmware output incomplete or for another build: '%s' (%s)\n",
                header.c_str(), ended ? "ended" : "no 'end'");
    ok = false;
  }
  if (static_cast<int>(runs.size()) != kRunCount) {
    std::printf("FAIL: %zu runs in the firmware output, %d expected\n", runs.size(), kRunCount);
    ok = false;
  }
  const Memory memory{field(mem, "ram_bytes"), field(mem, "flash_bytes"),
                      field(mem, "storage_bytes")};
  const double calib_ticks = field(calib, "ticks"), calib_insns = field(calib, "insns");
  const double per_tick = calib_ticks > 0 ? calib_insns / calib_ticks : 0;
  std::printf("%s; %.2f instructions per SysTick tick\n", header.c_str(), per_tick);
  for (int r = 0; r < kRunCount && r < static_cast<int>(runs.size()); ++r) {
    const Run& run = runs[static_cast<std::size_t>(r)];
    const RunSpec& spec = kRuns[r];
    if (run.refit != spec.refit_period || run.method != static_cast<int>(spec.method)) {
      std::printf("FAIL: run %d is method %d refit %d, %s refit %d expected\n", r, run.method,
                  run.refit, method_name(spec.method), spec.refit_period);
      ok = false;
      continue;
    }
    ok = (spec.method == Method::kPaper      ? check_run<PaperCore>(run, spec, per_tick, memory)
          : spec.method == Method::kAdaptive ? check_run<AdaptiveCore>(run, spec, per_tick, memory)
                                             : check_run<GatedCore>(run, spec, per_tick, memory)) &&
         ok;
  }
  std::printf("%s\n%s\n", mem.c_str(), ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
