#!/usr/bin/env python3
"""Slow-link figures (issue 11): `ground tx --emulate` on the reference scenario with its link set
to each baud rate, circle and square; per run the outcome, the true RMS error after settling, the
plan tx chose, and each direction's measured use of the line: the mean over the run and the
worst 1 s window (any window (t - 1 s, t], not whole seconds), both from the summary of
`ground tx --json` (RunAnalyzer: link.tx_bytes, rx_bytes, duration_s, tx_peak_1s_bytes and
rx_peak_1s_bytes, computed from the same bytes as the run log's TX and RX records).

usage: tests/bench/link_figures.py BUILD/ground [OUTDIR]
"""
import json, os, re, subprocess, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import glog  # noqa: E402  (tests/tools/glog.py: the run-log reader of the project's tools)

GROUND = sys.argv[1]
OUT = sys.argv[2] if len(sys.argv) > 2 else "/tmp/link_figures"
SRC = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BAUDS = [9600, 19200, 38400, 57600, 115200]
TRAJS = ["circle", "square"]


def records(path):
    """(header, kind, t_us, payload length) of every record (LOGFORMAT.md, formats 1 and 2)."""
    log = glog.read(path)
    for kind, t_us, payload in log.records:
        yield log.header, kind, t_us, len(payload)


def use(summary, byte_rate):
    """{1: ground -> robot, 2: robot -> ground}: (mean, worst 1 s window) fractions of the line."""
    link, dur = summary.get("link", {}), summary.get("duration_s", 0) or float("nan")
    return {1: (link.get("tx_bytes", 0) / dur / byte_rate, link.get("tx_peak_1s_bytes", 0) / byte_rate),
            2: (link.get("rx_bytes", 0) / dur / byte_rate, link.get("rx_peak_1s_bytes", 0) / byte_rate)}


def main():
    os.makedirs(OUT, exist_ok=True)
    ref = open(os.path.join(SRC, "config/scenarios/reference.json")).read()
    rows = []
    for baud in BAUDS:
        scen = os.path.join(OUT, f"reference_{baud}.json")
        open(scen, "w").write(re.sub(r'"baud": *115200', f'"baud": {baud}', ref))
        for traj in TRAJS:
            log = os.path.join(OUT, f"{traj}_{baud}.glog")
            p = subprocess.run([GROUND, "tx", "--traj", traj, "--emulate", "--scenario", scen,
                                "--log", log, "--json"], capture_output=True, text=True,
                               cwd=SRC)
            s = json.loads(p.stdout) if p.stdout.strip().startswith("{") else {}
            plan = next(records(log))[0].get("link_plan", {}) if os.path.exists(log) else {}
            u = use(s, baud / 10.0)
            rows.append((baud, traj, p.returncode, s.get("outcome", "?"),
                         s.get("tracking", {}).get("true_rms_err_m", float("nan")) * 1e3,
                         plan.get("telemetry_period_ms"), plan.get("sample_period_ms"),
                         plan.get("samples_per_frame"), u[1], u[2],
                         s.get("link", {}).get("retransmitted_samples")))
    print("| baud | traj | exit | outcome | true RMS [mm] | telemetry [ms] | sample [ms] | per frame "
          "| ground->robot mean / worst 1 s | robot->ground mean / worst 1 s | resent |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.3f} | {r[5]} | {r[6]} | {r[7]} | "
              f"{100 * r[8][0]:.1f} % / {100 * r[8][1]:.1f} % | "
              f"{100 * r[9][0]:.1f} % / {100 * r[9][1]:.1f} % | {r[10]} |")
    by = {(r[0], r[1]): r[4] for r in rows}
    for traj in TRAJS:
        print(f"{traj}: true RMS at 9600 / at 115200 = {by[(9600, traj)] / by[(115200, traj)]:.2f}")


main()
