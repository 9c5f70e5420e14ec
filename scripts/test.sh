#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# README command 2: install what is missing, build everything with tests, run the tests.
# Tests that need ../shared/data skip, saying so, when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/ccache.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release $TAKENS_LAUNCHER ${TAKENS_CMAKE_ARGS:-}
cmake --build build -j2
ctest --test-dir build -j2 --output-on-failure --timeout 600
