#!/usr/bin/env python3
"""Reference forward kinematics, Jacobians and fixed-base dynamics (joint-space inertia M,
nonlinear effects C(q,v)v + g, gravity g; with the joints' armature) of the example arms, computed by Pinocchio
(pip install pin), for `tests/tests/pinocchio.rs`. Not needed by `cargo test`: the output is
committed under tests/fixtures/.

The arm is rebuilt here from the robot file's own numbers (modified Denavit-Hartenberg
parameters, mount and tool poses, read with a regular expression), so that the reference does
not depend on wmm's conversion of them. The platform sits at the world origin, so world and
platform frames coincide.

    python3 tools/gen_arm_fixtures.py
"""
import json
import pathlib
import re

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
NUM = r"(-?[0-9.eE+-]+)"


def pose(text, key):
    m = re.search(key + r": Pose\(xyz: \(" + NUM + ", " + NUM + ", " + NUM + r"\), rpy: \(" + NUM + ", " + NUM + ", " + NUM + r"\)\)", text)
    x, y, z, r, p, yaw = map(float, m.groups())
    return pin.SE3(pin.rpy.rpyToMatrix(r, p, yaw), np.array([x, y, z]))


def rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def mdh(alpha, a, theta, d):
    """RotX(alpha) TransX(a) RotZ(theta) TransZ(d)."""
    return (pin.SE3(rot("x", alpha), np.zeros(3)) * pin.SE3(np.eye(3), np.array([a, 0, 0]))
            * pin.SE3(rot("z", theta), np.zeros(3)) * pin.SE3(np.eye(3), np.array([0, 0, d])))


def arm_model(text):
    model = pin.Model()
    parent = 0
    placement = pose(text, "mount")
    joints = re.findall(
        r'Joint\(name: "(\w+)", kind: (\w+), alpha: ' + NUM + ", a: " + NUM + ", theta: " + NUM + ", d: " + NUM
        + r",\s*limits: Limits\([^)]*\),\s*(?:armature: " + NUM + r",\s*)?link: Link\(mass: " + NUM + r", com: \(" + NUM + ", " + NUM + ", " + NUM
        + r"\),\s*inertia: Inertia\(ixx: " + NUM + ", iyy: " + NUM + ", izz: " + NUM + r"\)\)\)", text)
    assert joints, "no joint parsed"
    armature = []
    for name, kind, alpha, a, theta, d, arm, mass, cx, cy, cz, ixx, iyy, izz in joints:
        jp = placement * mdh(float(alpha), float(a), float(theta), float(d))
        joint = pin.JointModelRZ() if kind == "Revolute" else pin.JointModelPZ()
        parent = model.addJoint(parent, joint, jp, name)
        inertia = pin.Inertia(float(mass), np.array([float(cx), float(cy), float(cz)]),
                              np.diag([float(ixx), float(iyy), float(izz)]))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        armature.append(float(arm) if arm else 0.0)
        placement = pin.SE3.Identity()
    # The drives' reflected inertias: Pinocchio adds them to M's diagonal (and armature * a to
    # the RNEA), as wmm does.
    model.armature = np.array(armature)
    tool = pose(text, "tool")
    model.addFrame(pin.Frame("tool", parent, 0, tool, pin.FrameType.OP_FRAME))
    return model, [j[0] for j in joints]


def main():
    rng = np.random.default_rng(2007)
    out = {}
    for name in ["unicycle_2r", "unicycle_castor_6r"]:
        text = (ROOT / "examples/robots" / f"{name}.ron").read_text()
        model, joints = arm_model(text)
        data = model.createData()
        tool = model.getFrameId("tool")
        cases = []
        for _ in range(20):
            q = rng.uniform(-2.0, 2.0, model.nq)
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            J = pin.computeFrameJacobian(model, data, q, tool, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            v = rng.uniform(-1.5, 1.5, model.nv)
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            nle = pin.nonLinearEffects(model, data, q, v)
            g = pin.computeGeneralizedGravity(model, data, q)
            cases.append({
                "q": q.tolist(),
                "fk": data.oMf[tool].homogeneous.tolist(),
                "J": J.tolist(),
                "v": v.tolist(),
                "M": M.tolist(),
                "nle": nle.tolist(),
                "g": g.tolist(),
            })
        out[name] = {"joints": joints, "cases": cases}
    meta = {"generator": "tools/gen_arm_fixtures.py", "pinocchio": pin.__version__}
    path = ROOT / "tests/fixtures/arm_pinocchio.json"
    path.write_text(json.dumps({"meta": meta, "robots": out}, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
