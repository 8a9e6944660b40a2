"""Command-line interface of wheelleg.

``wheelleg demo`` is the README's main job.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

from wheelleg._native import FiveBar


def _demo_kinematics() -> int:
    """Leg length across the thigh range, with the VMC torques that hold the body."""
    leg = FiveBar()
    body_half_weight_n = 2.839 * 9.81 / 2
    print("Five-bar leg of the seed robot: symmetric thigh angle a below AE -> virtual leg")
    print(f"{'a (rad)':>8} {'L0 (m)':>8} {'phi0 (rad)':>10} {'T1 (N m)':>9} {'T4 (N m)':>9}")
    for i in range(8):
        a = 0.10472 + i * (1.45 - 0.10472) / 7
        pose = leg.forward(math.pi - a, a)
        t1, t4 = leg.joint_torques(math.pi - a, a, body_half_weight_n, 0.0)
        print(f"{a:8.3f} {pose.l0:8.4f} {pose.phi0:10.4f} {t1:9.3f} {t4:9.3f}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="wheelleg", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("demo", help="the main job: show the robot working")
    args = parser.parse_args(argv)
    if args.command == "demo":
        return _demo_kinematics()
    parser.error(f"unknown command {args.command!r}")
    return 2
