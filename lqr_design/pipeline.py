"""The whole design: MJCF -> model -> sweep -> fits -> Rust source."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from threadpoolctl import threadpool_limits

from wheelleg.robot_params import check_leg_range

from .config import DesignConfig, load_config
from .delay import LatencyCheck, latency_check
from .errors import DesignError
from .export import format_rust, inputs_digest, render, render_data
from .fit import FitResult, eval_f32, fit_and_check
from .model import linearize_many
from .params import MjcfRobot
from .sweep import Sweep, lqr_sweep

REPO = Path(__file__).resolve().parent.parent
DEFAULT_MODEL = REPO / "models" / "wheelleg.xml"
DEFAULT_CONFIG = REPO / "lqr_design" / "config.toml"
DEFAULT_OUT = REPO / "rust" / "core" / "src" / "gains.rs"


@dataclass(frozen=True)
class Design:
    robot: MjcfRobot
    config: DesignConfig
    sweep: Sweep
    fit: FitResult
    latency: LatencyCheck  # the fitted gains at the sweep's leg lengths, actual latency varied
    rust: str  # rustfmt-formatted gains.rs
    data: str  # the same gains and constants as JSON (a robot folder's robot.json)
    seconds: float  # wall time, MJCF load -> formatted source


def check_range(robot: MjcfRobot, cfg: DesignConfig) -> None:
    """The leg range inside the reachable workspace (symmetric leg between the thigh stop and
    the hip joint limit) and around the standing leg length; ParamError proposes a range."""
    c = robot.constants
    check_leg_range(cfg.path, cfg.l0_min_m, cfg.l0_max_m, c.l0_reach_m, c.standing_l0_m)


def run_design(model_path: Path = DEFAULT_MODEL, config_path: Path = DEFAULT_CONFIG) -> Design:
    # The design is thousands of small (8x8) products and exponentials: one BLAS thread (a threaded
    # BLAS on a loaded machine made each 8x8 expm take 5 ms instead of 10 us).
    with threadpool_limits(limits=1, user_api="blas"):
        return _run_design(model_path, config_path)


def _run_design(model_path: Path, config_path: Path) -> Design:
    t0 = time.perf_counter()
    robot = MjcfRobot(model_path)
    c = robot.constants
    cfg = load_config(config_path).scaled_to(c.total_mass_kg, c.standing_l0_m)
    check_range(robot, cfg)
    grid, check = cfg.l0_grid_m, cfg.l0_check_m
    hip = cfg.hip_rotor_inertia
    a, b = linearize_many([robot.plant(l0, hip) for l0 in grid])
    sweep = lqr_sweep(grid, a, b, cfg.q, cfg.r, cfg.delay)
    ca_, cb_ = linearize_many([robot.plant(l0, hip) for l0 in check])
    fit = fit_and_check(grid, sweep.k, check, ca_, cb_, cfg.delay)
    lat = check_latency(grid, a, b, fit, cfg)
    digest = inputs_digest(robot.xml_bytes, cfg.raw)
    # Share of the leg's weight the wheel carries (lever rule about the leg CoM),
    # at the middle of the range: the support-force estimate needs it.
    mid = robot.leg_at(0.5 * (cfg.l0_min_m + cfg.l0_max_m))
    leg_at_wheel_kg = robot.constants.leg_mass_kg * mid.com_to_hip_m / mid.l0_m
    values = (fit.coeffs32, cfg.delay.control_period_s, cfg.l0_min_m, cfg.l0_max_m, robot.constants, leg_at_wheel_kg, digest)
    text = format_rust(render(*values), cwd=REPO)
    return Design(robot, cfg, sweep, fit, lat, text, render_data(*values), time.perf_counter() - t0)


def check_latency(grid, a, b, fit: FitResult, cfg: DesignConfig) -> LatencyCheck:
    """The fitted gains at every latency of [delay]'s checked range (the design latency itself is
    fit_and_check's): an unstable case is refused (DesignError naming the latencies), for every
    robot — the campaigns and the real CAN motors give any latency of the range."""
    lat = latency_check(grid, a, b, eval_f32(fit.coeffs32, grid), cfg.delay.control_period_s, cfg.delay.check_latencies_s)
    bad = lat.unstable_s
    if len(bad):
        shown = ", ".join(f"{1e3 * t[0]:.2f}/{1e3 * t[1]:.2f}" for t in bad[:8])
        radius, l0, _ = lat.worst
        k, m = cfg.scale
        raise DesignError(
            f"the loop is unstable at {len(bad)} of the checked latencies (wheel/hips, ms): {shown}"
            f"{' …' if len(bad) > 8 else ''} (worst |z| {radius:.4f} at L0 {l0:.3f} m; weights scaled by "
            f"length {k:.3f}, mass {m:.3f}); raise [lqr.r] or lower [lqr.q] in {cfg.path}, or narrow [delay] "
            "check_latency_max_s"
        )
    return lat
