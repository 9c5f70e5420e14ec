"""Takens: short-term forecasts of human body motion by DMD with delays, numpy in and out.

Arrays are shaped (frames, channels). The C++ core (takens._takens) does the work, with the GIL
released while it computes:

- ``forecast(window, horizon, *, delays, method)``: the batch methods, (horizon, channels);
- ``Anticipator(channels, context, delays, *, method, targets, dtype)``: the streaming cores,
  ``push(frame)`` and ``forecast(horizon)`` -> (horizon, targets), or ``run(frames, horizon,
  stride)`` -> (origins, horizon, targets) in one call;
- ``Log``, ``read_log(path)``, ``write_log(path, log)``: accelerometer logs (docs/log-format.md);
- ``eval_h36m(folder, ...)``: the paper's protocol on Human3.6M, as ``takens eval``.

Each has a numpydoc docstring with an example; python/README.md shows them together.
"""
from ._takens import (DEFAULT_METHOD, MAX_CHANNELS, MAX_CONTEXT, MAX_HORIZON, Anticipator, Log,
                      __version__, eval_h36m, forecast, read_log, write_log)

__all__ = ["Anticipator", "DEFAULT_METHOD", "Log", "MAX_CHANNELS", "MAX_CONTEXT", "MAX_HORIZON",
           "__version__", "eval_h36m", "forecast", "read_log", "write_log"]
