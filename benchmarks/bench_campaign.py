"""Campaign throughput: two local workers against one, and the Ray backend's overhead per run against the
local pool, on the same campaign (the same runs: each is a pure function of campaign, sample, scenario).

Usage:  python benchmarks/bench_campaign.py [--campaign FILE] [--samples N] [--rounds R] [--markdown BENCHMARKS.md]

Each configuration runs every (sample, scenario) of the campaign through the backend's stream of rows
(wheelleg.campaign.runner: `_local`, `_ray`, what `run_campaign` iterates), in turn, R rounds; the best
round of each counts (a load burst on a shared machine hits one round, not all). Two figures per
configuration: the wall time of the whole stream (worker start-up included: spawned processes import
MuJoCo and wheelleg; Ray starts a local instance with num_cpus=2 and shuts it down), and the steady
state — the time per run between the first and the last row to arrive, which leaves the start-up out.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

from wheelleg.bench import machine, write_section
from wheelleg.campaign import load_campaign, runner
from wheelleg.campaign.runner import run_ids

ROOT = Path(__file__).resolve().parents[1]
SECTION = "<!-- appended: benchmarks/bench_campaign.py -->"


NOTE = (
    "The first row is the machine's own limit: the same CPU-bound loop run by two processes at once against one "
    "alone. On this kind of machine it measured 1.0–1.6× with nothing else of ours running (the host shares its "
    "cores): no pool of two can beat it, and the pool's figure is judged against it. "
    "A figure moves from one round to the next on a shared machine, so the best round of each configuration counts. "
    "The Ray wall time includes starting and stopping a local instance: that is Ray's cost for a small campaign; once "
    "it runs, a run costs what it costs in the pool."
)


def _cpu_s() -> float:
    """CPU time of this process and of its reaped children (the local pool's workers once shut down), s."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def timed_stream(campaign, todo, backend: str, jobs: int) -> tuple[float, float, float]:
    """(wall s of the whole stream, steady-state s per run, CPU s of this process tree — local backend only)."""
    cpu0 = _cpu_s()
    t0 = time.perf_counter()
    stream = runner._local(campaign, todo, jobs) if backend == "local" else runner._ray(campaign, todo, jobs, None)
    arrivals = []
    for row in stream:
        assert row["status"] != "error", row["error"]
        arrivals.append(time.perf_counter())
    wall = time.perf_counter() - t0
    return wall, (arrivals[-1] - arrivals[0]) / (len(arrivals) - 1), _cpu_s() - cpu0


def _spin(n: int) -> float:
    """A fixed CPU-bound pure-Python loop; its own wall time (s)."""
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i
    return time.perf_counter() - t0


def parallel_capacity(n: int = 20_000_000) -> tuple[float, float]:
    """What two processes get from this machine: (s for one loop alone, s for each of two at once).
    On two free cores the second is the first; where the two CPUs share one core's throughput (a
    hyperthread pair, an overcommitted host) it is twice the first, and no pool can go faster."""
    import concurrent.futures
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        list(pool.map(_spin, [1000, 1000]))  # both workers started
        alone = pool.submit(_spin, n).result()
        both = max(pool.map(_spin, [n, n]))
    return alone, both


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--campaign", type=Path, default=ROOT / "campaigns" / "default.toml")
    ap.add_argument("--samples", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--markdown", type=Path, help="replace this file's campaign section (or append it)")
    args = ap.parse_args()
    c = load_campaign(args.campaign)
    todo = run_ids(c, args.samples)
    where = machine()
    configs = {"1 local worker (in process)": ("local", 1), "2 local workers": ("local", 2), "Ray, local, 2 CPUs": ("ray", 2)}
    wall = {k: float("inf") for k in configs}
    per_run = {k: float("inf") for k in configs}
    cpu = {k: float("inf") for k in configs}
    capacity = 0.0
    for r in range(args.rounds):
        alone, both = parallel_capacity()
        capacity = max(capacity, 2 * alone / both)
        print(f"round {r + 1}: a CPU-bound loop: {alone:.2f} s alone, {both:.2f} s each for two at once", flush=True)
        for name, (backend, jobs) in configs.items():
            w, p, u = timed_stream(c, todo, backend, jobs)
            wall[name], per_run[name], cpu[name] = min(wall[name], w), min(per_run[name], p), min(cpu[name], u)
            print(f"round {r + 1}: {name}: {w:.2f} s wall, {p * 1e3:.0f} ms per run steady, {u:.2f} s CPU", flush=True)
    one, two, ray = configs
    n = len(todo)
    rows = [
        ("machine: 2 processes of a CPU-bound loop", f"{capacity:.2f}× one", "1 process", "1.00×", f"{capacity:.2f}× throughput",
         "the most any 2-process pool can gain here (best round); 2.00× on two free cores"),
        ("campaign, 2 local workers: wall", f"{wall[two]:.2f} s", "1 local worker", f"{wall[one]:.2f} s", f"{wall[one] / wall[two]:.2f}× speed-up",
         f"{n} runs ({args.samples} robots × {len(c.scenarios)} scenarios of {args.campaign.name}); worker start-up included; "
         f"{wall[one] / wall[two] / capacity:.0%} of what the machine gives 2 processes"),
        ("campaign, 2 local workers: per run, steady", f"{per_run[two] * 1e3:.0f} ms", "1 local worker", f"{per_run[one] * 1e3:.0f} ms",
         f"{per_run[one] / per_run[two]:.2f}× speed-up", "between the first and the last run to finish"),
        ("campaign, 2 local workers: CPU time", f"{cpu[two]:.2f} s", "1 local worker", f"{cpu[one]:.2f} s", f"{cpu[two] / cpu[one]:.2f}×",
         f"what the pool adds (spawned interpreters, pickling): on two free cores the wall speed-up is at most "
         f"2 × {cpu[one] / cpu[two]:.2f} = {2 * cpu[one] / cpu[two]:.2f}×"),
        ("campaign, Ray (2 CPUs): wall", f"{wall[ray]:.2f} s", "2 local workers", f"{wall[two]:.2f} s", f"{wall[ray] / wall[two]:.2f}×",
         f"Ray overhead {(wall[ray] - wall[two]) / n * 1e3:+.0f} ms per run, its start-up and shutdown included"),
        ("campaign, Ray (2 CPUs): per run, steady", f"{per_run[ray] * 1e3:.0f} ms", "2 local workers", f"{per_run[two] * 1e3:.0f} ms",
         f"{per_run[ray] / per_run[two]:.2f}×", f"Ray overhead {(per_run[ray] - per_run[two]) * 1e3:+.0f} ms per run"),
    ]  # fmt: skip
    table = ["| figure | value | baseline | baseline value | ratio | note |", "|---|---|---|---|---|---|"]
    table += ["| " + " | ".join(r) + " |" for r in rows]
    text = "\n".join(
        [
            SECTION,
            "## Campaigns",
            "",
            f"Measured {time.strftime('%Y-%m-%d')} on {where}; load average at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
            f"`python benchmarks/bench_campaign.py --samples {args.samples} --rounds {args.rounds}` (best of {args.rounds} rounds, taken in turn).",
            "",
            *table,
            "",
            NOTE,
            "",
        ]
    )
    print(text)
    if args.markdown is not None:
        write_section(args.markdown, SECTION, text)


if __name__ == "__main__":
    main()
