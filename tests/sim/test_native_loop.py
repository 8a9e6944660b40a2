"""The Rust loop (wheelleg.sim.native_loop) against the Python loop: the same log, value for value.

The Python loop is the reference; the Rust one is what runs whenever no fault is in
force. Every comparison is exact (np.array_equal): both do the same f64 operations in
the same order, call the same MuJoCo and the same core controller.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import wheelleg
from wheelleg.sim import Simulation, ZeroController
from wheelleg.sim import native_loop as nl

pytestmark = pytest.mark.skipif(not hasattr(wheelleg._native, "SilLoop"), reason="wheelleg._native without SilLoop")


def assert_same_log(a, b) -> None:
    assert a.names == b.names
    differ = [k for k in a.names if not np.array_equal(a[k], b[k], equal_nan=True)]
    assert not differ, f"arrays that differ between the Rust and Python loops: {differ}"
    assert len(a) > 0


def both(script, **kwargs):
    """Run `script(sim) -> list of logs` on a Rust-loop and a Python-loop Simulation."""
    fast = Simulation(native_loop=True, **kwargs)
    assert fast.native_loop is not None, fast.native_loop_unavailable
    slow = Simulation(native_loop=False, **kwargs)
    assert slow.native_loop is None
    return script(fast), script(slow)


def drive_script(sim):
    sim.reset("standing")
    sim.set_command(enable=True)
    logs = [sim.run(0.6)]
    sim.set_command(ramp_s=0.4, speed_m_s=0.6, yaw_rate_rad_s=0.5)  # ramps carried over run boundaries
    sim.apply_impulse([4.0, 1.0, 0.0], 0.05)
    logs.append(sim.run(0.25))
    sim.set_friction_patch(0.2, 0.6, 0.3)
    logs.append(sim.run(0.5))
    sim.set_command(leg_length_m=0.25, ramp_s=0.2)
    logs.append(sim.run(0.4))
    return logs


@pytest.mark.parametrize(
    "kwargs",
    [
        {},  # noise, latency, quantisation, envelopes, the AHRS: the scenario defaults
        {"noise": False, "latency": False, "quantise": False, "envelope": False},
        {"latency": 3, "attitude": "imu", "seed": 7},
        {"control_hz": 1000.0},
    ],
    ids=["defaults", "ideal", "latency3-imu", "1kHz"],
)
def test_same_log_as_python_loop(kwargs):
    fast, slow = both(drive_script, **kwargs)
    for a, b in zip(fast, slow):
        assert_same_log(a, b)


def test_jump_same_log():
    def script(sim):
        sim.reset("standing")
        sim.set_command(enable=True)
        sim.run(1.5)
        sim.set_command(jump=True)
        log = sim.run(1.5)
        return [log]

    (a,), (b,) = both(script)
    assert_same_log(a, b)
    assert np.ptp(a["truth_wheel_z_m"]) > 0.05  # it did jump: contacts came and went


def test_handover_around_python_only_stretches():
    """Rust → faults (Python loop) → Rust: held readings, the latency line with lost frames,
    the noise stream and the AHRS carry across, so the whole run equals the Python one."""

    def script(sim):
        sim.reset("standing")
        sim.set_command(enable=True)
        logs = [sim.run(0.8)]
        sim.set_can_loss(0.3, "both")
        sim.set_motor_offline("left_hip_e")
        logs.append(sim.run(0.05))
        sim.set_motor_offline("left_hip_e", False)
        sim.set_can_loss(0.0)
        logs.append(sim.run(0.6))
        return logs

    fast, slow = both(script)
    for a, b in zip(fast, slow):
        assert_same_log(a, b)
    assert fast[1]["sensor_fresh"].min() == 0.0  # the middle stretch really had faults


def test_state_after_run_matches():
    def script(sim):
        sim.reset("standing")
        sim.set_command(enable=True, ramp_s=0.0)
        sim.set_command(speed_m_s=0.3, ramp_s=2.0)
        sim.run(0.5)
        return sim

    fast, slow = both(script)
    assert fast.time_s == slow.time_s and fast._step == slow._step
    np.testing.assert_array_equal(fast.data.qpos, slow.data.qpos)
    np.testing.assert_array_equal(fast.plant.readings.flat, slow.plant.readings.flat)
    np.testing.assert_array_equal(fast.plant.joint_command_nm, slow.plant.joint_command_nm)
    assert fast.command == slow.command
    assert fast._ramps == slow._ramps and len(fast._ramps) == 1  # the 2 s ramp is still running
    assert fast.controller.mode == slow.controller.mode


def test_python_controller_uses_the_python_loop():
    sim = Simulation(controller=ZeroController())
    assert sim.native_loop is None and "Rust controller" in sim.native_loop_unavailable


def test_contact_layout_reads_back_ncon_and_geoms():
    sim = Simulation()
    sim.reset("standing")
    for _ in range(5):
        mujoco.mj_step(sim.model, sim.data)
    assert sim.data.ncon > 0
    layout = nl.contact_layout(sim.model)
    nl.check_contact_layout(sim.data, layout)  # raises if the offsets read anything else
    wrong = dict(layout, ncon_offset=layout["ncon_offset"] + 4)
    with pytest.raises(nl.NativeLoopUnavailable, match="ncon"):
        nl.check_contact_layout(sim.data, wrong)
    wrong = dict(layout, contact_geom_offset=layout["contact_geom_offset"] + 8)
    with pytest.raises(nl.NativeLoopUnavailable, match="contact"):
        nl.check_contact_layout(sim.data, wrong)


def test_bad_arguments_name_the_value():
    sim = Simulation()
    d = sim.data
    arrays = {"qpos": d.qpos, "qvel": d.qvel[::2]}
    with pytest.raises(ValueError, match="qvel.*contiguous"):
        wheelleg._native.SilLoop(nl.library_path(), sim.model._address, d._address, arrays, {})
    with pytest.raises(ValueError, match="no MuJoCo|cannot use MuJoCo library"):
        wheelleg._native.SilLoop("/nonexistent/libmujoco.so", sim.model._address, d._address, {}, {})
    with pytest.raises(ValueError, match="address"):
        wheelleg._native.SilLoop(nl.library_path(), 0, d._address, {}, {})
    loop = sim.native_loop
    z = np.zeros
    with pytest.raises(ValueError, match="truth must have shape"):
        loop.run(sim.controller, None, 10, 0, 0, z(8), [], [], [], None, [0.0] * 6 + [1.0, 0, 0, 0], 0.0,
                 z(6), z(6), z((0, 6)), z(28), z(10), z((10, 5)), z((10, 28)), z((10, 0), dtype=np.float32),
                 z((10, 8)), z((10, 6)), z((10, 6)))  # fmt: skip
    with pytest.raises(ValueError, match="friction patch"):
        loop.run(sim.controller, None, 0, 0, 0, z(8), [], [], [(1.0, 0.5, 0.3)], None, [0.0] * 6 + [1.0, 0, 0, 0], 0.0,
                 z(6), z(6), z((0, 6)), z(28), z(0), z((0, 30)), z((0, 28)), z((0, len(wheelleg.TELEMETRY_NAMES)), dtype=np.float32),
                 z((0, 8)), z((0, 6)), z((0, 6)))  # fmt: skip


def test_falls_back_to_the_python_loop_when_mujoco_is_not_understood(monkeypatch):
    """A MuJoCo build whose mjData the offsets search cannot read: the Python loop runs, and says why."""

    def unreadable(model):
        raise nl.NativeLoopUnavailable("found 0 candidates for ncon in mjData (expected one)")

    monkeypatch.setattr(nl, "_found_layout", None)
    monkeypatch.setattr(nl, "contact_layout", unreadable)
    sim = Simulation()
    assert sim.native_loop is None and "ncon" in sim.native_loop_unavailable
    sim.reset("standing")
    sim.set_command(enable=True)
    log = sim.run(0.2)
    assert len(log) == 100 and sim.controller.mode in ("StandUp", "Balance")


@pytest.mark.parametrize("name", ["s12_drop_050_v05", "s08c_wall", "s14_jump_onto_step"])
def test_contact_scenarios_same_log(name):
    """Scenarios where the body meets the world (an edge's face, a wall, a step): the
    contact truth of the Rust loop is the Python loop's."""
    from wheelleg.sim.scenario import run_scenario

    fast, slow = run_scenario(name, native_loop=True).log, run_scenario(name, native_loop=False).log
    assert_same_log(fast, slow)
