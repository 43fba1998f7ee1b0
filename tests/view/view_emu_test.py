#!/usr/bin/env python3
"""`ground emu --pty --view 0`: the emulator's live view, against the real binaries. A
`ground tx --port PTY` run goes through the emulator's pty; a WebSocket client (wsclient.py) on
the emulator's view checks:
  - a full first update, mode "emu", phase "waiting for bytes" before tx opens the pty;
  - once tx runs: phase "serving", the robot running, points arriving with the
    reference at each telemetry, the reference as streamed (growing), the link figures
    (buffer capacity from HELLO_ACK, a round trip);
  - after tx ends and the emulator is stopped (SIGINT), exit 0.
Usage: view_emu_test.py --ground PATH
"""

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from view_http_test import Ground, check, outcome  # noqa: E402
from wsclient import WebSocket, wait_for  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ground", required=True)
    a = ap.parse_args()
    emu = Ground([a.ground, "emu", "--pty", "--view", "0"])
    tx = None
    try:
        tx = run(a, emu)
    finally:
        for p in (tx, emu.p):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    return outcome(emu, "ground emu")


def run(a, emu):
    m = emu.url()
    if not check(m is not None, "ground emu says the view's URL"):
        return None
    pty = wait_for(lambda: emu.out[0].strip() if emu.out else None, 5)
    check(pty and pty.startswith("/dev/"), f"ground emu says its pty ({pty})")
    port, token = int(m.group(2)), m.group(3)
    ws = WebSocket("127.0.0.1", port, "/ws?token=" + token, origin=f"http://127.0.0.1:{port}")
    first = json.loads(ws.recv(timeout=5))
    check(first["full"] and first["info"]["mode"] == "emu", "a full first update, mode emu")
    last = first
    try:
        while last.get("phase") != "waiting for bytes":
            last = json.loads(ws.recv(timeout=2))
    except socket.timeout:
        pass
    check(last.get("phase") == "waiting for bytes",
          f"phase 'waiting for bytes' before tx (the pty is served from the start; {last.get('phase')})")

    tx = subprocess.Popen([a.ground, "tx", "--traj", "line", "--port", pty, "--no-log", "-q"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    points, refs, running, link = 0, [], False, {}
    end = time.monotonic() + 20
    while time.monotonic() < end and tx.poll() is None:
        try:
            msg = ws.recv(timeout=1)
        except socket.timeout:
            continue
        u = json.loads(msg)
        points += sum(1 for p in u["points"] if p[3] is not None)
        if "reference" in u:
            refs.append(len(u["reference"]))
        if u.get("now") and u["now"]["state"] == "running" and u["phase"] == "serving":
            running = True
        link = u.get("link") or link
    rc = tx.wait(30)
    check(rc == 0, f"ground tx through the emulator's pty completes (exit {rc}: {tx.stderr.read()})")
    check(running, "the view shows the client served and the robot running")
    check(points > 50, f"points with their reference arrive ({points})")
    check(len(refs) >= 2 and refs[-1] > refs[0], f"the reference grows as it is streamed ({refs[:3]}..{refs[-1:]})")
    check(link.get("buffer_capacity", 0) > 0 and link.get("rtt_ms") is not None,
          f"the link figures (buffer of {link.get('buffer_capacity')}, rtt {link.get('rtt_ms')} ms)")
    emu.p.send_signal(signal.SIGINT)
    rc = emu.wait(10)
    check(rc == 0, f"Ctrl-C ends ground emu --view, exit 0 (got {rc})")
    return tx


if __name__ == "__main__":
    sys.exit(main())
