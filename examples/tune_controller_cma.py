"""Tune the shipped controller's tunables with CMA-ES through the vector env, and compare on held-out robots.

Usage (from a checkout, after `bash scripts/setup.sh`; `pip install "wheelleg[examples]"` brings cma):

    .venv/bin/python examples/tune_controller_cma.py [--generations 8] [--robots 6] [--heldout 24] [--episode-s 3]

What it does: wheelleg/VelocityTracking-v0 in mode "residual" with zero action — the shipped
controller alone, built as `wheelleg.Controller(**tunables)` — on robots of the task's campaign
(python/wheelleg/gym/campaigns/velocity.toml: body mass ±15 %, payload 0–0.8 kg, CoM offsets,
floor μ 0.4–1.2, hip friction, random speed and yaw-rate set points over the remote's ranges).
examples/tune_velocity.toml adds 1–3 control periods of command latency, the default campaign's
range (where the shipped controller fails most: results/campaign_default/report.md). CMA-ES (the
`cma` package) searches five tunables the Controller takes at construction (no rebuild), log-scaled
around the shipped values (TUNABLES: the LQR gain table's scale, the roll PID's, the speed
filter's process noise, the support-force masses, the off-ground threshold). A candidate's cost is minus the mean per-period reward of the first episode of each
of `--robots` training robots (campaign samples 0..robots-1, the same for every candidate: common
random numbers), one WheellegVectorEnv per candidate. The shipped (all 1.0) and the tuned controller
are then run on `--heldout` other robots (samples 100000-1-k, never trained on): mean reward per
period, falls, speed and yaw-rate RMS tracking error. Runs in ≤ 10 min on 2 cores.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import cma
import numpy as np

from wheelleg.gym import WheellegVectorEnv, observation_names

#: Controller keyword → (shipped value, the factor the search may move it by either way)
TUNABLES = {
    "gain_scale": (1.0, 2.0),  # the whole LQR gain table
    "roll_gain_scale": (1.0, 2.0),  # the roll PID on the leg-length difference
    "velocity_process_var_scale": (1.0, 4.0),  # the speed Kalman filter's process noise
    "support_mass_scale": (1.0, 1.25),  # the support-force estimate's masses
    "liftoff_n": (3.0, 3.0),  # the off-ground threshold, N (below touchdown's 12 N)
}
SHIPPED = np.zeros(len(TUNABLES))
OBS = observation_names(False)
SPEED_CMD, YAW_CMD = OBS.index("command_speed_m_s"), OBS.index("command_yaw_rate_rad_s")


def tunables_of(x: np.ndarray) -> dict[str, float]:
    """The Controller keywords of a search point x in [-1, 1]^5 (0: the shipped controller), log-scaled."""
    return {k: float(v0 * math.exp(xi * math.log(f))) for (k, (v0, f)), xi in zip(TUNABLES.items(), np.clip(x, -1.0, 1.0))}


def evaluate(tunables: dict[str, float], samples: list[int], episode_s: float, campaign: Path) -> dict[str, float]:
    """The first episode of each campaign sample with the controller `tunables`: mean reward per
    period (a fall ends the episode early: the periods left count as 0), falls, RMS tracking errors."""
    env = WheellegVectorEnv(
        len(samples), task="VelocityTracking", action_mode="residual", campaign=campaign, controller=tunables, episode_s=episode_s
    )
    obs, info = env.reset(options={"samples": samples})
    n = len(samples)
    zero = np.zeros((n, 6), dtype=np.float32)
    live = np.ones(n, dtype=bool)
    ret, fell = np.zeros(n), np.zeros(n, dtype=bool)
    sq_v, sq_w, count = np.zeros(n), np.zeros(n), np.zeros(n)
    periods = round(episode_s * 500.0)
    while live.any():
        obs, rew, term, trunc, info = env.step(zero)
        ret += np.where(live, rew, 0.0)
        sq_v += np.where(live, (info["truth_forward_vel_m_s"] - obs[:, SPEED_CMD]) ** 2, 0.0)
        sq_w += np.where(live, (info["truth_ang_vel_rad_s"][:, 2] - obs[:, YAW_CMD]) ** 2, 0.0)
        count += live
        fell |= live & term
        live &= ~(term | trunc)
    env.close()
    return {
        "reward_per_period": float(np.mean(ret / (periods - 1))),
        "falls": int(fell.sum()),
        "speed_rms_m_s": float(np.sqrt(np.sum(sq_v) / np.sum(count))),
        "yaw_rate_rms_rad_s": float(np.sqrt(np.sum(sq_w) / np.sum(count))),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--generations", type=int, default=8)
    ap.add_argument("--robots", type=int, default=6, help="training robots per candidate")
    ap.add_argument("--heldout", type=int, default=24, help="held-out robots for the comparison")
    ap.add_argument("--episode-s", type=float, default=3.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--campaign", type=Path, default=Path(__file__).resolve().parent / "tune_velocity.toml")
    args = ap.parse_args()
    t0 = time.perf_counter()
    train = list(range(args.robots))
    es = cma.CMAEvolutionStrategy(SHIPPED, 0.3, {"seed": args.seed, "bounds": [-1.0, 1.0], "verbose": -9})
    shipped_train = evaluate(tunables_of(SHIPPED), train, args.episode_s, args.campaign)["reward_per_period"]
    print(f"shipped controller on the {args.robots} training robots: reward {shipped_train:.4f} per period", flush=True)
    for g in range(args.generations):
        xs = es.ask()
        costs = [-evaluate(tunables_of(np.asarray(x)), train, args.episode_s, args.campaign)["reward_per_period"] for x in xs]
        es.tell(xs, costs)
        best = tunables_of(np.asarray(es.result.xbest))
        print(
            f"generation {g + 1}: best reward {-es.result.fbest:.4f} ({', '.join(f'{k} {v:.3f}' for k, v in best.items())}); "
            f"{time.perf_counter() - t0:.0f} s",
            flush=True,
        )
    tuned = tunables_of(np.asarray(es.result.xbest))
    heldout = [99_999 - k for k in range(args.heldout)]
    before = evaluate(tunables_of(SHIPPED), heldout, args.episode_s, args.campaign)
    after = evaluate(tuned, heldout, args.episode_s, args.campaign)
    print(f"\nheld-out: {args.heldout} robots (campaign samples {heldout[-1]}..{heldout[0]}), {args.episode_s:g} s episodes")
    print(f"tuned: {', '.join(f'{k} = {v:.3f}' for k, v in tuned.items())}")
    print(f"{'':22s} {'shipped':>10s} {'tuned':>10s}")
    for key in before:
        print(f"{key:22s} {before[key]:10.4f} {after[key]:10.4f}")
    print(f"wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
