# SPDX-License-Identifier: Apache-2.0
"""Every call that computes releases the GIL while it does: a second, pure-Python thread runs
while the call is under way.

How: the second thread spins; this thread takes the GIL back from it (with a switch interval of
0.5 s, the spinner cannot take it again for that long unless the GIL is released), then makes the
call. Once the spinner has had BUDGET_S of CPU during the call it sleeps, so the call is not
slowed for long. The spinner gets BUDGET_S of CPU when the call releases the GIL (on any
machine, loaded or not: it only needs its turn) and none when the call holds it. Each call here
takes well under 0.5 s, so that one holding the GIL would not be interrupted."""
import sys
import threading
import time

import numpy as np
import pytest

import takens
from conftest import SHARED

SWITCH_S = 0.5
BUDGET_S = 0.02


def other_thread_cpu(call):
    """CPU seconds a spinning Python thread got while call() ran (at most BUDGET_S)."""
    stop = threading.Event()
    window = [float("inf")]  # the spinner's CPU time when the call started

    def spin():
        while not stop.is_set():
            if time.thread_time() - window[0] > BUDGET_S:
                stop.wait()

    spinner = threading.Thread(target=spin)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_S)
    try:
        spinner.start()
        clock = time.pthread_getcpuclockid(spinner.ident)
        time.sleep(0.01)  # the spinner takes the GIL; we get it back after SWITCH_S
        window[0] = time.clock_gettime(clock)
        call()
        return time.clock_gettime(clock) - window[0]
    finally:
        stop.set()
        spinner.join()
        sys.setswitchinterval(interval)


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
    "Anticipator.push": lambda a=filled("robust"): [a.push(f) for f in STREAM[300:]],
    "Anticipator.forecast": lambda a=filled("paper"): [a.forecast(500) for _ in range(100)],
    "Anticipator.run": lambda a=filled("adaptive"): a.run(STREAM[300:], 20),
}


@pytest.mark.parametrize("name", CALLS)
def test_computing_calls_let_another_thread_run(name):
    cpu = other_thread_cpu(CALLS[name])
    print(f"{name}: the other thread ran {1000 * cpu:.1f} ms during it")
    assert cpu >= BUDGET_S / 2


def test_read_and_write_log_let_another_thread_run(tmp_path):
    x = motion(5000, 15)
    log = takens.Log(np.arange(len(x)) / 100.0, x, sites=[f"S{i}" for i in range(5)],
                     rate_hz=100)
    assert other_thread_cpu(lambda: takens.write_log(tmp_path / "log.csv", log)) >= BUDGET_S / 2
    assert other_thread_cpu(lambda: takens.read_log(tmp_path / "log.csv")) >= BUDGET_S / 2


@pytest.mark.skipif(not (SHARED / "h36m" / "S5").is_dir(),
                    reason=f"Human3.6M not found at {SHARED / 'h36m' / 'S5'} (shared data absent)")
def test_eval_h36m_lets_another_thread_run():
    cpu = other_thread_cpu(lambda: takens.eval_h36m(
        SHARED / "h36m" / "S5", sites="M1", threads=1, horizons=(10,), method="zero"))
    assert cpu >= BUDGET_S / 2


def test_a_call_that_holds_the_gil_is_seen():
    """The measure itself: a call that keeps the GIL (sorting a list of Python strings) gives
    the other thread nothing."""
    items = [str(i) for i in range(200000)]
    assert other_thread_cpu(lambda: sorted(items)) < BUDGET_S / 10
