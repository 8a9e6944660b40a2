"""Microseconds per mj_step: the standing robot in every shipped scene.

Usage:  python benchmarks/bench_mujoco.py [--steps N]
Each scene starts from its standing key with the hips held by a PD loop (the
robot stays on its legs for the first few hundred ms, then may tip); the
figure is the best of three runs of N steps of bare `mj_step`, plus one run of
a Python loop that also reads the sensors and writes ctrl.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from wheelleg import model as wm


def bench(scene: str, steps: int) -> tuple[float, float]:
    m = wm.load(scene)
    d = mujoco.MjData(m)
    r = wm.Robot(m)
    key = "standing_slope" if scene == "scene_slope.xml" else "standing"
    best = np.inf
    for _ in range(3):
        r.reset(d, key)
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        best = min(best, (time.perf_counter() - t0) / steps)
    # with a Python loop that reads sensors and writes ctrl, as the harness does
    r.reset(d, key)
    hips = [f"{s}_{j}" for s in wm.SIDES for j in ("hip_a", "hip_e")]
    target = {h: r.joint_pos_rad(d, h) for h in hips}
    t0 = time.perf_counter()
    for _ in range(steps):
        for h in hips:
            r.set_ctrl(d, h, 80.0 * (target[h] - r.sensor(d, f"{h}_pos")[0]) - 2.0 * r.sensor(d, f"{h}_vel")[0])
        mujoco.mj_step(m, d)
    loop = (time.perf_counter() - t0) / steps
    return best * 1e6, loop * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    print(f"MuJoCo {mujoco.__version__}, {args.steps} steps per run")
    print(f"{'scene':28s} {'us/mj_step':>11s} {'us/step with Python loop':>25s}")
    for scene in wm.SCENES:
        bare, loop = bench(scene, args.steps)
        print(f"{scene:28s} {bare:11.1f} {loop:25.1f}")


if __name__ == "__main__":
    main()
