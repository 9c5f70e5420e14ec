#!/usr/bin/env bash
# Whole-process figures (issue 17), as a user times the commands, one after the other:
#   1. start-up: `takens --version`, CPU time (user + system, perf stat's task-clock, mean of 50)
# Wall and CPU (user + system) times are both given: on a shared, loaded machine the wall times
# carry the waits for a core, the CPU times do not.
#   2. eval: `takens eval S5 --context 100 --delays 80 --format csv` against the numpy
#      implementation (bench/numpy_dmdd.py, one BLAS thread) run the same way: wall time of the
#      whole process, files read included, best of REPEAT
#   3. replay: `takens replay` of an hour-long M5 log at 100 Hz (bench/long_log.sh) with
#      --method robust, wall time (best of REPEAT), against its model alone: takens_bench's
#      replay_model/robust (push + 20-frame forecast per frame, replay's capacities, the same
#      log's frames) x the log's frames; and the log's parse rate (takens_bench log_parse).
# usage: bench/whole_process.sh [BUILD_DIR] [DATA_DIR] [REPEAT]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
data=${2:-$here/../../shared/data/h36m/S5}
repeat=${3:-3}
takens=$build/tools/takens
bench=$build/bench/takens_bench
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT

measure() {  # "WALL CPU" in seconds (CPU = user + system) of the run of REPEAT with the least wall
  local best="" cpu="" out w c
  for _ in $(seq "$repeat"); do
    /usr/bin/time -o "$work/time" -f "%e %U %S" "$@" > /dev/null 2>&1
    out=$(tail -1 "$work/time")
    w=$(echo "$out" | awk '{ print $1 }'); c=$(echo "$out" | awk '{ printf "%.2f", $2 + $3 }')
    if [ -z "$best" ] || awk -v t="$w" -v b="$best" 'BEGIN { exit !(t < b) }'; then best=$w; cpu=$c; fi
  done
  echo "$best $cpu"
}

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"

cpu_ms=$(perf stat -r 50 -x, -e task-clock "$takens" --version 2>&1 >/dev/null | awk -F, '/task-clock/ { print $1 }')
echo "start-up: takens --version: ${cpu_ms} ms CPU (mean of 50), $(ldd "$takens" | wc -l) shared libraries"

if [ -d "$data" ]; then
  read -r w_takens c_takens < <(measure "$takens" eval "$data" --context 100 --delays 80 --format csv)
  read -r w_numpy c_numpy < <(OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 measure /usr/bin/python3 \
    "$here/numpy_dmdd.py" "$data" --delays 80)
  echo "eval S5 d=80, whole process: takens ${w_takens} s wall (${c_takens} s CPU, $(nproc) threads)," \
       "numpy ${w_numpy} s wall (${c_numpy} s CPU, 1 thread): wall" \
       "$(awk -v a="$w_takens" -v b="$w_numpy" 'BEGIN { printf "%.0fx", b / a }'), CPU" \
       "$(awk -v a="$c_takens" -v b="$c_numpy" 'BEGIN { printf "%.0fx", b / a }')"
else
  echo "eval: no data at $data (needs ../shared/data): skipped"
fi

"$here/long_log.sh" "$build" 3600 "$work/hour.csv"
frames=$(grep -vc '^[#t]' "$work/hour.csv")
mb=$(awk -v b="$(stat -c %s "$work/hour.csv")" 'BEGIN { printf "%.1f", b / 1e6 }')
read -r w_replay c_replay < <(measure "$takens" replay "$work/hour.csv" --method robust --format csv)
json=$(TAKENS_BENCH_LOG="$work/hour.csv" "$bench" --benchmark_filter='replay_model/robust|log_parse' \
       --benchmark_min_time=2 --benchmark_format=json 2>/dev/null)
field() {  # field() NAME_PREFIX KEY: a number from the benchmark's JSON
  echo "$json" | /usr/bin/python3 -c "import json,sys; print([x for x in json.load(sys.stdin)['benchmarks'] if x['name'].startswith('$1')][0]['$2'])"
}
model_wall_us=$(field replay_model real_time); model_cpu_us=$(field replay_model cpu_time)
parse=$(awk -v b="$(field log_parse bytes_per_second)" 'BEGIN { printf "%.0f", b / 1e6 }')
echo "replay, hour-long M5 log ($frames frames, $mb MB), --method robust: ${w_replay} s wall, ${c_replay} s CPU;" \
     "model alone (replay_model/robust x $frames frames):" \
     "$(awk -v u="$model_wall_us" -v n="$frames" 'BEGIN { printf "%.2f", u * n / 1e6 }') s wall," \
     "$(awk -v u="$model_cpu_us" -v n="$frames" 'BEGIN { printf "%.2f", u * n / 1e6 }') s CPU;" \
     "ratio wall $(awk -v t="$w_replay" -v u="$model_wall_us" -v n="$frames" 'BEGIN { printf "%.2f", t / (u * n / 1e6) }')," \
     "CPU $(awk -v t="$c_replay" -v u="$model_cpu_us" -v n="$frames" 'BEGIN { printf "%.2f", t / (u * n / 1e6) }');" \
     "log parsed at $parse MB/s (log_parse)"
