#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Plain numpy DMDd: the reference the C++ evaluation is timed and checked against.

Implements docs/protocol.md's Table 4 protocol (non-overlapping chunks of context+50 frames, M17,
exact DMD on the delay-embedded window, MSE over all observables and predicted frames) with
numpy's LAPACK SVD and eigensolver, window by window, single-threaded.

With --protocol h36m-mpjpe it implements the field's benchmark instead (docs/protocol.md,
"Human3.6M MPJPE"): the standard joints rebuilt, numpy's RandomState(1234567890) windows, the
paper's DMDd on the 22 predicted joints (--rate 50: context and delays at 50 Hz; --rate 25 on
the 25 Hz frames), MPJPE in mm with the copy rules, as `takens eval --protocol h36m-mpjpe
--method dmdd --format csv` prints it.

usage: numpy_dmdd.py DIR [--protocol paper|h36m-mpjpe] [--context 100] [--delays 80]
                         [--horizons 5,10,20] [--rate 50] [--method dmdd|zero] [--repeat 1]
Prints one CSV row per action and, on stderr, the time of the evaluation loop (reading the
files is not timed).
"""
import argparse
import glob
import os
import re
import sys
import time

import h5py
import numpy as np

JOINTS17 = [0, 1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27]


def load(path):
    with h5py.File(path, "r") as f:
        p = np.asarray(f["3D_positions"], dtype=np.float64)  # (96, N)
    cols = np.concatenate([[3 * j, 3 * j + 1, 3 * j + 2] for j in JOINTS17])
    return p[cols, :]  # (51, N)


def dmdd_forecast(window, d, hmax):
    m, n = window.shape
    H = np.vstack([window[:, k:n - d + k] for k in range(d + 1)])
    X, Y = H[:, :-1], H[:, 1:]
    U, s, Vh = np.linalg.svd(X, full_matrices=False)
    tol = max(X.shape) * np.finfo(np.float64).eps * s[0]
    r = int(np.sum(s > tol))
    U, s, V = U[:, :r], s[:r], Vh[:r, :].conj().T
    YVS = Y @ V / s
    St = U.conj().T @ YVS
    lam, W = np.linalg.eig(St)
    keep = lam != 0
    lam, W = lam[keep], W[:, keep]
    Theta = (YVS @ W) / lam
    a = np.linalg.lstsq(Theta, H[:, 1], rcond=None)[0] / lam
    cols = n - d
    out = np.empty((m, hmax))
    for h in range(1, hmax + 1):
        col = Theta[-m:, :] @ (lam ** (cols + h - 1) * a)
        out[:, h - 1] = col.real
    return out


# --- the field's benchmark ----------------------------------------------------------------------
PARENT = [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 12, 16, 17, 18, 19, 20, 19, 22, 12,
          24, 25, 26, 27, 28, 27, 30]
BONE_MM = [0, 132.948591, 442.894612, 454.206447, 162.767078, 74.999437, 132.948826, 442.894413,
           454.206590, 162.767426, 74.999948, 0.1, 233.383263, 257.077681, 121.134938, 115.002227,
           257.077681, 151.034226, 278.882773, 251.733451, 0, 99.999627, 100.000188, 0, 257.077681,
           151.031437, 278.892924, 251.728680, 0, 99.999888, 137.499922, 0]
COPIES, SOURCES = [16, 20, 23, 24, 28, 31], [13, 19, 22, 13, 27, 30]
PREDICTED = [j for j in range(32) if j not in COPIES + [0, 1, 6, 11]]
TARGETS = [2, 4, 8, 10, 14, 18, 22, 25]
STEMS = {"Directions": "directions", "Discussion": "discussion", "Eating": "eating",
         "Greeting": "greeting", "Phoning": "phoning", "Posing": "posing",
         "Purchases": "purchases", "Sitting": "sitting", "SittingDown": "sittingdown",
         "Smoking": "smoking", "Photo": "takingphoto", "Waiting": "waiting",
         "Walking": "walking", "WalkDog": "walkingdog", "WalkTogether": "walkingtogether"}
S5_TAKES = {"sittingdown": ("SittingDown.h5", "SittingDown 1.h5"),
            "takingphoto": ("Photo.h5", "Photo 2.h5")}


def rebuild(p):
    """(96, N) world mm -> (N, 32, 3): standard bone lengths, root-relative, own root frame."""
    x = p.T.reshape(-1, 32, 3)
    out = np.zeros_like(x)
    for j in range(1, 32):
        b = x[:, j] - x[:, PARENT[j]]
        n = np.linalg.norm(b, axis=1, keepdims=True)
        out[:, j] = out[:, PARENT[j]] + BONE_MM[j] * np.where(n > 0, b / np.where(n > 0, n, 1), 0)
    ex = out[:, 6] - out[:, 1]
    ex /= np.linalg.norm(ex, axis=1, keepdims=True)
    ey = out[:, 11] - out[:, 0]
    ey -= np.sum(ey * ex, axis=1, keepdims=True) * ex
    ey /= np.linalg.norm(ey, axis=1, keepdims=True)
    return np.einsum("nab,njb->nja", np.stack([ex, ey, np.cross(ex, ey)], axis=1), out)


def mpjpe_main(args):
    files = sorted(glob.glob(os.path.join(args.dir, "*.h5")))
    actions = {}
    for path in files:
        stem = re.split(r"[ .]", os.path.basename(path))[0]
        if stem in STEMS:
            actions.setdefault(STEMS[stem], []).append(path)
    if os.path.basename(os.path.normpath(args.dir)) == "S5":
        for a, names in S5_TAKES.items():
            if a in actions:
                actions[a] = [os.path.join(args.dir, n) for n in names]
    step = 1 if args.rate == 50 else 2
    windows = {}
    for a, (f1, f2) in sorted(actions.items()):
        takes = []
        for f in (f1, f2):
            with h5py.File(f, "r") as h:
                takes.append(rebuild(np.asarray(h["3D_positions"], dtype=np.float64)))
        rng = np.random.RandomState(1234567890)
        for _ in range(128):
            for t in (0, 1):
                s = rng.randint(16, (len(takes[t]) + 1) // 2 - 150)
                last = 2 * (s + 49)
                ctx = takes[t][last - (args.context - 1) * step:last + 1:step]
                truth = takes[t][[last + 2 * k for k in TARGETS]]
                windows.setdefault(a, []).append((ctx, truth))
    total = sum(len(v) for v in windows.values())
    best = None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        errors = {}
        for a, ws in windows.items():
            for ctx, truth in ws:
                pred = truth.copy()
                if args.method == "zero":
                    pred[:, PREDICTED] = ctx[-1, PREDICTED]
                else:
                    x = ctx[:, PREDICTED].reshape(len(ctx), -1).T
                    f = dmdd_forecast(x, args.delays, 25 * (2 // step))
                    cols = [k * (2 // step) - 1 for k in TARGETS]
                    pred[:, PREDICTED] = f[:, cols].T.reshape(len(TARGETS), len(PREDICTED), 3)
                pred[:, COPIES] = pred[:, SOURCES]
                errors.setdefault(a, []).append(np.linalg.norm(pred - truth, axis=2).mean(axis=1))
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    print("method,action," + ",".join(f"mpjpe_{ms}ms" for ms in (80, 160, 320, 400, 560, 720, 880, 1000)))
    rows = {a: np.mean(np.array(e), axis=0) for a, e in sorted(errors.items())}
    rows["average"] = np.mean(np.array(list(rows.values())), axis=0)
    for a, e in rows.items():
        print(f"{args.method},{a}," + ",".join(f"{v:.2f}" for v in e))
    print(f"numpy: {total} windows in {best:.4f} s (best of {args.repeat})", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--protocol", default="paper", choices=["paper", "h36m-mpjpe"])
    ap.add_argument("--rate", type=int, default=50, choices=[25, 50])
    ap.add_argument("--method", default="dmdd", choices=["dmdd", "zero"])
    ap.add_argument("--context", type=int, default=100)
    ap.add_argument("--delays", type=int, default=80)
    ap.add_argument("--horizons", default="5,10,20")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    if args.protocol == "h36m-mpjpe":
        return mpjpe_main(args)
    horizons = [int(h) for h in args.horizons.split(",")]
    hmax = max(horizons)
    chunk = args.context + 50
    windows = {}
    for path in sorted(glob.glob(os.path.join(args.dir, "*.h5"))):
        action = re.split(r"[ .]", os.path.basename(path))[0]
        x = load(path)
        for start in range(0, x.shape[1] - chunk + 1, chunk):
            windows.setdefault(action, []).append(x[:, start:start + chunk])
    total = sum(len(v) for v in windows.values())
    best = None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        errors = {}
        for action, ws in windows.items():
            for w in ws:
                f = dmdd_forecast(w[:, :args.context], args.delays, hmax)
                truth = w[:, args.context:args.context + hmax]
                errors.setdefault(action, []).append(
                    [np.mean((f[:, :h] - truth[:, :h]) ** 2) for h in horizons])
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    print("action,windows," + ",".join(f"h{h}" for h in horizons))
    for action in sorted(errors):
        e = np.mean(np.array(errors[action]), axis=0)
        print(f"{action},{len(errors[action])}," + ",".join(f"{v:.6g}" for v in e))
    print(f"numpy: {total} windows in {best:.4f} s (best of {args.repeat})", file=sys.stderr)


if __name__ == "__main__":
    main()
