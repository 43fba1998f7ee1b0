#!/usr/bin/env python3
"""The live view over HTTP and WebSocket, against the real `ground` binary in another process:
`ground tx --traj circle --emulate --view 0 --log run.glog` (an emulated real-time run).

Checks, in order (each failure names what it got):
  - the URL is said on stderr: http://127.0.0.1:PORT/?token=<32 hex digits>; the port listens
    on 127.0.0.1 only;
  - GET / without the token, with a wrong one, with a foreign Host, and /ws with a foreign
    Origin: 403; GET with the token: 200, text/html, the page (its canvas, no http(s) URL to
    fetch from anywhere); an unknown path with the token: 404;
  - a WebSocket with the token: a full first update, then updates at most 25 a second (over
    3 s: count / time <= 26 Hz and no 10 consecutive gaps under 300 ms), the path growing and
    the run time advancing; a second client that never reads (a stalled browser) does not slow the
    first one (no gap over 250 ms between its updates);
  - a command without the token and one with a bad token do nothing; STOP with the token: the
    run ends as a Ctrl-C does, exit 130, the last update says so, and `ground replay --json`
    reads the log as complete (its summary NOTE, outcome interrupted).
Usage: view_http_test.py --ground PATH
"""

import argparse
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from wsclient import HandshakeError, WebSocket, http_get, wait_for  # noqa: E402

URL_RE = re.compile(r"live view: (http://127\.0\.0\.1:(\d+)/\?token=([0-9a-f]{32}))")

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)
    return cond


def outcome(proc, who="ground"):
    """The script's exit code from the checks: 1 (with the process's stderr) when any failed."""
    if failures:
        print(f"{len(failures)} check(s) failed", flush=True)
        print(f"{who}'s stderr:\n" + "".join(proc.err), flush=True)
        return 1
    print("all checks passed", flush=True)
    return 0


class Ground:
    """`ground` in another process, its stderr collected by a thread."""

    def __init__(self, args):
        self.p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.err = []
        self.out = []
        threading.Thread(target=self._pump, args=(self.p.stderr, self.err), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.p.stdout, self.out), daemon=True).start()

    @staticmethod
    def _pump(stream, into):
        for line in stream:
            into.append(line)

    def url(self, timeout=15):
        def find():
            for line in self.err:
                m = URL_RE.search(line)
                if m:
                    return m
            return None
        return wait_for(find, timeout)

    def wait(self, timeout):
        try:
            return self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait()
            return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ground", required=True)
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="ground-view-")
    log = os.path.join(work, "run.glog")
    # -q: the URL is what --view was asked for, so it is said even when information is not.
    g = Ground([a.ground, "tx", "-q", "--traj", "circle", "--emulate", "--view", "0", "--log", log])
    try:
        run(a, g, log)
    finally:
        if g.p.poll() is None:
            g.p.kill()
            g.p.wait()
    return outcome(g)


def run(a, g, log):
    m = g.url()
    if not check(m is not None, "the URL is said on stderr, under -q too"):
        return
    check(all(URL_RE.search(l) or "warning:" in l for l in g.err),
          "under -q nothing else but warnings on stderr")
    url, port, token = m.group(1), int(m.group(2)), m.group(3)
    print(f"     {url}")

    # Listening on 127.0.0.1 only: another address of the machine is refused.
    other = None
    try:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.connect(("192.0.2.1", 9))  # no packet is sent: picks the outward address
        other = s.getsockname()[0]
        s.close()
    except OSError:
        pass
    if other and not other.startswith("127."):
        try:
            socket.create_connection((other, port), timeout=1).close()
            check(False, f"not served on {other}:{port}")
        except OSError:
            check(True, f"not served on {other}:{port} (connection refused)")

    host = "127.0.0.1"
    st, _, body = http_get(host, port, "/")
    check(st == 403, f"GET / without the token: 403 (got {st})")
    st, _, _ = http_get(host, port, "/?token=" + "0" * 32)
    check(st == 403, f"GET / with a wrong token: 403 (got {st})")
    st, _, _ = http_get(host, port, "/?token=" + token, {"Host": f"evil.example:{port}"})
    check(st == 403, f"GET / with the token and a foreign Host: 403 (got {st})")
    st, _, _ = http_get(host, port, "/nothing?token=" + token)
    check(st == 404, f"GET /nothing with the token: 404 (got {st})")
    st, hdrs, body = http_get(host, port, "/?token=" + token)
    page = body.decode("utf-8", "replace")
    check(st == 200, f"GET / with the token: 200 (got {st})")
    check(hdrs.get("content-type", "").startswith("text/html"), "the page is text/html")
    check("<canvas" in page and "groundView" in page, "the page has its canvases and script")
    check(re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", page) is None,
          "the page fetches nothing from outside (no http(s) src/href)")
    check("default-src 'none'" in hdrs.get("content-security-policy", ""),
          "the page is served with a CSP that forbids fetching elsewhere")
    for origin in ("http://evil.example", f"http://127.0.0.1:{port + 1}"):
        try:
            WebSocket(host, port, "/ws?token=" + token, origin=origin).close()
            check(False, f"WebSocket with Origin {origin}: refused")
        except HandshakeError as e:
            check(e.status == 403, f"WebSocket with Origin {origin}: 403 (got {e.status})")
    try:
        WebSocket(host, port, "/ws", origin=f"http://127.0.0.1:{port}").close()
        check(False, "WebSocket without the token: refused")
    except HandshakeError as e:
        check(e.status == 403, f"WebSocket without the token: 403 (got {e.status})")

    ws = WebSocket(host, port, "/ws?token=" + token, origin=f"http://127.0.0.1:{port}")
    first = json.loads(ws.recv(timeout=5))
    check(first.get("type") == "update" and first.get("full") is True, "the first update is full")
    check(first.get("info", {}).get("mode") == "tx", "info.mode is tx")
    events = list(first.get("events", []))
    # Wait until the robot runs, then measure the update rate over 3 s.
    def running():
        msg = ws.recv(timeout=5)
        if not msg:
            return False
        events.extend(json.loads(msg).get("events", []))
        return json.loads(msg).get("phase") == "running"
    check(wait_for(running, 15, step=0), "the phase becomes running")

    # A stalled browser: connected, never reading, a tiny receive buffer.
    stalled = WebSocket(host, port, "/ws?token=" + token, origin=f"http://127.0.0.1:{port}",
                        rcvbuf=2048)
    times, points, run_t, size = [], 0, [], 0
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        msg = ws.recv(timeout=2)
        if msg is None:
            break
        times.append(time.monotonic())
        size += len(msg)
        u = json.loads(msg)
        events.extend(u.get("events", []))
        points += len(u["points"])
        if u.get("now"):
            run_t.append(u["now"]["t"])
    span = times[-1] - times[0] if len(times) > 1 else 0
    rate = (len(times) - 1) / span if span > 0 else 0
    gaps = [b - a for a, b in zip(times, times[1:])]
    print(f"     {len(times)} updates in {span:.2f} s = {rate:.1f} Hz, {points} points, "
          f"min gap {min(gaps) * 1e3:.1f} ms, max gap {max(gaps) * 1e3:.1f} ms, "
          f"{size / max(1, len(times)):.0f} B an update")
    check(10 <= rate <= 26, f"updates at ~25 Hz and never more than 26 Hz (got {rate:.1f} Hz)")
    # The server sends at most every 40 ms; the client sees arrival times, and one update held
    # up by the scheduler (an ASan build, two suites' worth of load) arrives closer to the next:
    # a single gap measures that jitter, not the pacing (28.7 ms seen under ASan). Ten
    # consecutive gaps span 400 ms less two delays: no burst faster than 33 Hz.
    spans = [sum(gaps[i:i + 10]) for i in range(len(gaps) - 9)]
    check(bool(spans) and min(spans) >= 0.300,
          f"no 10 consecutive updates faster than 33 Hz (shortest span of 10 gaps "
          f"{min(spans) * 1e3 if spans else 0:.1f} ms >= 300 ms)")
    check(max(gaps) <= 0.25, f"no gap over 250 ms with a stalled client beside "
                             f"(max {max(gaps) * 1e3:.1f} ms)")
    check(points >= 100, f"the path grows: {points} points in 3 s (50 Hz telemetry, 20 ms kept)")
    check(len(run_t) > 10 and run_t[-1] > run_t[0] + 2.5,
          f"the run time advances ({run_t[0] if run_t else '-'} -> {run_t[-1] if run_t else '-'})")
    started = [e for e in events if "started" in e["text"]]
    check(len(started) == 1 and started[0]["text"].startswith("robot event: started"),
          f"the robot's EVENT started is listed once, as the session's note ({started})")
    check(not any(e["kind"] == "robot_event" for e in events),
          "no robot EVENT listed twice (the analyzer's entry beside the session's note)")
    check(wait_for(lambda: any("was not taken for" in l for l in g.err), 10),
          "the stalled client is disconnected (warning: a viewer's update was not taken for "
          "... ms: disconnected)")
    stalled.sock.close()

    # Commands without the token, with a bad one: nothing happens.
    ws.send_text(json.dumps({"cmd": "stop"}))
    ws.send_text(json.dumps({"cmd": "stop", "token": "0" * 32}))
    time.sleep(0.5)
    check(g.p.poll() is None, "STOP without the right token does nothing (still running)")
    check(wait_for(lambda: any("command refused: bad token" in l for l in g.err), 2),
          "the refused commands are said (warning: command refused: bad token)")

    ws.send_text(json.dumps({"cmd": "stop", "token": token}))
    last = None
    while True:
        try:
            msg = ws.recv(timeout=10)
        except (OSError, ConnectionError):
            break
        if msg is None:
            break
        last = json.loads(msg)
    rc = g.wait(20)
    check(rc == 130, f"STOP: ground tx exits 130 as after Ctrl-C (got {rc})")
    check(last is not None and last.get("outcome") and last["outcome"]["exit_code"] == 130,
          f"the last update gives the outcome, exit 130 ({last and last.get('outcome')})")
    check(any("STOP" in l or "stop" in l for l in g.err), "the stop is said on stderr")
    rep = subprocess.run([a.ground, "replay", log, "--json"], capture_output=True, text=True)
    check(rep.returncode == 0, f"ground replay reads the log (exit {rep.returncode}: {rep.stderr})")
    if rep.returncode == 0:
        j = json.loads(rep.stdout)
        integ = j.get("integrity", {})
        check(j.get("outcome") == "interrupted",
              f"the log's summary NOTE records the run as interrupted (got {j.get('outcome')})")
        check((j.get("recorded") or {}).get("exit_code") == 130, "... with exit code 130")
        check(integ.get("torn_tail") is False and integ.get("corrupt_records") == 0,
              f"the log is closed and whole (torn_tail {integ.get('torn_tail')}, "
              f"corrupt {integ.get('corrupt_records')})")
        check(j.get("matches_recorded") is True, "replay's summary matches the recorded one")

if __name__ == "__main__":
    sys.exit(main())
