"""Type stubs and documentation of ``wheelleg._native`` (the Rust core).

All quantities are SI. Angles follow ``docs/conventions.md``: leg frame with the
rear hip A at the origin, front hip E at (l5, 0), x forward, y down (toward the
wheel). Errors are raised as ``ValueError`` with a message naming the bad value.
"""

import os
from typing import Any, TypedDict, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "Ahrs",
    "CAN_FRAMES",
    "COMMAND_FIELDS",
    "DBUS_PERIOD_S",
    "IMU_NOISE_COLS",
    "IMU_WALK_COLS",
    "MOTOR_JOINTS",
    "MOTOR_SIGN",
    "MOTOR_ZERO_RAD",
    "MUJOCO_VERSION_HEADER",
    "Plant",
    "REMOTE_TIMEOUT_S",
    "SENSOR_COLUMNS",
    "TRUTH_COLUMNS",
    "PLANT_COLUMNS",
    "TIMING_COLS",
    "BatchStepper",
    "Command",
    "Controller",
    "FiveBar",
    "GAIN_COEFFS",
    "GAIN_HISTORY_COEFFS",
    "GAIN_PERIOD_S",
    "L0_MAX_M",
    "L0_MIN_M",
    "LegPose",
    "ROBOT",
    "ROBOT_DATA_FILE",
    "RemoteMapper",
    "SENSOR_LAYOUT",
    "SensorFrame",
    "TELEMETRY_NAMES",
    "WheelOdometer",
    "__version__",
    "decode_c620_currents",
    "decode_c620_feedback",
    "decode_cybergear_command",
    "decode_cybergear_feedback",
    "encode_c620_currents",
    "encode_c620_feedback",
    "encode_cybergear_feedback",
    "encode_dbus",
    "encode_motion",
    "lqr_gain",
    "parse_dbus",
    "CONFIG_RECORD_LEN",
    "HipCalibration",
    "LevelCalibration",
    "TurnCalibration",
    "decode_config_record",
    "encode_config_record",
]

__version__: str

@final
class LegPose:
    """One pose of a five-bar leg, from :meth:`FiveBar.forward`."""

    @property
    def l0(self) -> float:
        """Virtual leg length from the midpoint of AE to the wheel axle C (m)."""
    @property
    def phi0(self) -> float:
        """Virtual leg angle (rad); pi/2 when the leg is perpendicular to AE."""
    @property
    def phi1(self) -> float:
        """Rear hip angle (rad), as given."""
    @property
    def phi4(self) -> float:
        """Front hip angle (rad), as given."""
    @property
    def phi2(self) -> float:
        """Rear shank angle, of B->C (rad)."""
    @property
    def phi3(self) -> float:
        """Front shank angle, of D->C (rad)."""
    @property
    def b(self) -> tuple[float, float]:
        """Rear knee B (x, y) in the leg frame (m)."""
    @property
    def d(self) -> tuple[float, float]:
        """Front knee D (x, y) in the leg frame (m)."""
    @property
    def c(self) -> tuple[float, float]:
        """Wheel axle C (x, y) in the leg frame (m)."""

class _ForwardMany(TypedDict):
    l0: npt.NDArray[np.float64]
    phi0: npt.NDArray[np.float64]
    phi2: npt.NDArray[np.float64]
    phi3: npt.NDArray[np.float64]
    cx: npt.NDArray[np.float64]
    cy: npt.NDArray[np.float64]
    ok: npt.NDArray[np.bool_]

@final
class FiveBar:
    """Link lengths of a five-bar leg (m); the defaults are the robot's (``ROBOT["l1_m"]`` … ``["l5_m"]``,
    generated from models/params.toml).

    Raises ``ValueError`` when a length is not finite or outside [1 mm, 10 m].
    """

    def __new__(cls, l1: float = ..., l2: float = ..., l3: float = ..., l4: float = ..., l5: float = ...) -> FiveBar: ...
    @property
    def l1(self) -> float:
        """Rear thigh A-B (m)."""
    @property
    def l2(self) -> float:
        """Rear shank B-C (m)."""
    @property
    def l3(self) -> float:
        """Front shank D-C (m)."""
    @property
    def l4(self) -> float:
        """Front thigh E-D (m)."""
    @property
    def l5(self) -> float:
        """Hip spacing A-E (m)."""
    def __eq__(self, other: object, /) -> bool: ...
    def forward(self, phi1: float, phi4: float) -> LegPose:
        """Forward kinematics from the hip angles (rad).

        Raises ``ValueError`` for non-finite angles, unreachable poses (the knee
        circles do not meet) and singular ones (L0 ~ 0).
        """
    def inverse(self, l0: float, phi0: float) -> tuple[float, float]:
        """Hip angles (phi1, phi4) (rad) that put the axle at (l0 (m), phi0 (rad)).

        Working branch: knees outside the hips. phi1 in (-pi/2, 3pi/2], phi4 in
        (-pi, pi]. Raises ``ValueError`` when the point is out of reach.
        """
    def jacobian(self, phi1: float, phi4: float) -> npt.NDArray[np.float64]:
        """J = d(l0, phi0)/d(phi1, phi4), a 2x2 array (row 0 m/rad, row 1 rad/rad).

        Raises ``ValueError`` at singular poses (|sin(phi3 - phi2)| < 1e-3).
        """
    def joint_torques(self, phi1: float, phi4: float, force: float, torque: float) -> tuple[float, float]:
        """VMC: virtual force F (N, extends the leg) and torque Tp (N m, +phi0)
        to hip torques (T1, T4) = J^T (F, Tp) (N m)."""
    def virtual_forces(self, phi1: float, phi4: float, t1: float, t4: float) -> tuple[float, float]:
        """Inverse VMC: measured hip torques (T1, T4) (N m) to (F (N), Tp (N m)).

        Raises ``ValueError`` where det J ~ 0.
        """
    def leg_velocity(self, phi1: float, phi4: float, dphi1: float, dphi4: float) -> tuple[float, float]:
        """Joint rates (rad/s) to (dl0 (m/s), dphi0 (rad/s)) = J qdot."""
    def forward_many(self, phi1: npt.ArrayLike, phi4: npt.ArrayLike, strict: bool = True) -> _ForwardMany:
        """Vectorised :meth:`forward` over 1-D arrays; float64 results of the f32 core.

        ``strict=True`` raises ``ValueError`` naming the index of the first bad
        pose; ``strict=False`` returns NaN there and ``ok[i] = False``.
        """
    def inverse_many(
        self, l0: npt.ArrayLike, phi0: npt.ArrayLike, strict: bool = True
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Vectorised :meth:`inverse`; returns (phi1, phi4) arrays (rad)."""
    def jacobian_many(self, phi1: npt.ArrayLike, phi4: npt.ArrayLike, strict: bool = True) -> npt.NDArray[np.float64]:
        """Vectorised :meth:`jacobian`: an (N, 2, 2) array."""

# --- gain schedule (generated by python -m lqr_design) ---------------------

L0_MIN_M: float
"""Shortest leg length the LQR gains were designed for (m)."""
L0_MAX_M: float
"""Longest leg length the LQR gains were designed for (m)."""
GAIN_COEFFS: npt.NDArray[np.float64]
"""(2, 6, 4) cubic coefficients: K[i, j](L0) = sum_p GAIN_COEFFS[i, j, p] * L0**p, L0 in m."""
GAIN_HISTORY_COEFFS: npt.NDArray[np.float64]
"""(2, 4, 4) cubic coefficients of the gains on the controller's own past commands
u_{k-1}[T], u_{k-1}[Tp], u_{k-2}[T], u_{k-2}[Tp] (the delay-aware design, lqr_design/delay.py)."""
GAIN_PERIOD_S: float
"""Control period the discrete gains were designed at (s); the history gains apply only at it."""
ROBOT: dict[str, float]
"""Robot constants read from the MJCF: l1_m..l5_m, wheel_radius_m, half_track_m,
body_mass_kg, leg_mass_kg, wheel_mass_kg, leg_mass_at_wheel_kg, total_mass_kg, gravity_m_s2,
hip_stop_rad, standing_l0_m, hip_torque_max_nm, wheel_torque_max_nm, hip_inertia_kgm2."""
ROBOT_DATA_FILE: str
"""Name of a robot folder's data file (``robot.json``): the gains and robot constants
``python -m lqr_design --data`` writes and ``Controller(robot=DIR)`` loads."""

def lqr_gain(l0: float, strict: bool = False) -> npt.NDArray[np.float64]:
    """K(L0) as a 2x6 array: rows wheel torque T and hip torque Tp (N m), columns
    theta (rad), theta_dot (rad/s), x (m), x_dot (m/s), phi (rad), phi_dot (rad/s);
    u = -K (x - x_ref), for one leg carrying half the body.

    Outside [L0_MIN_M, L0_MAX_M] the schedule clamps L0 (as the controller does);
    ``strict=True`` raises ``ValueError`` instead.
    """

# --- controller --------------------------------------------------------------

TELEMETRY_NAMES: tuple[str, ...]
"""Names of the entries of the telemetry vector :meth:`Controller.step` returns:
chassis terms, then the left leg's (suffix ``_l``), then the right leg's (``_r``)."""
SENSOR_LAYOUT: tuple[str, ...]
"""Names of the 28 entries of a flat sensor vector (:meth:`SensorFrame.from_flat`)."""

@final
class SensorFrame:
    """What the controller reads in one period, as the hardware reports it.

    Motor values are in each motor's own frame (sign and zero offset per motor,
    docs/conventions.md); order L-A, L-E, R-A, R-E for hips, L, R for wheels.
    The IMU reads in the body frame (x forward, y left, z up); the accelerometer
    reads specific force (+9.81 m/s^2 on z when level at rest). ``fresh``: one
    flag per device (6 motors, then the IMU), True when it delivered new data.
    Raises ``ValueError`` when a field has the wrong number of elements.
    """

    def __new__(
        cls,
        hip_angle_rad: list[float] = ...,
        hip_velocity_rad_s: list[float] = ...,
        hip_torque_nm: list[float] = ...,
        wheel_angle_rad: list[float] = ...,
        wheel_velocity_rad_s: list[float] = ...,
        wheel_torque_nm: list[float] = ...,
        imu_quat_wxyz: list[float] = ...,
        imu_gyro_rad_s: list[float] = ...,
        imu_accel_m_s2: list[float] = ...,
        fresh: list[bool] = ...,
    ) -> SensorFrame: ...
    @staticmethod
    def from_flat(values: npt.NDArray[np.float32], fresh: npt.NDArray[np.bool_]) -> SensorFrame:
        """A frame from 28 float32 values in ``SENSOR_LAYOUT`` order and 7 flags."""
    def to_flat(self) -> npt.NDArray[np.float32]:
        """The frame as 28 float32 values in ``SENSOR_LAYOUT`` order."""
    @property
    def fresh(self) -> list[bool]:
        """Freshness flags: 6 motors, then the IMU."""

@final
class Command:
    """What the operator asks for (SI units); every field is read/write.

    enable: torque on; off always disables, on (from Disabled) starts the stand-up.
    speed_m_s: forward speed. yaw_rate_rad_s: counter-clockwise seen from above.
    leg_length_m: virtual leg length set point, clamped to the gain table's [l0_min_m, l0_max_m];
        None (the default): the standing leg length of the robot whose Controller steps it
        (``Controller(robot=...)``'s, else the compiled-in ``ROBOT["standing_l0_m"]``).
    pitch_rad: body pitch set point, nose up positive. roll_rad: left side up positive.
    turn_compensation: centrifugal feed-forward on fast turns.
    jump: a rising edge starts a jump while balancing with both wheels down.
    """

    enable: bool
    speed_m_s: float
    yaw_rate_rad_s: float
    leg_length_m: float | None
    pitch_rad: float
    roll_rad: float
    turn_compensation: bool
    jump: bool
    def __new__(
        cls,
        enable: bool = False,
        speed_m_s: float = 0.0,
        yaw_rate_rad_s: float = 0.0,
        leg_length_m: float | None = None,  # None: the stepping controller's robot's standing leg
        pitch_rad: float = 0.0,
        roll_rad: float = 0.0,
        turn_compensation: bool = True,
        jump: bool = False,
    ) -> Command: ...

@final
class Controller:
    """The chassis controller of wheelleg-core, with the generated gains and the
    seed robot's motor calibration. Starts in ``Disabled``."""

    def __new__(
        cls,
        *,
        robot: str | os.PathLike[str] | Any | None = None,  # or a RobotDir, or its controller_data dict
        gain_scale: float = 1.0,
        roll_gain_scale: float = 1.0,
        split_gain_scale: float = 1.0,
        turn_compensation_scale: float = 1.0,
        gravity_feedforward_scale: float = 1.0,
        support_mass_scale: float = 1.0,
        liftoff_n: float | None = None,
        velocity_process_var_scale: float = 1.0,
        attitude_aid: bool = True,
        governor: bool = True,
        sit_down: bool = True,
        traction: bool = True,
        flight_pitch_hold: bool = True,
        one_wheel_odometry: bool = True,
        step_down: bool = True,
        flight_odometry: bool = True,
        rolled_crouch: bool | None = None,
    ) -> Controller:
        """The default configuration, changed by knobs for robustness studies and
        the scenario suite's mutants (tests/sim/test_mutants.py); all default to
        the controller as designed.

        ``robot``: the robot's gain table and constants, taken at construction — a robot
        folder built by ``wheelleg robot build`` (or its ``robot.json``), an object with a
        ``controller_data`` attribute (``wheelleg.robot_dir.RobotDir``), or that data
        (``{"gains": {"l0_min_m", "l0_max_m", "period_s", "coeffs", "history_coeffs"}, "robot": {ROBOT's keys}}``);
        None: the compiled-in reference robot (``GAIN_COEFFS``, ``ROBOT``). A missing or
        bad entry raises ``ValueError`` naming the file and the key.

        ``gain_scale`` multiplies every LQR gain; ``roll_gain_scale`` and
        ``split_gain_scale`` the roll and anti-split PIDs' kp, ki, kd (negative:
        the sign flipped, 0: off); ``turn_compensation_scale`` the turning
        feed-forward M v w h / (2 b) (N); ``gravity_feedforward_scale`` the leg
        force's share of the body weight (N); ``support_mass_scale`` the wheel
        mass in the support-force estimate; ``liftoff_n`` the off-ground
        threshold (N, below the 12 N touchdown threshold; None: 3 N);
        ``velocity_process_var_scale`` the velocity estimator's process noise
        (> 0); ``attitude_aid`` False stops feeding the body acceleration known
        from odometry (forward, centripetal v·ψ̇) to the SIL's and the firmware's
        attitude filter (the unaided AHRS); ``governor=False`` passes commands ungoverned (only the speed ramp
        and the old |v w| bound), ``sit_down=False`` cuts the torque at once on
        disable or a fault instead of sitting down; ``traction=False`` leaves the wheel
        torques uncapped by the floor's friction found from slipping wheels (traction.rs);
        ``flight_pitch_hold=False`` takes the jump flight's pitch hold out (no reaction-wheel
        torque, no leg swing against the pitch); ``one_wheel_odometry=False`` averages both
        wheels' odometry when only one is on the ground; ``step_down=False`` lets a roll-off
        slower than the edge push's window fall as a fast one does (legs forward, no reach) and
        the instantaneous speed decide the push; ``flight_odometry=False`` holds a jump's
        flight at the thrust-start speed with the hips for the centre of mass (no take-off push
        from the wheel torques, no leg swing about the centre of mass); ``rolled_crouch=True`` rolls a
        jump's crouch toward the light side (jump_roll.rs), ``False`` crouches level, ``None`` keeps the
        default (rolled). Non-finite or out-of-range
        values raise ``ValueError``.
        """
    def step(self, sensors: SensorFrame, command: Command, dt: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float32]]:
        """One control period of ``dt`` seconds.

        Returns (motor torques (6,) in N m in the motors' frames, telemetry vector
        named by ``TELEMETRY_NAMES``). A bad ``dt`` (not in (0, 0.1] s) gives zero
        torques and ``bad_input = 1`` in the telemetry; non-finite sensor values
        are replaced by the device's last good data.
        """
    def step_flat(
        self, values: npt.NDArray[np.float32], fresh: npt.NDArray[np.bool_], command: Command, dt: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float32]]:
        """:meth:`step` from a flat sensor vector (the harness's fast path)."""
    def reset(self) -> None:
        """Back to ``Disabled`` with fresh filters and integrators."""
    def attitude_aid_m_s2(self) -> tuple[float, float, float]:
        """The body acceleration this period's estimates know (m/s², gravity excluded, level
        heading frame: forward, left, up), for the next sample's attitude filter."""
    def apply_config_record(self, record: bytes) -> None:
        """Loads a calibration record (the firmware's flash record, ``config_store``) as the
        firmware does at boot: its hip zero offsets become the motor map's; the controller
        restarts (``Disabled``). ValueError for a record the firmware would reject."""
    @property
    def hip_zero_rad(self) -> list[float]:
        """The hips' zero offsets in force (rad, motor frames: the reading on the "lying" stop)."""
    @property
    def mode(self) -> str:
        """Disabled, StandUp, Balance, Fallen or Fault."""
    @property
    def jump_state(self) -> str:
        """Idle, Crouch, Thrust, Retract, Land, Recover or Cooldown."""
    @property
    def robot(self) -> dict[str, float]:
        """The robot constants it runs with (the keys of ``ROBOT``)."""
    @property
    def l0_range_m(self) -> tuple[float, float]:
        """Shortest and longest leg length of its gain schedule (m)."""

# ---------------------------------------------------------------------------
# Bus codecs and the remote mapper (wheelleg_core::protocol, ::remote_map).
# CAN frames are ``(can_id, data)`` pairs: ``can_id`` the raw 29-bit (CyberGear)
# or 11-bit (C620) identifier, ``data`` the payload bytes. Malformed frames and
# values that the wire cannot carry raise ``ValueError`` naming the field and
# the value; encoders never clamp.

class _RemoteState(TypedDict):
    right_x: float
    right_y: float
    left_x: float
    left_y: float
    switch_left: str
    switch_right: str
    mouse_x: int
    mouse_y: int
    mouse_z: int
    mouse_left: bool
    mouse_right: bool
    keys: int
    dial: float | None

def encode_dbus(state: dict[str, object] | None = None, **fields: object) -> bytes:
    """The 18-byte DJI DBUS frame of a remote state.

    Fields (from ``state`` and/or keywords, keywords win): sticks ``right_x``,
    ``right_y``, ``left_x``, ``left_y`` in [-1, 1] (x positive right, y positive
    pushed away); ``switch_left`` (S1) / ``switch_right`` (S2) ``'up'``,
    ``'middle'`` or ``'down'``; ``mouse_x``/``mouse_y``/``mouse_z`` int16;
    ``mouse_left``/``mouse_right`` bool; ``keys`` the uint16 keyboard bit field
    (bit 0 W, 1 S, 2 A, 3 D, 4 Shift, 5 Ctrl, 6 Q, 7 E, 8 R, 9 F, ...); ``dial``
    in [-1, 1] or None. Missing fields: sticks centred, switches down, nothing
    pressed, no dial. Sticks are rounded to the nearest of 660 counts.
    """

def parse_dbus(frame: bytes) -> _RemoteState:
    """The remote state of one 18-byte DBUS frame (the fields of :func:`encode_dbus`).

    Raises ``ValueError`` on a wrong length, a stick outside 364..1684, a switch
    value 0, a mouse button other than 0/1 or a bad dial value.
    """

@final
class RemoteMapper:
    """One DT7 remote drives everything: DBUS frames -> :class:`Command`, per period.

    Mapping (docs/remote.md): S2 middle/up enables (after S2 was seen down once),
    down disables; right stick y speed (±1.5 m/s), x yaw rate (±3 rad/s, stick
    right = negative); S1 down/up: left stick y moves the leg length at 0.2 m/s
    within [L0_MIN_M, L0_MAX_M]; S1 middle: left stick y pitch (±0.25 rad), x roll
    (±0.15 rad); S1 middle->up or key F jumps (``jump`` true for one period);
    turn compensation on. Offline (``frame=None``): speed and yaw rate ramp to 0,
    ``enable`` goes false after 2 s and the mapper disarms.
    """

    def __new__(cls, robot: str | os.PathLike[str] | Any | None = None) -> RemoteMapper:
        """The mapper of ``robot`` (a robot folder, as ``Controller(robot=...)``): the leg
        height moves within its gain table's leg range and starts at its standing leg;
        None: the compiled-in robot's."""
    def update(self, frame: bytes | None, dt: float) -> Command:
        """One period of ``dt`` s. ``frame``: the latest DBUS frame while the remote
        is online, ``None`` while offline. A malformed frame raises ``ValueError``
        and leaves the mapper unchanged."""
    @staticmethod
    def config_dict(robot: str | os.PathLike[str] | Any | None = None) -> dict[str, float]:
        """``robot``'s mapper's settings (None: the compiled-in robot's) (SI units): deadband, max_speed_m_s, max_yaw_rate_rad_s,
        leg_rate_m_s, leg_min_m, leg_max_m, leg_start_m, max_pitch_rad, max_roll_rad."""
    def reset(self) -> None:
        """Back to the power-up state: released and disarmed."""
    @property
    def link(self) -> str:
        """online, holding (offline < 2 s) or released."""
    @property
    def armed(self) -> bool:
        """True once the right switch was seen down."""

class _CyberGearCommand(TypedDict, total=False):
    type: str
    motor_id: int
    host_id: int
    clear_fault: bool
    torque_nm: float
    angle_rad: float
    speed_rad_s: float
    kp_nm_per_rad: float
    kd_nm_s_per_rad: float

class _CyberGearFeedback(TypedDict):
    motor_id: int
    host_id: int
    mode: str
    faults: int
    angle_rad: float
    speed_rad_s: float
    torque_nm: float
    temperature_c: float

def encode_motion(
    motor_id: int,
    torque_nm: float,
    angle_rad: float = 0.0,
    speed_rad_s: float = 0.0,
    kp_nm_per_rad: float = 0.0,
    kd_nm_s_per_rad: float = 0.0,
) -> tuple[int, bytes]:
    """CyberGear type-1 motion frame: torque ±12 N m in id bits 23..8, angle ±4π rad,
    speed ±30 rad/s, kp 0..500, kd 0..5 in the data (16-bit, big-endian)."""

def decode_cybergear_command(can_id: int, data: bytes) -> _CyberGearCommand:
    """A host -> motor frame: ``type`` motion (with the five set-points), enable,
    stop (``clear_fault``) or set_zero (with ``host_id``); always ``motor_id``."""

def decode_cybergear_feedback(can_id: int, data: bytes) -> _CyberGearFeedback:
    """A type-2 feedback frame: ids, ``mode`` (reset, calibration, run), ``faults``
    (6 bits: under-voltage, over-current, over-temperature, magnetic encoder, HALL
    encoder, not calibrated), shaft angle/speed/torque, winding temperature (°C)."""

def encode_cybergear_feedback(
    motor_id: int,
    host_id: int,
    angle_rad: float,
    speed_rad_s: float,
    torque_nm: float,
    temperature_c: float = 25.0,
    mode: str = "run",
    faults: int = 0,
) -> tuple[int, bytes]:
    """The type-2 feedback frame a CyberGear sends (for the SIL plant)."""

class _C620Currents(TypedDict):
    group: int
    currents_a: list[float]

class _C620Feedback(TypedDict):
    esc_id: int
    rotor_angle_rad: float
    rotor_speed_rad_s: float
    current_a: float
    temperature_c: int
    output_speed_rad_s: float
    output_torque_nm: float

def encode_c620_currents(group: int, currents_a: list[float]) -> tuple[int, bytes]:
    """C620 current command of four ESCs: group 1 = ESCs 1-4 (id 0x200), 2 = ESCs
    5-8 (id 0x1FF); currents in A, ±20 (±16384 counts, big-endian int16)."""

def decode_c620_currents(can_id: int, data: bytes) -> _C620Currents:
    """A current command frame (what the SIL plant receives)."""

def decode_c620_feedback(can_id: int, data: bytes) -> _C620Feedback:
    """A C620 feedback frame (id 0x200 + ESC): rotor angle in one turn, rotor speed
    (1 rpm resolution), torque current (A), temperature (°C), plus the M3508 output
    shaft speed (rotor / (3591/187)) and torque (0.3 N m/A x current)."""

def encode_c620_feedback(
    esc_id: int, rotor_angle_rad: float, rotor_speed_rad_s: float, current_a: float, temperature_c: int = 25
) -> tuple[int, bytes]:
    """The feedback frame ESC ``esc_id`` (1..8) sends (for the SIL plant)."""

@final
class WheelOdometer:
    """Multi-turn M3508 output angle from C620 feedback frames: counts the rotor's
    whole turns by the reported speed × the time since the last frame read, so lost
    frames do not lose turns (the plain ±π unwrap does above 7 500 rpm with one lost
    frame at 500 Hz). Starts at 0 with the first frame."""

    def __new__(cls) -> WheelOdometer: ...
    def update(self, frame: tuple[int, bytes] | None, dt_s: float) -> float:
        """One period of ``dt_s`` s with this period's feedback frame (or None); returns
        the output angle (rad). A malformed frame raises ``ValueError`` and changes nothing."""
    @property
    def output_rad(self) -> float:
        """Output-shaft angle (rad) since the first frame."""
    @property
    def rotor_turns(self) -> int:
        """Whole rotor turns counted since the first frame."""
    def reset(self) -> None:
        """Back to no frame seen."""

@final
class Ahrs:
    """Mahony attitude filter (``wheelleg_core::ahrs``): gyro + accelerometer -> attitude.

    The quaternion (w, x, y, z) rotates body -> world, as MuJoCo's ``framequat``
    (body x forward, y left, z up; the accelerometer reads specific force, +g on z
    at rest). Gains: ``kp_per_s`` (accelerometer crossover, 1/s), ``ki_per_s2``
    (gyro-bias learning, 1/s^2). The first sample with | |a|/g - 1 | <=
    ``accel_norm_tolerance`` sets roll and pitch (yaw 0), then ``warmup_s`` of
    gain ``warmup_kp_per_s``. The accelerometer is ignored (and the bias frozen)
    when its norm is off by more than ``accel_norm_tolerance`` or its direction
    is more than ``accel_rejection_rad`` from the estimated gravity; after
    ``recovery_s`` of net rejection it is trusted again until the error is below
    half that angle. Non-finite gyro samples or a ``dt`` outside (0, ``dt_max_s``]
    skip the sample; a non-finite accelerometer sample means gyro only. Yaw drifts
    with the gyro bias along gravity (no magnetometer). ``quat_wxyz`` given: start
    from that guess (with the warm-up) instead of the first accelerometer sample;
    with ``settled=True`` as an already converged filter (no warm-up now, but a
    re-start after a gap of more than ``dt_max_s`` in the data warms up again).
    ``aid_halving_m_s2``: the known acceleration removed from the accelerometer
    (the aid, m/s^2) at which the correction gain is halved, kp / (1 + (|aid| /
    this)^2); 0 never reduces it.
    Raises ``ValueError`` for a parameter that is not finite or out of range.
    """

    def __new__(
        cls,
        kp_per_s: float = 1.0,
        ki_per_s2: float = 0.2,
        warmup_kp_per_s: float = 10.0,
        warmup_s: float = 1.0,
        gravity_m_s2: float = 9.81,
        accel_norm_tolerance: float = 0.1,
        accel_rejection_rad: float = 0.034906585,
        recovery_s: float = 10.0,
        gyro_bias_max_rad_s: float = 0.05,
        gyro_max_rad_s: float = 40.0,
        dt_max_s: float = 0.05,
        aid_halving_m_s2: float = 2.0,
        quat_wxyz: list[float] | None = None,
        settled: bool = False,
    ) -> Ahrs: ...
    def update(self, gyro_rad_s: list[float], accel_m_s2: list[float], dt: float) -> tuple[float, float, float, float]:
        """One sample (body frame, rad/s and m/s^2) ``dt`` s after the previous one;
        returns the quaternion (w, x, y, z), unit norm, never NaN."""
    def update_many(self, gyro_rad_s: npt.ArrayLike, accel_m_s2: npt.ArrayLike, dt: float) -> npt.NDArray[np.float64]:
        """:meth:`update` over (n, 3) arrays of samples ``dt`` s apart; returns (n, 4) quaternions."""
    def reset(self) -> None:
        """Back to the power-up state: no attitude, no bias."""
    @property
    def quat_wxyz(self) -> tuple[float, float, float, float]:
        """Current attitude body -> world (w, x, y, z)."""
    @property
    def gyro_bias_rad_s(self) -> tuple[float, float, float]:
        """Estimated gyro bias (rad/s, body frame); the part along gravity is not observable."""
    @property
    def initialised(self) -> bool:
        """An attitude exists (a plausible accelerometer sample was seen)."""
    @property
    def warming_up(self) -> bool:
        """Within ``warmup_s`` of the initialisation."""
    @property
    def accel_used(self) -> bool:
        """The last update used the accelerometer."""
    @property
    def recovering(self) -> bool:
        """Trusting the accelerometer again after ``recovery_s`` of rejection."""
    @property
    def config(self) -> dict[str, float]:
        """The configuration, keyed like the constructor's arguments."""
    @staticmethod
    def default_config() -> dict[str, float]:
        """The core's ``AhrsConfig::DEFAULT`` (the constructor's defaults), same keys."""

# ---------------------------------------------------------------------------
# The emulated robot and its loop (crate rust/sil), driven by wheelleg.sim.Simulation.

MOTOR_JOINTS: tuple[str, ...]
MOTOR_SIGN: tuple[float, ...]
MOTOR_ZERO_RAD: tuple[float, ...]
SENSOR_COLUMNS: tuple[tuple[str, int], ...]
TRUTH_COLUMNS: tuple[tuple[str, int], ...]
PLANT_COLUMNS: tuple[tuple[str, int], ...]
TIMING_COLS: int
COMMAND_FIELDS: tuple[str, ...]
CAN_FRAMES: int
IMU_NOISE_COLS: int
IMU_WALK_COLS: int
MUJOCO_VERSION_HEADER: int
DBUS_PERIOD_S: float
REMOTE_TIMEOUT_S: float

@final
class Plant:
    """The emulated robot around a mujoco.MjModel / MjData (their structs read through
    bindings generated from MuJoCo's headers; the library version is checked at load)."""

    def __new__(cls, model: object, data: object, config: dict[str, object], biases: list[float]) -> Plant: ...
    def reset(self, biases: list[float], command: list[float]) -> None: ...
    def set_command_field(self, field: int, value: float, ramp_periods: int) -> None: ...
    def add_force(self, body: int, force_n: list[float], steps: int) -> None: ...
    def add_friction_patch(self, x0_m: float, x1_m: float, friction: float) -> None: ...
    def set_powered(self, motor: int, powered: bool) -> None: ...
    def set_offline(self, device: int, offline: bool) -> None: ...
    def set_imu_stuck(self, stuck: bool) -> None: ...
    def set_imu_correction(self, rotvec_rad: list[float]) -> None:
        """The firmware's IMU mounting correction (rotation vector, rad), from the next ``reset``."""
    def set_gyro_scale(self, z_error: float) -> None:
        """The firmware's gyro scale correction (body-z scale error), from the next ``reset``."""
    def set_can_loss(self, probability: float, bus: str) -> None: ...
    def set_remote(self, state: dict[str, object]) -> None: ...
    def set_remote_online(self, online: bool) -> None: ...
    def set_remote_robot(self, robot: str | os.PathLike[str] | Any) -> None:
        """The firmware's remote mapper for ``robot`` (a robot folder): its leg range and
        standing leg; the compiled-in robot's until called."""
    def run(
        self,
        n: int,
        controller: object,
        random: object,
        frame_type: object,
        command_type: object,
        accepts: list[bool],
        ntel: int,
    ) -> dict[str, npt.NDArray[np.float64] | npt.NDArray[np.float32]]:
        """``n`` control periods; the log's arrays by group (time_s, truth, sensor, sensor_fresh,
        telemetry, command, torque_cmd_nm, torque_applied_nm, remote_link, plant)."""
    @property
    def period(self) -> int: ...
    @property
    def physics_step(self) -> int: ...
    @property
    def command(self) -> list[float]: ...
    @property
    def frames_lost(self) -> list[int]: ...
    @property
    def frames_dropped(self) -> list[int]: ...
    @property
    def hip_divider(self) -> int: ...
    @property
    def bus_load(self) -> list[float]: ...
    @property
    def diverged(self) -> bool: ...
    @property
    def period_s(self) -> float: ...
    @property
    def envelopes(self) -> list[list[float]]: ...

@final
class BatchStepper:
    """Steps a batch of robots some control periods per call (wheelleg.gym) on ``threads`` workers
    (the calling thread and a persistent pool of ``threads - 1``), each keeping its share of the
    robots from call to call (a worker done early takes the other's last robots), the GIL released."""

    def __new__(cls, threads: int = ...) -> BatchStepper: ...
    @property
    def threads(self) -> int: ...
    @staticmethod
    def observation_len(telemetry: bool) -> int:
        """Width of an observation row: sensor, freshness, command, and the telemetry if asked for."""
    def step(
        self,
        plants: list[Plant],
        randoms: list[object],
        controllers: list[Controller | None],
        actions: npt.NDArray[np.float64],
        mode: str,
        telemetry: bool = False,
        periods: npt.NDArray[np.int64] | None = None,
    ) -> dict[str, npt.NDArray[np.float64] | npt.NDArray[np.float32] | npt.NDArray[np.bool_] | npt.NDArray[np.int64]]:
        """``periods[i]`` control periods (default 1; 0: not stepped) of each robot, its action
        held, one robot's periods after the other's on a worker: ``plants[i]`` with its random
        streams ``randoms[i]`` and, in modes "residual" and "command", its controller
        ``controllers[i]``; ``actions``: (N, 6) motor-frame N·m ("torque": the torques;
        "residual": added to the controller's) or (N, 8) Command vectors ("command"). With K the
        most periods of any robot, returns obs (N, observation_len) float32 of each robot's last
        period (non-finite elements read 0), finite (N,) (over all its periods), the (N, K,
        width) blocks of every period command (in force), truth, torque_cmd_nm,
        torque_applied_nm and time_s (N, K) (a robot that ran fewer repeats its last row);
        period, diverged (N,)."""

CONFIG_RECORD_LEN: int

@final
class HipCalibration:
    """Hip zero calibration on the mechanical stops (rust/core/src/calibration.rs). ``set_zero``:
    the CyberGear set-zero frame and a read-back of ≈ 0 (the firmware), else the mean reading on
    the stop is the zero."""

    def __new__(cls, sign: list[float], *, set_zero: bool = False) -> HipCalibration: ...
    def update(
        self,
        remote: dict[str, object] | None,
        angle_rad: list[float],
        speed_rad_s: list[float],
        fresh: list[bool],
        chassis_idle: bool,
        dt_s: float,
    ) -> tuple[list[float] | None, bool, list[float] | None]:
        """One period: (hip torques (4,) N·m motor frames or None, set_zero, zero offsets (4,)
        rad once when finished or None)."""
    @property
    def state(self) -> str:
        """idle, armed, pushing, zeroing, verifying, done or failed."""
    @property
    def error(self) -> str | None:
        """Why it failed, or None."""

@final
class LevelCalibration:
    """The IMU mounting's level calibration (rust/core/src/imu_mounting.rs); the samples are
    corrected by ``current_rotvec_rad`` already."""

    def __new__(cls, current_rotvec_rad: list[float] = ...) -> LevelCalibration: ...
    def update(
        self,
        remote: dict[str, object] | None,
        gyro_rad_s: list[float] | None,
        accel_m_s2: list[float] | None,
        chassis_idle: bool,
        dt_s: float,
    ) -> list[float] | None:
        """One period: the mounting's rotation vector (3,) rad once, when accepted, else None."""
    @property
    def state(self) -> str:
        """idle, armed, settling, averaging, done or failed."""
    @property
    def error(self) -> str | None:
        """Why it failed, or None."""
    @property
    def average(self) -> tuple[int, list[float], list[float], float] | None:
        """(samples, mean specific force (3) m/s², mean rate (3) rad/s, largest accelerometer std
        m/s²) once done."""

@final
class TurnCalibration:
    """The gyro's body-z scale on a turntable (rust/core/src/gyro_scale.rs); the samples are
    corrected by the stored mounting, not by a stored scale."""

    def __new__(cls) -> TurnCalibration: ...
    def update(
        self,
        remote: dict[str, object] | None,
        gyro_rad_s: list[float] | None,
        accel_m_s2: list[float] | None,
        chassis_idle: bool,
        dt_s: float,
    ) -> float | None:
        """One period: the body-z scale error once, when accepted, else None."""
    @property
    def state(self) -> str:
        """idle, armed, bias, turning, done or failed."""
    @property
    def error(self) -> str | None:
        """Why it failed, or None."""

def encode_config_record(
    *,
    hip_zero_rad: list[float],
    hips_calibrated: bool,
    imu_rotvec_rad: list[float],
    imu_calibrated: bool,
    control_hz: int = 500,
    gyro_scale_error: float | None = None,
) -> bytes:
    """The flash record (``config_store::encode``) of a calibration (gyro_scale_error None: the
    gyro's scale never calibrated)."""

def decode_config_record(record: bytes) -> dict[str, object]:
    """The config in a record as the firmware loads it: hip_zero_rad, hips_calibrated,
    imu_rotvec_rad, imu_calibrated, control_hz, gyro_scale_error (None: never calibrated);
    ValueError for a rejected record."""
