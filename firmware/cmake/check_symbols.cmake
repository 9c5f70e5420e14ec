# SPDX-License-Identifier: Apache-2.0
# CTest driver of firmware.no_heap: the ELF must hold no allocator, no exception machinery and
# no RTTI, whatever a later change pulls in (a newlib syscall stub would let malloc link).
#   cmake -DNM=arm-none-eabi-nm -DELF=fw.elf -P check_symbols.cmake
execute_process(COMMAND ${NM} -C ${ELF} OUTPUT_VARIABLE syms RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} failed on ${ELF}")
endif()
string(REGEX MATCHALL "[^\n]*( (_malloc_r|malloc|calloc|realloc|free|_sbrk|_sbrk_r)|operator new|operator delete|__cxa_throw|__cxa_allocate_exception|__gxx_personality_v0|typeinfo for)[^\n]*" bad "${syms}")
if(bad)
  string(REPLACE ";" "\n" bad "${bad}")
  message(FATAL_ERROR "heap, exception or RTTI symbols in ${ELF}:\n${bad}")
endif()
string(REGEX MATCH " Reset_Handler\n" ok "${syms}")
if(NOT ok)
  message(FATAL_ERROR "no Reset_Handler in ${ELF}: not the firmware?")
endif()
message(STATUS "${ELF}: no allocator, exception or RTTI symbols")
