# SPDX-License-Identifier: Apache-2.0
"""Takens: short-term forecasts of human body motion by DMD with delays, numpy in and out.

Arrays are shaped (frames, channels). The C++ core (takens._takens) does the work, with the GIL
released while it computes:

- ``forecast(window, horizon, *, delays, method)``: the batch methods, (horizon, channels);
- ``Anticipator(channels, context, delays, *, method, targets, dtype)``: the streaming cores,
  ``push(frame)`` and ``forecast(horizon)`` -> (horizon, targets), or ``run(frames, horizon,
  stride)`` -> (origins, horizon, targets) in one call;
- ``Log``, ``read_log(path)``, ``write_log(path, log)``: accelerometer logs (docs/log-format.md);
- ``eval_h36m(folder, ...)``: the paper's protocol or the field's MPJPE benchmark on Human3.6M,
  as ``takens eval``;
- ``train(inputs, ...)``, ``Prior``, ``prior_stats``, ``PriorStats.merge``, ``fit_prior``: a
  trained prior, whose per-file statistics merge exactly (a Dask cluster can make them), for
  ``forecast(..., prior=)`` and ``Anticipator(..., prior=)``.

Each has a numpydoc docstring with an example; python/README.md shows them together.
"""
from . import _takens
from ._takens import (DEFAULT_METHOD, MAX_CHANNELS, MAX_CONTEXT, MAX_HORIZON, Anticipator, Log,
                      Prior, PriorStats, __version__, eval_h36m, fit_prior, forecast, read_log,
                      train, write_log)


# A Python function around the extension's, so that it pickles by reference: a cluster's
# scheduler (Dask) sends it to its workers, which an extension's builtin cannot be.
def prior_stats(log, **options):
    return _takens.prior_stats(log, **options)


prior_stats.__doc__ = _takens.prior_stats.__doc__

__all__ = ["Anticipator", "DEFAULT_METHOD", "Log", "MAX_CHANNELS", "MAX_CONTEXT", "MAX_HORIZON",
           "Prior", "PriorStats", "__version__", "eval_h36m", "fit_prior", "forecast",
           "prior_stats", "read_log", "train", "write_log"]
