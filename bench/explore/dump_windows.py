#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Dumps windows, truths and the numpy forecasts of the chosen method for the C++ cross-check
(bench/explore/check_robust_dmdd.cpp). usage: dump_windows.py  (needs /tmp/gait6/*.csv, see
docs/beyond-the-paper.md); writes /tmp/h36m.bin and /tmp/gait.bin."""
import os, sys; sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dmdd_variants import *
import struct
v=dict(DEFAULT, diff="1", clamp="unit", ridge=1e-3, fb="1")
def dump(path, windows, d, bag, H):
    with open(path,'wb') as f:
        f.write(struct.pack('iiiii', len(windows), windows[0][0].shape[0], windows[0][0].shape[1], H, d))
        for w,t in windows:
            vv=dict(v, delays=bag)
            fc=forecast(w,H,vv)
            f.write(w.T.astype('<f8').tobytes()); f.write(t[:,:H].T.astype('<f8').tobytes()); f.write(fc.T.astype('<f8').tobytes())
G=h36m_windows('../shared/data/h36m/S5',100)
allw=[x for a in sorted(G) for x in G[a]]
dump('/tmp/h36m.bin', allw, 80, [69,79,89], 20)
gw=gait_windows(sorted(glob.glob('/tmp/gait6/1-*.csv')),200,240,40)
dump('/tmp/gait.bin', gw, 160, [139,159,179], 40)
print(len(allw), len(gw))
