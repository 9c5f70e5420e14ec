#!/usr/bin/env bash
# The real Xsens MTw gait recordings (../shared/data/xsens-mtw-gait, 6 trials, lower back and
# both feet, 100 Hz): converted into logs, replayed one trial and all six pooled, with the
# setting of the README (context 2 s, 160 delays, an origin every 2.4 s, 0.1/0.2/0.4 s ahead).
# Writes docs/results/gait-replay-1-1.csv, gait-replay-all.csv and gait-replay.png (error
# statistics only: the recordings themselves may not be copied into the project).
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

# The pooled table as a figure: mean and median error per method against the horizon (log scale:
# the paper's mean runs to 5e6).
python3 - docs/results/gait-replay-all.csv "$tmp" <<'PY'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["site"] == "all"]
hs = [k[len("mean_h"):] for k in rows[0] if k.startswith("mean_h")]
for stat in ("mean", "median"):
    with open(f"{sys.argv[2]}/{stat}.dat", "w") as f:
        f.write("# horizon_s " + " ".join(r["method"] for r in rows) + "\n")
        for h in hs:
            f.write(f"{int(h) / 100:g} " + " ".join(r[f"{stat}_h{h}"] for r in rows) + "\n")
print(" ".join(r["method"] for r in rows))
PY
gnuplot <<GP
set terminal pngcairo size 1300,520 font "sans,11"
set output "docs/results/gait-replay.png"
set multiplot layout 1,2 title "Real Xsens MTw gait (6 trials pooled, 59 origins): forecast error, all 9 channels"
set logscale y
set grid
set xlabel "horizon (s)"
set xtics (0.1, 0.2, 0.4)
set xrange [0.05:0.45]
set key top left
set ylabel "mean squared error ((m/s^2)^2)"
set title "mean over origins"
plot "$tmp/mean.dat" using 1:2 w lp lw 3 title "robust DMDd (default)", '' using 1:3 w lp lw 2 title "DMDd (paper)", '' using 1:4 w lp lw 2 dt 2 title "zero-order hold", '' using 1:5 w lp lw 2 dt 3 title "constant velocity"
set title "median over origins"
plot "$tmp/median.dat" using 1:2 w lp lw 3 title "robust DMDd (default)", '' using 1:3 w lp lw 2 title "DMDd (paper)", '' using 1:4 w lp lw 2 dt 2 title "zero-order hold", '' using 1:5 w lp lw 2 dt 3 title "constant velocity"
unset multiplot
GP
echo "replay-gait: wrote docs/results/gait-replay-{1-1,all}.csv and gait-replay.png"
