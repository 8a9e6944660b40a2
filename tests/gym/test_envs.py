"""wheelleg.gym: the registered envs pass gymnasium's checker in every action mode, are
deterministic with a seed, run the campaign's episode exactly, terminate on the scenarios' fall,
and the vector env steps the same trajectories as single envs (autoreset NEXT_STEP)."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import wheelleg
import wheelleg.gym  # registers the envs
from wheelleg.campaign.sampling import make_run
from wheelleg.gym import ACTION_MODES, ENV_IDS, WheellegEnv, WheellegVectorEnv, observation_names
from wheelleg.gym.robots import PEAK_TORQUE_NM
from wheelleg.sim.metrics import FALL_ANGLE_DEG, MODE_CODES
from wheelleg.sim.scenario import run_scenario


@pytest.mark.parametrize("frame_skip", [1, 5])
@pytest.mark.parametrize("mode", ACTION_MODES)
@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env(env_id: str, mode: str, frame_skip: int) -> None:
    env = gymnasium.make(env_id, action_mode=mode, episode_s=0.2, frame_skip=frame_skip)
    check_env(env.unwrapped)
    obs, info = env.reset(seed=1)
    assert obs.shape == env.observation_space.shape == (len(observation_names(False)),)
    assert "truth_phi_rad" in info and "truth_phi_rad" not in observation_names(True)
    env.close()


def test_telemetry_observation_and_bad_arguments() -> None:
    env = WheellegEnv("Balance", action_mode="residual", telemetry=True, episode_s=0.1)
    obs, _ = env.reset(seed=0)
    names = observation_names(True)
    assert obs.shape == (len(names),) and len(names) - len(observation_names(False)) == len(wheelleg.TELEMETRY_NAMES)
    for _ in range(50):
        obs, *_ = env.step(np.zeros(6, dtype=np.float32))
    assert obs[names.index("telemetry_mode")] == MODE_CODES["Balance"]
    with pytest.raises(ValueError, match="action mode must be one of"):
        WheellegEnv(action_mode="torques")
    with pytest.raises(ValueError, match="telemetry=True needs a controller"):
        WheellegEnv(action_mode="torque", telemetry=True)
    with pytest.raises(ValueError, match="unknown task"):
        WheellegEnv(task="Jump")
    with pytest.raises(ValueError, match="episode_s must be in"):
        WheellegEnv(episode_s=100.0)
    with pytest.raises(ValueError, match="gain_scale"):
        WheellegEnv(controller={"gain_scale": float("nan")})
    with pytest.raises(ValueError, match="action must have shape"):
        env.step(np.zeros(3, dtype=np.float32))


def _rollout(env: WheellegEnv, seed: int, steps: int, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    obs0, info = env.reset(seed=seed)
    obs, rew = [obs0], []
    for k in range(steps):
        o, r, term, trunc, _ = env.step(actions[k])
        obs.append(o)
        rew.append(r)
        if term or trunc:
            break
    return np.array(obs), np.array(rew), info["campaign_sample"]


def test_seeding_is_deterministic() -> None:
    env = WheellegEnv("VelocityTracking", action_mode="residual", episode_s=0.5)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (100, 6)).astype(np.float32)
    a = _rollout(env, 5, 100, actions)
    b = _rollout(env, 5, 100, actions)
    c = _rollout(env, 6, 100, actions)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[2] == b[2] and c[2] != a[2]
    assert not np.array_equal(a[0][:, :28], c[0][:, :28])


def test_zero_residual_episode_is_the_campaign_run() -> None:
    """Zero residual is the shipped controller: the episode is the campaign run
    `wheelleg run s02_balance_rest --campaign balance.toml --sample K` bit for bit (its pushes
    included), so the env adds nothing to the plant and the scenario code's events."""
    env = WheellegEnv("Balance", action_mode="residual", episode_s=3.0)
    _, info = env.reset(options={"sample": 11})
    run = make_run(env._robots.campaign, 11, "s02_balance_rest")
    assert run.pushes, "the balance campaign pushes every episode"
    phi, x = [info["truth_phi_rad"]], [info["truth_pos_m"][0]]
    for _ in range(1499):
        _, _, term, trunc, info = env.step(np.zeros(6, dtype=np.float32))
        phi.append(info["truth_phi_rad"])
        x.append(info["truth_pos_m"][0])
    assert trunc and not term
    log = run_scenario(run.scenario, seed=run.imu_seed).log
    np.testing.assert_array_equal(np.array(phi), log["truth_phi_rad"][:1500])
    np.testing.assert_array_equal(np.array(x), log["truth_pos_m"][:1500, 0])


def test_torque_mode_is_the_policy_alone_and_falls() -> None:
    """Zero torque is the controller switched off: the robot falls, and the episode ends on the
    scenarios' fall (body on the ground or |pitch|/|roll| beyond FALL_ANGLE_DEG)."""
    env = WheellegEnv("Balance", action_mode="torque", episode_s=5.0)
    env.reset(seed=2)
    a = np.array([0.5, -0.5, 0.25, -0.25, 0.1, -0.1], dtype=np.float32)
    _, _, _, _, info = env.step(a)
    np.testing.assert_allclose(info["torque_cmd_nm"], a * PEAK_TORQUE_NM, rtol=1e-6)
    steps = 0
    term = trunc = False
    while not (term or trunc):
        _, _, term, trunc, info = env.step(np.zeros(6, dtype=np.float32))
        steps += 1
    assert term and not trunc, "the unpowered robot must fall within 5 s"
    fell_by_angle = max(abs(info["truth_phi_rad"]), abs(info["truth_roll_rad"])) > np.radians(FALL_ANGLE_DEG)
    assert fell_by_angle or info["truth_body_ground_contact"] > 0.5
    # the shipped controller (zero residual) stands through the same start
    env = WheellegEnv("Balance", action_mode="residual", episode_s=1.0)
    env.reset(seed=2)
    for _ in range(steps):
        _, _, term, _, _ = env.step(np.zeros(6, dtype=np.float32))
        assert not term


def test_command_mode_drives_the_controller() -> None:
    """Mode "command": +0.5 on speed asks for half the remote's top speed; the robot drives forward."""
    env = WheellegEnv("VelocityTracking", action_mode="command", episode_s=2.0)
    env.reset(seed=3)
    a = np.zeros(6, dtype=np.float32)
    a[0] = 0.5
    a[5] = -1.0
    for _ in range(900):
        _, _, term, _, info = env.step(a)
        assert not term
    assert info["truth_forward_vel_m_s"] > 0.3


def test_registration_and_vector_entry_point() -> None:
    env = gymnasium.make_vec("wheelleg/Balance-v0", num_envs=2, episode_s=0.1)
    assert isinstance(env.unwrapped, WheellegVectorEnv)
    # the installed gymnasium's own default, which the vector env follows
    sync = gymnasium.vector.SyncVectorEnv([lambda: WheellegEnv(episode_s=0.1)])
    assert env.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    sync.close()
    obs, info = env.reset(seed=0)
    assert obs.shape == (2, len(observation_names(False))) and info["_truth_phi_rad"].all()
    env.close()


@pytest.mark.parametrize(("mode", "frame_skip"), [(m, 1) for m in ACTION_MODES] + [("residual", 4)])
def test_vector_env_gives_the_single_envs_trajectories(mode: str, frame_skip: int) -> None:
    """Robot i of the vector env (threads=2) with reset(seed=s) runs what WheellegEnv with
    reset(seed=s+i) runs, through autoresets (NEXT_STEP: the step after an end resets)."""
    n, steps, seed = 3, 160, 40
    episode_s = (0.2 if mode == "torque" else 0.1) * frame_skip
    kw = dict(task="Balance", action_mode=mode, episode_s=episode_s, frame_skip=frame_skip)
    actions = np.random.default_rng(1).uniform(-0.2, 0.2, (steps, n, 6)).astype(np.float32)
    vec = WheellegVectorEnv(n, threads=2, **kw)
    obs, info = vec.reset(seed=seed)
    v_obs, v_rew, v_done, v_sample = [obs], [], [], [info["campaign_sample"]]
    for k in range(steps):
        obs, rew, term, trunc, info = vec.step(actions[k])
        v_obs.append(obs)
        v_rew.append(rew)
        v_done.append(term | trunc)
        v_sample.append(info["campaign_sample"])
    v_done_a = np.array(v_done)
    assert v_done_a.any(axis=0).all(), "every robot must reach an episode end to test autoreset"
    for i in range(n):
        env = WheellegEnv(**kw)
        o, inf = env.reset(seed=seed + i)
        s_obs, s_rew, s_sample = [o], [], [inf["campaign_sample"]]
        ended = False
        for k in range(steps):
            if ended:
                o, inf = env.reset()
                r, ended = 0.0, False
            else:
                o, r, term, trunc, inf = env.step(actions[k, i])
                ended = term or trunc
            s_obs.append(o)
            s_rew.append(r)
            s_sample.append(inf["campaign_sample"])
        np.testing.assert_array_equal(np.array(v_obs)[:, i], np.array(s_obs))
        np.testing.assert_array_equal(np.array(v_rew)[:, i], np.array(s_rew))
        np.testing.assert_array_equal(np.array(v_sample)[:, i], np.array(s_sample))


def _calls(env: WheellegEnv, sample: int, actions: np.ndarray, repeat: int) -> list[tuple[np.ndarray, float, bool, bool, dict]]:
    """An episode of campaign sample `sample`, each action stepped `repeat` times in a row (the
    step results of each action's last step, the rewards summed) until it ends."""
    env.reset(options={"sample": sample})
    out = []
    for a in actions:
        total = 0.0
        for _ in range(repeat):
            obs, r, term, trunc, info = env.step(a)
            total += r
            if term or trunc:
                break
        out.append((obs, total, term, trunc, info))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("mode", ["residual", "torque"])
def test_frame_skip_is_the_action_held_over_its_periods(mode: str) -> None:
    """frame_skip=K steps K periods with the action held, exactly as K steps of a frame_skip=1
    env: the last period's observation and info, the rewards summed up to a fall, termination on
    a fall inside the K periods (the step's remaining periods run, as in gymnasium's MuJoCo envs),
    truncation at the episode's end (1499 periods after reset: not a multiple of K, so the last
    step is shorter) and the campaign's pushes on their own periods."""
    k, sample = 7, 11
    fine = WheellegEnv("Balance", action_mode=mode, episode_s=3.0)
    coarse = WheellegEnv("Balance", action_mode=mode, episode_s=3.0, frame_skip=k)
    coarse.reset(options={"sample": sample})
    events = [p for p, _ in coarse._robots.episodes[0].events]
    assert any((p - 1) % k for p in events), "a push must fall inside a step's periods"
    scale = 0.2 if mode == "residual" else 0.05
    actions = np.random.default_rng(3).uniform(-scale, scale, (1500 // k + 1, 6)).astype(np.float32)
    want = _calls(fine, sample, actions, k)
    got = _calls(coarse, sample, actions, 1)
    assert len(got) == len(want)
    assert want[-1][3] if mode == "residual" else want[-1][2], "the residual episode runs to its end, the torque one falls"
    fell_inside = mode == "torque" and want[-1][4]["time_s"] != got[-1][4]["time_s"]
    for c, ((o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2)) in enumerate(zip(want, got)):
        np.testing.assert_allclose(r2, r1, rtol=1e-12, atol=1e-12)
        assert (t1, u1) == (t2, u2)
        if fell_inside and c == len(got) - 1:
            continue  # the step's periods after the fall ran: its observation is the last period's
        np.testing.assert_array_equal(o1, o2)
        assert i1["time_s"] == i2["time_s"] and i1["truth_pos_m"].tolist() == i2["truth_pos_m"].tolist()
    assert fell_inside == (mode == "torque"), "the torque robot must fall inside a step, not on its last period"
    with pytest.raises(ValueError, match="frame_skip must be a whole number"):
        WheellegEnv(frame_skip=0)


def test_vector_env_frame_skip_splits_steps_at_each_robots_pushes() -> None:
    """frame_skip=K in the vector env: robots whose pushes fall inside a step at different periods
    (the batch is run in pieces, a robot sitting out the pieces it has no periods in) give the
    single envs' trajectories."""
    n, k, seed = 3, 7, 8
    kw = dict(task="Balance", action_mode="residual", episode_s=3.0, frame_skip=k)
    vec = WheellegVectorEnv(n, threads=2, **kw)
    obs, _ = vec.reset(seed=seed)
    inside = [{p for p, _ in ep.events if 0 < p < 1500 and (p - 1) % k} for ep in vec._robots.episodes if ep is not None]
    assert sum(map(bool, inside)) >= 2 and len({min(s) for s in inside if s}) >= 2, "pushes inside steps, at different periods"
    actions = np.random.default_rng(2).uniform(-0.2, 0.2, (1499 // k + 1, n, 6)).astype(np.float32)
    v_obs, v_rew = [obs], []
    for a in actions:
        obs, rew, term, trunc, _ = vec.step(a)
        v_obs.append(obs)
        v_rew.append(rew)
    assert trunc.all() and not term.any()
    for i in range(n):
        env = WheellegEnv(**kw)
        o, _ = env.reset(seed=seed + i)
        s_obs, s_rew = [o], []
        for a in actions[:, i]:
            o, r, *_ = env.step(a)
            s_obs.append(o)
            s_rew.append(r)
        np.testing.assert_array_equal(np.array(v_obs)[:, i], np.array(s_obs))
        np.testing.assert_array_equal(np.array(v_rew)[:, i], np.array(s_rew))


def test_batch_stepper_refuses_mismatched_input() -> None:
    from wheelleg import _native

    env = WheellegEnv(action_mode="residual", episode_s=0.1)
    env.reset(seed=0)
    r = env._robots
    stepper = _native.BatchStepper(2)
    assert stepper.threads == 2
    with pytest.raises(ValueError, match="threads must be at least 1"):
        _native.BatchStepper(0)
    with pytest.raises(ValueError, match="mode must be torque, residual or command"):
        stepper.step(r._plants, r._streams, r._controllers, np.zeros((1, 6)), "torques")
    with pytest.raises(ValueError, match=r"need 1 randoms, 1 controllers and actions of shape \(1, 8\)"):
        stepper.step(r._plants, r._streams, r._controllers, np.zeros((1, 6)), "command")
    with pytest.raises(ValueError, match="needs a controller per robot"):
        stepper.step(r._plants, r._streams, [None], np.zeros((1, 6)), "residual")
    with pytest.raises(ValueError, match="telemetry needs a controller"):
        stepper.step(r._plants, r._streams, [None], np.zeros((1, 6)), "torque", True)
    with pytest.raises(ValueError, match="periods must be 1 counts >= 0"):
        stepper.step(r._plants, r._streams, r._controllers, np.zeros((1, 6)), "residual", False, np.array([-1]))
    with pytest.raises(ValueError, match="periods must be 1 counts >= 0"):
        stepper.step(r._plants, r._streams, r._controllers, np.zeros((1, 6)), "residual", False, np.array([1, 1]))


def _gym_worker_threads() -> int:
    """OS threads of this process named by BatchStepper's pool (/proc/self/task/*/comm); a thread
    that ends while they are read is not counted."""
    from pathlib import Path

    n = 0
    for t in Path("/proc/self/task").iterdir():
        try:
            n += (t / "comm").read_text().startswith("wheelleg-gym-")
        except FileNotFoundError:
            pass
    return n


def _settled_gym_worker_threads(timeout_s: float = 5.0) -> int:
    """The count once the earlier tests' pools, dropped asynchronously, have ended."""
    import gc
    import time

    gc.collect()
    deadline = time.monotonic() + timeout_s
    last = _gym_worker_threads()
    while time.monotonic() < deadline:
        time.sleep(0.05)
        now = _gym_worker_threads()
        if now == last:
            return now
        last = now
    return last


def test_vector_env_close_ends_its_worker_threads() -> None:
    import time

    before = _settled_gym_worker_threads()
    vec = WheellegVectorEnv(3, threads=3, episode_s=0.1)
    vec.reset(seed=0)
    vec.step(np.zeros((3, 6), dtype=np.float32))
    assert _gym_worker_threads() == before + 2  # the calling thread is the third worker
    vec.close()
    deadline = time.monotonic() + 5.0  # a dropped rayon pool's threads end asynchronously
    while _gym_worker_threads() > before and time.monotonic() < deadline:
        time.sleep(0.01)
    assert _gym_worker_threads() == before
