#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Is the forecast independent of where the world origin is? Human3.6M S5, M17, 0.4 s.

Moves every joint 3 m along x, forecasts, moves back: the paper's DMDd (levels) changes
(1338 to 1413 mm^2), the chosen method (differences) does not. usage: translation_invariance.py
../shared/data/h36m/S5  (about 1 minute)
"""
import os
import sys; sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dmdd_variants import *
G=h36m_windows(sys.argv[1], 100)
vA=dict(DEFAULT,diff="1",clamp="unit",ridge=1e-3,delays=[69,79,89])
vP=dict(DEFAULT,delays=[80])
for shift in (0.0, 3000.0):
    for name,v in (("paper",vP),("chosen",vA)):
        e=[]
        for a in sorted(G):
            ea=[]
            for w,t in G[a]:
                off=np.zeros((w.shape[0],1)); off[0::3]=shift  # every joint's x moved by shift mm
                f=forecast(w+off,20,v)-off
                ea.append(np.mean((f-t[:,:20])**2))
            e.append(np.mean(ea))
        print(f"x shifted {shift:.0f} mm: {name} 0.4 s {np.mean(e):.1f}")
