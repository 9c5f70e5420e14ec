#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""`takens anticipate --osc` read by an independent OSC decoder (Debian's python3-liblo).

`takens fake-device` streams the simulated walk through a pseudo-terminal, `takens anticipate
--osc 127.0.0.1:PORT` forecasts it, and a liblo server of this test receives what it sends. The
test checks the address space docs/live.md gives: one bundle per forecast, its NTP timetag the
frame's time (consecutive bundles' timetags differ by their frames' time exactly, and the newest
is within seconds of now), /takens/frame with an int64 index and a double time, the measured
values and the forecasts of every site equal to the CSV the same run printed (float32), and a
/takens/status message for the device's connection. Exits 77 (CTest: skipped) without liblo.

usage: osc_bundle_test.py TAKENS_BIN SOURCE_DIR WORK_DIR
"""
import os
import subprocess
import sys
import threading
import time

SKIP = 77
SITES = ["RightHand", "LeftHand", "RightFoot", "LeftFoot", "Root"]


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def main():
    try:
        import liblo
    except ImportError:
        print("python3-liblo is absent: skipped")
        return SKIP
    takens, source, work = sys.argv[1], sys.argv[2], sys.argv[3]
    os.makedirs(work, exist_ok=True)
    log = os.path.join(work, "walk.csv")
    subprocess.run([takens, "simulate", os.path.join(source, "data/samples/cmu_02_01_walk.bvh"),
                    "--sites", "M5", "--rate", "100", "--lowpass", "10", "-o", log],
                   check=True, stderr=subprocess.DEVNULL)

    # The receiver: bundles (their timetag and messages in order) and messages outside bundles.
    server = liblo.Server()  # a free port (liblo binds every interface; the sender is loopback)
    bundles, loose = [], []
    state = {"open": None}

    def start(timetag, _):
        state["open"] = (timetag, [])

    def end(_):
        bundles.append(state["open"])
        state["open"] = None

    def message(path, args, types, _src):
        (state["open"][1] if state["open"] is not None else loose).append((path, types, args))

    server.add_bundle_handlers(start, end)
    server.add_method(None, None, message)
    stop = threading.Event()

    def pump():
        while not stop.is_set():
            server.recv(50)

    reader = threading.Thread(target=pump)
    reader.start()

    fake = subprocess.Popen([takens, "fake-device", "--protocol", "suit", "--loop", log],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        spec = fake.stdout.readline().rstrip("\n").split("\t")[1]
        csv_path = os.path.join(work, "forecasts.csv")
        with open(csv_path, "w") as out:
            ant = subprocess.run([takens, "anticipate", spec, "--osc",
                                  "127.0.0.1:%d" % server.port, "--max-latency", "0.6",
                                  "--seconds", "3"],
                                 stdout=out, stderr=subprocess.PIPE, text=True, timeout=60)
        if ant.returncode != 0:
            fail("anticipate exited %d: %s" % (ant.returncode, ant.stderr))
        time.sleep(0.3)  # the last datagrams
    finally:
        fake.terminate()
        fake.wait()
        stop.set()
        reader.join()
    now = liblo.time()

    rows = [line.split(",") for line in open(csv_path).read().splitlines()[1:]]
    if len(rows) < 100:
        fail("only %d forecasts" % len(rows))
    if len(bundles) != len(rows):
        fail("%d bundles for %d CSV rows" % (len(bundles), len(rows)))
    worst = 0.0
    prev = None
    for (timetag, msgs), row in zip(bundles, rows):
        if not msgs or msgs[0][0] != "/takens/frame" or msgs[0][1] != "hd":
            fail("a bundle does not open with /takens/frame hd: %r" % (msgs[:1],))
        frame, t_s = msgs[0][2]
        if abs(t_s - frame / 100.0) > 1e-9 or abs(t_s - float(row[0])) > 1e-4:
            fail("frame %d at t %.6f, the CSV's row at %s" % (frame, t_s, row[0]))
        if prev is not None:
            if frame <= prev[0]:
                fail("frame %d after %d" % (frame, prev[0]))
            # The timetags are the frames' times: they differ as the frames do.
            if abs((timetag - prev[1]) - (frame - prev[0]) / 100.0) > 1e-5:
                fail("timetags %.6f -> %.6f for frames %d -> %d" %
                     (prev[1], timetag, prev[0], frame))
        prev = (frame, timetag)
        by_path = {m[0]: m for m in msgs}
        for s, site in enumerate(SITES):
            for kind, t_want in (("forecast", float(row[1])), ("measured", t_s)):
                m = by_path.get("/takens/%s/%s" % (kind, site))
                if m is None or m[1] != "dfff":
                    fail("frame %d: /takens/%s/%s missing or not dfff: %r" % (frame, kind, site, m))
                if abs(m[2][0] - t_want) > 1e-4:
                    fail("frame %d: %s time %.6f, want %.6f" % (frame, kind, m[2][0], t_want))
            want = [float(v) for v in row[5 + 3 * s:8 + 3 * s]]
            got = by_path["/takens/forecast/%s" % site][2][1:]
            for w, g in zip(want, got):
                worst = max(worst, abs(w - g) / max(1.0, abs(w)))
                if abs(w - g) > 1e-5 * abs(w) + 1e-6:
                    fail("frame %d %s: OSC %r, CSV %r" % (frame, site, got, want))
    if not 0 <= now - prev[1] < 30:
        fail("the last timetag is %.1f s from now" % (now - prev[1]))
    connected = [m for m in loose if m[0] == "/takens/status" and m[2][0] == "connected"]
    if [m[2][1] for m in connected] != [spec] or connected[0][1] != "ss":
        fail("no /takens/status ss 'connected' for %s: %r" % (spec, loose))
    print("[ figures  ] %d bundles, one per CSV row; worst relative difference %.2g; the last "
          "timetag %.2f s before the end" % (len(bundles), worst, now - prev[1]))
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
