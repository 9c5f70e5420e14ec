#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Human3.6M S5 (../shared/data/h36m/S5, research licence: read from there, never copied): every
# take simulated as five ideal accelerometers (M5) at 100 Hz with `takens simulate`, then all
# 28 logs replayed pooled with context 1 s, 80 delays, an origin every 0.5 s, 0.1/0.2/0.4 s ahead,
# every streaming method and both baselines. Writes docs/results/h36m-m5-replay.csv (error
# statistics only).
# usage: scripts/replay-h36m-m5.sh [BUILD_DIR] [S5_DIR] [extra replay options...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
s5=${2:-../shared/data/h36m/S5}
shift $(( $# > 2 ? 2 : $# ))
takens="$build/tools/takens"
[ -d "$s5" ] || { echo "replay-h36m-m5: no Human3.6M S5 at $s5"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
i=0
for f in "$s5"/*.h5; do
  i=$((i + 1))
  "$takens" simulate "$f" --sites M5 --rate 100 -o "$tmp/take-$i.csv" 2> /dev/null
done
echo "replay-h36m-m5: $i takes simulated"
setting=(--stride 50 --context 100 --delays 80 --horizons 10,20,40 --method all "$@")
"$takens" replay "$tmp"/take-*.csv "${setting[@]}"
"$takens" replay "$tmp"/take-*.csv "${setting[@]}" --format csv > docs/results/h36m-m5-replay.csv
echo "replay-h36m-m5: wrote docs/results/h36m-m5-replay.csv"
