#!/usr/bin/env python3
"""`ground replay LOG --view 0`: the log played into the live view, against the real binary.
A run is recorded first (`ground tx --emulate`, virtual time: fast), then replayed; a WebSocket
client (wsclient.py) checks play, pause, scrub (seek) and speed:
  - the first update is full, mode "replay", the reference drawn, playing from t = 0 at 1x;
  - over 1 s of playing the play position advances about 1 s and points arrive;
  - pause: the position stays; seek to 2 s: a full update (the page starts over) whose points
    all lie at or before 2 s; speed 8 and play: the position runs ~8x the wall clock;
  - a speed outside [0.25, 8] is refused (said on stderr) and changes nothing;
  - the player stops at the end of the log ("end"); SIGINT ends `ground replay`, exit 0.
Usage: view_replay_test.py --ground PATH
"""

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from view_http_test import Ground, check, outcome  # noqa: E402
from wsclient import WebSocket, wait_for  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ground", required=True)
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="ground-view-replay-")
    log = os.path.join(work, "run.glog")
    r = subprocess.run([a.ground, "tx", "--traj", "circle", "--emulate", "--seed", "3", "--log", log,
                        "-q"], capture_output=True, text=True)
    if not check(r.returncode == 0, f"a run is recorded (exit {r.returncode}: {r.stderr})"):
        return 1
    g = Ground([a.ground, "replay", log, "--view", "0"])
    try:
        run(a, g, log)
    finally:
        if g.p.poll() is None:
            g.p.kill()
            g.p.wait()
    return outcome(g)


class Client:
    def __init__(self, port, token):
        self.token = token
        self.ws = WebSocket("127.0.0.1", port, "/ws?token=" + token,
                            origin=f"http://127.0.0.1:{port}")
        self.last = None

    def next(self, timeout=5):
        """The next update, or None when none came within `timeout` (a paused player sends
        nothing); `last` keeps the last one received."""
        try:
            msg = self.ws.recv(timeout=timeout)
        except socket.timeout:
            return None
        if msg is None:
            raise ConnectionError("the view closed")
        self.last = json.loads(msg)
        return self.last

    def drain(self, seconds):
        """The updates that come within `seconds`."""
        out, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            u = self.next(timeout=max(0.01, end - time.monotonic()))
            if u is not None:
                out.append(u)
        return out

    def send(self, cmd, **kw):
        self.ws.send_text(json.dumps(dict(cmd=cmd, token=self.token, **kw)))


def run(a, g, log):
    m = g.url()
    if not check(m is not None, "the URL is said on stderr"):
        return
    port, token = int(m.group(2)), m.group(3)
    c = Client(port, token)
    first = c.next()
    check(first["full"] and first["info"]["mode"] == "replay", "a full first update, mode replay")
    check(len(first.get("reference", [])) > 100, f"the recorded reference ({len(first.get('reference', []))} points)")
    pb = first["playback"]
    check(pb["playing"] and pb["speed"] == 1 and pb["t"] < 0.5 and pb["duration"] > 10,
          f"playing from the start at 1x ({pb})")
    duration = pb["duration"]

    ups = c.drain(1.0)
    t0, t1 = ups[0]["playback"]["t"], ups[-1]["playback"]["t"]
    pts = sum(len(u["points"]) for u in ups)
    check(0.6 <= t1 - t0 <= 1.4, f"1 s of wall time plays ~1 s of the run ({t0} -> {t1})")
    check(pts > 10, f"points arrive while playing ({pts})")

    c.send("pause")
    wait_for(lambda: c.next() and not c.last["playback"]["playing"], 3, step=0)
    tp = c.last["playback"]["t"]
    time.sleep(0.5)
    c.drain(0.3)
    check(c.last["playback"]["t"] == tp, f"paused: the position stays at {tp}")

    c.send("seek", t=2.0)
    u = wait_for(lambda: (lambda x: x if x and x["full"] else None)(c.next()), 3, step=0)
    check(u is not None, "seek: a full update (the page starts over)")
    if u:
        check(u["playback"]["t"] == 2.0, f"... at t = 2 ({u['playback']['t']})")
        check(u["points"] and max(p[0] for p in u["points"]) <= 2.0 + 1e-6,
              f"... with the points up to 2 s only (last {u['points'][-1][0] if u['points'] else '-'})")
        check(not u["playback"]["playing"], "... still paused")

    c.send("speed", x=16)
    check(wait_for(lambda: any("speed needs" in l for l in g.err), 3),
          "speed 16 is refused: warning 'command refused: speed needs \"x\" in [0.25, 8]'")
    c.send("speed", x=8)
    c.send("play")
    wait_for(lambda: c.next() and c.last["playback"]["playing"] and c.last["playback"]["speed"] == 8,
             3, step=0)
    ta = c.last["playback"]["t"]
    w0 = time.monotonic()
    c.drain(0.5)
    tb = c.last["playback"]["t"]
    rate = (tb - ta) / (time.monotonic() - w0)
    check(5.5 <= rate <= 9, f"at 8x the position runs ~8 s a second ({rate:.1f})")

    end = wait_for(lambda: c.next() and c.last["phase"] == "end", duration / 8 + 5, step=0)
    check(end, f"the player stops at the end of the log ({c.last and c.last['playback']})")
    if end:
        check(abs(c.last["playback"]["t"] - duration) < 1e-6, "... at its duration")
        check(c.last["outcome"] and c.last["outcome"]["outcome"] == "completed",
              f"... and shows the recorded outcome ({c.last['outcome']})")

    g.p.send_signal(signal.SIGINT)
    rc = g.wait(10)
    check(rc == 0, f"Ctrl-C ends ground replay --view, exit 0 (got {rc})")


if __name__ == "__main__":
    sys.exit(main())
