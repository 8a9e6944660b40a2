//! Attitude and heading reference: a Mahony complementary filter on the
//! gyro and the accelerometer, `f32`, fixed size, no allocation, no panics.
//!
//! **Why Mahony and not Madgwick.** Both are complementary filters of the
//! same cost class; Mahony's is a PI controller on the attitude error, so
//! (1) the gyro-bias estimate *is* its integral term — the bias estimation
//! asked for comes for free and can be clamped and frozen on its own;
//! (2) its two gains have plain meanings: `kp` is the crossover rate (rad/s)
//! below which the accelerometer wins, `ki` sets how fast the bias is learnt
//! (the error dynamics are second order with ωn = √ki, ζ = kp / (2√ki));
//! (3) the correction is one cross product, with no gradient to normalise.
//! Madgwick's gradient step has one gain and needs its MARG extension for
//! bias estimation.
//!
//! **Conventions** (docs/conventions.md): body x forward, y left, z up; the
//! quaternion (w, x, y, z) rotates body → world, as MuJoCo's `framequat`; the
//! accelerometer reads specific force (+g on z when level and at rest).
//! Without a magnetometer yaw is not observable: it is the integral of the
//! bias-corrected gyro and drifts with the part of the bias along gravity;
//! roll and pitch are held by the accelerometer.
//!
//! **Robustness** for a wheel-legged robot that drives, turns, jumps and is
//! pushed:
//! - the accelerometer is used only when |a| is within
//!   [`AhrsConfig::accel_norm_tolerance`] of g (jumps, landings, impacts) and
//!   when its direction is within [`AhrsConfig::accel_rejection_rad`] of the
//!   estimated gravity (sustained forward or centripetal acceleration: a
//!   1.5 m/s² turn tilts the apparent gravity by 8.7°). The bias integral is
//!   frozen while the accelerometer is not used, and while the known
//!   acceleration removed from it (the aid) is larger than the rejection
//!   angle's worth, so a long turn cannot wind it up; and the correction gain falls as
//!   1 / (1 + (|aid| / [`AhrsConfig::aid_halving_m_s2`])²): the aid's few per cent of
//!   error are a degree of tilt signal at 3 m/s²;
//! - if the accelerometer is rejected for [`AhrsConfig::recovery_s`] (net
//!   of accepted time) the filter assumes it is itself wrong and accepts the
//!   accelerometer again until the error is below half the rejection angle;
//! - initialisation from the first accelerometer sample with a plausible
//!   norm (roll and pitch from gravity, yaw 0), followed by
//!   [`AhrsConfig::warmup_s`] of a high gain with no rejection and no bias
//!   learning;
//! - non-finite gyro samples and bad `dt` skip the update, a non-finite
//!   accelerometer sample means gyro-only propagation; the gyro is clamped to
//!   [`AhrsConfig::gyro_max_rad_s`] per axis, the bias to
//!   [`AhrsConfig::gyro_bias_max_rad_s`]; the quaternion is renormalised each
//!   step and never leaves the unit sphere, never becomes NaN.

use crate::error::Error;
use crate::math;

/// Tuning of [`Ahrs`]. Gains are rates; see the module doc for their meaning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AhrsConfig {
    /// Proportional gain (1/s): crossover rate of accelerometer vs gyro.
    pub kp_per_s: f32,
    /// Integral gain (1/s²): how fast the gyro bias is learnt.
    pub ki_per_s2: f32,
    /// Proportional gain during the warm-up after initialisation (1/s).
    pub warmup_kp_per_s: f32,
    /// Warm-up duration after initialisation (s).
    pub warmup_s: f32,
    /// Gravity (m/s²), the norm the accelerometer should read at rest.
    pub gravity_m_s2: f32,
    /// The accelerometer is ignored when | |a| / g − 1 | exceeds this (fraction).
    pub accel_norm_tolerance: f32,
    /// The accelerometer is ignored when its direction is further than this
    /// from the estimated gravity (rad).
    pub accel_rejection_rad: f32,
    /// Net rejected time after which the accelerometer is trusted again (s).
    pub recovery_s: f32,
    /// Limit of each axis of the bias estimate (rad/s).
    pub gyro_bias_max_rad_s: f32,
    /// Gyro samples are clamped to ± this per axis (rad/s).
    pub gyro_max_rad_s: f32,
    /// Updates with `dt_s` ≤ 0 or NaN are ignored; a `dt_s` above this is a
    /// gap in the data (an IMU outage): the filter starts again from that
    /// sample's gravity, with the warm-up (s).
    pub dt_max_s: f32,
    /// The known acceleration removed from the accelerometer (the aid) at which its
    /// correction gain is halved (m/s²): kp / (1 + (|aid| / this)²); 0: never reduced.
    /// The aid misses a few per cent of what it removes (the tyres' lateral creep, its
    /// odometry's lag), which at 3 m/s² is a 1° tilt signal for as long as the turn lasts.
    pub aid_halving_m_s2: f32,
}

impl AhrsConfig {
    /// Tuned on the SIL (tests/unit/test_ahrs_sil.py: stand, drive, turn,
    /// pushes with BMI088-class noise and bias, seeds 0–5): crossover 1 rad/s,
    /// bias loop ωn = 0.45 rad/s, ζ = 1.1; 2° rejection keeps drive and turn
    /// accelerations out (3° lets the pitch error double).
    pub const DEFAULT: AhrsConfig = AhrsConfig {
        kp_per_s: 1.0,
        ki_per_s2: 0.2,
        warmup_kp_per_s: 10.0,
        warmup_s: 1.0,
        gravity_m_s2: 9.81,
        accel_norm_tolerance: 0.1,
        accel_rejection_rad: 2.0 * core::f32::consts::PI / 180.0,
        recovery_s: 10.0,
        gyro_bias_max_rad_s: 0.05,
        gyro_max_rad_s: 40.0,
        dt_max_s: 0.05,
        // s04b (3 rad/s at 1 m/s: 3 m/s² of aid, kp / 3.25) on default-campaign robots 0-6:
        // attitude error median 0.48 -> 0.39 deg; s13 (no aid) unchanged
        aid_halving_m_s2: 2.0,
    };

    /// `Ok` if every field is finite and in its range, else the first bad one.
    pub fn check(&self) -> Result<(), Error> {
        let fields: [(&'static str, f32, f32, f32); 12] = [
            ("kp_per_s", self.kp_per_s, 0.0, 100.0),
            ("ki_per_s2", self.ki_per_s2, 0.0, 100.0),
            ("warmup_kp_per_s", self.warmup_kp_per_s, 0.0, 100.0),
            ("warmup_s", self.warmup_s, 0.0, 60.0),
            ("gravity_m_s2", self.gravity_m_s2, 1.0, 100.0),
            ("accel_norm_tolerance", self.accel_norm_tolerance, 0.0, 1.0),
            ("accel_rejection_rad", self.accel_rejection_rad, 0.0, core::f32::consts::PI),
            ("recovery_s", self.recovery_s, 0.0, 3600.0),
            ("gyro_bias_max_rad_s", self.gyro_bias_max_rad_s, 0.0, 10.0),
            ("gyro_max_rad_s", self.gyro_max_rad_s, 0.1, 1000.0),
            ("dt_max_s", self.dt_max_s, 1e-6, 10.0),
            ("aid_halving_m_s2", self.aid_halving_m_s2, 0.0, 100.0),
        ];
        for (name, value, min, max) in fields {
            if !value.is_finite() {
                return Err(Error::NonFinite { name, value });
            }
            if value < min || value > max {
                return Err(Error::OutOfRange { name, value, min, max });
            }
        }
        Ok(())
    }
}

impl Default for AhrsConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What the filter did on its last update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AhrsStatus {
    /// An attitude exists (a plausible accelerometer sample was seen).
    pub initialised: bool,
    /// Still in the warm-up after initialisation.
    pub warming_up: bool,
    /// The last update used the accelerometer.
    pub accel_used: bool,
    /// The accelerometer was rejected for `recovery_s`: it is trusted until
    /// the error falls below half the rejection angle.
    pub recovering: bool,
}

/// The Mahony filter. 68 bytes of state, `Copy`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ahrs {
    config: AhrsConfig,
    quat_wxyz: [f32; 4],
    /// Mahony's integral feedback (rad/s), added to the gyro: −bias.
    integral_rad_s: [f32; 3],
    warmup_left_s: f32,
    rejected_s: f32,
    sin_reject: f32,
    sin_half_reject: f32,
    status: AhrsStatus,
}

const IDENTITY: [f32; 4] = [1.0, 0.0, 0.0, 0.0];

impl Ahrs {
    /// A filter waiting for its first plausible accelerometer sample.
    /// A `config` that fails [`AhrsConfig::check`] is replaced by
    /// [`AhrsConfig::DEFAULT`] (callers that want the error call `check`).
    pub fn new(config: AhrsConfig) -> Self {
        let config = if config.check().is_ok() { config } else { AhrsConfig::DEFAULT };
        let reject = config.accel_rejection_rad;
        Ahrs {
            config,
            quat_wxyz: IDENTITY,
            integral_rad_s: [0.0; 3],
            warmup_left_s: 0.0,
            rejected_s: 0.0,
            sin_reject: if reject >= core::f32::consts::FRAC_PI_2 { 1.0 } else { math::sin(reject) },
            sin_half_reject: math::sin(0.5 * reject),
            status: AhrsStatus::default(),
        }
    }

    /// A filter that starts from the guess `quat_wxyz` (normalised; identity
    /// if not usable) and converges from it with the warm-up gain.
    pub fn from_quat(config: AhrsConfig, quat_wxyz: [f32; 4]) -> Self {
        let mut ahrs = Ahrs::new(config);
        ahrs.quat_wxyz = normalised(quat_wxyz).unwrap_or(IDENTITY);
        ahrs.start_warmup();
        ahrs
    }

    /// A filter that has already converged at `quat_wxyz` (a robot that was
    /// powered and still for a while): no warm-up now; a later re-start after
    /// a data gap still warms up.
    pub fn settled(config: AhrsConfig, quat_wxyz: [f32; 4]) -> Self {
        let mut ahrs = Ahrs::from_quat(config, quat_wxyz);
        ahrs.warmup_left_s = 0.0;
        ahrs.status.warming_up = false;
        ahrs
    }

    /// Back to the state of [`Ahrs::new`]: no attitude, no bias.
    pub fn reset(&mut self) {
        *self = Ahrs::new(self.config);
    }

    /// The configuration in use.
    pub fn config(&self) -> &AhrsConfig {
        &self.config
    }

    /// Attitude body → world (w, x, y, z), unit norm.
    pub fn quat_wxyz(&self) -> [f32; 4] {
        self.quat_wxyz
    }

    /// Estimated gyro bias (rad/s): what the gyro reads at rest. The
    /// component along gravity is not observable without a magnetometer.
    pub fn gyro_bias_rad_s(&self) -> [f32; 3] {
        self.integral_rad_s.map(|v| -v)
    }

    /// What the last update did.
    pub fn status(&self) -> AhrsStatus {
        self.status
    }

    fn start_warmup(&mut self) {
        self.warmup_left_s = self.config.warmup_s;
        self.rejected_s = 0.0;
        self.status.initialised = true;
        self.status.warming_up = self.warmup_left_s > 0.0;
        self.status.recovering = false;
    }

    /// The accelerometer sample divided by its norm, if finite and its norm
    /// is within tolerance of g.
    fn plausible_gravity(&self, accel_m_s2: [f32; 3]) -> Option<[f32; 3]> {
        let n = norm3(accel_m_s2);
        let g = self.config.gravity_m_s2;
        // `!(x <= tol)` is true for NaN: rejected.
        if !((n / g - 1.0).abs() <= self.config.accel_norm_tolerance) || !n.is_finite() {
            return None;
        }
        Some(accel_m_s2.map(|v| v / n))
    }

    /// One sample: gyro (rad/s) and accelerometer specific force (m/s²), body
    /// frame, `dt_s` since the previous sample. Returns the attitude body →
    /// world (w, x, y, z), unit norm, never NaN.
    pub fn update(&mut self, gyro_rad_s: [f32; 3], accel_m_s2: [f32; 3], dt_s: f32) -> [f32; 4] {
        self.update_aided(gyro_rad_s, accel_m_s2, [0.0; 3], dt_s)
    }

    /// As [`Ahrs::update`], with the body's own acceleration known from elsewhere
    /// (odometry, leg kinematics): `aid_m_s2` (m/s², gravity excluded) in the level
    /// heading frame (x forward along the heading, y left, z up). It is rotated into
    /// the body with the predicted attitude and removed from the accelerometer before
    /// the correction, so the specific force that is left is gravity also while the
    /// robot accelerates or turns. A non-finite aid counts as none.
    pub fn update_aided(
        &mut self,
        gyro_rad_s: [f32; 3],
        accel_m_s2: [f32; 3],
        aid_m_s2: [f32; 3],
        dt_s: f32,
    ) -> [f32; 4] {
        self.status.accel_used = false;
        // Initialisation takes the raw sample: without an attitude the aid has no body frame.
        let gravity = self.plausible_gravity(accel_m_s2);
        // After a gap in the data (an IMU outage) the attitude is not known any
        // more: start again from the next plausible gravity, as at power-up.
        if dt_s > self.config.dt_max_s && dt_s.is_finite() {
            self.status.initialised = false;
            self.status.warming_up = false;
        }
        if !self.status.initialised {
            if let Some(a) = gravity {
                self.quat_wxyz = quat_from_gravity(a);
                self.start_warmup();
                self.status.accel_used = true;
            }
            return self.quat_wxyz;
        }
        let dt_ok = dt_s > 0.0 && dt_s <= self.config.dt_max_s; // false for NaN
        if !dt_ok || !gyro_rad_s.iter().all(|v| v.is_finite()) {
            return self.quat_wxyz;
        }
        // Predict with the bias-corrected gyro, then correct the prediction
        // with this sample's accelerometer (same instant, no one-step lag).
        let lim = self.config.gyro_max_rad_s;
        let mut omega = [0.0f32; 3];
        for ((o, g), i) in omega.iter_mut().zip(gyro_rad_s).zip(self.integral_rad_s) {
            *o = g.clamp(-lim, lim) + i;
        }
        self.quat_wxyz = integrate(self.quat_wxyz, omega, dt_s);
        let aid_ok = aid_m_s2.iter().all(|v| v.is_finite());
        let aided = if aid_ok && aid_m_s2.iter().any(|&v| v != 0.0) {
            let known = heading_to_body(self.quat_wxyz, aid_m_s2);
            self.plausible_gravity(sub(accel_m_s2, known))
        } else {
            gravity
        };
        // An aid that removes more than the rejection angle's worth of acceleration is
        // trusted for the attitude, not for the bias: its few per cent of error (the
        // tyres' lateral creep in a 3 rad/s turn, ~0.1 m/s²) learnt as gyro bias kept
        // the pitch error growing for seconds after the turn (s04b).
        let aid_norm = if aid_ok { norm3(aid_m_s2) } else { 0.0 };
        let learn_bias = aid_norm <= self.sin_reject * self.config.gravity_m_s2;
        if let Some(a) = aided {
            let correction = self.correct(a, dt_s, learn_bias, aid_norm);
            self.quat_wxyz = integrate(self.quat_wxyz, correction, dt_s);
        }
        self.warmup_left_s = (self.warmup_left_s - dt_s).max(0.0);
        self.status.warming_up = self.warmup_left_s > 0.0;
        self.quat_wxyz
    }

    /// The accelerometer correction: decides whether to trust the unit
    /// gravity `a`, learns the bias (if `learn_bias`) and returns the rate to apply for `dt_s`
    /// on top of the gyro: kp·e plus the change of the integral (rad/s); kp falls with the
    /// aid `aid_m_s2` removed from the sample ([`AhrsConfig::aid_halving_m_s2`]).
    fn correct(&mut self, a: [f32; 3], dt_s: f32, learn_bias: bool, aid_m_s2: f32) -> [f32; 3] {
        let v = gravity_in_body(self.quat_wxyz);
        let e = cross(a, v);
        let sin_err = norm3(e);
        let cos_err = dot(a, v);
        let within = |s: f32| cos_err > 0.0 && sin_err < s;
        let warming = self.warmup_left_s > 0.0;
        if !(warming || self.status.recovering || within(self.sin_reject)) {
            self.rejected_s += dt_s;
            if self.rejected_s >= self.config.recovery_s {
                self.status.recovering = true;
            }
            return [0.0; 3];
        }
        let kp = if warming { self.config.warmup_kp_per_s } else { self.config.kp_per_s * self.aid_trust(aid_m_s2) };
        let mut omega = e.map(|v| kp * v);
        // The bias is learnt only in normal operation: in the warm-up and in
        // a recovery the error is a state error, integrating it would wind up
        // the bias estimate.
        if !warming && !self.status.recovering && learn_bias {
            let lim = self.config.gyro_bias_max_rad_s;
            let ki = self.config.ki_per_s2;
            for ((i, o), ei) in self.integral_rad_s.iter_mut().zip(omega.iter_mut()).zip(e) {
                let new = (*i + ki * ei * dt_s).clamp(-lim, lim);
                *o += new - *i;
                *i = new;
            }
        }
        if self.status.recovering {
            if within(self.sin_half_reject) {
                self.status.recovering = false;
                self.rejected_s = 0.0;
            }
        } else {
            self.rejected_s = (self.rejected_s - dt_s).max(0.0);
        }
        self.status.accel_used = true;
        omega
    }
}

impl Ahrs {
    /// 1 / (1 + (|aid| / aid_halving)²): how far the accelerometer is trusted with `aid_m_s2` removed.
    fn aid_trust(&self, aid_m_s2: f32) -> f32 {
        let h = self.config.aid_halving_m_s2;
        if h > 0.0 {
            let r = aid_m_s2 / h;
            1.0 / (1.0 + r * r)
        } else {
            1.0
        }
    }
}

impl Default for Ahrs {
    fn default() -> Self {
        Ahrs::new(AhrsConfig::DEFAULT)
    }
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    let ([ax, ay, az], [bx, by, bz]) = (a, b);
    ax * bx + ay * by + az * bz
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    let ([ax, ay, az], [bx, by, bz]) = (a, b);
    [ax - bx, ay - by, az - bz]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    let ([ax, ay, az], [bx, by, bz]) = (a, b);
    [ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx]
}

fn norm3(v: [f32; 3]) -> f32 {
    math::sqrt(dot(v, v))
}

/// `q / |q|` if that is a finite unit quaternion.
fn normalised(q: [f32; 4]) -> Option<[f32; 4]> {
    let n = math::sqrt(q.iter().map(|v| v * v).sum::<f32>());
    if n.is_finite() && n > 1e-6 {
        let u = q.map(|v| v / n);
        u.iter().all(|v| v.is_finite()).then_some(u)
    } else {
        None
    }
}

/// World up (0, 0, 1) seen in the body frame: the third row of R(q).
fn gravity_in_body(q: [f32; 4]) -> [f32; 3] {
    let [w, x, y, z] = q;
    [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z]
}

/// Vector `v` of the level heading frame (the world turned by the yaw of `q`) in the
/// body frame: R(q)ᵀ R_z(ψ) v. Zero when the body x axis is within ~6° of vertical
/// (no heading).
fn heading_to_body(q: [f32; 4], v: [f32; 3]) -> [f32; 3] {
    let [w, x, y, z] = q;
    let col0 = [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)];
    let col1 = [2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x)];
    let col2 = [2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)];
    let h = math::sqrt(col0[0] * col0[0] + col0[1] * col0[1]);
    if !(h > 0.1) {
        return [0.0; 3];
    }
    let (c, s) = (col0[0] / h, col0[1] / h);
    let world = [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]];
    [dot(col0, world), dot(col1, world), dot(col2, world)]
}

/// Roll and pitch (Z-Y-X, yaw 0) that make the unit specific force `a` read
/// as gravity: q = q_y(pitch) ⊗ q_x(roll).
fn quat_from_gravity(a: [f32; 3]) -> [f32; 4] {
    let [ax, ay, az] = a;
    let roll = math::atan2(ay, az);
    let pitch = math::atan2(-ax, math::sqrt(ay * ay + az * az));
    let (sr, cr) = (math::sin(0.5 * roll), math::cos(0.5 * roll));
    let (sp, cp) = (math::sin(0.5 * pitch), math::cos(0.5 * pitch));
    normalised([cr * cp, sr * cp, cr * sp, -sr * sp]).unwrap_or(IDENTITY)
}

/// q ⊗ (1, ω dt / 2), renormalised (first order; |ω| dt ≤ 2 rad by the
/// clamps, 0.08 rad at the BMI088's full scale and 2 ms); the old q if the
/// result is not usable.
fn integrate(q: [f32; 4], omega: [f32; 3], dt_s: f32) -> [f32; 4] {
    let [w, x, y, z] = q;
    let [gx, gy, gz] = omega.map(|v| 0.5 * v * dt_s);
    let next = [
        w - x * gx - y * gy - z * gz,
        x + w * gx + y * gz - z * gy,
        y + w * gy - x * gz + z * gx,
        z + w * gz + x * gy - y * gx,
    ];
    normalised(next).unwrap_or(q)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]
mod tests {
    use super::*;
    use crate::controller::estimator::attitude;
    use proptest::prelude::*;

    const DT: f32 = 0.002;
    const DEG: f32 = core::f32::consts::PI / 180.0;

    fn qmul(a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
        let [w1, x1, y1, z1] = a;
        let [w2, x2, y2, z2] = b;
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    }

    fn axis_angle(axis: [f32; 3], angle: f32) -> [f32; 4] {
        let n = norm3(axis);
        let s = libm::sinf(0.5 * angle) / n;
        [libm::cosf(0.5 * angle), axis[0] * s, axis[1] * s, axis[2] * s]
    }

    /// Specific force at rest for attitude q: R(q)ᵀ (0, 0, g).
    fn accel_at_rest(q: [f32; 4]) -> [f32; 3] {
        gravity_in_body(q).map(|v| 9.81 * v)
    }

    /// Angle between the estimated and true gravity directions (tilt error, rad).
    fn tilt_error(est: [f32; 4], truth: [f32; 4]) -> f32 {
        let (a, b) = (gravity_in_body(est), gravity_in_body(truth));
        libm::atan2f(norm3(cross(a, b)), dot(a, b))
    }

    fn unit_norm(q: [f32; 4]) -> bool {
        let n = libm::sqrtf(q.iter().map(|v| v * v).sum::<f32>());
        q.iter().all(|v| v.is_finite()) && (n - 1.0).abs() < 1e-4
    }

    #[test]
    fn first_plausible_sample_initialises_roll_and_pitch() {
        let truth = qmul(axis_angle([0.0, 1.0, 0.0], -15.0 * DEG), axis_angle([1.0, 0.0, 0.0], 25.0 * DEG));
        let mut ahrs = Ahrs::default();
        // A near-zero sample (MuJoCo's accelerometer before the first step) is ignored.
        let q0 = ahrs.update([0.0; 3], [0.003, -0.08, 0.003], DT);
        assert_eq!(q0, IDENTITY);
        assert!(!ahrs.status().initialised);
        let q = ahrs.update([0.0; 3], accel_at_rest(truth), DT);
        assert!(ahrs.status().initialised && ahrs.status().warming_up);
        let att = attitude(q, [0.0; 3], [0.0; 3], 9.81);
        assert!((att.roll_rad - 25.0 * DEG).abs() < 1e-4, "roll {}", att.roll_rad / DEG);
        assert!((att.pitch_rad - 15.0 * DEG).abs() < 1e-4, "seed pitch {}", att.pitch_rad / DEG); // nose up
        assert!(att.yaw_rad.abs() < 1e-5);
    }

    #[test]
    fn after_a_gap_in_the_data_it_starts_again_from_gravity() {
        // Level and settled, then the IMU is silent for 1 s while the robot falls
        // on its side: the first sample after the gap sets the new attitude.
        let mut ahrs = Ahrs::settled(AhrsConfig::DEFAULT, IDENTITY);
        for _ in 0..100 {
            ahrs.update([0.0; 3], [0.0, 0.0, 9.81], DT);
        }
        let fallen = axis_angle([1.0, 0.0, 0.0], 70.0 * DEG);
        assert!(!ahrs.status().warming_up, "settled: no warm-up at the start");
        // The first sample after the gap is a bounce (not gravity): the next plausible one counts.
        ahrs.update([0.0; 3], [0.0, 30.0, 2.0], 1.0);
        assert!(!ahrs.status().initialised);
        let q = ahrs.update([0.0; 3], accel_at_rest(fallen), DT);
        assert!(tilt_error(q, fallen) < 1e-3, "{} deg", tilt_error(q, fallen) / DEG);
        assert!(ahrs.status().warming_up);
        // A gap never yields NaN, whatever the sample.
        assert!(unit_norm(ahrs.update([f32::NAN; 3], [f32::NAN; 3], 5.0)));
    }

    #[test]
    fn static_convergence_from_a_tilted_start() {
        // Truth tilted 30° roll and 20° nose up, the filter starts at identity.
        let truth = qmul(axis_angle([0.0, 1.0, 0.0], -20.0 * DEG), axis_angle([1.0, 0.0, 0.0], 30.0 * DEG));
        let mut ahrs = Ahrs::from_quat(AhrsConfig::DEFAULT, IDENTITY);
        assert!(tilt_error(ahrs.quat_wxyz(), truth) > 35.0 * DEG);
        let a = accel_at_rest(truth);
        let mut t_below = None;
        for k in 0..1000 {
            let q = ahrs.update([0.0; 3], a, DT);
            if t_below.is_none() && tilt_error(q, truth) < 0.5 * DEG {
                t_below = Some((k + 1) as f32 * DT);
            }
        }
        let t_below = t_below.expect("converged");
        assert!(t_below < 2.0, "0.5° reached after {t_below} s");
        assert!(tilt_error(ahrs.quat_wxyz(), truth) < 0.01 * DEG);
        // Without the warm-up and the integral, the nominal gain alone is a
        // first-order loop: 1.5° (inside the 2° rejection) → 0.15° takes
        // ln(10) / kp = 2.3 s.
        let cfg = AhrsConfig { warmup_s: 0.0, ki_per_s2: 0.0, ..AhrsConfig::DEFAULT };
        let mut slow = Ahrs::from_quat(cfg, axis_angle([1.0, 0.0, 0.0], 1.5 * DEG));
        let level = accel_at_rest(IDENTITY);
        let mut t = 0.0;
        while tilt_error(slow.quat_wxyz(), IDENTITY) > 0.15 * DEG && t < 20.0 {
            slow.update([0.0; 3], level, DT);
            t += DT;
        }
        assert!((t - 10f32.ln() / 1.0).abs() < 0.05, "nominal 1.5° → 0.15° in {t} s");
    }

    #[test]
    fn constant_rate_rotation_is_tracked() {
        // Yaw at 1 rad/s while tilted 10° in roll, and a 2 rad/s roll-over
        // (accelerometer consistent with the truth at every sample).
        for (axis, rate, tol_deg) in [([0.0f32, 0.0, 1.0], 1.0f32, 0.05f32), ([1.0, 0.0, 0.0], 2.0, 0.05)] {
            let mut truth = axis_angle([1.0, 0.0, 0.0], 10.0 * DEG);
            let mut ahrs = Ahrs::default();
            ahrs.update([0.0; 3], accel_at_rest(truth), DT);
            let w = axis.map(|v| v * rate);
            let step = axis_angle(axis, rate * DT);
            let mut worst = 0.0f32;
            for _ in 0..2500 {
                truth = normalised(qmul(truth, step)).unwrap();
                let q = ahrs.update(w, accel_at_rest(truth), DT);
                worst = worst.max(tilt_error(q, truth));
            }
            assert!(worst < tol_deg * DEG, "axis {axis:?}: worst tilt error {}°", worst / DEG);
            // Yaw (about world z) follows the gyro: after 5 s at 1 rad/s the
            // heading error is the integration error only.
            let err = qmul([truth[0], -truth[1], -truth[2], -truth[3]], ahrs.quat_wxyz());
            let angle =
                2.0 * libm::atan2f(libm::sqrtf(err[1] * err[1] + err[2] * err[2] + err[3] * err[3]), err[0].abs());
            assert!(angle < 0.1 * DEG, "axis {axis:?}: total attitude error {}°", angle / DEG);
        }
    }

    #[test]
    fn gyro_bias_is_learnt() {
        let bias = [0.01, -0.008, 0.0];
        let truth = axis_angle([1.0, 0.0, 0.0], 3.0 * DEG);
        let mut ahrs = Ahrs::default();
        let a = accel_at_rest(truth);
        for _ in 0..(60.0 / DT) as usize {
            ahrs.update(bias, a, DT);
        }
        let b = ahrs.gyro_bias_rad_s();
        // x, y learnt to 2 % after 60 s (ωn = √0.2 = 0.45 rad/s, ζ = 1.1).
        assert!((b[0] - bias[0]).abs() < 2e-4, "bias x {}", b[0]);
        assert!((b[1] - bias[1]).abs() < 2e-4, "bias y {}", b[1]);
        assert!(tilt_error(ahrs.quat_wxyz(), truth) < 0.05 * DEG);
        // With the bias learnt the tilt holds on the gyro alone.
        let mut blind = ahrs;
        for _ in 0..(10.0 / DT) as usize {
            blind.update(bias, [f32::NAN; 3], DT);
        }
        assert!(tilt_error(blind.quat_wxyz(), truth) < 0.2 * DEG);
    }

    #[test]
    fn the_bias_along_gravity_is_not_observable_and_yaw_drifts() {
        let mut ahrs = Ahrs::default();
        let level = accel_at_rest(IDENTITY);
        for _ in 0..(10.0 / DT) as usize {
            ahrs.update([0.0, 0.0, 0.002], level, DT);
        }
        let yaw = attitude(ahrs.quat_wxyz(), [0.0; 3], level, 9.81).yaw_rad;
        assert!((yaw - 0.02).abs() < 1e-3, "yaw {yaw} rad after 10 s at 2 mrad/s bias");
        assert!(ahrs.gyro_bias_rad_s()[2].abs() < 1e-6);
    }

    #[test]
    fn dynamic_acceleration_is_rejected_and_the_bias_frozen() {
        let mut ahrs = Ahrs::default();
        let level = accel_at_rest(IDENTITY);
        for _ in 0..1000 {
            ahrs.update([0.0; 3], level, DT);
        }
        // A 3 s turn with 1.5 m/s² centripetal (8.7° apparent tilt), then a
        // landing at 3 g: neither moves the attitude nor the bias.
        for _ in 0..1500 {
            ahrs.update([0.0; 3], [0.0, 1.5, 9.81], DT);
            assert!(!ahrs.status().accel_used);
        }
        for _ in 0..50 {
            ahrs.update([0.0; 3], [0.0, 0.0, 3.0 * 9.81], DT);
        }
        assert!(tilt_error(ahrs.quat_wxyz(), IDENTITY) < 1e-5);
        assert!(ahrs.gyro_bias_rad_s().iter().all(|b| b.abs() < 1e-7));
        // A small residual acceleration (0.1 m/s², 0.6°) is accepted.
        ahrs.update([0.0; 3], [0.1, 0.0, 9.81], DT);
        assert!(ahrs.status().accel_used);
    }

    #[test]
    fn the_aid_keeps_a_steady_turn_level_that_tilts_the_unaided_filter() {
        // 30 s of a level circle at 1.5 m/s and 1.5 rad/s (2.25 m/s² to the left,
        // 12.9° of apparent tilt), the gyro reading the yaw rate.
        let (v, w) = (1.5f32, 1.5f32);
        let run = |aid: [f32; 3]| {
            let mut ahrs = Ahrs::settled(AhrsConfig::DEFAULT, IDENTITY);
            let step = axis_angle([0.0, 0.0, 1.0], w * DT);
            let mut truth = IDENTITY;
            let mut worst = 0.0f32;
            for _ in 0..(30.0 / DT) as usize {
                truth = normalised(qmul(truth, step)).unwrap();
                let q = ahrs.update_aided([0.0, 0.0, w], [0.0, v * w, 9.81], aid, DT);
                worst = worst.max(tilt_error(q, truth));
            }
            worst
        };
        let unaided = run([0.0; 3]);
        let aided = run([0.0, v * w, 0.0]);
        assert!(unaided > 5.0 * DEG, "unaided: {}°", unaided / DEG); // 8.3°: the recovery trusts it
        assert!(aided < 0.01 * DEG, "aided: {}°", aided / DEG);
    }

    #[test]
    fn a_large_aid_is_not_learnt_as_gyro_bias() {
        // 2 s of a 3 rad/s turn whose aid misses 0.1 m/s² along the heading (the tyres'
        // lateral creep), then level and still: the miss tilts the estimate while it lasts,
        // but leaves no gyro bias behind that would keep tilting it after the turn.
        let (v, w) = (1.0f32, 3.0f32);
        let mut ahrs = Ahrs::settled(AhrsConfig::DEFAULT, IDENTITY);
        let step = axis_angle([0.0, 0.0, 1.0], w * DT);
        let mut truth = IDENTITY;
        for _ in 0..(2.0 / DT) as usize {
            truth = normalised(qmul(truth, step)).unwrap();
            let world = [0.1f32, v * w, 9.81]; // in the heading frame: the body is level
            ahrs.update_aided([0.0, 0.0, w], world, [0.0, v * w, 0.0], DT);
        }
        let bias = ahrs.gyro_bias_rad_s();
        assert!(norm3(bias) < 1e-6, "learnt {bias:?} rad/s in the turn");
        let after_turn = tilt_error(ahrs.quat_wxyz(), truth);
        for _ in 0..(2.0 / DT) as usize {
            ahrs.update([0.0; 3], [0.0, 0.0, 9.81], DT);
        }
        let settled = tilt_error(ahrs.quat_wxyz(), truth);
        assert!(settled < 0.3 * after_turn, "{}° after the turn, {}° 2 s later", after_turn / DEG, settled / DEG);
    }

    #[test]
    fn a_large_aids_few_per_cent_of_error_tilts_the_estimate_less() {
        // 0.6 s into a 3 rad/s turn at 1 m/s whose aid misses 0.15 m/s² along the heading (s04b:
        // the tyres' creep, 0.88° of tilt signal): with kp falling to kp / 3.25 under the 3 m/s²
        // aid the estimate leans 0.13° (unreduced: 0.35°).
        let (v, w) = (1.0f32, 3.0f32);
        let lean = |cfg: AhrsConfig| {
            let mut ahrs = Ahrs::settled(cfg, IDENTITY);
            let step = axis_angle([0.0, 0.0, 1.0], w * DT);
            let mut truth = IDENTITY;
            for _ in 0..(0.6 / DT) as usize {
                truth = normalised(qmul(truth, step)).unwrap();
                ahrs.update_aided([0.0, 0.0, w], [0.15, v * w, 9.81], [0.0, v * w, 0.0], DT);
            }
            tilt_error(ahrs.quat_wxyz(), truth)
        };
        let reduced = lean(AhrsConfig::DEFAULT);
        let full = lean(AhrsConfig { aid_halving_m_s2: 0.0, ..AhrsConfig::DEFAULT });
        assert!(reduced < 0.2 * DEG, "{}°", reduced / DEG);
        assert!(full > 0.3 * DEG, "{}°", full / DEG);
        // A small aid (a gentle start, 0.3 m/s²) keeps 98 % of the gain.
        let ahrs = Ahrs::default();
        assert!((ahrs.aid_trust(0.3) - 1.0 / 1.0225).abs() < 1e-6 && ahrs.aid_trust(0.0) == 1.0);
    }

    #[test]
    fn the_aid_is_rotated_from_the_heading_frame_into_the_body() {
        // Yawed 120°, nose up 8°, rolled 5°, accelerating at 2 m/s² along the heading and
        // 1 m/s² up: the accelerometer minus the aid is gravity, accepted at once.
        let tilt = qmul(axis_angle([0.0, 1.0, 0.0], -8.0 * DEG), axis_angle([1.0, 0.0, 0.0], 5.0 * DEG));
        let truth = qmul(axis_angle([0.0, 0.0, 1.0], 120.0 * DEG), tilt);
        let aid = [2.0, 0.0, 1.0];
        let (s, c) = (libm::sinf(120.0 * DEG), libm::cosf(120.0 * DEG));
        let world = [c * aid[0], s * aid[0], aid[2] + 9.81];
        // R(q)ᵀ world, through the conjugate rotation of the test's own quaternion product.
        let conj = [truth[0], -truth[1], -truth[2], -truth[3]];
        let r = qmul(qmul(conj, [0.0, world[0], world[1], world[2]]), truth);
        let accel = [r[1], r[2], r[3]];
        let mut ahrs = Ahrs::settled(AhrsConfig::DEFAULT, truth);
        for _ in 0..1000 {
            let q = ahrs.update_aided([0.0; 3], accel, aid, DT);
            assert!(ahrs.status().accel_used);
            assert!(tilt_error(q, truth) < 0.01 * DEG, "{}°", tilt_error(q, truth) / DEG);
        }
        // Without the aid the same sample is 11° off gravity: rejected.
        ahrs.update([0.0; 3], accel, DT);
        assert!(!ahrs.status().accel_used);
        // A non-finite aid counts as none; a body with no heading (x axis vertical) gets none.
        ahrs.update_aided([0.0; 3], accel, [f32::NAN, 0.0, 0.0], DT);
        assert!(!ahrs.status().accel_used);
        assert_eq!(heading_to_body(axis_angle([0.0, 1.0, 0.0], -90.0 * DEG), aid), [0.0; 3]);
    }

    #[test]
    fn a_wrong_estimate_recovers_after_recovery_s() {
        // After warm-up the estimate is knocked 10° off (beyond the 2°
        // rejection): rejected for 10 s, then the accelerometer is trusted.
        let mut ahrs = Ahrs::default();
        let level = accel_at_rest(IDENTITY);
        for _ in 0..1000 {
            ahrs.update([0.0; 3], level, DT);
        }
        let knock = 10.0 * DEG;
        for _ in 0..100 {
            ahrs.update([knock / (100.0 * DT), 0.0, 0.0], level, DT);
        }
        assert!((tilt_error(ahrs.quat_wxyz(), IDENTITY) - knock).abs() < 0.5 * DEG);
        let mut t = 0.0;
        while !ahrs.status().recovering && t < 20.0 {
            ahrs.update([0.0; 3], level, DT);
            t += DT;
        }
        assert!((t - 10.0).abs() < 0.2, "recovery started after {t} s");
        let (t0, err0, bias0) = (t, tilt_error(ahrs.quat_wxyz(), IDENTITY), ahrs.gyro_bias_rad_s());
        while ahrs.status().recovering && t < 40.0 {
            ahrs.update([0.0; 3], level, DT);
            t += DT;
        }
        // No bias learning in the recovery: first order, err0 → 1° (half the
        // rejection angle) takes ln(err0 / 1°) / kp, and the bias estimate is
        // untouched.
        let expected = libm::logf(libm::sinf(err0) / libm::sinf(DEG)) / 1.0;
        assert!(
            (t - t0 - expected).abs() < 0.05,
            "recovered {} s after a {}° error, expected {expected}",
            t - t0,
            err0 / DEG
        );
        assert_eq!(ahrs.gyro_bias_rad_s(), bias0);
        assert!(tilt_error(ahrs.quat_wxyz(), IDENTITY) < 1.0 * DEG);
    }

    #[test]
    fn garbage_inputs_are_ignored() {
        let mut ahrs = Ahrs::default();
        ahrs.update([0.0; 3], [0.0, 0.0, 9.81], DT);
        let q = ahrs.quat_wxyz();
        for (g, a, dt) in [
            ([f32::NAN, 0.0, 0.0], [0.0, 0.0, 9.81], DT),
            ([0.0; 3], [0.0, 0.0, 9.81], f32::NAN),
            ([0.0; 3], [0.0, 0.0, 9.81], -DT),
            ([0.0; 3], [0.0, 0.0, 9.81], 1.0),
            ([f32::INFINITY; 3], [f32::INFINITY; 3], f32::INFINITY),
        ] {
            assert_eq!(ahrs.update(g, a, dt), q);
        }
        assert!(Ahrs::new(AhrsConfig { kp_per_s: f32::NAN, ..AhrsConfig::DEFAULT }).config() == &AhrsConfig::DEFAULT);
        assert_eq!(
            AhrsConfig { recovery_s: -1.0, ..AhrsConfig::DEFAULT }.check(),
            Err(Error::OutOfRange { name: "recovery_s", value: -1.0, min: 0.0, max: 3600.0 })
        );
        assert_eq!(Ahrs::from_quat(AhrsConfig::DEFAULT, [0.0; 4]).quat_wxyz(), IDENTITY);
    }

    fn any_f32() -> impl Strategy<Value = f32> {
        prop_oneof![
            4 => -50.0f32..50.0,
            1 => Just(f32::NAN),
            1 => Just(f32::INFINITY),
            1 => Just(f32::NEG_INFINITY),
            1 => Just(f32::MAX),
            1 => Just(0.0f32),
            1 => proptest::num::f32::ANY,
        ]
    }

    proptest! {
        #[test]
        fn never_nan_always_unit(
            samples in proptest::collection::vec(
                (proptest::array::uniform3(any_f32()), proptest::array::uniform3(any_f32()), any_f32()), 1..200),
            q0 in proptest::array::uniform4(any_f32()),
        ) {
            let mut ahrs = Ahrs::from_quat(AhrsConfig::DEFAULT, q0);
            prop_assert!(unit_norm(ahrs.quat_wxyz()));
            for (g, a, dt) in samples {
                let q = ahrs.update(g, a, dt);
                prop_assert!(unit_norm(q), "{q:?}");
                prop_assert!(ahrs.gyro_bias_rad_s().iter().all(|b| b.abs() <= 0.05));
            }
        }

        #[test]
        fn static_tilt_any_start(roll in -80.0f32..80.0, pitch in -80.0f32..80.0, off in proptest::array::uniform3(-0.5f32..0.5)) {
            // From any first sample the filter locks on a static tilt within 2 s.
            let truth = qmul(axis_angle([0.0, 1.0, 0.0], pitch * DEG), axis_angle([1.0, 0.0, 0.0], roll * DEG));
            let mut ahrs = Ahrs::from_quat(AhrsConfig::DEFAULT, normalised([1.0, off[0], off[1], off[2]]).unwrap());
            let a = accel_at_rest(truth);
            for _ in 0..1000 {
                ahrs.update([0.0; 3], a, DT);
            }
            prop_assert!(tilt_error(ahrs.quat_wxyz(), truth) < 0.5 * DEG);
        }
    }
}
