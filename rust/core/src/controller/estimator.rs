//! State estimation: attitude from the IMU, and the body's forward velocity
//! from wheel odometry fused with the accelerometer by a Kalman filter.

use crate::math::{self, asin, atan2, sincos};

/// Body attitude, Z-Y-X Euler angles of the IMU quaternion, and their rates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Attitude {
    /// Yaw ψ about world z (rad).
    pub yaw_rad: f32,
    /// Seed pitch φ, nose up positive (= −rotation about body y) (rad).
    pub pitch_rad: f32,
    /// Roll about body x, left side up positive (rad).
    pub roll_rad: f32,
    /// ψ̇ (rad/s).
    pub yaw_rate_rad_s: f32,
    /// φ̇ (rad/s).
    pub pitch_rate_rad_s: f32,
    /// Roll rate (rad/s).
    pub roll_rate_rad_s: f32,
    /// Forward acceleration along the heading, gravity removed (m/s²).
    pub accel_forward_m_s2: f32,
    /// Vertical acceleration, gravity removed (m/s²).
    pub accel_up_m_s2: f32,
}

/// Attitude and gravity-free acceleration from one IMU reading.
pub fn attitude(quat_wxyz: [f32; 4], gyro_rad_s: [f32; 3], accel_m_s2: [f32; 3], gravity_m_s2: f32) -> Attitude {
    let [qw, qx, qy, qz] = normalise(quat_wxyz);
    let roll = atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy));
    let pitch_y = asin((2.0 * (qw * qy - qz * qx)).clamp(-1.0, 1.0));
    let yaw = atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
    let [wx, wy, wz] = gyro_rad_s;
    // sincos: one argument reduction for both, bit-identical to sin and cos
    let (sr, cr) = sincos(roll);
    let (sp, cp) = sincos(pitch_y);
    let cp = cp.max(1e-3);
    let tp = sp / cp;
    // Euler-angle rates from body rates (Z-Y-X).
    let pitch_y_rate = wy * cr - wz * sr;
    let roll_rate = wx + (wy * sr + wz * cr) * tp;
    let yaw_rate = (wy * sr + wz * cr) / cp;
    // Specific force to world: a_w = R a_b; remove gravity.
    let [ax, ay, az] = accel_m_s2;
    let r = rotation(qw, qx, qy, qz);
    let aw = [
        r[0][0] * ax + r[0][1] * ay + r[0][2] * az,
        r[1][0] * ax + r[1][1] * ay + r[1][2] * az,
        r[2][0] * ax + r[2][1] * ay + r[2][2] * az - gravity_m_s2,
    ];
    let (sy, cy) = sincos(yaw);
    Attitude {
        yaw_rad: yaw,
        pitch_rad: -pitch_y,
        roll_rad: roll,
        yaw_rate_rad_s: yaw_rate,
        pitch_rate_rad_s: -pitch_y_rate,
        roll_rate_rad_s: roll_rate,
        accel_forward_m_s2: cy * aw[0] + sy * aw[1],
        accel_up_m_s2: aw[2],
    }
}

fn normalise(q: [f32; 4]) -> [f32; 4] {
    let n = math::sqrt(q.iter().map(|v| v * v).sum::<f32>());
    if n > 1e-6 && n.is_finite() {
        q.map(|v| v / n)
    } else {
        [1.0, 0.0, 0.0, 0.0]
    }
}

fn rotation(w: f32, x: f32, y: f32, z: f32) -> [[f32; 3]; 3] {
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// Tuning of [`VelocityEstimator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityEstimatorConfig {
    /// Accelerometer noise as velocity random walk ((m/s)²/s).
    pub process_var: f32,
    /// Wheel-odometry velocity noise ((m/s)²).
    pub measurement_var: f32,
    /// Time constant of the two acceleration filters compared for slip (s).
    pub accel_tau_s: f32,
    /// |wheel acceleration − body acceleration| above this means the wheels slip (m/s²).
    pub slip_accel_m_s2: f32,
    /// The wheels grip again after agreeing with the accelerometer, and with
    /// the estimate within `resync_m_s`, this long (s).
    pub grip_s: f32,
    /// Odometry within this of the estimate counts as agreeing (m/s).
    pub resync_m_s: f32,
    /// After agreeing in acceleration this long the wheels are believed even
    /// if the estimate disagrees: it drifted during a long slip (s).
    pub max_slip_s: f32,
    /// drift2 (#17): with one wheel on the ground and the other in the air, the
    /// odometry is the grounded wheel's alone, carried to the centre with the yaw
    /// rate (false: the mean of both, the airborne one's spin included).
    pub one_wheel_odometry: bool,
    /// sliprun (#17): the speed reference follows the estimate through a slip
    /// ([`SlipFollow`]) only after the reference has sat at the command, slip-free,
    /// this long (s); a slip sooner (bumps, a hard landing's aftermath) only lets it
    /// come toward the command. 0: every slip follows (the old rule, no crossing).
    pub slip_follow_rearm_s: f32,
    /// sliprun (#17): "at the command" for `slip_follow_rearm_s` is within this (m/s).
    pub slip_follow_settled_m_s: f32,
    /// sliprun (#17): a followed slip takes the reference across the command by
    /// at most this (m/s; infinite: as far as the estimate goes, the old rule).
    /// Measured on s12_drop_100_v05 seed 0 (the landing's rebound to −0.9 m/s,
    /// command 0.5): unbounded, the reference follows it and the robot backs into
    /// the platform's face (0.13 s of contact); 0 and 0.3 hold it too hard and the
    /// robot falls back over (pitch −1.16 rad); 0.5-0.8 land it (0.036 s contact).
    pub slip_follow_cross_m_s: f32,
    /// flightodo (#17): a jump's flight takes off at the thrust-start speed plus
    /// the floor's push measured by the wheel torques, and the wheels' point
    /// swings about the ballistic centre of mass (flight_odometry.rs); false:
    /// the thrust-start speed, the hips taken for the centre of mass.
    pub flight_odometry: bool,
}

impl Default for VelocityEstimatorConfig {
    fn default() -> Self {
        VelocityEstimatorConfig {
            process_var: 0.5,
            measurement_var: 0.01,
            accel_tau_s: 0.02,
            slip_accel_m_s2: 4.0,
            grip_s: 0.06,
            resync_m_s: 0.3,
            max_slip_s: 0.8,
            one_wheel_odometry: true,
            slip_follow_rearm_s: 0.5,
            slip_follow_settled_m_s: 0.05,
            slip_follow_cross_m_s: 0.5,
            flight_odometry: true,
        }
    }
}

/// A scalar Kalman filter on the body's forward velocity: predicts with the
/// accelerometer, corrects with wheel odometry (already corrected for leg
/// swing). Slip is told by acceleration, not velocity: a slipping wheel spins
/// up or down much faster than the accelerometer says the body moves. While it
/// slips odometry is ignored and the accelerometer carries the estimate; once
/// the two accelerations agree again for `grip_s` the wheels are trusted again
/// (so a velocity error built up during the slip is corrected, not locked in).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VelocityEstimator {
    /// Estimated forward velocity of the hips (m/s).
    pub v_m_s: f32,
    /// Its variance ((m/s)²).
    pub var: f32,
    /// Wheels slipping.
    pub slip: bool,
    /// Last innovation, odometry − prediction (m/s).
    pub innovation_m_s: f32,
    /// Filtered wheel (odometry) acceleration (m/s²).
    pub wheel_accel_m_s2: f32,
    /// Filtered accelerometer forward acceleration (m/s²).
    pub body_accel_m_s2: f32,
    grip_time_s: f32,
    agree_time_s: f32,
    prev_odometry_m_s: f32,
    primed: bool,
    /// takeoff (#17): the estimate was set, not measured ([`VelocityEstimator::hold`]).
    guessed: bool,
}

impl VelocityEstimator {
    /// One predict/correct step.
    pub fn update(&mut self, cfg: &VelocityEstimatorConfig, accel_m_s2: f32, odometry_m_s: f32, dt_s: f32) -> f32 {
        if !self.primed {
            *self = VelocityEstimator {
                v_m_s: odometry_m_s,
                var: cfg.measurement_var,
                prev_odometry_m_s: odometry_m_s,
                primed: true,
                ..*self
            };
            return self.v_m_s;
        }
        let alpha = dt_s / (cfg.accel_tau_s + dt_s);
        let wheel_accel = (odometry_m_s - self.prev_odometry_m_s) / dt_s;
        self.prev_odometry_m_s = odometry_m_s;
        self.wheel_accel_m_s2 += alpha * (wheel_accel - self.wheel_accel_m_s2);
        self.body_accel_m_s2 += alpha * (accel_m_s2 - self.body_accel_m_s2);
        self.v_m_s += accel_m_s2 * dt_s;
        self.var += cfg.process_var * dt_s;
        let innovation = odometry_m_s - self.v_m_s;
        self.innovation_m_s = innovation;

        // Onset: the accelerations disagree. End: they agree and the wheel
        // speed is back near the estimate (a wheel spinning at a steady
        // overspeed agrees in acceleration only), or they have agreed so long
        // that the estimate is the one that drifted.
        if !((self.wheel_accel_m_s2 - self.body_accel_m_s2).abs() <= cfg.slip_accel_m_s2) {
            self.slip = true;
            self.grip_time_s = 0.0;
            self.agree_time_s = 0.0;
        } else if self.slip {
            self.agree_time_s += dt_s;
            self.grip_time_s = if innovation.abs() <= cfg.resync_m_s { self.grip_time_s + dt_s } else { 0.0 };
            // takeoff (#17): after a flight the estimate is a guess, not a
            // measurement: the wheels are believed as soon as they roll with the body.
            let rolling = self.guessed && self.agree_time_s >= cfg.grip_s;
            self.slip = self.grip_time_s < cfg.grip_s && self.agree_time_s < cfg.max_slip_s && !rolling;
            self.guessed &= self.slip;
        }
        if !self.slip {
            let gain = self.var / (self.var + cfg.measurement_var);
            self.v_m_s += gain * innovation;
            self.var *= 1.0 - gain;
        }
        self.v_m_s
    }

    /// takeoff (#17): one period of a jump's flight, whose speed is known
    /// (`v_m_s`, the take-off's: the thrust pushes vertically) while the wheels
    /// say nothing and the accelerometer, integrated through the thrust and the
    /// legs' extension stop (±100 m/s² for a few periods, partly along the
    /// heading on a robot whose IMU sits 2° off), ends the thrust 0.1-0.45 m/s off.
    /// Coasting on that, slip held the error through the flight, and on the
    /// ground again the odometry (0.3 m/s away) was refused for `max_slip_s`
    /// while the robot ran off at 0.3 m/s unseen (0.25 m per jump). The
    /// estimate is set to `v_m_s` and, back on the ground, goes back to the
    /// wheels once they roll with the body for `grip_s` (see `update`).
    pub fn hold(&mut self, cfg: &VelocityEstimatorConfig, v_m_s: f32, dt_s: f32) -> f32 {
        if v_m_s.is_finite() {
            self.v_m_s = v_m_s;
            self.prev_odometry_m_s = v_m_s;
        }
        self.var += cfg.process_var * dt_s;
        self.slip = true;
        self.guessed = true;
        self.grip_time_s = 0.0;
        self.agree_time_s = 0.0;
        self.innovation_m_s = 0.0;
        self.v_m_s
    }
}

/// sliprun (#17): where the edge machine has the robot, for [`SlipFollow`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlipPlace {
    /// On settled ground (EdgeState::Ground).
    Ground,
    /// On the ground after an edge's flight, not yet settled (EdgeState::Landed).
    Landed,
    /// An edge's push, tuck, brace or fall.
    Air,
}

/// sliprun (#17): the speed reference through a slip. While the wheels slip the
/// old rule set the reference to the estimate ("ask for no more speed change than
/// the body is making"): a push's slip (one, 60-70 ms) then lets the body give way
/// (s08a: 0.8 m), but on a bump field the slips come every 0.1-0.5 s and each one
/// reset the reference to the speed the bumps had pushed the body to, before the
/// ramp had brought it back: a 0.5 m/s command ratcheted up to 2.05 m/s (s07b,
/// default campaign robot 37); and after a hard landing (s12_drop_100_v05 seed 0)
/// the reference followed the body's rebound from 1.6 m/s through the command to
/// −0.9 m/s for 0.6 s, into the platform's face. Now a slip
/// - when the reference has sat at the command, slip-free, `slip_follow_rearm_s`
///   ("armed"): follows the estimate on the side of the command it went to at the
///   slip's onset, across the command by `slip_follow_cross_m_s` at most;
/// - otherwise: the reference ramps to the command as without slip, and takes the
///   estimate only where that is nearer the command or the body is slower than
///   the command (less asked of the wheels: held at the command 0.1 m/s above a
///   slower body, campaign robot 13 leaned into a bump and fell over it);
/// - that begins off the settled ground (`place` not Ground: an edge's push, tuck,
///   brace, fall or the landing after them): follows the estimate as before while
///   in the air; from the landing (`SlipPlace::Landed`) on, as an armed one (the side is where
///   the body goes after touchdown, the crossing bounded).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlipFollow {
    /// A slip now may follow the estimate away from the command.
    pub armed: bool,
    /// The slip under way follows (the armed kind).
    following: bool,
    /// Side of the command the followed slip went to (+1/−1; 0: not yet away).
    side: f32,
    settled_s: f32,
    was_slip: bool,
}

impl SlipFollow {
    /// One period: `refs` = (the reference from the last period, its ramp to the
    /// command, the governed command) (m/s), the estimate; `place`: where the edge
    /// machine has the robot. Returns the reference (m/s).
    pub fn update(
        &mut self,
        cfg: &VelocityEstimatorConfig,
        slip: bool,
        place: SlipPlace,
        refs: (f32, f32, f32),
        v_est_m_s: f32,
        dt_s: f32,
    ) -> f32 {
        let (v_ref_m_s, ramped_m_s, v_cmd_m_s) = refs;
        let (ground, landed) = (place == SlipPlace::Ground, place == SlipPlace::Landed);
        let onset = slip && !self.was_slip;
        self.was_slip = slip;
        if !slip {
            self.following = false;
            self.side = 0.0;
            let settled = (ramped_m_s - v_cmd_m_s).abs() <= cfg.slip_follow_settled_m_s;
            self.settled_s = if settled { self.settled_s + dt_s } else { 0.0 };
            self.armed |= self.settled_s >= cfg.slip_follow_rearm_s;
            return ramped_m_s;
        }
        self.settled_s = 0.0;
        if onset {
            // Off the ground (an edge's flight) the slip follows as before.
            self.following = self.armed || !ground || cfg.slip_follow_rearm_s <= 0.0;
            self.armed = false;
            self.side = if self.following { 0.0 } else { sign(v_ref_m_s - v_cmd_m_s) };
        }
        if !v_est_m_s.is_finite() {
            return ramped_m_s;
        }
        let away = v_est_m_s - v_cmd_m_s;
        if self.following {
            // The side is the one the body goes to once on the ground (in an
            // edge's flight the estimate swings through the command and back).
            if self.side == 0.0 && (ground || landed) {
                self.side = sign(away);
            }
            if self.side == 0.0 {
                return v_est_m_s;
            }
            // On that side of the command, across it by `slip_follow_cross_m_s` at most.
            return v_cmd_m_s + self.side * (self.side * away).max(-cfg.slip_follow_cross_m_s.max(0.0));
        }
        // Toward the command only: the estimate where it lies between the ramp and the command.
        let ramp_away = ramped_m_s - v_cmd_m_s;
        // (and the estimate where the body is slower than the command: less asked of the wheels)
        let slower = v_est_m_s * v_cmd_m_s >= 0.0 && v_est_m_s.abs() < v_cmd_m_s.abs();
        if slower || (away * ramp_away > 0.0 && away.abs() < ramp_away.abs()) {
            v_est_m_s
        } else {
            ramped_m_s
        }
    }

    /// Armed: the first slip follows.
    pub fn new() -> Self {
        SlipFollow { armed: true, ..SlipFollow::default() }
    }

    /// Forgets the state (a new stand-up): the first slip follows.
    pub fn reset(&mut self) {
        *self = SlipFollow::new();
    }
}

fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Tuning of [`TravelBias`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TravelBiasConfig {
    /// Integral gain on the steady speed error (1/s): the bias follows an
    /// unmodelled offset with this rate (0: off, the mutants' and studies' knob).
    pub ki_per_s: f32,
    /// Driving is a speed reference at least this fast (m/s); below it the bias
    /// learns only at rest, with `rest_ki_per_s` and `rest_creep_m_s`.
    pub min_speed_m_s: f32,
    /// Learns only while the speed reference changes slower than this (m/s²),
    /// and from `settle_s` after it last did: a ramp's tracking lag and the
    /// catching-up after it are the law's transient, not an offset (learnt,
    /// they wound the bias up into a 7 % overshoot after each ramp).
    pub steady_accel_m_s2: f32,
    /// See `steady_accel_m_s2` (s).
    pub settle_s: f32,
    /// |bias| bound (m/s).
    pub limit_m_s: f32,
    /// At rest (v_ref exactly 0, from `settle_s` after it got there) the bias
    /// integrates the speed error with this gain instead (1/s; 0: off). Standing,
    /// a CoM offset or a payload is balanced by a leg tilt that the law otherwise
    /// gets only from a steady position error (0.06-0.2 m on the campaign's
    /// robots), so the robot rolled that far and was still creeping after 1 s
    /// (s02's drift, median 0.05 m). Learnt here, the offset lands on the bias.
    pub rest_ki_per_s: f32,
    /// ... and only while |v − v_ref| is below this (m/s): a CoM offset makes the
    /// robot creep (≤ ~0.2 m/s while it settles), a push makes it run (10 N for
    /// 3 s: ~0.5 m/s, s08b), and against a push the lean is the answer, not a
    /// bias (learnt, it tipped s08b's body 2.7° instead of 1.8°).
    pub rest_creep_m_s: f32,
    /// creep (#17): ... but up to this creep speed (m/s) while the robot settles after
    /// the stand-up (standing still, within the pitch trim's settling window,
    /// `TrimSettleConfig`): from the keyframe a robot with its CoM 2-3 cm off the
    /// model's rolls to its balance at up to 0.32 m/s (s02, default-campaign robots
    /// 37, 152), which the 0.2 m/s gate refused until it slowed down, 1.1 s in and
    /// 0.25 m away: it still rolled 3-6 cm after s02's first second. A push's run is
    /// no offset, but an offset is there from the start: only in the settling window
    /// is the gate wide (raised everywhere, to 0.3, it broke the stand-up tests), and
    /// only while the robot rolls away from its hold point (the caller's `settling`):
    /// an offset's creep does, the law's own way back does not (after a stand-up from
    /// lying, the 0.27 m/s roll back to where the rise began, learnt, left campaign
    /// robots 12 and 35 unbalanced for 2.9 and 3.9 s).
    pub settle_creep_m_s: f32,
}

impl Default for TravelBiasConfig {
    fn default() -> Self {
        TravelBiasConfig {
            ki_per_s: 2.0,
            min_speed_m_s: 0.2,
            steady_accel_m_s2: 0.3,
            settle_s: 0.4,
            limit_m_s: 0.5,
            rest_ki_per_s: 1.0,
            rest_creep_m_s: 0.2,
            settle_creep_m_s: 0.4,
        }
    }
}

/// The speed loop's integral: a steady speed bias (m/s) added to the balance
/// law's speed error. A robot whose centre of mass is not where the gains
/// assume (CoM offset, payload, mass error, hip friction) balances only with a
/// steady offset in some LQR state; the pitch trim pins the pitch error to 0,
/// so without this the offset lands on the speed (driving: 5–25 % of the
/// command on the campaign's robots). Integrating the speed error while
/// driving moves it onto this bias instead, the offset's estimate in the speed
/// loop's units, which it keeps when the robot stops. Standing, the offset would
/// land on the position (the robot rolls until the position error balances it):
/// integrating the slow creep at rest moves it onto the bias too.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TravelBias {
    /// The bias (m/s): positive reads as "faster than the reference".
    pub bias_m_s: f32,
    prev_v_ref_m_s: f32,
    steady_s: f32,
    was_driving: bool,
}

impl TravelBias {
    /// One period: `v_err_m_s` = v − v_ref; `learn` false (in the air,
    /// slipping, jumping) holds the bias.
    /// `settling`: standing still in the settling window after the stand-up, rolling
    /// away from the hold point.
    pub fn update(
        &mut self,
        cfg: &TravelBiasConfig,
        v_err_m_s: f32,
        v_ref_m_s: f32,
        learn: bool,
        settling: bool,
        dt_s: f32,
    ) -> f32 {
        let ref_accel = (v_ref_m_s - self.prev_v_ref_m_s) / dt_s;
        self.prev_v_ref_m_s = v_ref_m_s;
        let driving = v_ref_m_s.abs() >= cfg.min_speed_m_s;
        // Rest is a reference exactly at 0: a ramp down through the low speeds is neither.
        let steady = ref_accel.abs() <= cfg.steady_accel_m_s2 && (driving || v_ref_m_s == 0.0);
        // A switch between driving and rest restarts the settling time.
        let same_kind = driving == self.was_driving;
        self.was_driving = driving;
        self.steady_s = if steady && same_kind { (self.steady_s + dt_s).min(cfg.settle_s) } else { 0.0 };
        // creep (#17): settling after the stand-up the creep may be faster (`settle_creep_m_s`)
        let creep = if settling { cfg.settle_creep_m_s } else { cfg.rest_creep_m_s };
        let ki = if driving {
            cfg.ki_per_s
        } else if v_err_m_s.abs() <= creep {
            cfg.rest_ki_per_s
        } else {
            0.0
        };
        if learn && self.steady_s >= cfg.settle_s && v_err_m_s.is_finite() {
            let limit = cfg.limit_m_s.max(0.0);
            self.bias_m_s = (self.bias_m_s + ki * v_err_m_s * dt_s).clamp(-limit, limit);
        }
        self.bias_m_s
    }

    /// Forgets the bias (a new stand-up).
    pub fn reset(&mut self) {
        *self = TravelBias::default();
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn level_and_still_reads_zero() {
        let a = attitude([1.0, 0.0, 0.0, 0.0], [0.0; 3], [0.0, 0.0, 9.81], 9.81);
        assert_eq!((a.pitch_rad, a.roll_rad, a.yaw_rad), (0.0, 0.0, 0.0));
        assert!(a.accel_forward_m_s2.abs() < 1e-6 && a.accel_up_m_s2.abs() < 1e-6);
    }

    #[test]
    fn nose_up_is_positive_seed_pitch() {
        // Rotation of −0.3 rad about +y (nose up by 0.3 rad).
        let h = -0.15f32;
        let q = [libm::cosf(h), 0.0, libm::sinf(h), 0.0];
        let a = attitude(q, [0.0, -0.5, 0.0], [0.0; 3], 0.0);
        assert!((a.pitch_rad - 0.3).abs() < 1e-5, "{}", a.pitch_rad);
        assert!((a.pitch_rate_rad_s - 0.5).abs() < 1e-5);
    }

    #[test]
    fn kalman_tracks_odometry_and_flags_slip() {
        let cfg = VelocityEstimatorConfig::default();
        let mut kf = VelocityEstimator::default();
        for _ in 0..500 {
            kf.update(&cfg, 0.0, 1.0, 0.002);
        }
        assert!((kf.v_m_s - 1.0).abs() < 1e-3 && !kf.slip);
        // Wheels spin up at 50 m/s² while the accelerometer says the body does not accelerate.
        let mut odo = 1.0;
        for _ in 0..40 {
            odo += 50.0 * 0.002;
            kf.update(&cfg, 0.0, odo, 0.002);
        }
        assert!(kf.slip);
        assert!((kf.v_m_s - 1.0).abs() < 0.3, "estimate followed the slipping wheels: {}", kf.v_m_s);
        // Spinning at a steady overspeed: the accelerations agree, the speeds do not.
        for _ in 0..100 {
            kf.update(&cfg, 0.0, odo, 0.002);
        }
        assert!(kf.slip, "a steadily spinning wheel is still slipping");
        // The wheels grip again at 1.2 m/s (the body did speed up a little, unseen):
        // the estimate must come back to the wheels rather than stay off.
        for _ in 0..500 {
            kf.update(&cfg, 0.0, 1.2, 0.002);
        }
        assert!(!kf.slip);
        assert!((kf.v_m_s - 1.2).abs() < 0.01, "{}", kf.v_m_s);
    }

    #[test]
    fn after_a_flight_the_estimate_goes_back_to_the_wheels_at_once() {
        // takeoff (#17): a flight held at the take-off speed (0), landing into a 0.35 m/s
        // run-out the flight could not know of: the wheels (more than `resync_m_s` away)
        // are believed as soon as they roll with the body, not after `max_slip_s`.
        let cfg = VelocityEstimatorConfig::default();
        let dt = 0.002;
        let mut kf = VelocityEstimator::default();
        for _ in 0..250 {
            kf.update(&cfg, 0.0, 0.0, dt);
        }
        for _ in 0..200 {
            assert_eq!(kf.hold(&cfg, 0.0, dt), 0.0);
        }
        assert!(kf.slip, "in the air the wheels are not believed");
        let landed = 0.35;
        assert!(landed > cfg.resync_m_s);
        let mut t = 0.0;
        while (kf.v_m_s - landed).abs() > 0.02 {
            kf.update(&cfg, 0.0, landed, dt);
            t += dt;
            assert!(t < 0.2, "still {:.3} m/s after {t:.2} s on the ground (slip {})", kf.v_m_s, kf.slip);
        }
        // ... and a slip on the ground after that is told as before
        let mut odo = landed;
        for _ in 0..40 {
            odo += 50.0 * dt;
            kf.update(&cfg, 0.0, odo, dt);
        }
        assert!(kf.slip);
        for _ in 0..100 {
            kf.update(&cfg, 0.0, odo, dt);
        }
        assert!(kf.slip, "a steadily spinning wheel is still slipping");
    }

    /// The old rule (the reference is the estimate while slipping), for comparison.
    fn old_rule(slip: bool, ramped: f32, v_est: f32) -> f32 {
        if slip {
            v_est
        } else {
            ramped
        }
    }

    /// sliprun (#17): `n` periods of the speed reference with `slip(t)` and `v_est(t)`;
    /// returns the references (new rule, old rule).
    fn run_follow(n: usize, cmd: f32, slip: impl Fn(f32) -> bool, v_est: impl Fn(f32) -> f32) -> (Vec<f32>, Vec<f32>) {
        run_follow_with(&VelocityEstimatorConfig::default(), n, cmd, slip, v_est)
    }

    fn run_follow_with(
        cfg: &VelocityEstimatorConfig,
        n: usize,
        cmd: f32,
        slip: impl Fn(f32) -> bool,
        v_est: impl Fn(f32) -> f32,
    ) -> (Vec<f32>, Vec<f32>) {
        let cfg = *cfg;
        let (dt, accel) = (0.002, 2.5);
        let mut f = SlipFollow::new();
        let (mut v_new, mut v_old) = (cmd, cmd);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for i in 0..n {
            let t = i as f32 * dt;
            let (s, v) = (slip(t), v_est(t));
            let r = crate::controller::filters::ramp(v_new, cmd, accel, dt);
            v_new = f.update(&cfg, s, SlipPlace::Ground, (v_new, r, cmd), v, dt);
            v_old = old_rule(s, crate::controller::filters::ramp(v_old, cmd, accel, dt), v);
            a.push(v_new);
            b.push(v_old);
        }
        (a, b)
    }

    #[test]
    fn slip_follow_gives_way_to_a_push_once() {
        // s08a: at rest, one 70 ms slip while a push takes the body to 1 m/s: the
        // reference follows (the body gives way), then ramps back.
        let (new, old) = run_follow(1000, 0.0, |t| (0.5..0.57).contains(&t), |t| if t < 0.5 { 0.0 } else { 1.0 });
        assert!((new[284] - 1.0).abs() < 1e-6, "followed the push: {}", new[284]);
        assert_eq!(new, old, "a single slip after a calm period is the old rule");
    }

    #[test]
    fn slip_follow_does_not_ratchet_on_recurring_slips() {
        // s07b robot 37: command 0.5 m/s, slips of 60 ms every 0.2 s while the bumps
        // push the body to 1 m/s: the old rule set the reference to 1 m/s at every
        // slip; now only the first follows, the rest let the ramp bring it back.
        let slip = |t: f32| t >= 0.5 && (t - 0.5) % 0.2 < 0.06;
        let (new, old) = run_follow(1500, 0.5, slip, |t| if t < 0.5 { 0.5 } else { 1.0 });
        let late = |v: &[f32]| v[600..].iter().copied().fold(f32::MIN, f32::max);
        assert!(late(&old) > 0.99, "the old rule ratchets: {}", late(&old));
        assert!(late(&new) < 0.75, "reference still pulled away from the command: {}", late(&new));
        assert!((new[1499] - 0.5).abs() < 1e-6, "back at the command: {}", new[1499]);
    }

    #[test]
    fn slip_follow_crosses_the_command_by_a_bounded_amount() {
        // s12_drop_100_v05 seed 0: a hard landing at 1.6 m/s (command 0.5) and a
        // rebound to −0.9 m/s under one long slip: the old rule followed it back into
        // the platform's face; now the reference stops `slip_follow_cross_m_s` past
        // the command (and with it infinite the old rule is back).
        let cfg = VelocityEstimatorConfig::default();
        let v = |t: f32| 1.6 - 2.5 * (t * 10.0).min(1.0);
        let min = |r: &[f32]| r.iter().copied().fold(f32::MAX, f32::min);
        let (new, old) = run_follow(300, 0.5, |_| true, v);
        assert!(min(&old) < -0.8);
        assert!((min(&new) - (0.5 - cfg.slip_follow_cross_m_s)).abs() < 1e-6, "crossed too far: {}", min(&new));
        let free = VelocityEstimatorConfig { slip_follow_cross_m_s: f32::INFINITY, ..cfg };
        let (unbounded, _) = run_follow_with(&free, 300, 0.5, |_| true, v);
        assert_eq!(unbounded, old);
    }

    #[test]
    fn slip_follow_follows_an_edge_flight() {
        // An edge's roll-off: a slip that begins off the ground follows the estimate
        // wherever it swings (through the command and back) until touchdown.
        let cfg = VelocityEstimatorConfig::default();
        let mut f = SlipFollow::new();
        // a recent slip on the ground disarms it
        f.update(&cfg, true, SlipPlace::Ground, (0.5, 0.5, 0.5), 0.8, 0.002);
        f.update(&cfg, false, SlipPlace::Ground, (0.8, 0.79, 0.5), 0.8, 0.002);
        for v in [0.27, 0.93, 1.7, 0.2] {
            assert_eq!(f.update(&cfg, true, SlipPlace::Air, (0.5, 0.5, 0.5), v, 0.002), v);
        }
    }

    #[test]
    fn travel_bias_learns_a_steady_offset_and_not_a_ramp() {
        let cfg = TravelBiasConfig::default();
        let dt = 0.002;
        // A plant whose speed settles at the reference minus the bias plus an
        // unmodelled offset of 0.2 m/s (what a CoM offset does to the law).
        let mut tb = TravelBias::default();
        let mut v = 0.0f32;
        for _ in 0..2500 {
            let b = tb.update(&cfg, v - 1.0, 1.0, true, false, dt);
            v += (1.0 + 0.2 - b - v) * dt / 0.2;
        }
        assert!((v - 1.0).abs() < 0.01, "steady speed {v}");
        // Standing (a push held against), a ramp of the reference, or held: nothing is learnt.
        let mut still = TravelBias::default();
        let mut ramp = TravelBias::default();
        let mut held = TravelBias::default();
        for k in 1..500 {
            still.update(&cfg, 0.3, 0.0, true, false, dt);
            ramp.update(&cfg, -0.3, 2.5 * dt * k as f32, true, false, dt);
            held.update(&cfg, 0.3, 1.0, false, false, dt);
        }
        assert_eq!((still.bias_m_s, ramp.bias_m_s, held.bias_m_s), (0.0, 0.0, 0.0));
    }

    #[test]
    fn travel_bias_takes_a_standing_offset_over_from_the_position() {
        // Standing: a law whose position term holds an unmodelled offset (what a CoM
        // offset asks of it, in metres of position error) together with the bias; the
        // robot creeps until x + b equals it. Learning the creep, it stops closer.
        let cfg = TravelBiasConfig::default();
        let dt = 0.002;
        let settle = |cfg: &TravelBiasConfig| {
            let (mut tb, mut x) = (TravelBias::default(), 0.0f32);
            let mut v = 0.0f32;
            for _ in 0..5000 {
                let b = tb.update(cfg, v, 0.0, true, false, dt);
                // creeps toward that equilibrium at ≤ 0.1 m/s (1/s per metre left)
                v = (0.15 - x - b).clamp(-0.1, 0.1);
                x += v * dt;
            }
            x
        };
        let (learnt, without) = (settle(&cfg), settle(&TravelBiasConfig { rest_ki_per_s: 0.0, ..cfg }));
        assert!((without - 0.15).abs() < 1e-3, "{without}");
        assert!(learnt < 0.75 * without, "standing offset not taken over: {learnt} m vs {without} m");
        // A push makes the robot run, not creep: nothing is learnt from it.
        let mut pushed = TravelBias::default();
        for _ in 0..1000 {
            pushed.update(&cfg, 0.5, 0.0, true, false, dt);
        }
        assert_eq!(pushed.bias_m_s, 0.0);
    }

    #[test]
    fn travel_bias_learns_the_take_over_creep_while_settling() {
        // creep (#17): from the keyframe an offset robot rolls to its balance at up to
        // 0.32 m/s. Settling after the stand-up that creep is learnt; later, at rest,
        // the same speed is a push's run and is not.
        let cfg = TravelBiasConfig::default();
        let dt = 0.002;
        let creep = 0.3;
        assert!(creep > cfg.rest_creep_m_s && creep <= cfg.settle_creep_m_s);
        let (mut settling, mut later) = (TravelBias::default(), TravelBias::default());
        for _ in 0..500 {
            settling.update(&cfg, creep, 0.0, true, true, dt);
            later.update(&cfg, creep, 0.0, true, false, dt);
        }
        let learnt = cfg.rest_ki_per_s * creep * (1.0 - cfg.settle_s);
        assert!((settling.bias_m_s - learnt).abs() < 0.01, "settling: {} m/s, expected {learnt}", settling.bias_m_s);
        assert_eq!(later.bias_m_s, 0.0);
    }
}
