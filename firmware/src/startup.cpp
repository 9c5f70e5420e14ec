// SPDX-License-Identifier: Apache-2.0
// Startup for the Cortex-M4F (mps2-an386 under QEMU): vector table, reset handler, faults.
//
// Reset_Handler enables the FPU (CPACR: full access to CP10/CP11) before any floating-point
// instruction, copies .data from flash, zeroes .bss, paints the stack with a pattern (so that
// the program can report how much stack it used), runs the static constructors and
// takens_fw_main(), and ends through semihosting with its result. Every fault and unexpected
// interrupt prints its name and fails the run, so a crash ends the QEMU test instead of hanging it.
#include "semihost.hpp"

#include <cstdint>

extern "C" {
extern std::uint32_t __data_start[], __data_end[], __data_load[], __bss_start[], __bss_end[];
extern std::uint32_t __stack_bottom[], __stack_top[];
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int takens_fw_main();  // main.cpp (not main(): ISO C++ forbids calling main)
[[noreturn]] void Reset_Handler();
}

namespace {

constexpr std::uint32_t kStackPaint = 0x5AC3A55Cu;

[[noreturn]] void fault(const char* what) {
  takens::fw::write0("FAULT: ");
  takens::fw::write0(what);
  takens::fw::write0("\n");
  takens::fw::exit(false);
}

void hard_fault() {
  fault("HardFault");
}
void mem_manage() {
  fault("MemManage");
}
void bus_fault() {
  fault("BusFault");
}
void usage_fault() {
  fault("UsageFault");
}
void unexpected() {
  fault("unexpected exception");
}

using Handler = void (*)();

}  // namespace

// Bytes of stack never written since reset (the painted words still intact).
std::uint32_t takens_fw_stack_unused() {
  const std::uint32_t* p = __stack_bottom;
  while (p < __stack_top && *p == kStackPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(p) -
                                    reinterpret_cast<std::uintptr_t>(__stack_bottom));
}
std::uint32_t takens_fw_stack_size() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(__stack_bottom));
}
// RAM in use (.data + .bss + the stack reserved: the linker script puts them in that order from
// RAM's origin) and flash (everything up to .data's initial values, which end the image).
std::uint32_t takens_fw_ram_bytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(__data_start));
}
std::uint32_t takens_fw_flash_bytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__data_load) +
                                    (reinterpret_cast<std::uintptr_t>(__data_end) -
                                     reinterpret_cast<std::uintptr_t>(__data_start)));
}

void Reset_Handler() {
  // CPACR (0xE000ED88) bits 20..23: CP10 and CP11 full access. Nothing before this line may
  // touch the FPU; the loops below are integer-only.
  *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u) |= 0xFu << 20;
  asm volatile("dsb\n\tisb" ::: "memory");
  // Trap an integer divide by zero as a UsageFault instead of returning 0.
  *reinterpret_cast<volatile std::uint32_t*>(0xE000ED14u) |= (1u << 4);  // CCR.DIV_0_TRP
  // Enable MemManage, BusFault and UsageFault as their own handlers (SHCSR).
  *reinterpret_cast<volatile std::uint32_t*>(0xE000ED24u) |= (1u << 16) | (1u << 17) | (1u << 18);
  for (std::uint32_t *src = __data_load, *dst = __data_start; dst < __data_end;) *dst++ = *src++;
  for (std::uint32_t* dst = __bss_start; dst < __bss_end;) *dst++ = 0;
  // Paint the stack below the current stack pointer (leave 64 bytes for this frame).
  std::uint32_t* sp;
  asm volatile("mov %0, sp" : "=r"(sp));
  for (std::uint32_t* p = __stack_bottom; p < sp - 16;) *p++ = kStackPaint;
  for (auto f = __init_array_start; f < __init_array_end; ++f) (*f)();
  takens::fw::exit(takens_fw_main() == 0);
}

// Cortex-M4 vector table: initial stack pointer, then the 15 system exceptions, then the
// external interrupts the firmware does not use (QEMU's AN386 has 32; all unexpected).
__attribute__((section(".isr_vector"), used)) const Handler vector_table[16 + 32] = {
    reinterpret_cast<Handler>(__stack_top),
    Reset_Handler,
    unexpected,  // NMI
    hard_fault,
    mem_manage,
    bus_fault,
    usage_fault,
    nullptr,
    nullptr,
    nullptr,
    nullptr,     // reserved
    unexpected,  // SVCall
    unexpected,  // DebugMonitor
    nullptr,     // reserved
    unexpected,  // PendSV
    unexpected,  // SysTick (the firmware polls it, no interrupt)
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
    unexpected,
};
