#!/usr/bin/env python3
"""Identification figures (issue 14): on the emulator, where the truth is known.

1. `ground tx --traj ident --emulate --scenario small_left_wheel --log ident.glog` (the reference scenario's deviations plus the left wheel 3 % small) and a 2 m
   line (`--traj line --length 2 --log line.glog --truth-log line_truth.glog`), then `ground
   identify ident.glog line.glog --measured-distance - --measured-distance D -o new.json
   --json`: each estimate against the true plant (robot.json with the scenario's scale factors
   applied), as a table (true value, estimate, uncertainty, error). D is the "tape measurement"
   of the length scale: the true straight-line distance of the axle midpoint from the first to
   the last TRUTH record of the line's truth log, plus a tape error of TAPE_ERROR_M (2 mm, the
   documented uncertainty, one sign: added).
2. The true RMS tracking error on the circle and the square (`ground bench`, h2, after settling)
   of three models of the same true plant: the input robot.json (the model not told), the
   identified new.json and the exact model (robot.json describing the true plant as far as
   robot.json can: mass, inertia, centre of mass, rotor inertia, the motors' mean constant, the
   wheels' mean radius). A scenario file describes the true plant relative to the model it runs
   with (scale factors), so each model gets its own scenario, computed here, that keeps the true
   plant the same.

usage: tests/bench/ident_figures.py BUILD/ground [OUTDIR]
"""
import json, math, os, re, struct, subprocess, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import glog  # noqa: E402  (tests/tools/glog.py: the run-log reader of the project's tools)

GROUND = sys.argv[1]
OUT = sys.argv[2] if len(sys.argv) > 2 else "/tmp/ident_figures"
SRC = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
os.makedirs(OUT, exist_ok=True)


def load_jsonc(path):
    text = open(path).read()
    text = re.sub(r"//[^\n]*", "", text)
    return json.loads(text)


robot = load_jsonc(os.path.join(SRC, "config/robot.json"))
scen = load_jsonc(os.path.join(SRC, "config/scenarios/small_left_wheel.json"))
pl = scen["plant"]
N = robot["motor"]["gear_ratio"]

# The true plant (plant.cpp's apply: the scale factors on the model).
T = {
    "mass": robot["mass_kg"] * pl.get("mass_scale", 1),
    "inertia": robot["inertia_kgm2"] * pl.get("inertia_scale", 1),
    "d": robot["com_offset_m"] + pl.get("com_offset_delta_m", 0),
    "jm": robot["motor"]["rotor_inertia_kgm2"] * pl.get("rotor_inertia_scale", 1),
    "k_left": robot["motor"]["torque_constant_nm_a"] * pl.get("torque_constant_scale", 1)
    * pl.get("left_motor_scale", 1),
    "k_right": robot["motor"]["torque_constant_nm_a"] * pl.get("torque_constant_scale", 1)
    * pl.get("right_motor_scale", 1),
    "r_left": robot["wheel_radius_m"] * pl.get("wheel_radius_scale", 1)
    * pl.get("left_wheel_radius_scale", 1),
    "r_right": robot["wheel_radius_m"] * pl.get("wheel_radius_scale", 1)
    * pl.get("right_wheel_radius_scale", 1),
    "half": robot["half_track_m"] * pl.get("half_track_scale", 1),
}
rbar = 0.5 * (T["r_left"] + T["r_right"])
kbar = 0.5 * (T["k_left"] + T["k_right"])
k0 = robot["motor"]["torque_constant_nm_a"]
TAPE_ERROR_M = 0.002
# What identify estimates, true values (with the measured distance, the true mean radius).
truth = {
    "wheel_radius_m": rbar,
    "wheel_radius_ratio": T["r_left"] / T["r_right"],
    "half_track_m": T["half"],
    "motor_scale_left": T["k_left"] / k0,
    "motor_scale_right": T["k_right"] / k0,
    "effective_mass_kg": T["mass"] + N * N * T["jm"] * (1 / T["r_left"] ** 2 + 1 / T["r_right"] ** 2),
    "effective_inertia_kgm2": T["inertia"] + T["mass"] * T["d"] ** 2
    + N * N * T["jm"] * T["half"] ** 2 * (1 / T["r_left"] ** 2 + 1 / T["r_right"] ** 2),
    "coulomb_friction_nm": pl.get("coulomb_friction_nm", 0),
    "viscous_friction_nms": pl.get("viscous_friction_nms", 0),
}


def run(args, check=True):
    p = subprocess.run([GROUND] + args, capture_output=True, text=True)
    if check and p.returncode not in (0, 1):
        sys.exit(f"{' '.join(args)}: exit {p.returncode}\n{p.stderr}")
    return p


def truth_distance(path):
    """Start-to-end straight-line distance of the axle midpoint in a truth log (LOGFORMAT.md)."""
    pts = [struct.unpack_from("<3d", payload, 0)[1:]
           for kind, _, payload in glog.read(path).records if kind == glog.KIND_TRUTH]
    return math.hypot(pts[-1][0] - pts[0][0], pts[-1][1] - pts[0][1])


log = os.path.join(OUT, "ident.glog")
line = os.path.join(OUT, "line.glog")
tlog = os.path.join(OUT, "line_truth.glog")
new = os.path.join(OUT, "new.json")
for f in (log, line, tlog):
    if os.path.exists(f):
        os.remove(f)
run(["tx", "--traj", "ident", "--emulate", "--scenario", "small_left_wheel", "--log", log, "-q"])
# The ident run ends 0.23 m from its start: the length scale comes from a 2 m line.
run(["tx", "--traj", "line", "--length", "2", "--emulate", "--scenario", "small_left_wheel",
     "--log", line, "--truth-log", tlog, "-q"])
dist = truth_distance(tlog)
measured = dist + TAPE_ERROR_M
ident = json.loads(run(["identify", log, line, "--measured-distance", "-", "--measured-distance",
                        f"{measured:.4f}", "-o", new, "--json"]).stdout)
print("## identify on small_left_wheel (ground tx --traj ident --emulate)\n")
print(f"length scale: true start-to-end distance {dist:.4f} m (truth log), measured "
      f"{measured:.4f} m (a tape error of {TAPE_ERROR_M * 1e3:g} mm added)\n")
print("| parameter | true | estimate | sigma | error |")
print("|---|---|---|---|---|")
for e in ident["estimates"]:
    t = truth[e["name"]]
    if e["identified"]:
        err = (e["value"] - t) / t * 100 if t else float("nan")
        print(f"| {e['name']} | {t:.6g} | {e['value']:.6g} | {e['sigma']:.2g} | {err:+.2f} % |")
    else:
        print(f"| {e['name']} | {t:.6g} | not identified | | {e['why']} |")
print(f"\nfit residuals: yaw {ident['yaw_rms_rad']:.4g} rad, wheels {ident['wheel_rms_rad']:.4g} rad\n")
if ident.get("accel_radius_m"):
    a, sa = ident["accel_radius_m"], ident["accel_radius_sigma_m"]
    print(f"length scale from the INS acceleration (reported only): wheel_radius_m {a:.6g} +- "
          f"{sa:.2g} m, error {(a - rbar) / rbar * 100:+.2f} % (sigma {sa / a * 100:.2f} %); "
          f"from the measured distance: "
          f"{(next(e['value'] for e in ident['estimates'] if e['name'] == 'wheel_radius_m') - rbar) / rbar * 100:+.3f} %\n")


def scenario_for(model, name):
    """The scenario that makes `model` (a robot.json dict) run on the true plant T."""
    m = model["motor"]
    km = m["torque_constant_nm_a"]
    kbm = m["backemf_constant_vs_rad"]
    if abs(km / kbm - k0 / robot["motor"]["backemf_constant_vs_rad"]) > 1e-9 * km / kbm:
        sys.exit("the model's K_T / K_b differs from the truth's: no scenario reproduces the plant")
    plant = dict(pl)
    plant["mass_scale"] = T["mass"] / model["mass_kg"]
    plant["inertia_scale"] = T["inertia"] / model["inertia_kgm2"]
    plant["com_offset_delta_m"] = T["d"] - model["com_offset_m"]
    plant["rotor_inertia_scale"] = T["jm"] / m["rotor_inertia_kgm2"]
    plant["torque_constant_scale"] = kbar / km
    plant["left_motor_scale"] = T["k_left"] / kbar
    plant["right_motor_scale"] = T["k_right"] / kbar
    plant["wheel_radius_scale"] = rbar / model["wheel_radius_m"]
    plant["left_wheel_radius_scale"] = T["r_left"] / rbar
    plant["right_wheel_radius_scale"] = T["r_right"] / rbar
    plant["half_track_scale"] = T["half"] / model["half_track_m"]
    s = dict(scen)
    s["plant"] = plant
    s["description"] = f"small_left_wheel's true plant for the model {name}"
    path = os.path.join(OUT, f"scenario_{name}.json")
    json.dump(s, open(path, "w"), indent=2)
    return path


exact = json.loads(json.dumps(robot))
exact["mass_kg"] = T["mass"]
exact["inertia_kgm2"] = T["inertia"]
exact["com_offset_m"] = T["d"]
exact["motor"]["rotor_inertia_kgm2"] = T["jm"]
exact["motor"]["torque_constant_nm_a"] = kbar
exact["motor"]["backemf_constant_vs_rad"] = kbar * robot["motor"]["backemf_constant_vs_rad"] / k0
exact["wheel_radius_m"] = rbar
exact["half_track_m"] = T["half"]
exact_path = os.path.join(OUT, "exact.json")
json.dump(exact, open(exact_path, "w"), indent=2)
# The same logs without the measured distance: the input's radius kept (what identify did
# before --measured-distance).
kept = os.path.join(OUT, "new_kept.json")
run(["identify", log, line, "-o", kept, "--json"])
models = {"input": os.path.join(SRC, "config/robot.json"), "identified, radius kept": kept,
          "identified": new, "exact": exact_path}
# The scenario's seed (7) and seeds 1..8: one seed's circle is mostly the INS yaw noise's draw.
SEEDS = list(range(1, 9))
rms = {}
for name, path in models.items():
    sc = scenario_for(load_jsonc(path), name.replace(", ", "_").replace(" ", "_"))
    for traj in ["circle", "square"]:
        for seed in [None] + SEEDS:
            # --force: `ground tx` refuses the default H2 gains with the identified model, whose
            # loop check fits a pole at 1.0026 on the line (README, "What it gains").
            p = run(["tx", "--traj", traj, "--emulate", "--scenario", sc, "--robot", path,
                     "--controller", "h2", "--force", "--json", "-q"] +
                    ([] if seed is None else ["--seed", str(seed)]))
            j = json.loads(p.stdout)
            rms[(name, traj, seed)] = j["tracking"]["true_rms_err_m"] * 1e3


def mean(name, traj):
    return sum(rms[(name, traj, s)] for s in SEEDS) / len(SEEDS)


print("## true RMS after settling [mm], h2, the same true plant (small_left_wheel)\n")
print(f"seed 7 (the scenario's) and the mean over seeds {SEEDS[0]}..{SEEDS[-1]} (`--seed N`)\n")
print("| model | circle, seed 7 | square, seed 7 | circle, mean | square, mean |")
print("|---|---|---|---|---|")
for name in models:
    print(f"| {name} | {rms[(name, 'circle', None)]:.3f} | {rms[(name, 'square', None)]:.3f} | "
          f"{mean(name, 'circle'):.3f} | {mean(name, 'square'):.3f} |")
for traj in ["circle", "square"]:
    r7 = rms[("identified", traj, None)] / rms[("exact", traj, None)]
    rm = mean("identified", traj) / mean("exact", traj)
    verdict = lambda r: "within" if r <= 1.2 else "NOT within"
    print(f"\n{traj}: identified / exact = {r7:.3f} on seed 7, {rm:.3f} on the mean "
          f"({verdict(rm)} 20 % above the exact model's)")
