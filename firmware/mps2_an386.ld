/* SPDX-License-Identifier: Apache-2.0 */
/* Linker script: the firmware on QEMU's mps2-an386 (Arm MPS2 with the AN386 FPGA image,
 * Cortex-M4 with FPU). QEMU maps ZBT SSRAM1 at 0x00000000 (4 MiB; the vector table is read at
 * 0, VTOR's reset value) and ZBT SSRAM2&3 at 0x20000000 (4 MiB). The regions below are cut to
 * the bars of a wearable chip (nRF52840 class: 1 MiB flash, 256 KiB RAM), so the link itself
 * fails when the firmware outgrows them: FLASH 256 KiB (code, constants, .data's initial
 * values), RAM 128 KiB (.data, .bss and the stack). */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

STACK_SIZE = DEFINED(STACK_SIZE) ? STACK_SIZE : 8K;

ENTRY(Reset_Handler)

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH

  .text :
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    __bss_start = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  /* The stack is a section of its own so that arm-none-eabi-size counts it in bss. */
  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_bottom = .;
    . += STACK_SIZE;
    . = ALIGN(8);
    __stack_top = .;
  } > RAM
}
