"""Cost of the SIL closed loop: µs of wall time per simulated millisecond, against bare physics.

Usage:  python benchmarks/bench_sil.py [--seconds S]
Same model, same run: the baseline is the physics alone on the closed loop's own
trajectory (the torques it applied, replayed open loop by mujoco.rollout, a C loop);
bare `mj_step` called from Python is shown too. The loop is the one plant (rust/sil):
`wheelleg.sim.Simulation` balancing with the Rust controller at 500 Hz (noise,
quantisation, latency, envelopes, AHRS and truth logging on), nominal and under faults
(the codec bus with 20 % CAN frame loss), then with the core controller called from
Python per period (a Python controller in the loop), and the ZeroController. Best of
seven runs each, taken in turn; the ratio is closed loop / bare physics.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import wheelleg
from wheelleg import model as wm
from wheelleg.sim import Simulation, ZeroController
from wheelleg.sim.plant import MOTOR_JOINTS, MOTOR_SIGN


class CoreFromPython:
    """wheelleg.Controller called from Python per period (what any Python controller costs)."""

    telemetry_names = tuple(wheelleg.TELEMETRY_NAMES)

    def __init__(self) -> None:
        self.inner = wheelleg.Controller()
        self._fields = [k for k in dir(wheelleg.Command()) if not k.startswith("_")]

    def step(self, frame, command, dt):
        kw = {k: getattr(frame, k) for k in frame.__slots__}
        cmd = wheelleg.Command(**{k: getattr(command, k) for k in self._fields})
        return self.inner.step(wheelleg.SensorFrame(**kw), cmd, dt)

    def reset(self) -> None:
        self.inner.reset()


def bare_us_per_ms(seconds: float) -> float:
    m = wm.load("scene.xml")
    d = mujoco.MjData(m)
    r = wm.Robot(m)
    steps = round(seconds / m.opt.timestep)
    best = float("inf")
    for _ in range(3):
        r.reset(d, "standing")
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        best = min(best, time.perf_counter() - t0)
    return best / (seconds * 1e3) * 1e6


def _prepare(sim: Simulation, fault: bool) -> None:
    sim.reset("standing")
    sim.set_command(enable=True)
    if fault:
        sim.set_can_loss(0.2)


def closed_loop(seconds: float, control_hz: float = 500.0, controller=None, fault: bool = False):
    """run() balances the robot for `seconds` from the standing keyframe (noise, latency on);
    fault: the codec bus with 20 % CAN frame loss on both buses."""
    sim = Simulation("scene.xml", control_hz=control_hz, controller=controller, bus="codec" if fault else "ideal")

    def run():
        _prepare(sim, fault)
        sim.run(seconds)

    return run


def replay(seconds: float, fault: bool = False, control_hz: float = 500.0):
    """Physics alone on the closed loop's own trajectory: the joint torques a balancing run
    applied (per control period, held over its substeps), replayed open loop from the same
    initial state by mujoco.rollout. Returns (run, error): error() is the largest |qpos|
    difference between the replay's end and the loop's (small: the loop's envelope acts per
    physics step, the replay holds each period's torques)."""
    from mujoco import rollout

    sim = Simulation("scene.xml", control_hz=control_hz, bus="codec" if fault else "ideal")
    _prepare(sim, fault)
    m, d = sim.model, sim.data
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    warm0 = d.qacc_warmstart.copy()
    log = sim.run(seconds)
    act = [m.actuator(j).id for j in MOTOR_JOINTS]
    ctrl = np.zeros((len(log) * sim.substeps, m.nu))
    ctrl[:, act] = np.repeat(log["torque_applied_nm"] * MOTOR_SIGN, sim.substeps, axis=0)
    scratch = mujoco.MjData(m)
    out: dict[str, np.ndarray] = {}

    def run():
        out["states"], _ = rollout.rollout(m, scratch, state0[None], ctrl[None], control_spec=mujoco.mjtState.mjSTATE_CTRL,
                                           initial_warmstart=warm0[None])  # fmt: skip

    def error() -> float:
        if "states" not in out:
            run()
        qpos_end = out["states"][0, -1, 1 : 1 + m.nq]  # FULLPHYSICS: time, qpos, qvel, ...
        return float(np.max(np.abs(qpos_end - d.qpos)))

    return run, error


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run")
    args = ap.parse_args()
    s = args.seconds
    python_steps = bare_us_per_ms(s)
    bare_nominal, err_nominal = replay(s)
    bare_fault, err_fault = replay(s, fault=True)
    runs = {
        "bare physics, nominal trajectory replayed (C)": bare_nominal,
        "SIL loop, Rust controller, 500 Hz": closed_loop(s),
        "bare physics, fault trajectory replayed (C)": bare_fault,
        "SIL loop, codec bus + 20 % CAN loss, 500 Hz": closed_loop(s, fault=True),
        "SIL loop, core controller called from Python": closed_loop(s, controller=CoreFromPython()),
        "SIL loop, ZeroController (Python)": closed_loop(s, controller=ZeroController()),
    }
    us = interleaved(runs, s)
    names = list(runs)
    base = {names[1]: us[names[0]], names[3]: us[names[2]]}
    print(f"MuJoCo {mujoco.__version__}; {s:g} s simulated per run, best of 7 taken in turn")
    print(f"(replays end {err_nominal():.1e} / {err_fault():.1e} m/rad from the loops' final qpos)")
    print(f"bare mj_step called from Python: {python_steps:.1f} us per sim ms")
    print(f"{'':50s} {'us per sim ms':>14s} {'x bare':>7s} {'real-time factor':>17s}")
    for name in names:
        ratio = us[name] / base.get(name, us[names[0]])
        print(f"{name:50s} {us[name]:14.1f} {ratio:7.2f} {1e3 / us[name]:17.1f}")
    per_period = (us[names[4]] - us[names[1]]) * 2.0  # µs per sim ms → per 2 ms period
    print(f"\na Python controller in the loop costs {per_period:.1f} us per period more than the Rust one")


if __name__ == "__main__":
    main()
