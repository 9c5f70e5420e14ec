#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Whole-process figures, as a user times the commands, one after the other:
#   1. start-up: `takens --version`, CPU time (user + system, perf stat's task-clock, mean of 50)
#   2. eval: `takens eval S5 --context 100 --delays 80 --format csv` (the default method, dmdd)
#      against the plain numpy implementation (bench/numpy_dmdd.py: h5py, numpy's LAPACK SVD, one
#      BLAS thread) run the same way, files read included; and `--method zero` (no model: the
#      files read, the windows cut, the process started). The three run in turn REPEAT times, so
#      a load on the machine weighs on each alike.
#   2b. the same for the field's benchmark: `takens eval S5 --protocol h36m-mpjpe --method dmdd`
#      against `numpy_dmdd.py S5 --protocol h36m-mpjpe` (3,584 windows, the paper's DMDd).
#   3. replay: `takens replay` of an hour-long M5 log at 100 Hz (bench/long_log.sh) with the
#      default method (adaptive; REPLAY_METHOD=robust|paper for another) against its model alone:
#      takens_bench's replay_model/<method> (push + 20-frame forecast per frame, replay's
#      capacities, the same log's frames) x the log's frames, and against a yardstick,
#      default_update/M5F5/double (the default core sized for M5F5) x the log's frames; and the
#      log's parse rate (takens_bench log_parse).
# Wall and CPU (user + system) times are both given, each the least of REPEAT runs: on a shared,
# loaded machine the wall times carry the waits for a core, the CPU times much less so, and the
# ratio of CPU times is the robust figure.
# usage: bench/whole_process.sh [BUILD_DIR] [DATA_DIR] [REPEAT]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
data=${2:-$here/../../shared/data/h36m/S5}
repeat=${3:-3}
takens=$build/tools/takens
bench=$build/bench/takens_bench
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT

TIMEFORMAT='%3R %3U %3S'
once() {  # once CMD...: "WALL CPU" in seconds of one run (CPU = user + system), output dropped
  local t
  t=$( { time "$@" > /dev/null 2>&1; } 2>&1 )
  echo "$t" | awk '{ printf "%.3f %.3f\n", $1, $2 + $3 }'
}
least() {  # least A B: the smaller number
  awk -v a="$1" -v b="$2" 'BEGIN { print (a == "" || b < a) ? b : a }'
}
measure() {  # "WALL CPU", the least of each over REPEAT runs of CMD...
  local w="" c="" tw tc
  for _ in $(seq "$repeat"); do
    read -r tw tc < <(once "$@")
    w=$(least "$w" "$tw"); c=$(least "$c" "$tc")
  done
  echo "$w $c"
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.0fx", b / a }'; }

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"

cpu_ms=$(perf stat -r 50 -x, -e task-clock "$takens" --version 2>&1 >/dev/null | awk -F, '/task-clock/ { print $1 }')
echo "start-up: takens --version: ${cpu_ms} ms CPU (mean of 50), $(ldd "$takens" | wc -l) shared libraries"

if [ -d "$data" ]; then
  w_takens="" c_takens="" w_zero="" c_zero="" w_numpy="" c_numpy=""
  for _ in $(seq "$repeat"); do
    read -r w c < <(once "$takens" eval "$data" --context 100 --delays 80 --format csv)
    w_takens=$(least "$w_takens" "$w"); c_takens=$(least "$c_takens" "$c")
    read -r w c < <(once "$takens" eval "$data" --context 100 --delays 80 --format csv --method zero)
    w_zero=$(least "$w_zero" "$w"); c_zero=$(least "$c_zero" "$c")
    read -r w c < <(OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 once /usr/bin/python3 \
                    "$here/numpy_dmdd.py" "$data" --context 100 --delays 80)
    w_numpy=$(least "$w_numpy" "$w"); c_numpy=$(least "$c_numpy" "$c")
  done
  echo "eval S5 d=80, whole process (least of $repeat): takens ${w_takens} s wall, ${c_takens} s CPU" \
       "($(nproc) threads); numpy ${w_numpy} s wall, ${c_numpy} s CPU (1 thread):" \
       "wall $(ratio "$w_takens" "$w_numpy"), CPU $(ratio "$c_takens" "$c_numpy")"
  echo "eval S5 --method zero (files read, no model): ${w_zero} s wall, ${c_zero} s CPU"
  # The field's benchmark, the paper's DMDd on its 3,584 windows (numpy's run takes about a
  # minute, so MPJPE_REPEAT runs of it, 1 unless set).
  w_takens="" c_takens="" w_numpy="" c_numpy=""
  for _ in $(seq "${MPJPE_REPEAT:-1}"); do
    read -r w c < <(once "$takens" eval "$data" --protocol h36m-mpjpe --method dmdd --format csv)
    w_takens=$(least "$w_takens" "$w"); c_takens=$(least "$c_takens" "$c")
    read -r w c < <(OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 once /usr/bin/python3 \
                    "$here/numpy_dmdd.py" "$data" --protocol h36m-mpjpe)
    w_numpy=$(least "$w_numpy" "$w"); c_numpy=$(least "$c_numpy" "$c")
  done
  echo "eval S5 --protocol h36m-mpjpe --method dmdd, whole process (least of ${MPJPE_REPEAT:-1}):" \
       "takens ${w_takens} s wall, ${c_takens} s CPU ($(nproc) threads); numpy ${w_numpy} s wall," \
       "${c_numpy} s CPU (1 thread): wall $(ratio "$w_takens" "$w_numpy"), CPU $(ratio "$c_takens" "$c_numpy")"
else
  echo "eval: no data at $data (needs ../shared/data): skipped"
fi

"$here/long_log.sh" "$build" 3600 "$work/hour.csv"
frames=$(grep -vc '^[#t]' "$work/hour.csv")
mb=$(awk -v b="$(stat -c %s "$work/hour.csv")" 'BEGIN { printf "%.1f", b / 1e6 }')
method=${REPLAY_METHOD:-adaptive}
read -r w_replay c_replay < <(measure "$takens" replay "$work/hour.csv" --method "$method" --format csv)
json=$(TAKENS_BENCH_LOG="$work/hour.csv" "$bench" --benchmark_filter="replay_model/$method|log_parse|default_update/M5F5/double" \
       --benchmark_min_time=2 --benchmark_format=json 2>/dev/null)
field() {  # field() NAME_PREFIX KEY: a number from the benchmark's JSON
  echo "$json" | /usr/bin/python3 -c "import json,sys; print([x for x in json.load(sys.stdin)['benchmarks'] if x['name'].startswith('$1')][0]['$2'])"
}
model_wall_us=$(field replay_model real_time); model_cpu_us=$(field replay_model cpu_time)
core_cpu_us=$(field default_update/M5F5/double cpu_time)
parse=$(awk -v b="$(field log_parse bytes_per_second)" 'BEGIN { printf "%.0f", b / 1e6 }')
echo "replay, hour-long M5 log ($frames frames, $mb MB), --method $method: ${w_replay} s wall, ${c_replay} s CPU;" \
     "model alone (replay_model/$method x $frames frames):" \
     "$(awk -v u="$model_wall_us" -v n="$frames" 'BEGIN { printf "%.2f", u * n / 1e6 }') s wall," \
     "$(awk -v u="$model_cpu_us" -v n="$frames" 'BEGIN { printf "%.2f", u * n / 1e6 }') s CPU;" \
     "ratio wall $(awk -v t="$w_replay" -v u="$model_wall_us" -v n="$frames" 'BEGIN { printf "%.2f", t / (u * n / 1e6) }')," \
     "CPU $(awk -v t="$c_replay" -v u="$model_cpu_us" -v n="$frames" 'BEGIN { printf "%.2f", t / (u * n / 1e6) }');" \
     "log parsed at $parse MB/s (log_parse)"
# The yardstick: the default core sized for M5F5 (default_update/M5F5/double, replay's
# scalar type; a Human3.6M walk's frames) x the log's frames.
echo "replay against default_update/M5F5/double (${core_cpu_us} us) x $frames frames:" \
     "$(awk -v u="$core_cpu_us" -v n="$frames" 'BEGIN { printf "%.2f", u * n / 1e6 }') s CPU;" \
     "ratio CPU $(awk -v t="$c_replay" -v u="$core_cpu_us" -v n="$frames" 'BEGIN { printf "%.2f", t / (u * n / 1e6) }')"
