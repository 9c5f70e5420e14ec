#!/usr/bin/env bash
# The real Xsens MTw gait recordings (../shared/data/xsens-mtw-gait, 6 trials, lower back and
# both feet, 100 Hz): converted into logs, replayed one trial and all six pooled, with the
# setting of the README (context 2 s, 160 delays, an origin every 2.4 s, 0.1/0.2/0.4 s ahead).
# Writes docs/results/gait-replay-1-1.csv and gait-replay-all.csv (error statistics only: the
# recordings themselves may not be copied into the project).
# usage: scripts/replay-gait.sh [BUILD_DIR] [GAIT_DIR] [extra replay options...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
gait=${2:-../shared/data/xsens-mtw-gait}
shift $(( $# > 2 ? 2 : $# ))
takens="$build/tools/takens"
[ -d "$gait" ] || { echo "replay-gait: no recordings at $gait"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for t in 1 2 3 4 5 6; do
  "$takens" convert xsens-mtw "$gait/1-${t}_lb.txt" "$gait/1-${t}_lf.txt" "$gait/1-${t}_rf.txt" \
    -o "$tmp/1-$t.csv"
done
setting=(--stride 240 --context 200 --delays 160 --horizons 10,20,40 --method both "$@")
"$takens" replay "$tmp/1-1.csv" "${setting[@]}"
"$takens" replay "$tmp/1-1.csv" "${setting[@]}" --format csv > docs/results/gait-replay-1-1.csv
"$takens" replay "$tmp"/1-?.csv "${setting[@]}"
"$takens" replay "$tmp"/1-?.csv "${setting[@]}" --format csv > docs/results/gait-replay-all.csv
