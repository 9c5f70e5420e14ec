#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# README command 1: install, build, and run the main job on the bundled CMU walk.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/ccache.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release $TAKENS_LAUNCHER
cmake --build build -j2 --target takens_cli
bash scripts/main-job.sh build
