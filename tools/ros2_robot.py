#!/usr/bin/env python3
"""wmm's ROS 2 link against software nobody here wrote (issue 24): the `eclipse-zenoh` Python
package for the Zenoh session and `rosbags` for the ROS 2 messages (its CDR serialiser and its
RIHS01 type hashes, REP 2016), as rmw_zenoh puts them on the wire. CI runs both modes.

    python3 tools/ros2_robot.py robot tcp/127.0.0.1:7450 examples/robots/unicycle_2r.ron 0.01
        A ROS 2 robot (an ideal one: it integrates the commands it is given), listening at the
        locator: it publishes sensor_msgs/JointState on /joint_states and nav_msgs/Odometry on
        /odom (and a zero geometry_msgs/WrenchStamped on /wrench, before them), and steps one period (the last argument, s) for each complete command of
        wmm's — std_msgs/Float64MultiArray on /arm_controller/commands and
        geometry_msgs/Twist on /cmd_vel of one sequence number (rmw_zenoh's attachment, read
        with zenoh.ext). Then `wmm run MISSION --backend 'ros2://tcp/127.0.0.1:7450?clock=robot'`
        drives it. It checks that wmm's node, publishers and subscriptions are in the ROS 2
        graph (liveliness tokens with rosbags' type hashes), that every command decodes, and
        exits 0 when wmm has gone quiet with a zero twist as its last command.

    python3 tools/ros2_robot.py observe tcp/127.0.0.1:7451 examples/robots/unicycle_2r.ron
        Watches what `wmm sim serve MISSION --ros2 ros2://tcp/127.0.0.1:7451` publishes while
        a mission runs on it: decodes every JointState and Odometry with rosbags, checks the
        joint names, finite values and increasing stamps, and exits 0 after a quiet second.

The robot's joint names and home come from `wmm robot FILE --json`.
"""

import json
import math
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_typestore
from zenoh.ext import Int64, UInt8, z_deserialize

ROOT = pathlib.Path(__file__).resolve().parent.parent
WMM = ROOT / "target" / "release" / "wmm"
TS = get_typestore(Stores.ROS2_JAZZY)
DOMAIN = 0


def dds(msgtype):
    pkg, _, name = msgtype.split("/")
    return f"{pkg}::msg::dds_::{name}_"


def key(topic, msgtype):
    return f"{DOMAIN}/{topic}/{dds(msgtype)}/{TS.hash_rihs01(msgtype)}"


JOINT_STATE = "sensor_msgs/msg/JointState"
ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
ARRAY = "std_msgs/msg/Float64MultiArray"
WRENCH = "geometry_msgs/msg/WrenchStamped"


def session(locator, listen):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints" if listen else "connect/endpoints", json.dumps([locator]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def robot_description(robot_file):
    out = subprocess.run([str(WMM), "robot", robot_file, "--json"], check=True,
                         capture_output=True, text=True, cwd=ROOT).stdout
    return json.loads(out)


def joint_names(desc):
    """The JointState names of q's arm joints and wheel spins, with q's index (wmm's default
    mapping: the robot file's names)."""
    nm = len(desc["arm"]["joints"])
    names = [(k, j["name"]) for k, j in enumerate(desc["arm"]["joints"])]
    names += [(nm + 3 + k, w["name"]) for k, w in enumerate(desc["wheels"])]
    return names, nm


def stamp(t):
    sec = math.floor(t + 1e-12)
    return TS.types["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=int(round((t - sec) * 1e9)))


def fail(why):
    print(f"FAIL: {why}", flush=True)
    sys.exit(1)


def robot(locator, robot_file, period):
    desc = robot_description(robot_file)
    names, nm = joint_names(desc)
    home = desc["home"]
    q = list(home)
    arm_rates = [0.0] * nm
    twist_now = (0.0, 0.0, 0.0)
    s = session(locator, listen=True)
    js_pub = s.declare_publisher(key("joint_states", JOINT_STATE))
    od_pub = s.declare_publisher(key("odom", ODOMETRY))
    # The force sensor (wmm reads it when the robot file has one): an ideal robot touches
    # nothing, a zero wrench.
    wr_pub = s.declare_publisher(key("wrench", WRENCH))
    lock = threading.Condition()
    pending = {"arm": {}, "twist": {}}
    problems = []
    last = {"t": time.monotonic(), "twist": None, "commands": 0}

    def seq_of(sample):
        if sample.attachment is None:
            problems.append(f"{sample.key_expr}: no attachment")
            return None
        # rmw_zenoh's attachment: int64 sequence number, int64 timestamp, 16-byte GID.
        parts = z_deserialize(tuple[(Int64, Int64) + (UInt8,) * 16], sample.attachment)
        return int(parts[0])

    def on_arm(sample):
        m = TS.deserialize_cdr(bytes(sample.payload.to_bytes()), ARRAY)
        with lock:
            pending["arm"][seq_of(sample)] = list(m.data)
            lock.notify_all()

    def on_twist(sample):
        m = TS.deserialize_cdr(bytes(sample.payload.to_bytes()), TWIST)
        with lock:
            pending["twist"][seq_of(sample)] = (m.linear.x, m.linear.y, m.angular.z)
            last["twist"] = (m.linear.x, m.linear.y, m.angular.z)
            lock.notify_all()

    subs = [s.declare_subscriber(key("arm_controller/commands", ARRAY), on_arm),
            s.declare_subscriber(key("cmd_vel", TWIST), on_twist)]
    t = 0.0

    def publish():
        h = TS.types["std_msgs/msg/Header"](stamp=stamp(t), frame_id="")
        v3 = TS.types["geometry_msgs/msg/Vector3"]
        w = TS.types[WRENCH](
            header=TS.types["std_msgs/msg/Header"](stamp=stamp(t), frame_id="world"),
            wrench=TS.types["geometry_msgs/msg/Wrench"](force=v3(x=0.0, y=0.0, z=0.0),
                                                        torque=v3(x=0.0, y=0.0, z=0.0)))
        wr_pub.put(TS.serialize_cdr(w, WRENCH).tobytes())
        js = TS.types[JOINT_STATE](
            header=h, name=[n for _, n in names],
            position=np.array([q[k] for k, _ in names], dtype=np.float64),
            velocity=np.array([arm_rates[k] if k < nm else 0.0 for k, _ in names], dtype=np.float64),
            effort=np.array([], dtype=np.float64))
        js_pub.put(TS.serialize_cdr(js, JOINT_STATE).tobytes())
        x, y, th = q[nm], q[nm + 1], q[nm + 2]
        T = TS.types
        pose = T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2))),
            covariance=np.zeros(36))
        v = T["geometry_msgs/msg/Vector3"]
        tw = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T[TWIST](linear=v(x=twist_now[0], y=twist_now[1], z=0.0),
                           angular=v(x=0.0, y=0.0, z=twist_now[2])),
            covariance=np.zeros(36))
        od = T[ODOMETRY](header=T["std_msgs/msg/Header"](stamp=stamp(t), frame_id="odom"),
                         child_frame_id="base_link", pose=pose, twist=tw)
        od_pub.put(TS.serialize_cdr(od, ODOMETRY).tobytes())

    publish()
    print("ready", flush=True)
    checked_graph = False
    while True:
        with lock:
            ready = sorted(set(pending["arm"]) & set(pending["twist"]))
            if not ready:
                lock.wait(0.1)
                ready = sorted(set(pending["arm"]) & set(pending["twist"]))
            cmd = None
            if ready:
                k = ready[0]
                cmd = (pending["arm"].pop(k), pending["twist"].pop(k))
                for d in pending.values():
                    for old in [j for j in d if j is not None and j < k]:
                        del d[old]
        if cmd is None:
            if last["commands"] and time.monotonic() - last["t"] > 2.0:
                break
            if not last["commands"] and time.monotonic() - last["t"] > 60.0:
                fail("no command from wmm within 60 s")
            publish()
            continue
        if not checked_graph:
            check_graph(s)
            checked_graph = True
        arm, (vx, vy, w) = cmd
        if len(arm) != nm:
            fail(f"an arm command of {len(arm)} values for {nm} joints")
        # Integrate: the arm's joints, the platform's pose (its twist in its own frame).
        arm_rates = arm
        twist_now = (vx, vy, w)
        for k in range(nm):
            q[k] += arm[k] * period
        th = q[nm + 2] + 0.5 * w * period
        q[nm] += (vx * math.cos(th) - vy * math.sin(th)) * period
        q[nm + 1] += (vx * math.sin(th) + vy * math.cos(th)) * period
        q[nm + 2] += w * period
        t += period
        last["t"] = time.monotonic()
        last["commands"] += 1
        publish()
    for sub in subs:
        sub.undeclare()
    s.close()
    if problems:
        fail("; ".join(problems[:5]))
    if last["twist"] != (0.0, 0.0, 0.0):
        fail(f"the last twist was {last['twist']}, not a stop")
    print(f"robot: {last['commands']} commands stepped; last twist zero; "
          f"the arm at {[round(v, 4) for v in q[:nm]]}, the platform at "
          f"{[round(v, 4) for v in q[nm:nm + 3]]}", flush=True)


def check_graph(s):
    """wmm's node and entities in the ROS 2 graph, with rosbags' type hashes."""
    tokens = []
    for reply in s.liveliness().get(f"@ros2_lv/{DOMAIN}/**"):
        try:
            tokens.append(str(reply.ok.key_expr))
        except Exception:  # noqa: BLE001 (an error reply)
            pass
    want = [
        ("NN", "wmm", None),
        ("MP", "%cmd_vel", TWIST),
        ("MP", "%arm_controller%commands", ARRAY),
        ("MS", "%joint_states", JOINT_STATE),
        ("MS", "%odom", ODOMETRY),
    ]
    for kind, name, msgtype in want:
        found = [t for t in tokens if f"/{kind}/" in t and (
            t.endswith(f"/{name}") if msgtype is None else
            f"/wmm/{name}/{dds(msgtype)}/{TS.hash_rihs01(msgtype)}/" in t)]
        if not found:
            fail(f"no {kind} token for {name} among {tokens}")
    print(f"graph: wmm's node and its 4 entities found among {len(tokens)} tokens", flush=True)


def observe(locator, robot_file):
    desc = robot_description(robot_file)
    names, _ = joint_names(desc)
    s = session(locator, listen=False)
    seen = {"js": 0, "od": 0, "last_js": -1.0, "last": time.monotonic()}
    problems = []

    def on_js(sample):
        m = TS.deserialize_cdr(bytes(sample.payload.to_bytes()), JOINT_STATE)
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        if list(m.name) != [n for _, n in names]:
            problems.append(f"joint names {list(m.name)}")
        if not (np.all(np.isfinite(m.position)) and np.all(np.isfinite(m.velocity))):
            problems.append(f"non-finite joint state at {t}")
        if t < seen["last_js"]:
            problems.append(f"stamp {t} after {seen['last_js']}")
        seen["last_js"] = t
        seen["js"] += 1
        seen["last"] = time.monotonic()

    def on_od(sample):
        m = TS.deserialize_cdr(bytes(sample.payload.to_bytes()), ODOMETRY)
        if m.header.frame_id != "odom" or not math.isfinite(m.pose.pose.position.x):
            problems.append(f"odometry {m.header.frame_id} {m.pose.pose.position.x}")
        seen["od"] += 1

    subs = [s.declare_subscriber(key("joint_states", JOINT_STATE), on_js),
            s.declare_subscriber(key("odom", ODOMETRY), on_od)]
    print("ready", flush=True)
    start = time.monotonic()
    while time.monotonic() - start < 120:
        time.sleep(0.1)
        if seen["js"] > 100 and time.monotonic() - seen["last"] > 1.0:
            break
    for sub in subs:
        sub.undeclare()
    s.close()
    if problems:
        fail("; ".join(problems[:5]))
    if seen["js"] < 100 or seen["od"] < 100:
        fail(f"only {seen['js']} JointState and {seen['od']} Odometry messages")
    print(f"observer: {seen['js']} JointState, {seen['od']} Odometry decoded by rosbags; "
          f"the last stamped {seen['last_js']:.3f} s", flush=True)


def main():
    if len(sys.argv) < 4 or sys.argv[1] not in ("robot", "observe"):
        sys.exit(__doc__)
    if sys.argv[1] == "robot":
        robot(sys.argv[2], sys.argv[3], float(sys.argv[4]) if len(sys.argv) > 4 else 0.01)
    else:
        observe(sys.argv[2], sys.argv[3])


if __name__ == "__main__":
    main()
