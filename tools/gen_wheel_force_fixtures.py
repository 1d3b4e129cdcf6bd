#!/usr/bin/env python3
"""Wheel forces, normal loads and slip margins of the paper's simulation robot (unicycle_2r.ron,
its two wheels given mu = 0.6), independently of wmm, for tests/tests/pinocchio.rs.

The robot is the Pinocchio tree of tools/gen_whole_body_fixtures.py. For random states
(q, u, u_dot) with q_dot = S u and q_ddot = S u_dot + S_dot u:

- the torques Gamma of its four actuators (the two arm joints, the two wheel spins) that give
  that motion: (S^T B) Gamma = S^T tau, tau = M q_ddot + nle (Pinocchio's CRBA and
  nonLinearEffects), B selecting the actuated coordinates;
- the wheels' constraint reactions of eq. (25), D^T lambda = tau - B Gamma, the minimum-norm
  lambda (the two no-skid rows are the same constraint: the lateral force's split between
  the wheels is statically indeterminate), D written here from Campion's rolling and no-skid
  equations of each fixed wheel: [-sin(a+b), cos(a+b), l cos b] R(theta)^T xi_dot + r phi_dot = 0
  and [cos(a+b), sin(a+b), l sin b] R(theta)^T xi_dot = 0;
- each wheel's tangential force in the world's ground plane (its rows' ground-plane parts
  weighted by its lambdas);
- the ground reaction from Pinocchio's centroidal momentum: F = dh/dt - m g, its moment about
  the world origin dh_G/dt + c x F; the zero-moment point; the minimum-norm normal loads on the
  contact points (each wheel's below its centre, then the two ball castors at (0.4, 0) and
  (-0.2, 0) of the platform frame) that give F_z and the horizontal moments;
- each wheel's slip margin 1 - |f_t| / (mu N).

Output: tests/fixtures/wheel_forces_unicycle_2r.json.

    python3 tools/gen_wheel_force_fixtures.py      (pip install pin)
"""
import json
import math
import pathlib
import sys

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from gen_whole_body_fixtures import HALF_TRACK, RADIUS, WHEELS, build, mobility, permutation, s_dot  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
MU = 0.6
SUPPORT = [(0.4, 0.0), (-0.2, 0.0)]
G = 9.81


def constraints(q):
    """D (4 x 7, wmm's q order): the rolling rows of both wheels, then their no-skid rows."""
    th = q[4]
    rt = np.array([[math.cos(th), math.sin(th), 0.0], [-math.sin(th), math.cos(th), 0.0], [0.0, 0.0, 1.0]])
    D = np.zeros((4, 7))
    for i, (a, b) in enumerate(WHEELS):
        roll = np.array([-math.sin(a + b), math.cos(a + b), HALF_TRACK * math.cos(b)]) @ rt
        skid = np.array([math.cos(a + b), math.sin(a + b), HALF_TRACK * math.sin(b)]) @ rt
        D[i, 2:5] = roll
        D[i, 5 + i] = RADIUS
        D[2 + i, 2:5] = skid
    return D


def main():
    model = build()
    data = model.createData()
    P = permutation()
    B = np.zeros((7, 4))
    for k, c in enumerate([0, 1, 5, 6]):
        B[c, k] = 1.0
    mass = sum(model.inertias[j].mass for j in range(model.njoints))
    rng = np.random.default_rng(27)
    cases = []
    for _ in range(12):
        q = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-1.0, 1.0, 2), rng.uniform(-3.0, 3.0, 1),
                            rng.uniform(-3.0, 3.0, 2)])
        u = rng.uniform(-0.8, 0.8, 4)
        udot = rng.uniform(-1.5, 1.5, 4)
        S = mobility(q)
        qd = S @ u
        qdd = S @ udot + s_dot(q, qd) @ u
        qp, vp, ap = P @ q, P @ qd, P @ qdd
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        tau = P.T @ (M @ ap + pin.nonLinearEffects(model, data, qp, vp))
        gamma = np.linalg.solve(S.T @ B, S.T @ tau)
        D = constraints(q)
        lam = np.linalg.pinv(D.T, rcond=1e-12) @ (tau - B @ gamma)
        assert np.allclose(D.T @ lam, tau - B @ gamma, atol=1e-8), "the motion obeys the reduced dynamics"
        tangential = [(D[i, 2:4] * lam[i] + D[2 + i, 2:4] * lam[2 + i]).tolist() for i in range(2)]
        # The ground reaction from the centroidal momentum's rate of change.
        pin.computeCentroidalMomentumTimeVariation(model, data, qp, vp, ap)
        c = pin.centerOfMass(model, data, qp, vp, ap)
        dh = data.dhg
        force = dh.linear + np.array([0.0, 0.0, mass * G])
        moment = dh.angular + np.cross(c, force)
        zmp = [-moment[1] / force[2], moment[0] / force[2]]
        x, y, th = q[2], q[3], q[4]
        ct, st = math.cos(th), math.sin(th)
        points = [(x + ct * HALF_TRACK * math.cos(a) - st * HALF_TRACK * math.sin(a),
                   y + st * HALF_TRACK * math.cos(a) + ct * HALF_TRACK * math.sin(a)) for a, _ in WHEELS]
        points += [(x + ct * px - st * py, y + st * px + ct * py) for px, py in SUPPORT]
        Gm = np.array([[1.0] * len(points), [p[1] for p in points], [-p[0] for p in points]])
        normal = np.linalg.pinv(Gm, rcond=1e-12) @ np.array([force[2], moment[0], moment[1]])
        slip = [1.0 - math.hypot(*tangential[i]) / (MU * normal[i]) if normal[i] > 0 else None for i in range(2)]
        cases.append({
            "q": q.tolist(), "u": u.tolist(), "udot": udot.tolist(), "gamma": gamma.tolist(),
            "lambda": lam.tolist(), "tangential": tangential,
            "force": force.tolist(), "moment": moment.tolist(), "zmp": zmp,
            "points": [list(p) for p in points], "normal": normal.tolist(), "slip": slip,
        })
    out = ROOT / "tests/fixtures/wheel_forces_unicycle_2r.json"
    out.write_text(json.dumps({"meta": {"generator": "tools/gen_wheel_force_fixtures.py", "pinocchio": pin.__version__,
                                        "mu": MU}, "cases": cases}, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
