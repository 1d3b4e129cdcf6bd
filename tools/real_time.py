#!/usr/bin/env python3
"""The real-time factor of every shipped mission, as `wmm run` prints it (mission time over the
wall-clock time of the whole run: controller, simulator, trace), the median of N runs, as a
Markdown table for docs/performance.md. With --against OLD_WMM, the same runs of another build
of `wmm`, interleaved run by run (so that both see the same load), and the ratio of medians.

    cargo build --release -p wmm-cli
    python3 tools/real_time.py [--runs 5] [--against /path/to/old/wmm]
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINE = re.compile(r"^real time: ([0-9.]+) s in ([0-9.]+) s, ([0-9]+)× real time$", re.M)


def wall(binary, mission, trace):
    """The mission time and the wall time of one run; the wall time measured here for a
    build that does not print it."""
    import time

    start = time.perf_counter()
    out = subprocess.run(
        [binary, "run", mission, "--trace", trace],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    elapsed = time.perf_counter() - start
    m = LINE.search(out.stderr)
    t_end = re.search(r"at ([0-9.]+) s after", out.stdout)
    if t_end is None:
        sys.exit(f"{binary} run {mission}: no result\n{out.stdout}{out.stderr}")
    return float(t_end.group(1)), (float(m.group(2)) if m else elapsed), elapsed


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--binary", default=os.path.join(ROOT, "target/release/wmm"))
    ap.add_argument("--against")
    args = ap.parse_args()
    missions = sorted(
        os.path.join("missions", f) for f in os.listdir(os.path.join(ROOT, "missions")) if f.endswith(".wmm")
    )
    trace = os.path.join(tempfile.mkdtemp(), "t.mcap")
    head = "| mission | mission time | wall (median, range) | real-time factor |"
    rule = "|---|---|---|---|"
    if args.against:
        head += " before: wall (median) | before: factor | speed-up |"
        rule += "---|---|---|"
    print(head)
    print(rule)
    for mission in missions:
        new, old = [], []
        t_end = 0.0
        for _ in range(args.runs):
            t_end, w, _ = wall(args.binary, mission, trace)
            new.append(w)
            if args.against:
                # The old build's wall time as measured from outside (process start to exit,
                # as the new build's own figure is not: compared with like).
                _, _, e = wall(args.against, mission, trace)
                _, _, e_new = wall(args.binary, mission, trace)
                old.append((e, e_new))
        med = statistics.median(new)
        row = f"| {mission} | {t_end:.2f} s | {med * 1e3:.0f} ms ({min(new) * 1e3:.0f}–{max(new) * 1e3:.0f}) | {t_end / med:.0f}× |"
        if args.against:
            before = statistics.median(e for e, _ in old)
            after = statistics.median(e for _, e in old)
            row += f" {before * 1e3:.0f} ms | {t_end / before:.0f}× | {before / after:.1f}× |"
        print(row, flush=True)


if __name__ == "__main__":
    main()
