#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Can a window choose its own number of delays? Human3.6M S5, M17, context 100, 0.4 s.

For every chunk and d in 40..80 (the paper's DMDd, AR form) prints the mean over actions of:
each fixed d; the hindsight best d per window (the oracle, 1122 against DMDd80's 1338); d chosen
by the smallest in-sample multi-step error (the window's own model run 20 frames from 20
origins inside the window); and the inverse-error weighted error (a proxy for a weighted
combination). usage: backtest_selection.py ../shared/data/h36m/S5   (about 2 minutes)
"""
import sys
import os

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dmdd_variants import h36m_windows, ar_coefficients, companion_forecast  # noqa: E402

DS = [40, 50, 60, 70, 80]
H = 20


def insample(w, k, norig=20):
    n = w.shape[1]
    errs = []
    for t0 in range(n - H - norig + 1, n - H + 1):
        f = companion_forecast(w[:, :t0], k, H, "none")
        errs.append(np.mean((f - w[:, t0:t0 + H]) ** 2))
    return np.mean(errs)


def main():
    groups = h36m_windows(sys.argv[1], 100)
    per = {}
    for action, ws in groups.items():
        for w, truth in ws:
            row = []
            for d in DS:
                k = ar_coefficients(w, d)
                e = np.mean((companion_forecast(w, k, H, "none") - truth[:, :H]) ** 2)
                row.append((e, insample(w, k)))
            per.setdefault(action, []).append(row)
    A = {a: np.array(v) for a, v in per.items()}
    fixed = np.mean([A[a][:, :, 0].mean(0) for a in A], 0)
    for d, e in zip(DS, fixed):
        print(f"d={d}: {e:.1f}")
    print(f"oracle: {np.mean([A[a][:, :, 0].min(1).mean() for a in A]):.1f}")
    sel, comb = [], []
    for a in A:
        e, s = A[a][:, :, 0], A[a][:, :, 1]
        sel.append(e[np.arange(len(e)), s.argmin(1)].mean())
        wts = 1 / s
        wts /= wts.sum(1, keepdims=True)
        comb.append((wts * e).sum(1).mean())
    print(f"select by in-sample error: {np.mean(sel):.1f}")
    print(f"inverse-error weighted (proxy): {np.mean(comb):.1f}")


if __name__ == "__main__":
    main()
