# SPDX-License-Identifier: Apache-2.0
# firmware/: the streaming anticipator on a Cortex-M4F, run under QEMU (mps2-an386).
#
# Two roles in one file:
# - Cross project (this folder configured on its own with the toolchain file):
#     cmake -S firmware -B build-m4f --toolchain cmake/arm-none-eabi.cmake   (relative to firmware/)
#     cmake --build build-m4f       # -> build-m4f/fw.elf, sizes printed by arm-none-eabi-size
# - Host glue (added by the root CMakeLists.txt when TAKENS_BUILD_FIRMWARE=ON): builds the cross
#   project above as an ExternalProject in <build>/firmware/m4f (the host compiler and flags are
#   never touched), the host reference fw_reference (same anticipator, same frames, float), and
#   the CTest test firmware.qemu that runs the ELF under QEMU and compares the forecasts.
cmake_minimum_required(VERSION 3.25)

option(TAKENS_FW_ADAPTIVE_ACCUM_DOUBLE "The adaptive core with Accum = double (default: float)" OFF)
set(TAKENS_FW_LOG "${CMAKE_CURRENT_LIST_DIR}/data/cmu_02_01_walk_m5.csv" CACHE FILEPATH
    "Accelerometer log (M5 sites, no dropped samples) compiled into the firmware")
set(TAKENS_FW_PRIOR "${CMAKE_CURRENT_LIST_DIR}/data/cmu_m5.prior" CACHE FILEPATH
    "Prior file (takens train, M5 sites at the log's rate, factored weights) compiled into the firmware")
set(fw_table "${CMAKE_CURRENT_BINARY_DIR}/generated/walk_m5_table.hpp")
set(fw_prior_table "${CMAKE_CURRENT_BINARY_DIR}/generated/walk_prior_table.hpp")
# The prior as constants, checked against the log (sites, rate): both builds use it.
macro(takens_fw_prior_table)
  add_custom_command(OUTPUT ${fw_prior_table}
    COMMAND ${CMAKE_COMMAND} -DIN=${TAKENS_FW_PRIOR} -DLOG=${TAKENS_FW_LOG} -DOUT=${fw_prior_table}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/make_prior_table.cmake
    DEPENDS ${TAKENS_FW_PRIOR} ${TAKENS_FW_LOG} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/make_prior_table.cmake
    COMMENT "Compiling the prior into a constant table")
endmacro()

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  # ---- cross project ---------------------------------------------------------------------
  project(takens_firmware LANGUAGES C CXX)
  if(NOT CMAKE_CROSSCOMPILING)
    message(FATAL_ERROR "firmware/ alone is the cross build: pass "
                        "--toolchain cmake/arm-none-eabi.cmake")
  endif()
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)

  add_custom_command(OUTPUT ${fw_table}
    COMMAND ${CMAKE_COMMAND} -DIN=${TAKENS_FW_LOG} -DOUT=${fw_table}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/make_table.cmake
    DEPENDS ${TAKENS_FW_LOG} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/make_table.cmake
    COMMENT "Compiling the M5 walk log into a constant table")

  takens_fw_prior_table()
  add_executable(fw src/main.cpp src/startup.cpp ${fw_table} ${fw_prior_table})
  set_target_properties(fw PROPERTIES SUFFIX ".elf")
  target_include_directories(fw PRIVATE src ${CMAKE_CURRENT_BINARY_DIR}/generated
                                        ${CMAKE_CURRENT_SOURCE_DIR}/../lib/include)
  target_compile_definitions(fw PRIVATE $<$<BOOL:${TAKENS_FW_ADAPTIVE_ACCUM_DOUBLE}>:TAKENS_FW_ADAPTIVE_ACCUM_DOUBLE>)
  separate_arguments(m4f_flags UNIX_COMMAND "${TAKENS_M4F_FLAGS}")
  # -ffp-contract=off: GCC fuses float a*b+c into vfma on the FPU by default in C++; the host
  # does not, and the AR forecast amplifies that one rounding to ~7e-3 m/s^2. Without fusion
  # the firmware's forecasts equal the host's bit for bit, for ~1 % more instructions.
  target_compile_options(fw PRIVATE ${m4f_flags} -fno-exceptions -fno-rtti -ffp-contract=off
                                    -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                    -Wno-sign-conversion)
  target_link_options(fw PRIVATE ${m4f_flags})
  # No crt0, no newlib syscalls: malloc would need _sbrk, which nothing defines, so any heap
  # use fails the link. libm/libgcc give the soft-float double arithmetic and cos/sin.
  target_link_options(fw PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld
                                 -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/fw.map)
  set_property(TARGET fw APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld)
  add_custom_command(TARGET fw POST_BUILD
    COMMAND ${CMAKE_SIZE} -A -d $<TARGET_FILE:fw>
    COMMAND ${CMAKE_SIZE} -B -d $<TARGET_FILE:fw>
    VERBATIM)
  return()
endif()

# ---- host glue (part of the host build) ------------------------------------------------
enable_testing()
find_program(TAKENS_QEMU_ARM qemu-system-arm REQUIRED)
find_program(TAKENS_ARM_GXX arm-none-eabi-g++ REQUIRED)
find_program(TAKENS_ARM_NM arm-none-eabi-nm REQUIRED)

add_custom_command(OUTPUT ${fw_table}
  COMMAND ${CMAKE_COMMAND} -DIN=${TAKENS_FW_LOG} -DOUT=${fw_table}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/make_table.cmake
  DEPENDS ${TAKENS_FW_LOG} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/make_table.cmake
  COMMENT "Compiling the M5 walk log into a constant table (host reference)")

takens_fw_prior_table()

# The host reference: the same workload (walk_run.hpp), built by the host compiler.
find_package(ZLIB REQUIRED)  # the prior file's CRC-32
add_executable(fw_reference src/reference.cpp ${fw_table} ${fw_prior_table})
target_include_directories(fw_reference PRIVATE src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(fw_reference PRIVATE Takens::core takens_warnings ZLIB::ZLIB)
target_compile_definitions(fw_reference PRIVATE
  TAKENS_FW_PRIOR_FILE="${TAKENS_FW_PRIOR}"
  $<$<BOOL:${TAKENS_FW_ADAPTIVE_ACCUM_DOUBLE}>:TAKENS_FW_ADAPTIVE_ACCUM_DOUBLE>)
target_compile_options(fw_reference PRIVATE -ffp-contract=off)  # as the firmware (-march=native would fuse)

# fw_quality: the device configuration of the default method against the host's on logs
# (docs/firmware.md; not a test: the logs come from ../shared/data through `takens`).
add_executable(fw_quality src/quality.cpp)
target_link_libraries(fw_quality PRIVATE Takens::core takens_warnings)

include(ExternalProject)
set(fw_dir ${CMAKE_CURRENT_BINARY_DIR}/m4f)
ExternalProject_Add(firmware_m4f
  SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}
  BINARY_DIR ${fw_dir}
  CMAKE_ARGS --toolchain ${CMAKE_CURRENT_SOURCE_DIR}/cmake/arm-none-eabi.cmake
             -DCMAKE_BUILD_TYPE=Release
             -DTAKENS_FW_ADAPTIVE_ACCUM_DOUBLE=${TAKENS_FW_ADAPTIVE_ACCUM_DOUBLE}
             -DTAKENS_FW_LOG=${TAKENS_FW_LOG}
             -DTAKENS_FW_PRIOR=${TAKENS_FW_PRIOR}
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS ${fw_dir}/fw.elf)
# Built with the host build's default target, so `ctest` finds both programs.
add_custom_target(firmware ALL DEPENDS firmware_m4f fw_reference fw_quality)

add_test(NAME firmware.qemu
  COMMAND ${CMAKE_COMMAND} -DQEMU=${TAKENS_QEMU_ARM} -DELF=${fw_dir}/fw.elf
          -DREFERENCE=$<TARGET_FILE:fw_reference> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/fw-output.txt
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/run_qemu.cmake)
set_tests_properties(firmware.qemu PROPERTIES TIMEOUT 600 LABELS firmware)
add_test(NAME firmware.no_heap
  COMMAND ${CMAKE_COMMAND} -DNM=${TAKENS_ARM_NM} -DELF=${fw_dir}/fw.elf
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_symbols.cmake)
set_tests_properties(firmware.no_heap PROPERTIES LABELS firmware)

# The prior's table generator refuses what does not fit (its messages name the mismatch): a log
# of other sites, a log at another rate, a file that is not a prior.
set(fw_misfit_dir ${CMAKE_CURRENT_BINARY_DIR}/prior-misfit)
file(WRITE ${fw_misfit_dir}/other-sites.csv "# format: takens-accel-log 1\n# sites: Root\n# rate_hz: 100\n")
file(WRITE ${fw_misfit_dir}/other-rate.csv
     "# format: takens-accel-log 1\n# sites: RightHand,LeftHand,RightFoot,LeftFoot,Root\n# rate_hz: 50\n")
foreach(misfit "other-sites;${TAKENS_FW_PRIOR};${fw_misfit_dir}/other-sites.csv;trained for sites"
               "other-rate;${TAKENS_FW_PRIOR};${fw_misfit_dir}/other-rate.csv;trained at [0-9.]+ Hz\\; the log .* is at 50 Hz"
               "not-a-prior;${TAKENS_FW_LOG};${TAKENS_FW_LOG};not a prior file")
  list(GET misfit 0 name)
  list(GET misfit 1 in)
  list(GET misfit 2 log)
  list(GET misfit 3 message)
  add_test(NAME firmware.prior_table_refuses_${name}
    COMMAND ${CMAKE_COMMAND} -DIN=${in} -DLOG=${log} -DOUT=${fw_misfit_dir}/${name}.hpp
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/make_prior_table.cmake)
  set_tests_properties(firmware.prior_table_refuses_${name} PROPERTIES LABELS firmware
    PASS_REGULAR_EXPRESSION "${message}")
endforeach()
