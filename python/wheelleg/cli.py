"""wheelleg: run, judge, picture and drive the SIL robot.

Exit codes: 0 passed / done, 1 a scenario failed its criteria, 2 bad input
(a scenario file that does not validate, a path that does not exist, a
missing optional dependency).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from wheelleg.sim import Scenario, ScenarioError, ScenarioResult, load_scenario, scenario_paths

#: Environment variable: comma-separated scenario names `wheelleg suite` runs instead of all of them.
SUITE_ENV = "WHEELLEG_SUITE"
#: Runs expected to take longer than this (wall, s) get a progress bar.
PROGRESS_DELAY_S = 2.0


class UsageError(Exception):
    """Bad input from the user: printed without a traceback, exit 2."""


# -- helpers -----------------------------------------------------------------------------------------------
def _progress(total: float, desc: str, unit: str):
    """A tqdm bar that appears only when the job outlasts PROGRESS_DELAY_S; returns (update(done), close())."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit=unit, delay=PROGRESS_DELAY_S, leave=False, file=sys.stderr,
               bar_format="{desc} {bar} {n:.1f}/{total:.1f} {unit} [{elapsed}<{remaining}]")  # fmt: skip

    def update(done: float, _total: float | None = None) -> None:
        bar.update(done - bar.n)

    return update, bar.close


def _load(name_or_path: str, no_noise: bool = False) -> Scenario:
    sc = load_scenario(name_or_path)
    return dataclasses.replace(sc, noise=False) if no_noise else sc


def _writable(path: Path | None, what: str) -> None:
    if path is None:
        return
    parent = path.resolve().parent
    probe = parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        raise UsageError(f"cannot write the {what} to {path}: {probe} is not a writable directory")
    if path.is_dir():
        raise UsageError(f"cannot write the {what} to {path}: it is a directory")


def _run_and_report(sc: Scenario, seed: int, args: argparse.Namespace) -> int:
    from wheelleg.sim import run_scenario

    plot, video, frames, log, rrd = args.plot, args.video, args.frames, args.log, args.rrd
    for p, what in ((plot, "plot"), (video, "video"), (frames, "frames"), (log, "log"), (rrd, "rerun recording")):
        _writable(p, what)
    if video is not None:
        _need("imageio_ffmpeg", "--video", "imageio-ffmpeg")
    if rrd is not None:
        _need("rerun", "--rrd", "wheelleg[rerun]")
    update, close = _progress(sc.duration_s, sc.name, "sim s")
    try:
        result = run_scenario(sc, seed=seed, progress=update)
    finally:
        close()
    print(result.report())
    _write_outputs(result, plot, video, frames, log, rrd)
    return 0 if result.passed else 1


def _need(module: str, option: str, package: str) -> None:
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise UsageError(f"{option} needs the Python package {package}: pip install {package}")


def _write_outputs(
    result: ScenarioResult, plot: Path | None, video: Path | None, frames: Path | None, log: Path | None, rrd: Path | None
) -> None:
    sc = result.scenario
    if log is not None:
        print(f"log: {result.log.save(log)}")
    if plot is not None:
        from wheelleg.plots import save_plot

        import textwrap

        verdict = "PASS" if result.passed else "FAIL"
        title = f"{sc.name} ({verdict}, seed {result.seed})\n" + textwrap.fill(sc.description, 110)
        print(f"plot: {save_plot(result.log, plot, title=title)}")
    if video is not None:
        from wheelleg.video import RenderUnavailable, frame_rows, write_video

        update, close = _progress(len(frame_rows(result.log)[0]), "video", "frames")
        try:
            print(f"video: {write_video(result.log, video, scene=sc.scene, progress=update)}")
        except RenderUnavailable as e:
            raise UsageError(str(e)) from None
        finally:
            close()
    if frames is not None:
        from wheelleg.video import RenderUnavailable, write_strip

        try:
            print(f"frames: {write_strip(result.log, frames, scene=sc.scene)}")
        except RenderUnavailable as e:
            raise UsageError(str(e)) from None
    if rrd is not None:
        from wheelleg.rerun_log import write_rrd

        print(f"rerun recording: {write_rrd(result.log, rrd, scene=sc.scene)}")


# -- subcommands -----------------------------------------------------------------------------------------
def cmd_list(args: argparse.Namespace) -> int:
    """One line per shipped file; a file that does not validate is listed with its error (exit 2)."""
    bad = 0
    for p in scenario_paths():
        try:
            sc = load_scenario(p)
        except ScenarioError as e:
            bad += 1
            print(f"{p.stem:24s}   INVALID  {e}")
            continue
        print(f"{sc.name:24s} {sc.duration_s:5.1f} s  {sc.description}")
    return 2 if bad else 0


def cmd_run(args: argparse.Namespace) -> int:
    return _run_and_report(_load(args.scenario, args.no_noise), args.seed, args)


def cmd_demo(args: argparse.Namespace) -> int:
    print("wheelleg demo: the robot stands up from lying, drives at 1 m/s, turns 90°, stops (scenarios/demo.toml)")
    return _run_and_report(_load("demo"), args.seed, args)


def _suite_worker(job: tuple[str, int]) -> dict:
    from wheelleg.sim import run_scenario

    path, seed = job
    r = run_scenario(path, seed=seed)
    return {
        "name": r.scenario.name,
        "passed": r.passed,
        "known_failure": r.scenario.known_failure,
        "wall_s": r.wall_time_s,
        "sim_s": r.scenario.duration_s,
        "failures": [f"{f.label}: {f.value_text()} (needs {f.criterion_text()})" for f in r.failures],
    }


def suite_paths(only: Sequence[str] | None) -> list[str]:
    """The scenario files `suite` runs: `only` (names or paths), else $WHEELLEG_SUITE, else every shipped one."""
    names = list(only or [])
    if not names and os.environ.get(SUITE_ENV):
        names = [n.strip() for n in os.environ[SUITE_ENV].split(",") if n.strip()]
    if not names:
        return [str(p) for p in scenario_paths()]
    return [str(load_scenario(n).path) for n in names]  # validates each, names the bad one


def run_suite(paths: Sequence[str], jobs: int, seed: int = 0) -> tuple[list[dict], float]:
    """Run the files in `jobs` processes; (results in file order, wall time s)."""
    import concurrent.futures
    import multiprocessing

    t0 = time.perf_counter()
    work = [(p, seed) for p in paths]
    if jobs <= 1:
        results = [_suite_worker(w) for w in work]
    else:
        # spawn: MuJoCo and the tqdm monitor thread make fork() unsafe
        ctx = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            results = list(pool.map(_suite_worker, work))
    return results, time.perf_counter() - t0


def _verdict(r: dict) -> str:
    """PASS / FAIL; a scenario with a known_failure note is KNOWN when it fails as expected and
    XPASS when it passes (the note must then go: it counts as a failure, like pytest's strict xfail)."""
    if r.get("known_failure"):
        return "XPASS" if r["passed"] else "KNOWN"
    return "PASS" if r["passed"] else "FAIL"


def suite_ok(results: Sequence[dict]) -> bool:
    return all(_verdict(r) in ("PASS", "KNOWN") for r in results)


def suite_table(results: Sequence[dict], wall_s: float, jobs: int) -> str:
    lines = [f"{'scenario':24s} {'result':6s} {'sim s':>6s} {'wall s':>7s}  failed criteria", "-" * 78]
    for r in results:
        lines.append(
            f"{r['name']:24s} {_verdict(r):6s} {r['sim_s']:6.1f} {r['wall_s']:7.2f}  {'; '.join(r['failures'])}"
        )
    verdicts = [_verdict(r) for r in results]
    lines.append("-" * 78)
    lines.append(
        f"{verdicts.count('PASS')} of {len(results)} scenarios pass, {verdicts.count('KNOWN')} known failures "
        f"(see their known_failure notes); {wall_s:.1f} s wall with {jobs} job(s)"
    )
    return "\n".join(lines)


def cmd_suite(args: argparse.Namespace) -> int:
    if args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    paths = suite_paths(args.only)
    print(f"running {len(paths)} scenarios in {args.jobs} process(es)...", flush=True)
    results, wall = run_suite(paths, args.jobs, args.seed)
    print(suite_table(results, wall, args.jobs))
    return 0 if suite_ok(results) else 1


def cmd_view(args: argparse.Namespace) -> int:
    from wheelleg import teleop

    if args.keys:
        print(teleop.HELP)
        return 0
    scene, keyframe = "scene.xml", "standing"
    if args.scenario:
        sc = _load(args.scenario)
        scene, keyframe = sc.scene, sc.keyframe
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("wheelleg view opens a window and needs a display (DISPLAY is not set); try `wheelleg run --video`")
    return teleop.view(scene, keyframe, seed=args.seed, noise=not args.no_noise)


def cmd_design(argv: Sequence[str]) -> int:
    try:
        import lqr_design  # noqa: F401
    except ImportError:
        # A checkout: lqr_design/ sits at the repository root — the directory we
        # are run from (or one of its parents), or beside python/ in an editable install.
        here = Path.cwd().resolve()
        candidates = [here, *here.parents, Path(__file__).resolve().parents[2]]
        root = next((c for c in candidates if (c / "lqr_design" / "__main__.py").is_file()), None)
        if root is None:
            raise UsageError(
                "wheelleg design runs the gain design pipeline (lqr_design/), which ships with a checkout of the "
                "repository, not with the package: run it from a clone"
            ) from None
        sys.path.insert(0, str(root))
    try:
        from lqr_design.__main__ import main as design_main
    except ImportError as e:
        raise UsageError(f"the design pipeline needs the [design] extra ({e}): pip install 'wheelleg[design]'") from None
    return design_main(list(argv))


def cmd_bench(args: argparse.Namespace) -> int:
    from wheelleg import bench

    return bench.main(quick=args.quick, markdown=args.markdown, cargo=args.cargo, suite_only=args.suite_only)


# -- parser ------------------------------------------------------------------------------------------------
def _outputs(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plot", type=Path, metavar="PNG", help="multi-panel figure of the run")
    p.add_argument("--video", type=Path, metavar="MP4", help="offscreen rendering, tracking camera, real time")
    p.add_argument("--frames", type=Path, metavar="PNG", help="six rendered frames side by side, evenly spaced in time")
    p.add_argument("--log", type=Path, metavar="NPZ", help="every logged array (wheelleg.sim.Log.load reads it)")
    p.add_argument("--rrd", type=Path, metavar="RRD", help="rerun recording: 3-D robot and time series (extra [rerun])")
    p.add_argument("--seed", type=int, default=0, help="IMU noise seed (default 0)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wheelleg", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("list", help="the built-in scenarios, one line each")
    p = sub.add_parser("run", help="run a scenario and judge it (exit 0 only when it passes)")
    p.add_argument("scenario", metavar="SCENARIO|FILE", help="a built-in name (wheelleg list) or a .toml file")
    _outputs(p)
    p.add_argument("--no-noise", action="store_true", help="IMU noise and bias off")
    p = sub.add_parser("demo", help="the main job: stand up, drive, turn, stop, judged")
    _outputs(p)
    p = sub.add_parser("suite", help="every scenario in parallel processes, a results table")
    p.add_argument("--jobs", "-j", type=int, default=os.cpu_count() or 1, help="processes (default: all cores)")
    p.add_argument("--only", nargs="+", metavar="SCENARIO", help=f"a subset (also ${SUITE_ENV}=a,b,c)")
    p.add_argument("--seed", type=int, default=0)
    p = sub.add_parser("view", help="MuJoCo viewer with keyboard teleop through the emulated remote")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO|FILE", help="take its scene and start pose (commands are yours)")
    p.add_argument("--keys", action="store_true", help="print the key map and exit")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-noise", action="store_true")
    sub.add_parser("design", help="the LQR gain design (python -m lqr_design; arguments are forwarded)", add_help=False)
    p = sub.add_parser("bench", help="benchmarks, each as a ratio to a baseline of the same run")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (the figures get noisier)")
    p.add_argument("--markdown", type=Path, metavar="MD", help="also write the table (e.g. BENCHMARKS.md)")
    p.add_argument("--cargo", action="store_true", help="also run `cargo bench -p wheelleg-core` (criterion) and report it")
    p.add_argument("--suite-only", nargs="+", metavar="SCENARIO", help="the scenarios of the suite figure (default all)")
    return parser


COMMANDS = {"list": cmd_list, "run": cmd_run, "demo": cmd_demo, "suite": cmd_suite, "view": cmd_view, "bench": cmd_bench}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv[:1] == ["design"]:
            return cmd_design(argv[1:])  # argparse of lqr_design sees its own options, --help included
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (ScenarioError, UsageError) as e:
        print(f"wheelleg: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wheelleg: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `wheelleg list | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
