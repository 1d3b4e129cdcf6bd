#!/usr/bin/env python3
"""Reads a wmm trace with the independent Python `mcap` reader (pip install mcap), lists its
channels, message counts and metadata, and checks what a finished run must hold.

    python3 tools/mcap_check.py hello.mcap --expect-end success --target 1.2 0.8 --tol 0.001

Exits non-zero when a check fails. Not needed by `cargo test`; CI runs it on the trace of the
README's main command.
"""
import argparse
import math
import sys

from mcap.reader import make_reader
from wmm_mcap import Decoder


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("trace")
    ap.add_argument("--expect-end", choices=["success", "failure", "timed_out", "interrupted"])
    ap.add_argument(
        "--target",
        nargs="+",
        type=float,
        metavar="C",
        help="the position the run must end at: X Y (planar) or X Y Z (3D spaces)",
    )
    ap.add_argument("--tol", type=float, default=1e-3, help="metres")
    args = ap.parse_args()

    with open(args.trace, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            print("error: the trace has no summary section (unfinished file?)")
            return 1
        counts = summary.statistics.channel_message_counts
        print(f"{args.trace}: {summary.statistics.message_count} messages")
        for ch in sorted(summary.channels.values(), key=lambda c: c.topic):
            schema = summary.schemas[ch.schema_id]
            print(f"  {ch.topic:<14} {ch.message_encoding} {schema.name:<10} {counts.get(ch.id, 0)} messages")
        run = None
        for m in reader.iter_metadata():
            print(f"  metadata {m.name}: {', '.join(sorted(m.metadata))}")
            if m.name == "wmm.run":
                run = dict(m.metadata)

        last_state, last_plot, events, prev_t = None, None, [], -1.0
        states = plots = 0
        decode = Decoder()
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            # wmm's own channels decoded: JSON, or Protobuf by the schema the trace carries
            # (the default encoding; `/wmm/events` is JSON in both).
            body = decode(schema, channel, message) if channel.topic.startswith("/wmm/") else None
            if message.log_time / 1e9 + 1e-12 < prev_t:
                print("error: messages are not in time order")
                return 1
            prev_t = message.log_time / 1e9
            if channel.topic == "/wmm/state":
                last_state = body
                states += 1
            elif channel.topic == "/wmm/plot":
                last_plot = body
                plots += 1
            elif channel.topic == "/wmm/events":
                events.append(body)

    failures = []
    topics = {c.topic for c in summary.channels.values()}
    for topic in ("/wmm/state", "/wmm/events"):
        if topic not in topics:
            failures.append(f"no channel {topic}")
    if last_state is None or not events:
        failures.append("no state or no event messages")
    # `/wmm/plot` (where the trace has it): a message per tick, its numbers the state's by name.
    if last_plot is not None and last_state is not None:
        if plots != states:
            failures.append(f"{plots} /wmm/plot messages for {states} states")
        names = ["x", "y", "z"][: min(3, len(last_state["xi"]))]
        by_name = [last_plot["t"]] + [last_plot["tool"][n] for n in names]
        if by_name != [last_state["t"]] + last_state["xi"][: len(names)]:
            failures.append(f"the last plot's t and tool {by_name} are not the last state's")
        print(f"  /wmm/plot: {plots} messages, the last one's tool {by_name[1:]} as the state's")
    if args.expect_end and events:
        end = events[-1]
        if end.get("event") != "ended" or end.get("outcome") != args.expect_end:
            failures.append(f"last event is {end}, expected ended/{args.expect_end}")
    if args.target and last_state is not None:
        if len(args.target) not in (2, 3) or len(last_state["xi"]) < len(args.target):
            print(f"  --target takes 2 or 3 coordinates of the trace's {len(last_state['xi'])}")
            return 1
        err = math.dist(last_state["xi"][: len(args.target)], args.target)
        print(f"  final end-effector {last_state['xi']}, {err * 1e3:.3f} mm from the target")
        if err > args.tol:
            failures.append(f"final error {err} m above {args.tol} m")
    # A run that ended with a result records how long it took (an interrupted one does not).
    if args.expect_end and args.expect_end != "interrupted":
        if run is None:
            failures.append("no wmm.run metadata record")
        else:
            mission_s, wall_s = float(run["mission_s"]), float(run["wall_s"])
            factor = float(run["real_time_factor"])
            print(f"  real time: {mission_s:.3f} s in {wall_s:.3f} s, {factor:.0f}x real time")
            if last_state is not None and abs(mission_s - last_state["t"]) > 1e-6:
                failures.append(f"wmm.run mission_s {mission_s} against the last tick {last_state['t']}")
            if not (wall_s > 0 and abs(factor - mission_s / wall_s) <= 1e-3 * factor + 1e-3):
                failures.append(f"wmm.run {run} is not consistent")
    for f in failures:
        print(f"error: {f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
