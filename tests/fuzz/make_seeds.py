#!/usr/bin/env python3
"""Writes the seed corpora of fuzz_runlog and fuzz_session (tests/fuzz/corpus/<target>/) from
real runs of the `ground` binary through its emulator, so the fuzzers start from inputs that
reach every phase of a run instead of finding the COBS framing and the CRCs from scratch.

    tests/fuzz/make_seeds.py build/ground tests/fuzz/corpus

fuzz_runlog's input is a mode byte and then (see fuzz_runlog.cpp): mode 0, a log file as it
is (whole runs, a torn tail, a cut header); mode 1 (3: version-1 framing), a description the
target writes with valid CRCs: the header JSON up to a 0x00, then records
[kind:u8][t_delta in 997 us:u8][len:u8][payload]. fuzz_session's input is a sequence of
steps (see fuzz_session.cpp): [0][n][n robot bytes] or [2][k] (k * 7 ms pass, timers run);
the seeds replay the robot bytes of a run whose session is configured as fuzz_session's
(line of 0.3 m, kanayama_pi, session id 1) at the times they came, quantised to 7 ms.
"""
import json
import os
import struct
import subprocess
import sys
import tempfile

MAGIC = b"GLOG\r\n\x1a\n"


def cobs_decode(block):
    out = bytearray()
    i = 0
    while i < len(block):
        code = block[i]
        if code == 0 or i + code > len(block):
            raise ValueError("bad COBS group")
        out += block[i + 1:i + code]
        i += code
        if code < 255 and i < len(block):
            out.append(0)
    return bytes(out)


def read_log(path):
    data = open(path, "rb").read()
    if data[:8] != MAGIC or struct.unpack_from("<H", data, 8)[0] != 2:
        raise SystemExit(f"{path}: not a version-2 ground run log")
    json_len = struct.unpack_from("<I", data, 12)[0]
    header = json.loads(data[16:16 + json_len])
    pos = 16 + json_len + 4
    records = []
    while pos < len(data):
        end = data.index(b"\x00", pos)
        rec = cobs_decode(data[pos:end])
        kind, n, t_us = struct.unpack_from("<BHQ", rec, 0)
        records.append((kind, t_us, rec[11:11 + n]))
        pos = end + 1
    return data, header, records


def run_ground(ground, workdir, name, *args):
    log = os.path.join(workdir, name + ".glog")
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    config = os.path.join(root, "config")
    subprocess.run([ground, "tx", "--emulate", "--robot", os.path.join(config, "robot.json"),
                    "--gains", os.path.join(config, "gains.json"), "--log", log, "-q", *args],
                   check=True,
                   stdout=subprocess.DEVNULL, cwd=root,
                   env=dict(os.environ, SOURCE_DATE_EPOCH="1800000000"))
    return log


def session_steps(records, limit=None):
    """The RX bytes of a run as fuzz_session steps, at their times quantised to 7 ms."""
    out = bytearray()
    t0 = None
    now = 0
    for kind, t_us, payload in records:
        if kind != 2:
            continue
        if t0 is None:
            t0 = t_us
        wait = (t_us - t0 - now) // 7000
        while wait > 0:
            k = min(wait, 255)
            out += bytes([2, k])
            now += k * 7000
            wait -= k
        for i in range(0, len(payload), 255):
            chunk = payload[i:i + 255]
            out += bytes([0, len(chunk)]) + chunk
        if limit and len(out) >= limit:
            break
    out += bytes([2, 255])
    return bytes(out)


def rx_frames(records):
    """The robot's frames of a run: (t_us, type, seq, payload), from its RX records."""
    frames = []
    pending = b""
    for kind, t_us, payload in records:
        if kind != 2:
            continue
        pending += payload
        while b"\x00" in pending:
            block, pending = pending.split(b"\x00", 1)
            try:
                body = cobs_decode(block)
            except ValueError:
                continue
            if len(body) >= 6:
                seq = struct.unpack_from("<H", body, 2)[0]
                frames.append((t_us, body[1], seq, body[4:-2]))
    return frames


def compact_session_steps(records, telemetry_every_us=300_000):
    """A short fuzz_session input that still goes through every phase of the run: the robot's
    frames as valid-frame steps ([1][len][type][seq:u16][payload], so no COBS, no CRC), every
    frame but TELEMETRY kept (ACK and NACK as op 5 steps), TELEMETRY only when its state or flags change or at most every
    `telemetry_every_us` (the link stays alive: its timeout is 1 s), at their times quantised
    to 7 ms: ~1.5 KB instead of ~20 KB (scripts/fuzz runs this target with -max_len)."""
    out = bytearray()
    t0 = None
    now = 0
    last_kept = None
    last_state = None
    for t_us, mtype, seq, payload in rx_frames(records):
        if mtype == 0x40 and len(payload) >= 58:
            state = payload[55:58]
            if state == last_state and last_kept is not None and \
                    t_us - last_kept < telemetry_every_us:
                continue
            last_state, last_kept = state, t_us
        if t0 is None:
            t0 = t_us
        wait = (t_us - t0 - now) // 7000
        while wait > 0:
            k = min(wait, 255)
            out += bytes([2, k])
            now += k * 7000
            wait -= k
        # ACK / NACK as op 5: fuzz_session points them at the frame the session sent.
        op = 5 if mtype in (0x03, 0x04) else 1
        out += bytes([op, len(payload), mtype, seq & 0xFF, seq >> 8]) + payload
    out += bytes([2, 255])
    return bytes(out)


def small_header(header):
    """The run's header without its large parts (what the analyzer reads is kept: session,
    gains), so a fix-up description of a whole run stays ~1 KB."""
    keep = {"session", "gains"}
    return {k: v for k, v in header.items()
            if k in keep or len(json.dumps(v, separators=(",", ":"))) <= 80}


def fixup_description(header, records, count, v1):
    """A mode-1 (mode-3: version 1) fuzz_runlog input from the first `count` records."""
    out = bytearray([3 if v1 else 1])
    out += json.dumps(header, separators=(",", ":")).encode() + b"\x00"
    last = None
    for kind, t_us, payload in records[:count]:
        delta = 0 if last is None else min((t_us - last) // 997, 255)
        last = t_us
        for i in range(0, max(len(payload), 1), 255):
            chunk = payload[i:i + 255]
            out += bytes([kind, delta, len(chunk)]) + chunk
            delta = 0
    return bytes(out)


def write(path, data):
    with open(path, "wb") as f:
        f.write(data)


def main():
    if len(sys.argv) != 3:
        raise SystemExit("usage: make_seeds.py GROUND_BINARY CORPUS_DIR")
    ground, corpus = os.path.abspath(sys.argv[1]), sys.argv[2]
    rl = os.path.join(corpus, "fuzz_runlog")
    ss = os.path.join(corpus, "fuzz_session")
    os.makedirs(rl, exist_ok=True)
    os.makedirs(ss, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        # fuzz_session's configuration: a line of 0.3 m with the baseline controller.
        same = ["--traj", "line", "--length", "0.3", "--controller", "kanayama_pi"]
        nominal = run_ground(ground, tmp, "nominal", *same)
        lossy = run_ground(ground, tmp, "lossy", *same, "--scenario", "lossy", "--seed", "2")
        outage = run_ground(ground, tmp, "outage", *same, "--scenario", "outages", "--seed", "3",
                            "--resume")
        circle = run_ground(ground, tmp, "circle", "--traj", "circle", "--radius", "0.2",
                            "--laps", "1")
        for name, path in (("nominal", nominal), ("lossy", lossy), ("outage", outage)):
            _, _, records = read_log(path)
            write(os.path.join(ss, name), session_steps(records))
            write(os.path.join(ss, name + "_head"), session_steps(records, limit=1500))
            write(os.path.join(ss, name + "_compact"), compact_session_steps(records))
        data, header, records = read_log(nominal)
        write(os.path.join(rl, "nominal"), b"\x00" + data)
        write(os.path.join(rl, "nominal_points"), b"\x04" + data)
        write(os.path.join(rl, "torn_tail"), b"\x00" + data[:len(data) * 2 // 3])
        write(os.path.join(rl, "header_only"), b"\x00" + data[:16 + len(json.dumps(header))])
        ldata, _, _ = read_log(lossy)
        write(os.path.join(rl, "lossy_head"), b"\x00" + ldata[:12000])
        cdata, cheader, crecords = read_log(circle)
        write(os.path.join(rl, "circle_head"), b"\x00" + cdata[:16000])
        write(os.path.join(rl, "fixup_v2"), fixup_description(header, records, 60, False))
        write(os.path.join(rl, "fixup_v1"), fixup_description(header, records, 60, True))
        write(os.path.join(rl, "fixup_circle"), fixup_description(cheader, crecords, 40, False))
        # Whole runs in ~1-2 KB (the header's large parts left out; the first records, through
        # START, and the last ones, through the summary NOTE): for campaigns with -max_len.
        for name, h, recs in (("compact_nominal", header, records),
                              ("compact_circle", cheader, crecords)):
            short = recs[:14] + recs[-6:] if len(recs) > 20 else recs
            write(os.path.join(rl, name), fixup_description(small_header(h), short, len(short),
                                                            False))
    for d in (rl, ss):
        for f in sorted(os.listdir(d)):
            print(f"{d}/{f}: {os.path.getsize(os.path.join(d, f))} B")


if __name__ == "__main__":
    main()
