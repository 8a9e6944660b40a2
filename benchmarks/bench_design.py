"""Time of the whole design pipeline (MJCF load -> formatted gains.rs), as a ratio to a
baseline measured in the same run: loading the MJCF and one control.lqr call.

Run: python benchmarks/bench_design.py   (target: pipeline under 3 s)
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import control  # noqa: E402
import mujoco  # noqa: E402

from lqr_design import run_design  # noqa: E402
from lqr_design.config import load_config  # noqa: E402
from lqr_design.pipeline import DEFAULT_CONFIG, DEFAULT_MODEL  # noqa: E402


def baseline(a, b, q, r) -> float:
    t0 = time.perf_counter()
    mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    control.lqr(a, b, q, r)
    return time.perf_counter() - t0


def main(repeats: int = 5) -> None:
    design = run_design()  # warm-up: imports, CasADi function build
    cfg = load_config(DEFAULT_CONFIG)
    i = len(design.sweep.l0_m) // 2
    a, b = design.sweep.a[i], design.sweep.b[i]
    base = statistics.median(baseline(a, b, cfg.q, cfg.r) for _ in range(repeats))
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_design()
        runs.append(time.perf_counter() - t0)
    full = statistics.median(runs)
    print(f"baseline (MJCF load + one control.lqr): {1000 * base:.2f} ms")
    print(f"pipeline (MJCF load -> gains.rs text):  {1000 * full:.1f} ms  (median of {repeats})")
    print(f"ratio pipeline / baseline: {full / base:.0f}x; target < 3 s: {'ok' if full < 3.0 else 'MISSED'}")


if __name__ == "__main__":
    main()
