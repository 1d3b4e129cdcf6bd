#!/usr/bin/env python3
"""Writes examples/inputs/joystick.csv: a recorded joystick for missions/teleop.wmm (paper §4.3).

60 s at 10 Hz: the operator pushes forward at 0.15 m/s while weaving left and right (a 12 s
period), pauses three times, and lets go at the end. Rerun to regenerate; the file is committed.
"""

import math
import pathlib

OUT = pathlib.Path(__file__).resolve().parent.parent / "examples" / "inputs" / "joystick.csv"


def stick(t):
    if t >= 57.0:
        return 0.0, 0.0
    # Two pauses: the operator lets the stick back to the centre for a second.
    if 14.0 <= t < 15.0 or 29.0 <= t < 30.0 or 44.0 <= t < 45.0:
        return 0.0, 0.0
    return 0.15, 0.08 * math.sin(2.0 * math.pi * t / 12.0)


def main():
    lines = ["# t_s, vx_mps, vy_mps: a recorded joystick, the operational velocity set-point it asks for"]
    for k in range(601):
        t = k / 10.0
        vx, vy = stick(t)
        lines.append(f"{t:.2f},{vx:.4f},{vy:.4f}")
    OUT.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
