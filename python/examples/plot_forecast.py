# SPDX-License-Identifier: Apache-2.0
"""The example of python/README.md: the bundled simulated walk (five accelerometers, 100 Hz)
streamed through the default anticipator; every 20 frames the right hand's next 0.2 s are
forecast and drawn over what came. Writes docs/results/python-example.png (or the path given).

usage: python3 python/examples/plot_forecast.py [OUT.png]
"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import takens  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs/results/python-example.png"

log = takens.read_log(ROOT / "firmware/data/cmu_02_01_walk_m5.csv")  # (frames, 15), m/s^2
hand = 3 * log.sites.index("RightHand")  # its x, y, z columns
a = takens.Anticipator(log.accel.shape[1], context=100, delays=80, targets=[hand, hand + 1, hand + 2])
fig, ax = plt.subplots(figsize=(9, 3.5))
ax.plot(log.t_s, log.accel[:, hand], color="0.6", lw=1, label="right hand, x (simulated)")
errors, holds = [], []
for k, frame in enumerate(log.accel):
    a.push(frame)
    if a.ready and k % 20 == 0 and k + 20 < len(log.accel):
        f = a.forecast(20)  # (20, 3): the next 20 frames of the right hand
        t = log.t_s[k + 1:k + 21]
        ax.plot(t, f[:, 0], color="C0", lw=1.5,
                label=f"{a.method} forecast, 0.2 s" if not errors else None)
        truth = log.accel[k + 1:k + 21, hand:hand + 3]
        errors.append(np.mean((f - truth) ** 2))
        holds.append(np.mean((log.accel[k, hand:hand + 3] - truth) ** 2))
ax.set_xlabel("t (s)")
ax.set_ylabel("acceleration (m/s$^2$)")
ax.set_title(f"takens.Anticipator on the bundled CMU walk: mean squared error {np.mean(errors):.3g}"
             f" (holding the last frame: {np.mean(holds):.3g}) (m/s$^2$)$^2$", fontsize=9)
ax.legend(loc="upper right", fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=110)
print(f"{len(errors)} forecasts, mean squared error {np.mean(errors):.4g} "
      f"(zero-order hold {np.mean(holds):.4g}) (m/s^2)^2 -> {out}")
