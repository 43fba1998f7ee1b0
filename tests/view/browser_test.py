#!/usr/bin/env python3
"""The live view in a real browser: headless Chromium (Debian's `chromium`), driven over its
DevTools protocol with the standard library only (wsclient.py), opens the page of an emulated
real-time run (`ground tx --traj circle --emulate --view 0 --log run.glog`) and checks:
  - the page connects and shows the run: the drawn path (robot-blue pixels on the path canvas)
    and the numbers (run time, tracking error, link) change over 2 s, updates keep coming;
  - the page asks nothing of any other address (every request the browser makes is to the
    view's own 127.0.0.1:PORT, or a data: URL);
  - a screenshot (PNG) is saved (--screenshot, in the build dir);
  - a mouse click on STOP (Input.dispatchMouseEvent at the button) stops the run as Ctrl-C:
    `ground tx` exits 130, the page shows the outcome, and `ground replay --json` reads the
    log as closed and whole, with the interrupted outcome recorded.
Exit 77 (ctest: skipped) only when no chromium is installed; scripts/setup installs it.
Usage: browser_test.py --ground PATH --screenshot OUT.png
"""

import argparse
import base64
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from view_http_test import Ground, check, outcome  # noqa: E402
from wsclient import WebSocket, http_get, wait_for  # noqa: E402


class DevTools:
    """One page target of Chromium over the DevTools protocol."""

    def __init__(self, port, ws_path):
        self.ws = WebSocket("127.0.0.1", port, ws_path, timeout=30)
        self.next_id = 0
        self.events = []

    def call(self, method, **params):
        self.next_id += 1
        my = self.next_id
        self.ws.send_text(json.dumps({"id": my, "method": method, "params": params}))
        while True:
            msg = self.ws.recv(timeout=30)
            if msg is None:
                raise ConnectionError("DevTools closed")
            m = json.loads(msg)
            if m.get("id") == my:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def js(self, expression):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                      awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"page script failed: {r['exceptionDetails']}")
        return r["result"].get("value")


STATE_JS = """JSON.stringify({
  updates: groundView.updates, points: groundView.points.length, phase: groundView.phase,
  connected: groundView.connected, closed: groundView.closed, drawn: groundView.drawn,
  outcome: groundView.outcome,
  t: document.getElementById('n-t').textContent, err: document.getElementById('n-err').textContent,
  v: document.getElementById('n-v').textContent, rtt: document.getElementById('l-rtt').textContent,
  buf: document.getElementById('l-buf').textContent,
  banner: getComputedStyle(document.getElementById('banner')).display})"""

# Pixels of the path canvas in the robot's colour (#1f6feb) and in any colour.
PIXELS_JS = """(() => { const c = document.getElementById('path');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let blue = 0, any = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i + 3] > 0) any++;
    if (d[i + 3] > 128 && d[i] < 90 && d[i + 1] > 80 && d[i + 1] < 150 && d[i + 2] > 200) blue++;
  }
  return JSON.stringify({blue, any}); })()"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ground", required=True)
    ap.add_argument("--screenshot", required=True)
    a = ap.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        print("SKIP: chromium is not installed (scripts/setup installs Debian's chromium)")
        return 77

    work = tempfile.mkdtemp(prefix="ground-browser-")
    log = os.path.join(work, "run.glog")
    g = Ground([a.ground, "tx", "--traj", "circle", "--emulate", "--view", "0", "--log", log])
    profile = os.path.join(work, "profile")
    browser = subprocess.Popen(
        [chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         "--no-first-run", "--no-default-browser-check", "--disable-extensions",
         "--disable-background-networking", "--disable-component-update",
         "--remote-debugging-port=0", f"--user-data-dir={profile}", "--window-size=1400,1320",
         "--hide-scrollbars", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        run(a, g, log, profile)
    finally:
        if g.p.poll() is None:
            g.p.kill()
            g.p.wait()
        try:
            os.killpg(browser.pid, signal.SIGTERM)
            browser.wait(timeout=10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(browser.pid, signal.SIGKILL)
        shutil.rmtree(work, ignore_errors=True)
    return outcome(g)


def run(a, g, log, profile):
    m = g.url()
    if not check(m is not None, "ground says the view's URL"):
        return
    url, port = m.group(1), int(m.group(2))
    active = os.path.join(profile, "DevToolsActivePort")
    if not check(wait_for(lambda: os.path.exists(active) and open(active).read().count("\n") >= 1,
                          30), "chromium is up (DevToolsActivePort)"):
        return
    dport = int(open(active).read().split("\n")[0])
    _, _, body = http_get("127.0.0.1", dport, "/json/list")
    pages = [t for t in json.loads(body) if t.get("type") == "page"]
    if not check(bool(pages), "chromium has a page target"):
        return
    ws_path = pages[0]["webSocketDebuggerUrl"].split(f":{dport}", 1)[1]
    dt = DevTools(dport, ws_path)
    dt.call("Network.enable")
    dt.call("Page.enable")
    dt.call("Emulation.setDeviceMetricsOverride", width=1400, height=1320, deviceScaleFactor=1,
            mobile=False)
    dt.call("Page.navigate", url=url)

    def state():
        try:
            return json.loads(dt.js(STATE_JS))
        except RuntimeError:
            return None  # the page's script is not there yet

    s0 = wait_for(lambda: (lambda s: s if s and s["connected"] and s["phase"] == "running"
                           and s["points"] > 20 else None)(state()), 20, step=0.2)
    if not check(s0 is not None, f"the page connects and shows the run running ({state()})"):
        return
    time.sleep(2.0)
    s1 = state()
    print(f"     before: {s0}\n     after 2 s: {s1}")
    check(s1["updates"] >= s0["updates"] + 30,
          f"updates keep coming: {s1['updates'] - s0['updates']} in 2 s (~25 a second)")
    check(s1["updates"] - s0["updates"] <= 2.2 * 26, "... and no more than 25 a second")
    check(s1["points"] > s0["points"] + 50, f"the path grows: {s0['points']} -> {s1['points']} points")
    check(s1["drawn"] > s0["drawn"], f"the canvases are redrawn ({s0['drawn']} -> {s1['drawn']})")
    check(s1["t"] != s0["t"] and s1["t"].endswith(" s"), f"the run time changes: {s0['t']} -> {s1['t']}")
    check(s1["err"].endswith(" mm"), f"the tracking error is shown: {s1['err']}")
    check((s1["err"], s1["v"]) != (s0["err"], s0["v"]),
          f"the error and speeds shown change: {s0['err']}, {s0['v']} -> {s1['err']}, {s1['v']}")
    check(s1["v"] != "-" and s1["buf"] != "-", f"speeds and the link are shown ({s1['v']}, buffer {s1['buf']})")
    px = json.loads(dt.js(PIXELS_JS))
    check(px["blue"] > 100, f"the robot's path is drawn: {px['blue']} robot-blue pixels "
                            f"({px['any']} drawn) on the path canvas")

    shot = dt.call("Page.captureScreenshot", format="png")
    png = base64.b64decode(shot["data"])
    os.makedirs(os.path.dirname(os.path.abspath(a.screenshot)), exist_ok=True)
    with open(a.screenshot, "wb") as f:
        f.write(png)
    check(png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000,
          f"screenshot saved: {a.screenshot} ({len(png)} bytes)")

    # Every request the page made: its own origin (page, WebSocket) or data: only.
    mine = (f"http://127.0.0.1:{port}/", f"ws://127.0.0.1:{port}/", "data:")
    asked = [e["params"]["request"]["url"] for e in dt.events
             if e.get("method") == "Network.requestWillBeSent"]
    asked += [e["params"]["url"] for e in dt.events if e.get("method") == "Network.webSocketCreated"]
    foreign = [u for u in asked if not u.startswith(mine)]
    check(asked and not foreign, f"the page fetched nothing from elsewhere ({len(asked)} requests, "
                                 f"foreign: {foreign})")

    # Click STOP with the mouse, where the button is.
    r = json.loads(dt.js("JSON.stringify(document.getElementById('stop').getBoundingClientRect())"))
    x, y = r["x"] + r["width"] / 2, r["y"] + r["height"] / 2
    for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
        dt.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
    rc = g.wait(20)
    check(rc == 130, f"STOP clicked: ground tx exits 130, as after Ctrl-C (got {rc})")
    s2 = wait_for(lambda: (lambda s: s if s and s["closed"] else None)(state()), 5)
    check(s2 is not None and s2["outcome"] and s2["outcome"]["exit_code"] == 130,
          f"the page shows the outcome, exit 130 ({s2 and s2['outcome']})")
    check(s2 is not None and s2["banner"] != "none", "the page says the run has ended")
    dt.call("Page.captureScreenshot", format="png")  # the page is still alive after the close
    rep = subprocess.run([a.ground, "replay", log, "--json"], capture_output=True, text=True)
    check(rep.returncode == 0, f"ground replay reads the log (exit {rep.returncode}: {rep.stderr})")
    if rep.returncode == 0:
        j = json.loads(rep.stdout)
        integ = j.get("integrity", {})
        check(j.get("outcome") == "interrupted", f"the log records the stop (outcome {j.get('outcome')})")
        check(integ.get("torn_tail") is False and integ.get("corrupt_records") == 0,
              "the log is closed and whole")
    dt.ws.close()


if __name__ == "__main__":
    sys.exit(main())
