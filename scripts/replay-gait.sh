#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The real Xsens MTw gait recordings (../shared/data/xsens-mtw-gait: subjects 1-5, 28 trials,
# lower back and both feet, 100 Hz): converted into logs, replayed per subject and all pooled,
# with the setting of docs/results.md (context 2 s, 160 delays, an origin every 2.4 s, 0.1/0.2/0.4 s
# ahead), every streaming method and both baselines.
# Writes docs/results/gait-replay-all.csv (pooled), gait-replay-subjects.csv (per subject, all
# channels) and gait-replay.png (error statistics only: the recordings themselves may not be
# copied into the project).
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
mkdir "$tmp/logs"
trials=()
for lb in "$gait"/*_lb.txt; do
  t=$(basename "$lb" _lb.txt)
  "$takens" convert xsens-mtw "$gait/${t}_lb.txt" "$gait/${t}_lf.txt" "$gait/${t}_rf.txt" \
    -o "$tmp/logs/$t.csv" 2> /dev/null
  trials+=("$t")
done
echo "replay-gait: ${#trials[@]} trials converted"
setting=(--stride 240 --context 200 --delays 160 --horizons 10,20,40 --method all "$@")
subjects=$(printf '%s\n' "${trials[@]}" | cut -d- -f1 | sort -un)
for s in $subjects; do
  "$takens" replay "$tmp/logs/$s"-*.csv "${setting[@]}" --format csv > "$tmp/subject-$s.csv"
done
python3 - "$tmp" $subjects > docs/results/gait-replay-subjects.csv <<'PY'
import csv, sys
out = None
for s in sys.argv[2:]:
    # replay's CSV starts with "# key: value" lines saying what it holds
    for r in csv.DictReader(l for l in open(f"{sys.argv[1]}/subject-{s}.csv") if l[0] != "#"):
        if r["site"] != "all":
            continue
        if out is None:
            out = csv.DictWriter(sys.stdout, ["subject"] + list(r.keys()), lineterminator="\n")
            out.writeheader()
        out.writerow({"subject": s, **r})
PY
echo "per subject (all channels): docs/results/gait-replay-subjects.csv"
column -s, -t docs/results/gait-replay-subjects.csv
"$takens" replay "$tmp"/logs/*.csv "${setting[@]}"
"$takens" replay "$tmp"/logs/*.csv "${setting[@]}" --format csv > docs/results/gait-replay-all.csv

# The pooled table as a figure: mean and median error per method against the horizon (log scale:
# the paper's mean runs to 1e6).
python3 - docs/results/gait-replay-all.csv "$tmp" <<'PY'
import csv, sys
rows = [r for r in csv.DictReader(l for l in open(sys.argv[1]) if l[0] != "#") if r["site"] == "all"]
hs = [k[len("mean_h"):] for k in rows[0] if k.startswith("mean_h")]
for stat in ("mean", "median", "worst_vs_zero"):
    with open(f"{sys.argv[2]}/{stat}.dat", "w") as f:
        f.write("# horizon_s " + " ".join(r["method"] for r in rows) + "\n")
        for h in hs:
            f.write(f"{int(h) / 100:g} " + " ".join(r[f"{stat}_h{h}"] for r in rows) + "\n")
print(" ".join(r["method"] for r in rows))
PY
origins=$(awk -F, '!/^#/ && $2 == "all" {print $3; exit}' docs/results/gait-replay-all.csv)
plot_line() {  # the five methods of one statistic
  echo "plot \"$tmp/$1.dat\" using 1:2 w lp lw 3 title 'adaptive DMDd (default)', '' using 1:3 w lp lw 2 title 'robust DMDd', '' using 1:4 w lp lw 2 title 'DMDd (paper)', '' using 1:5 w lp lw 2 dt 2 title 'zero-order hold', '' using 1:6 w lp lw 2 dt 3 title 'constant velocity'"
}
gnuplot <<GP
set terminal pngcairo size 1800,520 font "sans,11"
set output "docs/results/gait-replay.png"
set multiplot layout 1,3 title "Real Xsens MTw gait (subjects 1-5, ${#trials[@]} trials pooled, $origins origins): forecast error, all 9 channels"
set logscale y
set grid
set xlabel "horizon (s)"
set xtics (0.1, 0.2, 0.4)
set xrange [0.05:0.45]
set key top left
set ylabel "mean squared error ((m/s^2)^2)"
set title "mean over origins"
$(plot_line mean)
set title "median over origins"
$(plot_line median)
set title "worst origin / zero-order hold's on the same origin"
set ylabel "ratio"
$(plot_line worst_vs_zero)
unset multiplot
GP
echo "replay-gait: wrote docs/results/gait-replay-{all,subjects}.csv and gait-replay.png"
