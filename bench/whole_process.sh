#!/usr/bin/env bash
# Whole-process figures (issue 17), as a user times the commands, one after the other:
#   1. start-up: `takens --version`, CPU time (user + system, perf stat's task-clock, mean of 50)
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

wall() {  # best wall time in seconds of REPEAT runs of "$@" (stdout discarded)
  local best="" t0 t1 t
  for _ in $(seq "$repeat"); do
    t0=$(date +%s.%N); "$@" > /dev/null 2>&1; t1=$(date +%s.%N)
    t=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f", b - a }')
    if [ -z "$best" ] || awk -v t="$t" -v b="$best" 'BEGIN { exit !(t < b) }'; then best=$t; fi
  done
  echo "$best"
}

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"

cpu_ms=$(perf stat -r 50 -x, -e task-clock "$takens" --version 2>&1 >/dev/null | awk -F, '/task-clock/ { print $1 }')
echo "start-up: takens --version: ${cpu_ms} ms CPU (mean of 50), $(ldd "$takens" | wc -l) shared libraries"

if [ -d "$data" ]; then
  t_takens=$(wall "$takens" eval "$data" --context 100 --delays 80 --format csv)
  t_numpy=$(OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 wall /usr/bin/python3 "$here/numpy_dmdd.py" "$data" --delays 80)
  echo "eval S5 d=80, whole process: takens ${t_takens} s, numpy ${t_numpy} s," \
       "$(awk -v a="$t_takens" -v b="$t_numpy" 'BEGIN { printf "%.0fx", b / a }')"
else
  echo "eval: no data at $data (needs ../shared/data): skipped"
fi

"$here/long_log.sh" "$build" 3600 "$work/hour.csv"
frames=$(grep -vc '^[#t]' "$work/hour.csv")
mb=$(awk -v b="$(stat -c %s "$work/hour.csv")" 'BEGIN { printf "%.1f", b / 1e6 }')
t_replay=$(wall "$takens" replay "$work/hour.csv" --method robust --format csv)
json=$(TAKENS_BENCH_LOG="$work/hour.csv" "$bench" --benchmark_filter='replay_model/robust|log_parse' \
       --benchmark_min_time=2 --benchmark_format=json 2>/dev/null)
model_us=$(echo "$json" | /usr/bin/python3 -c 'import json,sys; b=[x for x in json.load(sys.stdin)["benchmarks"] if x["name"].startswith("replay_model")][0]; print(b["real_time"])')
parse=$(echo "$json" | /usr/bin/python3 -c 'import json,sys; b=[x for x in json.load(sys.stdin)["benchmarks"] if x["name"].startswith("log_parse")][0]; print("%.0f" % (b["bytes_per_second"] / 1e6))')
echo "replay, hour-long M5 log ($frames frames, $mb MB), --method robust: ${t_replay} s;" \
     "model alone ${model_us} us/frame x $frames = $(awk -v u="$model_us" -v n="$frames" 'BEGIN { printf "%.2f", u * n / 1e6 }') s;" \
     "ratio $(awk -v t="$t_replay" -v u="$model_us" -v n="$frames" 'BEGIN { printf "%.2f", t / (u * n / 1e6) }');" \
     "log parsed at $parse MB/s"
