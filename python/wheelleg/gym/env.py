"""`WheellegEnv`: one robot of a task as a `gymnasium.Env` (see wheelleg.gym for the spaces)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from wheelleg.campaign.spec import remote_ranges
from wheelleg.gym.robots import COMMAND_ACTION_FIELDS, RobotBatch, info_of, observation_names
from wheelleg.gym.tasks import TASKS
from wheelleg.sim.plant import MOTOR_JOINTS
from wheelleg.sim.simulation import BOOL_FIELDS


def observation_bounds(telemetry: bool) -> tuple[np.ndarray, np.ndarray]:
    """Each observation element's range: the IMU quaternion's [-1, 1], the flags' [0, 1], the command
    fields' remote ranges (bools [0, 1]); the rest (angles that accumulate, rates, forces,
    telemetry) has no physical bound and spans float32."""
    big = float(np.finfo(np.float32).max)
    names = observation_names(telemetry)
    low, high = np.full(len(names), -big, dtype=np.float32), np.full(len(names), big, dtype=np.float32)
    ranges = remote_ranges()
    for i, name in enumerate(names):
        field = name.removeprefix("command_")
        if name.startswith("sensor_imu_quat_wxyz"):
            low[i], high[i] = -1.0, 1.0
        elif name.startswith("fresh[") or (name.startswith("command_") and field in BOOL_FIELDS):
            low[i], high[i] = 0.0, 1.0
        elif name.startswith("command_"):
            low[i], high[i] = ranges[field]
    return low, high


def make_spaces(mode: str, telemetry: bool) -> tuple[spaces.Box, spaces.Box]:
    """(observation space, action space) of one robot."""
    low, high = observation_bounds(telemetry)
    obs = spaces.Box(low, high, dtype=np.float32)
    n_act = len(COMMAND_ACTION_FIELDS) if mode == "command" else len(MOTOR_JOINTS)
    return obs, spaces.Box(-1.0, 1.0, (n_act,), dtype=np.float32)


def task_of(task: str):
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; tasks: {', '.join(TASKS)}")
    return TASKS[task]


class WheellegEnv(gymnasium.Env):
    """One robot of `task` ("Balance" or "VelocityTracking"), stepped `frame_skip` control periods per `step`.

    action_mode: "torque", "residual" (default) or "command". campaign: the campaign file episodes
    are drawn from (default: the task's, python/wheelleg/gym/campaigns/); scenario: which of its
    scenarios (default: its first). controller: keyword arguments of wheelleg.Controller (its
    tunables) for the controller of the "residual" and "command" modes. residual_scale: a residual
    action of 1 adds this share of the motor's peak torque. telemetry: append the controller's
    telemetry to the observation. episode_s: truncate episodes here (default: the scenario's
    duration). frame_skip: control periods per `step` with the action held (gymnasium's MuJoCo
    envs' option; default 1); the reward is the sum of the periods' rewards, so an episode's
    return does not depend on it. `reset(options={"sample": K})` runs campaign sample K instead
    of a random one.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        task: str = "Balance",
        action_mode: str = "residual",
        campaign: str | Path | None = None,
        scenario: str | None = None,
        controller: dict[str, Any] | None = None,
        residual_scale: float = 0.1,
        telemetry: bool = False,
        episode_s: float | None = None,
        frame_skip: int = 1,
    ) -> None:
        self._robots = RobotBatch(
            task_of(task), 1, action_mode, campaign, scenario, controller, residual_scale, telemetry, episode_s, 1, frame_skip
        )
        self.observation_space, self.action_space = make_spaces(action_mode, telemetry)
        self.action_mode = action_mode

    @property
    def campaign_path(self) -> Path:
        return self._robots.campaign.path

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        sample = (options or {}).get("sample")
        if sample is None:
            sample = int(self.np_random.integers(self._robots.campaign.samples))
        self._robots.start(0, int(sample))
        out = self._robots.step(self._robots.neutral_actions(1), starting=np.ones(1, dtype=bool))
        return out["obs"][0], info_of(out, 0)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float32)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape} ({self.action_mode} mode), got {a.shape}")
        out = self._robots.step(a[None])
        return out["obs"][0], float(out["reward"][0]), bool(out["terminated"][0]), bool(out["truncated"][0]), info_of(out, 0)
