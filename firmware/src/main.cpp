// SPDX-License-Identifier: Apache-2.0
// The firmware program: streams the compiled-in M5 walk (walk_m5_table.hpp) through the
// anticipators frame by frame, as a wearable would at 100 Hz, and writes every forecast through
// semihosting (protocol in walk_run.hpp), once per run of kRuns (method, refit period). Each
// frame's push + refit + forecast is timed with SysTick on the processor clock; under
// `qemu-system-arm -icount shift=0` the virtual clock advances 1 ns per instruction, so ticks
// convert to instructions (calibrated at start-up on a loop of known length).
#include "semihost.hpp"
#include "walk_run.hpp"

#include <bit>
#include <cstdint>
#include <new>

std::uint32_t takens_fw_stack_unused();
std::uint32_t takens_fw_stack_size();
std::uint32_t takens_fw_ram_bytes();
std::uint32_t takens_fw_flash_bytes();

namespace {

using takens::fw::AdaptiveCore;
using takens::fw::GatedCore;
using takens::fw::PaperCore;

// SysTick (ARMv7-M system timer): 24-bit down counter on the processor clock.
volatile std::uint32_t& syst_csr = *reinterpret_cast<volatile std::uint32_t*>(0xE000E010u);
volatile std::uint32_t& syst_rvr = *reinterpret_cast<volatile std::uint32_t*>(0xE000E014u);
volatile std::uint32_t& syst_cvr = *reinterpret_cast<volatile std::uint32_t*>(0xE000E018u);
constexpr std::uint32_t kTickMask = 0xFFFFFFu;

void start_systick() {
  syst_rvr = kTickMask;
  syst_cvr = 0;
  syst_csr = 0x5;  // ENABLE | CLKSOURCE = processor clock, no interrupt
}
std::uint32_t ticks_between(std::uint32_t earlier, std::uint32_t later) {
  return (earlier - later) & kTickMask;  // down counter, one wrap at most (671 M instructions)
}

// The anticipator lives in .bss (placement new): a static object would be constant-initialised
// into .data and cost its 41 KiB twice, in RAM and as initial values in flash. One run at a
// time, so the methods share the storage.
template <typename... Cores>
constexpr std::size_t largest_size = [] {
  std::size_t n = 0;
  ((n = sizeof(Cores) > n ? sizeof(Cores) : n), ...);
  return n;
}();
template <typename... Cores>
constexpr std::size_t largest_align = [] {
  std::size_t n = 0;
  ((n = alignof(Cores) > n ? alignof(Cores) : n), ...);
  return n;
}();
constexpr std::size_t kStorage = largest_size<PaperCore, AdaptiveCore, GatedCore>;
alignas(largest_align<PaperCore, AdaptiveCore, GatedCore>) unsigned char core_storage[kStorage];

// Output line buffer: 300 values of 9 characters plus the prefix.
char line[64 + takens::fw::kOutputs * 9];

class Line {
 public:
  Line() { line[0] = '\0'; }
  Line& str(const char* s) {
    while (*s != '\0' && n_ + 2 < sizeof(line)) line[n_++] = *s++;
    line[n_] = '\0';
    return *this;
  }
  Line& num(std::uint64_t v) {
    char tmp[21];
    int k = 0;
    do {
      tmp[k++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    while (k > 0 && n_ + 2 < sizeof(line)) line[n_++] = tmp[--k];
    line[n_] = '\0';
    return *this;
  }
  Line& hex(float f) {
    const auto bits = std::bit_cast<std::uint32_t>(f);
    if (n_ + 10 < sizeof(line)) {
      line[n_++] = ' ';
      for (int s = 28; s >= 0; s -= 4) line[n_++] = "0123456789abcdef"[(bits >> s) & 0xFu];
    }
    line[n_] = '\0';
    return *this;
  }
  Line& kv(const char* key, std::uint64_t v) { return str(" ").str(key).str("=").num(v); }
  void emit() {
    str("\n");
    takens::fw::write0(line);
  }

 private:
  std::size_t n_ = 0;
};

// A loop of exactly 2 * n instructions (subs, bne), timed to convert ticks to instructions.
std::uint32_t calibration_ticks(std::uint32_t n) {
  const std::uint32_t t0 = syst_cvr;
  asm volatile(
      "1: subs %0, %0, #1\n\t"
      "bne 1b"
      : "+r"(n)
      :
      : "cc");
  return ticks_between(t0, syst_cvr);
}

// Streams the table through a fresh core of type Core with the given refit period, printing
// the run's lines.
template <typename Core>
bool run(const takens::fw::RunSpec& spec) {
  using namespace takens::fw;
  Core& core = *new (core_storage) Core;
  if (core.configure(walk_config<Core>(spec.refit_period)) != takens::Status::kOk) {
    write0("configure failed\n");
    return false;
  }
  Line()
      .str("run")
      .kv("method", static_cast<std::uint64_t>(spec.method))
      .kv("refit", static_cast<std::uint64_t>(spec.refit_period))
      .kv("core_bytes", sizeof(Core))
      .emit();
  static float out[kOutputs];
  std::uint64_t ticks = 0, push_ticks = 0, forecast_frames = 0;
  std::uint32_t max_ticks = 0;
  for (int k = 0; k < kWalkFrames; ++k) {
    const std::uint32_t t0 = syst_cvr;
    const takens::Status push = core.push(kWalk[k]);  // refits when one is due
    const std::uint32_t t1 = syst_cvr;
    const bool ready = core.ready();
    const takens::Status fc = ready ? core.forecast(kHorizon, out) : takens::Status::kNotReady;
    const std::uint32_t dt = ticks_between(t0, syst_cvr);
    if (!ready) continue;
    ticks += dt;
    push_ticks += ticks_between(t0, t1);
    max_ticks = dt > max_ticks ? dt : max_ticks;
    ++forecast_frames;
    Line l;
    l.str("f ").num(static_cast<std::uint64_t>(k));
    l.str(" ").num(static_cast<std::uint64_t>(push)).str(" ").num(static_cast<std::uint64_t>(fc));
    for (float v : out) l.hex(v);
    l.emit();
  }
  std::uint64_t st[kMaxStats];
  const int n = stats_values(core.stats(), st);
  Line l;
  l.str("stats");
  for (int i = 0; i < n; ++i) l.str(" ").num(st[i]);
  l.emit();
  Line()
      .str("perf")
      .kv("frames", forecast_frames)
      .kv("ticks", ticks)
      .kv("max_ticks", max_ticks)
      .kv("push_ticks", push_ticks)
      .emit();
  core.~Core();
  return true;
}

}  // namespace

extern "C" int takens_fw_main() {
  using namespace takens::fw;
  start_systick();
  Line()
      .str("takens-fw 3")
      .kv("frames", kWalkFrames)
      .kv("channels", kChannels)
      .kv("context", kContext)
      .kv("delays", kDelays)
      .kv("horizon", kHorizon)
      .str(" adaptive_accum=" TAKENS_FW_ADAPTIVE_ACCUM_NAME)
      .emit();
  constexpr std::uint32_t kCalibLoops = 1000000;
  const std::uint32_t calib = calibration_ticks(kCalibLoops);
  Line().str("calib").kv("ticks", calib).kv("insns", 2ull * kCalibLoops).emit();
  for (const RunSpec& spec : kRuns) {
    const bool ok = spec.method == Method::kPaper      ? run<PaperCore>(spec)
                    : spec.method == Method::kAdaptive ? run<AdaptiveCore>(spec)
                                                       : run<GatedCore>(spec);
    if (!ok) return 1;
  }
  Line()
      .str("mem")
      .kv("ram_bytes", takens_fw_ram_bytes())
      .kv("flash_bytes", takens_fw_flash_bytes())
      .kv("storage_bytes", kStorage)
      .kv("stack_used", takens_fw_stack_size() - takens_fw_stack_unused())
      .kv("stack_size", takens_fw_stack_size())
      .emit();
  write0("end\n");
  return 0;
}
