"""The closed loop: timing, command path, disturbances, the Log, and agreement with the Rust controller."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from sim_helpers import ScriptedController, probed

import wheelleg
from wheelleg.sim import COMMAND_FIELDS, Log, Simulation, ZeroController
from wheelleg.sim.plant import MOTOR_SIGN


# -- timing -------------------------------------------------------------------------------------
@pytest.mark.parametrize(("hz", "substeps"), [(500.0, 2), (1000.0, 1), (250.0, 4)])
def test_control_period_is_whole_physics_steps(hz, substeps):
    sim = Simulation(plant="ideal", controller=ZeroController(), control_hz=hz)
    assert sim.substeps == substeps and sim.period_s == pytest.approx(1.0 / hz)
    log = sim.run(0.1)
    assert len(log) == round(0.1 * hz)
    np.testing.assert_allclose(np.diff(log.time_s), 1.0 / hz, atol=1e-12)
    assert sim.data.time == pytest.approx(0.1)


@pytest.mark.parametrize("hz", [400.0, 333.0, 2000.0, 0.0])
def test_control_period_not_a_multiple_is_a_clear_error(hz):
    with pytest.raises(ValueError, match="control_hz|whole multiple"):
        Simulation(plant="ideal", controller=ZeroController(), control_hz=hz)


# -- command path -------------------------------------------------------------------------------
@pytest.mark.parametrize("latency", [False, True, 2])
def test_closed_loop_latency_in_periods(latency):
    step_at = 10
    ctrl = ScriptedController(lambda k: np.r_[np.zeros(4), 1.0, 1.0] if k >= step_at else np.zeros(6))
    sim = Simulation(plant="ideal", controller=ctrl, latency=latency, noise=False)
    log = sim.run(0.1)
    delay = {False: 0, True: 1, 2: 2}[latency]
    applied = log["torque_applied_nm"][:, 4]
    assert np.all(applied[: step_at + delay] == 0.0)
    assert applied[step_at + delay] == pytest.approx(1.0, abs=2e-3)  # C620 current quantisation
    np.testing.assert_array_equal(log["tel_period"], np.arange(len(log)))
    # the right wheel motor is mirrored: +1 N·m in its frame is −1 N·m at the joint
    assert sim.data.ctrl[sim.model.actuator("right_wheel").id] == pytest.approx(-1.0, abs=2e-3)
    assert log["torque_applied_nm"][-1, 5] == pytest.approx(1.0, abs=2e-3)


def test_controller_sees_readings_not_truth():
    ctrl = ScriptedController(lambda k: np.zeros(6))
    sim = Simulation(plant="ideal", controller=ctrl, noise=True)
    sim.run(0.02)
    frame = ctrl.frames[0]  # at the keyframe
    assert set(frame.__slots__) == {
        "hip_angle_rad", "hip_velocity_rad_s", "hip_torque_nm", "wheel_angle_rad", "wheel_velocity_rad_s",
        "wheel_torque_nm", "imu_quat_wxyz", "imu_gyro_rad_s", "imu_accel_m_s2", "fresh",
    }  # fmt: skip
    # right hip A reads −q + 0.3 (mirrored, offset): at the standing key q ≈ 0.494 rad
    assert frame.hip_angle_rad[2] == pytest.approx(-0.4936 + 0.3, abs=2e-3)


def test_command_ramps_linearly_and_logs():
    sim = Simulation(plant="ideal", controller=ZeroController())
    sim.set_command(enable=True)
    sim.set_command(ramp_s=1.0, speed_m_s=1.0, turn_compensation=False)
    log = sim.run(1.5)
    v = log["cmd_speed_m_s"]
    assert v[0] == 0.0
    assert v[log.time_s.searchsorted(0.5)] == pytest.approx(0.5, abs=1e-9)
    assert v[log.time_s.searchsorted(1.2)] == 1.0
    assert np.all(log["cmd_turn_compensation"] == 0.0) and np.all(log["cmd_enable"] == 1.0)
    assert sim.command["speed_m_s"] == 1.0
    with pytest.raises(ValueError, match="unknown command field"):
        sim.set_command(sped_m_s=1.0)
    with pytest.raises(ValueError, match="bool"):
        sim.set_command(enable=1)


# -- disturbances -------------------------------------------------------------------------------
def test_impulse_changes_momentum_by_the_impulse():
    sim = Simulation(plant="ideal", controller=ZeroController(), noise=False)
    sim.model.opt.gravity[:] = 0.0
    sim.data.qpos[2] += 0.5  # float clear of the floor
    mujoco.mj_forward(sim.model, sim.data)
    mass_kg = float(sim.model.body_subtreemass[0])
    sim.apply_impulse([4.0, -2.0, 1.0], duration_s=0.05)
    sim.run(0.2)
    mujoco.mj_subtreeVel(sim.model, sim.data)
    # joint armature keeps ~0.1 % of the momentum out of the body masses; one physics step would be 2 %
    np.testing.assert_allclose(sim.data.subtree_linvel[0] * mass_kg, [4.0, -2.0, 1.0], atol=0.01)
    assert not np.any(sim.data.xfrc_applied)  # the push ended


def test_force_lasts_its_duration():
    sim = Simulation(plant="ideal", controller=ZeroController(), noise=False)
    sim.model.opt.gravity[:] = 0.0
    sim.data.qpos[2] += 0.5
    mujoco.mj_forward(sim.model, sim.data)
    sim.apply_force([10.0, 0.0, 0.0], duration_s=0.3)
    sim.run(0.5)
    mujoco.mj_subtreeVel(sim.model, sim.data)
    assert sim.data.subtree_linvel[0, 0] * float(sim.model.body_subtreemass[0]) == pytest.approx(3.0, abs=0.01)
    with pytest.raises(ValueError, match="no body"):
        sim.apply_force([1, 0, 0], 0.1, body="nose")


def test_friction_patch_switches_with_wheel_position():
    sim = Simulation(plant="ideal", controller=ZeroController(), noise=False)
    wheel = sim.model.geom("left_wheel").id
    sim.set_friction_patch(2.0, 3.0, 0.2)
    sim.run(0.01)
    assert sim.model.geom_friction[wheel, 0] == 1.0  # wheels near x = 0
    sim.set_friction_patch(-1.0, 1.0, 0.2)
    sim.run(0.01)
    assert sim.model.geom_friction[wheel, 0] == pytest.approx(0.2)
    assert sim.model.geom_priority[wheel] > sim.model.geom_priority[sim.model.geom("floor").id]
    sim.reset()
    assert sim.model.geom_friction[wheel, 0] == 1.0 and sim.model.geom_priority[wheel] == 0


# -- the Log ------------------------------------------------------------------------------------
def test_log_names_shapes_and_npz_round_trip(tmp_path):
    sim = Simulation(plant="ideal", controller=ScriptedController(lambda k: np.zeros(6)), seed=3)
    log = sim.run(0.2)
    n = len(log)
    assert n == 100
    shapes = {
        "time_s": (n,), "truth_pos_m": (n, 3), "truth_quat_wxyz": (n, 4), "truth_phi_rad": (n,),
        "truth_vel_m_s": (n, 3), "truth_forward_vel_m_s": (n,), "truth_normal_force_n": (n, 2),
        "truth_loop_gap_m": (n, 2), "truth_wheel_slip_m_s": (n, 2), "truth_body_ground_contact": (n,),
        "sensor_motor_angle_rad": (n, 6), "sensor_imu_accel_m_s2": (n, 3), "torque_cmd_nm": (n, 6),
        "torque_applied_nm": (n, 6), "tel_period": (n,),
    }  # fmt: skip
    for name, shape in shapes.items():
        assert log[name].shape == shape, name
    for field in COMMAND_FIELDS:
        assert log.command(field).shape == (n,)
    # standing on the floor: the wheels carry the weight, the loops are closed, φ = −pitch
    total_weight_n = float(sim.model.body_subtreemass[1]) * 9.81
    assert log["truth_normal_force_n"][-1].sum() == pytest.approx(total_weight_n, rel=0.05)
    assert log["truth_loop_gap_m"].max() < 1e-4
    np.testing.assert_array_equal(log["truth_phi_rad"], -log["truth_pitch_rad"])
    path = log.save(tmp_path / "run.npz")
    back = Log.load(path)
    assert back.names == log.names
    for name in log.names:
        np.testing.assert_array_equal(back[name], log[name])
    assert back.meta == {**log.meta}
    assert back.meta["seed"] == 3 and back.meta["scene"] == "scene.xml"
    with pytest.raises(KeyError, match="no array"):
        log["truth_nothing"]


def test_log_concat_and_window():
    sim = Simulation(plant="ideal", controller=ZeroController())
    a, b = sim.run(0.1), sim.run(0.1)
    both = Log.concat([a, b])
    assert len(both) == 100
    np.testing.assert_allclose(np.diff(both.time_s), 0.002, atol=1e-12)
    assert both.window(0.05, 0.1).sum() == 26


def test_zero_controller_falls():
    sim = Simulation(plant="ideal", controller=ZeroController(), noise=False)
    log = sim.run(2.0)
    assert log["truth_body_ground_contact"].max() == 1.0
    # any contact includes the ground-like ones
    assert np.all(log["truth_body_any_contact"] >= log["truth_body_ground_contact"])
    assert abs(math.degrees(log["truth_phi_rad"][-1])) > 20.0


def test_body_any_contact_sees_the_edge_face_that_fell_ignores():
    """Rolling off the 0.5 m platform at 0.5 m/s the rear bumper grazes the platform's
    vertical face (normal horizontal): body_any_contact, not body_ground_contact."""
    from wheelleg.sim.scenario import run_scenario

    log = run_scenario("s12_drop_050_v05").log
    face = (log["truth_body_any_contact"] > 0.5) & (log["truth_body_ground_contact"] < 0.5)
    assert 0.01 < face.sum() * 0.002 < 0.1
    assert log["truth_body_ground_contact"].max() == 0.0


def test_bad_keyframe_is_named():
    sim = Simulation(plant="ideal", controller=ZeroController())
    with pytest.raises(ValueError, match="no keyframe 'sitting'"):
        sim.reset("sitting")


# -- the Rust controller ------------------------------------------------------------------------
class _CoreThroughPython:
    """wheelleg.Controller called from Python per period, with the frames a Python controller gets."""

    telemetry_names = tuple(wheelleg.TELEMETRY_NAMES)

    def __init__(self):
        self.inner = wheelleg.Controller()

    def step(self, frame, command, dt):
        kw = {k: getattr(frame, k) for k in frame.__slots__}
        cmd = wheelleg.Command(**{k: getattr(command, k) for k in COMMAND_FIELDS})
        return self.inner.step(wheelleg.SensorFrame(**kw), cmd, dt)

    def reset(self):
        self.inner.reset()

    def attitude_aid_m_s2(self):
        return self.inner.attitude_aid_m_s2()


def test_python_controller_path_equals_the_in_loop_core_controller():
    """The core controller inside the Rust loop and the same controller called from Python
    per period (Python frames and commands) give the same log, value for value."""
    logs = []
    for controller in (None, _CoreThroughPython()):
        sim = Simulation(plant="ideal", noise=True, controller=controller, seed=3)
        sim.set_command(enable=True)
        first = sim.run(0.5)
        sim.set_command(ramp_s=0.2, speed_m_s=0.4)
        logs.append(Log.concat([first, sim.run(0.5)]))
    a, b = logs
    assert a.names == b.names
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert len(a.telemetry_names) == len(wheelleg.TELEMETRY_NAMES)


def test_plant_and_controller_agree_on_motor_frames():
    """The controller's leg state from the plant's readings equals the truth of the MJCF (MotorMap vs plant table)."""
    sim = Simulation(plant="ideal", noise=False, latency=False)
    log = sim.run(0.004)
    fb = wheelleg.FiveBar()
    r = sim.robot
    for leg, side in enumerate(("left", "right")):
        phi1, phi4 = r.hip_angles_rad(sim.data, side)
        pose = fb.forward(phi1, phi4)
        suffix = "lr"[leg]
        assert log.telemetry(f"l0_m_{suffix}")[-1] == pytest.approx(pose.l0, abs=2e-4)
        assert log.telemetry(f"phi0_rad_{suffix}")[-1] == pytest.approx(pose.phi0, abs=2e-3)
    assert log.telemetry("pitch_rad")[-1] == pytest.approx(log["truth_phi_rad"][-1], abs=1e-3)
    assert log.telemetry("roll_rad")[-1] == pytest.approx(log["truth_roll_rad"][-1], abs=1e-3)


def test_wheel_sign_agreement_when_driving():
    """Commanded forward speed moves the robot forward in the world and the estimate agrees in sign."""
    sim = Simulation(plant="ideal", seed=1)
    sim.set_command(enable=True)
    sim.run(0.5)
    sim.set_command(ramp_s=0.5, speed_m_s=0.5)
    log = sim.run(2.0)
    assert log["truth_pos_m"][-1, 0] > 0.3
    # rolling on a grippy floor: the truth slip (centre speed − r·spin) stays ~0; a sign slip would read 2v
    assert np.abs(log["truth_wheel_slip_m_s"]).max() < 0.02
    np.testing.assert_allclose(log["truth_wheel_forward_vel_m_s"][-1], 0.5, atol=0.1)
    assert log.telemetry("v_est_m_s")[-1] == pytest.approx(log["truth_forward_vel_m_s"][-1], abs=0.1)
    np.testing.assert_array_equal(np.sign(log["torque_applied_nm"][-1, 4:]) * MOTOR_SIGN[4:] != 0, [True, True])


def test_harness_command_fields_are_the_rust_commands():
    """Scenario files may set exactly the fields of wheelleg.Command, with its defaults."""
    probe = wheelleg.Command()
    fields = {k for k in dir(probe) if not k.startswith("_")}
    assert set(COMMAND_FIELDS) == fields
    for k, v in COMMAND_FIELDS.items():
        if k == "leg_length_m":  # None: the standing leg of the robot the controller steps (the harness's is the robot's)
            assert probe.leg_length_m is None
            continue
        assert getattr(probe, k) == pytest.approx(v), k
    with pytest.raises(ValueError):
        Simulation(plant="ideal").set_command(no_such_field=1.0)


def test_truth_row_matches_the_model_accessors():
    sim, probe = probed()
    log = sim.run(0.3)  # moving: legs folding, body tipping
    data = mujoco.MjData(sim.model)  # the last sample instant's state, derived again by mj_forward
    data.qpos[:], data.qvel[:] = probe.qpos[-1], probe.qvel[-1]
    mujoco.mj_forward(sim.model, data)
    pose = sim.robot.base_pose(data)
    np.testing.assert_allclose(log["truth_pos_m"][-1], pose.pos_m)
    np.testing.assert_allclose(log["truth_vel_m_s"][-1], pose.lin_vel_m_s)
    np.testing.assert_allclose(log["truth_ang_vel_rad_s"][-1], pose.ang_vel_rad_s)
    assert log["truth_phi_rad"][-1] == pytest.approx(sim.robot.base_pitch_rad(data), abs=1e-9)
    for i, side in enumerate(("left", "right")):
        assert log["truth_loop_gap_m"][-1, i] == pytest.approx(sim.robot.loop_gap_m(data, side), abs=1e-12)
        assert log["truth_wheel_z_m"][-1, i] == pytest.approx(data.body(f"{side}_wheel").xpos[2], abs=1e-12)
    yaw = log["truth_yaw_rad"][-1]
    v = pose.lin_vel_m_s
    assert log["truth_forward_vel_m_s"][-1] == pytest.approx(math.cos(yaw) * v[0] + math.sin(yaw) * v[1])


def _jump_log(envelope: bool) -> Log:
    sim = Simulation(plant="ideal", seed=0, envelope=envelope)
    sim.reset("standing")
    sim.set_command(enable=True)
    first = sim.run(1.0)
    sim.set_command(jump=True)
    return Log.concat([first, sim.run(0.8)])


def _applied_beyond_envelope(log: Log) -> int:
    """Samples where a motor's applied torque exceeds its torque-speed envelope (motoring quadrant)."""
    from wheelleg import motors

    torque, speed = log["torque_applied_nm"], log["sensor_motor_velocity_rad_s"]
    count = 0
    for m, spec in enumerate([motors.CYBERGEAR] * 4 + [motors.M3508] * 2):
        tq, sp = torque[:, m], speed[:, m]
        bound = np.where(tq * sp > 0.0, spec.max_motoring_torque_nm(np.abs(sp)), spec.peak_torque_nm)
        count += int(np.sum(np.abs(tq) > bound + 0.05))
    return count


def test_envelope_check_judges_what_the_controller_asked_for():
    """The plant's torque-speed envelopes are real (without them a jump's thrust applies more than
    the motors can give), and the scenario metric `envelope_violations` counts the torque the
    controller asked for, which the envelope does not clip: the thrust asks beyond it."""
    from wheelleg.sim.metrics import METRICS

    with_env, without_env = _jump_log(True), _jump_log(False)
    assert _applied_beyond_envelope(with_env) == 0
    assert _applied_beyond_envelope(without_env) > 10
    # 8 samples since the thrust ends at the take-off speed the clearance needs (jump_height.rs; ~55 to the stop)
    assert METRICS["envelope_violations"](with_env, 0.0, 1.8) > 0.0
    # and the jump really left the ground both times
    assert METRICS["flight_detected"](with_env, 1.0, 1.8) == 1.0


def test_a_simulation_made_in_one_thread_runs_in_another():
    """A viewer may step the simulation from a worker thread: the plant is not bound to the thread that made it."""
    import threading

    sim = Simulation(plant="ideal")
    sim.set_command(enable=True)
    out: dict[str, Log] = {}
    worker = threading.Thread(target=lambda: out.setdefault("log", sim.run(0.2)))
    worker.start()
    worker.join()
    assert len(out["log"]) == 100 and out["log"]["tel_mode"][-1] > 0.0


def test_the_core_controller_loop_lets_other_python_threads_run():
    """With the core controller nothing in the loop needs Python per period: the run releases
    the GIL, so a UI thread keeps going (its longest pause is far below the run's wall time)."""
    import threading
    import time

    sim = Simulation(plant="ideal")
    sim.set_command(enable=True)
    sim.run(0.1)
    span: dict[str, float] = {}

    def work():
        span["t0"] = time.perf_counter()
        sim.run(10.0)
        span["t1"] = time.perf_counter()

    worker = threading.Thread(target=work)
    worker.start()
    stamps = []
    while worker.is_alive():
        stamps.append(time.perf_counter())
    worker.join()
    inside = [t for t in stamps if span["t0"] <= t <= span["t1"]]
    wall = span["t1"] - span["t0"]
    pauses = np.diff([span["t0"], *inside, span["t1"]])  # the UI thread's pauses during the run
    assert pauses.max() < 0.3 * wall, (pauses.max(), wall)
