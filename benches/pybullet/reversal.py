"""How far past a reversing velocity command a cf2x overshoots, in PyBullet and in our physics.

An evader turning about in a corner reverses its full-speed command every fraction of a second;
its flown speed then exceeds the command. This flies one drone from rest at (0, 0, 1), commanded
to +speed and -speed along y in turn, first in PyBullet (the loop of cf2x_rate.py, which checks
itself against data/pybullet first, with ground effect, drag and downwash), recording the flight in
the data/pybullet format, then flies that file's commands closed loop in ours (`physics fly
--mode pyb-gnd-drag-dw`), and prints the peak and RMS horizontal speed of each.

    python reversal.py [--physics target/release/physics] [--speed 0.65] [--half-periods 0.3,0.45,0.6,0.8,1.0] [--seconds 6]
"""

import argparse
import csv
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pybullet as p

import cf2x_rate

COLUMNS = "tick t drone x y z qx qy qz qw vx vy vz wx wy wz rpm0 rpm1 rpm2 rpm3 tvx tvy tvz".split()


def fly_pybullet(speed, half_period_s, seconds, out):
    """PyBullet's flight of the square wave, written to `out` in the data/pybullet format."""
    aviary = cf2x_rate.Aviary([np.array([0.0, 0.0, 1.0])], aero=True)
    rate = cf2x_rate.CONTROL_HZ
    with open(out, "w") as f:
        f.write(",".join(COLUMNS) + "\n")
        ticks = int(seconds * rate)
        for k in range(ticks + 1):
            sign = 1.0 if int(k / rate / half_period_s) % 2 == 0 else -1.0
            target = np.array([0.0, sign * speed, 0.0])
            _, spin = p.getBaseVelocity(aviary.drones[0], physicsClientId=aviary.client)
            state = [*aviary.pos[0], *aviary.quat[0], *aviary.vel[0], *spin]
            rpm = aviary.controllers[0].rpm(1.0 / rate, aviary.pos[0], aviary.quat[0], aviary.vel[0], target)
            f.write(",".join([str(k), "%.9g" % (k / rate), "0", *("%.9g" % v for v in [*state, *rpm, *target])]) + "\n")
            if k < ticks:
                aviary.apply(np.array([rpm]))
    aviary.close()


def speeds(path):
    """Peak and RMS horizontal speed (m/s) of a flight file."""
    with open(path) as f:
        horizontal = [math.hypot(float(r["vx"]), float(r["vy"])) for r in csv.DictReader(f)]
    return max(horizontal), math.sqrt(sum(v * v for v in horizontal) / len(horizontal))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--physics", default="target/release/physics", help="our physics binary")
    parser.add_argument("--speed", type=float, default=0.65, help="the command's speed, m/s (the fast evader's)")
    parser.add_argument("--half-periods", default="0.3,0.45,0.6,0.8,1.0", help="seconds between reversals")
    parser.add_argument("--seconds", type=float, default=6.0)
    args = parser.parse_args()
    worst = cf2x_rate.check()
    if not cf2x_rate.matches_reference(worst):
        sys.exit(f"the PyBullet loop does not reproduce data/pybullet: {worst}")
    print(f"| command ±{args.speed} m/s, reversed every | PyBullet peak (RMS) | ours peak (RMS) |")
    print("|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as work:
        for half in (float(h) for h in args.half_periods.split(",")):
            reference, ours = Path(work) / f"reference-{half}.csv", Path(work) / f"ours-{half}.csv"
            fly_pybullet(args.speed, half, args.seconds, reference)
            subprocess.run([args.physics, "fly", str(reference), "--mode", "pyb-gnd-drag-dw", "--out", str(ours)], check=True, capture_output=True)
            (pb_peak, pb_rms), (our_peak, our_rms) = speeds(reference), speeds(ours)
            print(f"| {half} s | {pb_peak:.2f} ({pb_rms:.2f}) m/s | {our_peak:.2f} ({our_rms:.2f}) m/s |")


if __name__ == "__main__":
    main()
