#!/usr/bin/env python3
"""The simulator against MuJoCo at equal accuracy (issue 23): for the 6R arm pressing on a
board, the error of each simulator after 2 s against its own reference solution (RK4 at
0.1 ms) versus its cost (wall time per simulated second), for a sweep of step sizes; prints
the table docs/performance.md quotes and draws the Pareto fronts.

The scenario (tests/examples/sim_accuracy.rs, `--scenario`): omni_mecanum_6r with its arm
stretched forward (0, -1.0, 0.6, 0, 0.5, 0), the tool 5 mm from board_aside.ron's board, at
rest; a control law updated every 5 ms and held in between — the arm's gravity at the start
plus a 10 N push along the board's normal (J^T f), and a 2 Hz PD (damped at 0.7) on each arm
joint towards the start: the approach, the impact (about 22 N), the rebounds and the
settling in sliding contact. wmm simulates the whole robot with its platform damped to near
rest (its mobility inputs damped at half their inertia per period); MuJoCo the arm alone
(tools/mjcf.py: the same joints, placements, masses and inertias from `wmm robot --json`),
fixed where the platform stands, the board a static box with the board's stiffness and
damping per unit of the tool's effective mass (negative solref), friction 0.2, elliptic cone.
Each side computes its own gravity, Jacobian and contact; the script checks that the two
models agree (the tool's position and the gravity torques at the start).

State error: the largest difference over the arm's six joint angles (rad) and rates (rad/s)
at 2 s from the same simulator's RK4 solution at 0.1 ms. Cost: the wall time of the stepping
alone (MuJoCo's `mj_step(m, d, nstep)` in C for each 5 ms slice; wmm's `apply_torque` for the
slice), median of three runs.

    cargo build --release -p wmm-cli && cargo build --release -p wmm-tests --example sim_accuracy
    pip install mujoco matplotlib
    python3 tools/mujoco_compare.py [--plot docs/results/mujoco_pareto.svg]

Not run by CI (MuJoCo is a benchmark anchor, not a dependency).
"""

import json
import math
import pathlib
import statistics
import subprocess
import sys
import time

import mujoco
import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import mjcf  # noqa: E402

ROOT = mjcf.ROOT
EXAMPLE = ROOT / "target" / "release" / "examples" / "sim_accuracy"
ROBOT = "examples/robots/omni_mecanum_6r.ron"
SCENE = "examples/scenes/board_aside.ron"
ARM = "0,-1.0,0.6,0,0.5,0"
# Steps that divide the 5 ms control period (the torques change only between steps).
STEPS_MS = [0.05, 0.1, 0.25, 0.5, 1.0, 1.25, 5 / 3, 2.5, 5.0]
# The reference: each simulator's RK4 at this step (its distance to RK4 at 0.05 ms says how
# converged it is).
REF_MS = 0.1
MUJOCO = [("Euler", "Euler"), ("RK4", "RK4"), ("implicitfast", "implicitfast")]
REPEAT = 3
# wmm's integrator: RK4, in contact its exponential form (runtime/src/backend/stiff.rs).
WMM = "RK4/ETDRK4"
# Each simulator's reference integrator (at REF_MS).
REF = {"wmm": WMM, "MuJoCo": "RK4"}


def wmm_runs():
    out = subprocess.run(
        [str(EXAMPLE), ROBOT, SCENE, "--arm", ARM, "--repeat", str(REPEAT)]
        + [repr(s) for s in STEPS_MS],
        check=True, capture_output=True, text=True, cwd=ROOT,
    ).stdout
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def scenario():
    out = subprocess.run(
        [str(EXAMPLE), ROBOT, SCENE, "--arm", ARM, "--scenario"],
        check=True, capture_output=True, text=True, cwd=ROOT,
    ).stdout
    return json.loads(out)


def effective_mass(m, d, normal):
    """1 / (n^T J M^-1 J^T n) at the tool site, kg."""
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tool")
    jac = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jac, None, site)
    jn = normal @ jac
    x = np.zeros(m.nv)
    mujoco.mj_solveM(m, d, x.reshape(1, -1), jn.reshape(1, -1))
    return 1.0 / float(jn @ x)


def build(model_json, sc, step_ms, integrator, m_eff=None):
    board = sc["board"]
    xml = mjcf.mjcf(model_json, tuple(sc["platform"]), board, m_eff or 1.0,
                    timestep=step_ms * 1e-3, integrator=integrator)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:] = sc["arm_q"]
    mujoco.mj_forward(m, d)
    return m, d


def hold_torques(m, d, sc):
    """Gravity at the start and J^T f of the push, MuJoCo's own."""
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tool")
    jac = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jac, None, site)
    push = -np.array(sc["board"]["normal"]) * sc["push_n"]
    return d.qfrc_bias.copy() + jac.T @ push


def mujoco_run(model_json, sc, step_ms, integrator, m_eff):
    m, d = build(model_json, sc, step_ms, integrator, m_eff)
    hold = hold_torques(m, d, sc)
    q0 = np.array(sc["arm_q"])
    kp, kd = np.array(sc["kp"]), np.array(sc["kd"])
    slice_s = sc["slice_s"]
    nstep = round(slice_s / (step_ms * 1e-3))
    assert abs(nstep * step_ms * 1e-3 - slice_s) < 1e-12, (step_ms, slice_s)
    wall, peak = 0.0, 0.0
    for _ in range(round(sc["horizon_s"] / slice_s)):
        d.qfrc_applied[:] = hold + kp * (q0 - d.qpos) - kd * d.qvel
        t = time.perf_counter()
        mujoco.mj_step(m, d, nstep)
        wall += time.perf_counter() - t
        for c in range(d.ncon):
            f = np.zeros(6)
            mujoco.mj_contactForce(m, d, c, f)
            peak = max(peak, abs(f[0]))
    state = list(d.qpos) + list(d.qvel)
    return state, wall / sc["horizon_s"], peak


def error(state, ref):
    return max(abs(a - b) for a, b in zip(state, ref))


def main():
    args = sys.argv[1:]
    plot = None
    if "--plot" in args:
        plot = args[args.index("--plot") + 1]
    sc = scenario()
    model_json = mjcf.robot_json(ROOT / ROBOT)
    # The two models agree at the start: the tool's position, the gravity torques.
    m, d = build(model_json, sc, 1.0, "RK4")
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tool")
    tool_gap = np.abs(d.site_xpos[site] - np.array(sc["tool"])).max()
    hold = hold_torques(m, d, sc)
    hold_gap = np.abs(hold - np.array(sc["arm_hold"])).max()
    print(f"models: tool position within {tool_gap:.1e} m, gravity + push torques within "
          f"{hold_gap:.1e} N·m (MuJoCo {np.round(hold, 4).tolist()}, "
          f"wmm {np.round(sc['arm_hold'], 4).tolist()})")
    assert tool_gap < 1e-9 and hold_gap < 1e-6, "the MJCF is not the robot file's arm"
    m_eff = effective_mass(m, d, np.array(sc["board"]["normal"]))
    print(f"tool's effective mass along the normal: {m_eff:.3f} kg")

    rows = []
    wmm = wmm_runs()
    nm = len(sc["arm_q"])
    arm = lambda s: s[:nm] + s[nm + 3 : 2 * nm + 3]  # noqa: E731  (the platform left out)
    ref = arm(next(r["state"] for r in wmm if r["step_ms"] == REF_MS))
    for r in wmm:
        rows.append(("wmm", WMM, r["step_ms"], r["cost_s_per_s"], error(arm(r["state"]), ref),
                     r["peak_force_n"]))
    for name, integrator in MUJOCO:
        runs = []
        for step in STEPS_MS:
            costs = []
            for _ in range(REPEAT):
                state, cost, peak = mujoco_run(model_json, sc, step, integrator, m_eff)
                costs.append(cost)
            runs.append((step, statistics.median(costs), state, peak))
        rows.append(None)
        for step, cost, state, peak in runs:
            rows.append(("MuJoCo", name, step, cost, state, peak))
    # MuJoCo's reference is its RK4 at REF_MS (computed in the second sweep).
    mj_ref = next(r[4] for r in rows
                  if r and r[0] == "MuJoCo" and r[1] == "RK4" and r[2] == REF_MS)
    table = []
    for r in rows:
        if r is None:
            continue
        sim, integ, step, cost, err, peak = r
        if sim == "MuJoCo":
            err = error(err, mj_ref)
        table.append((sim, integ, step, cost, err, peak))
    print()
    print("| simulator | integrator | step | cost (s per simulated s) | state error at 2 s | "
          "impact peak |")
    print("|---|---|---|---|---|---|")
    for sim, integ, step, cost, err, peak in table:
        note = " (reference)" if integ == REF[sim] and step == REF_MS else ""
        print(f"| {sim} | {integ} | {step:g} ms{note} | {cost * 1e3:.2f} ms | {err:.1e} | "
              f"{peak:.1f} N |")
    # At each accuracy: the cheapest run of each simulator that reaches it.
    print()
    print("| state error at most | wmm (cheapest) | MuJoCo Euler | MuJoCo RK4 | "
          "MuJoCo implicitfast | wmm vs MuJoCo Euler |")
    print("|---|---|---|---|---|---|")
    for tol in [1e-3, 1e-4, 1e-5, 1e-6]:
        def best(sim, integ):
            # Not the reference itself, nor the finer check of it.
            ok = [(c, s) for (x, i, s, c, e, _) in table
                  if x == sim and i == integ and e <= tol
                  and not (i == REF[x] and s <= REF_MS)]
            return min(ok) if ok else None
        cells = [best("wmm", WMM), best("MuJoCo", "Euler"), best("MuJoCo", "RK4"),
                 best("MuJoCo", "implicitfast")]
        text = [f"{c[0] * 1e3:.2f} ms ({c[1]:g} ms)" if c else "—" for c in cells]
        ratio = (f"{cells[1][0] / cells[0][0]:.1f}× faster" if cells[0] and cells[1] else "—")
        print(f"| {tol:.0e} | " + " | ".join(text) + f" | {ratio} |")
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for (sim, integ), style in [(("wmm", WMM), "o-"), (("MuJoCo", "Euler"), "s--"),
                                    (("MuJoCo", "RK4"), "^--"), (("MuJoCo", "implicitfast"), "v--")]:
            pts = [(c, max(e, 1e-12), s) for (x, i, s, c, e, _) in table
                   if x == sim and i == integ and not (i == REF[x] and s <= REF_MS)]
            ax.loglog([p[0] * 1e3 for p in pts], [p[1] for p in pts], style,
                      label=f"{sim} {integ}")
            for c, e, s in pts:
                ax.annotate(f"{s:g}", (c * 1e3, e), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.axhline(1e-4, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("cost, ms of wall time per simulated second")
        ax.set_ylabel("state error at 2 s (rad, rad/s)")
        ax.set_title("6R arm pressing on a board: error against own RK4 at 0.1 ms")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(ROOT / plot)
        print(f"\nwrote {plot}")


if __name__ == "__main__":
    main()
