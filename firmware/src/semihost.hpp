// SPDX-License-Identifier: Apache-2.0
// Semihosting: the two ARM semihosting calls the firmware needs (SYS_WRITE0, SYS_EXIT), made
// directly with BKPT 0xAB (M profile), without newlib's rdimon. Under
// `qemu-system-arm -semihosting-config enable=on,target=native` the text goes to QEMU's stdout
// and SYS_EXIT ends QEMU with status 0 (success) or 1 (failure). On a board without a debugger
// attached the BKPT would fault: this is for the QEMU test and a debug probe only.
#pragma once

namespace takens::fw {

// Writes a NUL-terminated string.
inline void write0(const char* s) {
  register int r0 asm("r0") = 0x04;  // SYS_WRITE0
  register const char* r1 asm("r1") = s;
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
}

// Ends the program: QEMU exits with 0 when ok, else 1.
[[noreturn]] inline void exit(bool ok) {
  register int r0 asm("r0") = 0x18;                    // SYS_EXIT
  register int r1 asm("r1") = ok ? 0x20026 : 0x20023;  // ADP_Stopped_ApplicationExit / RunTimeErrorUnknown
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  for (;;) {
  }
}

}  // namespace takens::fw
