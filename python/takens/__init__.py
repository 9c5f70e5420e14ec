"""Takens in Python: DMD with delays forecasts of body motion, numpy in and out.

Arrays are shaped (frames, channels). The C++ core does the work (see the repository's README):

- ``forecast(window, horizon, delays=..., method=...)``: the batch methods, (horizon, channels);
- ``Anticipator(channels, context, delays, method=..., targets=None, dtype=...)``: the streaming
  cores, ``push(frame)`` per frame and ``forecast(horizon)`` -> (horizon, targets);
- ``read_log(path)`` / ``write_log(path, log)``: accelerometer logs (docs/log-format.md);
- ``eval_h36m(folder, ...)``: the paper's protocol on Human3.6M, as ``takens eval``.
"""
import dataclasses
import warnings

import numpy as np

from . import _takens

#: The default streaming method of ``takens replay`` and ``takens anticipate`` (and here).
DEFAULT_METHOD = _takens.DEFAULT_METHOD

__all__ = ["Anticipator", "DEFAULT_METHOD", "Log", "eval_h36m", "forecast", "read_log",
           "write_log"]


def forecast(window, horizon, *, delays, method="adaptive"):
    """Forecast the ``horizon`` frames after ``window`` (frames, channels) by a batch method:
    ``"adaptive"`` (the default of replay and anticipate: the robust DMDd clipped to each
    channel's range and held in proportion to stillness, adaptive_dmdd.hpp; for accelerations),
    ``"robust"`` (the robust DMDd, robust_dmdd.hpp) or ``"paper"`` (Algorithm 1 as
    ``takens eval`` runs it). Returns float64 (horizon, channels). Warns (RuntimeWarning) when
    the model was unusable and the forecast holds the last frame."""
    out, held = _takens.forecast_batch(np.asarray(window, dtype=np.float64), int(horizon),
                                       int(delays), method)
    if held:
        warnings.warn(f"takens.forecast({method!r}): no usable model, holding the last frame",
                      RuntimeWarning, stacklevel=2)
    return out


class Anticipator:
    """A streaming forecaster: fixed memory, one model refitted at every frame.

    ``method``: a streaming method name as ``takens replay --method`` takes it (default
    ``DEFAULT_METHOD``); ``targets``: the channel indices forecast (default: all); ``dtype``:
    ``"float32"`` (what a wearable runs) or ``"float64"``. A frame of the wrong size or with
    NaN/inf raises ValueError (the frame is not taken; ``stats["rejected_frames"]`` counts it).
    """

    def __init__(self, channels, context, delays, *, method=None, targets=None,
                 dtype="float32"):
        self.method = DEFAULT_METHOD if method is None else method
        self.dtype = np.dtype(dtype)
        self._core = _takens.make_anticipator(int(channels), int(context), int(delays),
                                              self.method,
                                              [] if targets is None else [int(t) for t in targets],
                                              self.dtype.name)

    def push(self, frame):
        """Take the newest frame, (channels,)."""
        self._core.push(np.asarray(frame, dtype=self.dtype))

    @property
    def ready(self):
        """True once ``context`` frames are held."""
        return self._core.ready

    def forecast(self, horizon):
        """The next ``horizon`` frames of the targets, (horizon, targets). Before ``ready``, or
        without a usable model, it holds the last frame (``stats["fallback_forecasts"]``);
        ValueError before the first frame."""
        return self._core.forecast(int(horizon))

    @property
    def stats(self):
        """Counters of the core: frames, rejected_frames, refits, forecasts, fallbacks, ..."""
        return self._core.stats

    def reset(self):
        """Forget every frame (a gap in the stream)."""
        self._core.reset()


@dataclasses.dataclass
class Log:
    """An accelerometer log: ``t_s`` (frames,), ``accel`` (frames, 3 x sites) in m/s^2 with NaN
    where a sample was dropped, ``header`` a dict (sites, rate_hz, model, frame, source, extra)."""
    t_s: np.ndarray
    accel: np.ndarray
    header: dict
    truncated: bool = False

    @property
    def sites(self):
        return list(self.header["sites"])


def read_log(path):
    """Read a log (docs/log-format.md) into a ``Log``; malformed input raises ValueError
    "file:line:column: problem"."""
    d = _takens.read_log(str(path))
    return Log(t_s=d["t_s"], accel=d["accel"], header=d["header"], truncated=d["truncated"])


def write_log(path, log=None, *, t_s=None, accel=None, sites=None, rate_hz=None, model="",
              frame="", source="python", extra=(), precision=0):
    """Write a log: a ``Log``, or ``t_s``, ``accel`` (NaN: dropped) and ``sites``, ``rate_hz``.
    ``precision`` 0 writes values that read back exactly."""
    if log is not None:
        h = log.header
        t_s, accel = log.t_s, log.accel
        sites, rate_hz = h["sites"], h["rate_hz"]
        model, frame, source = h.get("model", model), h.get("frame", frame), h.get("source", source)
        extra = h.get("extra", extra)
    if t_s is None or accel is None or sites is None or rate_hz is None:
        raise ValueError("write_log needs a Log, or t_s, accel, sites and rate_hz")
    _takens.write_log(str(path), np.asarray(t_s, dtype=np.float64),
                      np.asarray(accel, dtype=np.float64), list(sites), float(rate_hz), model,
                      frame, source, [tuple(kv) for kv in extra], int(precision))


def eval_h36m(folder, *, context=100, delays=80, horizons=(5, 10, 20), method="paper",
              sites="M17", signal="position", targets=None, threads=0):
    """``takens eval`` on the Human3.6M takes (*.h5) of ``folder``: one dict per action, the
    CLI's CSV columns (action, windows, h5, h10, ...), errors in mm^2 (or (mm/frame^2)^2)."""
    return _takens.eval_h36m(str(folder), int(context), int(delays), [int(h) for h in horizons],
                             method, sites, signal, [] if targets is None else list(targets),
                             int(threads))
