"""One run of a campaign: (campaign, sample index, scenario) → the Scenario to run and what was drawn.

Pure: the same arguments give the same Scenario on any machine (the seeding rules are in
wheelleg.campaign.spec). Nothing here touches MuJoCo.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from wheelleg.campaign.spec import IMU_SEED_MAX, Campaign, Distribution, name_hash
from wheelleg.sim.plant_model import RULES as MODEL_RULES
from wheelleg.sim.scenario import CommandEvent, Disturbance, Scenario
from wheelleg.sim.variant import RobotVariant


@dataclass(frozen=True)
class Run:
    """A campaign run: the scenario as it will be run and the values drawn for it."""

    sample: int
    scenario: Scenario
    imu_seed: int
    params: dict[str, Any]  # robot.X / plant.X / imu_seed → value (the sampled ones)
    pushes: tuple[Disturbance, ...]
    commands: tuple[CommandEvent, ...]

    @property
    def summary(self) -> dict[str, float]:
        """Disturbance figures of the run (for the results table and the failure ranking)."""
        peak = max((float(np.linalg.norm(p.vector)) for p in self.pushes), default=0.0)
        impulse = sum(float(np.linalg.norm(p.vector)) * p.duration_s for p in self.pushes)
        return {"push_count": float(len(self.pushes)), "push_peak_force_n": peak, "push_total_impulse_n_s": impulse}


def rng(campaign: Campaign, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(campaign.seed, spawn_key=key))


def draw(d: Distribution, g: np.random.Generator) -> Any:
    """One value of a distribution (Python scalars, so results and TOML agree)."""
    if d.dist == "fixed":
        return d.values[0]
    if d.dist == "choice":
        v = d.values[int(g.integers(len(d.values)))]
        return v
    if d.dist == "uniform" and d.integer:
        return int(g.integers(int(d.low), int(d.high), endpoint=True))
    if d.dist == "uniform":
        return float(g.uniform(d.low, d.high))
    if d.dist == "loguniform":
        return float(math.exp(g.uniform(math.log(d.low), math.log(d.high))))
    # normal truncated to [low, high] by inverse CDF (one draw, no rejection loop)
    from scipy.special import ndtr, ndtri

    a, b = ndtr((d.low - d.mean) / d.std), ndtr((d.high - d.mean) / d.std)
    return float(np.clip(d.mean + d.std * ndtri(g.uniform(a, b)), d.low, d.high))


def make_run(campaign: Campaign, sample: int, scenario_name: str) -> Run:
    """The run `sample` of scenario `scenario_name` (a pure function of its arguments; defined for every
    sample >= 0, also beyond the file's `samples`, which `--samples` overrides)."""
    if sample < 0:
        raise ValueError(f"{campaign.path}: sample must be >= 0, got {sample}")
    base = campaign.scenario(scenario_name)
    h = name_hash(base.name)
    params: dict[str, Any] = {}
    robot = dict(base.robot.to_dict()) if base.robot is not None else {}
    for key, d in campaign.robot.items():
        robot[key] = _draw_key(campaign, sample, f"robot.{key}", d, params)
    plant = {}
    for key, d in campaign.plant.items():
        plant[key] = _draw_key(campaign, sample, f"plant.{key}", d, params)
    g_seed = rng(campaign, sample, h, name_hash("imu_seed"))
    imu_seed = int(draw(campaign.imu_seed, g_seed)) if campaign.imu_seed else int(g_seed.integers(IMU_SEED_MAX, endpoint=True))
    params["imu_seed"] = imu_seed
    pushes = _pushes(campaign, sample, base)
    commands = _commands(campaign, sample, base)
    # the imperfection models are fields of the scenario's PlantModel, the rest Scenario fields
    models = {k: v for k, v in plant.items() if k in MODEL_RULES}
    if "latency_periods" in plant:
        models.setdefault("latency_s", None)  # whole periods drawn: the scenario's latency as a time gives way
    calibration_seed = int(rng(campaign, sample, name_hash("calibration")).integers(IMU_SEED_MAX, endpoint=True))
    scenario = dataclasses.replace(
        base,
        **(_pushed_criteria(base) if pushes else {}),
        calibration=campaign.calibration or base.calibration,
        calibration_seed=calibration_seed,
        robot=RobotVariant(**robot) if robot else None,
        disturbances=base.disturbances + pushes,
        commands=tuple(sorted(base.commands + commands, key=lambda c: c.t_s)),
        plant_model=dataclasses.replace(base.plant_model, **models),
        **{k: v for k, v in plant.items() if k not in MODEL_RULES},
    )
    return Run(sample, scenario, imu_seed, params, pushes, commands)


def _pushed_criteria(sc: Scenario) -> dict[str, Any]:
    """A pushed run's criteria and figures: those marked when_pushed = "recorded" become figures."""
    recorded = tuple(c.recorded() for c in sc.criteria if c.when_pushed == "recorded")
    return {"criteria": tuple(c for c in sc.criteria if c.when_pushed != "recorded"), "figures": sc.figures + recorded}


def _draw_key(campaign: Campaign, sample: int, name: str, d: Distribution, params: dict[str, Any]) -> Any:
    """The value of key `name` ("robot.X" / "plant.X") for `sample`, recording what was sampled in `params`;
    a vector key's distribution draws each element from its own stream ("name[i]")."""
    if d.length and d.dist != "fixed":
        values = tuple(draw(d, rng(campaign, sample, name_hash(f"{name}[{i}]"))) for i in range(d.length))
        params.update({f"{name}[{i}]": v for i, v in enumerate(values)})
        return values
    value = draw(d, rng(campaign, sample, name_hash(name)))
    if d.dist != "fixed":
        params[name] = value
    return value


def _pushes(campaign: Campaign, sample: int, sc: Scenario) -> tuple[Disturbance, ...]:
    p = campaign.pushes
    if p is None or (p.scenarios is not None and sc.name not in p.scenarios):
        return ()
    g = rng(campaign, sample, name_hash(sc.name), name_hash("pushes"))
    if g.uniform() >= p.probability:
        return ()
    out = []
    t = p.start_s + g.uniform(*p.interval_s)
    while True:
        duration = float(g.uniform(*p.duration_s))
        if t + duration > sc.duration_s:
            break
        force = float(g.uniform(*p.force_n))
        azimuth = float(g.uniform(0.0, 2.0 * math.pi))
        vec = (force * math.cos(azimuth), force * math.sin(azimuth), 0.0)
        out.append(Disturbance("force", float(t), vec, duration, "base"))
        t += duration + float(g.uniform(*p.interval_s))
    return tuple(out)


def _commands(campaign: Campaign, sample: int, sc: Scenario) -> tuple[CommandEvent, ...]:
    c = campaign.commands
    if c is None or sc.name not in c.scenarios:
        return ()
    g = rng(campaign, sample, name_hash(sc.name), name_hash("commands"))
    out = []
    t = c.start_s
    while t < sc.duration_s:
        fields = {k: float(g.uniform(lo, hi)) for k, (lo, hi) in c.ranges.items()}
        out.append(CommandEvent(float(t), fields, c.ramp_s))
        t += float(g.uniform(*c.interval_s))
    return tuple(out)
