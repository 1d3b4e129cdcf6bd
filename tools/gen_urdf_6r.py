#!/usr/bin/env python3
"""Writes examples/robots/arm_6r.urdf: the 6R arm of unicycle_castor_6r.ron (modified DH) as a
URDF chain, each joint's origin the DH transform RotX(alpha) TransX(a) RotZ(theta) TransZ(d) as
xyz + rpy, links with their inertials, and a fixed `tool0` link at the tool offset. Then reads
the URDF back with Pinocchio and writes reference FK and Jacobians of `tool0` to
tests/fixtures/urdf_6r_pinocchio.json (pip install pin).

    python3 tools/gen_urdf_6r.py
"""
import json
import pathlib
import re

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
NUM = r"(-?[0-9.eE+-]+)"


def rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def fmt(v):
    return " ".join(f"{x:.17g}" for x in v)


def main():
    text = (ROOT / "examples/robots/unicycle_castor_6r.ron").read_text()
    joints = re.findall(
        r'Joint\(name: "(\w+)", kind: Revolute, alpha: ' + NUM + ", a: " + NUM + ", theta: " + NUM + ", d: " + NUM
        + r",\s*limits: Limits\(lower: " + NUM + ", upper: " + NUM + ", velocity: " + NUM + ", effort: " + NUM + r"\),"
        + r"\s*(?:armature: [0-9.eE+-]+,)?\s*link: Link\(mass: " + NUM + r", com: \(" + NUM + ", " + NUM + ", " + NUM + r"\), inertia: Inertia\(ixx: "
        + NUM + ", iyy: " + NUM + ", izz: " + NUM + r"\)\)\)", text)
    assert len(joints) == 6, joints  # (URDF has no armature: the robot file gives it)
    tool = re.search(r"tool: Pose\(xyz: \(" + NUM + ", " + NUM + ", " + NUM + r"\)", text).groups()
    out = ['<?xml version="1.0"?>',
           "<!-- The 6R arm of unicycle_castor_6r.ron as URDF; written by tools/gen_urdf_6r.py. -->",
           '<robot name="arm_6r">', '  <link name="base"/>']
    parent = "base"
    for (name, alpha, a, theta, d, lo, hi, vel, eff, mass, cx, cy, cz, ixx, iyy, izz) in joints:
        alpha, a, theta, d = map(float, (alpha, a, theta, d))
        R = rot("x", alpha) @ rot("z", theta)
        t = np.array([a, 0, 0]) + rot("x", alpha) @ np.array([0, 0, d])
        rpy = pin.rpy.matrixToRpy(R)
        link = f"link_{name}"
        out += [f'  <joint name="{name}" type="revolute">',
                f'    <parent link="{parent}"/>', f'    <child link="{link}"/>',
                f'    <origin xyz="{fmt(t)}" rpy="{fmt(rpy)}"/>', '    <axis xyz="0 0 1"/>',
                f'    <limit lower="{lo}" upper="{hi}" velocity="{vel}" effort="{eff}"/>', "  </joint>",
                f'  <link name="{link}">', "    <inertial>",
                f'      <origin xyz="{cx} {cy} {cz}" rpy="0 0 0"/>', f'      <mass value="{mass}"/>',
                f'      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>',
                "    </inertial>", "  </link>"]
        parent = link
    out += ['  <joint name="tool_mount" type="fixed">', f'    <parent link="{parent}"/>', '    <child link="tool0"/>',
            f'    <origin xyz="{fmt(map(float, tool))}" rpy="0 0 0"/>', "  </joint>", '  <link name="tool0"/>', "</robot>", ""]
    urdf = ROOT / "examples/robots/arm_6r.urdf"
    urdf.write_text("\n".join(out))
    print(f"wrote {urdf}")

    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    tool_id = model.getFrameId("tool0")
    rng = np.random.default_rng(12)
    cases = []
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, model.nq)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.computeFrameJacobian(model, data, q, tool_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        cases.append({"q": q.tolist(), "fk": data.oMf[tool_id].homogeneous.tolist(), "J": J.tolist()})
    fixture = ROOT / "tests/fixtures/urdf_6r_pinocchio.json"
    fixture.write_text(json.dumps({"meta": {"generator": "tools/gen_urdf_6r.py", "pinocchio": pin.__version__},
                                   "cases": cases}, indent=1) + "\n")
    print(f"wrote {fixture}")


if __name__ == "__main__":
    main()
