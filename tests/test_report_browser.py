"""The HTML report in a real browser: headless Chromium driven over the DevTools protocol
(``--remote-debugging-pipe``: JSON messages, NUL-terminated, on file descriptors 3 (to the
browser) and 4 (from it); no extra packages). The test navigates to report.html, waits for the
load event, then asks the page for every <img> (complete and naturalWidth > 0, the movie GIF
included), checks that the page has laid out (headings, non-zero height, a screenshot), and that
no console message of level error, no JavaScript exception and no failed load was reported.

Skips with the install command where no Chromium exists (Debian: apt-get install chromium).
"""

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import sys
import time

import pytest

CONFIG = """\
[system]
n = 120
packing_fraction = 0.2
seed = 1
[model]
restitution = 0.9
[run]
collisions_per_particle = 20
[record]
thermo_every = 0.5
snapshot_every = 2
"""

CHROME_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
                "--remote-debugging-pipe"]


def _chromium():
    for name in ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def _edmd(*args, cwd):
    r = subprocess.run([sys.executable, "-m", "edmd.cli", *args], cwd=cwd, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return r


class CDP:
    """A minimal Chrome DevTools protocol client over --remote-debugging-pipe."""

    def __init__(self, exe, user_data_dir):
        to_r, self._w = os.pipe()      # we write, the browser reads fd 3
        self._r, from_w = os.pipe()    # the browser writes fd 4, we read

        def child():
            # move both ends above 9 first, so that dup2 onto 3 and 4 cannot clobber either
            a = fcntl.fcntl(to_r, fcntl.F_DUPFD, 10)
            b = fcntl.fcntl(from_w, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)  # dup2 makes 3 and 4 inheritable: they survive exec
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [exe, *CHROME_FLAGS, f"--user-data-dir={user_data_dir}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            preexec_fn=child, close_fds=False)
        os.close(to_r)
        os.close(from_w)
        self._buf = b""
        self._id = 0
        self.events = []

    def _read_message(self, deadline):
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from the browser")
            rd, _, _ = select.select([self._r], [], [], left)
            if rd:
                chunk = os.read(self._r, 1 << 20)
                if not chunk:
                    raise EOFError("the browser closed the pipe")
                self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def send(self, method, params=None, session=None, timeout=30.0):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self._id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def wait_event(self, method, timeout=30.0):
        for m in self.events:
            if m.get("method") == method:
                return m
        deadline = time.monotonic() + timeout
        while True:
            m = self._read_message(deadline)
            self.events.append(m)
            if m.get("method") == method:
                return m

    def close(self):
        try:
            self.send("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._r, self._w):
            try:
                os.close(fd)
            except OSError:
                pass


_PROBE = """JSON.stringify({
  title: document.title,
  h1: document.querySelectorAll('h1').length,
  h2: Array.from(document.querySelectorAll('h2')).map(h => h.textContent),
  height: document.body.scrollHeight,
  imgs: Array.from(document.images).map(i => ({alt: i.alt, complete: i.complete,
                                             w: i.naturalWidth, h: i.naturalHeight,
                                             movie: i.classList.contains('movie')})),
  scripts: document.scripts.length
})"""


def test_report_renders_in_chromium(tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("no chromium: apt-get install chromium")
    (tmp_path / "run.toml").write_text(CONFIG)
    _edmd("run", "run.toml", "--out", "r", "-q", cwd=tmp_path)
    _edmd("report", "r", "-q", cwd=tmp_path)
    report = tmp_path / "r" / "report.html"
    assert report.exists()

    cdp = CDP(exe, str(tmp_path / "chrome-profile"))
    try:
        target = cdp.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        sess = cdp.send("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"]
        for dom in ("Page", "Runtime", "Log", "Network"):
            cdp.send(f"{dom}.enable", session=sess)
        cdp.events.clear()
        cdp.send("Page.navigate", {"url": report.as_uri()}, session=sess)
        cdp.wait_event("Page.loadEventFired", timeout=60)
        probe = cdp.send("Runtime.evaluate", {"expression": _PROBE, "returnByValue": True,
                                              "awaitPromise": False}, session=sess)
        page = json.loads(probe["result"]["value"])
        shot = cdp.send("Page.captureScreenshot", {"format": "png"}, session=sess)
        png = base64.b64decode(shot["data"])
        events = list(cdp.events)
    finally:
        cdp.close()

    assert page["title"].startswith("edmd run")
    assert page["h1"] == 1 and page["height"] > 500
    assert {"Configuration", "Thermo log", "Movie"} <= set(page["h2"])
    assert page["scripts"] == 0
    assert len(page["imgs"]) >= 4
    bad = [i for i in page["imgs"] if not (i["complete"] and i["w"] > 0 and i["h"] > 0)]
    assert not bad, f"images that did not load: {bad}"
    assert any(i["movie"] for i in page["imgs"]), "the movie GIF is not in the page"
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    errors = []
    for e in events:
        m, p = e.get("method"), e.get("params", {})
        if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            errors.append(p)
        elif m == "Runtime.exceptionThrown":
            errors.append(p)
        elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            errors.append(p["entry"])
        elif m == "Network.loadingFailed":
            errors.append(p)
    assert not errors, f"console errors: {errors}"
