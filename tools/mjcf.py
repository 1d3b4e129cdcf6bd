#!/usr/bin/env python3
"""Writes the MJCF (MuJoCo's model format) of a wmm robot's arm, from the model wmm itself
makes of the robot file (`wmm robot FILE --json`): each arm joint's placement in its parent
link, its axis, each link's mass, centre of mass and inertia about it (a full tensor), the tool
point as a site with a small sphere that is the only thing that touches anything.

The arm is mounted where its base is when the platform stands at `--platform X,Y,THETA`
(the platform itself is not modelled: MuJoCo has no rolling constraint for wheels; the
comparison in tools/mujoco_compare.py damps wmm's platform to near rest instead). A board can
be added (`--board` with the scene's first surface, from sim_accuracy's scenario): a static box
whose face is the board's plane, with the contact's stiffness and damping given per unit
effective mass (MuJoCo's negative `solref`), so that its force per metre is the board's.

    python3 tools/mjcf.py examples/robots/omni_mecanum_6r.ron > arm.xml

Used by tools/mujoco_compare.py; needs the `wmm` binary (target/release/wmm).
"""

import json
import math
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
WMM = ROOT / "target" / "release" / "wmm"

# The tool's sphere, m: small against every distance of the comparison.
TOOL_RADIUS = 0.001


def robot_json(robot):
    out = subprocess.run(
        [str(WMM), "robot", str(robot), "--json"], check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out)


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def planar(x, y, theta):
    c, s = math.cos(theta), math.sin(theta)
    return [[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1]]


def quat(t):
    """The unit quaternion (w, x, y, z) of a 4x4 transform's rotation."""
    m = [row[:3] for row in t[:3]]
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = 2 * math.sqrt(tr + 1)
        q = (0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s)
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = 2 * math.sqrt(1 + m[0][0] - m[1][1] - m[2][2])
        q = ((m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s)
    elif m[1][1] > m[2][2]:
        s = 2 * math.sqrt(1 + m[1][1] - m[0][0] - m[2][2])
        q = ((m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s)
    else:
        s = 2 * math.sqrt(1 + m[2][2] - m[0][0] - m[1][1])
        q = ((m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s)
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n for x in q)


def fmt(values):
    return " ".join(repr(float(v)) for v in values)


def frame(t):
    return f'pos="{fmt(row[3] for row in t[:3])}" quat="{fmt(quat(t))}"'


def mjcf(model, platform=(0.0, 0.0, 0.0), board=None, m_eff=None, timestep=0.001,
         integrator="RK4"):
    """The MJCF text. `board`: the scenario's board (point, normal (-x only), width, height,
    stiffness N/m, damping N·s/m, friction); `m_eff`: the tool's effective mass along the
    normal, kg, that turns them into MuJoCo's per-unit-mass stiffness and damping."""
    arm = model["arm"]
    base = matmul(planar(*platform), arm["mount"])
    lines = [
        f'<mujoco model="{model["name"]}_arm">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{timestep!r}" integrator="{integrator}" gravity="0 0 -9.81"'
        ' cone="elliptic"/>',
        "  <worldbody>",
        f'    <body name="base" {frame(base)}>',
    ]
    indent = "      "
    closes = []
    for k, j in enumerate(arm["joints"]):
        if j["mimic"] is not None or j["type"] != "revolute":
            raise SystemExit(f"joint {j['name']}: only independent revolute joints are written")
        link = j["link"]
        i = link["inertia"]
        lines.append(f'{indent}<body name="{j["name"]}_link" {frame(j["placement"])}>')
        lines.append(f'{indent}  <joint name="{j["name"]}" type="hinge" axis="{fmt(j["axis"])}"/>')
        mass = max(link["mass"], 1e-9)
        full = (i[0][0], i[1][1], i[2][2], i[0][1], i[0][2], i[1][2])
        if max(full) <= 0:
            full = (1e-9, 1e-9, 1e-9, 0, 0, 0)
        lines.append(
            f'{indent}  <inertial pos="{fmt(link["com"])}" mass="{mass!r}" fullinertia="{fmt(full)}"/>'
        )
        closes.append(f"{indent}</body>")
        indent += "  "
    tool = arm["tool"]
    lines.append(f'{indent}<site name="tool" {frame(tool)}/>')
    lines.append(
        f'{indent}<geom name="tool" type="sphere" size="{TOOL_RADIUS!r}" '
        f'pos="{fmt(row[3] for row in tool[:3])}" mass="0" contype="1" conaffinity="1"/>'
    )
    lines.extend(reversed(closes))
    lines.append("    </body>")
    if board is not None:
        if [round(x, 9) for x in board["normal"]] != [-1.0, 0.0, 0.0]:
            raise SystemExit("the board must face -x")
        px, py, pz = board["point"]
        half = (0.05, 0.5 * board["width"], 0.5 * board["height"])
        # The face at the board's plane plus the sphere's radius: the sphere touches when the
        # tool point reaches the plane, as wmm's board does.
        centre = (px + TOOL_RADIUS + half[0], py, pz)
        k, b = board["stiffness"] / m_eff, board["damping"] / m_eff
        lines.append(
            f'    <geom name="board" type="box" size="{fmt(half)}" pos="{fmt(centre)}" '
            f'contype="1" conaffinity="1" friction="{board["friction"]!r} 0.005 0.0001" '
            f'solref="{-k!r} {-b!r}" solimp="0.99 0.99 0.001 0.5 2" condim="3"/>'
        )
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def main():
    args = sys.argv[1:]
    if not args:
        raise SystemExit(__doc__)
    platform = (0.0, 0.0, 0.0)
    if "--platform" in args:
        k = args.index("--platform")
        platform = tuple(float(x) for x in args[k + 1].split(","))
        del args[k : k + 2]
    sys.stdout.write(mjcf(robot_json(args[0]), platform))


if __name__ == "__main__":
    main()
