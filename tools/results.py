#!/usr/bin/env python3
"""Regenerates docs/results.md's figures and figures of merit from the shipped missions.

Runs each of the paper's missions with `wmm run` (release build, the built-in simulator, seed
1), draws its figures with `wmm plot` into docs/results/NAME/, and measures from the trace
(read with the Python `mcap` package, its Protobuf `/wmm/state` by `mcap-protobuf-support`:
tools/wmm_mcap.py):

- the impact peak: the largest true contact force over the `press` task (the impact and the
  force loop's settling after it), its overshoot over the 10 N set-point, and the impact's own
  peak (the largest true force until it first falls below half of it, within 0.3 s);
- the final positioning error: |xi - xi_ref| at the last tick;
- slow-downs: how long the trajectory's clock ran slower than planned (time scale < 0.99)
  while the obstacle constraint was active, and the lowest time scale then;
- cusps of the platform path: reversals of the platform's forward velocity (beyond 5 mm/s
  either way) — a unicycle has to back up to go where the redundancy sends it.

    python3 tools/results.py            # prints the table docs/results.md quotes
    python3 tools/results.py --only tip_over tip_over_off

Not needed by CI; tests/tests/paper.rs asserts the same properties.
"""

import json
import math
import pathlib
import subprocess
import sys

from mcap.reader import make_reader
from wmm_mcap import Decoder

ROOT = pathlib.Path(__file__).resolve().parent.parent
ALL = ["velocity", "indicators", "force", "path"]
RUNS = [
    # (name, mission, overrides, the figures docs/results.md shows)
    ("contact_transition", "missions/contact_transition.wmm", [], ALL),
    ("contact_transition_no_ir", "missions/contact_transition.wmm", ["impact_gain=0"], ["force"]),
    ("experimental_20ms", "missions/experimental_contact.wmm", [], ["force", "path"]),
    ("experimental_20ms_no_ir", "missions/experimental_contact.wmm", ["impact_gain=0"], ["force"]),
    ("experimental_10ms", "missions/experimental_contact.wmm", ["op_period=10ms"], ["force"]),
    ("experimental_10ms_no_ir", "missions/experimental_contact.wmm",
     ["op_period=10ms", "impact_gain=0"], []),
    ("teleop", "missions/teleop.wmm", [], ["velocity", "indicators", "path"]),
    ("via_points", "missions/via_points.wmm", [], ["path"]),
    ("car_like", "missions/car_like.wmm", [], ["path"]),
    ("tricycle", "missions/tricycle.wmm", [], ["path"]),
    ("two_steer", "missions/two_steer.wmm", [], ["path"]),
    # In 3D (operational pose): the contact transition with the board at 0.8 m, a reach into
    # a shelf, a pose task with a near half turn on the omnidirectional platform.
    ("experimental_3d", "missions/experimental_contact_3d.wmm", [], ["force", "height", "orientation"]),
    ("experimental_3d_no_ir", "missions/experimental_contact_3d.wmm", ["impact_gain=0"], ["force"]),
    ("shelf_reach", "missions/shelf_reach.wmm", [], ["height", "orientation"]),
    ("omni_pose", "missions/omni_pose.wmm", [], ["orientation", "path"]),
    # Under torque control: the experimental contact with push (eq. 28's contact term).
    ("torque_contact", "missions/torque_contact.wmm", [], ["force", "velocity"]),
    ("torque_contact_no_ir", "missions/torque_contact.wmm", ["impact_gain=0"], ["force"]),
    # A payload far out to the side, then a hurry: with the tip-over potential and without it
    # (the run ends in a tip-over fault: `wmm run` exits non-zero).
    ("tip_over", "missions/tip_over.wmm", [], ["margins", "indicators", "path"]),
    ("tip_over_off", "missions/tip_over.wmm", ["stable_gain=0"], ["margins", "path"]),
]


def wmm(*args, check=True):
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "wmm-cli", "--", *args]
    return subprocess.run(cmd, cwd=ROOT, check=check, capture_output=True, text=True)


def samples(trace):
    with open(trace, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}["wmm.mission"]
        f.seek(0)
        decode = Decoder()
        out = [decode(*m) for m in make_reader(f).iter_messages(topics=["/wmm/state"])]
    return meta, out


def measure(meta, s):
    norm = lambda f: math.sqrt(sum(x * x for x in f))
    out = {"end": s[-1]["state"], "duration_s": s[-1]["t"]}
    press = [x for x in s if x["state"] == "press"]
    if press:
        t0 = press[0]["t"]
        # The first visit of `press`, from entering it until it is left.
        start = next(i for i, x in enumerate(s) if x["state"] == "press")
        window = []
        for x in s[start:]:
            if x["state"] != "press":
                break
            window.append(x)
        peak = max(norm(x["force_peak"]) for x in window)
        read = max(norm(x["force"]) for x in window)
        impact = 0.0
        for x in window:
            f = norm(x["force_peak"])
            if x["t"] > t0 + 0.3 or f < 0.5 * impact:
                break
            impact = max(impact, f)
        out["first_peak_N"] = impact
        # The true peak (sampled at the simulation step), and what the sensor gave the
        # controller.
        out["impact_peak_N"] = peak
        out["overshoot_pct"] = (peak - 10.0) / 10.0 * 100.0
        out["impact_peak_read_N"] = read
        out["press_max_N"] = max(norm(x["force"]) for x in press)
    dt = s[1]["t"] - s[0]["t"]
    slow = [x for x in s if x["constraint"] == "avoid" and x["time_scale"] < 0.99]
    out["slowed_while_avoiding_s"] = len(slow) * dt
    out["min_time_scale_avoiding"] = min((x["time_scale"] for x in slow), default=1.0)
    # Every slow-down (time scale < 0.99) attributed to the constraint active then.
    slowed = {}
    for x in s:
        if x["time_scale"] < 0.99:
            slowed[x["constraint"] or "none"] = slowed.get(x["constraint"] or "none", 0.0) + dt
    out["slowed_s_by_constraint"] = slowed
    # The platform's first mobility input is its forward speed on the unicycles (η₁): a cusp
    # is a reversal of its command, beyond 5 mm/s either way.
    p = int(meta.get("platform_index", "0"))
    sign, cusps = 0, 0
    for x in s:
        v = x["u"][p]
        if abs(v) > 5e-3:
            if sign and (v > 0) != (sign > 0):
                cusps += 1
            sign = 1 if v > 0 else -1
    out["platform_cusps"] = cusps
    out["constraints_active"] = sorted({x["constraint"] for x in s if x["constraint"]})
    tips = [x["tip_margin_m"] for x in s if x.get("tip_margin_m") is not None]
    if tips:
        out["least_tip_margin_m"] = min(tips)
    return out


def main():
    # `--only NAME ...`: those runs alone.
    only = sys.argv[sys.argv.index("--only") + 1:] if "--only" in sys.argv else None
    table = {}
    for name, mission, overrides, keep in RUNS:
        if only and name not in only:
            continue
        out_dir = ROOT / "docs" / "results" / name
        out_dir.mkdir(parents=True, exist_ok=True)
        trace = out_dir / "trace.mcap"
        sets = [a for o in overrides for a in ("--set", o)]
        # A run may end in a fault (the tip-over without its potential): its trace is kept.
        run = wmm("run", mission, *sets, "--trace", str(trace), check=False)
        wmm("plot", str(trace), "--out", str(out_dir))
        for fig in out_dir.iterdir():
            # The PNGs the page shows; the SVGs and the others are a command away.
            if fig.suffix == ".svg" or fig.suffix == ".png" and fig.stem not in keep:
                fig.unlink()
        meta, s = samples(trace)
        trace.unlink()
        table[name] = measure(meta, s)
        # `wmm run` reports the distance from the last target it was sent to.
        line = next(l for l in run.stdout.splitlines() if "from the last target" in l)
        table[name]["final_error_mm"] = float(line.split(" mm from")[0].split(",")[-1].split()[-1])
        if "truly " in line:
            # Against the simulator's ground truth (the first is the odometry's estimate).
            table[name]["final_error_true_mm"] = float(line.split("truly ")[1].split(" mm")[0])
        if "deg from its orientation" in line:
            turned = line.split(" deg from its orientation")[0].split()[-1]
            table[name]["final_orientation_error_deg"] = float(turned)
        print(name, json.dumps(table[name]), file=sys.stderr)
    json.dump(table, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
