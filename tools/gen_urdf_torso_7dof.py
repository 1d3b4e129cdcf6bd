#!/usr/bin/env python3
"""Writes tests/fixtures/torso_7dof.urdf (robot file: tests/fixtures/torso_7dof_robot.ron): a mobile manipulator's URDF tree as published robots
have them — a base link with a fixed plate and a bracket (the bracket's fixed joint carries a
<limit>, as some do), a prismatic torso, a head branch (pan and tilt) with a camera fixed on
it, and a 7-dof arm (alternating z and y axes, like a Panda or an iiwa) with a wrist camera
fixed off the chain and a tool link. (Not among the examples yet: on the simulator its near-
collinear first and third joints make the velocity loops oscillate — see the note on issue 17.)
wmm takes the chain base_link -> tool0 as the arm and
carries the rest of the tree's mass (docs/robot-format.md). Deterministic; run it again after
changing a number.

    python3 tools/gen_urdf_torso_7dof.py
"""
import pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent


def inertial(mass, com, i):
    ixx, iyy, izz = i
    return (
        f'    <inertial>\n      <origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>\n'
        f'      <mass value="{mass}"/>\n'
        f'      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>\n'
        f"    </inertial>\n"
    )


def link(name, mass=None, com=(0, 0, 0), i=(0, 0, 0)):
    if mass is None:
        return f'  <link name="{name}"/>\n'
    return f'  <link name="{name}">\n{inertial(mass, com, i)}  </link>\n'


def joint(name, kind, parent, child, xyz, rpy=(0, 0, 0), axis=None, limit=None):
    out = f'  <joint name="{name}" type="{kind}">\n'
    out += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    out += f'    <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>\n'
    if axis:
        out += f'    <axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>\n'
    if limit:
        lo, hi, v, e = limit
        out += f'    <limit lower="{lo}" upper="{hi}" velocity="{v}" effort="{e}"/>\n'
    out += "  </joint>\n"
    return out


def torso_7dof():
    s = '<?xml version="1.0"?>\n<!-- Written by tools/gen_urdf_torso_7dof.py. -->\n<robot name="torso_7dof">\n'
    s += link("base_link", 8.0, (0.0, 0.0, 0.05), (0.2, 0.2, 0.3))
    s += joint("plate_joint", "fixed", "base_link", "plate", (0.1, 0.0, 0.12))
    s += link("plate", 1.5, (0.0, 0.0, 0.0), (0.01, 0.01, 0.02))
    s += joint("torso_lift", "prismatic", "base_link", "torso", (0.0, 0.0, 0.15), axis=(0, 0, 1),
               limit=(0.0, 0.35, 0.1, 800.0))
    s += link("torso", 12.0, (0.0, 0.0, 0.25), (0.4, 0.4, 0.1))
    s += '  <joint name="bracket_joint" type="fixed">\n    <parent link="torso"/>\n    <child link="bracket"/>\n'
    s += '    <origin xyz="-0.12 0 0.3" rpy="0 0 0"/>\n    <limit lower="0" upper="0" effort="0" velocity="0"/>\n  </joint>\n'
    s += link("bracket", 0.5, (0.0, 0.0, 0.0), (0.001, 0.001, 0.001))
    s += joint("head_pan", "revolute", "torso", "head_pan_link", (0.0, 0.0, 0.6), axis=(0, 0, 1),
               limit=(-1.6, 1.6, 1.5, 5.0))
    s += link("head_pan_link", 0.8, (0.0, 0.0, 0.03), (0.002, 0.002, 0.002))
    s += joint("head_tilt", "revolute", "head_pan_link", "head", (0.0, 0.0, 0.06), axis=(0, 1, 0),
               limit=(-0.8, 1.2, 1.5, 5.0))
    s += link("head", 1.8, (0.04, 0.0, 0.04), (0.01, 0.01, 0.01))
    s += joint("head_camera_joint", "fixed", "head", "head_camera", (0.09, 0.0, 0.05))
    s += link("head_camera", 0.3, (0.0, 0.0, 0.0), (0.0005, 0.0005, 0.0005))
    # The 7-dof arm from the torso's front, 0.45 m up.
    axes = [(0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1)]
    offsets = [(0.12, 0.0, 0.45), (0.0, 0.0, 0.1), (0.0, 0.0, 0.15), (0.0, 0.0, 0.15),
               (0.0, 0.0, 0.14), (0.0, 0.0, 0.14), (0.0, 0.0, 0.08)]
    masses = [2.5, 2.5, 2.0, 2.0, 1.5, 1.0, 0.5]
    limits = [(-2.8, 2.8, 1.5, 80), (-1.7, 1.7, 1.5, 80), (-2.8, 2.8, 1.7, 50), (-3.0, -0.1, 1.7, 50),
              (-2.8, 2.8, 2.5, 20), (-0.1, 3.6, 2.5, 20), (-2.8, 2.8, 2.5, 10)]
    parent = "torso"
    for k in range(7):
        name = f"arm_link{k + 1}"
        s += joint(f"arm_joint{k + 1}", "revolute", parent, name, offsets[k], axis=axes[k], limit=limits[k])
        m = masses[k]
        s += link(name, m, (0.0, 0.0, 0.05), (0.004 * m, 0.004 * m, 0.002 * m))
        parent = name
    s += joint("wrist_camera_joint", "fixed", "arm_link7", "wrist_camera", (0.0, 0.05, 0.02))
    s += link("wrist_camera", 0.15, (0.0, 0.0, 0.0), (0.0001, 0.0001, 0.0001))
    s += joint("tool_joint", "fixed", "arm_link7", "tool0", (0.0, 0.0, 0.12))
    s += link("tool0", 0.4, (0.0, 0.0, 0.02), (0.0005, 0.0005, 0.0003))
    s += "</robot>\n"
    (ROOT / "tests" / "fixtures" / "torso_7dof.urdf").write_text(s)


if __name__ == "__main__":
    torso_7dof()
