"""N robots stepped in Rust, `frame_skip` control periods per step: what the single and the vector env share.

Each robot is a `wheelleg.sim.Simulation` of one campaign run (`make_run(campaign, sample,
scenario)`: its robot variant, plant knobs, IMU seed, pushes and set points), built by the
scenario code (`scenario_simulation`, `scenario_events`), so an episode is the run
`wheelleg run SCENARIO --campaign FILE --sample K` makes. A step applies the scenario
events due, then `wheelleg._native.BatchStepper.step` runs `frame_skip` periods of every robot
with its action held (GIL released, the calling thread and a persistent pool sharing the robots, each
robot's periods in one go) and writes the observations as one float32 array. A scenario event
due inside a step's periods splits the step there (the events land on the period they name,
whatever `frame_skip`), and a step never runs past the episode's end.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import wheelleg
from wheelleg import _native, motors
from wheelleg.campaign.sampling import make_run
from wheelleg.campaign.spec import Campaign, load_campaign, remote_ranges
from wheelleg.gym.tasks import COMMAND_INDEX, TRUTH_SLICES, Task
from wheelleg.sim.metrics import fallen
from wheelleg.sim.plant import MOTOR_JOINTS
from wheelleg.sim.scenario import scenario_events, scenario_simulation
from wheelleg.sim.simulation import COMMAND_FIELDS, Simulation

ACTION_MODES = ("torque", "residual", "command")
#: "command" mode: the action's elements, each in [-1, 1], mapped piecewise linearly onto the remote's
#: range of the field with 0 at the default command (COMMAND_FIELDS: at rest, standing leg length),
#: -1 at the range's low end, +1 at its high end; jump: > 0 asks for a jump; enable and
#: turn_compensation stay on.
COMMAND_ACTION_FIELDS = ("speed_m_s", "yaw_rate_rad_s", "leg_length_m", "pitch_rad", "roll_rad", "jump")
#: each motor's peak torque (models/params.toml via wheelleg.motors), N·m: a normalised torque of 1
PEAK_TORQUE_NM = np.array([motors.ACTUATOR_MOTORS[j].peak_torque_nm for j in MOTOR_JOINTS])
N_COMMAND = len(COMMAND_FIELDS)


def observation_names(telemetry: bool) -> tuple[str, ...]:
    """The observation vector's elements, in order."""
    names = []
    for name, width in _native.SENSOR_COLUMNS:
        names += [f"sensor_{name}[{i}]" if width > 1 else f"sensor_{name}" for i in range(width)]
    names += [f"fresh[{d}]" for d in (*MOTOR_JOINTS, "imu")]
    names += [f"command_{k}" for k in COMMAND_FIELDS]
    if telemetry:
        names += [f"telemetry_{k}" for k in wheelleg.TELEMETRY_NAMES]
    return tuple(names)


def _command_scale() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Low end, default and high end of each float field of COMMAND_ACTION_FIELDS (the remote's ranges)."""
    r = remote_ranges()
    fields = COMMAND_ACTION_FIELDS[:-1]
    lo = np.array([r[k][0] for k in fields])
    hi = np.array([r[k][1] for k in fields])
    default = np.array([float(COMMAND_FIELDS[k]) for k in fields])
    return lo, default, hi


@dataclass
class Episode:
    sim: Simulation
    controller: wheelleg.Controller
    sample: int
    events: list[tuple[int, Callable[[], None]]]
    next_event: int
    end_period: int


class RobotBatch:
    """N robots of one task; `start(i, sample)` begins robot i's episode, `step(actions)` runs a period of all."""

    def __init__(
        self,
        task: Task,
        n: int,
        mode: str,
        campaign: str | Path | None,
        scenario: str | None,
        controller: dict[str, Any] | None,
        residual_scale: float,
        telemetry: bool,
        episode_s: float | None,
        threads: int,
        frame_skip: int = 1,
    ) -> None:
        if mode not in ACTION_MODES:
            raise ValueError(f"action mode must be one of {', '.join(ACTION_MODES)}, got {mode!r}")
        if telemetry and mode == "torque":
            raise ValueError('telemetry=True needs a controller in the loop: action mode "residual" or "command"')
        if not isinstance(frame_skip, (int, np.integer)) or isinstance(frame_skip, bool) or frame_skip < 1:
            raise ValueError(f"frame_skip must be a whole number of control periods >= 1, got {frame_skip!r}")
        self.frame_skip = int(frame_skip)
        if not residual_scale > 0.0:
            raise ValueError(f"residual_scale must be > 0 (a share of each motor's peak torque), got {residual_scale!r}")
        self.task = task
        self.n = n
        self.mode = mode
        self.campaign: Campaign = load_campaign(campaign if campaign is not None else task.campaign)
        self.scenario = scenario if scenario is not None else self.campaign.scenarios[0].name
        base = self.campaign.scenario(self.scenario)
        if base.command_source != "command":
            raise ValueError(
                f'{self.campaign.path}: scenario {base.name} takes its command from the remote; the gym needs command_source = "command"'
            )
        self.duration_s = base.duration_s if episode_s is None else float(episode_s)
        if not 0.0 < self.duration_s <= base.duration_s:
            raise ValueError(f"episode_s must be in (0, {base.duration_s:g}] s (scenario {base.name}'s duration), got {episode_s!r}")
        self.controller_config = dict(controller or {})
        wheelleg.Controller(**self.controller_config)  # a bad tunable fails here, not at the first episode
        self.residual_scale = float(residual_scale)
        self.telemetry = telemetry
        self.threads = max(1, int(threads))
        self.episodes: list[Episode | None] = [None] * n
        # per robot, for the stepper and the vectorised checks (set by `start`)
        self._plants: list[Any] = [None] * n
        self._streams: list[Any] = [None] * n
        self._controllers: list[wheelleg.Controller | None] = [None] * n
        self._period = np.zeros(n, dtype=np.int64)  # periods run since the episode began
        self._next_due = np.full(n, np.iinfo(np.int64).max)  # period of the next scenario event
        self._end = np.zeros(n, dtype=np.int64)
        self._sample = np.zeros(n, dtype=np.int64)
        self._lo, self._default, self._hi = _command_scale()
        self._unstarted = True
        if _native.BatchStepper.observation_len(telemetry) != len(observation_names(telemetry)):
            raise RuntimeError(
                f"wheelleg._native.BatchStepper writes observations of {_native.BatchStepper.observation_len(telemetry)} "
                f"values, observation_names has {len(observation_names(telemetry))}: rebuild the extension"
            )
        #: the batch's worker threads (a persistent pool in Rust, GIL released while stepping)
        self._stepper = _native.BatchStepper(self.threads)
        self._contact, self._phi, self._roll = (
            TRUTH_SLICES[k].start for k in ("truth_body_ground_contact", "truth_phi_rad", "truth_roll_rad")
        )

    def close(self) -> None:
        """Ends the worker threads (a stepper on the calling thread alone stays, so nothing dangles)."""
        self._stepper = _native.BatchStepper(1)

    # -- episodes ------------------------------------------------------------------------------
    def start(self, i: int, sample: int) -> None:
        """Robot i begins the campaign run `sample` (its first period is run by the next `step`)."""
        run = make_run(self.campaign, sample, self.scenario)
        sc = run.scenario
        ctrl = wheelleg.Controller(**self.controller_config)
        sim = scenario_simulation(sc, run.imu_seed, ctrl)
        ep = Episode(sim, ctrl, sample, scenario_events(sim, sc), 0, round(self.duration_s * sc.control_hz))
        self.episodes[i] = ep
        self._plants[i], self._streams[i] = sim.plant, sim._streams
        self._controllers[i] = None if self.mode == "torque" else ctrl
        self._period[i], self._end[i], self._sample[i] = 0, ep.end_period, sample
        self._next_due[i] = ep.events[0][0] if ep.events else np.iinfo(np.int64).max

    def _apply_events(self, i: int) -> None:
        """Robot i's scenario events due before its next period, then the period of the next one."""
        ep = self.episodes[i]
        assert ep is not None
        k = int(self._period[i])
        while ep.next_event < len(ep.events) and ep.events[ep.next_event][0] <= k:
            ep.events[ep.next_event][1]()
            ep.next_event += 1
        self._next_due[i] = ep.events[ep.next_event][0] if ep.next_event < len(ep.events) else np.iinfo(np.int64).max

    # -- actions -------------------------------------------------------------------------------
    def neutral_actions(self, n: int) -> np.ndarray:
        """The action that adds nothing: zero torque / zero residual / the neutral command."""
        return np.zeros((n, len(COMMAND_ACTION_FIELDS) if self.mode == "command" else len(MOTOR_JOINTS)), dtype=np.float32)

    def _physical(self, actions: np.ndarray) -> np.ndarray:
        a = np.asarray(actions, dtype=float)
        a = np.minimum(np.maximum(a, -1.0), 1.0)  # np.clip, without its Python-level dispatch per step
        if self.mode == "torque":
            return a * PEAK_TORQUE_NM
        if self.mode == "residual":
            return a * (self.residual_scale * PEAK_TORQUE_NM)
        cmd = np.empty((len(a), N_COMMAND))
        cmd[:] = [float(v) for v in COMMAND_FIELDS.values()]
        f = a[:, :-1]
        values = self._default + np.where(f >= 0.0, f * (self._hi - self._default), f * (self._default - self._lo))
        for j, k in enumerate(COMMAND_ACTION_FIELDS[:-1]):
            cmd[:, COMMAND_INDEX[k]] = values[:, j]
        cmd[:, COMMAND_INDEX["jump"]] = a[:, -1] > 0.0
        cmd[:, COMMAND_INDEX["enable"]] = 1.0
        cmd[:, COMMAND_INDEX["turn_compensation"]] = 1.0
        return cmd

    # -- the periods ---------------------------------------------------------------------------
    def step(self, actions: np.ndarray, starting: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """`frame_skip` control periods of every robot with `actions` (N, action size) held (fewer
        where the episode ends sooner; one for the robots `starting` an episode, a bool (N,) mask);
        returns the blocks of each robot's last period (obs, command, truth, torques, time_s), the
        rewards summed over the periods run up to the first fall, terminated (a fall in any of
        them, a divergence, a non-finite observation) and truncated flags and campaign samples,
        one row per robot."""
        if self._unstarted:
            if any(ep is None for ep in self.episodes):
                raise RuntimeError("step before reset: call reset() first")
            self._unstarted = False
        counts = np.clip(self._end - self._period, 1, self.frame_skip)
        if starting is not None:
            counts[starting] = 1
        physical = self._physical(actions)
        if (self._next_due < self._period + counts).any():
            out = self._segments(physical, counts)
        else:
            out = self._run(physical, counts)
        truth = out["truth"]
        n, k = truth.shape[:2]
        ran = np.arange(k) < counts[:, None]
        fell = fallen(truth[..., self._contact], truth[..., self._phi], truth[..., self._roll]) & ran
        per_period = self.task.rewards(
            truth.reshape(n * k, -1), out["command"].reshape(n * k, -1), out["torque_applied_nm"].reshape(n * k, -1), PEAK_TORQUE_NM
        ).reshape(n, k)
        upto = np.where(fell.any(axis=1), fell.argmax(axis=1) + 1, counts)  # a fall's period counts, the rest not
        out["reward"] = np.where(np.arange(k) < upto[:, None], per_period, 0.0).sum(axis=1)
        for key in ("truth", "command", "torque_applied_nm", "torque_cmd_nm", "time_s"):
            out[key] = out[key][:, -1]  # each robot's last period (Rust repeats it past a robot's count)
        out["terminated"] = fell.any(axis=1) | out["diverged"] | ~out["finite"]
        out["truncated"] = self._period >= self._end
        out["sample"] = self._sample.copy()
        return out

    def _run(self, physical: np.ndarray, counts: np.ndarray) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = self._stepper.step(
            self._plants, self._streams, self._controllers, physical, self.mode, self.telemetry, counts
        )
        self._period = out["period"]
        return out

    def _segments(self, physical: np.ndarray, counts: np.ndarray) -> dict[str, np.ndarray]:
        """`counts` periods per robot in runs cut where scenario events fall due (each applied
        before the period it names), merged into one call's blocks."""
        todo = counts.copy()
        blocks = ("truth", "command", "torque_applied_nm", "torque_cmd_nm", "time_s")
        merged: dict[str, np.ndarray] = {}
        done = np.zeros_like(counts)
        while todo.any():
            for i in np.flatnonzero((self._next_due <= self._period) & (todo > 0)):
                self._apply_events(int(i))
            seg = np.where(todo > 0, np.minimum(todo, self._next_due - self._period), 0)
            out = self._run(physical, seg)
            ran = np.flatnonzero(seg > 0)
            if not merged:
                merged = {key: np.zeros((len(counts), int(counts.max()), *out[key].shape[2:])) for key in blocks}
                merged.update(obs=out["obs"], finite=out["finite"], period=out["period"], diverged=out["diverged"])
            for i in ran:
                for key in blocks:
                    merged[key][i, done[i] : done[i] + seg[i]] = out[key][i, : seg[i]]
            merged["obs"][ran] = out["obs"][ran]
            merged["finite"][ran] &= out["finite"][ran]
            merged["diverged"] = out["diverged"]
            merged["period"] = out["period"]
            done += seg
            todo -= seg
        for i in np.flatnonzero(counts < counts.max()):
            for key in blocks:
                merged[key][i, counts[i] :] = merged[key][i, counts[i] - 1]
        return merged


def info_of(out: dict[str, np.ndarray], row: int) -> dict[str, Any]:
    """The single env's info: ground truth of the period just run (never in the observation)."""
    info: dict[str, Any] = {"time_s": float(out["time_s"][row]), "campaign_sample": int(out["sample"][row])}
    for name, s in TRUTH_SLICES.items():
        v = out["truth"][row, s]
        info[name] = float(v[0]) if len(v) == 1 else v.copy()
    info["torque_applied_nm"] = out["torque_applied_nm"][row].copy()
    info["torque_cmd_nm"] = out["torque_cmd_nm"][row].copy()
    info["diverged"] = bool(out["diverged"][row])
    return info
