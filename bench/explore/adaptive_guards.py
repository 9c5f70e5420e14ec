#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The decisions of the adaptive DMDd, tried on the robust DMDd's own forecasts.

Takes the logs a `takens replay --method robust --predictions P.csv` run read and that CSV, and
re-scores the robust forecast at every origin after a candidate decision made from the origin's
context window alone (what the streaming core sees). Prints, per candidate, mean and median
over origins and the worst origin against zero-order hold at each horizon, like `takens replay`.
docs/beyond-the-paper.md ("a default that knows when to hold") gives the commands and the table
they print.

usage: adaptive_guards.py PREDICTIONS.csv CONTEXT DELAYS LOG... (logs in replay's order)
"""
import csv
import sys

import numpy as np


def load_predictions(path, horizon=40):
    keys, methods, cells = {}, [], {}
    with open(path) as f:
        rows = csv.reader(line for line in f if not line.startswith("#"))  # metadata lines
        next(rows)
        sites = []
        for log, frame, _t, method, site, axis, h, forecast, truth in rows:
            if method not in methods:
                methods.append(method)
            if site not in sites:
                sites.append(site)
            k = keys.setdefault((int(log), int(frame)), len(keys))
            ch = 3 * sites.index(site) + "xyz".index(axis[1])
            cells.setdefault((k, method), []).append((ch, int(h) - 1, float(forecast), float(truth)))
    nc = 3 * len(sites)
    F = np.zeros((len(methods), len(keys), nc, horizon))
    T = np.zeros((len(keys), nc, horizon))
    for (k, m), lst in cells.items():
        a = np.array(lst)
        ci, hi = a[:, 0].astype(int), a[:, 1].astype(int)
        F[methods.index(m), k, ci, hi] = a[:, 2]
        T[k, ci, hi] = a[:, 3]
    return np.array(sorted(keys, key=keys.get)), methods, F, T


def scores(F, T, Z, hs=(10, 20, 40)):
    out = []
    for h in hs:
        e = ((F[:, :, :h] - T[:, :, :h]) ** 2).mean(axis=(1, 2))
        z = ((Z[:, :, :h] - T[:, :, :h]) ** 2).mean(axis=(1, 2))
        ok = z > 0
        out.append((e.mean(), np.median(e), (e[ok] / z[ok]).max()))
    return out


def decision(c, trim=0.0, clip=True, still=True, agg="sum", span=(2.0, 0.5), gamma=1.0):
    """Range clip (trim: fraction of frames left out at each end) and stillness weight."""
    J = max(1, int(round(span[1] * c + 1e-9)) if span[1] != 0.5 else (c + 1) // 2)

    def apply(f, W):
        n = len(W)
        L = max(1, min(int(span[0] * c), n - J))
        last = W[-1][:, None]
        if clip:
            if trim > 0:
                k = int(np.ceil(trim * n))
                S = np.sort(W, axis=0)
                lo, hi = np.minimum(S[k], W[-1]), np.maximum(S[n - 1 - k], W[-1])
            else:
                lo, hi = W.min(0), W.max(0)
            f = np.clip(f, lo[:, None], hi[:, None])
        if still:
            n1 = np.linalg.norm(W[n - L:] - W[n - L - 1:n - 1], axis=1)
            nJ = np.linalg.norm(W[n - L:] - W[n - L - J:n - J], axis=1)
            s1, sJ = (n1.sum(), nJ.sum()) if agg == "sum" else (np.median(n1), np.median(nJ))
            phi = np.clip(1 - s1 / sJ, 0, 1) if sJ > 0 else 0.0
            f = last + (f - last) * phi**gamma
        return f

    return apply


def main():
    pred, n, d = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    logs = [np.genfromtxt(p, delimiter=",", comments="#")[1:, 1:] for p in sys.argv[4:]]
    c = n - d
    K, M, F, T = load_predictions(pred)
    Z, R = F[M.index("zero")], F[M.index("robust")]
    rows = [("zero-order hold", Z), ("constant velocity", F[M.index("cv")]), ("robust", R)]
    variants = [
        ("range clip (full range)", decision(c, still=False)),
        ("range clip, trimmed 10%", decision(c, trim=0.1, still=False)),
        ("stillness weight alone", decision(c, clip=False)),
        ("range + stillness, L = c", decision(c, span=(1.0, 0.5))),
        ("range + stillness (L = 2c, J = c/2)", decision(c)),
        ("range + stillness, medians of the norms", decision(c, agg="median")),
        ("trimmed 5% + stillness", decision(c, trim=0.05)),
        ("trimmed 10% + stillness ** 0.5", decision(c, trim=0.1, gamma=0.5)),
        ("chosen: trimmed 10% + stillness", decision(c, trim=0.1)),
    ]
    for name, g in variants:
        rows.append((name, np.array([g(R[i], logs[K[i, 0]][K[i, 1] - n + 1:K[i, 1] + 1])
                                     for i in range(len(K))])))
    print(f"{len(K)} origins; mean | median | worst origin / hold's, at 0.1 / 0.2 / 0.4 s")
    for name, G in rows:
        s = scores(G, T, Z)
        print(f"| {name} | " + " / ".join(f"{x[0]:.4g}" for x in s) + " | " +
              " / ".join(f"{x[1]:.4g}" for x in s) + " | " + " / ".join(f"{x[2]:.3g}" for x in s) + " |")


if __name__ == "__main__":
    main()
