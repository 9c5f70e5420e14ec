#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# An accelerometer log of SECONDS seconds at 100 Hz (M5, ideal model, 10 Hz low-pass): the bundled
# CMU walk simulated once and repeated end to end, the timestamps running on (the seams are jumps
# in the signal, as a real recording has at a turn). For the whole-process replay figures.
# usage: bench/long_log.sh BUILD_DIR SECONDS OUT.csv
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?build dir}; seconds=${2:?seconds}; out=${3:?output log}
one=$(mktemp); trap 'rm -f "$one"' EXIT
"$build/tools/takens" simulate "$here/../data/samples/cmu_02_01_walk.bvh" --sites M5 --rate 100 \
  --lowpass 10 -o "$one" 2>/dev/null
awk -v rows=$((seconds * 100)) '
  /^#/ || /^t_s/ { if (!done) print; next }
  { body[n++] = substr($0, index($0, ",")) }
  END {
    for (i = 0; i < rows; ++i) printf "%.2f%s\n", i / 100, body[i % n]
  }' "$one" > "$out"
