#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The perf guard (CTest perf.guard, label perf): runs the streaming cores' benchmarks briefly
(M5F5 float) and fails when a core's frame costs more than a fixed fraction of the same run's
plain reference (naive_refit) or leaves its band against the other cores. Ratios within one run,
never absolute times, so a slower or loaded machine moves every figure together.

Robust on a loaded machine: each benchmark runs `--repeats` times, interleaved, and a figure is
the minimum over the repetitions (load only ever adds time); a frame's worst (worst_us) is
itself each frame's fastest over the passes through the take (bench_stream.cpp). A check that
fails is rerun up to `--retries` times before the guard fails, for the same reason.

usage: perf_guard.py TAKENS_BENCH [--repeats N] [--min-time S] [--retries N]
"""
import argparse
import json
import subprocess
import sys

CONFIG = "M5F5/float"
CORES = ["stream_update", "stream_update_synthetic", "robust_update", "default_update",
         "prior_update", "naive_refit"]

# (what, numerator, denominator, the bound on numerator / denominator, why).
# "mean" is CPU time per frame, "worst" the worst frame (worst_us).
CHECKS = [
    ("mean", "stream_update", "naive_refit", 1 / 30,
     "the paper core, at least 50x faster than the plain refit (README's bar, margin for load)"),
    ("mean", "stream_update_synthetic", "naive_refit", 1 / 15,
     "the paper core on the rank-5 synthetic frames (truncated form)"),
    ("mean", "robust_update", "naive_refit", 1 / 10, "the robust core"),
    ("mean", "default_update", "naive_refit", 1 / 10, "the adaptive core (the default)"),
    ("mean", "prior_update", "naive_refit", 1 / 4, "the gated core"),
    ("mean", "stream_update_synthetic", "stream_update", 3.0,
     "synthetic frames at most 3x the take's (docs/speed.md)"),
    ("mean", "robust_update", "stream_update", 4.0, "robust core within 4x the paper core"),
    ("mean", "default_update", "stream_update", 4.0, "adaptive core within 4x the paper core"),
    ("mean", "prior_update", "default_update", 5.0,
     "gated core within 5x the adaptive core (2.9-3.5x measured; aim 2x)"),
    ("worst", "stream_update", "naive_refit", 1 / 5, "the paper core's worst frame"),
    ("worst", "stream_update_synthetic", "naive_refit", 1 / 5,
     "the paper core's worst synthetic frame"),
    ("worst", "robust_update", "naive_refit", 1 / 3, "the robust core's worst frame"),
    ("worst", "default_update", "naive_refit", 1 / 3, "the adaptive core's worst frame"),
    ("worst", "prior_update", "naive_refit", 1 / 2, "the gated core's worst frame"),
]


def run_some(bench, cores, repeats, min_time, mean, worst, label):
    cmd = [bench, f"--benchmark_filter=^({'|'.join(cores)})/{CONFIG}$",
           f"--benchmark_repetitions={repeats}", "--benchmark_enable_random_interleaving=true",
           f"--benchmark_min_time={min_time}", "--benchmark_format=json"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        core = b["run_name"].split("/")[0]
        unit = {"us": 1.0, "ns": 1e-3, "ms": 1e3}[b["time_unit"]]
        t = b["cpu_time"] * unit
        mean[core] = min(mean.get(core, t), t)
        w = b.get("worst_us", float("inf"))
        worst[core] = min(worst.get(core, w), w)
        label[core] = b.get("label", "")


def run(bench, repeats, min_time):
    """The cores long enough for a few passes through the take (each frame's worst is a
    min-of-N), the reference (~100x slower, only its mean is used) briefly, right after."""
    mean, worst, label = {}, {}, {}
    run_some(bench, CORES[:-1], repeats, min_time, mean, worst, label)
    run_some(bench, CORES[-1:], repeats, 0.05, mean, worst, label)
    return mean, worst, label


def evaluate(mean, worst):
    failures, lines = [], []
    for what, num, den, bound, why in CHECKS:
        a = (mean if what == "mean" else worst)[num]
        b = mean[den]
        ratio = a / b
        ok = ratio <= bound
        lines.append(f"{'ok  ' if ok else 'FAIL'} {what:5s} {num} / mean {den} = {ratio:.4f} "
                     f"(bound {bound:.4f}; {a:.2f} / {b:.2f} us): {why}")
        if not ok:
            failures.append((what, num, den))
    return failures, lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bench")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--min-time", type=float, default=0.2)
    ap.add_argument("--retries", type=int, default=2)
    args = ap.parse_args()
    for attempt in range(args.retries + 1):
        mean, worst, label = run(args.bench, args.repeats, args.min_time)
        missing = [c for c in CORES if c not in mean]
        if missing:
            print("perf_guard: benchmarks missing from the run:", ", ".join(missing))
            return 1
        failures, lines = evaluate(mean, worst)
        print(f"perf_guard: attempt {attempt + 1}, {CONFIG}, frames: "
              f"{label['stream_update']} / {label['stream_update_synthetic']}")
        for core in CORES:
            print(f"  {core:26s} mean {mean[core]:9.2f} us  worst {worst[core]:9.2f} us")
        print("\n".join(lines))
        if not failures:
            return 0
    return 1


if __name__ == "__main__":
    sys.exit(main())
