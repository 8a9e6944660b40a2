"""Campaign throughput: two local workers against one, and the Ray backend's overhead per run against the
local pool, on the same campaign (the same runs: each is a pure function of campaign, sample, scenario).

Usage:  python benchmarks/bench_campaign.py [--campaign FILE] [--samples N] [--rounds R] [--markdown BENCHMARKS.md]

Each configuration runs the whole campaign into a fresh temporary folder, in turn, R rounds; the best
wall time of each counts (a load burst on a shared machine hits one round, not all). Timed: everything
`run_campaign` does — worker start-up (spawned processes import MuJoCo and wheelleg; Ray starts a local
instance with num_cpus=2 and shuts it down), the runs, and the Parquet parts. Ray's start-up and shutdown
alone are timed too, so the per-run overhead can be given without them.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from wheelleg.bench import machine
from wheelleg.campaign import ResultsDir, load_campaign, run_campaign

ROOT = Path(__file__).resolve().parents[1]
SECTION = "<!-- appended: benchmarks/bench_campaign.py -->"


def timed_campaign(campaign: Path, samples: int, backend: str, jobs: int) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        tally = run_campaign(campaign, Path(tmp) / "out", samples=samples, backend=backend, jobs=jobs, progress=False)
        wall = time.perf_counter() - t0
        assert len(ResultsDir(Path(tmp) / "out").read()) == tally.done
    return wall, tally.done


def ray_start_stop_s() -> float:
    import ray

    t0 = time.perf_counter()
    ray.init(num_cpus=2, log_to_driver=False, include_dashboard=False)
    ray.shutdown()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--campaign", type=Path, default=ROOT / "campaigns" / "default.toml")
    ap.add_argument("--samples", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--markdown", type=Path, help="replace this file's campaign section (or append it)")
    args = ap.parse_args()
    c = load_campaign(args.campaign)
    load0 = os.getloadavg()
    configs = {"local, 1 job (in process)": ("local", 1), "local, 2 jobs (process pool)": ("local", 2), "ray, 2 CPUs (local instance)": ("ray", 2)}
    best: dict[str, float] = {k: float("inf") for k in configs}
    runs = 0
    for r in range(args.rounds):
        for name, (backend, jobs) in configs.items():
            wall, runs = timed_campaign(args.campaign, args.samples, backend, jobs)
            best[name] = min(best[name], wall)
            print(f"round {r + 1}: {name}: {wall:.2f} s for {runs} runs", flush=True)
    ray_init = min(ray_start_stop_s() for _ in range(args.rounds))
    one, two, ray = best.values()
    overhead = (ray - two) / runs
    overhead_no_start = (ray - ray_init - two) / runs
    rows = [
        ("campaign wall, 2 local workers", f"{two:.2f} s", "1 local worker", f"{one:.2f} s", f"{one / two:.2f}× speed-up",
         f"{runs} runs ({args.samples} robots × {len(c.scenarios)} scenarios of {args.campaign.name}); worker start-up included"),
        ("campaign wall, Ray (local, 2 CPUs)", f"{ray:.2f} s", "2 local workers", f"{two:.2f} s", f"{ray / two:.2f}×",
         f"Ray overhead {overhead * 1e3:+.0f} ms per run, {overhead_no_start * 1e3:+.0f} ms without its start-up and shutdown ({ray_init:.2f} s)"),
    ]  # fmt: skip
    table = ["| figure | value | baseline | baseline value | ratio | note |", "|---|---|---|---|---|---|"]
    table += ["| " + " | ".join(r) + " |" for r in rows]
    text = "\n".join(
        [
            SECTION,
            "## Campaigns",
            "",
            f"Measured {time.strftime('%Y-%m-%d')} on {machine()}, load average at start {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
            f"by `python benchmarks/bench_campaign.py --samples {args.samples} --rounds {args.rounds}` (best of {args.rounds} rounds, taken in turn).",
            "",
            *table,
            "",
        ]
    )
    print(text)
    if args.markdown is not None:
        old = args.markdown.read_text() if args.markdown.is_file() else ""
        keep = old.split(SECTION)[0].rstrip("\n")
        args.markdown.write_text(keep + "\n\n" + text)
        print(f"written: {args.markdown}")


if __name__ == "__main__":
    main()
