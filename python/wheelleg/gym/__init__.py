"""Gymnasium environments of the SIL robot: ``import wheelleg.gym`` registers them.

``import wheelleg`` alone does not (it keeps gymnasium an optional dependency,
``pip install "wheelleg[gym]"``); ``gymnasium.make("wheelleg.gym:wheelleg/Balance-v0")`` imports
this module itself. Registered ids (``gymnasium.make`` for one robot, ``gymnasium.make_vec(...,
vectorization_mode="vector_entry_point")`` for N robots stepped in Rust in one call):

- ``wheelleg/Balance-v0``: balance under random pushes (10–40 N, 0.05–0.15 s, every 1–3 s).
- ``wheelleg/VelocityTracking-v0``: follow random speed and yaw-rate set points within the
  DT7 remote's ranges (RemoteMapper's config: ±1.5 m/s, ±3 rad/s), ramped over 0.5 s.

Each episode is one run of a campaign file (``campaign=``, default
``python/wheelleg/gym/campaigns/{balance,velocity}.toml``): the robot variant (``[robot]``), plant
knobs (``[plant]``), IMU seed, pushes and set points of a campaign sample K drawn from
``[0, samples)`` by the env's generator (``reset(seed=...)``), or given with
``reset(options={"sample": K})``. K is ``info["campaign_sample"]``;
``wheelleg run SCENARIO --campaign FILE --sample K`` replays the episode's robot and events.

One ``step`` is one control period (2 ms at the scenarios' 500 Hz) of the plant of
``wheelleg.sim.Simulation`` (motor frames, quantisation, IMU noise and AHRS, latency, envelopes),
or with ``frame_skip=K`` (gymnasium's MuJoCo envs' action repeat) K periods with the action held:
the observation and ``info`` are the last period's, the reward the sum of the periods' rewards up
to a fall, ``terminated`` a fall in any of them. A step ends early at the episode's end, and the
campaign's pushes and set points land on the period they name whatever K.

**Observation** (float32, `observation_names(telemetry)`): what the controller sees in the
period just run — the sensor frame (motor angle, velocity, torque of the six motors in motor
frames, rad, rad/s, N·m; the IMU quaternion w, x, y, z, gyro rad/s, accelerometer m/s²), the
seven freshness flags (0/1), the task's command in force (COMMAND_FIELDS, bools as 0/1), and with
``telemetry=True`` the controller's 136 telemetry values (modes "residual" and "command").
``reset`` runs the first period with the neutral action, so the first observation is a real
frame; the action of a step acts in the period that step runs, after the frame the policy saw
(one period later than the shipped controller, which sees the frame of its own period).

**Action** (float32 in [-1, 1]), ``action_mode``:

- ``"torque"``: six motor-frame torques (MOTOR_JOINTS order) normalised to each motor's peak
  torque (models/params.toml); the plant applies its latency and torque–speed envelope.
- ``"residual"`` (default): added to the shipped controller's torques, scaled by
  ``residual_scale`` (default 0.1) × the peak torque: zero is the shipped controller.
- ``"command"``: the Command fields speed_m_s, yaw_rate_rad_s, leg_length_m, pitch_rad, roll_rad
  (0 = the default command, ±1 = the ends of the remote's range) and jump (> 0), for the shipped
  controller; enable and turn_compensation stay on. The task's target stays in the observation.

**Reward, termination, truncation**: wheelleg.gym.tasks. ``terminated`` is the scenarios' fall
(``wheelleg.sim.metrics.fallen``: body on the ground, or |pitch| or |roll| > 60°), or a MuJoCo
divergence; ``truncated`` the episode's end (the scenario's duration, or ``episode_s``).

**info**: the ground truth of the period (every ``truth_*`` column of wheelleg.sim.Log: pose,
pitch, velocities, wheel normal forces, body contact), the applied and commanded torques,
``time_s``, ``campaign_sample``, ``diverged``.
"""

from __future__ import annotations

import gymnasium

from wheelleg.gym.env import WheellegEnv
from wheelleg.gym.robots import ACTION_MODES, observation_names
from wheelleg.gym.tasks import TASKS
from wheelleg.gym.vector import WheellegVectorEnv

ENV_IDS = {f"wheelleg/{name}-v0": name for name in TASKS}

for _id, _task in ENV_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(
            id=_id,
            entry_point="wheelleg.gym.env:WheellegEnv",
            vector_entry_point="wheelleg.gym.vector:WheellegVectorEnv",
            kwargs={"task": _task},
        )

__all__ = ["ACTION_MODES", "ENV_IDS", "WheellegEnv", "WheellegVectorEnv", "observation_names"]
