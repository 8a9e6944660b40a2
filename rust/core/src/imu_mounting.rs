//! The IMU's mounting on the body and its level calibration.
//!
//! A board is never screwed in exactly square: a 1–2° tilt of the IMU against the
//! body reads as that much attitude, and a controller that levels the IMU holds the
//! body that far off level. [`ImuMounting`] is the rotation that takes the sensor's
//! vectors into the body frame; the IMU frontend ([`crate::imu_frame::ImuFrontend`])
//! applies it to every gyro and accelerometer sample, in the firmware and in the SIL.
//!
//! **Procedure** ([`LevelCalibration`], once after assembly; the result goes to flash
//! with the hip zeros, `config_store`): lay the robot on its bumpers on a level floor
//! (its top plate level; check it with a spirit level), chassis disabled, hands off.
//! **Start** ([`level_gesture`]): both switches down, both sticks held to their lower
//! *outer* corners (left stick down and left, right stick down and right) for
//! [`LevelConfig::hold_s`] (2 s) — the hip calibration's gesture mirrored. Then
//! 1. *Settling* for `settle_s` (the robot stops rocking after the hands leave it);
//! 2. *Averaging*: `average_s` of still samples (every rate below `still_rate_rad_s`;
//!    a sample that is not restarts the average, at most `timeout_s` in all);
//! 3. *Checking*: the accelerometer's spread (≤ `max_accel_std_m_s2` per axis), the
//!    gravity magnitude (within `gravity_tol_m_s2` of standard gravity: a scale
//!    error or a moving support shows here), the tilt (≤ `max_tilt_rad`: a board
//!    mounted that far off, or a robot not lying level, is refused).
//!
//! The result is the mean specific force's tilt from the body's z axis, composed
//! with the mounting in force when the routine started (the samples it sees are
//! already corrected by it, so a recalibration refines the stored one).
//!
//! **Second pose: the board's yaw.** Gravity along the body's z axis cannot show a
//! rotation of the board about that axis; gravity in the body's x–z plane can. After
//! the level pose, lay the robot down on its wheels and one bumper on the level floor
//! (the pose of the hip calibration: the body pitched ~38°, both wheels and the bumper
//! on the floor, so the body's y axis is level) and give the same gesture again. An
//! average tilted between `yaw_pose_min_tilt_rad` and `yaw_pose_max_tilt_rad` is read
//! as this pose: the horizontal part of gravity must lie along the body's ±x axis, and
//! the angle it makes with it in the corrected samples is the board's yaw (refused as
//! [`LevelError::NotSquare`] beyond `max_yaw_rad`: the robot lies twisted or on its
//! side). The new mounting is that rotation about z after the one in force: its tilt
//! stays. The level pose comes first — a tilt residual r reads as a yaw of r / tan 38°
//! here — and a later level calibration keeps the yaw.
//!
//! Limits: the accelerometer's bias at the time is read as tilt (0.03 m/s² ≈ 0.18°),
//! and so is the floor's slope; in the second pose a roll of the floor δ reads as a
//! yaw of δ / tan 38° ≈ 1.3 δ, the bias as at most b·tan 19° / g (0.06°). An
//! uncorrected yaw ε reads a body roll φ as a pitch error ε·φ (2° of yaw, a 30°
//! landing roll: 1°).
use crate::math;
use crate::protocol::dbus::{RemoteState, Switch};

/// Standard gravity (m/s²): the specific force of a sensor at rest.
pub const STANDARD_GRAVITY_M_S2: f32 = crate::protocol::bmi088::STANDARD_GRAVITY_M_S2;

/// The rotation from the IMU's frame into the body frame (v_body = R · v_sensor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuMounting {
    /// The rotation as a rotation vector (x, y, z), rad: the sensor frame is the body
    /// frame turned by it.
    pub rotvec_rad: [f32; 3],
    /// R as a matrix, rows (computed once from `rotvec_rad`).
    matrix: [[f32; 3]; 3],
}

impl Default for ImuMounting {
    fn default() -> Self {
        ImuMounting::IDENTITY
    }
}

impl ImuMounting {
    /// The board square with the body (the uncalibrated default).
    pub const IDENTITY: ImuMounting =
        ImuMounting { rotvec_rad: [0.0; 3], matrix: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] };

    /// The mounting of rotation vector `rotvec_rad` (rad); a non-finite one is the identity.
    pub fn from_rotvec(rotvec_rad: [f32; 3]) -> ImuMounting {
        if !rotvec_rad.iter().all(|v| v.is_finite()) {
            return ImuMounting::IDENTITY;
        }
        ImuMounting { rotvec_rad, matrix: matrix_of(quat_of_rotvec(rotvec_rad)) }
    }

    /// A sensor-frame vector in the body frame (the identity passes it through bit for bit).
    #[allow(clippy::float_cmp)] // exactly the identity: the uncalibrated robot's samples unchanged
    pub fn to_body(&self, v: [f32; 3]) -> [f32; 3] {
        if self.rotvec_rad == [0.0; 3] {
            return v;
        }
        self.matrix.map(|row| dot(row, v))
    }

    /// The sensor's attitude (sensor → world, w x y z) as the body's: q ⊗ R⁻¹.
    pub fn body_attitude(&self, sensor_quat_wxyz: [f32; 4]) -> [f32; 4] {
        let [w, x, y, z] = quat_of_rotvec(self.rotvec_rad);
        quat_mul(sensor_quat_wxyz, [w, -x, -y, -z])
    }

    /// The tilt of the board (angle between its z axis and the body's), rad.
    pub fn tilt_rad(&self) -> f32 {
        math::acos(self.matrix[2][2].clamp(-1.0, 1.0))
    }

    /// `first`, then this rotation (R = self · first).
    fn after(&self, first: &ImuMounting) -> ImuMounting {
        let q = quat_mul(quat_of_rotvec(self.rotvec_rad), quat_of_rotvec(first.rotvec_rad));
        ImuMounting::from_rotvec(rotvec_of_quat(q))
    }
}

/// Tunables of the level calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelConfig {
    /// Time the start gesture must be held (s).
    pub hold_s: f32,
    /// Stick deflection that counts as "in the corner" (of 1).
    pub corner: f32,
    /// Wait after the gesture before averaging (s).
    pub settle_s: f32,
    /// Length of the average (s).
    pub average_s: f32,
    /// Largest |rate| of a still sample (rad/s).
    pub still_rate_rad_s: f32,
    /// Largest standard deviation of each accelerometer axis over the average (m/s²).
    pub max_accel_std_m_s2: f32,
    /// Largest | |mean a| − g | (m/s²).
    pub gravity_tol_m_s2: f32,
    /// Largest tilt accepted as a mounting error (rad).
    pub max_tilt_rad: f32,
    /// Longest the routine may take after the gesture (s).
    pub timeout_s: f32,
    /// An average tilted at least this far is the second (yaw) pose (rad).
    pub yaw_pose_min_tilt_rad: f32,
    /// ... and at most this far (rad).
    pub yaw_pose_max_tilt_rad: f32,
    /// Largest yaw accepted from the second pose (rad).
    pub max_yaw_rad: f32,
    /// `Done` / `Failed` are shown at least this long (s), then until the gesture is released.
    pub show_result_s: f32,
}

impl LevelConfig {
    /// Defaults: 2 s gesture, 0.5 s to settle, 2 s average of samples within 0.05 rad/s,
    /// spread ≤ 0.1 m/s², gravity within 0.5 m/s², tilt ≤ 0.1 rad (5.7°), 8 s in all. BMI088 noise is ~0.03 m/s² per sample: 1000 samples leave ~1 mm/s² (0.006°).
    /// The yaw pose: tilted 20–60° (the robot lying on a bumper is at ~38°; 20° stays well
    /// clear of the level pose's 5.7° bound), yaw ≤ 0.1 rad like the tilt.
    pub const DEFAULT: LevelConfig = LevelConfig {
        hold_s: 2.0,
        corner: 0.9,
        settle_s: 0.5,
        average_s: 2.0,
        still_rate_rad_s: 0.05,
        max_accel_std_m_s2: 0.1,
        gravity_tol_m_s2: 0.5,
        max_tilt_rad: 0.1,
        timeout_s: 8.0,
        show_result_s: 3.0,
        yaw_pose_min_tilt_rad: 0.349,
        yaw_pose_max_tilt_rad: 1.047,
        max_yaw_rad: 0.1,
    };
}

impl Default for LevelConfig {
    fn default() -> Self {
        LevelConfig::DEFAULT
    }
}

/// Why a level calibration stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LevelError {
    /// The right switch left "down", the remote was lost, or the chassis was enabled.
    Aborted,
    /// No still average within the timeout: the robot moved.
    NotStill,
    /// The accelerometer's spread over the average (largest axis std, m/s²).
    Noisy(f32),
    /// The mean specific force is not gravity (its magnitude, m/s²).
    Gravity(f32),
    /// The tilt is beyond `max_tilt_rad` (rad): not lying level, or a board far off.
    NotLevel(f32),
    /// In the yaw pose, the horizontal part of gravity is this far (rad) from the
    /// body's x axis, beyond `max_yaw_rad`: not lying square on a bumper.
    NotSquare(f32),
    /// The IMU gave no sample.
    NoData,
}

/// Running mean and spread of the accelerometer (Welford, f32), mean of the gyro.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LevelAverage {
    /// Samples in the average.
    pub n: u32,
    /// Mean specific force (m/s²).
    pub accel_m_s2: [f32; 3],
    /// Sum of squared deviations per axis ((m/s²)²).
    m2: [f32; 3],
    /// Mean rate (rad/s).
    pub gyro_rad_s: [f32; 3],
    /// Time averaged (s).
    pub elapsed_s: f32,
}

impl LevelAverage {
    fn add(&mut self, gyro: [f32; 3], accel: [f32; 3], dt: f32) {
        self.n += 1;
        let n = self.n as f32;
        let means = self.accel_m_s2.iter_mut().zip(self.m2.iter_mut()).zip(self.gyro_rad_s.iter_mut());
        for (((m, m2), g), (a, w)) in means.zip(accel.into_iter().zip(gyro)) {
            let d = a - *m;
            *m += d / n;
            *m2 += d * (a - *m);
            *g += (w - *g) / n;
        }
        self.elapsed_s += dt;
    }

    /// Largest standard deviation of an accelerometer axis (m/s²).
    pub fn accel_std_m_s2(&self) -> f32 {
        let n = self.n.max(2) as f32 - 1.0;
        self.m2.iter().fold(0.0f32, |m, v| m.max(math::sqrt(v.max(0.0) / n)))
    }
}

/// Where the routine is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LevelState {
    /// Waiting for the gesture.
    Idle,
    /// Gesture held for `held_s`.
    Armed {
        /// Time held (s).
        held_s: f32,
    },
    /// Waiting for the robot to come to rest.
    Settling {
        /// Time since the start (s).
        elapsed_s: f32,
    },
    /// Averaging still samples.
    Averaging {
        /// Time since the start (s).
        elapsed_s: f32,
        /// The average so far.
        average: LevelAverage,
    },
    /// Calibrated.
    Done {
        /// The new mounting.
        mounting: ImuMounting,
        /// The average it came from.
        average: LevelAverage,
    },
    /// Stopped.
    Failed(LevelError),
}

/// The start gesture: both switches down, left stick down-left, right stick down-right.
pub fn level_gesture(s: &RemoteState, corner: f32) -> bool {
    s.switch_left == Switch::Down
        && s.switch_right == Switch::Down
        && s.left_x <= -corner
        && s.left_y <= -corner
        && s.right_x >= corner
        && s.right_y <= -corner
}

/// The routine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelCalibration {
    cfg: LevelConfig,
    /// The mounting the samples are corrected by.
    current: ImuMounting,
    state: LevelState,
    shown_s: f32,
}

impl LevelCalibration {
    /// Idle; the samples it will see are corrected by `current` (the stored mounting).
    pub fn new(cfg: LevelConfig, current: ImuMounting) -> Self {
        LevelCalibration { cfg, current, state: LevelState::Idle, shown_s: 0.0 }
    }

    /// Where the routine is.
    pub fn state(&self) -> LevelState {
        self.state
    }

    /// One period: the remote, this period's IMU sample (gyro rad/s, specific force m/s²,
    /// body frame as the frontend gives it; `None`: no sample), whether the chassis is
    /// disabled, the period (s). Returns the new mounting once, when it is accepted.
    pub fn update(
        &mut self,
        remote: Option<&RemoteState>,
        sample: Option<([f32; 3], [f32; 3])>,
        chassis_idle: bool,
        dt_s: f32,
    ) -> Option<ImuMounting> {
        use LevelState::*;
        let dt = if dt_s.is_finite() { dt_s.clamp(0.0, 0.1) } else { 0.0 };
        let gesture = remote.is_some_and(|s| level_gesture(s, self.cfg.corner));
        let keep = remote.is_some_and(|s| s.switch_right == Switch::Down) && chassis_idle;
        let was_result = matches!(self.state, Done { .. } | Failed(_));
        self.state = match self.state {
            Idle | Armed { .. } if !(gesture && chassis_idle) => Idle,
            Idle => Armed { held_s: 0.0 },
            Armed { held_s } if held_s + dt >= self.cfg.hold_s => Settling { elapsed_s: 0.0 },
            Armed { held_s } => Armed { held_s: held_s + dt },
            Settling { .. } | Averaging { .. } if !keep => Failed(LevelError::Aborted),
            Settling { elapsed_s } if elapsed_s + dt >= self.cfg.settle_s => {
                Averaging { elapsed_s: elapsed_s + dt, average: LevelAverage::default() }
            }
            Settling { elapsed_s } => Settling { elapsed_s: elapsed_s + dt },
            Averaging { elapsed_s, average } => self.average(elapsed_s + dt, average, sample, dt),
            Done { .. } | Failed(_) if gesture || self.shown_s < self.cfg.show_result_s => self.state,
            Done { .. } | Failed(_) => Idle,
        };
        self.shown_s =
            if was_result && matches!(self.state, Done { .. } | Failed(_)) { self.shown_s + dt } else { 0.0 };
        match self.state {
            Done { mounting, .. } if !was_result => {
                self.current = mounting; // the samples come corrected by it from now on
                Some(mounting)
            }
            _ => None,
        }
    }

    fn average(
        &self,
        elapsed_s: f32,
        mut average: LevelAverage,
        sample: Option<([f32; 3], [f32; 3])>,
        dt: f32,
    ) -> LevelState {
        let c = &self.cfg;
        if elapsed_s > c.timeout_s {
            return LevelState::Failed(if average.n == 0 && sample.is_none() {
                LevelError::NoData
            } else {
                LevelError::NotStill
            });
        }
        let Some((gyro, accel)) = sample else {
            return LevelState::Averaging { elapsed_s, average };
        };
        if !gyro.iter().all(|w| w.abs() < c.still_rate_rad_s) {
            return LevelState::Averaging { elapsed_s, average: LevelAverage::default() };
        }
        average.add(gyro, accel, dt);
        if average.elapsed_s < c.average_s {
            return LevelState::Averaging { elapsed_s, average };
        }
        match self.judge(&average) {
            Ok(mounting) => LevelState::Done { mounting, average },
            Err(e) => LevelState::Failed(e),
        }
    }

    /// The mounting the average shows, or why it is refused.
    fn judge(&self, a: &LevelAverage) -> Result<ImuMounting, LevelError> {
        let c = &self.cfg;
        let spread = a.accel_std_m_s2();
        if !(spread <= c.max_accel_std_m_s2) {
            return Err(LevelError::Noisy(spread));
        }
        let g = norm3(a.accel_m_s2);
        if !((g - STANDARD_GRAVITY_M_S2).abs() <= c.gravity_tol_m_s2) {
            return Err(LevelError::Gravity(g));
        }
        let u = a.accel_m_s2.map(|v| v / g);
        let tilt = math::acos(u[2].clamp(-1.0, 1.0));
        if (c.yaw_pose_min_tilt_rad..=c.yaw_pose_max_tilt_rad).contains(&tilt) {
            return self.judge_yaw_pose(u);
        }
        let residual = ImuMounting::from_rotvec(tilt_to_z(u));
        let tilt = residual.tilt_rad();
        if !(tilt <= c.max_tilt_rad) {
            return Err(LevelError::NotLevel(tilt));
        }
        let mounting = residual.after(&self.current);
        let total = mounting.tilt_rad();
        if !(total <= c.max_tilt_rad) {
            return Err(LevelError::NotLevel(total));
        }
        Ok(mounting)
    }

    /// The second pose (the body pitched about its level y axis): the yaw that turns the
    /// horizontal part of unit gravity `u` onto the body's ±x axis, after the mounting in force.
    fn judge_yaw_pose(&self, u: [f32; 3]) -> Result<ImuMounting, LevelError> {
        let s = if u[0] < 0.0 { -1.0 } else { 1.0 };
        let yaw = math::atan2(-s * u[1], s * u[0]);
        if !(yaw.abs() <= self.cfg.max_yaw_rad) {
            return Err(LevelError::NotSquare(yaw));
        }
        Ok(ImuMounting::from_rotvec([0.0, 0.0, yaw]).after(&self.current))
    }
}

/// The rotation vector of the smallest rotation taking unit vector `u` onto +z.
fn tilt_to_z(u: [f32; 3]) -> [f32; 3] {
    let [ux, uy, uz] = u;
    let s = math::hypot(ux, uy); // |u × z|
    if !(s > 1e-9) {
        return [0.0; 3];
    }
    let angle = math::atan2(s, uz);
    [uy / s * angle, -ux / s * angle, 0.0]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm3(v: [f32; 3]) -> f32 {
    math::sqrt(dot(v, v))
}

fn quat_of_rotvec(r: [f32; 3]) -> [f32; 4] {
    let angle = norm3(r);
    if !(angle > 1e-12) {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let (s, c) = math::sincos(0.5 * angle);
    let k = s / angle;
    [c, r[0] * k, r[1] * k, r[2] * k]
}

fn rotvec_of_quat(q: [f32; 4]) -> [f32; 3] {
    let [w, x, y, z] = if q[0] < 0.0 { q.map(|v| -v) } else { q };
    let s = norm3([x, y, z]);
    if !(s > 1e-12) {
        return [2.0 * x, 2.0 * y, 2.0 * z];
    }
    let k = 2.0 * math::atan2(s, w) / s;
    [x * k, y * k, z * k]
}

fn quat_mul(a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// The rotation matrix (rows) of unit quaternion `q`.
fn matrix_of(q: [f32; 4]) -> [[f32; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

#[cfg(test)]
#[path = "imu_mounting_tests.rs"]
mod tests;
