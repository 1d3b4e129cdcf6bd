#!/usr/bin/env python3
"""Writes the URDFs of the example robots that exercise URDF trees (examples/robots/*.urdf,
each wrapped by the robot file of the same name), as published robots have them:

- torso_7dof.urdf: a base link with a fixed plate and a bracket (the bracket's fixed joint
  carries a <limit>, as some do), a prismatic torso, a head branch (pan and tilt) with a camera
  fixed on it, and a 7-dof arm (alternating z and y axes, like a Panda or an iiwa) with a wrist
  camera fixed off the chain and a tool link.
- mecanum_gripper_7dof.urdf: a 7-dof arm with a two-finger linkage gripper (Robotiq-like: the
  knuckle `finger_joint` drives, the inner finger mimics it by -1 so that the pad stays
  parallel; the right finger's joints mimic it off the chain). The hand and the fingers are
  drawn by meshes, binary STL boxes written beside it (meshes/gripper_*.stl, referred to
  relative to the URDF, as published robots' packages do): a trace packages them
  (docs/traces.md).
- telescope_lift.urdf: a lift and a telescoping arm of four collinear prismatic segments, the
  last three mimicking the first (one actuator in reality, Stretch-like), and a wrist yaw.
- omni_plate_6r.urdf: a base link with a fixed mounting plate, a bracket with a lidar, and a 6R
  arm on the plate (all fixed to the base before the first moving joint: the platform carries
  them).

wmm takes the chain base_link -> tip as the arm and carries the rest of the tree's mass
(docs/robot-format.md). Deterministic; run it again after changing a number.

    python3 tools/gen_example_urdfs.py
"""
import pathlib
import struct

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "examples" / "robots"


def inertial(mass, com, i):
    ixx, iyy, izz = i
    return (
        f'    <inertial>\n      <origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>\n'
        f'      <mass value="{mass}"/>\n'
        f'      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>\n'
        f"    </inertial>\n"
    )


def link(name, mass=None, com=(0, 0, 0), i=(0, 0, 0), visual=""):
    if mass is None:
        return f'  <link name="{name}"/>\n'
    return f'  <link name="{name}">\n{inertial(mass, com, i)}{visual}  </link>\n'


def mesh_visual(filename, xyz, material):
    return (f'    <visual>\n      <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>\n'
            f'      <geometry>\n        <mesh filename="{filename}"/>\n      </geometry>\n'
            f'      <material name="{material}"/>\n    </visual>\n')


def box_stl(path, size):
    """A binary STL of a box of `size` (m) centred on its origin: 12 triangles, outward
    normals."""
    hx, hy, hz = (s / 2 for s in size)
    corner = lambda i: ((hx if i & 1 else -hx), (hy if i & 2 else -hy), (hz if i & 4 else -hz))
    # Each face by its outward normal and its corners counter-clockwise seen from outside.
    faces = [((-1, 0, 0), (0, 4, 6, 2)), ((1, 0, 0), (1, 3, 7, 5)), ((0, -1, 0), (0, 1, 5, 4)),
             ((0, 1, 0), (2, 6, 7, 3)), ((0, 0, -1), (0, 2, 3, 1)), ((0, 0, 1), (4, 5, 7, 6))]
    data = bytearray(b"wmm example gripper mesh, tools/gen_example_urdfs.py".ljust(80, b" "))
    data += struct.pack("<I", 2 * len(faces))
    for n, (a, b, c, d) in faces:
        for tri in ((a, b, c), (a, c, d)):
            data += struct.pack("<3f", *n)
            for k in tri:
                data += struct.pack("<3f", *corner(k))
            data += struct.pack("<H", 0)
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(bytes(data))


def joint(name, kind, parent, child, xyz, rpy=(0, 0, 0), axis=None, limit=None, mimic=None):
    out = f'  <joint name="{name}" type="{kind}">\n'
    out += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    out += f'    <origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>\n'
    if axis:
        out += f'    <axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>\n'
    if limit:
        lo, hi, v, e = limit
        out += f'    <limit lower="{lo}" upper="{hi}" velocity="{v}" effort="{e}"/>\n'
    if mimic:
        of, m, o = mimic
        out += f'    <mimic joint="{of}" multiplier="{m}" offset="{o}"/>\n'
    out += "  </joint>\n"
    return out


def header(name, what):
    return (f'<?xml version="1.0"?>\n<!-- {what} Written by tools/gen_example_urdfs.py. -->\n'
            f'<robot name="{name}">\n')


def seven_dof(parent, first_offset, prefix="arm"):
    """A 7-dof arm (z, y, z, -y, z, -y, z axes) from `parent`; returns (text, last link)."""
    s = ""
    axes = [(0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1)]
    offsets = [first_offset, (0.0, 0.0, 0.1), (0.0, 0.0, 0.15), (0.0, 0.0, 0.15),
               (0.0, 0.0, 0.14), (0.0, 0.0, 0.14), (0.0, 0.0, 0.08)]
    masses = [2.5, 2.5, 2.0, 2.0, 1.5, 1.0, 0.5]
    limits = [(-2.8, 2.8, 1.5, 80), (-1.7, 1.7, 1.5, 80), (-2.8, 2.8, 1.7, 50), (-3.0, -0.1, 1.7, 50),
              (-2.8, 2.8, 2.5, 20), (-0.1, 3.6, 2.5, 20), (-2.8, 2.8, 2.5, 10)]
    for k in range(7):
        name = f"{prefix}_link{k + 1}"
        s += joint(f"{prefix}_joint{k + 1}", "revolute", parent, name, offsets[k], axis=axes[k],
                   limit=limits[k])
        m = masses[k]
        s += link(name, m, (0.0, 0.0, 0.05), (0.004 * m, 0.004 * m, 0.002 * m))
        parent = name
    return s, parent


def torso_7dof():
    s = header("torso_7dof", "A torso, a head branch and a 7-dof arm on a base with a plate and a bracket.")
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
    arm, last = seven_dof("torso", (0.12, 0.0, 0.45))
    s += arm
    s += joint("wrist_camera_joint", "fixed", "arm_link7", "wrist_camera", (0.0, 0.05, 0.02))
    s += link("wrist_camera", 0.15, (0.0, 0.0, 0.0), (0.0001, 0.0001, 0.0001))
    s += joint("tool_joint", "fixed", "arm_link7", "tool0", (0.0, 0.0, 0.12))
    s += link("tool0", 0.4, (0.0, 0.0, 0.02), (0.0005, 0.0005, 0.0003))
    s += "</robot>\n"
    (OUT / "torso_7dof.urdf").write_text(s)


def mecanum_gripper_7dof():
    s = header("mecanum_gripper_7dof", "A 7-dof arm with a two-finger linkage gripper.")
    s += '  <material name="gripper_grey"><color rgba="0.6 0.6 0.65 1"/></material>\n'
    s += '  <material name="pad_black"><color rgba="0.1 0.1 0.1 1"/></material>\n'
    box_stl(OUT / "meshes" / "gripper_hand.stl", (0.05, 0.1, 0.06))
    box_stl(OUT / "meshes" / "gripper_finger.stl", (0.012, 0.012, 0.02))
    box_stl(OUT / "meshes" / "gripper_pad.stl", (0.02, 0.006, 0.02))
    finger = lambda z: mesh_visual("meshes/gripper_finger.stl", (0.0, 0.0, z), "gripper_grey")
    s += link("base_link", 2.0, (0.0, 0.0, 0.03), (0.01, 0.01, 0.01))
    arm, last = seven_dof("base_link", (0.0, 0.0, 0.1))
    s += arm
    s += joint("hand_joint", "fixed", last, "hand", (0.0, 0.0, 0.1))
    s += link("hand", 0.6, (0.0, 0.0, 0.03), (0.001, 0.001, 0.0008),
              mesh_visual("meshes/gripper_hand.stl", (0.0, 0.0, 0.03), "gripper_grey"))
    # The linkage: each side's outer knuckle turns by the driven angle, its inner finger by
    # minus that angle, so the pad translates on an arc and stays parallel.
    grip = (0.0, 0.8, 2.0, 20.0)
    for side, y, sign in [("left", 0.03, 1), ("right", -0.03, -1)]:
        knuckle = "finger_joint" if side == "left" else "right_outer_knuckle_joint"
        s += joint(knuckle, "revolute", "hand", f"{side}_outer_knuckle", (0.0, y, 0.06),
                   axis=(sign, 0, 0), limit=grip,
                   mimic=None if side == "left" else ("finger_joint", 1.0, 0.0))
        s += link(f"{side}_outer_knuckle", 0.05, (0.0, 0.0, 0.02), (2e-5, 2e-5, 1e-5), finger(0.02))
        s += joint(f"{side}_outer_finger_joint", "fixed", f"{side}_outer_knuckle",
                   f"{side}_outer_finger", (0.0, 0.0, 0.04))
        s += link(f"{side}_outer_finger", 0.03, (0.0, 0.0, 0.01), (1e-5, 1e-5, 5e-6), finger(0.01))
        s += joint(f"{side}_inner_finger_joint", "revolute", f"{side}_outer_finger",
                   f"{side}_inner_finger", (0.0, 0.0, 0.02), axis=(sign, 0, 0),
                   limit=(-0.8, 0.0, 2.0, 20.0), mimic=("finger_joint", -1.0, 0.0))
        s += link(f"{side}_inner_finger", 0.03, (0.0, 0.0, 0.015), (1e-5, 1e-5, 5e-6),
                  finger(0.015))
        s += joint(f"{side}_pad_joint", "fixed", f"{side}_inner_finger", f"{side}_pad",
                   (0.0, -sign * 0.005, 0.03))
        s += link(f"{side}_pad", 0.01, (0.0, 0.0, 0.0), (1e-6, 1e-6, 1e-6),
                  mesh_visual("meshes/gripper_pad.stl", (0.0, 0.0, 0.0), "pad_black"))
    s += "</robot>\n"
    (OUT / "mecanum_gripper_7dof.urdf").write_text(s)


def telescope_lift():
    s = header("telescope_lift", "A lift and a telescoping arm of four mimic segments.")
    s += link("base_link", 5.0, (0.0, 0.0, 0.05), (0.05, 0.05, 0.08))
    s += joint("joint_mast", "fixed", "base_link", "link_mast", (-0.07, 0.13, 0.03))
    s += link("link_mast", 1.8, (0.0, 0.0, 0.55), (0.18, 0.18, 0.002))
    s += joint("joint_lift", "prismatic", "link_mast", "link_lift", (0.0, 0.0, 0.2),
               axis=(0, 0, 1), limit=(0.0, 1.1, 0.3, 100.0))
    s += link("link_lift", 1.2, (0.02, -0.05, 0.0), (0.004, 0.004, 0.004))
    parent = "link_lift"
    # Four nested segments along −y of the base, each 0 … 0.13 m out; l2, l1, l0 mimic l3.
    for k, name in enumerate(["l3", "l2", "l1", "l0"]):
        child = f"link_arm_{name}"
        origin = (0.0, -0.24, 0.0) if k == 0 else (0.0, 0.0, 0.0)
        s += joint(f"joint_arm_{name}", "prismatic", parent, child, origin, axis=(0, -1, 0),
                   limit=(0.0, 0.13, 0.3, 100.0),
                   mimic=None if k == 0 else ("joint_arm_l3", 1.0, 0.0))
        s += link(child, 0.25, (0.0, 0.1, 0.0), (0.001, 0.0002, 0.001))
        parent = child
    s += joint("joint_wrist_yaw", "revolute", "link_arm_l0", "link_wrist_yaw", (0.0, -0.05, -0.02),
               axis=(0, 0, -1), limit=(-1.75, 4.0, 1.5, 10.0))
    s += link("link_wrist_yaw", 0.1, (0.0, 0.0, -0.03), (5e-5, 5e-5, 5e-5))
    s += joint("joint_gripper", "fixed", "link_wrist_yaw", "link_gripper", (0.0, 0.0, -0.06))
    s += link("link_gripper", 0.2, (0.0, -0.05, 0.0), (1e-4, 1e-4, 1e-4))
    s += joint("joint_grasp_center", "fixed", "link_gripper", "link_grasp_center", (0.0, -0.15, -0.03))
    s += link("link_grasp_center")
    # A head on the mast (off the chain, its joints locked).
    s += joint("joint_head_pan", "revolute", "link_mast", "link_head_pan", (0.0, 0.0, 1.3),
               axis=(0, 0, 1), limit=(-4.0, 1.7, 1.0, 5.0))
    s += link("link_head_pan", 0.3, (0.0, 0.0, 0.02), (2e-4, 2e-4, 2e-4))
    s += joint("joint_head_tilt", "revolute", "link_head_pan", "link_head_tilt", (0.0, 0.0, 0.05),
               axis=(0, 1, 0), limit=(-1.5, 0.8, 1.0, 5.0))
    s += link("link_head_tilt", 0.2, (0.02, 0.0, 0.0), (1e-4, 1e-4, 1e-4))
    s += "</robot>\n"
    (OUT / "telescope_lift.urdf").write_text(s)


def omni_plate_6r():
    s = header("omni_plate_6r", "A 6R arm on a mounting plate, with a lidar bracket.")
    s += link("base_link", 6.0, (0.0, 0.0, 0.04), (0.08, 0.08, 0.15))
    s += joint("plate_joint", "fixed", "base_link", "mount_plate", (0.1, 0.0, 0.12))
    s += link("mount_plate", 2.0, (0.0, 0.0, 0.005), (0.01, 0.01, 0.02))
    s += joint("bracket_joint", "fixed", "base_link", "lidar_bracket", (-0.15, 0.0, 0.15))
    s += link("lidar_bracket", 0.4, (0.0, 0.0, 0.04), (0.0005, 0.0005, 0.0002))
    s += joint("lidar_joint", "fixed", "lidar_bracket", "lidar", (0.0, 0.0, 0.09))
    s += link("lidar", 0.8, (0.0, 0.0, 0.02), (0.0008, 0.0008, 0.0008))
    s += joint("arm_base_joint", "fixed", "mount_plate", "arm_base", (0.0, 0.0, 0.01))
    s += link("arm_base", 1.0, (0.0, 0.0, 0.03), (0.002, 0.002, 0.002))
    # A UR-like 6R: shoulder pan, shoulder lift, elbow, three wrist joints.
    chain = [
        ("shoulder_pan", (0.0, 0.0, 0.09), (0, 0, 0), (0, 0, 1), (-3.1, 3.1, 2.0, 150), 3.7, (0.0, 0.0, 0.0)),
        ("shoulder_lift", (0.0, 0.13, 0.0), (0, 1.5707963267948966, 0), (0, 1, 0), (-3.1, 3.1, 2.0, 150), 8.4, (0.0, 0.0, 0.21)),
        ("elbow", (0.0, -0.12, 0.42), (0, 0, 0), (0, 1, 0), (-2.9, 2.9, 3.0, 150), 2.3, (0.0, 0.0, 0.19)),
        ("wrist_1", (0.0, 0.0, 0.39), (0, 1.5707963267948966, 0), (0, 1, 0), (-3.1, 3.1, 3.0, 28), 1.2, (0.0, 0.09, 0.0)),
        ("wrist_2", (0.0, 0.09, 0.0), (0, 0, 0), (0, 0, 1), (-3.1, 3.1, 3.0, 28), 1.2, (0.0, 0.0, 0.09)),
        ("wrist_3", (0.0, 0.0, 0.09), (0, 0, 0), (0, 1, 0), (-3.1, 3.1, 3.0, 28), 0.2, (0.0, 0.06, 0.0)),
    ]
    parent = "arm_base"
    for name, xyz, rpy, axis, lim, m, com in chain:
        child = f"{name}_link"
        s += joint(f"{name}_joint", "revolute", parent, child, xyz, rpy=rpy, axis=axis, limit=lim)
        s += link(child, m, com, (0.01 * m, 0.01 * m, 0.005 * m))
        parent = child
    s += joint("tool_joint", "fixed", parent, "tool0", (0.0, 0.08, 0.0), rpy=(-1.5707963267948966, 0, 0))
    s += link("tool0", 0.3, (0.0, 0.0, 0.02), (3e-4, 3e-4, 2e-4))
    s += "</robot>\n"
    (OUT / "omni_plate_6r.urdf").write_text(s)


if __name__ == "__main__":
    torso_7dof()
    mecanum_gripper_7dof()
    telescope_lift()
    omni_plate_6r()
