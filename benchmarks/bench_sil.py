"""Cost of the SIL closed loop: µs of wall time per simulated millisecond, against bare mj_step.

Usage:  python benchmarks/bench_sil.py [--seconds S]
Same model, same run: the baseline is the physics alone on the closed loop's own
trajectory (its per-step ctrl replayed by mujoco.rollout, a C loop); bare `mj_step`
called from Python on the standing robot (hips held by MuJoCo alone, the figure
bench_mujoco.py measures) is shown too; then `wheelleg.sim.Simulation`
balancing with the Rust controller at 500 Hz and 1 kHz (noise, quantisation,
latency, envelopes and truth logging on) in the Rust loop (wheelleg.sim.native_loop,
what runs whenever no fault is injected) and in the Python loop (`native_loop=False`,
what runs while faults, the codec bus or the remote are in force), then with the
Python ZeroController (the Python harness without a controller). Best of seven
runs each, taken in turn; the ratio is closed loop / bare physics.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import wheelleg
from wheelleg import model as wm
from wheelleg.sim import Simulation, ZeroController


def best_of(fn, runs: int = 3) -> float:
    best = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bare_us_per_ms(seconds: float) -> float:
    m = wm.load("scene.xml")
    d = mujoco.MjData(m)
    r = wm.Robot(m)
    steps = round(seconds / m.opt.timestep)

    def run():
        r.reset(d, "standing")
        for _ in range(steps):
            mujoco.mj_step(m, d)

    return best_of(run) / (seconds * 1e3) * 1e6


def replay(seconds: float, control_hz: float = 500.0):
    """Physics alone on the closed loop's own trajectory: the per-step ctrl of a balancing
    run, replayed open loop from the same initial state by mujoco.rollout (a C loop).

    Returns (run, error): run() replays once; error() is the largest |qpos| difference
    between the replay's end and the closed loop's (~0 when it followed the same states).
    """
    from mujoco import rollout

    sim = Simulation("scene.xml", control_hz=control_hz, native_loop=False)
    sim.reset("standing")
    sim.set_command(enable=True)
    m, d = sim.model, sim.data
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    warm0 = d.qacc_warmstart.copy()
    ctrl: list[np.ndarray] = []
    actuate = sim.plant.actuate

    def recording_actuate(data):
        actuate(data)
        ctrl.append(data.ctrl.copy())

    sim.plant.actuate = recording_actuate
    sim.run(seconds)
    control = np.array(ctrl)[None]
    scratch = mujoco.MjData(m)
    out: dict[str, np.ndarray] = {}

    def run():
        out["states"], _ = rollout.rollout(m, scratch, state0[None], control, control_spec=mujoco.mjtState.mjSTATE_CTRL,
                                           initial_warmstart=warm0[None])  # fmt: skip

    def error() -> float:
        if "states" not in out:
            run()
        qpos_end = out["states"][0, -1, 1 : 1 + m.nq]  # FULLPHYSICS: time, qpos, qvel, ...
        return float(np.max(np.abs(qpos_end - d.qpos)))

    return run, error


def closed_loop(seconds: float, control_hz: float, controller=None, native_loop: bool = True):
    """run() balances the robot for `seconds` from the standing keyframe (noise, latency on)."""
    sim = Simulation("scene.xml", control_hz=control_hz, controller=controller, native_loop=native_loop)
    if native_loop and controller is None and sim.native_loop is None:
        raise RuntimeError(f"the Rust loop is unavailable: {sim.native_loop_unavailable}")

    def run():
        sim.reset("standing")
        sim.set_command(enable=True)
        sim.run(seconds)

    return run


def interleaved(runs: dict[str, object], seconds: float, repeats: int = 7) -> dict[str, float]:
    """µs per simulated ms of each run, best of `repeats`, the runs taken in turn so a
    burst of load on this shared machine hits all of them alike."""
    best = {name: float("inf") for name in runs}
    for _ in range(repeats):
        for name, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return {name: t / (seconds * 1e3) * 1e6 for name, t in best.items()}


def replay_us_per_ms(seconds: float, control_hz: float = 500.0) -> tuple[float, float]:
    """(µs per simulated ms of the replay, its end error); see `replay`."""
    run, error = replay(seconds, control_hz)
    return interleaved({"replay": run}, seconds)["replay"], error()


def sim_us_per_ms(seconds: float, control_hz: float, controller=None, native_loop: bool = True) -> float:
    return interleaved({"loop": closed_loop(seconds, control_hz, controller, native_loop)}, seconds)["loop"]


def breakdown(n: int = 3000) -> list[tuple[str, float]]:
    """µs per call of each part of one control period, on the balancing robot."""
    import timeit

    import numpy as np

    sim = Simulation("scene.xml", native_loop=False)
    sim.reset("standing")
    sim.set_command(enable=True)
    sim.run(0.5)
    m, d, plant = sim.model, sim.data, sim.plant
    row = np.zeros(64)
    mujoco.mj_step1(m, d)
    torques = np.zeros(6)

    def to_flat():
        np.take(plant.readings.flat, sim._flat_order, out=sim._flat64)
        sim._flat32[:] = sim._flat64

    parts = [
        ("mj_step1 + mj_step2 (physics, 1st substep)", lambda: (mujoco.mj_step1(m, d), mujoco.mj_step2(m, d))),
        ("plant.read (codecs, IMU noise)", lambda: plant.read(d)),
        ("sensor vector for step_flat", to_flat),
        ("controller.step_flat (Rust + pyo3)", lambda: sim.controller.step_flat(sim._flat32, plant.readings.fresh, sim._command_obj, 0.002)),
        ("plant.command (quantise, latency)", lambda: plant.command(torques)),
        ("plant.actuate (envelope; per substep)", lambda: plant.actuate(d)),
        ("truth: kinematics", lambda: sim._truth_kinematics(row)),
        ("truth: contacts", lambda: sim._truth_contacts(row)),
    ]
    return [(name, timeit.timeit(fn, number=n) / n * 1e6) for name, fn in parts]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run")
    args = ap.parse_args()
    s = args.seconds
    python_steps = bare_us_per_ms(s)
    bare_run, replay_err = replay(s)
    runs = {"bare physics: the loop's trajectory replayed (C)": bare_run}
    if hasattr(wheelleg, "Controller"):
        runs["Rust loop, Rust controller, 500 Hz"] = closed_loop(s, 500.0)
        runs["Rust loop, Rust controller, 1 kHz"] = closed_loop(s, 1000.0)
        runs["Python loop, Rust controller, 500 Hz"] = closed_loop(s, 500.0, native_loop=False)
        runs["Python loop, Rust controller, 1 kHz"] = closed_loop(s, 1000.0, native_loop=False)
    runs["harness only (ZeroController), 500 Hz"] = closed_loop(s, 500.0, ZeroController())
    us = interleaved(runs, s)
    bare = us[next(iter(runs))]
    rows = list(us.items())
    rows.insert(1, ("bare mj_step called from Python", python_steps))
    replay_err = replay_err()
    print(f"MuJoCo {mujoco.__version__}; {s:g} s simulated per run, best of 7 taken in turn; baseline: the first row")
    print(f"(the replay ends {replay_err:.1e} m/rad from the closed loop's final qpos)")
    print(f"{'':50s} {'us per sim ms':>14s} {'x bare':>7s} {'real-time factor':>17s}")
    for name, us in rows:
        print(f"{name:50s} {us:14.1f} {us / bare:7.2f} {1e3 / us:17.1f}")
    if hasattr(wheelleg, "Controller"):
        print("\none 500 Hz control period of the Python loop, by part (us per call):")
        for name, us in breakdown():
            print(f"  {name:44s} {us:6.2f}")


if __name__ == "__main__":
    main()
