#!/usr/bin/env python3
"""Whole-body reference for the paper's simulation robot (unicycle_2r.ron): the robot built in
Pinocchio as a tree (prismatic x, prismatic y, revolute z carrying the platform; one revolute
joint per wheel about its axle, carrying its spin inertia; the planar 2R arm), its joint-space
inertia M, nonlinear effects and gravity, reduced with the unicycle's mobility matrix S
(written here from the wheel equations, independently of wmm):

    A_bar = S^T M S,  C_bar_u = S^T (M S_dot u + nle(q, S u) - g),  g_bar = S^T g

Output: tests/fixtures/whole_body_unicycle_2r.json, for tests/tests/pinocchio.rs.

    python3 tools/gen_whole_body_fixtures.py      (pip install pin)
"""
import json
import math
import pathlib

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent

# unicycle_2r.ron, by hand.
HALF_TRACK, RADIUS, SPIN = 0.25, 0.1, 0.02
PLATFORM = dict(mass=40.0, com=[0.0, 0.0, 0.15], inertia=[1.1, 1.4, 2.0])
MOUNT = [0.1, 0.0, 0.3]
LINKS = [  # (a of the joint's DH placement, mass, com, inertia diagonal)
    (0.0, 4.0, [0.25, 0.0, 0.0], [0.004, 0.085, 0.085]),
    (0.5, 2.5, [0.2, 0.0, 0.0], [0.002, 0.035, 0.035]),
]
WHEELS = [(math.pi / 2, 0.0), (-math.pi / 2, math.pi)]  # (alpha, beta)


def build():
    model = pin.Model()
    px = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
    py = model.addJoint(px, pin.JointModelPY(), pin.SE3.Identity(), "y")
    rz = model.addJoint(py, pin.JointModelRZ(), pin.SE3.Identity(), "theta")
    model.appendBodyToJoint(rz, pin.Inertia(PLATFORM["mass"], np.array(PLATFORM["com"]), np.diag(PLATFORM["inertia"])),
                            pin.SE3.Identity())
    for k, (alpha, beta) in enumerate(WHEELS):
        axle = np.array([math.cos(alpha + beta), math.sin(alpha + beta), 0.0])
        at = pin.SE3(np.eye(3), np.array([HALF_TRACK * math.cos(alpha), HALF_TRACK * math.sin(alpha), RADIUS]))
        j = model.addJoint(rz, pin.JointModelRevoluteUnaligned(axle), at, f"wheel{k}")
        model.appendBodyToJoint(j, pin.Inertia(0.0, np.zeros(3), SPIN * np.outer(axle, axle)), pin.SE3.Identity())
    parent = rz
    for k, (a, mass, com, inertia) in enumerate(LINKS):
        place = pin.SE3(np.eye(3), np.array(MOUNT)) if k == 0 else pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), place, f"arm{k}")
        model.appendBodyToJoint(parent, pin.Inertia(mass, np.array(com), np.diag(inertia)), pin.SE3.Identity())
    return model


def mobility(q):
    """S(q) and S_dot(q, qdot) for wmm's q = [q1, q2, x, y, theta, phi_l, phi_r],
    u = [u1, u2, v, omega]: r phi_l = v - l omega, r phi_r = v + l omega."""
    th = q[4]
    S = np.zeros((7, 4))
    S[0, 0] = S[1, 1] = 1.0
    S[2, 2], S[3, 2], S[4, 3] = math.cos(th), math.sin(th), 1.0
    S[5, 2], S[5, 3] = 1 / RADIUS, -HALF_TRACK / RADIUS
    S[6, 2], S[6, 3] = 1 / RADIUS, HALF_TRACK / RADIUS
    return S


def s_dot(q, qd):
    th, thd = q[4], qd[4]
    Sd = np.zeros((7, 4))
    Sd[2, 2], Sd[3, 2] = -math.sin(th) * thd, math.cos(th) * thd
    return Sd


def permutation():
    """P with Pinocchio's q = P wmm's q. Pinocchio's order: x, y, theta, wheel0, wheel1, arm0,
    arm1; wmm's: arm0, arm1, x, y, theta, wheels."""
    perm = [2, 3, 4, 5, 6, 0, 1]  # pin index i holds wmm coordinate perm[i]
    P = np.zeros((7, 7))
    for i, c in enumerate(perm):
        P[i, c] = 1.0
    return P


def main():
    model = build()
    data = model.createData()
    P = permutation()
    rng = np.random.default_rng(4)
    cases = []
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, 7)
        u = rng.uniform(-1.0, 1.0, 4)
        S = mobility(q)
        qd = S @ u
        qp, vp = P @ q, P @ qd
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(model, data, qp, vp)
        g = pin.computeGeneralizedGravity(model, data, qp)
        Mq, nleq, gq = P.T @ M @ P, P.T @ nle, P.T @ g
        cases.append({
            "q": q.tolist(), "u": u.tolist(), "A": Mq.tolist(),
            "A_bar": (S.T @ Mq @ S).tolist(),
            "C_bar_u": (S.T @ (Mq @ (s_dot(q, qd) @ u) + nleq - gq)).tolist(),
            "g_bar": (S.T @ gq).tolist(),
        })
    out = ROOT / "tests/fixtures/whole_body_unicycle_2r.json"
    out.write_text(json.dumps({"meta": {"generator": "tools/gen_whole_body_fixtures.py", "pinocchio": pin.__version__},
                               "cases": cases}, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
