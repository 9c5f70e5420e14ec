#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Leave-one-subject-out evaluation of the trained prior on accelerometer logs.

For each subject folder S (a folder of logs: one person), `takens train` a prior on every other
folder, `takens replay` S's logs with it (--predictions), and pool the scored origins of all
held-out subjects: per method and horizon the mean and median over origins of the mean squared
error over every target channel and the h frames (as `takens replay` scores an origin, site
"all"), and the worst origin's ratio to zero-order hold's error on the same origin.

usage: prior_loso.py TAKENS FOLDER... [--out PREFIX] [-- REPLAY OPTIONS]
Writes PREFIX.csv (method,horizon_frames,horizon_s,mean,median,worst_vs_zero; (m/s^2)^2),
PREFIX.json (the same with the settings) and PREFIX.png; prints the table.
"""
import argparse
import collections
import csv
import json
import os
import subprocess
import sys
import tempfile

import numpy as np


def main():
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser()
    ap.add_argument("takens")
    ap.add_argument("folders", nargs="+")
    ap.add_argument("--out", default="prior-loso")
    args = ap.parse_args(argv)
    replay = extra or ["--stride", "240", "--context", "200", "--delays", "160",
                       "--horizons", "10,20,40"]
    horizons = [int(h) for h in replay[replay.index("--horizons") + 1].split(",")]
    # errors[method][h] -> list over origins; per-origin zero error for the worst ratio.
    errors = collections.defaultdict(lambda: collections.defaultdict(list))
    rate_hz = None
    with tempfile.TemporaryDirectory() as tmp:
        for k, held in enumerate(args.folders):
            others = [f for f in args.folders if f != held]
            prior = os.path.join(tmp, "prior")
            print(f"[{k + 1}/{len(args.folders)}] train without {held}", file=sys.stderr, flush=True)
            subprocess.run([args.takens, "train", *others, "-o", prior], check=True,
                           stderr=subprocess.DEVNULL)
            logs = sorted(os.path.join(held, f) for f in os.listdir(held) if f.endswith(".csv"))
            pred = os.path.join(tmp, "pred.csv")
            out = subprocess.run([args.takens, "replay", *logs, "--prior", prior, *replay,
                                  "--predictions", pred, "--format", "json"],
                                 check=True, capture_output=True, text=True)
            with open(logs[0]) as f:  # the log's header: "# rate_hz: 100"
                for line in f:
                    if not line.startswith("#"):
                        break
                    if line.startswith("# rate_hz:"):
                        rate_hz = float(line.split(":", 1)[1])
            # Squared errors per (log, origin, method) and frame ahead, summed over channels.
            sq = collections.defaultdict(lambda: collections.defaultdict(float))
            counts = collections.defaultdict(lambda: collections.defaultdict(int))
            with open(pred) as f:  # after the "# key: value" lines saying what it holds
                for row in csv.DictReader(line for line in f if not line.startswith("#")):
                    key = (row["log"], row["origin_frame"], row["method"])
                    h = int(row["h"])
                    sq[key][h] += (float(row["forecast"]) - float(row["truth"])) ** 2
                    counts[key][h] += 1
            origins = collections.defaultdict(dict)
            for (log, origin, method), per_h in sq.items():
                cum, n = 0.0, 0
                values = {}
                for h in range(1, max(horizons) + 1):
                    cum += per_h.get(h, 0.0)
                    n += counts[(log, origin, method)].get(h, 0)
                    if h in horizons:
                        values[h] = cum / n if n else float("nan")
                origins[(log, origin)][method] = values
            for per_method in origins.values():
                for method, values in per_method.items():
                    for h in horizons:
                        z = per_method.get("zero", {}).get(h, float("nan"))
                        errors[method][h].append((values[h], z))
    rows = []
    for method, per_h in errors.items():
        for h in horizons:
            e = np.array([v for v, _ in per_h[h]])
            z = np.array([z for _, z in per_h[h]])
            ok = z > 0
            rows.append({"method": method, "horizon_frames": h,
                         "horizon_s": h / rate_hz if rate_hz else None,
                         "origins": int(len(e)), "mean": float(np.mean(e)),
                         "median": float(np.median(e)),
                         "worst_vs_zero": float(np.max(e[ok] / z[ok])) if ok.any() else None})
    with open(args.out + ".csv", "w") as f:
        f.write("# leave-one-subject-out, errors in (m/s^2)^2 pooled over held-out origins; "
                f"replay options: {' '.join(replay)}\n")
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(args.out + ".json", "w") as f:
        json.dump({"unit": "(m/s^2)^2", "folders": args.folders, "replay_options": replay,
                   "rate_hz": rate_hz, "rows": rows}, f, indent=2)
    print(f"{'method':10}" + "".join(f"{'mean ' + str(h):>11}" for h in horizons) +
          "".join(f"{'median ' + str(h):>11}" for h in horizons) +
          "".join(f"{'worst ' + str(h):>10}" for h in horizons))
    for method in errors:
        r = [x for x in rows if x["method"] == method]
        print(f"{method:10}" + "".join(f"{x['mean']:11.2f}" for x in r) +
              "".join(f"{x['median']:11.2f}" for x in r) +
              "".join(f"{x['worst_vs_zero']:10.2f}" for x in r))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        for method in errors:
            r = [x for x in rows if x["method"] == method]
            for ax, key in zip(axes, ("mean", "median")):
                ax.plot([x["horizon_s"] for x in r], [x[key] for x in r], marker="o", label=method)
        for ax, key in zip(axes, ("mean", "median")):
            ax.set_xlabel("horizon (s)")
            ax.set_ylabel(f"{key} squared error, (m/s^2)^2")
            ax.grid(True, alpha=0.3)
            if key == "mean":
                ax.set_ylim(0, 1.5 * max(x["mean"] for x in rows if x["method"] == "zero"))
        axes[1].legend()
        fig.suptitle(f"Leave one subject out ({len(args.folders)} subjects)")
        fig.tight_layout()
        fig.savefig(args.out + ".png", dpi=100)
    except ImportError:
        print("matplotlib missing: no PNG", file=sys.stderr)


if __name__ == "__main__":
    main()
