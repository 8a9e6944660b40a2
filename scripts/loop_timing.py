"""Wall time per simulated second of scenarios (best of N), for the plant's speed figures.

python scripts/loop_timing.py s02_balance_rest s16a_fault_hip_offline ... [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

from wheelleg.sim.scenario import load_scenario, run_scenario


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("names", nargs="+")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    base = None
    for name in args.names:
        sc = load_scenario(name)
        best = min(_timed(name) for _ in range(args.repeats))
        ms = best / sc.duration_s * 1e3
        base = base or ms
        print(f"{name}: {ms:.1f} ms per simulated s ({ms / base:.2f}x the first)", flush=True)


def _timed(name: str) -> float:
    t0 = time.perf_counter()
    run_scenario(name)
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
