# SPDX-License-Identifier: Apache-2.0
# CTest driver of firmware.qemu: runs the ELF under QEMU's mps2-an386 (Cortex-M4 with FPU) with
# semihosting and exact instruction counting, then lets the host reference compare the output.
#   cmake -DQEMU=qemu-system-arm -DELF=fw.elf -DREFERENCE=fw_reference -DOUT=fw-output.txt -P run_qemu.cmake
# -icount shift=0: the virtual clock advances 1 ns per guest instruction (the firmware's
# SysTick counts then stand for instructions). The semihosting console writes to a file chardev
# (without one QEMU sends it to stderr, mixed with its own messages); no serial, no monitor.
foreach(v QEMU ELF REFERENCE OUT)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_qemu.cmake: -D${v}= missing")
  endif()
endforeach()
file(REMOVE ${OUT})
execute_process(
  COMMAND ${QEMU} -M mps2-an386 -nographic -serial none -monitor none
          -chardev file,id=semihost,path=${OUT}
          -semihosting-config enable=on,target=native,chardev=semihost
          -icount shift=0 -kernel ${ELF}
  INPUT_FILE /dev/null
  OUTPUT_VARIABLE qemu_out
  ERROR_VARIABLE qemu_err
  RESULT_VARIABLE qemu_rc
  TIMEOUT 500)
if(NOT qemu_rc EQUAL 0)
  set(head "")
  if(EXISTS ${OUT})
    file(READ ${OUT} head LIMIT 2000)
  endif()
  message(FATAL_ERROR "QEMU failed (${qemu_rc}): ${qemu_out}${qemu_err}\n${head}")
endif()
execute_process(COMMAND ${REFERENCE} ${OUT} RESULT_VARIABLE ref_rc)
if(NOT ref_rc EQUAL 0)
  message(FATAL_ERROR "firmware forecasts differ from the host reference (${ref_rc})")
endif()
