"""Memory of a long run streamed to disk: peak RSS of a simulated hour written as it runs.

Usage:  python benchmarks/bench_stream.py [--seconds 3600] [--chunk-s 2] [--out /tmp/soak.arrow] [--keep]
The robot balances (Rust controller, noise, latency, AHRS) for --seconds of simulated time;
every --chunk-s the rows so far go to an Arrow IPC file (wheelleg.sim.log.LogStream), so the
process holds one chunk at a time. Reports the peak resident memory against the same process
after a short warm-up run (the baseline: Python, MuJoCo and the model loaded), and the file size.
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

from wheelleg.sim import Log, Simulation
from wheelleg.sim.log import LogStream


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3600.0)
    ap.add_argument("--chunk-s", type=float, default=2.0)
    ap.add_argument("--out", type=Path, default=Path("/tmp/wheelleg_soak.arrow"))
    ap.add_argument("--keep", action="store_true", help="keep the file (default: deleted after the check)")
    args = ap.parse_args()
    import pyarrow  # noqa: F401  (loaded before the baseline: the library itself is not the run's memory)

    sim = Simulation(seed=0)
    sim.set_command(enable=True)
    warm = sim.run(args.chunk_s)  # warm-up: one chunk in memory, as the streamed run will hold
    base = peak_rss_mb()
    in_memory_mb = sum(warm[n].nbytes for n in warm.names) / 1e6 * args.seconds / args.chunk_s
    t0 = time.perf_counter()
    with LogStream(args.out) as stream:
        sim.run_streamed(args.seconds, stream, chunk_s=args.chunk_s)
    wall = time.perf_counter() - t0
    peak = peak_rss_mb()
    rows = stream.rows_written
    print(f"{args.seconds:g} s simulated in {wall:.0f} s wall, {rows} rows to {args.out} ({args.out.stat().st_size / 1e6:.0f} MB)")
    print(f"peak RSS {peak:.0f} MB; after the warm-up {base:.0f} MB: the streamed run added {peak - base:.1f} MB")
    print(f"(the same log in memory would take {in_memory_mb:.0f} MB of arrays)")
    tail = Log.load(args.out)
    print(f"read back: {len(tail)} rows, last time {tail.time_s[-1]:.3f} s, final pitch {tail['truth_pitch_rad'][-1]:.4f} rad")
    if not args.keep:
        args.out.unlink()


if __name__ == "__main__":
    main()
