#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Exploration: variants of DMDd on real IMU gait logs and Human3.6M, in plain numpy.

DMDd with the amplitudes fitted on the newest delay vector, when X has full column rank, is a
scalar AR(p) recurrence on the frames (p = n - d - 1 regressors, coefficients k shared by all
channels, fitted by least squares over the d+1 block rows of the delay matrix; see
lib/include/takens/stream/anticipator.hpp). Every variant below changes one thing in that fit or in
how the recurrence is run:

  ref      (with diff=1: mean removes the window's mean velocity) frame subtracted from the window before the fit and added back: none | mean | last
  ridge    Tikhonov on the AR column: k = (X^T X + a I)^-1 X^T h_c, a = ridge * trace(X^T X)/p
  rank     eps (numerical rank, the paper) | gd (Gavish-Donoho hard threshold on X) | an integer
  clamp    none | unit (|lambda| > 1 moved onto the unit circle, PyDMD BOP-DMD's "stable")
  delays   one delay count, or several: the forecasts of the models are averaged (bagging over
           embeddings)
  diff     1: fit DMDd on the frame differences and integrate the forecast (the constant mode
           lambda = 1 made exact; ridge then shrinks toward zero-order hold)
  lagclip  1: clip each channel's displacement from the last frame at lag h to the largest
           displacement at lag h inside the window
  fb       1: forward-backward least squares for k (modified covariance method, fbDMD)
  halflife weighted LS: block row l weighted 2^-((d - l) / (halflife (d + 1))), newest rows most
  agg      mean | median | shrink: how the bag's forecasts are combined (element-wise; shrink:
           the mean displacement times mean^2 / (mean^2 + var / models), towards holding where
           the models disagree)
  growth   with clamp: clamp only roots with |lambda|^hmax > growth (1: every |lambda| > 1)
  mixlevels 1: average with the bag of level models (delays + 1, no clamp, lag clip);
           mixdelays=80/.. sets that bag's delays, mixfb=1 fits it forward-backward
  velclip  with diff=1: clip each channel's forecast velocity to the range of its differences
           inside the window (no faster than it moved in the window)
  accclip  with diff=1: clip each step's change of forecast velocity to the largest change of
           velocity inside the window
  guard    replace a forecast by zero-order hold when it leaves the window's range by more
           than `guard` times the window's span (0: off)

usage:
  dmdd_variants.py gait LOG.csv... [--context 200 --delays 160 --stride 240 --horizons 10,20,40]
  dmdd_variants.py h36m DIR        [--context 100 --delays 80 --horizons 5,10,20]
  with --variant 'name:key=value,key=value' (repeatable; delays as 40/60/80 for a bag).
Prints, per variant, the mean and median (gait: over origins, all channels; h36m: mean over
actions of the mean over chunks) per horizon, and the worst ratio forecast error / zero-order
hold error over all windows and horizons.
"""
import argparse
import glob
import os
import re
import sys

import numpy as np

JOINTS17 = [0, 1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27]


# ---------------------------------------------------------------------------------------------
# data
def read_log(path):
    rows = []
    with open(path) as f:
        header = None
        for line in f:
            if line.startswith("#"):
                continue
            if header is None:
                header = line.strip().split(",")
                continue
            cells = line.rstrip("\n").split(",")
            rows.append([float(c) if c != "" else np.nan for c in cells])
    a = np.array(rows)
    return a[:, 1:].T  # channels x frames, NaN = dropped


def gait_windows(logs, context, stride, hmax, closed_up=False):
    """Origins exactly as `takens replay`: a frame with a dropped sample restarts the stream,
    an origin whose future holds a dropped sample or runs past the log is not scored.
    closed_up: drop the incomplete frames and concatenate."""
    out = []
    for path in logs:
        x = read_log(path)
        whole = np.all(np.isfinite(x), axis=0)
        if closed_up:
            x = x[:, whole]
            whole = np.ones(x.shape[1], bool)
        n = x.shape[1]
        run = 0
        for t in range(n):
            if not whole[t]:
                run = 0
                continue
            run += 1
            if run < context or (run - context) % stride != 0:
                continue
            if t + hmax >= n or not np.all(whole[t + 1:t + 1 + hmax]):
                continue
            out.append((x[:, t + 1 - context:t + 1], x[:, t + 1:t + 1 + hmax]))
    return out


def h36m_windows(directory, context, extra=50):
    import h5py
    out = {}
    cols = np.concatenate([[3 * j, 3 * j + 1, 3 * j + 2] for j in JOINTS17])
    chunk = context + extra
    for path in sorted(glob.glob(os.path.join(directory, "*.h5"))):
        action = re.split(r"[ .]", os.path.basename(path))[0]
        with h5py.File(path, "r") as f:
            p = np.asarray(f["3D_positions"], dtype=np.float64)[cols, :]
        for s in range(0, p.shape[1] - chunk + 1, chunk):
            out.setdefault(action, []).append((p[:, s:s + context], p[:, s + context:s + chunk]))
    return out


# ---------------------------------------------------------------------------------------------
# models
def gd_rank(s, rows, cols):
    """Gavish-Donoho (2014) hard threshold, unknown noise: tau = omega(beta) * median(s)."""
    beta = min(rows, cols) / max(rows, cols)
    omega = 0.56 * beta ** 3 - 0.95 * beta ** 2 + 1.82 * beta + 1.43
    return max(1, int(np.sum(s > omega * np.median(s))))


def delay_matrix(w, d):
    m, n = w.shape
    return np.vstack([w[:, k:n - d + k] for k in range(d + 1)])


def ar_coefficients(w, d, ridge=0.0, rank="eps", fb=False, halflife=0.0):
    """The AR column k of the companion operator (p = n - d - 1). fb: forward-backward least
    squares (Marple's modified covariance method; fbDMD): the same k must also predict each
    delay vector from the p after it, in reverse order."""
    H = delay_matrix(w, d)
    if halflife > 0:  # block row l (frame offset l of every delay vector) weighted 2^-(d-l)/hl
        m = w.shape[0]
        wt = 2.0 ** (-(d - np.arange(d + 1)) / (halflife * (d + 1)))
        H = H * np.repeat(np.sqrt(wt), m)[:, None]
    X, hc = H[:, :-1], H[:, -1]
    if fb:
        X = np.vstack([X, H[:, :0:-1]])
        hc = np.concatenate([hc, H[:, 0]])
    U, s, Vt = np.linalg.svd(X, full_matrices=False)
    if rank == "eps":
        r = int(np.sum(s > max(X.shape) * np.finfo(float).eps * s[0]))
    elif rank == "gd":
        r = gd_rank(s, *X.shape)
    else:
        r = min(int(rank), len(s))
    U, s, Vt = U[:, :r], s[:r], Vt[:r]
    a = ridge * np.sum(s ** 2) / X.shape[1]
    f = s / (s ** 2 + a)
    return Vt.T @ (f * (U.T @ hc))


def companion_forecast(w, k, hmax, clamp, growth=1.0):
    """Runs x_{t+1} = sum_i k_i x_{t-p+i} from the window's last p frames (eigen form when
    clamping)."""
    m, n = w.shape
    p = len(k)
    state = w[:, n - p:].copy()
    if clamp == "none":
        out = np.empty((m, hmax))
        for h in range(hmax):
            nxt = state @ k
            out[:, h] = nxt
            state = np.column_stack([state[:, 1:], nxt])
        return out
    C = np.zeros((p, p))
    C[1:, :-1] = np.eye(p - 1)  # state_{t+1} = state_t C
    C[:, -1] = k
    lam, W = np.linalg.eig(C)
    mag = np.abs(lam)
    if clamp == "unit":  # growth > 1: only roots growing more than that over the horizon
        grow = mag > 1 if growth <= 1 else mag ** hmax > growth
        lam = np.where(grow, lam / np.maximum(mag, 1e-300), lam)
    Winv = np.linalg.inv(W)
    Z = state.astype(complex) @ W  # m x p mode coefficients
    out = np.empty((m, hmax))
    last = Winv[:, -1]
    pw = np.ones(p, complex)
    for h in range(hmax):
        pw = pw * lam
        out[:, h] = (Z @ (pw * last)).real
    return out


def forecast(w, hmax, v):
    ds = v["delays"]
    fs = []
    for d in ds:
        if v["ref"] == "mean":
            r = w.mean(axis=1, keepdims=True)
        elif v["ref"] == "last":
            r = w[:, -1:]
        else:
            r = np.zeros((w.shape[0], 1))
        wc = w - r
        if v["diff"] == "1":  # DMDd of the frame differences, integrated back (exact lambda = 1)
            dw = np.diff(w, axis=1)
            mv = dw.mean(axis=1, keepdims=True) if v["ref"] == "mean" else 0.0  # mean velocity
            k = ar_coefficients(dw - mv, d, v["ridge"], v["rank"], v["fb"] == "1", v["halflife"])
            vel = companion_forecast(dw - mv, k, hmax, v["clamp"], v["growth"]) + mv
            if v["accclip"] == "1":  # no channel's velocity changing faster than in the window
                amax = np.max(np.abs(np.diff(dw, axis=1)), axis=1)
                prev = dw[:, -1]
                for s in range(hmax):
                    vel[:, s] = np.clip(vel[:, s], prev - amax, prev + amax)
                    prev = vel[:, s]
            if v["velclip"] == "1":  # no channel faster than it went inside the window
                vel = np.clip(vel, dw.min(axis=1, keepdims=True), dw.max(axis=1, keepdims=True))
            f = w[:, -1:] + np.cumsum(vel, axis=1)
        else:
            k = ar_coefficients(wc, d, v["ridge"], v["rank"], v["fb"] == "1", v["halflife"])
            f = companion_forecast(wc, k, hmax, v["clamp"], v["growth"]) + r
        fs.append(f)
    if v["agg"] == "shrink":  # the bag's mean displacement, shrunk where its members disagree
        D = np.array(fs) - w[:, -1:][None]
        mean, var = D.mean(axis=0), D.var(axis=0) / len(fs)
        f = w[:, -1:] + mean * mean ** 2 / np.maximum(mean ** 2 + var, 1e-300)
    else:
        f = np.median(fs, axis=0) if v["agg"] == "median" else np.mean(fs, axis=0)
    if v["mixlevels"] == "1":  # average with the level-domain bag (d+1 delays, no clamp, lag clip)
        lv = dict(v, diff="0", clamp=v["mixclamp"], ridge=0.0, lagclip="1", mixlevels="0",
                  delays=v["mixdelays"] or [d + 1 for d in ds], fb=v["mixfb"])
        f = 0.5 * (f + forecast(w, hmax, lv))
    if v["lagclip"] == "1":  # displacement from the last frame at lag h within what the window showed
        m, n = w.shape
        D = np.array([np.max(np.abs(w[:, h:] - w[:, :-h]), axis=1) for h in range(1, hmax + 1)]).T
        f = w[:, -1:] + np.clip(f - w[:, -1:], -D, D)
    if v["guard"] > 0:
        lo, hi = w.min(axis=1, keepdims=True), w.max(axis=1, keepdims=True)
        span = np.max(hi - lo) + 1e-12
        if not np.all(np.isfinite(f)) or np.max(np.maximum(f - hi, lo - f)) > v["guard"] * span:
            f = np.repeat(w[:, -1:], hmax, axis=1)
    return f


def baseline(w, hmax, kind):
    if kind == "zero":
        return np.repeat(w[:, -1:], hmax, axis=1)
    step = w[:, -1:] - w[:, -2:-1]
    return w[:, -1:] + step * np.arange(1, hmax + 1)


DEFAULT = dict(ref="none", ridge=0.0, rank="eps", clamp="none", guard=0.0, diff="0", lagclip="0", growth=1.0,
               mixlevels="0", mixclamp="none", fb="0",
               mixdelays=None, mixfb="0", halflife=0.0,
               agg="mean", velclip="0", accclip="0")


def parse_variant(text, delays):
    name, _, spec = text.partition(":")
    v = dict(DEFAULT, delays=[delays])
    for item in filter(None, spec.split(",")):
        key, _, val = item.partition("=")
        if key in ("delays", "mixdelays"):
            v[key] = [int(x) for x in val.split("/")]
        elif key in ("ridge", "guard", "growth", "halflife"):
            v[key] = float(val)
        else:
            v[key] = val
    return name, v


def errors(windows, horizons, fn):
    hmax = max(horizons)
    e = []
    for w, truth in windows:
        f = fn(w, hmax)
        e.append([np.mean((f[:, :h] - truth[:, :h]) ** 2) for h in horizons])
    return np.array(e)  # windows x horizons


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data", choices=["gait", "h36m"])
    ap.add_argument("paths", nargs="+")
    ap.add_argument("--context", type=int)
    ap.add_argument("--delays", type=int)
    ap.add_argument("--stride", type=int, default=240)
    ap.add_argument("--horizons")
    ap.add_argument("--closed-up", action="store_true")
    ap.add_argument("--variant", action="append", default=[])
    a = ap.parse_args()
    gait = a.data == "gait"
    context = a.context or (200 if gait else 100)
    delays = a.delays or (160 if gait else 80)
    horizons = [int(h) for h in (a.horizons or ("10,20,40" if gait else "5,10,20")).split(",")]
    hmax = max(horizons)
    if gait:
        groups = {"all": gait_windows(a.paths, context, a.stride, hmax, a.closed_up)}
    else:
        groups = h36m_windows(a.paths[0], context)
    variants = [("paper", dict(DEFAULT, delays=[delays]))] + [parse_variant(t, delays) for t in a.variant]
    zero = {g: errors(ws, horizons, lambda w, H: baseline(w, H, "zero")) for g, ws in groups.items()}
    rows = [("zero", zero), ("cv", {g: errors(ws, horizons, lambda w, H: baseline(w, H, "cv"))
                                    for g, ws in groups.items()})]
    for name, v in variants:
        rows.append((name, {g: errors(ws, horizons, lambda w, H, v=v: forecast(w, H, v))
                            for g, ws in groups.items()}))
    n = sum(len(ws) for ws in groups.values())
    hs = " ".join(f"{'mean h' + str(h):>11}" for h in horizons)
    ms = " ".join(f"{'med h' + str(h):>11}" for h in horizons) if gait else ""
    print(f"{a.data}: {n} windows, context {context}, delays {delays}")
    print(f"{'method':<16}{hs} {ms}   worst/zoh per horizon")
    for name, e in rows:
        if gait:
            mean = e["all"].mean(axis=0)
            med = np.median(e["all"], axis=0)
        else:  # mean over actions of the mean over chunks
            mean = np.mean([e[g].mean(axis=0) for g in sorted(e)], axis=0)
            med = None
        worst = np.max(np.vstack([e[g] / np.maximum(zero[g], 1e-300) for g in e]), axis=0)
        line = f"{name:<16}" + " ".join(f"{x:11.4g}" for x in mean)
        if med is not None:
            line += " " + " ".join(f"{x:11.4g}" for x in med)
        print(line + "  " + "/".join(f"{x:.3g}" for x in worst))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
