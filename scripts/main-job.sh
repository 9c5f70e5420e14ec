#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The main job on the bundled sample: simulate five body-worn accelerometers (hands, feet, root)
# from the bundled CMU walk, replay the log through the anticipator, and report the errors of
# default (adaptive) DMDd, of the robust DMDd and of the paper's DMDd beside zero-order hold and
# constant velocity; draw the right hand's forecasts (every method, each line's error in the key).
# usage: scripts/main-job.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=${2:-out}
mkdir -p "$out"
takens="$build/tools/takens"
# 120 Hz optical markers jitter by a fraction of a millimetre, and a second difference multiplies
# that by rate^2: a 10 Hz zero-phase low-pass (human movement lies below it) keeps the readings
# physical. The model is the paper's: second difference of positions, world frame.
"$takens" simulate data/samples/cmu_02_01_walk.bvh --sites M5 --model ideal --rate 100 \
  --lowpass 10 -o "$out/walk-m5.csv"
"$takens" replay "$out/walk-m5.csv" --config M5F5 --context 100 --delays 80 --horizons 5,10,20 \
  --method all --plot "$out/walk-m5.png"
