"""Every call that computes releases the GIL while it does: a second, pure-Python thread runs
while the call is under way.

How: the second thread spins; this thread takes the GIL back from it (with a switch interval of
0.2 s, the spinner cannot take it again for that long unless the GIL is released), then makes
the call. The spinner's CPU time during the call, over the call's wall time, is about 0 when
the call holds the GIL and about its share of a core (0.5 to 1, however loaded the machine)
when the call releases it. Each call here takes well under 0.2 s, so that one holding the GIL
would not be interrupted."""
import sys
import threading
import time

import numpy as np
import pytest

import takens
from conftest import SHARED

SWITCH_S = 0.2
MIN_SHARE = 0.25  # of the call's wall time, spent by the other thread: 0 when the GIL is held


def other_thread_share(call):
    """CPU seconds a spinning Python thread got during call(), over call()'s wall seconds."""
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [None for _ in iter(stop.is_set, True)])
    interval = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_S)
    try:
        spinner.start()
        clock = time.pthread_getcpuclockid(spinner.ident)
        time.sleep(0.01)  # the spinner takes the GIL; we get it back after SWITCH_S
        cpu0, t0 = time.clock_gettime(clock), time.perf_counter()
        call()
        cpu1, t1 = time.clock_gettime(clock), time.perf_counter()
    finally:
        stop.set()
        spinner.join()
        sys.setswitchinterval(interval)
    return (cpu1 - cpu0) / (t1 - t0)


def motion(frames, channels):
    t = np.arange(frames)[:, None] / 100.0
    f = np.linspace(0.4, 2.3, channels)[None, :]
    return np.sin(2 * np.pi * f * t) + 0.3 * np.cos(2 * np.pi * 1.7 * f * t)


STREAM = motion(400, 30)


def filled(method):
    a = takens.Anticipator(30, 300, 200, method=method, dtype="float64")
    a.run(STREAM[:300], 1, stride=300)
    return a


CALLS = {
    "forecast": lambda: takens.forecast(STREAM[:300], 50, delays=200, method="robust"),
    # Loops of shorter calls: a thread woken when the GIL is released may lose the race for
    # it to a call that is already done; one of many calls is enough.
    "Anticipator.push": lambda a=filled("robust"): [a.push(f) for f in STREAM[300:310]],
    "Anticipator.forecast": lambda a=filled("paper"): [a.forecast(500) for _ in range(10)],
    "Anticipator.run": lambda a=filled("adaptive"): a.run(STREAM[300:], 20),
}


@pytest.mark.parametrize("name", CALLS)
def test_computing_calls_let_another_thread_run(name):
    share = other_thread_share(CALLS[name])
    print(f"{name}: the other thread ran {share:.2f} of the call's time")
    assert share >= MIN_SHARE


def test_read_and_write_log_let_another_thread_run(tmp_path):
    x = motion(5000, 15)
    log = takens.Log(np.arange(len(x)) / 100.0, x, sites=[f"S{i}" for i in range(5)],
                     rate_hz=100)
    share = other_thread_share(lambda: takens.write_log(tmp_path / "log.csv", log))
    assert share >= MIN_SHARE, share
    share = other_thread_share(lambda: takens.read_log(tmp_path / "log.csv"))
    assert share >= MIN_SHARE, share


@pytest.mark.skipif(not (SHARED / "h36m" / "S5").is_dir(),
                    reason=f"Human3.6M not found at {SHARED / 'h36m' / 'S5'} (shared data absent)")
def test_eval_h36m_lets_another_thread_run():
    share = other_thread_share(lambda: takens.eval_h36m(
        SHARED / "h36m" / "S5", sites="M1", threads=1, horizons=(10,), method="zero"))
    assert share >= MIN_SHARE, share


def test_a_call_that_holds_the_gil_is_seen():
    """The measure itself: a C-level numpy call that keeps the GIL (sorting a list of Python
    objects) gives the other thread nothing."""
    items = [str(i) for i in range(200000)]
    assert other_thread_share(lambda: sorted(items)) < 0.05
