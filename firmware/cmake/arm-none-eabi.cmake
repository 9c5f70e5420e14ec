# SPDX-License-Identifier: Apache-2.0
# Toolchain file: bare-metal Cortex-M4F with Debian's gcc-arm-none-eabi and newlib.
#   cmake -S firmware -B build-m4f --toolchain cmake/arm-none-eabi.cmake   (relative to firmware/)
# Hard-float ABI on the single-precision FPU (fpv4-sp-d16): float runs on the FPU, double is
# software-emulated by libgcc. No exceptions, no RTTI; the startup file and linker script are
# the firmware's own (no crt0, no newlib syscalls: a heap allocation fails at link time).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
find_program(CMAKE_SIZE arm-none-eabi-size)
find_program(CMAKE_NM arm-none-eabi-nm)
# Compiler checks build a static library: nothing is linked before the linker script exists.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# (firmware/CMakeLists.txt adds TAKENS_M4F_FLAGS to its target too, so that a user's
# CMAKE_CXX_FLAGS, which replaces the _INIT values, cannot drop them.)
set(TAKENS_M4F_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${TAKENS_M4F_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT
    "${TAKENS_M4F_FLAGS} -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
set(CMAKE_ASM_FLAGS_INIT "${TAKENS_M4F_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${TAKENS_M4F_FLAGS} -nostartfiles -Wl,--gc-sections")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
