#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The live view in a real headless browser (CTest sinks.browser).

`takens fake-device` streams the simulated walk through a pseudo-terminal; `takens anticipate
--serve 127.0.0.1:0` forecasts it and serves the page; headless Chromium, driven over the DevTools
protocol on a pipe (--remote-debugging-pipe: no port opened), loads the page and the test checks:
events arrive and are drawn (a screenshot of the plot area is not blank), the page shows the
stream gone when the anticipator stops and reconnects by itself when it is started again on the
same port, and it shows a device that disconnects and comes back. Loopback only. Exits 77 (CTest:
skipped) when chromium is absent.

usage: browser_test.py TAKENS_BIN SOURCE_DIR WORK_DIR [--screenshot OUT.png]
"""
import base64
import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
import zlib

SKIP = 77


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def wait_for(what, pred, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(0.1)
    fail("timed out after %.0f s waiting for %s" % (timeout_s, what))


class Browser:
    """Chromium with the DevTools protocol on fds 3 (commands in) and 4 (replies out)."""

    def __init__(self, exe, profile):
        cmd_r, self.cmd_w = os.pipe()
        self.resp_r, resp_w = os.pipe()

        def fds():
            os.dup2(cmd_r, 3)
            os.dup2(resp_w, 4)

        self.proc = subprocess.Popen(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe",
             "--user-data-dir=" + profile, "--window-size=1200,860", "--no-first-run",
             "--disable-extensions", "--disable-background-networking", "--disable-sync",
             "--hide-scrollbars", "--mute-audio", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=open(profile + ".log", "w"), preexec_fn=fds, pass_fds=(3, 4))
        os.close(cmd_r)
        os.close(resp_w)
        self.buf = b""
        self.next_id = 0
        self.session = None

    def call(self, method, params=None, session=True, timeout_s=10):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self.cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while True:
            while b"\0" in self.buf:
                raw, self.buf = self.buf.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self.next_id:
                    if "error" in reply:
                        fail("%s: %s" % (method, reply["error"]))
                    return reply.get("result", {})
            if time.monotonic() > deadline:
                fail("no DevTools reply to " + method)
            import select
            r, _, _ = select.select([self.resp_r], [], [], 0.5)
            if r:
                chunk = os.read(self.resp_r, 1 << 20)
                if not chunk:
                    fail("chromium exited (see %s)" % self.proc.args[5])
                self.buf += chunk

    def attach(self):
        targets = self.call("Target.getTargets", session=False)["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget",
                                 {"targetId": page["targetId"], "flatten": True},
                                 session=False)["sessionId"]

    def eval(self, expr):
        r = self.call("Runtime.evaluate", {"expression": expr, "returnByValue": True})
        return r.get("result", {}).get("value")

    def view(self):
        return self.eval("window.takensView ? JSON.parse(JSON.stringify(window.takensView)) : null")

    def screenshot(self):
        return base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"})["data"])

    def close(self):
        try:
            self.call("Browser.close", session=False, timeout_s=3)
        except SystemExit:
            pass
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def png_rgb(data):
    """Pixels of an 8-bit RGB or RGBA, non-interlaced PNG (what Chromium writes): rows of tuples."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        fail("screenshot is not a PNG")
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or ctype not in (2, 6) or interlace:
                fail("unexpected PNG format %d/%d/%d" % (depth, ctype, interlace))
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, h, bpp, rows


def coloured_pixels(png, rect):
    """Pixels inside rect (x, y, w, h) that are clearly coloured (the ax/ay/az lines): the page's
    background, panels and grid are all greys."""
    w, h, bpp, rows = png_rgb(png)
    x0, y0 = max(0, int(rect[0])), max(0, int(rect[1]))
    x1, y1 = min(w, int(rect[0] + rect[2])), min(h, int(rect[1] + rect[3]))
    n = 0
    for y in range(y0, y1):
        line = rows[y]
        for x in range(x0, x1):
            r, g, b = line[x * bpp], line[x * bpp + 1], line[x * bpp + 2]
            if max(r, g, b) - min(r, g, b) > 60 and not (r > 240 and g > 180 and b > 180):
                n += 1  # (not the light red band of a device away)
    return n


class Proc:
    def __init__(self, args, out, err):
        self.err = err
        self.p = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=out,
                                  stderr=open(err, "w"))

    def stop(self, sig=signal.SIGTERM):
        if self.p.poll() is None:
            self.p.send_signal(sig)
            try:
                self.p.wait(10)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()

    def text(self):
        with open(self.err) as f:
            return f.read()


def main():
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    takens, source, work = sys.argv[1:4]
    shot = sys.argv[sys.argv.index("--screenshot") + 1] if "--screenshot" in sys.argv else None
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        print("SKIP: chromium not found (Debian package chromium; scripts/setup.sh installs it)")
        return SKIP
    t0 = time.monotonic()
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    log = os.path.join(work, "walk.csv")
    subprocess.run([takens, "simulate", os.path.join(source, "data/samples/cmu_02_01_walk.bvh"),
                    "--sites", "M5", "--rate", "100", "--lowpass", "10", "-o", log],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=30)
    link = os.path.join(work, "hub")
    procs = []

    def start_fake(name):
        f = Proc([takens, "fake-device", "--protocol", "suit", "--loop", "--link", link, log],
                 subprocess.PIPE, os.path.join(work, name + ".err"))
        procs.append(f)
        line = f.p.stdout.readline().decode()
        if "\t" not in line:
            fail("fake-device printed %r: %s" % (line, f.text()))
        return f, line.strip().split("\t")[1]

    def start_anticipate(name, spec, port):
        a = Proc([takens, "anticipate", spec, "--serve", "127.0.0.1:%d" % port],
                 open(os.path.join(work, name + ".csv"), "w"), os.path.join(work, name + ".err"))
        procs.append(a)

        def url():
            for line in a.text().splitlines():
                if "live view at http://127.0.0.1:" in line:
                    return line.split("live view at ")[1].split()[0]
            if a.p.poll() is not None:
                fail("anticipate exited: " + a.text())
            return None
        return a, wait_for("the live view's address", url, 10)

    browser = None
    try:
        fake, spec = start_fake("fake1")
        ant, url = start_anticipate("anticipate1", spec, 0)
        port = int(url.rsplit(":", 1)[1].strip("/"))
        browser = Browser(exe, os.path.join(work, "profile"))
        browser.attach()
        browser.call("Page.enable")
        browser.call("Page.navigate", {"url": url})

        # Loads, receives events, draws.
        v = wait_for("50 forecasts drawn", lambda: (lambda v: v if v and v["forecasts"] >= 50
                                                     and v["drawn"] > 0 else None)(browser.view()), 20)
        print("page: %d events, %d forecasts, sites %s, drawn %d times" %
              (v["events"], v["forecasts"], ",".join(v["sites"]), v["drawn"]))
        if v["sites"] != ["RightHand", "LeftHand", "RightFoot", "LeftFoot", "Root"]:
            fail("sites " + str(v["sites"]))
        # Each site's score over the last seconds (the error at the horizon), beside holding's.
        v = wait_for("a recent score for every site",
                     lambda: (lambda v: v if all(v["recent"].get(s) for s in v["sites"])
                              else None)(browser.view()), 10)
        print("recent scores: " + ", ".join("%s %.3g vs hold %.3g" %
                                            (s, v["recent"][s]["model"], v["recent"][s]["hold"])
                                            for s in v["sites"]))
        rect = browser.eval("(() => { const r = document.getElementById('plot')"
                            ".getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })()")
        n = coloured_pixels(browser.screenshot(), rect)
        print("plot area %dx%d: %d coloured pixels" % (rect[2], rect[3], n))
        if n < 2000:
            fail("the plot area is (nearly) blank: %d coloured pixels" % n)

        # The anticipator stops: the page says so; started again on the same port: it reconnects.
        ant.stop()
        wait_for("the page to see the stream gone", lambda: browser.view()["open"] is False, 5)
        before = browser.view()["forecasts"]
        ant, _ = start_anticipate("anticipate2", spec, port)
        v = wait_for("the page to reconnect and draw 50 more forecasts",
                     lambda: (lambda v: v if v["reconnects"] >= 1 and v["open"] and
                              v["forecasts"] >= before + 50 else None)(browser.view()), 15)
        print("reconnected: %d reconnect(s), %d forecasts" % (v["reconnects"], v["forecasts"]))

        # A device that disconnects and comes back (the fake hub killed, restarted at its link).
        fake.stop(signal.SIGKILL)
        wait_for("the page to show the device disconnected",
                 lambda: any(not d["connected"] for d in browser.view()["devices"]), 5)
        print("page shows the device disconnected")
        time.sleep(0.5)
        fake, _ = start_fake("fake2")
        v = wait_for("the page to show the device back and 30 more forecasts",
                     lambda: (lambda v: v if all(d["connected"] for d in v["devices"]) and
                              v["awayBands"] and v["forecasts"] >= before + 30 + 50
                              else None)(browser.view()), 15)
        print("device back: %s" % v["devices"])
        # The outage restarted the window: a band labelled with its cause.
        v = wait_for("the restart shown with its cause",
                     lambda: (lambda v: v if v["restarts"] else None)(browser.view()), 10)
        print("restarts: " + "; ".join("%.2f s: %s" % (r["t0"], r["cause"])
                                       for r in v["restarts"]))
        time.sleep(1.0)  # a second of the stream after the outage, for the picture
        png = browser.screenshot()
        n = coloured_pixels(png, rect)
        if n < 2000:
            fail("the plot area is (nearly) blank after the restarts: %d coloured pixels" % n)
        if shot:
            with open(shot, "wb") as f:
                f.write(png)
            print("screenshot: " + shot)
    finally:
        if browser:
            browser.close()
        for p in reversed(procs):
            p.stop()
    print("PASS in %.1f s" % (time.monotonic() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
