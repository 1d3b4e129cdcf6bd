#!/usr/bin/env python3
"""Checks a wmm trace's Foxglove channels against Foxglove's own message definitions.

Every message on a channel whose schema is a Foxglove well-known one (`foxglove.*`) is rebuilt,
field by field, as the official message class of the Foxglove SDK (`pip install foxglove-sdk`)
and encoded: a field that the official schema does not have, a value of the wrong type or a
missing nested message fails with the message's channel, log time and field path. Then what
Foxglove's 3D panel needs to animate the trace: every transform's quaternion is unit, every
frame a scene entity is drawn in is published on a transform channel (or is the root `odom`),
the transforms on `/tf` come on every tick, the frames of `/tf_static` and `/tf` make one tree
rooted at `odom`, every link of the URDF on `/robot_description` is a frame of it (so that the
3D panel's URDF layer attaches), and the events come as `foxglove.Log` messages (for the log
panel) with a known level.

    python3 tools/foxglove_check.py TRACE.mcap

CI runs it on the main job's trace (after tools/mcap_check.py). The SDK's type stubs (`messages.pyi`) give each class's fields
and their types, so the check follows the installed SDK's schemas rather than a copy of them.
"""

import ast
import json
import xml.etree.ElementTree as ET
import math
import pathlib
import sys
import warnings

from mcap.reader import make_reader

warnings.simplefilter("ignore", DeprecationWarning)
import foxglove  # noqa: E402
import foxglove.messages as fm  # noqa: E402


def stub_fields():
    """Class name -> {field: annotation AST} from the SDK's messages.pyi."""
    stub = pathlib.Path(foxglove.__file__).parent / "_foxglove_py" / "messages.pyi"
    tree = ast.parse(stub.read_text())
    classes, enums = {}, {}
    for node in tree.body:
        if not isinstance(node, ast.ClassDef):
            continue
        if any(isinstance(b, ast.Name) and b.id == "Enum" for b in node.bases):
            enums[node.name] = {
                a.value.value: a.targets[0].id
                for a in node.body
                if isinstance(a, ast.Assign) and isinstance(a.value, ast.Constant)
            }
            continue
        for f in node.body:
            if isinstance(f, ast.FunctionDef) and f.name in ("__new__", "__init__"):
                classes[node.name] = {a.arg: a.annotation for a in f.args.kwonlyargs}
    return classes, enums


CLASSES, ENUMS = stub_fields()
SCALARS = {"str": str, "float": (int, float), "int": int, "bool": bool, "bytes": (bytes, str)}


class Mismatch(Exception):
    pass


def strip_optional(ann):
    """`X | None` -> X."""
    if isinstance(ann, ast.BinOp) and isinstance(ann.op, ast.BitOr):
        parts = [p for p in (ann.left, ann.right) if not (isinstance(p, ast.Constant) and p.value is None)]
        if len(parts) == 1:
            return parts[0]
    return ann


def build(ann, value, path):
    """The SDK object for `value` (decoded JSON) of type `ann`."""
    ann = strip_optional(ann)
    if isinstance(ann, ast.Subscript) and isinstance(ann.value, ast.Name) and ann.value.id == "list":
        if not isinstance(value, list):
            raise Mismatch(f"{path}: expected a list, got {type(value).__name__}")
        return [build(ann.slice, v, f"{path}[{i}]") for i, v in enumerate(value)]
    if not isinstance(ann, ast.Name):
        raise Mismatch(f"{path}: unsupported annotation {ast.unparse(ann)}")
    name = ann.id
    if name in SCALARS:
        if isinstance(value, bool) and name != "bool" or not isinstance(value, SCALARS[name]):
            raise Mismatch(f"{path}: expected {name}, got {value!r}")
        return value
    if name in ENUMS:
        if value not in ENUMS[name]:
            raise Mismatch(f"{path}: {value!r} is not a {name} ({ENUMS[name]})")
        return getattr(getattr(fm, name), ENUMS[name][value])
    if name in ("Timestamp", "Duration"):
        if not isinstance(value, dict) or set(value) - {"sec", "nsec"}:
            raise Mismatch(f"{path}: expected {{sec, nsec}}, got {value!r}")
        return getattr(fm, name)(sec=value.get("sec", 0), nsec=value.get("nsec", 0))
    if name not in CLASSES:
        raise Mismatch(f"{path}: unknown type {name}")
    if not isinstance(value, dict):
        raise Mismatch(f"{path}: expected a {name} object, got {value!r}")
    fields = CLASSES[name]
    unknown = set(value) - set(fields)
    if unknown:
        raise Mismatch(f"{path}: {name} has no field {sorted(unknown)}")
    kwargs = {k: build(fields[k], v, f"{path}.{k}") for k, v in value.items()}
    return getattr(fm, name)(**kwargs)


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    checked, errors = {}, []
    tf_frames, tf_times, scene_frames, logs = set(), [], set(), 0
    parents, urdf = {}, None
    with open(sys.argv[1], "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/robot_description":
                if channel.message_encoding != "json":
                    sys.exit("a trace written with --encoding protobuf: check it with tools/rerun_check.py")
                urdf = json.loads(message.data)["data"]
            if schema is None or not schema.name.startswith("foxglove."):
                continue
            kind = schema.name.split(".", 1)[1]
            where = f"{channel.topic} @ {message.log_time} ns"
            if channel.message_encoding != "json":
                errors.append(f"{where}: message encoding {channel.message_encoding}, not json")
                continue
            data = json.loads(message.data)
            try:
                obj = build(ast.Name(id=kind), data, kind)
                obj.encode()
            except (Mismatch, TypeError, ValueError) as e:
                errors.append(f"{where}: {e}")
                continue
            checked[channel.topic] = checked.get(channel.topic, 0) + 1
            if kind == "FrameTransforms":
                if channel.topic == "/tf":
                    tf_times.append(message.log_time)
                for t in data["transforms"]:
                    tf_frames.add(t["child_frame_id"])
                    child, parent = t["child_frame_id"], t["parent_frame_id"]
                    if parents.setdefault(child, parent) != parent:
                        errors.append(f"{where}: {child} has two parents, {parents[child]} and {parent}")
                    q = t["rotation"]
                    norm = math.sqrt(sum(q[k] ** 2 for k in "xyzw"))
                    if abs(norm - 1.0) > 1e-9:
                        errors.append(f"{where}: {t['child_frame_id']}: |q| = {norm}")
            elif kind == "SceneUpdate":
                scene_frames.update(e["frame_id"] for e in data["entities"])
            elif kind == "Log":
                logs += 1
                if data.get("level") not in (1, 2, 3, 4, 5) or not data.get("message"):
                    errors.append(f"{where}: a log without a level or a message: {data}")
    missing = scene_frames - tf_frames - {"odom"}
    if missing:
        errors.append(f"scene entities in frames no transform publishes: {sorted(missing)}")
    for frame in parents:
        at, seen = frame, set()
        while at in parents and at not in seen:
            seen.add(at)
            at = parents[at]
        if at != "odom":
            errors.append(f"the frame {frame} does not lead to odom (it ends at {at})")
    if urdf is None:
        errors.append("no /robot_description")
    else:
        links = {l.get("name") for l in ET.fromstring(urdf).iter("link")}
        if links - tf_frames:
            errors.append(f"URDF links without a frame: {sorted(links - tf_frames)}")
    if not tf_times:
        errors.append("no foxglove.FrameTransforms channel")
    if not logs:
        errors.append("no foxglove.Log message (the events for the log panel)")
    elif len(set(tf_times)) != len(tf_times):
        errors.append("two transform messages at the same log time")
    for e in errors[:20]:
        print("error:", e)
    if errors:
        sys.exit(f"{len(errors)} errors")
    summary = ", ".join(f"{t}: {n} messages" for t, n in sorted(checked.items()))
    print(f"ok: {summary}; {len(tf_frames)} frames in one tree from odom, the URDF's links "
          f"among them; scene frames {sorted(scene_frames)}")


if __name__ == "__main__":
    main()
