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

from wheelleg.robot_dir import RobotDirError
from wheelleg.robot_params import ParamError
from wheelleg.sim import Scenario, ScenarioError, ScenarioResult, load_scenario, scenario_paths
from wheelleg.sim.results import RunSummary, replace_readme_figures, results_markdown, summarize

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
    from wheelleg import robot_dir

    sc = result.scenario
    robot = robot_dir.active()
    if robot is not None:  # render the robot that ran (--robot DIR), in its own scene
        sc = dataclasses.replace(sc, scene=str(robot.scene(sc.scene)))
    if log is not None:
        print(f"log: {result.log.save(log)}")
    if plot is not None:
        import textwrap

        from wheelleg.plots import save_plot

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
    if args.campaign is not None or args.sample is not None:
        return _run_campaign_sample(args)
    return _run_and_report(_load(args.scenario, args.no_noise), args.seed, args)


def _run_campaign_sample(args: argparse.Namespace) -> int:
    """`wheelleg run SCENARIO --campaign FILE --sample K`: one run of a campaign, alone, as the campaign ran it."""
    from wheelleg.campaign import load_campaign, make_run

    if args.campaign is None or args.sample is None:
        raise UsageError("--campaign FILE and --sample K go together")
    if args.sample < 0:
        raise UsageError(f"--sample must be >= 0, got {args.sample}")
    campaign = load_campaign(args.campaign)
    name = Path(args.scenario).stem
    run = make_run(campaign, args.sample, name)
    sc = dataclasses.replace(run.scenario, noise=False) if args.no_noise else run.scenario
    drawn = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in run.params.items())
    print(f"campaign {campaign.name}, sample {args.sample}: {drawn}; {len(run.pushes)} pushes, {len(run.commands)} random commands")
    return _run_and_report(sc, run.imu_seed, args)


def cmd_campaign(args: argparse.Namespace) -> int:
    if args.target == "report":
        return _campaign_report(args)
    if args.target == "compare":
        return _campaign_compare(args)
    if args.dir is not None or args.other is not None:
        raise UsageError(
            f"unexpected argument {args.dir!r} (wheelleg campaign FILE [options], wheelleg campaign report DIR, or compare A B)"
        )
    from wheelleg.campaign import BackendUnavailable, run_campaign

    out = args.out or Path(f"campaign-{Path(args.target).stem}")
    command = " ".join(["wheelleg campaign", *sys.argv[2:]]) if sys.argv[1:2] == ["campaign"] else f"wheelleg campaign {args.target}"
    t0 = time.perf_counter()
    try:
        tally = run_campaign(
            args.target, out, samples=args.samples, backend=args.backend, jobs=args.jobs, address=args.address,
            resume=args.resume, command=command,
        )  # fmt: skip
    except BackendUnavailable as e:
        raise UsageError(str(e)) from None
    except ValueError as e:
        raise UsageError(str(e)) from None
    except KeyboardInterrupt:
        again = command if args.resume else f"{command} --resume"
        if args.out is None:
            again += f" --out {out}"
        print(f"wheelleg: interrupted; the finished runs are in {out}; continue with: {again}", file=sys.stderr)
        return 130
    print(f"{tally.text()}; {time.perf_counter() - t0:.1f} s wall")
    print(f"results: {out}  (report: wheelleg campaign report {out})")
    return 0


def _campaign_compare(args: argparse.Namespace) -> int:
    """`wheelleg campaign compare A B`: exit 0 when two results folders hold the same runs (e.g. pool vs Ray)."""
    from wheelleg.campaign.results import ResultsDir, compare

    if args.dir is None or args.other is None:
        raise UsageError("wheelleg campaign compare DIR_A DIR_B: name two results folders")
    try:
        diffs = compare(ResultsDir(args.dir), ResultsDir(args.other))
    except FileNotFoundError as e:
        raise UsageError(str(e)) from None
    for line in diffs:
        print(line)
    n = len(ResultsDir(args.dir).done())
    print(f"{n} runs in {args.dir}: " + ("identical in" if not diffs else f"{len(diffs)} differences with") + f" {args.other}")
    return 0 if not diffs else 1


def _campaign_report(args: argparse.Namespace) -> int:
    from wheelleg.campaign.report import write_report

    if args.dir is None:
        raise UsageError("wheelleg campaign report DIR: name the results folder")
    try:
        path = write_report(Path(args.dir))
    except FileNotFoundError as e:
        raise UsageError(str(e)) from None
    print(f"report: {path}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    print("wheelleg demo: the robot stands up from lying, drives at 1 m/s, turns 90°, stops (scenarios/demo.toml)")
    return _run_and_report(_load("demo"), args.seed, args)


def _suite_worker(job: tuple[str, int]) -> RunSummary:
    from wheelleg.sim import run_scenario

    path, seed = job
    return summarize(run_scenario(path, seed=seed))


def suite_paths(only: Sequence[str] | None) -> list[str]:
    """The scenario files `suite` runs: `only` (names or paths), else $WHEELLEG_SUITE, else every shipped one."""
    names = list(only or [])
    if not names and os.environ.get(SUITE_ENV):
        names = [n.strip() for n in os.environ[SUITE_ENV].split(",") if n.strip()]
    if not names:
        return [str(p) for p in scenario_paths()]
    return [str(load_scenario(n).path) for n in names]  # validates each, names the bad one


def run_suite(paths: Sequence[str], jobs: int, seeds: Sequence[int] = (0,)) -> tuple[list[RunSummary], float]:
    """Run every file at every seed in `jobs` processes; (results in file then seed order, wall time s)."""
    import concurrent.futures
    import multiprocessing

    t0 = time.perf_counter()
    work = [(p, seed) for p in paths for seed in seeds]
    if jobs <= 1:
        results = [_suite_worker(w) for w in work]
    else:
        # spawn: MuJoCo and the tqdm monitor thread make fork() unsafe
        ctx = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            results = list(pool.map(_suite_worker, work))
    return results, time.perf_counter() - t0


def _verdict(r: RunSummary, beyond: dict[str, str] | None = None) -> str:
    """PASS / FAIL; a scenario with a known_failure note is KNOWN when it fails as expected and
    XPASS when it passes (the note must then go: it counts as a failure, like pytest's strict xfail).
    On a robot folder, a failure of a scenario `beyond` explains (wheelleg.robot_dir.explain) is BEYOND."""
    if beyond and r.name in beyond and not r.passed:
        return "BEYOND"
    if r.known_failure:
        return "XPASS" if r.passed else "KNOWN"
    return "PASS" if r.passed else "FAIL"


def suite_ok(results: Sequence[RunSummary], beyond: dict[str, str] | None = None) -> bool:
    return all(_verdict(r, beyond) in ("PASS", "KNOWN", "BEYOND") for r in results)


def suite_table(results: Sequence[RunSummary], wall_s: float, jobs: int, beyond: dict[str, str] | None = None) -> str:
    lines = [f"{'scenario':24s} {'seed':>4s} {'result':6s} {'sim s':>6s} {'wall s':>7s}  failed criteria", "-" * 83]
    for r in results:
        lines.append(f"{r.name:24s} {r.seed:4d} {_verdict(r, beyond):6s} {r.sim_s:6.1f} {r.wall_s:7.2f}  {'; '.join(r.failures)}")
    verdicts = [_verdict(r, beyond) for r in results]
    lines.append("-" * 83)
    lines.append(
        f"{verdicts.count('PASS')} of {len(results)} runs pass, {verdicts.count('KNOWN')} known failures "
        f"(see their known_failure notes); {wall_s:.1f} s wall with {jobs} job(s)"
    )
    if beyond:
        failed = sorted({r.name for r in results if _verdict(r, beyond) == "BEYOND"})
        lines.append(f"{len(failed)} scenario(s) BEYOND this robot (not counted as failures); why each may not hold on it:")
        lines += [f"  {name}{'' if name in failed else ' (passed anyway)'}: {why}" for name, why in sorted(beyond.items())]
    return "\n".join(lines)


def _beyond(paths: Sequence[str]) -> dict[str, str]:
    """On a robot folder (--robot DIR): scenario name -> why it is sized for the reference robot."""
    from wheelleg import robot_dir

    robot = robot_dir.active()
    if robot is None:
        return {}
    out = {}
    for p in paths:
        sc = load_scenario(p)
        why = robot_dir.explain(robot, sc)
        if why is not None:
            out[sc.name] = why
    return out


def cmd_suite(args: argparse.Namespace) -> int:
    if args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    if args.seeds < 1:
        raise UsageError(f"--seeds must be >= 1, got {args.seeds}")
    _writable(args.markdown, "results table")
    if args.readme is not None and args.markdown is None:
        raise UsageError("--readme quotes the results table: give --markdown too")
    paths = suite_paths(args.only)
    seeds = range(args.seed, args.seed + args.seeds)
    print(f"running {len(paths)} scenarios x {len(seeds)} seed(s) in {args.jobs} process(es)...", flush=True)
    results, wall = run_suite(paths, args.jobs, seeds)
    beyond = _beyond(paths)
    print(suite_table(results, wall, args.jobs, beyond))
    if args.markdown is not None:
        command = f"wheelleg suite --seeds {args.seeds} --markdown {args.markdown}"
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        md = results_markdown(results, command)
        args.markdown.write_text(md)
        print(f"wrote {args.markdown}")
        if args.readme is not None:
            args.readme.write_text(replace_readme_figures(args.readme.read_text(), md))
            print(f"rewrote the figures section of {args.readme}")
    return 0 if suite_ok(results, beyond) else 1


def cmd_sweep(args: argparse.Namespace) -> int:
    from wheelleg.sim import drop_sweep

    _writable(args.markdown, "drop sweep table")
    cells = drop_sweep.sweep_cells()
    command = "wheelleg sweep" + (f" --markdown {args.markdown}" if args.markdown else "")
    text = drop_sweep.markdown(drop_sweep.landed(cells), len(drop_sweep.SEEDS), command, cells)
    print(text)
    if args.markdown is not None:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(text)
        print(f"wrote {args.markdown}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from wheelleg import viewer

    if args.keys:
        print(viewer.help_text())
        from wheelleg.viewer.gamepad import help_text as gamepad_help

        print(gamepad_help())
        return 0
    if args.rate not in viewer.session.RATES:
        raise UsageError(f"--rate must be one of {', '.join(map(str, viewer.session.RATES))}, got {args.rate}")
    scene, keyframe = "scene.xml", "standing"
    if args.scenario:
        sc = _load(args.scenario)
        scene, keyframe = sc.scene, sc.keyframe
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("wheelleg view opens a window and needs a display (DISPLAY is not set); try `wheelleg run --video`")
    try:
        return viewer.view(
            scene, keyframe, seed=args.seed, noise=not args.no_noise, log_path=args.log, rate=args.rate,
            gamepad=args.gamepad, serial_port=args.remote_serial,
        )  # fmt: skip
    except (OSError, ImportError) as e:  # a serial port that does not open, a missing extra
        raise UsageError(str(e)) from None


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


def cmd_robot(args: argparse.Namespace) -> int:
    """`wheelleg robot init DIR` / `wheelleg robot build DIR` (wheelleg.robot_dir)."""
    from wheelleg import robot_dir

    path = Path(args.dir)
    if args.action == "init":
        for f in robot_dir.init(path):
            print(f"wrote {f}")
        print(
            f"edit {path / robot_dir.PARAMS_FILE} (and the leg range in {path / robot_dir.DESIGN_FILE}), then: wheelleg robot build {path}"
        )
        return 0
    for line in robot_dir.build(path):
        print(line)
    print(f"use it: wheelleg suite --robot {path}   (or Simulation(robot_dir=...), wheelleg.Controller(robot=...))")
    return 0


def _use_robot(args: argparse.Namespace) -> None:
    """`--robot DIR`: this process and its workers (suite, campaign) run that robot (via $WHEELLEG_ROBOT)."""
    path = getattr(args, "robot", None)
    if path is None:
        return
    from wheelleg import robot_dir

    os.environ[robot_dir.ENV] = str(robot_dir.RobotDir.open(path).path)


def cmd_bench(args: argparse.Namespace) -> int:
    from wheelleg import bench

    return bench.main(quick=args.quick, markdown=args.markdown, cargo=args.cargo, suite_only=args.suite_only)


# -- parser ------------------------------------------------------------------------------------------------
def _robot(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", type=Path, metavar="DIR", help="a robot folder made by `wheelleg robot build` (default: the reference robot)")


def _outputs(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plot", type=Path, metavar="PNG", help="multi-panel figure of the run")
    p.add_argument("--video", type=Path, metavar="MP4", help="offscreen rendering, tracking camera, real time")
    p.add_argument("--frames", type=Path, metavar="PNG", help="six rendered frames side by side, evenly spaced in time")
    p.add_argument("--log", type=Path, metavar="NPZ", help="every logged array (wheelleg.sim.Log.load reads it)")
    p.add_argument("--rrd", type=Path, metavar="RRD", help="rerun recording: 3-D robot and time series (extra [rerun])")
    p.add_argument("--seed", type=int, default=0, help="IMU noise seed (default 0)")
    _robot(p)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wheelleg", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("list", help="the built-in scenarios, one line each")
    p = sub.add_parser("run", help="run a scenario and judge it (exit 0 only when it passes)")
    p.add_argument("scenario", metavar="SCENARIO|FILE", help="a built-in name (wheelleg list) or a .toml file")
    _outputs(p)
    p.add_argument("--no-noise", action="store_true", help="IMU noise and bias off")
    p.add_argument("--campaign", metavar="FILE", help="run the scenario as this campaign's run --sample K (robot, plant, pushes, seed)")
    p.add_argument("--sample", type=int, metavar="K", help="the campaign sample to re-run (with --campaign)")
    p = sub.add_parser("demo", help="the main job: stand up, drive, turn, stop, judged")
    _outputs(p)
    p = sub.add_parser("suite", help="every scenario in parallel processes, a results table")
    p.add_argument("--jobs", "-j", type=int, default=os.cpu_count() or 1, help="processes (default: all cores)")
    p.add_argument("--only", nargs="+", metavar="SCENARIO", help=f"a subset (also ${SUITE_ENV}=a,b,c)")
    p.add_argument("--seed", type=int, default=0, help="the first IMU-noise seed")
    p.add_argument("--seeds", type=int, default=1, metavar="N", help="run every scenario at N seeds from --seed (CI: 4)")
    p.add_argument("--markdown", type=Path, metavar="MD", help="also write the results table (results/scenarios.md)")
    p.add_argument("--readme", type=Path, metavar="README", help="and rewrite its marked figures section from the table")
    _robot(p)
    p = sub.add_parser("sweep", help="the drop sweep: platform and curb heights x roll-off speeds x 6 seeds, landed counts")
    p.add_argument("--markdown", type=Path, metavar="MD", help="also write the table (results/drop_sweep.md)")
    p = sub.add_parser("view", help="MuJoCo viewer in real time, driven through the emulated DT7 remote (keys, gamepad, DR16)")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO|FILE", help="take its scene and start pose (commands are yours)")
    p.add_argument("--keys", action="store_true", help="print the key and gamepad map and exit")
    p.add_argument("--log", type=Path, metavar="NPZ", help="write the run's log when the window closes (wheelleg.sim.Log)")
    p.add_argument("--rate", type=float, default=1.0, help="real-time factor at the start (0.125 ... 2; F11/F12 change it)")
    p.add_argument("--gamepad", action="store_true", help="also drive with a USB gamepad (SDL via pygame, extra [view])")
    p.add_argument("--remote-serial", metavar="PORT", help="a real DR16 receiver on a serial adapter (e.g. /dev/ttyUSB0; extra [view])")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-noise", action="store_true")
    _robot(p)
    p = sub.add_parser(
        "campaign",
        help="robustness campaign: randomized robots and pushes over scenarios (or: campaign report DIR)",
        description="wheelleg campaign FILE [options] runs a campaign file (format: wheelleg.campaign.spec); "
        "wheelleg campaign report DIR writes DIR/report.md with its plots; wheelleg campaign compare A B "
        "checks that two results folders hold the same runs (exit 0) — e.g. the local pool's and Ray's.",
    )
    p.add_argument("target", metavar="FILE|report|compare", help="a campaign .toml file, `report` or `compare`")
    p.add_argument("dir", nargs="?", metavar="DIR", help="with `report`: the results folder; with `compare`: the first")
    p.add_argument("other", nargs="?", metavar="DIR_B", help="with `compare`: the second results folder")
    p.add_argument("--samples", type=int, metavar="N", help="robots to draw (default: the file's `samples`)")
    p.add_argument("--backend", choices=("local", "ray"), default="local", help="local process pool (default) or Ray")
    p.add_argument("--address", metavar="ADDR", help="Ray cluster address (default: start a local Ray instance)")
    p.add_argument("--jobs", "-j", type=int, default=os.cpu_count() or 1, help="processes / Ray CPUs (default: all cores)")
    p.add_argument("--out", type=Path, metavar="DIR", help="results folder (default ./campaign-NAME)")
    p.add_argument("--resume", action="store_true", help="continue the campaign in --out: skip the runs already written")
    _robot(p)
    p = sub.add_parser("robot", help="your own robot as a folder: `robot init DIR` (copy the reference files), `robot build DIR`")
    p.add_argument("action", choices=("init", "build"), help="init: params.toml and design.toml to edit; build: model, gains, data file")
    p.add_argument("dir", type=Path, metavar="DIR", help="the robot folder")
    sub.add_parser("design", help="the LQR gain design (python -m lqr_design; arguments are forwarded)", add_help=False)
    p = sub.add_parser("bench", help="benchmarks, each as a ratio to a baseline of the same run")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (the figures get noisier)")
    p.add_argument("--markdown", type=Path, metavar="MD", help="also write the table (e.g. BENCHMARKS.md)")
    p.add_argument("--cargo", action="store_true", help="also run `cargo bench -p wheelleg-core` (criterion) and report it")
    p.add_argument("--suite-only", nargs="+", metavar="SCENARIO", help="the scenarios of the suite figure (default all)")
    return parser


COMMANDS = {"list": cmd_list, "run": cmd_run, "demo": cmd_demo, "suite": cmd_suite, "sweep": cmd_sweep, "view": cmd_view,
            "bench": cmd_bench, "campaign": cmd_campaign, "robot": cmd_robot}  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv[:1] == ["design"]:
            return cmd_design(argv[1:])  # argparse of lqr_design sees its own options, --help included
        args = build_parser().parse_args(argv)
        _use_robot(args)
        return COMMANDS[args.command](args)
    except (ScenarioError, UsageError, RobotDirError, ParamError) as e:
        print(f"wheelleg: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wheelleg: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `wheelleg list | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
