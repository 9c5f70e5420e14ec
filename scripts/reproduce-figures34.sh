#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The paper's Figures 3 and 4 on Human3.6M S5: the right hand forecast from itself (M1F1), from
# the five accelerometer sites (M5F1) and from all 17 joints (M17F1), for positions (mm^2) and
# for ideal accelerations (A*F1: second time difference of the positions, (mm/frame^2)^2 at
# 50 Hz). Context 100, 80 delays. Writes docs/results/figure3-4.csv and figure3-4.png.
# usage: scripts/reproduce-figures34.sh [BUILD_DIR] [S5_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
s5=${2:-../shared/data/h36m/S5}
out=docs/results
takens="$build/tools/takens"
[ -d "$s5" ] || { echo "reproduce-figures34: no Human3.6M data at $s5"; exit 1; }
mkdir -p "$out"
{
  echo "action,signal,config,h5,h10,h20"
  for signal in position acceleration; do
    for sites in M1 M5 M17; do
      n=${sites#M}
      if [ "$signal" = position ]; then cfg="M${n}F1"; else cfg="A${n}F1"; fi
      "$takens" eval "$s5" --context 100 --delays 80 --sites "$sites" --targets RightHand \
        --signal "$signal" --format csv | grep -v '^#' | tail -n +2 |
        awk -F, -v s="$signal" -v c="$cfg" '{print $1 "," s "," c "," $3 "," $4 "," $5}'
    done
  done
} > "$out/figure3-4.csv"
/usr/bin/python3 - "$out" <<'PY'
import csv, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/figure3-4.csv")))
for signal, name in (("position", "pos"), ("acceleration", "acc")):
    with open(f"{out}/.fig34_{name}.dat", "w") as f:
        for h, s in (("h5", 0.1), ("h10", 0.2), ("h20", 0.4)):
            vals = []
            for n in ("1", "5", "17"):
                cfg = ("M" if signal == "position" else "A") + n + "F1"
                v = [float(r[h]) for r in rows if r["signal"] == signal and r["config"] == cfg]
                vals.append(sum(v) / len(v))
            f.write(f"{s} " + " ".join(f"{v:.6g}" for v in vals) + "\n")
PY
gnuplot <<GP
set terminal pngcairo size 1300,520 font "sans,11"
set output "$out/figure3-4.png"
set multiplot layout 1,2 title "Right hand forecast with and without spatial context (Figures 3 and 4), Human3.6M S5"
set logscale y
set grid
set xlabel "horizon (s)"
set xtics 0.1
set xrange [0.05:0.45]
set key top left
set ylabel "mean MSE over actions (mm^2)"
set title "positions"
plot "$out/.fig34_pos.dat" using 1:2 w lp lw 2 title "M1F1", '' using 1:3 w lp lw 2 title "M5F1", '' using 1:4 w lp lw 2 title "M17F1"
set ylabel "mean MSE over actions ((mm/frame^2)^2, 50 Hz)"
set title "accelerations (second difference)"
plot "$out/.fig34_acc.dat" using 1:2 w lp lw 2 title "A1F1", '' using 1:3 w lp lw 2 title "A5F1", '' using 1:4 w lp lw 2 title "A17F1"
unset multiplot
GP
rm -f "$out"/.fig34_*.dat
echo "reproduce-figures34: wrote $out/figure3-4.csv and $out/figure3-4.png"
