#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The whole Table 4 run at 80 delays (565 windows of Human3.6M S5): takens eval against the plain
# numpy implementation (bench/numpy_dmdd.py), in the same run, on the same windows. Both time
# only their evaluation loop (the files already read); each is the best of REPEAT runs. numpy runs
# on one BLAS thread (the plain implementation). bench/whole_process.sh times the whole processes.
# usage: bench/table4_speed.sh [BUILD_DIR] [DATA_DIR] [REPEAT]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
data=${2:-$here/../../shared/data/h36m/S5}
repeat=${3:-5}
[ -d "$data" ] || { echo "table4_speed: no data at $data (needs ../shared/data)"; exit 0; }
best=""
for _ in $(seq "$repeat"); do
  t=$("$build/tools/takens" eval "$data" --delays 80 --timing --format csv 2>&1 >/dev/null |
      sed -n 's/.* in \([0-9.]*\) s.*/\1/p')
  if [ -z "$best" ] || awk "BEGIN{exit !($t < $best)}"; then best=$t; fi
done
np=$(OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 /usr/bin/python3 "$here/numpy_dmdd.py" "$data" --delays 80 --repeat "$repeat" 2>&1 >/dev/null |
     sed -n 's/.* in \([0-9.]*\) s.*/\1/p')
echo "takens eval (C++, $(nproc) threads): ${best} s"
echo "numpy (1 thread):              ${np} s"
awk -v a="$best" -v b="$np" 'BEGIN { printf "ratio numpy / takens:          %.0fx\n", b / a }'
