#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Reproduces the paper's Tables 1, 3 and 4 and Figure 2 on Human3.6M S5 with `takens eval`,
# writing CSVs (ours beside the paper's) under docs/results/ and the figure as PNG (gnuplot).
# usage: scripts/reproduce-paper.sh [BUILD_DIR] [S5_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
s5=${2:-../shared/data/h36m/S5}
ref=../shared/reference
out=docs/results
takens="$build/tools/takens"
[ -d "$s5" ] || { echo "reproduce-paper: no Human3.6M data at $s5"; exit 1; }
mkdir -p "$out"

# Table 4: MSE at 0.4 s with 2 s of context, d = 10..90; ours, and our cell / the paper's.
delays=(10 20 40 50 60 70 80 90)
for d in "${delays[@]}"; do
  "$takens" eval "$s5" --context 100 --delays "$d" --horizons 20 --format csv |
    grep -v '^#' | tail -n +2 | cut -d, -f1,3 > "$out/.t4_$d"
done
/usr/bin/python3 - "$out" "$ref" "${delays[@]}" <<'PY'
import csv, sys
out, ref, delays = sys.argv[1], sys.argv[2], sys.argv[3:]
ours = {d: dict(l.strip().split(",") for l in open(f"{out}/.t4_{d}")) for d in delays}
paper = {r["action"]: r for r in csv.DictReader(open(f"{ref}/table4-mse-h20-2s-context.csv"))}
actions = sorted(ours[delays[0]])
with open(f"{out}/table4.csv", "w") as f, open(f"{out}/table4-ratio.csv", "w") as g:
    f.write("action," + ",".join(f"dmdd{d}" for d in delays) + "\n")
    g.write("action," + ",".join(f"dmdd{d}" for d in delays) + "\n")
    for a in actions:
        f.write(a + "," + ",".join(f"{float(ours[d][a]):.4g}" for d in delays) + "\n")
        g.write(a + "," + ",".join(f"{float(ours[d][a]) / float(paper[a][f'dmdd{d}']):.3f}"
                                   for d in delays) + "\n")
PY
rm -f "$out"/.t4_*

# Table 1 (DMDd columns): 1 s of context, 30 delays.
"$takens" eval "$s5" --context 50 --delays 30 --format csv > "$out/table1.csv"
# Table 2 analogue: power-spectrum KL, same setting.
"$takens" eval "$s5" --context 50 --delays 30 --metric pskl --format csv > "$out/table2-pskl.csv"
# Table 3: reconstruction of 2 s clips without delays and with 60.
for d in 0 10 20 30 40 50 60; do
  "$takens" eval "$s5" --reconstruct --context 100 --delays "$d" --format csv | grep -v '^#' | tail -n +2 |
    cut -d, -f1,3 > "$out/.t3_$d"
done
{
  echo "action,dmd,dmdd10,dmdd20,dmdd30,dmdd40,dmdd50,dmdd60"
  paste -d, "$out"/.t3_0 <(cut -d, -f2 "$out"/.t3_10) <(cut -d, -f2 "$out"/.t3_20) \
    <(cut -d, -f2 "$out"/.t3_30) <(cut -d, -f2 "$out"/.t3_40) <(cut -d, -f2 "$out"/.t3_50) \
    <(cut -d, -f2 "$out"/.t3_60)
} > "$out/table3.csv"
rm -f "$out"/.t3_*

# Figure 2: 1 s (d=30), 2 s and 4 s (d=80) of context, horizons 5/10/20, plus the baselines.
{
  echo "action,context_s,method,h5,h10,h20"
  for cfg in "50 30 1" "100 80 2" "200 80 4"; do
    set -- $cfg
    for method in dmdd zero cv; do
      "$takens" eval "$s5" --context "$1" --delays "$2" --method "$method" --format csv |
        grep -v '^#' | tail -n +2 | awk -F, -v c="$3" -v m="$method" '{print $1 "," c "," m "," $3 "," $4 "," $5}'
    done
  done
} > "$out/figure2.csv"
/usr/bin/python3 - "$out" <<'PY'
import csv, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/figure2.csv")))
actions = sorted({r["action"] for r in rows})
with open(f"{out}/.fig2.dat", "w") as f:
    for a in actions:
        v = {r["context_s"]: r["h20"] for r in rows if r["action"] == a and r["method"] == "dmdd"}
        f.write(f'{a} {v["1"]} {v["2"]} {v["4"]}\n')
with open(f"{out}/.fig2mean.dat", "w") as f:
    for h, s in (("h5", 0.1), ("h10", 0.2), ("h20", 0.4)):
        def mean(c, m):
            vs = [float(r[h]) for r in rows if r["context_s"] == c and r["method"] == m]
            return sum(vs) / len(vs)
        f.write(f"{s} {mean('1','dmdd')} {mean('2','dmdd')} {mean('4','dmdd')} "
                f"{mean('2','zero')} {mean('2','cv')}\n")
PY
gnuplot <<GP
set terminal pngcairo size 1400,560 font "sans,11"
set output "$out/figure2.png"
set multiplot layout 1,2 title "DMDd on Human3.6M S5 (M17): context length (Figure 2)"
set style data histogram
set style histogram cluster gap 1
set style fill solid 0.8 border -1
set logscale y
set ylabel "MSE at 0.4 s (mm^2)"
set xtics rotate by -40 scale 0
set key top left
set grid ytics
plot "$out/.fig2.dat" using 2:xtic(1) title "1 s context, 30 delays", '' using 3 title "2 s, 80 delays", '' using 4 title "4 s, 80 delays"
unset style
set style data linespoints
set xlabel "horizon (s)"
set ylabel "mean MSE over actions (mm^2)"
set xtics norotate 0.1
set xrange [0.05:0.45]
plot "$out/.fig2mean.dat" using 1:2 title "DMDd, 1 s context" lw 2, '' using 1:3 title "DMDd, 2 s" lw 2, '' using 1:4 title "DMDd, 4 s" lw 2, '' using 1:5 title "zero-order hold (2 s)" dt 2 lw 2, '' using 1:6 title "constant velocity (2 s)" dt 3 lw 2
unset multiplot
GP
rm -f "$out"/.fig2*.dat
echo "reproduce-paper: wrote $(ls "$out" | tr '\n' ' ')"
