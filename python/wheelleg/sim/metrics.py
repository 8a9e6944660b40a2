"""Figures of merit over a Log: the registry scenario criteria name.

Every metric is `f(log, t0_s, t1_s, **params) -> float`, evaluated over the rows
with t0_s ≤ time_s ≤ t1_s. Boolean metrics return 1.0 (true) or 0.0 and are
judged with ``==``. Times that are never reached are ``inf``. Angles use the
truth of the Log (conventions: φ nose up positive, roll left side up positive).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wheelleg.sim.log import Log

#: |φ| or |roll| beyond this counts as a fall even without body contact, deg.
FALL_ANGLE_DEG = 60.0


class MetricError(ValueError):
    """A metric cannot be evaluated on this Log (empty window, missing telemetry, zero command...)."""


@dataclass(frozen=True)
class Metric:
    name: str
    fn: Callable[..., float]
    unit: str
    boolean: bool
    doc: str

    @property
    def params(self) -> dict[str, object]:
        """Optional keyword parameters and their defaults."""
        sig = inspect.signature(self.fn)
        return {k: p.default for k, p in list(sig.parameters.items())[3:]}

    def __call__(self, log: Log, t0_s: float, t1_s: float, **params) -> float:
        unknown = set(params) - set(self.params)
        if unknown:
            raise MetricError(f"metric {self.name!r} has no parameter {sorted(unknown)[0]!r}; it takes {sorted(self.params)}")
        return float(self.fn(log, t0_s, t1_s, **params))


METRICS: dict[str, Metric] = {}


def metric(unit: str, boolean: bool = False):
    def register(fn):
        METRICS[fn.__name__] = Metric(fn.__name__, fn, unit, boolean, (fn.__doc__ or "").strip())
        return fn

    return register


# -- helpers ----------------------------------------------------------------------------------
def _rows(log: Log, t0_s: float, t1_s: float) -> np.ndarray:
    mask = log.window(t0_s, t1_s)
    if not mask.any():
        raise MetricError(f"no samples in the window [{t0_s}, {t1_s}] s (log covers {log.time_s[0]:.3f}..{log.time_s[-1]:.3f} s)")
    return mask


def _period_s(log: Log) -> float:
    """The control period of the log (s), from its time stamps."""
    t = log.time_s
    if len(t) < 2:
        raise MetricError("a duration needs two samples in the log")
    return float(t[1] - t[0])


def _telemetry(log: Log, name: str) -> np.ndarray:
    try:
        return log.telemetry(name).astype(float)
    except KeyError as e:
        raise MetricError(str(e.args[0])) from None


def fallen(body_ground_contact: np.ndarray, phi_rad: np.ndarray, roll_rad: np.ndarray) -> np.ndarray:
    """The scenarios' fall, per sample (truth columns of the same names): a non-wheel robot geom
    touches the ground, or |φ| or |roll| > FALL_ANGLE_DEG. The gym environments terminate on it."""
    lim = math.radians(FALL_ANGLE_DEG)
    return (np.asarray(body_ground_contact) > 0.5) | (np.abs(phi_rad) > lim) | (np.abs(roll_rad) > lim)


def _fall_flags(log: Log, w: np.ndarray) -> np.ndarray:
    return fallen(log["truth_body_ground_contact"][w], log["truth_phi_rad"][w], log["truth_roll_rad"][w])


def _settle_index(ok: np.ndarray) -> int | None:
    """First index from which `ok` holds to the end, or None if the last sample is not ok."""
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return 0 if bad.size == 0 else int(bad[-1]) + 1


# -- attitude ---------------------------------------------------------------------------------
@metric("deg")
def max_abs_pitch_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest |φ| (seed body pitch) in the window."""
    w = _rows(log, t0_s, t1_s)
    return math.degrees(float(np.max(np.abs(log["truth_phi_rad"][w]))))


@metric("deg")
def rms_pitch_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """Root mean square of φ in the window (about zero, not about the mean)."""
    w = _rows(log, t0_s, t1_s)
    return math.degrees(float(np.sqrt(np.mean(log["truth_phi_rad"][w] ** 2))))


@metric("deg")
def pitch_std_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """Root mean square of φ about its mean in the window: the balance's quality, without the
    constant tilt an accelerometer bias puts in (the attitude filter cannot observe it)."""
    w = _rows(log, t0_s, t1_s)
    return math.degrees(float(np.std(log["truth_phi_rad"][w])))


@metric("deg")
def abs_mean_pitch_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """|mean φ| in the window: the constant tilt (at rest, the IMU's accelerometer bias)."""
    w = _rows(log, t0_s, t1_s)
    return math.degrees(abs(float(np.mean(log["truth_phi_rad"][w]))))


@metric("deg")
def pitch_excursion_deg(log: Log, t0_s: float, t1_s: float, before_s: float = 0.5) -> float:
    """Largest |φ − φ̄| in the window, φ̄ the mean φ over the before_s ahead of t0: how far a
    disturbance tips the body from where it stood (the bias-induced tilt taken out)."""
    if not 0.0 < before_s <= t0_s:
        raise MetricError(f"pitch_excursion_deg: needs 0 < before_s <= t0 (got before_s={before_s}, t0={t0_s})")
    phi = log["truth_phi_rad"]
    rest = float(np.mean(phi[_rows(log, t0_s - before_s, t0_s)]))
    return math.degrees(float(np.max(np.abs(phi[_rows(log, t0_s, t1_s)] - rest))))


def _roll_pitch_of(quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Z-Y-X roll and pitch (about +y, nose down positive, as the log's truth) of (n, 4) wxyz quaternions, rad."""
    w, x, y, z = quat_wxyz.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    return roll, pitch


@metric("deg")
def max_attitude_err_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest error of the on-board attitude estimate (the IMU quaternion the controller gets:
    the AHRS output with attitude = "ahrs") against the truth, roll or pitch, in the window."""
    w = _rows(log, t0_s, t1_s)
    roll, pitch = _roll_pitch_of(log["sensor_imu_quat_wxyz"][w])
    err = np.maximum(np.abs(roll - log["truth_roll_rad"][w]), np.abs(pitch - log["truth_pitch_rad"][w]))
    return math.degrees(float(np.max(err)))


@metric("deg")
def max_abs_roll_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest |roll| of the body in the window."""
    w = _rows(log, t0_s, t1_s)
    return math.degrees(float(np.max(np.abs(log["truth_roll_rad"][w]))))


@metric("1")
def roll_ratio(log: Log, t0_s: float, t1_s: float, ref_t0_s: float = 0.0, ref_t1_s: float = 0.0) -> float:
    """max |roll| in the window / max |roll| in [ref_t0_s, ref_t1_s]: compares two stretches
    of one run (e.g. a turn with a compensation on, then the same turn with it off)."""
    if not ref_t1_s > ref_t0_s:
        raise MetricError(f"roll_ratio: needs ref_t0_s < ref_t1_s (got {ref_t0_s}, {ref_t1_s})")
    roll = np.abs(log["truth_roll_rad"])
    ref = float(np.max(roll[_rows(log, ref_t0_s, ref_t1_s)]))
    if ref <= 0.0:
        raise MetricError(f"roll_ratio: no roll in the reference window [{ref_t0_s}, {ref_t1_s}] s")
    return float(np.max(roll[_rows(log, t0_s, t1_s)])) / ref


@metric("deg")
def pitch_overshoot_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """How far φ swings past zero to the side opposite its value at t0 (0 if it never crosses)."""
    w = _rows(log, t0_s, t1_s)
    phi = log["truth_phi_rad"][w]
    side = 1.0 if phi[0] >= 0.0 else -1.0
    return math.degrees(max(0.0, float(np.max(-side * phi))))


@metric("deg")
def pitch_tracking_err_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest |φ − commanded pitch_rad| in the window."""
    w = _rows(log, t0_s, t1_s)
    return math.degrees(float(np.max(np.abs(log["truth_phi_rad"][w] - log.command("pitch_rad")[w]))))


@metric("deg")
def roll_tracking_err_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest |roll − commanded roll_rad| in the window."""
    w = _rows(log, t0_s, t1_s)
    return math.degrees(float(np.max(np.abs(log["truth_roll_rad"][w] - log.command("roll_rad")[w]))))


@metric("s")
def settle_time_s(log: Log, t0_s: float, t1_s: float, band_deg: float = 2.0, rate_band_deg_s: float = 20.0) -> float:
    """Time from t0 until the robot is balanced for the rest of the window: |φ| ≤ band_deg,
    |φ̇| ≤ rate_band_deg_s, no body contact with the ground; inf if not balanced at t1."""
    w = _rows(log, t0_s, t1_s)
    t = log.time_s[w]
    phi = log["truth_phi_rad"][w]
    rate = np.gradient(phi, t) if len(t) > 1 else np.zeros(1)
    ok = (np.abs(phi) <= math.radians(band_deg)) & (np.abs(rate) <= math.radians(rate_band_deg_s)) & ~_fall_flags(log, w)
    i = _settle_index(ok)
    return math.inf if i is None else float(t[i] - t0_s)


@metric("bool", boolean=True)
def fell(log: Log, t0_s: float, t1_s: float) -> float:
    """True if at any sample a non-wheel robot geom touches the ground, or |φ| or |roll| > FALL_ANGLE_DEG."""
    w = _rows(log, t0_s, t1_s)
    return 1.0 if bool(np.any(_fall_flags(log, w))) else 0.0


@metric("bool", boolean=True)
def recovered(log: Log, t0_s: float, t1_s: float, band_deg: float = 2.0, rate_band_deg_s: float = 20.0) -> float:
    """True if the robot never fell in the window and is balanced at its end (settle_time_s finite)."""
    if fell(log, t0_s, t1_s):
        return 0.0
    return 1.0 if math.isfinite(settle_time_s(log, t0_s, t1_s, band_deg, rate_band_deg_s)) else 0.0


# -- position and speed ------------------------------------------------------------------------
def _xy_from_start(log: Log, w: np.ndarray) -> np.ndarray:
    p = log["truth_pos_m"][w, :2]
    return p - p[0]


@metric("m")
def drift_m(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest horizontal distance of the base from where it was at t0."""
    w = _rows(log, t0_s, t1_s)
    return float(np.max(np.linalg.norm(_xy_from_start(log, w), axis=1)))


@metric("m")
def displacement_m(log: Log, t0_s: float, t1_s: float) -> float:
    """Horizontal distance between the base at t1 and at t0."""
    w = _rows(log, t0_s, t1_s)
    return float(np.linalg.norm(_xy_from_start(log, w)[-1]))


@metric("m")
def stop_distance_m(log: Log, t0_s: float, t1_s: float) -> float:
    """How far the base rolls on past where it was at t0, along its direction of travel at t0 (largest excursion)."""
    w = _rows(log, t0_s, t1_s)
    yaw0 = float(log["truth_yaw_rad"][w][0])
    v0 = float(log["truth_forward_vel_m_s"][w][0])
    direction = np.array([math.cos(yaw0), math.sin(yaw0)]) * (1.0 if v0 >= 0.0 else -1.0)
    return max(0.0, float(np.max(_xy_from_start(log, w) @ direction)))


@metric("m/s")
def mean_forward_speed_m_s(log: Log, t0_s: float, t1_s: float) -> float:
    """Mean base velocity along the heading."""
    w = _rows(log, t0_s, t1_s)
    return float(np.mean(log["truth_forward_vel_m_s"][w]))


@metric("1")
def speed_error_frac(log: Log, t0_s: float, t1_s: float) -> float:
    """|mean forward speed − mean commanded speed| / |mean commanded speed| in the window."""
    w = _rows(log, t0_s, t1_s)
    cmd = float(np.mean(log.command("speed_m_s")[w]))
    if abs(cmd) < 1e-6:
        raise MetricError(f"speed_error_frac: the commanded speed is zero in [{t0_s}, {t1_s}] s")
    return abs(float(np.mean(log["truth_forward_vel_m_s"][w])) - cmd) / abs(cmd)


# -- yaw --------------------------------------------------------------------------------------
def _yaw_from_start(log: Log, w: np.ndarray) -> np.ndarray:
    yaw = np.unwrap(log["truth_yaw_rad"][w])
    return yaw - yaw[0]


@metric("deg")
def yaw_change_deg(log: Log, t0_s: float, t1_s: float) -> float:
    """|yaw(t1) − yaw(t0)|, unwrapped (can exceed 360)."""
    w = _rows(log, t0_s, t1_s)
    return math.degrees(abs(float(_yaw_from_start(log, w)[-1])))


@metric("deg")
def yaw_error_deg(log: Log, t0_s: float, t1_s: float, angle_deg: float = 90.0) -> float:
    """| |yaw(t1) − yaw(t0)| − angle_deg |: how far a turn ends from the angle it was asked for."""
    return abs(yaw_change_deg(log, t0_s, t1_s) - angle_deg)


@metric("s")
def yaw_reach_time_s(log: Log, t0_s: float, t1_s: float, angle_deg: float = 90.0) -> float:
    """Time from t0 until |yaw − yaw(t0)| first reaches angle_deg; inf if it never does."""
    w = _rows(log, t0_s, t1_s)
    hit = np.flatnonzero(np.abs(_yaw_from_start(log, w)) >= math.radians(angle_deg))
    return math.inf if hit.size == 0 else float(log.time_s[w][hit[0]] - t0_s)


# -- estimator checks -------------------------------------------------------------------------
@metric("m/s")
def vel_est_rms_err_m_s(log: Log, t0_s: float, t1_s: float, telemetry: str = "v_est_m_s", truth: str = "truth_forward_vel_m_s") -> float:
    """RMS of (controller's velocity estimate − truth forward velocity) in the window."""
    w = _rows(log, t0_s, t1_s)
    err = _telemetry(log, telemetry)[w] - log[truth][w]
    return float(np.sqrt(np.mean(err**2)))


@metric("m/s")
def vel_est_roughness_m_s(log: Log, t0_s: float, t1_s: float, telemetry: str = "v_est_m_s", truth: str = "truth_forward_vel_m_s") -> float:
    """RMS of the velocity estimate's error (estimate − truth forward velocity) changing from one
    control period to the next: the sensor noise the estimator passes into the speed loop, apart
    from the body's own motion (a robot that shakes moves its speed and its estimate together; an
    estimator that trusts its odometry too much shows the odometry's noise here)."""
    w = _rows(log, t0_s, t1_s)
    err = _telemetry(log, telemetry)[w] - log[truth][w]
    if len(err) < 2:
        raise MetricError(f"vel_est_roughness_m_s needs two samples in [{t0_s}, {t1_s}] s")
    return float(np.sqrt(np.mean(np.diff(err) ** 2)))


@metric("m")
def max_leg_length_error_m(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest |L0 − L0 reference| of either leg in the window (the controller's own five-bar
    kinematics and reference, from telemetry): how well the length loop carries the body."""
    w = _rows(log, t0_s, t1_s)
    return max(float(np.max(np.abs(_telemetry(log, f"l0_m_{s}")[w] - _telemetry(log, f"l0_ref_m_{s}")[w]))) for s in "lr")


@metric("bool", boolean=True)
def slip_flagged(log: Log, t0_s: float, t1_s: float, telemetry: str = "slip") -> float:
    """True if the controller's slip flag (telemetry, nonzero = slipping) was raised in the window."""
    w = _rows(log, t0_s, t1_s)
    return 1.0 if bool(np.any(_telemetry(log, telemetry)[w] > 0.5)) else 0.0


@metric("m/s")
def max_abs_wheel_slip_m_s(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest truth slip speed of either wheel (wheel-centre speed − radius × spin)."""
    w = _rows(log, t0_s, t1_s)
    return float(np.max(np.abs(log["truth_wheel_slip_m_s"][w])))


#: Controller mode codes in telemetry "mode" (rust/core/src/controller/mode.rs, Mode::code).
MODE_CODES = {"Disabled": 0, "StandUp": 1, "Balance": 2, "Fallen": 3, "Fault": 4}


@metric("s")
def mode_reach_time_s(log: Log, t0_s: float, t1_s: float, mode: str = "Balance") -> float:
    """Time from t0 until the controller's telemetry first reports `mode`; inf if it never does."""
    if mode not in MODE_CODES:
        raise MetricError(f"mode_reach_time_s: unknown mode {mode!r}; modes: {', '.join(MODE_CODES)}")
    w = _rows(log, t0_s, t1_s)
    hit = np.flatnonzero(np.round(_telemetry(log, "mode")[w]) == MODE_CODES[mode])
    return math.inf if hit.size == 0 else float(log.time_s[w][hit[0]] - t0_s)


@metric("s")
def standup_end_time_s(log: Log, t0_s: float, t1_s: float) -> float:
    """Time from t0 until the stand-up has ended either way: the controller reports Balance (it stood) or
    Fallen (it gave up: torques off); inf if it is still driving the motors at t1."""
    w = _rows(log, t0_s, t1_s)
    mode = np.round(_telemetry(log, "mode")[w])
    hit = np.flatnonzero((mode == MODE_CODES["Balance"]) | (mode == MODE_CODES["Fallen"]))
    return math.inf if hit.size == 0 else float(log.time_s[w][hit[0]] - t0_s)


# -- model health -----------------------------------------------------------------------------
@metric("m")
def max_loop_gap_m(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest five-bar loop opening of either leg."""
    w = _rows(log, t0_s, t1_s)
    return float(np.max(log["truth_loop_gap_m"][w]))


@metric("N")
def min_normal_force_n(log: Log, t0_s: float, t1_s: float) -> float:
    """Smallest contact normal force of either wheel (0 when a wheel is off the ground)."""
    w = _rows(log, t0_s, t1_s)
    return float(np.min(log["truth_normal_force_n"][w]))


@metric("s")
def body_contact_s(log: Log, t0_s: float, t1_s: float) -> float:
    """How long a robot geom other than a wheel touches anything outside the robot, any
    surface (an edge's vertical face too; `fell` counts only upward-facing ones)."""
    w = _rows(log, t0_s, t1_s)
    return float(np.count_nonzero(log["truth_body_any_contact"][w] > 0.5)) * _period_s(log)


@metric("N·m")
def hip_torque_chatter_nm(log: Log, t0_s: float, t1_s: float) -> float:
    """RMS over the four hip motors of the commanded torque's change from one control period
    to the next: a smooth loop stays near 0.01 N·m, a loop in a limit cycle at the control
    rate's order shows its amplitude."""
    w = _rows(log, t0_s, t1_s)
    tau = log["torque_cmd_nm"][w][:, :4]
    if len(tau) < 2:
        raise MetricError(f"hip_torque_chatter_nm needs two samples in [{t0_s}, {t1_s}] s")
    return float(np.sqrt(np.mean(np.diff(tau, axis=0) ** 2)))


@metric("1")
def can_load_frac(log: Log, t0_s: float, t1_s: float, bus: int = 2) -> float:
    """Measured load of CAN `bus` (1: the wheels' C620s, 2: the hips' CyberGears) from reset to
    the window's end: the time the plant's bus timing spent sending over the time covered
    (``plant_can_load``; worst-case frame lengths unless can_expected_stuffing)."""
    if bus not in (1, 2):
        raise MetricError(f"can_load_frac: bus must be 1 or 2, not {bus!r}")
    w = _rows(log, t0_s, t1_s)
    load = float(log["plant_can_load"][w][-1, bus - 1])
    if not math.isfinite(load):
        raise MetricError("can_load_frac needs the plant's bus timing (plant key can_timing = true)")
    return load


# -- ground contact (issue: support force, off-ground detection, drops, jumps) --------------------
def _robot(log: Log) -> dict[str, float]:
    """The constants of the robot that ran: its robot folder's (the Log's `robot_dir`), else the
    compiled-in reference robot's (generated from the MJCF)."""
    from wheelleg import ROBOT, robot_dir

    path = log.meta.get("robot_dir")
    return ROBOT if not path else robot_dir.RobotDir.open(str(path)).controller_data["robot"]


def _static_wheel_load_n(log: Log) -> float:
    """Half the robot's weight: what each wheel carries standing still, N."""
    r = _robot(log)
    return 0.5 * r["total_mass_kg"] * r["gravity_m_s2"]


@metric("1")
def support_rms_err_frac(log: Log, t0_s: float, t1_s: float) -> float:
    """RMS of (estimated support force − MuJoCo's wheel contact normal force) over both legs,
    as a fraction of the static wheel load (half the robot's weight)."""
    w = _rows(log, t0_s, t1_s)
    est = np.stack([_telemetry(log, "support_n_l")[w], _telemetry(log, "support_n_r")[w]], axis=1)
    err = est - log["truth_normal_force_n"][w]
    return float(np.sqrt(np.mean(err**2)) / _static_wheel_load_n(log))


def _liftoffs(log: Log, w: np.ndarray, side: int, clear_s: float) -> list[int]:
    """Row indices (into the window) where a wheel truly leaves the ground: the truth force goes
    to zero and stays zero for at least clear_s."""
    air = log["truth_normal_force_n"][w][:, side] <= 0.0
    t = log.time_s[w]
    out = []
    starts = np.flatnonzero(air[1:] & ~air[:-1]) + 1
    for i in starts:
        end = i
        while end < len(air) and air[end]:
            end += 1
        if t[end - 1] - t[i] >= clear_s:
            out.append(int(i))
    return out


@metric("s")
def liftoff_latency_s(log: Log, t0_s: float, t1_s: float, clear_s: float = 0.04) -> float:
    """Worst delay, over every true lift-off of either wheel (off the ground for ≥ clear_s), from
    the lift-off to the controller's leg detector saying off-ground; inf if one is never detected
    while the wheel is in the air, or if no wheel leaves the ground in the window.

    Counted in control periods (the log's rows) times the period rounded to the microsecond (the
    controller's clock), so that 10 periods of 2 ms read 0.02 s and not 0.020000000000000018 (a
    difference of two float time stamps), which a bound of 0.02 s would fail."""
    w = _rows(log, t0_s, t1_s)
    period_s = round(_period_s(log), 6)
    worst, events = 0.0, 0
    for side, name in ((0, "grounded_l"), (1, "grounded_r")):
        grounded = _telemetry(log, name)[w] > 0.5
        air = log["truth_normal_force_n"][w][:, side] <= 0.0
        for i in _liftoffs(log, w, side, clear_s):
            events += 1
            j = i
            while j < len(air) and air[j] and grounded[j]:
                j += 1
            if j >= len(air) or not air[j]:
                return math.inf
            worst = max(worst, round((j - i) * period_s, 9))
    return worst if events else math.inf


@metric("count")
def false_liftoffs(log: Log, t0_s: float, t1_s: float, loaded_n: float = 3.0, skip_s: float = 0.0) -> float:
    """Number of times a leg detector declared off-ground while MuJoCo had that wheel loaded
    (contact force above loaded_n) — off-ground false positives — except in a contact of the wheel
    shorter than skip_s, off the ground just before and just after it.

    skip_s > 0 is for wheels that skip after a landing: back on the ground for a few ms between
    two flights, where a lift-off declared in that moment of contact is no loaded wheel taken for
    an airborne one. With 0 (the default), any declaration onto a loaded wheel counts: on the
    ground a skipping wheel is itself the defect (the legs scissoring without the anti-split,
    tests/sim/test_typical_worst.py)."""
    w = _rows(log, t0_s, t1_s)
    short = int(round(skip_s / _period_s(log)))
    count = 0
    for side, name in ((0, "grounded_l"), (1, "grounded_r")):
        grounded = _telemetry(log, name)[w] > 0.5
        truth = log["truth_normal_force_n"][w][:, side]
        declared = np.flatnonzero(grounded[:-1] & ~grounded[1:]) + 1
        for i in declared:
            if truth[i] <= loaded_n:
                continue
            start, end = i, i
            while start > 0 and truth[start - 1] > 0.0 and i - start < short:
                start -= 1
            while end < len(truth) and truth[end] > 0.0 and end - start < short:
                end += 1
            skip = start > 0 and end < len(truth) and truth[start - 1] <= 0.0 and truth[end] <= 0.0 and end - start < short
            count += int(not skip)
    return float(count)


@metric("bool", boolean=True)
def flight_detected(log: Log, t0_s: float, t1_s: float) -> float:
    """True if the controller reported both wheels off the ground at some sample in the window."""
    w = _rows(log, t0_s, t1_s)
    return 1.0 if bool(np.any(_telemetry(log, "airborne")[w] > 0.5)) else 0.0


@metric("N")
def peak_normal_force_n(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest MuJoCo contact normal force on either wheel (the landing impact)."""
    w = _rows(log, t0_s, t1_s)
    return float(np.max(log["truth_normal_force_n"][w]))


@metric("N")
def peak_support_estimate_n(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest support force the controller estimated for either wheel."""
    w = _rows(log, t0_s, t1_s)
    return float(max(np.max(_telemetry(log, "support_n_l")[w]), np.max(_telemetry(log, "support_n_r")[w])))


@metric("m")
def max_wheel_clearance_m(log: Log, t0_s: float, t1_s: float, floor_z_m: float = 0.0) -> float:
    """Largest height of the lower wheel's bottom above the floor (floor_z_m) in the window."""
    w = _rows(log, t0_s, t1_s)
    bottom = np.min(log["truth_wheel_z_m"][w], axis=1) - _robot(log)["wheel_radius_m"]
    return float(np.max(bottom) - floor_z_m)


@metric("count")
def jumps_landed(log: Log, t0_s: float, t1_s: float) -> float:
    """Number of jumps that reached the Recover phase (jump_state 5) in the window."""
    w = _rows(log, t0_s, t1_s)
    js = np.round(_telemetry(log, "jump_state")[w])
    return float(np.sum((js[1:] == 5) & (js[:-1] != 5)))


@metric("m")
def final_height_m(log: Log, t0_s: float, t1_s: float) -> float:
    """Mean base height over the last 0.5 s of the window (e.g. on top of a step)."""
    w = _rows(log, max(t0_s, t1_s - 0.5), t1_s)
    return float(np.mean(log["truth_pos_m"][w][:, 2]))


@metric("count")
def envelope_violations(log: Log, t0_s: float, t1_s: float, tolerance_nm: float = 0.05) -> float:
    """Samples where the torque a motor was asked for (Log ``torque_cmd_nm``, before the plant
    clips it to the envelope) exceeds its torque–speed envelope at the measured speed
    (wheelleg.motors; motoring quadrant) by more than tolerance_nm: what the controller asks of
    a motor that the motor cannot give (the applied torque is within it by construction)."""
    from wheelleg import motors

    w = _rows(log, t0_s, t1_s)
    torque = log["torque_cmd_nm"][w]
    speed = log["sensor_motor_velocity_rad_s"][w]
    specs = [motors.CYBERGEAR] * 4 + [motors.M3508] * 2
    count = 0
    for m, spec in enumerate(specs):
        tq, sp = torque[:, m], speed[:, m]
        motoring = tq * sp > 0.0
        bound = np.where(motoring, spec.max_motoring_torque_nm(np.abs(sp)), spec.peak_torque_nm)
        count += int(np.sum(np.abs(tq) > bound + tolerance_nm))
    return float(count)


# -- faults (issue 7: device faults, CAN loss, remote drop) -------------------------------------
#: Device names of the controller's monitor (rust/core/src/devices Device::name) → bit of the
#: telemetry `offline_mask`; order = motors (docs/conventions.md), IMU, remote.
DEVICE_BITS = {
    name: i
    for i, name in enumerate(("left_hip_a", "left_hip_e", "right_hip_a", "right_hip_e", "left_wheel", "right_wheel", "imu", "remote"))
}
_FAULT_MODE = MODE_CODES["Fault"]


def _device_bit(metric_name: str, device: str) -> int:
    if device not in DEVICE_BITS:
        raise MetricError(f"{metric_name}: unknown device {device!r}; devices: {', '.join(DEVICE_BITS)}")
    return DEVICE_BITS[device]


def _wheel_spin_rad_s(log: Log, w: np.ndarray) -> np.ndarray:
    """Truth spin rate of each wheel about its axle (rad/s, (n, 2)): (centre speed − slip) / radius."""
    return (log["truth_wheel_forward_vel_m_s"][w] - log["truth_wheel_slip_m_s"][w]) / _robot(log)["wheel_radius_m"]


@metric("s")
def fault_reaction_s(log: Log, t0_s: float, t1_s: float, fault_t_s: float = -1.0) -> float:
    """Time from the fault's start fault_t_s (default: t0_s) until the controller's telemetry first
    reports mode Fault (code 4) in the window; inf if it never does."""
    w = _rows(log, t0_s, t1_s)
    start = t0_s if fault_t_s < 0.0 else fault_t_s
    hit = np.flatnonzero(np.round(_telemetry(log, "mode")[w]) == _FAULT_MODE)
    return math.inf if hit.size == 0 else float(log.time_s[w][hit[0]] - start)


@metric("rad/s")
def max_wheel_speed_rad_s(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest truth spin rate |ω| of either wheel about its axle (from MuJoCo, not the sensors,
    which a fault may freeze): a wheel that runs away shows here. (Named ``_rad_per_sec``, not
    ``_rad_s``: tests/sim/test_sim_metrics.py reads a trailing ``_s`` as the unit s.)"""
    w = _rows(log, t0_s, t1_s)
    return float(np.max(np.abs(_wheel_spin_rad_s(log, w))))


@metric("N·m")
def max_applied_torque_nm(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest |torque| any of the six motors applied (after latency and envelope): 0 in a safe state."""
    w = _rows(log, t0_s, t1_s)
    return float(np.max(np.abs(log["torque_applied_nm"][w])))


@metric("bool", boolean=True)
def offline_reported(log: Log, t0_s: float, t1_s: float, device: str = "left_hip_a") -> float:
    """True if the controller's telemetry `offline_mask` had `device`'s bit set at some sample in
    the window ("the log says what happened"). For device = "remote": the remote mapper's link
    (Log `remote_link`) left "online" (the controller's own monitor does not watch the remote)."""
    w = _rows(log, t0_s, t1_s)
    bit = _device_bit("offline_reported", device)
    if device == "remote":
        if "remote_link" not in log:
            raise MetricError("offline_reported: the log has no remote_link (no remote-driven command)")
        link = log["remote_link"][w]
        if np.all(np.isnan(link)):
            raise MetricError("offline_reported: remote_link is NaN: the run had no remote-driven command")
        return 1.0 if bool(np.any(link > 0.5)) else 0.0
    mask = np.round(_telemetry(log, "offline_mask")[w]).astype(np.int64)
    return 1.0 if bool(np.any((mask >> bit) & 1)) else 0.0


@metric("bool", boolean=True)
def mode_seen(log: Log, t0_s: float, t1_s: float, mode: str = "Fault") -> float:
    """True if the controller's telemetry reported `mode` at any sample in the window."""
    return 0.0 if math.isinf(mode_reach_time_s(log, t0_s, t1_s, mode)) else 1.0


@metric("bool", boolean=True)
def mode_at_end(log: Log, t0_s: float, t1_s: float, mode: str = "Balance") -> float:
    """True if the controller's telemetry reports `mode` at the last sample of the window."""
    if mode not in MODE_CODES:
        raise MetricError(f"mode_at_end: unknown mode {mode!r}; modes: {', '.join(MODE_CODES)}")
    w = _rows(log, t0_s, t1_s)
    return 1.0 if round(float(_telemetry(log, "mode")[w][-1])) == MODE_CODES[mode] else 0.0


def _fresh(log: Log, w: np.ndarray, metric_name: str, device: str) -> np.ndarray:
    if device == "remote":
        raise MetricError(f"{metric_name}: the remote has no freshness flag in sensor_fresh")
    bit = _device_bit(metric_name, device)
    try:
        return log["sensor_fresh"][w][:, bit] > 0.5
    except KeyError as e:
        raise MetricError(str(e.args[0])) from None


@metric("1")
def stale_frac(log: Log, t0_s: float, t1_s: float, device: str = "left_hip_a") -> float:
    """Fraction of control periods in the window in which `device` delivered no fresh data
    (Log `sensor_fresh`): the measured frame loss of a motor."""
    w = _rows(log, t0_s, t1_s)
    return float(np.mean(~_fresh(log, w, "stale_frac", device)))


@metric("s")
def longest_stale_s(log: Log, t0_s: float, t1_s: float, device: str = "left_hip_a") -> float:
    """Longest run of consecutive periods without fresh data from `device`, as a duration
    (periods × the control period): compare with the monitor's timeout."""
    w = _rows(log, t0_s, t1_s)
    stale = ~_fresh(log, w, "longest_stale_s", device)
    t = log.time_s[w]
    period = float(t[1] - t[0]) if len(t) > 1 else 0.0
    best = run = 0
    for s in stale.tolist():
        run = run + 1 if s else 0
        best = max(best, run)
    return best * period


# -- sit-down (issue 17) ------------------------------------------------------------------------
@metric("s")
def torque_off_time_s(log: Log, t0_s: float, t1_s: float, threshold_nm: float = 0.001) -> float:
    """Time from t0 until every motor's applied torque (Log `torque_applied_nm`) stays at or
    below threshold_nm to the end of the window (default one CyberGear LSB); inf if it does not."""
    w = _rows(log, t0_s, t1_s)
    on = np.any(np.abs(log["torque_applied_nm"][w]) > threshold_nm, axis=1)
    t = log.time_s[w]
    if on[-1]:
        return math.inf
    last_on = np.flatnonzero(on)
    return 0.0 if last_on.size == 0 else float(t[last_on[-1] + 1] - t0_s)


def _bumper_down_speed_m_s(log: Log, w: np.ndarray) -> np.ndarray:
    """Downward speed of the front and rear bumper axes (n, 2), m/s, from the base's truth twist
    and the bumper positions of the model's parameter table."""
    from wheelleg import model

    b = model.params()["body"]
    r_body = np.array([[sx * b["bumper_x_m"], 0.0, b["bumper_z_m"]] for sx in (1.0, -1.0)])
    q = log["truth_quat_wxyz"][w]
    omega = log["truth_ang_vel_rad_s"][w]
    v = log["truth_vel_m_s"][w]
    out = np.empty((len(q), 2))
    for k, r in enumerate(r_body):
        u = np.cross(omega, r)  # body frame
        qw, qv = q[:, :1], q[:, 1:]
        t = 2.0 * np.cross(qv, u)
        u_world = u + qw * t + np.cross(qv, t)  # rotate body → world by q
        out[:, k] = -(v[:, 2] + u_world[:, 2])
    return out


@metric("m/s")
def body_impact_speed_m_s(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest downward speed of a bumper (front or rear, from the truth twist) at the moments a
    robot geom other than a wheel comes down on an upward-facing surface (the period before the
    contact and the first one of it); 0 when the body does not come down in the window."""
    w = _rows(log, t0_s, t1_s)
    touch = log["truth_body_ground_contact"][w] > 0.5
    onsets = np.flatnonzero(touch[1:] & ~touch[:-1]) + 1
    if onsets.size == 0:
        return 0.0
    speed = _bumper_down_speed_m_s(log, w)
    rows = np.concatenate([onsets - 1, onsets])
    return float(max(0.0, np.max(speed[rows])))


@metric("g")
def peak_body_accel_g(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest magnitude of the base's acceleration (truth velocity differenced over one control
    period) in the window, in units of g: the shock of a body impact."""
    from wheelleg import ROBOT

    w = _rows(log, t0_s, t1_s)
    v = log["truth_vel_m_s"][w]
    if len(v) < 2:
        raise MetricError("peak_body_accel_g needs two samples in the window")
    a = np.linalg.norm(np.diff(v, axis=0), axis=1) / _period_s(log)
    return float(np.max(a) / ROBOT["gravity_m_s2"])


# -- the plant's modelled parts (plant_* columns, #15) ---------------------------------------------
def _plant_columns(log: Log, w: np.ndarray, names: tuple[str, ...], metric_name: str) -> np.ndarray:
    """The named plant_* columns over the window, side by side; MetricError when the model was off (NaN)."""
    cols = [np.asarray(log[n])[w].reshape(int(w.sum()), -1) for n in names if n in log]
    if not cols or all(np.all(np.isnan(c)) for c in cols):
        raise MetricError(f"{metric_name}: the log has no {' or '.join(names)} (the thermal model was off)")
    return np.concatenate(cols, axis=1)


@metric("count")
def over_temperature_motors(log: Log, t0_s: float, t1_s: float) -> float:
    """Number of motors (hips: the CyberGear's fault; wheels: the C620's cut-off) that went over
    temperature in the window (Log plant_hip_over_temperature, plant_wheel_over_temperature)."""
    w = _rows(log, t0_s, t1_s)
    hot = _plant_columns(log, w, ("plant_hip_over_temperature", "plant_wheel_over_temperature"), "over_temperature_motors")
    return float(np.sum(np.nanmax(hot, axis=0) > 0.5))


@metric("°C")
def max_winding_rise_c(log: Log, t0_s: float, t1_s: float) -> float:
    """Largest rise of any modelled motor winding's temperature over its value at t0, °C."""
    w = _rows(log, t0_s, t1_s)
    temp = _plant_columns(log, w, ("plant_hip_temperature_c", "plant_wheel_temperature_c"), "max_winding_rise_c")
    return float(np.nanmax(temp - temp[:1]))


# -- the run's floor --------------------------------------------------------------------------
@metric("1")
def rise_friction_margin(log: Log, t0_s: float, t1_s: float) -> float:
    """The run's floor μ minus d/h of its robot lying on the rear bumper (wheelleg.sim.rise_bound): < 0, the
    floor's friction cannot turn the robot up (a property of the run, not of the window)."""
    if "rise_friction_margin" not in log.meta:
        raise MetricError("rise_friction_margin: the run did not measure its rise bound (log.meta has no rise_friction_margin)")
    margin = log.meta["rise_friction_margin"]
    if not isinstance(margin, (int, float)):
        raise MetricError(f"rise_friction_margin: log.meta holds {margin!r}, not a number")
    return float(margin)
