"""Golden logs of the shipped scenarios: record digests, compare runs value for value.

    python scripts/golden_logs.py record --logs /tmp/golden [--python-loop]
        runs every shipped scenario for seeds 0 and 1, writes the full logs to --logs and
        the digests (sha256 of the float64 bytes of each group of arrays, and a few summary values) to
        tests/sim/golden/scenario_digests.json.
    python scripts/golden_logs.py digest --logs /tmp/golden
        rewrites the digests from recorded logs.
    python scripts/golden_logs.py compare --logs /tmp/golden [--only NAME ...]
        runs them again and reports, per scenario and array, the largest relative
        difference to the recorded logs (|a - b| / max(1, |b|)) and which digests match
        (digests only where no recorded log is at --logs).

The digests are what the repository keeps (small); the logs are for value comparison.
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import sys
import time
from pathlib import Path

import numpy as np

from wheelleg.sim.log import Log
from wheelleg.sim.scenario import run_scenario, scenario_paths

ROOT = Path(__file__).resolve().parents[1]
DIGESTS = ROOT / "tests" / "sim" / "golden" / "scenario_digests.json"
SEEDS = (0, 1)


#: array groups with one digest each (by name prefix; the rest under "other")
GROUPS = ("truth_", "sensor_", "tel_", "cmd_", "torque_")


def group_of(name: str) -> str:
    return next((g.rstrip("_") for g in GROUPS if name.startswith(g)), "other")


def digests_of(log: Log) -> dict[str, str]:
    """sha256 (first 16 hex digits) of the float64 bytes of each group's arrays, by sorted name, and of all."""
    hashes = {g: hashlib.sha256() for g in (*[g.rstrip("_") for g in GROUPS], "other", "all")}
    for name in sorted(log.names):
        data = name.encode() + np.ascontiguousarray(log[name], dtype=np.float64).tobytes()
        hashes[group_of(name)].update(data)
        hashes["all"].update(data)
    return {g: h.hexdigest()[:16] for g, h in hashes.items()}


def summary(log: Log) -> dict:
    return {
        "rows": len(log),
        "arrays": len(log.names),
        "final_pos_m": log["truth_pos_m"][-1].tolist(),
        "max_abs_pitch_rad": float(np.max(np.abs(log["truth_pitch_rad"]))),
        "sum_torque_applied_nm": float(np.sum(log["torque_applied_nm"])),
    }


def run(name: str, seed: int, python_loop: bool) -> Log:
    kw = {}
    if python_loop and "native_loop" in inspect.signature(run_scenario).parameters:
        kw["native_loop"] = False
    return run_scenario(name, seed=seed, **kw).log


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=("record", "compare", "digest"))
    ap.add_argument("--logs", type=Path, required=True, help="directory of the full logs (.npz)")
    ap.add_argument("--python-loop", action="store_true", help="run the Python loop where it still exists")
    ap.add_argument("--only", nargs="*", default=None, help="scenario names (default: all shipped)")
    args = ap.parse_args(argv)
    names = [p.stem for p in scenario_paths()]
    if args.only:
        names = [n for n in names if n in args.only]
    digests = json.loads(DIGESTS.read_text()) if DIGESTS.exists() else {}
    worst_all = 0.0
    for name in names:
        for seed in SEEDS:
            key = f"{name}@{seed}"
            if args.mode == "digest":  # digests of recorded logs (no run)
                log = Log.load(args.logs / f"{key}.npz")
                digests[key] = {"digests": digests_of(log), "summary": summary(log)}
                continue
            t0 = time.perf_counter()
            log = run(name, seed, args.python_loop)
            wall = time.perf_counter() - t0
            path = args.logs / f"{key}.npz"
            if args.mode == "record":
                log.save(path)
                digests[key] = {"digests": digests_of(log), "summary": summary(log)}
                print(f"{key}: {len(log)} rows, {wall:.1f} s", flush=True)
                continue
            got, want = digests_of(log), digests.get(key, {}).get("digests", {})
            equal = [g for g in got if want.get(g) == got[g]]
            if not path.exists():  # digests only (the full logs are not kept in the repository)
                print(f"{key}: digests equal: {','.join(equal) or 'none'} (no recorded log to compare values)", flush=True)
                worst_all = max(worst_all, 0.0 if "all" in equal else np.inf)
                continue
            ref = Log.load(path)
            worst, where = 0.0, ""
            for n in ref.names:
                a, b = np.asarray(log[n], dtype=float), np.asarray(ref[n], dtype=float)
                if a.shape != b.shape:
                    worst, where = np.inf, f"{n} shape {a.shape} vs {b.shape}"
                    break
                both_nan = np.isnan(a) & np.isnan(b)
                rel = np.where(both_nan, 0.0, np.abs(a - b) / np.maximum(1.0, np.abs(b)))
                r = float(np.nanmax(rel, initial=0.0)) if rel.size else 0.0
                if np.isnan(rel).any():
                    r = np.inf
                if r > worst:
                    worst, where = r, n
            worst_all = max(worst_all, worst)
            print(f"{key}: max rel diff {worst:.3g} ({where or '-'}), digests equal: {','.join(equal) or 'none'}, {wall:.1f} s", flush=True)
    if args.mode in ("record", "digest"):
        DIGESTS.parent.mkdir(parents=True, exist_ok=True)
        DIGESTS.write_text(json.dumps(digests, indent=0, sort_keys=True) + "\n")
        return 0
    print(f"worst relative difference over all: {worst_all:.3g}")
    return 0 if worst_all <= 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
