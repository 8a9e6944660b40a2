"""Vector-env throughput: robot-steps per second of `WheellegVectorEnv` against bare physics of the same robots.

Usage:  python benchmarks/bench_gym.py [--robots N] [--periods K] [--frame-skip F] [--rounds R] [--markdown BENCHMARKS.md]

One robot-step is one control period of one robot (2 ms: two 1 ms physics steps, the plant's
readings, the core controller, the envelopes, truth), whatever the env's frame_skip (a step of
frame_skip F is F robot-steps). N robots of wheelleg/Balance-v0 in mode "residual" with zero
action (the shipped controller; benchmarks/gym_nominal.toml: the nominal robot, no pushes) run K
periods from reset, one period per step (frame_skip 1) and F per step (frame_skip F, the action
held: each robot's F periods in one go on a worker). Baselines on the same N models from the same
initial states, the same K periods of two physics steps:

- bare physics, threaded: the torques the vector env applied, replayed open loop by
  `mujoco.rollout` (MuJoCo's C loop of `mj_step`) with as many threads as the vector env;
- bare `mj_step` called from a Python loop over the N robots (one thread).

Beside them, to take the vector env's cost apart: each robot's plant run alone (`Simulation.run`
for K periods in turn: the plant's models and the controller, no env), the env's
`wheelleg._native.BatchStepper` alone (one period of all robots per call, none of the env's
Python), the vector env on one thread; one `WheellegEnv` stepped alone (`gymnasium.make`), and N
`WheellegEnv` in a Python loop (`gymnasium.vector.SyncVectorEnv`). Each round also measures the
machine's 2-process capacity as benchmarks/bench_campaign.py does (a CPU-bound loop, two at once
against one): on a shared machine it bounds what any 2 threads can gain. Every configuration runs once per
round, in turn; a ratio is the median over the rounds of the two rates measured in the same round
(the load of a shared machine moves between rounds more than within one).
Resets are outside the timings.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
from mujoco import rollout

import wheelleg.gym  # noqa: F401  (registers the envs)
from wheelleg.bench import machine, write_section
from wheelleg.gym import WheellegEnv, WheellegVectorEnv
from wheelleg.sim.plant import MOTOR_JOINTS, MOTOR_SIGN

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_campaign import parallel_capacity  # noqa: E402  (the machine's 2-process capacity, measured as there)

CAMPAIGN = ROOT / "benchmarks" / "gym_nominal.toml"
SECTION = "<!-- appended: benchmarks/bench_gym.py -->"
#: where a vector-env robot-step's time goes, from a profile (not re-measured by this script)
NOTE = """Where a robot-step goes (`perf record -F 999 -g -p PID` for 20 s on the steady state of 64
robots, 1 thread, mode residual with zero action, measured 2026-12-15). frame_skip 10 (5,180
samples): MuJoCo 77.9 %, its profiling timers (`clock_gettime` in the vDSO and the bindings' timer
callback, paid by `mujoco.rollout` as well) 5.5 %; the plant's models, the AHRS, the core
controller, truth and the observations (`_native`) 9.7 %, spread thin (the actuator models per
physics step 1.1 %, the loop body 1.0 %, the controller 0.9 %, the latency line 0.7 %, nothing
else above 0.5 %); libc 3.0 %, libm 1.4 %; the env's Python and numpy under 2 %. So ~0.83 of a
robot-step is the physics rollout pays too, and the rest is the plant's models (the robot's
motors, sensors, latency and controller, which bare physics does not run): the ceiling of the
ratio, reached within the scatter per CPU-s. frame_skip 1 (session 5's profile, 6,749 samples):
MuJoCo 70.3 % + timers 4.9 %, `_native` 9.6 %, the env's Python 8.7 %, libc/libm 6 %; and each
period visits every robot, so each robot's MuJoCo data (a 300 kB model and 24 kB of data per
robot, 64 robots past the 4 MB L2) comes back cold, where `mujoco.rollout` runs each robot's whole
replay in turn with its data hot (the lockstep row: the same on bare `mj_step`). frame_skip K
(gymnasium's MuJoCo envs' action repeat; 10 periods = a 50 Hz policy) runs each robot's K periods
in one go on a worker and pays the env's Python once per K periods: the two costs that keep
frame_skip 1 near 0.6×. On 2 threads (perf, the same 128,000 robot-steps, load ~10-13): with the
robots handed out one at a time to whichever worker was free, a robot changed cores from one call
to the next and the vector env's MuJoCo cost 13 % more samples than rollout's (6,743 against
5,974; on 1 thread 4 % fewer, 4,424 against 4,627 per 96,000), its plant models 13 % more than on
1 thread; since each worker keeps its share of the robots from call to call (the calling thread
is one of them, a worker done early takes the other's last robots) 6 % more (6,390 against
6,005). What the batch no longer pays in either: a thread start per call (a persistent pool), a
serial pass after the batch (each robot's rows are written by its worker), allocations per robot
per period (each robot's log is kept between calls, `Plant::run_into`), the observations'
concatenation and float32 cast in numpy (Rust writes one float32 array), the controller's
telemetry when the observation does not carry it; the env's Python outside the batch is ~0.5 % of
a frame_skip-10 step. On this shared machine a second thread gains little while the other
sessions load it (the capacity figures)."""


def vector_run(n: int, k: int, threads: int, frame_skip: int = 1) -> tuple[Callable[[], None], Callable[[], None], WheellegVectorEnv]:
    env = WheellegVectorEnv(n, action_mode="residual", campaign=CAMPAIGN, threads=threads, frame_skip=frame_skip)
    zero = np.zeros((n, 6), dtype=np.float32)

    def prepare() -> None:
        env.reset(seed=0)

    def run() -> None:
        for _ in range(k // frame_skip):
            env.step(zero)

    return prepare, run, env


def replay(env: WheellegVectorEnv, k: int, threads: int) -> tuple[Callable[[], None], ...]:
    """Physics alone on the vector env's own trajectories: each robot's applied torques, held over
    the period's substeps, from the state after reset: `mujoco.rollout` with `threads` MjData, with
    one, and `mj_step` from a Python loop, each robot's run in turn and the robots in lockstep (one
    physics step of every robot before the next, as a vector env steps them)."""
    env.reset(seed=0)
    sims = [ep.sim for ep in env._robots.episodes if ep is not None]
    models = [s.model for s in sims]
    m = models[0]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros((len(sims), mujoco.mj_stateSize(m, spec)))
    for i, s in enumerate(sims):
        mujoco.mj_getState(s.model, s.data, state0[i], spec)
    warm0 = np.array([s.data.qacc_warmstart for s in sims])
    act = [m.actuator(j).id for j in MOTOR_JOINTS]
    sub = sims[0].substeps
    torques = np.zeros((k, len(sims), 6))
    zero = np.zeros((len(sims), 6), dtype=np.float32)
    for t in range(k):
        _, _, _, _, info = env.step(zero)
        torques[t] = info["torque_applied_nm"]
    ctrl = np.zeros((len(sims), k * sub, m.nu))
    ctrl[:, :, act] = np.repeat(torques.transpose(1, 0, 2) * MOTOR_SIGN, sub, axis=1)
    out = np.zeros((len(sims), k * sub, state0.shape[1]))
    ctrl_spec = mujoco.mjtState.mjSTATE_CTRL

    def rollout_with(nthread: int) -> Callable[[], None]:
        datas = [mujoco.MjData(m) for _ in range(nthread)]
        return lambda: rollout.rollout(models, datas, state0, ctrl, control_spec=ctrl_spec, initial_warmstart=warm0, state=out)

    steppers = [(mm, mujoco.MjData(mm)) for mm in models]

    def run_python() -> None:
        for i, (mm, d) in enumerate(steppers):
            mujoco.mj_setState(mm, d, state0[i], spec)
            for t in range(k * sub):
                d.ctrl[act] = ctrl[i, t, act]
                mujoco.mj_step(mm, d)

    def run_lockstep() -> None:
        for i, (mm, d) in enumerate(steppers):
            mujoco.mj_setState(mm, d, state0[i], spec)
        for t in range(k * sub):
            for i, (mm, d) in enumerate(steppers):
                d.ctrl[act] = ctrl[i, t, act]
                mujoco.mj_step(mm, d)

    return rollout_with(threads), rollout_with(1), run_python, run_lockstep


def sil_loop_run(env: WheellegVectorEnv, k: int) -> tuple[Callable[[], None], Callable[[], None]]:
    """The same robots' plants without the env: each robot's `Simulation.run` for k periods in turn
    (the SIL loop of rust/sil with the core controller inside, no Python per period)."""

    def prepare() -> None:
        env.reset(seed=0)

    def run() -> None:
        for ep in env._robots.episodes:
            assert ep is not None
            ep.sim.run(k * ep.sim.period_s)

    return prepare, run


def stepper_run(env: WheellegVectorEnv, k: int) -> tuple[Callable[[], None], Callable[[], None]]:
    """The vector env's robots through its `wheelleg._native.BatchStepper` alone: one period of all
    per call as the env steps them, without the env's Python around the call (actions, rewards,
    terminations, info)."""
    r = env._robots
    zero = np.zeros((r.n, 6))

    def run() -> None:
        for _ in range(k):
            r._stepper.step(r._plants, r._streams, r._controllers, zero, r.mode, r.telemetry)

    return lambda: env.reset(seed=0), run


def single_run(k: int, frame_skip: int = 1) -> tuple[Callable[[], None], Callable[[], None]]:
    env = gymnasium.make("wheelleg/Balance-v0", action_mode="residual", campaign=CAMPAIGN, frame_skip=frame_skip)
    zero = np.zeros(6, dtype=np.float32)

    def run() -> None:
        for _ in range(k // frame_skip):
            env.step(zero)

    return lambda: env.reset(seed=0), run


def python_loop_run(n: int, k: int) -> tuple[Callable[[], None], Callable[[], None]]:
    env = gymnasium.vector.SyncVectorEnv([lambda: WheellegEnv(action_mode="residual", campaign=CAMPAIGN) for _ in range(n)])
    zero = np.zeros((n, 6), dtype=np.float32)

    def run() -> None:
        for _ in range(k):
            env.step(zero)

    return lambda: env.reset(seed=0), run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=64)
    ap.add_argument("--periods", type=int, default=250)
    ap.add_argument("--frame-skip", type=int, default=10, help="control periods per step of the frame-skip rows")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)))
    ap.add_argument("--markdown", type=Path, help="replace this file's gym section (or append it)")
    args = ap.parse_args()
    n, k, th, fs = args.robots, args.periods, args.threads, args.frame_skip
    if k % fs:
        ap.error(f"--periods {k} must be a multiple of --frame-skip {fs}")
    where = machine()
    prep_f, run_f, _ = vector_run(n, k, th, fs)
    prep_f1, run_f1, _ = vector_run(n, k, 1, fs)
    prep_v, run_v, env_v = vector_run(n, k, th)
    prep_1, run_1, env_1 = vector_run(n, k, 1)
    bare_threaded, bare_one, bare_python, bare_lockstep = replay(env_v, k, th)
    prep_l, run_l = sil_loop_run(env_1, k)
    prep_b, run_b = stepper_run(env_1, k)
    prep_s, run_s = single_run(k)
    prep_sf, run_sf = single_run(k, fs)
    prep_p, run_p = python_loop_run(n, k)
    nothing = lambda: None  # noqa: E731
    configs: dict[str, tuple[Callable[[], None], Callable[[], None], int]] = {
        # the goal's pairs back to back (a ratio within a round sees the least of the load's drift)
        f"vector env, frame_skip {fs}, {th} threads": (prep_f, run_f, n * k),
        f"bare physics: mujoco.rollout, {th} threads": (nothing, bare_threaded, n * k),
        f"vector env, frame_skip {fs}, 1 thread": (prep_f1, run_f1, n * k),
        "bare physics: mujoco.rollout, 1 thread": (nothing, bare_one, n * k),
        f"vector env, {th} threads": (prep_v, run_v, n * k),
        "vector env, 1 thread": (prep_1, run_1, n * k),
        "bare mj_step from a Python loop": (nothing, bare_python, n * k),
        "bare mj_step from a Python loop, robots in lockstep": (nothing, bare_lockstep, n * k),
        "SIL loop alone: Simulation.run of each robot in turn": (prep_l, run_l, n * k),
        "BatchStepper.step alone, 1 thread": (prep_b, run_b, n * k),
        "single env (gymnasium.make)": (prep_s, run_s, k),
        f"single env, frame_skip {fs}": (prep_sf, run_sf, k),
        f"{n} single envs in a Python loop (SyncVectorEnv)": (prep_p, run_p, n * k),
    }
    rates: dict[str, list[float]] = {name: [] for name in configs}
    #: robot-steps per CPU-second of the process (all its threads): the work per robot-step, which the
    #: other processes of a shared machine move far less than the wall time
    cpu_rates: dict[str, list[float]] = {name: [] for name in configs}
    capacity: list[float] = []
    for r in range(args.rounds):
        alone, both = parallel_capacity()
        capacity.append(2 * alone / both)
        print(f"round {r + 1}: a CPU-bound loop: {alone:.2f} s alone, {both:.2f} s each for two at once", flush=True)
        for name, (prepare, run, steps) in configs.items():
            prepare()
            t0, c0 = time.perf_counter(), time.process_time()
            run()
            rates[name].append(steps / (time.perf_counter() - t0))
            cpu_rates[name].append(steps / (time.process_time() - c0))
            print(f"round {r + 1}: {name}: {rates[name][-1]:,.0f} robot-steps/s, {cpu_rates[name][-1]:,.0f} per CPU-s", flush=True)
    best = {name: float(np.median(v)) for name, v in rates.items()}

    def per_round(a: str, b: str) -> str:
        return ", ".join(f"{x / y:.2f}" for x, y in zip(rates[a], rates[b]))

    def ratio(a: str, b: str, of: dict[str, list[float]] = rates) -> float:
        """The median over rounds of a / b measured in the same round (the load moves between rounds)."""
        return float(np.median(np.array(of[a]) / np.array(of[b])))

    vecf, bare, vecf1, bare1, vec, vec1, bare_py, lockstep, sil, stepper, single, singlef, loop = configs
    cap = float(np.median(capacity))
    plant_note = "the plant's own cost per period (readings, AHRS, controller, actuator/sensor/timing models, truth), each robot's run in turn, one thread"
    stepper_note = "one period of all robots per call (the robots interleaved, each robot's log and the observations written per call)"
    env_note = "what the env's Python adds per step: actions, rewards, terminations, info"
    rows = [
        (vecf, best[vecf], bare, best[bare], f"goal ≥ 0.8×: {fs} periods per step, the action held"),
        (vecf1, best[vecf1], bare1, best[bare1], f"{th} threads give the frame-skip env {ratio(vecf, vecf1):.2f}×"),
        (vec, best[vec], bare, best[bare], "one period per step (frame_skip 1, the default)"),
        (vec1, best[vec1], bare1, best[bare1],
         f"{th} threads give the vector env {ratio(vec, vec1):.2f}×, rollout {ratio(bare, bare1):.2f}×; the machine gives 2 processes {cap:.2f}×"),
        (bare_py, best[bare_py], bare1, best[bare1], "MuJoCo called per physics step from Python"),
        (lockstep, best[lockstep], bare_py, best[bare_py], "the physics' own cost of stepping the robots in lockstep (each robot's MuJoCo data cold in cache)"),
        (sil, best[sil], bare1, best[bare1], plant_note),
        (stepper, best[stepper], sil, best[sil], stepper_note),
        (vec1, best[vec1], stepper, best[stepper], env_note),
        (vecf1, best[vecf1], vec1, best[vec1], "what frame_skip saves on one thread (the env's Python per step, the robots' interleaving)"),
        (single, best[single], vec, best[vec], "one robot per call: the env's Python per step dominates"),
        (singlef, best[singlef], single, best[single], f"one robot, {fs} periods per call"),
        (loop, best[loop], vec, best[vec], "what batching in Rust saves"),
    ]  # fmt: skip
    table = [
        "| figure | robot-steps/s | baseline | baseline robot-steps/s | ratio | ratio per CPU-s | note |",
        "|---|---|---|---|---|---|---|",
    ]
    table += [
        f"| {a} | {va:,.0f} | {b} | {vb:,.0f} | {ratio(a, b):.2f}× | {ratio(a, b, cpu_rates):.2f}× | {note} |"
        for a, va, b, vb, note in rows
    ]
    text = "\n".join(
        [
            SECTION,
            "## Gym vector env",
            "",
            f"Measured {time.strftime('%Y-%m-%d')} on {where}; load average at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
            f"`python benchmarks/bench_gym.py --robots {n} --periods {k} --frame-skip {fs} --rounds {args.rounds}` ({args.rounds} rounds, the "
            "configurations taken in turn; rates are medians over the rounds, ratios the medians of the ratios within a round; "
            "'ratio per CPU-s' compares robot-steps per CPU-second of the process, all its threads: the work per robot-step). "
            f"A robot-step is one 2 ms control period of one robot (two 1 ms physics steps), whatever the frame_skip; {n} robots of "
            "wheelleg/Balance-v0, mode residual with zero action (the shipped controller), the nominal robot "
            "(benchmarks/gym_nominal.toml); the bare-physics baselines replay the torques the vector env applied from the same states.",
            "",
            *table,
            "",
            "The ratios of each round (the machine's load moves them more than any change of code): vector env / rollout, "
            f"frame_skip {fs}, {th} threads: {per_round(vecf, bare)}; 1 thread: {per_round(vecf1, bare1)}; "
            f"frame_skip 1, {th} threads: {per_round(vec, bare)}; 1 thread: {per_round(vec1, bare1)}; SIL loop alone / rollout, 1 thread: "
            f"{per_round(sil, bare1)}. The machine's 2-process capacity (bench_campaign's CPU-bound loop, two at once "
            f"against one, each round): {', '.join(f'{c:.2f}' for c in capacity)}.",
            "",
            NOTE,
            "",
        ]
    )
    print(text)
    if args.markdown is not None:
        write_section(args.markdown, SECTION, text)


if __name__ == "__main__":
    main()
