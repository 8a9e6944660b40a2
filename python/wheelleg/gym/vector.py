"""`WheellegVectorEnv`: N robots of a task stepped in Rust in one call (`gymnasium.vector.VectorEnv`).

One `step` runs `frame_skip` control periods (default 1) of every robot through
`wheelleg._native.BatchStepper` (GIL released, `threads` workers: the calling thread and a
persistent pool, each keeping its share of the robots from call to call and running each robot's
periods in one go, so its MuJoCo data stays in that core's cache; the observations written by
Rust into one float32 array). Autoreset follows gymnasium 1.x's default,
``AutoresetMode.NEXT_STEP``: the step after a robot's episode ended starts its next episode (a
new campaign sample from that robot's generator) and returns its first observation, reward 0,
terminated and truncated False; its action is ignored and it runs that one period alone
(reset's), whatever `frame_skip`. `reset(seed=s)` seeds robot i with s + i,
as `gymnasium.vector.SyncVectorEnv` seeds its copies, so robot i runs the episodes
`WheellegEnv.reset(seed=s + i)` runs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from wheelleg.gym.env import make_spaces, task_of
from wheelleg.gym.robots import RobotBatch
from wheelleg.gym.tasks import TRUTH_SLICES


class WheellegVectorEnv(VectorEnv):
    """`num_envs` robots of `task`; the other arguments are WheellegEnv's, plus `threads` (default:
    the CPUs this process may use). `reset(options={"samples": [K0, K1, ...]})` runs those campaign samples."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        task: str = "Balance",
        action_mode: str = "residual",
        campaign: str | Path | None = None,
        scenario: str | None = None,
        controller: dict[str, Any] | None = None,
        residual_scale: float = 0.1,
        telemetry: bool = False,
        episode_s: float | None = None,
        threads: int | None = None,
        frame_skip: int = 1,
    ) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        threads = len(os.sched_getaffinity(0)) if threads is None else threads
        self._robots = RobotBatch(
            task_of(task), num_envs, action_mode, campaign, scenario, controller, residual_scale, telemetry, episode_s, threads, frame_skip
        )
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = make_spaces(action_mode, telemetry)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def _rng(self, i: int) -> np.random.Generator:
        g = self._rngs[i]
        if g is None:
            g, _ = seeding.np_random(None)
            self._rngs[i] = g
        return g

    def _start(self, i: int, sample: int | None = None) -> None:
        k = int(self._rng(i).integers(self._robots.campaign.samples)) if sample is None else int(sample)
        self._robots.start(i, k)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset: {len(seeds)} seeds for {self.num_envs} robots")
            for i, s in enumerate(seeds):
                if s is not None:
                    self._rngs[i], _ = seeding.np_random(s)
        samples = (options or {}).get("samples")
        if samples is not None and len(samples) != self.num_envs:
            raise ValueError(f"reset: options['samples'] needs {self.num_envs} sample indices, got {len(samples)}")
        for i in range(self.num_envs):
            self._start(i, None if samples is None else samples[i])
        out = self._robots.step(self._robots.neutral_actions(self.num_envs), starting=np.ones(self.num_envs, dtype=bool))
        self._autoreset[:] = False
        return out["obs"], self._infos(out)

    def step(self, actions: np.ndarray):
        a = np.array(actions, dtype=np.float32)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {a.shape}")
        restart = np.flatnonzero(self._autoreset)
        for i in restart:
            self._start(int(i))
        a[restart] = 0.0  # the first period of an episode runs the neutral action, alone, as reset does
        out = self._robots.step(a, starting=self._autoreset)
        for key in ("reward", "terminated", "truncated"):
            out[key][restart] = 0
        self._autoreset = out["terminated"] | out["truncated"]
        return out["obs"], out["reward"], out["terminated"], out["truncated"], self._infos(out)

    def close_extras(self, **kwargs: Any) -> None:
        """Ends the batch's worker threads (gymnasium's `close`)."""
        self._robots.close()

    def _infos(self, out: dict[str, np.ndarray]) -> dict[str, Any]:
        truth = out["truth"]
        info: dict[str, Any] = {"time_s": out["time_s"], "campaign_sample": out["sample"]}
        info.update((name, truth[:, col]) for name, col in _TRUTH_COLUMNS)
        info["torque_applied_nm"] = out["torque_applied_nm"]
        info["torque_cmd_nm"] = out["torque_cmd_nm"]
        info["diverged"] = out["diverged"]
        everyone = np.ones(self.num_envs, dtype=bool)
        info.update((mask, everyone) for mask in _INFO_MASKS)
        return info


#: each truth column's index in a truth block: an int for a width-1 column (an (N,) view), else its slice
_TRUTH_COLUMNS = tuple((name, s.start if s.stop - s.start == 1 else s) for name, s in TRUTH_SLICES.items())
#: gymnasium's per-key masks of a vector env's info ("_key": which robots have "key")
_INFO_MASKS = tuple(f"_{k}" for k in ("time_s", "campaign_sample", *TRUTH_SLICES, "torque_applied_nm", "torque_cmd_nm", "diverged"))
