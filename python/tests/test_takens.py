# SPDX-License-Identifier: Apache-2.0
"""The Python package against the C++ CLI and an independent numpy Algorithm 1."""
import csv
import doctest
import importlib.util
import io
import re
import subprocess

import numpy as np
import pytest

import takens
from conftest import SHARED, SOURCE

WALK = SOURCE / "data" / "samples" / "cmu_02_01_walk.bvh"


def csv_rows(f):
    """The rows of a takens CSV after its "# key: value" lines (pandas: comment='#')."""
    return csv.DictReader(line for line in f if not line.startswith("#"))


def numpy_reference():
    """bench/numpy_dmdd.py: the plain-numpy Algorithm 1 (SVD of the explicit delay matrix)."""
    spec = importlib.util.spec_from_file_location("numpy_dmdd", SOURCE / "bench" / "numpy_dmdd.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def motion(frames, channels, seed=1):
    """Smooth multichannel motion: a few damped and undamped sinusoids per channel, plus noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / 50.0
    x = np.zeros((frames, channels))
    for c in range(channels):
        for f in rng.uniform(0.3, 2.5, size=3):
            x[:, c] += rng.uniform(0.5, 2.0) * np.sin(2 * np.pi * f * t + rng.uniform(0, 6))
        x[:, c] += rng.uniform(-5, 5) + 0.01 * rng.standard_normal(frames)
    return x


def test_paper_batch_equals_numpy_algorithm_1():
    ref = numpy_reference()
    for channels, context, delays in [(6, 100, 30), (15, 100, 80), (3, 60, 20)]:
        window = motion(context, channels, seed=channels)
        ours = takens.forecast(window, 20, delays=delays, method="paper")
        theirs = ref.dmdd_forecast(window.T, delays, 20).T  # numpy_dmdd: (channels, frames)
        assert ours.shape == (20, channels)
        scale = np.abs(window).max()
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-6 * scale)


def test_batch_robust_holds_a_constant_and_rejects_nan():
    window = np.full((50, 4), 3.5)
    np.testing.assert_allclose(takens.forecast(window, 5, delays=20, method="robust"), 3.5)
    window[10, 2] = np.nan
    with pytest.raises(ValueError, match="NaN or infinity"):
        takens.forecast(window, 5, delays=20, method="robust")
    with pytest.raises(ValueError, match="window too short"):
        takens.forecast(np.ones((10, 2)), 5, delays=8, method="paper")
    with pytest.raises(ValueError, match="unknown method"):
        takens.forecast(np.ones((50, 2)), 5, delays=8, method="nonsense")


def test_anticipator_errors_are_value_errors_with_the_core_message():
    a = takens.Anticipator(3, 40, 20, dtype="float64")
    assert a.method == takens.DEFAULT_METHOD
    with pytest.raises(ValueError, match="expected 3"):
        a.push(np.zeros(4))
    with pytest.raises(ValueError, match="NaN or infinity in the input"):
        a.push(np.array([0.0, np.inf, 1.0]))
    assert a.stats["rejected_frames"] == 1 and a.stats["frames"] == 0
    with pytest.raises(ValueError, match="window too short"):
        takens.Anticipator(3, 40, 38)
    with pytest.raises(ValueError, match="size exceeds the compile-time capacity"):
        takens.Anticipator(3, 10000, 80)
    with pytest.raises(ValueError, match="unknown method"):
        takens.Anticipator(3, 40, 20, method="nonsense")
    with pytest.raises(TypeError, match="dtype must be float32 or float64"):
        takens.Anticipator(3, 40, 20, dtype="int8")


def test_streaming_equals_batch_and_targets():
    x = motion(130, 6)
    for method, batch in [("paper", "paper"), ("robust", "robust"), ("adaptive", "adaptive")]:
        a = takens.Anticipator(6, 100, 80, method=method, dtype="float64", targets=[4, 1])
        for frame in x[:100]:
            a.push(frame)
        assert a.ready
        f = a.forecast(10)
        assert f.shape == (10, 2) and f.dtype == np.float64
        if method != "paper":  # the robust family's streams equal their batch forms
            b = takens.forecast(x[:100], 10, delays=80, method=batch)
            np.testing.assert_allclose(f, b[:, [4, 1]], rtol=0, atol=1e-8 * np.abs(x).max())
    a32 = takens.Anticipator(6, 100, 80, dtype="float32")
    for frame in x[:100]:
        a32.push(frame)
    assert a32.forecast(5).dtype == np.float32


def test_log_round_trip(tmp_path):
    accel = np.arange(12, dtype=float).reshape(2, 6) / 7.0
    accel[1, 3:6] = np.nan  # the second site dropped in the second frame
    path = tmp_path / "log.csv"
    takens.write_log(path, takens.Log([0.0, 0.01], accel, sites=["Root", "RightHand"],
                                      rate_hz=100, model="ideal", frame="world",
                                      extra=[("seed", "7")]))
    log = takens.read_log(path)
    assert log.sites == ["Root", "RightHand"] and log.rate_hz == 100
    assert (log.model, log.frame, log.source, log.extra) == ("ideal", "world", "python",
                                                             [("seed", "7")])
    np.testing.assert_array_equal(log.accel, accel)  # exact, NaN where dropped
    takens.write_log(tmp_path / "again.csv", log)
    assert (tmp_path / "again.csv").read_text() == path.read_text()
    (tmp_path / "bad.csv").write_text("not a log\n")
    with pytest.raises(ValueError, match="bad.csv"):
        takens.read_log(tmp_path / "bad.csv")


def test_streaming_equals_takens_replay(takens_bin, tmp_path):
    """takens replay --predictions on the simulated walk; the same log streamed here."""
    log_path, pred_path = tmp_path / "walk.csv", tmp_path / "pred.csv"
    subprocess.run([takens_bin, "simulate", str(WALK), "--sites", "M5", "--model", "ideal",
                    "--rate", "100", "-o", str(log_path)], check=True, capture_output=True)
    subprocess.run([takens_bin, "replay", str(log_path), "--config", "M5F5", "--context", "100",
                    "--delays", "80", "--horizons", "5,10,20", "--method", "all", "--stride",
                    "40", "--predictions", str(pred_path)], check=True, capture_output=True)
    cli = {}
    with open(pred_path) as f:
        for r in csv_rows(f):
            cli[(r["method"], int(r["origin_frame"]), r["site"], r["axis"], int(r["h"]))] = \
                float(r["forecast"])
    log = takens.read_log(log_path)
    sites = log.sites
    assert not np.isnan(log.accel).any()
    compared = 0
    for method, label in [("adaptive", "adaptive"), ("robust", "robust"), ("paper", "dmdd")]:
        a = takens.Anticipator(log.accel.shape[1], 100, 80, method=method, dtype="float64")
        for k, frame in enumerate(log.accel):
            a.push(frame)
            if not a.ready or (k - 99) % 40 or k + 20 >= len(log.accel):
                continue
            f = a.forecast(20)
            for s, site in enumerate(sites):
                for ax, axis in enumerate(("ax", "ay", "az")):
                    for h in (1, 10, 20):
                        want = cli[(label, k, site, axis, h)]  # printed to 6 digits
                        assert f[h - 1, 3 * s + ax] == pytest.approx(want, rel=1e-5, abs=1e-9)
                        compared += 1
    assert compared > 100


@pytest.mark.skipif(not (SHARED / "h36m" / "S5").is_dir(),
                    reason=f"Human3.6M not found at {SHARED / 'h36m' / 'S5'} (shared data absent)")
def test_eval_h36m_equals_takens_eval(takens_bin):
    folder = SHARED / "h36m" / "S5"
    for method in ("paper", "robust", "adaptive"):
        out = subprocess.run([takens_bin, "eval", str(folder), "--sites", "M5", "--method",
                              "dmdd" if method == "paper" else method, "--format", "csv"],
                             check=True, capture_output=True, text=True).stdout
        cli = list(csv_rows(io.StringIO(out)))
        ours = takens.eval_h36m(folder, context=100, delays=80, horizons=(5, 10, 20),
                                method=method, sites="M5", signal="position")
        assert [r["action"] for r in ours] == [r["action"] for r in cli]
        for o, c in zip(ours, cli):
            assert o["windows"] == int(c["windows"])
            for h in ("h5", "h10", "h20"):
                assert o[h] == pytest.approx(float(c[h]), rel=1e-5)


@pytest.mark.skipif(not (SHARED / "h36m" / "S5").is_dir(),
                    reason=f"Human3.6M not found at {SHARED / 'h36m' / 'S5'} (shared data absent)")
def test_eval_h36m_mpjpe_equals_takens_eval(takens_bin):
    folder = SHARED / "h36m" / "S5"
    out = subprocess.run([takens_bin, "eval", str(folder), "--protocol", "h36m-mpjpe",
                          "--method", "all", "--format", "csv"],
                         check=True, capture_output=True, text=True).stdout
    cli = list(csv_rows(io.StringIO(out)))
    ours = takens.eval_h36m(folder, protocol="h36m-mpjpe", method="all")
    assert [(r["method"], r["action"]) for r in ours] == [(r["method"], r["action"]) for r in cli]
    for o, c in zip(ours, cli):
        assert o["windows"] == (3584 if o["action"] == "average" else 256)
        for ms in (80, 160, 320, 400, 560, 720, 880, 1000):
            key = f"mpjpe_{ms}ms"
            assert o[key] == pytest.approx(float(c[key]), abs=0.006)  # the CLI prints 2 decimals
    with pytest.raises(ValueError, match="belong to protocol 'paper'"):
        takens.eval_h36m(folder, protocol="h36m-mpjpe", sites="M5")


def test_version_is_the_cmake_project_version():
    text = (SOURCE / "CMakeLists.txt").read_text()
    assert re.search(r"project\(takens VERSION (\S+)", text).group(1) == takens.__version__


def test_type_errors():
    w = motion(100, 2)
    with pytest.raises(TypeError):
        takens.forecast(w, 2.5, delays=20)  # not silently 2 frames
    with pytest.raises(TypeError):
        takens.forecast(w, 5, delays=20.0)
    with pytest.raises(TypeError, match="window must hold real numbers"):
        takens.forecast(w.astype(complex), 5, delays=20)
    a = takens.Anticipator(3, 40, 20)
    with pytest.raises(TypeError, match="frame must hold real numbers"):
        a.push(["a", "b", "c"])
    with pytest.raises(TypeError):
        a.forecast(1.5)
    with pytest.raises(TypeError, match="frames must hold real numbers"):
        a.run(np.zeros((50, 3), dtype=bool), 5)
    with pytest.raises(TypeError):
        takens.Anticipator(3, 40, 20, targets=[0.5])
    assert takens.forecast(w.astype(np.int32), 3, delays=20).dtype == np.float64  # ints convert
    assert takens.forecast(w, np.int64(3), delays=20).shape == (3, 2)  # numpy integers are ints


def test_missing_files_are_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        takens.read_log(tmp_path / "nowhere.csv")
    assert e.value.filename == str(tmp_path / "nowhere.csv")
    with pytest.raises(FileNotFoundError):
        takens.eval_h36m(tmp_path / "nowhere")


def test_value_errors_name_the_argument_and_its_range():
    w = motion(100, 3)
    with pytest.raises(ValueError, match=r"window has 200000 frames; the capacity is 1000 \(MAX_CONTEXT\)"):
        takens.forecast(np.zeros((200000, 3)), 5, delays=80)
    with pytest.raises(ValueError, match=r"horizon 1000000000 outside 1\.\.500 \(MAX_HORIZON\)"):
        takens.forecast(w, 10**9, delays=20)
    with pytest.raises(ValueError, match="horizon 0 outside"):
        takens.forecast(w, 0, delays=20)
    with pytest.raises(ValueError, match="delays 0: must be 1 or more"):
        takens.forecast(w, 5, delays=0)
    with pytest.raises(ValueError, match="window must be 2-D"):
        takens.forecast(w[:, 0], 5, delays=20)
    with pytest.raises(ValueError, match=r"channels 0 outside 1\.\.96 \(MAX_CHANNELS\)"):
        takens.Anticipator(0)
    with pytest.raises(ValueError, match=r"targets: 3 outside 0\.\.2"):
        takens.Anticipator(3, 40, 20, targets=[0, 3])
    a = takens.Anticipator(3, 40, 20)
    with pytest.raises(ValueError, match="horizon 501 outside 1..500"):
        a.forecast(501)
    with pytest.raises(ValueError, match="stride 0: must be 1 or more"):
        a.run(w, 5, stride=0)
    with pytest.raises(ValueError, match="frames has 2 channels, expected 3"):
        a.run(w[:, :2], 5)
    assert takens.MAX_CONTEXT == 1000 and takens.MAX_HORIZON == 500


def test_write_log_refuses_the_logs_own_fields_as_extra_keys(tmp_path):
    for key in ("rate_hz", "sites", "format", "units", "model", "frame", "source"):
        log = takens.Log([0.0], [[0.0, 0.0, 9.81]], sites=["Root"], rate_hz=100,
                         extra=[(key, "x")])
        with pytest.raises(ValueError, match=f"extra header key '{key}' is one of the log's own"):
            takens.write_log(tmp_path / "log.csv", log)
    assert not (tmp_path / "log.csv").exists()


def test_eval_h36m_refuses_what_the_cli_refuses(tmp_path, takens_bin):
    # An empty folder: the settings are checked before any take is looked for.
    cases = [({"delays": 0}, "delays 0: DMD with delays forecasts with 1 delay or more"),
             ({"horizons": (5, 5)}, "horizons: 5 is given twice"),
             ({"threads": -3}, r"threads -3: outside 0\.\.1024"),
             ({"threads": 10**6}, r"threads 1000000: outside 0\.\.1024")]
    for kwargs, says in cases:
        with pytest.raises(ValueError, match=says):
            takens.eval_h36m(tmp_path, **kwargs)
        option, value = next(iter(kwargs.items()))
        value = ",".join(map(str, value)) if isinstance(value, tuple) else str(value)
        cli = subprocess.run([takens_bin, "eval", str(tmp_path), f"--{option}", value],
                             capture_output=True, text=True)
        assert cli.returncode == 2 and f"--{option}" in cli.stderr, cli.stderr
    with pytest.raises(ValueError, match="no \\*.h5 files"):
        takens.eval_h36m(tmp_path)


def test_run_equals_the_push_forecast_loop():
    x = motion(260, 6, seed=3)
    for method in ("adaptive", "robust", "paper"):
        for dtype in (np.float32, np.float64):
            for warm in (0, 30):  # a new anticipator, and one already holding 30 frames
                kwargs = dict(method=method, targets=[5, 0, 2], dtype=dtype)
                a, b = takens.Anticipator(6, 100, 80, **kwargs), takens.Anticipator(6, 100, 80, **kwargs)
                for frame in x[:warm]:
                    a.push(frame)
                    b.push(frame)
                got = a.run(x[warm:], 12, stride=7)
                want, first = [], None
                for k, frame in enumerate(x[warm:]):
                    b.push(frame)
                    if b.ready:
                        first = k if first is None else first
                        if (k - first) % 7 == 0:
                            want.append(b.forecast(12))
                assert got.dtype == dtype and got.shape == (len(want), 12, 3)
                np.testing.assert_array_equal(got, np.stack(want))
                assert a.stats == b.stats


def test_run_stops_at_a_bad_frame_naming_it():
    x = motion(150, 3)
    x[120, 1] = np.nan
    a = takens.Anticipator(3, 100, 80)
    with pytest.raises(ValueError, match=r"frames\[120\]: NaN or infinity"):
        a.run(x, 5)
    assert a.stats["frames"] == 120 and a.stats["rejected_frames"] == 1


def test_reprs_are_short():
    log = takens.Log(np.arange(100000) / 100.0, np.zeros((100000, 3)), sites=["Root"],
                     rate_hz=100)
    assert repr(log) == "Log(frames=100000, sites=['Root'], rate_hz=100.0, model='')"
    a = takens.Anticipator(15, targets=[9, 10, 11])
    assert repr(a) == ("Anticipator(channels=15, context=100, delays=80, method='adaptive', "
                       "targets=[9, 10, 11], dtype='float32')")


PUBLIC = [takens.forecast, takens.Anticipator, takens.Anticipator.push,
          takens.Anticipator.forecast, takens.Anticipator.run, takens.Log, takens.read_log,
          takens.write_log, takens.eval_h36m, takens.Prior, takens.PriorStats,
          takens.prior_stats, takens.fit_prior, takens.train]


def test_docstrings_are_numpydoc_with_an_example_that_runs():
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for obj in PUBLIC:
        text = obj.__doc__
        for section in ("Parameters\n----------", "Examples\n--------"):
            assert section in text, (obj.__qualname__, section)
        tests = finder.find(obj, obj.__qualname__, module=False, globs={})
        assert tests and tests[0].examples, obj.__qualname__
        for t in tests:
            runner.run(t)
    assert runner.failures == 0
    assert runner.tries >= 30
