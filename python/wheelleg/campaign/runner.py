"""Running a campaign: every (sample, scenario) once, on a local process pool or on Ray, results streamed
to Parquet parts as they finish (wheelleg.campaign.results), a progress bar, Ctrl-C and --resume.

A run that raises is recorded with its traceback as status "error" — never as a pass. On Ray a task
whose worker died is retried (`max_retries`); if it still dies, that is recorded as an error too.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import socket
import sys
import time
import traceback
from collections.abc import Callable, Generator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wheelleg.campaign.results import ResultsDir, run_id, schema
from wheelleg.campaign.sampling import make_run
from wheelleg.campaign.spec import Campaign, load_campaign
from wheelleg.campaign.stats import wilson_interval

BACKENDS = ("local", "ray")
RAY_INSTALL = 'the Ray backend needs the Python package ray: pip install "wheelleg[ray]"'
#: A part file is written at least this often (s) and every FLUSH_RUNS runs.
FLUSH_S = 30.0
FLUSH_RUNS = 16
#: Ray retries a task whose worker process died this many times.
RAY_MAX_RETRIES = 3


class BackendUnavailable(RuntimeError):
    """The chosen backend cannot run here (message says how to fix it)."""


# -- one run --------------------------------------------------------------------------------------
def execute(campaign: Campaign, sample: int, scenario: str) -> dict[str, Any]:
    """Run one (sample, scenario) of `campaign` and return its results row; never raises for a bad run."""
    from wheelleg.sim import run_scenario

    t0 = time.perf_counter()
    row: dict[str, Any] = {"run_id": run_id(scenario, sample), "sample": sample, "scenario": scenario, "worker": _worker()}
    try:
        run = make_run(campaign, sample, scenario)
        row.update(run.params)
        row.update(run.summary)
        row["pushes"] = [{"t_s": p.t_s, "fx_n": p.vector[0], "fy_n": p.vector[1], "duration_s": p.duration_s} for p in run.pushes]
        row["known_failure"] = run.scenario.known_failure
        row["sim_time_s"] = run.scenario.duration_s
        result = run_scenario(run.scenario, seed=run.imu_seed)
    except Exception:
        row.update(status="error", passed=False, error=traceback.format_exc(), wall_time_s=time.perf_counter() - t0)
        return row
    row["criteria"] = [_criterion(f) for f in result.criteria]
    row["figures"] = [_figure(f) for f in result.figures if f.passed is None]
    row["failed"] = "; ".join(f.label for f in result.failures)
    row.update(status="pass" if result.passed else "fail", passed=result.passed, error=None, wall_time_s=time.perf_counter() - t0)
    return row


def error_row(campaign: Campaign, sample: int, scenario: str, error: str) -> dict[str, Any]:
    """The row of a run that could not be executed at all (its worker died)."""
    return {"run_id": run_id(scenario, sample), "sample": sample, "scenario": scenario, "status": "error", "passed": False, "error": error}


def _criterion(f) -> dict[str, Any]:
    c = f.check
    return {"label": f.label, "metric": c.metric, "value": float(f.value), "unit": f.unit, "op": c.op, "threshold": float(c.threshold),
            "passed": bool(f.passed), "error": f.error}  # fmt: skip


def _figure(f) -> dict[str, Any]:
    return {"label": f.label, "metric": f.check.metric, "value": float(f.value), "unit": f.unit, "error": f.error}


def _worker() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


# -- the campaign -----------------------------------------------------------------------------------
@dataclass
class Tally:
    done: int = 0
    passed: int = 0
    failed: int = 0
    errors: int = 0

    def add(self, row: dict[str, Any]) -> None:
        self.done += 1
        status = row["status"]
        self.passed += status == "pass"
        self.failed += status == "fail"
        self.errors += status == "error"

    def text(self) -> str:
        if not self.done:
            return "no runs"
        lo, hi = wilson_interval(self.passed, self.done)
        return (f"{self.done} runs: {self.passed} pass, {self.failed} fail, {self.errors} error; success rate "
                f"{self.passed / self.done:.1%} (95 % Wilson interval {lo:.1%} – {hi:.1%})")  # fmt: skip


def run_ids(campaign: Campaign, samples: int) -> list[tuple[int, str]]:
    """Every (sample, scenario), sample-major: a partial campaign holds whole robots."""
    return [(k, s.name) for k in range(samples) for s in campaign.scenarios]


def run_campaign(
    path: str | Path,
    out: str | Path,
    *,
    samples: int | None = None,
    backend: str = "local",
    jobs: int = 1,
    address: str | None = None,
    resume: bool = False,
    progress: bool = True,
    command: str = "",
    stop_after: int | None = None,
) -> Tally:
    """Run a campaign into `out`; returns the tally of the runs made now (not those resumed past).

    stop_after: stop (as Ctrl-C would) once this many runs are written (for tests of --resume).
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    campaign = load_campaign(path)
    n = campaign.samples if samples is None else samples
    if n < 1:
        raise ValueError(f"samples must be >= 1, got {n}")
    campaign = dataclasses.replace(campaign, samples=n)
    results = ResultsDir(out)
    if backend == "ray":
        _import_ray(local=address is None)  # fail before touching the folder
    results.start(campaign, n, command or f"wheelleg campaign {path} --samples {n}", resume)
    done = results.done() if resume else set()
    todo = [(k, s) for k, s in run_ids(campaign, n) if run_id(s, k) not in done]
    sch = schema(campaign)
    tally = Tally()
    bar = _bar(len(todo) + len(done), len(done), progress)
    pending: list[dict[str, Any]] = []
    last_flush = time.monotonic()
    stream = _local(campaign, todo, jobs) if backend == "local" else _ray(campaign, todo, jobs, address)
    try:
        for row in stream:
            pending.append(row)
            tally.add(row)
            bar.update(1)
            bar.set_postfix_str(f"pass {tally.passed} fail {tally.failed} error {tally.errors}", refresh=False)
            if len(pending) >= FLUSH_RUNS or time.monotonic() - last_flush > FLUSH_S:
                results.write_part(pending, sch)
                pending, last_flush = [], time.monotonic()
            if stop_after is not None and tally.done >= stop_after:
                break
    finally:
        stream.close()  # stops the backend: cancels what has not started, collects nothing more
        results.write_part(pending, sch)
        bar.close()
    return tally


def _bar(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total, initial=initial, unit="run", desc="campaign", file=sys.stderr, disable=not enabled, dynamic_ncols=True, smoothing=0.05
    )


# -- backends: generators of finished rows ----------------------------------------------------------
_WORKER_CAMPAIGN: Campaign | None = None


def _init_worker(campaign: Campaign) -> None:
    global _WORKER_CAMPAIGN
    _WORKER_CAMPAIGN = campaign
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle


def _pool_execute(job: tuple[int, str]) -> dict[str, Any]:
    assert _WORKER_CAMPAIGN is not None
    return execute(_WORKER_CAMPAIGN, *job)


def _local(campaign: Campaign, todo: list[tuple[int, str]], jobs: int) -> Generator[dict[str, Any], None, None]:
    """Runs in `jobs` processes (spawned: MuJoCo and tqdm's thread make fork unsafe); jobs = 1 runs here."""
    if jobs == 1:
        for k, s in todo:
            yield execute(campaign, k, s)
        return
    import concurrent.futures
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker, initargs=(campaign,))
    futures = {pool.submit(_pool_execute, job): job for job in todo}
    finished = False
    try:
        for fut in concurrent.futures.as_completed(futures):
            k, s = futures[fut]
            try:
                yield fut.result()
            except concurrent.futures.process.BrokenProcessPool:
                yield error_row(campaign, k, s, traceback.format_exc())
        finished = True
    finally:
        # interrupted: what has not started is dropped (a resume runs it); runs in progress finish
        pool.shutdown(wait=finished, cancel_futures=True)


#: Ray's switch for "local Ray only, no cluster" (ray._private.ray_constants.ENABLE_RAY_CLUSTER): a local
#: instance then binds and talks on 127.0.0.1 only, not on the machine's network address. Read when ray is
#: first imported, so it is set before that.
RAY_LOCAL_ONLY_ENV = ("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")


def _import_ray(local: bool = False):
    if local and "ray" not in sys.modules:
        os.environ.setdefault(*RAY_LOCAL_ONLY_ENV)
    try:
        import ray
    except ImportError:
        raise BackendUnavailable(RAY_INSTALL) from None
    return ray


def _ray_execute(campaign: Campaign, sample: int, scenario: str) -> dict[str, Any]:
    return execute(campaign, sample, scenario)


def _ray(
    campaign: Campaign, todo: list[tuple[int, str]], jobs: int, address: str | None, fn: Callable[[Campaign, int, str], dict] = _ray_execute
) -> Generator[dict[str, Any], None, None]:
    """One Ray task per run (`fn`, default `execute`); a local Ray instance with `jobs` CPUs when no address
    is given, shut down at the end."""
    ray = _import_ray(local=address is None)
    started = not ray.is_initialized()
    if started:
        if address:
            ray.init(address=address, log_to_driver=False, include_dashboard=False)
        else:
            ray.init(num_cpus=jobs, log_to_driver=False, include_dashboard=False)
    task = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES)(fn)
    ref_campaign = ray.put(campaign)
    refs = {task.remote(ref_campaign, k, s): (k, s) for k, s in todo}
    pending = list(refs)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            for ref in ready:
                k, s = refs.pop(ref)
                try:
                    yield ray.get(ref)
                except Exception:  # the worker died more than max_retries times, or Ray failed the task
                    yield error_row(campaign, k, s, traceback.format_exc())
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def rerun_command(campaign_path: str, scenario: str, sample: int) -> str:
    return f"wheelleg run {scenario} --campaign {campaign_path} --sample {sample}"
