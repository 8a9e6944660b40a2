"""`wheelleg bench`: every figure as a ratio to a baseline measured in the same run, on this machine.

1. the core's balance step against the numpy reference of the same kinematics + LQR + VMC
   (`wheelleg.reference`); the core through `Controller.step_flat` (one float32 vector), and with
   ``--cargo`` natively (criterion, rust/core/benches/step.rs);
2. one `Controller.step` through pyo3 with its conversions (a `SensorFrame` built from Python lists
   and a `Command`) against `step_flat`;
3. the SIL closed loop, µs per simulated ms, against bare `mj_step` on the same model
   (benchmarks/bench_sil.py's measurements);
4. the design pipeline end to end against loading the MJCF + one `control.lqr` (benchmarks/bench_design.py);
5. the scenario suite's wall time with one process against two.

Items 3 and 4 read the benchmark scripts of a checkout (found beside the package or above the
working directory); without one they are reported as skipped.
"""

from __future__ import annotations

import datetime
import importlib.util
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import time
import timeit
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Figure:
    item: str
    value: float
    unit: str
    baseline_name: str
    baseline: float
    note: str = ""

    @property
    def ratio(self) -> float:
        return self.value / self.baseline if self.baseline > 0 else math.nan


#: BENCHMARKS.md from this marker on is written by other scripts and kept when `--markdown` rewrites the file.
APPENDED = "<!-- appended: "


def write_section(path: Path, marker: str, text: str) -> None:
    """Replace the section of `path` that starts with `marker` (up to the next appended section) by
    `text` (which starts with `marker`), or append it: each benchmark script owns one section."""
    old = path.read_text() if path.is_file() else ""
    if marker in old:
        head, tail = old.split(marker, 1)
        rest = tail.split(APPENDED, 1)
        after = APPENDED + rest[1] if len(rest) == 2 else ""
        new = head + text + ("\n" + after if after else "")
    else:
        new = old.rstrip("\n") + "\n\n" + text
    path.write_text(new)
    print(f"written: {path}")


def checkout_root() -> Path | None:
    """The repository root (holds benchmarks/ and lqr_design/), if this runs from or inside a checkout."""
    candidates = [Path(__file__).resolve().parents[2], *[Path.cwd(), *Path.cwd().parents]]
    for c in candidates:
        if (c / "benchmarks" / "bench_sil.py").is_file() and (c / "lqr_design").is_dir():
            return c
    return None


def _script(root: Path, name: str):
    spec = importlib.util.spec_from_file_location(f"_wheelleg_bench_{name}", root / "benchmarks" / f"{name}.py")
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load benchmarks/{name}.py from {root}")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _per_call_s(fn, number: int, repeats: int = 5) -> float:
    """Best of `repeats` timings of `number` calls, s per call."""
    return min(timeit.repeat(fn, number=number, repeat=repeats)) / number


def _balancing_inputs():
    """A sensor vector and command of the robot balancing in the simulation (after 1 s standing)."""
    from wheelleg.sim import Simulation

    sim = Simulation("scene.xml", seed=0)
    sim.reset("standing")
    sim.set_command(enable=True)
    log = sim.run(1.0)
    return sim, log


def bench_step(quick: bool) -> list[Figure]:
    import wheelleg
    from wheelleg import reference

    sim, log = _balancing_inputs()
    n = 2000 if quick else 20000
    ctrl = wheelleg.Controller()
    cmd = wheelleg.Command(enable=True)
    a, v, t = (log[f"sensor_motor_{q}"][-1] for q in ("angle_rad", "velocity_rad_s", "torque_nm"))
    imu = [log[f"sensor_imu_{q}"][-1] for q in ("quat_wxyz", "gyro_rad_s", "accel_m_s2")]
    # the last period's readings in SENSOR_LAYOUT order: hip blocks, wheel blocks, IMU
    flat = np.concatenate([a[:4], v[:4], t[:4], a[4:], v[4:], t[4:], *imu]).astype(np.float32)
    fresh = np.ones(7, dtype=bool)
    for _ in range(600):  # into Balance
        ctrl.step_flat(flat, fresh, cmd, 0.002)
    core_s = _per_call_s(lambda: ctrl.step_flat(flat, fresh, cmd, 0.002), n)

    angle, vel = log["sensor_motor_angle_rad"][-1], log["sensor_motor_velocity_rad_s"][-1]
    quat, gyro = log["sensor_imu_quat_wxyz"][-1], log["sensor_imu_gyro_rad_s"][-1]
    ref_s = _per_call_s(lambda: reference.step(angle, vel, quat, gyro), max(200, n // 20))
    fig1 = Figure(
        "1. balance step: numpy reference (both legs)", ref_s * 1e9, "ns/call",
        "core step via step_flat", core_s * 1e9,
        "the core's time includes the pyo3 call (a few hundred ns); --cargo gives it natively",
    )  # fmt: skip

    fields = {k: list(v) for k, v in _frame_fields(flat).items()}

    def full_step():
        frame = wheelleg.SensorFrame(**fields, fresh=[True] * 7)
        ctrl.step(frame, wheelleg.Command(enable=True, speed_m_s=0.0), 0.002)

    pyo3_s = _per_call_s(full_step, n)
    fig2 = Figure("2. Controller.step via pyo3, with SensorFrame + Command built", pyo3_s * 1e9, "ns/call",
                  "step_flat", core_s * 1e9)  # fmt: skip
    return [fig1, fig2]


def _frame_fields(flat: np.ndarray) -> dict[str, list[float]]:
    """SensorFrame keyword arrays from a SENSOR_LAYOUT vector (hips, wheels, IMU blocks)."""
    f = [float(x) for x in flat]
    return {
        "hip_angle_rad": f[0:4], "hip_velocity_rad_s": f[4:8], "hip_torque_nm": f[8:12],
        "wheel_angle_rad": f[12:14], "wheel_velocity_rad_s": f[14:16], "wheel_torque_nm": f[16:18],
        "imu_quat_wxyz": f[18:22], "imu_gyro_rad_s": f[22:25], "imu_accel_m_s2": f[25:28],
    }  # fmt: skip


def bench_sil(root: Path | None, quick: bool) -> list[Figure]:
    if root is None:
        return [Figure("3. SIL closed loop", math.nan, "µs/sim ms", "bare physics", math.nan, "skipped: needs a checkout")]
    mod = _script(root, "bench_sil")
    seconds = 1.0 if quick else 3.0
    bare_nominal, err_nominal = mod.replay(seconds)
    bare_fault, err_fault = mod.replay(seconds, fault=True)
    runs = {
        "bare": bare_nominal,
        "loop": mod.closed_loop(seconds),
        "bare_fault": bare_fault,
        "loop_fault": mod.closed_loop(seconds, fault=True),
        "python_ctrl": mod.closed_loop(seconds, controller=mod.CoreFromPython()),
    }
    us = mod.interleaved(runs, seconds, repeats=3 if quick else 7)
    base = "bare physics: the loop's trajectory replayed by mujoco.rollout"
    ms_per_period = 2.0  # 500 Hz: µs per simulated ms × 2 = µs per control period
    return [
        Figure("3. SIL loop (rust/sil), Rust controller at 500 Hz, nominal (per simulated ms)", us["loop"], "µs", base, us["bare"],
               f"target: ≤ 1.20×; replay ends {err_nominal():.0e} from the loop's state"),
        Figure("3b. SIL loop, fault: codec bus + 20 % CAN loss, 500 Hz", us["loop_fault"], "µs", base, us["bare_fault"],
               f"target: ≤ 1.20×; replay ends {err_fault():.0e} from the loop's state"),
        Figure("3c. SIL loop, the core controller called from Python per period", us["python_ctrl"] * ms_per_period, "µs/period",
               "Rust controller in the loop", us["loop"] * ms_per_period, "a Python controller gets every plant feature at this cost"),
    ]  # fmt: skip


def bench_design(root: Path | None, quick: bool) -> list[Figure]:
    if root is None:
        return [Figure("4. design pipeline", math.nan, "ms", "MJCF + one lqr", math.nan, "skipped: needs a checkout")]
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    try:
        mod = _script(root, "bench_design")
    except ImportError as e:
        return [Figure("4. design pipeline", math.nan, "ms", "MJCF + one lqr", math.nan, f"skipped: {e} (extra [design])")]
    from lqr_design import run_design
    from lqr_design.config import load_config
    from lqr_design.pipeline import DEFAULT_CONFIG

    repeats = 2 if quick else 5
    design = run_design()  # warm-up: imports, CasADi function build
    cfg = load_config(DEFAULT_CONFIG)
    i = len(design.sweep.l0_m) // 2
    base = statistics.median(mod.baseline(design.sweep.a[i], design.sweep.b[i], cfg.q, cfg.r) for _ in range(repeats))
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_design()
        runs.append(time.perf_counter() - t0)
    return [Figure("4. design pipeline, MJCF → gains.rs text", statistics.median(runs) * 1e3, "ms",
                   "MJCF load + one control.lqr", base * 1e3, "target: < 3 s")]  # fmt: skip


def bench_suite(only: list[str] | None) -> list[Figure]:
    from wheelleg.cli import run_suite, suite_paths

    paths = suite_paths(only)
    _, one = run_suite(paths, 1)
    _, two = run_suite(paths, 2)
    return [Figure(f"5. suite of {len(paths)} scenarios, --jobs 1 (wall)", one, "s", "--jobs 2", two,
                   "ratio = speed-up from a second process (spawn start-up included)")]  # fmt: skip


def bench_cargo(root: Path | None) -> list[Figure]:
    """criterion's medians from `cargo bench` (rust/core/benches/step.rs)."""
    if root is None or not (root / "rust" / "core" / "benches" / "step.rs").is_file():
        return [Figure("criterion", math.nan, "ns", "", math.nan, "skipped: needs a checkout with cargo")]
    out = subprocess.run(
        ["cargo", "bench", "-p", "wheelleg-core", "--bench", "step", "--", "--warm-up-time", "1", "--measurement-time", "3"],
        cwd=root, capture_output=True, text=True,
    )  # fmt: skip
    if out.returncode != 0:
        return [Figure("criterion", math.nan, "ns", "", math.nan, f"cargo bench failed: {out.stderr.strip()[-300:]}")]
    t = parse_criterion(out.stdout)
    return [
        Figure("criterion: Controller::step (native)", t["controller/Controller::step"], "ns/call",
               "copy of the inputs", t["controller/baseline: copy the inputs"]),
        Figure("criterion: FiveBar forward + jacobian", t["fivebar/forward + jacobian"], "ns/call",
               "forward alone", t["fivebar/baseline: forward"]),
    ]  # fmt: skip


_UNITS_NS = {"ps": 1e-3, "ns": 1.0, "µs": 1e3, "us": 1e3, "ms": 1e6, "s": 1e9}


def parse_criterion(text: str) -> dict[str, float]:
    """Benchmark id → median time (ns) from criterion's console output ("id  time: [lo mid hi]")."""
    out = {}
    pattern = re.compile(r"^(\S.*?)\s*\n?\s*time:\s*\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", re.M)
    for m in pattern.finditer(text):
        out[m.group(1).strip()] = float(m.group(2)) * _UNITS_NS[m.group(3)]
    return out


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return (
        f"{cpu}, {os.cpu_count()} CPUs (nproc), {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}, load average at start {load}"
    )


def table(figs: list[Figure]) -> str:
    lines = ["| figure | value | baseline | baseline value | ratio | note |", "|---|---|---|---|---|---|"]
    for f in figs:
        val = "—" if math.isnan(f.value) else f"{f.value:,.1f} {f.unit}"
        base = "—" if math.isnan(f.baseline) else f"{f.baseline:,.1f} {f.unit}"
        ratio = "—" if math.isnan(f.ratio) else f"{f.ratio:.2f}×"
        lines.append(f"| {f.item} | {val} | {f.baseline_name} | {base} | {ratio} | {f.note} |")
    return "\n".join(lines)


def main(quick: bool = False, markdown: Path | None = None, cargo: bool = False, suite_only: list[str] | None = None) -> int:
    import mujoco

    import wheelleg

    root = checkout_root()
    print(f"wheelleg bench on {machine()}; MuJoCo {mujoco.__version__}, wheelleg {wheelleg.__version__}", flush=True)
    figs: list[Figure] = []
    for name, fn in (
        ("core step", lambda: bench_step(quick)),
        ("SIL", lambda: bench_sil(root, quick)),
        ("design", lambda: bench_design(root, quick)),
        ("suite", lambda: bench_suite(suite_only)),
        *((("cargo bench", lambda: bench_cargo(root)),) if cargo else ()),
    ):
        print(f"  measuring: {name}...", flush=True)
        figs.extend(fn())
    text = table(figs)
    print(text)
    if markdown is not None:
        date = datetime.date.today().isoformat()
        body = (
            "# Benchmarks\n\n"
            f"Latest figures, measured {date} on {machine()}; MuJoCo {mujoco.__version__}.\n"
            "Each figure is a ratio to a baseline measured in the same run (`wheelleg bench`; the\n"
            "criterion rows from `wheelleg bench --cargo`, i.e. `cargo bench -p wheelleg-core --bench step`).\n\n"
            f"{text}\n\n"
            "Ratios are what to compare across machines; absolute times on a shared machine move with its load.\n"
        )
        # sections other scripts append (benchmarks/bench_campaign.py) stay
        old = markdown.read_text() if markdown.is_file() else ""
        appended = old[old.index(APPENDED) :] if APPENDED in old else ""
        markdown.write_text(body + ("\n" + appended if appended else ""))
        print(f"written: {markdown}")
    return 0
