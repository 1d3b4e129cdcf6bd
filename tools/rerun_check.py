#!/usr/bin/env python3
"""Loads a wmm trace written with `--encoding protobuf` in Rerun's own MCAP reader and checks
what Rerun makes of it.

    python3 tools/rerun_check.py TRACE.mcap [--meshes N]

Rerun (`pip install rerun-sdk`, its `rerun.chunk.McapReader`, the reader behind
`rerun mcap convert` and the viewer) decodes the trace with its own decoders. The check wants:
the TF tree as Rerun's `Transform3D` rows, every link of the URDF on `/robot_description` a
child frame in one tree from `odom`, a `/tf` row for each moving frame at every tick, and the
tool, composed through Rerun's last transforms, where `/wmm/state` says the end-effector is
(to 1e-4 m: Rerun keeps transforms in 32-bit floats); the URDF's geometry as Rerun entities;
the events as `TextLog`; the joint states as scalars; every mesh the trace packaged (a
`file://` URL in the URDF, docs/traces.md) loaded by Rerun as that link's `Asset3D`, the very
bytes of the file (`--meshes N`: and N of them). `/wmm/state` is read by tools/wmm_mcap.py
(`pip install mcap-protobuf-support`). CI runs it on shipped missions' traces.
"""

import math
import pathlib
import sys
import urllib.parse
import xml.etree.ElementTree as ET

import numpy as np
import rerun.chunk as rc
from mcap.reader import make_reader
from wmm_mcap import Decoder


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
    args = sys.argv[1:]
    expect_meshes = None
    if len(args) == 3 and args[1] == "--meshes":
        expect_meshes = int(args[2])
        args = args[:1]
    if len(args) != 1:
        sys.exit(__doc__)
    path = args[0]
    errors = []
    # What wmm wrote, read with the mcap package: the URDF (ROS 2 CDR string), the last state.
    urdf, last_state, ticks = None, None, 0
    with open(path, "rb") as f:
        reader = make_reader(f)
        attached = {a.name: a.data for a in reader.iter_attachments()}
        decode = Decoder()
        for schema, channel, message in reader.iter_messages():
            if channel.topic == "/robot_description":
                if channel.message_encoding != "cdr":
                    sys.exit(f"/robot_description is {channel.message_encoding}: write the trace with --encoding protobuf")
                n = int.from_bytes(message.data[4:8], "little")
                urdf = message.data[8 : 8 + n - 1].decode()
            elif channel.topic == "/wmm/state":
                last_state = decode(schema, channel, message)
                ticks += 1
    if urdf is None or last_state is None:
        sys.exit("no /robot_description or no /wmm/state")
    links = {l.get("name") for l in ET.fromstring(urdf).iter("link")}

    # What Rerun made of it.
    parents, last, tf_rows, entities, logs, scalars = {}, {}, 0, set(), 0, 0
    assets = {}
    for chunk in rc.McapReader(path).stream():
        entities.add(chunk.entity_path)
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "Asset3D:blob" in names:
            blob = batch.column("Asset3D:blob").to_pylist()[0]
            assets[chunk.entity_path] = bytes(blob[0]) if blob else b""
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
    # Every mesh the trace packaged (a file:// URL): Rerun loaded that very file as the link's
    # visual.
    root = ET.fromstring(urdf)
    meshes = 0
    for link in root.iter("link"):
        for k, visual in enumerate(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None or not mesh.get("filename", "").startswith("file://"):
                continue
            meshes += 1
            file = urllib.parse.unquote(mesh.get("filename")[len("file://"):])
            entity = f"/{root.get('name')}/visual_geometries/{link.get('name')}/visual_{k}"
            if entity not in assets:
                errors.append(f"Rerun has no mesh for {entity} ({file})")
            elif assets[entity] != pathlib.Path(file).read_bytes():
                errors.append(f"Rerun's mesh for {entity} is not the bytes of {file}")
            elif attached.get(mesh.get("filename")) != assets[entity]:
                errors.append(f"Rerun's mesh for {entity} is not the trace's attachment {mesh.get('filename')}")
    if expect_meshes is not None and meshes != expect_meshes:
        errors.append(f"{meshes} packaged meshes in the URDF, {expect_meshes} expected")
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
        f"{len(geometry)} URDF geometry entities ({meshes} meshes from the trace's assets, "
        f"byte for byte), {logs} log lines, {scalars} joint-state rows"
    )


if __name__ == "__main__":
    main()
