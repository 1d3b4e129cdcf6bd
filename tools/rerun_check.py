#!/usr/bin/env python3
"""Loads a wmm trace written with `--encoding protobuf` in Rerun's own MCAP reader and checks
what Rerun makes of it.

    python3 tools/rerun_check.py TRACE.mcap

Rerun (`pip install rerun-sdk`, its `rerun.chunk.McapReader`, the reader behind
`rerun mcap convert` and the viewer) decodes the trace with its own decoders. The check wants:
the TF tree as Rerun's `Transform3D` rows, every link of the URDF on `/robot_description` a
child frame in one tree from `odom`, a `/tf` row for each moving frame at every tick, and the
tool, composed through Rerun's last transforms, where `/wmm/state` says the end-effector is
(to 1e-4 m: Rerun keeps transforms in 32-bit floats); the URDF's geometry as Rerun entities;
the events as `TextLog`; the joint states as scalars. CI runs it on a shipped mission's trace.
"""

import json
import math
import sys
import xml.etree.ElementTree as ET

import numpy as np
import rerun.chunk as rc
from mcap.reader import make_reader


def quat_rotate(q, v):
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    path = sys.argv[1]
    errors = []
    # What wmm wrote, read with the mcap package: the URDF (ROS 2 CDR string), the last state.
    urdf, last_state, ticks = None, None, 0
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/robot_description":
                if channel.message_encoding != "cdr":
                    sys.exit(f"/robot_description is {channel.message_encoding}: write the trace with --encoding protobuf")
                n = int.from_bytes(message.data[4:8], "little")
                urdf = message.data[8 : 8 + n - 1].decode()
            elif channel.topic == "/wmm/state":
                last_state = json.loads(message.data)
                ticks += 1
    if urdf is None or last_state is None:
        sys.exit("no /robot_description or no /wmm/state")
    links = {l.get("name") for l in ET.fromstring(urdf).iter("link")}

    # What Rerun made of it.
    parents, last, tf_rows, entities, logs, scalars = {}, {}, 0, set(), 0, 0
    for chunk in rc.McapReader(path).stream():
        entities.add(chunk.entity_path)
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "TextLog:text" in names:
            logs += chunk.num_rows
        if any(n.startswith("Scalars:") for n in names):
            scalars += chunk.num_rows
        if "Transform3D:child_frame" not in names:
            continue
        if "message_log_time" in names:
            times = batch.column("message_log_time").cast("int64").to_pylist()
        else:
            times = [0] * batch.num_rows
        cols = [batch.column(f"Transform3D:{c}").to_pylist() for c in ("child_frame", "parent_frame", "translation", "quaternion")]
        for t, child, parent, tr, q in zip(times, *cols):
            child, parent, tr, q = child[0], parent[0], tr[0], q[0]
            if chunk.entity_path == "/tf":
                tf_rows += 1
            if parents.setdefault(child, parent) != parent:
                errors.append(f"{child} has two parents in Rerun: {parents[child]} and {parent}")
            if child not in last or last[child][0] <= t:
                last[child] = (t, parent, tr, q)
    missing = links - set(parents)
    if missing:
        errors.append(f"URDF links Rerun has no transform for: {sorted(missing)}")
    for frame in parents:
        at, seen = frame, set()
        while at in parents and at not in seen:
            seen.add(at)
            at = parents[at]
        if at != "odom":
            errors.append(f"{frame} does not lead to odom in Rerun's tree (it ends at {at})")
    moving = tf_rows / max(ticks, 1)
    if tf_rows % max(ticks, 1) != 0 or moving < 2:
        errors.append(f"{tf_rows} /tf rows for {ticks} ticks: not every moving frame at every tick")
    # The tool through Rerun's last transforms.
    pos, rot, at = np.zeros(3), (0.0, 0.0, 0.0, 1.0), "tool"
    while at != "odom" and at in last:
        _, parent, tr, q = last[at]
        pos = quat_rotate(q, pos) + np.asarray(tr)
        rot = quat_mul(q, rot)
        at = parent
    xi = last_state["xi"]
    err = math.dist(pos[: min(3, len(xi))], xi[:3])
    if at != "odom" or err > 1e-4:
        errors.append(f"the tool through Rerun's tree at {pos.tolist()}, the state says {xi[:3]}: {err:.2e} m")
    geometry = [e for e in entities if "visual_geometries" in e or "collision_geometries" in e]
    if not geometry:
        errors.append("Rerun drew no geometry from the URDF")
    if not logs:
        errors.append("no TextLog rows: the events did not reach Rerun's log")
    if not scalars:
        errors.append("no scalars: the joint states did not reach Rerun")
    for e in errors[:20]:
        print("error:", e)
    if errors:
        sys.exit(f"{len(errors)} errors")
    print(
        f"ok: Rerun decoded {len(parents)} frames in one tree from odom (the URDF's {len(links)} links "
        f"among them), {tf_rows} /tf rows for {ticks} ticks, the tool {err:.1e} m from the state, "
        f"{len(geometry)} URDF geometry entities, {logs} log lines, {scalars} joint-state rows"
    )


if __name__ == "__main__":
    main()
