#!/usr/bin/env python3
"""tests/tools/glog.py against the real binary: the run log of `ground tx --emulate` (format 2),
read by the tools' reader, has the records `ground replay --json` counts, in time order, a
header that names the run, and the run's summary as its last NOTE; a file that is not a log is
refused with its path named. Usage: test_glog.py --ground BUILD/ground"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import glog  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ground", required=True)
    ground = ap.parse_args().ground
    failures = []

    def check(ok, what):
        if not ok:
            failures.append(what)

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "run.glog")
        subprocess.run([ground, "tx", "--emulate", "--traj", "line", "--length", "0.3",
                        "--robot", os.path.join(ROOT, "config/robot.json"),
                        "--gains", os.path.join(ROOT, "config/gains.json"),
                        "--log", path, "-q"], check=True, stdout=subprocess.DEVNULL)
        log = glog.read(path)
        check(log.version == 2, f"format version {log.version}, expected 2")
        check(log.header.get("tool") == "ground", f"header tool {log.header.get('tool')!r}")
        kinds = {}
        for kind, _, _ in log.records:
            kinds[kind] = kinds.get(kind, 0) + 1
        check(set(kinds) <= {glog.KIND_TX, glog.KIND_RX, glog.KIND_NOTE}, f"kinds {kinds}")
        times = [t for kind, t, _ in log.records if kind in (glog.KIND_TX, glog.KIND_RX)]
        check(times == sorted(times), "TX/RX records out of time order")
        replay = json.loads(subprocess.run([ground, "replay", path, "--json"], check=True,
                                           capture_output=True, text=True).stdout)
        counted = replay.get("integrity", {})
        for key, kind in (("tx_records", glog.KIND_TX), ("rx_records", glog.KIND_RX),
                          ("note_records", glog.KIND_NOTE), ("records", None)):
            mine = len(log.records) if kind is None else kinds.get(kind, 0)
            check(counted.get(key) == mine, f"{key}: read {mine}, replay counts {counted.get(key)}")
        last_note = json.loads([p for k, _, p in log.records if k == glog.KIND_NOTE][-1])
        check("summary" in last_note, "the last NOTE is not the run's summary")

        bad = os.path.join(tmp, "not_a_log.glog")
        open(bad, "wb").write(b"not a log at all")
        try:
            glog.read(bad)
            failures.append("a file that is not a log was read")
        except SystemExit as e:
            check(bad in str(e), f"the refusal does not name the file: {e}")

    for f in failures:
        print("FAIL:", f)
    print(f"test_glog: {len(log.records)} records read, {len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
