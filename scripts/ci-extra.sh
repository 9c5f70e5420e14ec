#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# What CI checks beyond the README's tests: the core and its tests under AddressSanitizer and
# UndefinedBehaviorSanitizer; the core cross-built for a Cortex-M4F and run under QEMU; the
# decoders' libFuzzer targets for a few seconds each; the core installed on its own (Eigen alone)
# and a separate project built against that install.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/ccache.sh
# Packaging (the full install is the CTest test package.install_downstream): the core
# alone, configured with every other dependency hidden, installed into a fresh prefix, and
# examples/downstream built against it with find_package(Takens CONFIG REQUIRED) and run. ~15 s.
rm -rf build-pkg-ci
cmake -S . -B build-pkg-ci/takens -G Ninja --no-warn-unused-cli -DTAKENS_BUILD_SIM=OFF -DTAKENS_BUILD_DRIVERS=OFF \
  -DTAKENS_BUILD_TOOLS=OFF -DTAKENS_BUILD_TESTS=OFF -DTAKENS_BUILD_BENCH=OFF \
  -DCMAKE_DISABLE_FIND_PACKAGE_HDF5=ON -DCMAKE_DISABLE_FIND_PACKAGE_CLI11=ON \
  -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON >/dev/null
cmake --install build-pkg-ci/takens --prefix "$PWD/build-pkg-ci/prefix" >/dev/null
cmake -S examples/downstream -B build-pkg-ci/downstream -G Ninja \
  -DCMAKE_PREFIX_PATH="$PWD/build-pkg-ci/prefix" >/dev/null
cmake --build build-pkg-ci/downstream
echo "downstream against the core-only install: $(build-pkg-ci/downstream/forecast)"

# Debug (-O0): the sanitizers need no optimiser, and it compiles in half the time.
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DTAKENS_SANITIZE=ON $TAKENS_LAUNCHER \
  -DTAKENS_BUILD_BENCH=OFF -DTAKENS_BUILD_DRIVERS=OFF
cmake --build build-asan -j2 --target test_core test_anticipator test_robust_dmdd \
  test_robust_anticipator test_adaptive_anticipator test_stream_contract test_sim test_sinks
ctest --test-dir build-asan -j2 --output-on-failure \
  -R '^(Dmd|DelayEmbedding|Baselines|H36m|H36mRealData|Replay|.*AnticipatorTest|StreamContract.*|RobustDmdd|EventJson|EventServer)'

# Firmware (firmware/, off in the README's build): the anticipator cross-built for a Cortex-M4F
# (arm-none-eabi, ExternalProject) and run under qemu-system-arm -M mps2-an386; firmware.qemu
# compares its forecasts with the host float build and checks the instruction bar.
TAKENS_FIRMWARE=1 bash scripts/setup.sh
cmake -S . -B build-fw-ci -G Ninja -DTAKENS_BUILD_FIRMWARE=ON $TAKENS_LAUNCHER \
  -DTAKENS_BUILD_BENCH=OFF -DTAKENS_BUILD_DRIVERS=OFF
cmake --build build-fw-ci -j2 --target firmware
ctest --test-dir build-fw-ci --output-on-failure -R '^firmware\.'

# Fuzzers (drivers/fuzz/, clang + libFuzzer + ASan + UBSan): each decoder's target for 10 s,
# seeded with the real captured bytes; a crash or a FUZZ_CHECK fails CI (run.sh exits 1 and
# prints the report). About 70 s from scratch on 2 cores (30 s build, 40 s run).
TAKENS_FUZZ=1 bash scripts/setup.sh
TAKENS_FUZZ_JOBS=2 bash drivers/fuzz/run.sh 10 "$PWD/build-fuzz-ci"
