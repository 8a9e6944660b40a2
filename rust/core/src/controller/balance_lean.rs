//! startroll (#17): the leg lean a robot balances at, learnt as a reference for the
//! LQR's leg-angle state.
//!
//! A robot whose centre of mass is off the model's (payload, CoM error) balances only
//! with its wheels under that centre: the legs lean by θ_eq. The LQR regulates θ to 0,
//! so at rest the lean is held by a steady position error instead,
//! x_err = −θ_eq·K_θ/K_x (K_θ/K_x ≈ 1.9 m/rad): campaign robot 90 (0.62 kg payload at
//! −0.126 m) stood 0.30 m from its hold point at θ 11°. Every jump's thrust drops the
//! travel terms and the landing rolls that offset up again (0.02-0.06 m per jump), and
//! from the keyframe the robot rolls until its position error has grown to it.
//!
//! Two ways the lean is learnt, both into `lean_rad`, the reference of the θ term:
//! - settling after the stand-up at rest (the pitch trim's window, `TrimSettleConfig`):
//!   the lean follows its quasi-static estimate from the legs' angle and the body's
//!   acceleration (`static_offset_m`), which reads the offset within 0.1 s of the roll's
//!   start, and the hold point follows the robot (it stops where it found its balance);
//! - at rest, standing still, the position error's share of the balance is moved onto
//!   the lean at `transfer_per_s` without a torque step: the hold point moves by s and
//!   the lean by −s·K_x/K_θ, the wheel torque unchanged (the hip torque row has nearly
//!   the same ratio; the pitch trim takes the rest).

use crate::math;

/// The lean's learning (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalanceLeanConfig {
    /// Settling after the stand-up: the time constant (s) the lean follows its quasi-static
    /// estimate with (`static_offset_m`; 0: off).
    pub settle_tau_s: f32,
    /// At rest: the fraction of the position error moved onto the lean per second (1/s; 0: off).
    pub transfer_per_s: f32,
    /// ... and while settling, moving or not, the hold point follows the robot at this rate
    /// (1/s): it stops where it found its balance instead of rolling back to where it was
    /// enabled (s02 judges its drift from 1 s on).
    pub settle_follow_per_s: f32,
    /// ... only while the robot is this still (m/s): a push's run and its way back are no offset.
    pub still_m_s: f32,
    /// |lean| bound (rad).
    pub limit_rad: f32,
    /// The settling learns from this long after the stand-up (s): sooner than the pitch
    /// trim's (`TrimSettleConfig::start_s`), as the roll it shortens begins at once.
    pub settle_start_s: f32,
    /// ... until this long after it (s), standing still all the while (the first command to
    /// do anything else ends it; a slip only pauses it).
    pub settle_end_s: f32,
    /// The estimate is read only while the body's pitch rate is below this (rad/s): a robot
    /// rocking (6 ms of latency: ±1 N·m of wheel torque at 20 Hz) is no quasi-static pose.
    pub quiet_pitch_rate_rad_s: f32,
    /// A lean is taken up only once its estimate exceeds this (m; 1° at 0.18 m), and the rest's
    /// transfer runs only on a robot that took one up: the reference robot (0.5 mm from the
    /// keyframe's take-over) stays the tuned one to the bit (the 0.5 m/s edge drives, s12_*_v05,
    /// are that sensitive: a 0.5 mm lean turned seed 0 of the 0.3 m drop into a fall).
    pub deadband_m: f32,
}

impl BalanceLeanConfig {
    /// The shipped tuning (see `ControllerConfig::default`).
    pub const DEFAULT: BalanceLeanConfig = BalanceLeanConfig {
        settle_tau_s: 0.08,
        transfer_per_s: 1.0,
        settle_follow_per_s: 4.0,
        still_m_s: 0.05,
        limit_rad: 0.35,
        settle_start_s: 0.05,
        settle_end_s: 1.5,
        quiet_pitch_rate_rad_s: 0.15,
        deadband_m: 0.003,
    };
}

impl Default for BalanceLeanConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// When the lean may learn this period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeanPhase {
    /// A command to do anything but stand still (drive, turn, jump): ends the settling.
    Commanded,
    /// Standing still but not learning (in the air, slipping, not balancing, a jump's way home).
    Hold,
    /// Standing still, learning: settling in its window after the stand-up, at rest after it.
    Rest,
}

/// The learnt lean, kept as the wheel's horizontal offset from the hips (m, positive as
/// L0·sin θ): the centre of mass it balances stays where it is when the legs change length
/// (a jump's crouch: 0.18 -> 0.13 m needs 1.4x the angle), so the angle follows the length.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BalanceLean {
    /// The offset (m).
    pub offset_m: f32,
    /// Time learning standing still since the stand-up (s; infinite once anything else was asked).
    rest_s: f32,
    /// The settling's estimate (m), taken up as the offset beyond `deadband_m`.
    estimate_m: f32,
    /// s01lean (#17): after a rise from lying (`after_rise`): no settling, the rest's transfer
    /// runs on a lean of 0 too.
    after_rise: bool,
}

/// What the lean's quasi-static estimate reads (see `static_offset_m`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LeanInput {
    /// The legs' mean angle θ (rad) and length (m).
    pub theta_rad: f32,
    /// The body's pitch rate (rad/s).
    pub pitch_rate_rad_s: f32,
    /// See `theta_rad` (m).
    pub l0_m: f32,
    /// The body's forward acceleration (m/s², IMU).
    pub accel_m_s2: f32,
    /// x − x_ref (m) and the speed estimate (m/s).
    pub x_err_m: f32,
    /// See `x_err_m` (m/s).
    pub v_m_s: f32,
}

/// The wheels' offset from the hips (m) at which the robot would balance standing, from one
/// quasi-static moment: a robot that holds its pose while it accelerates at a has its centre of
/// mass a·h/g (h: its height over the ground) from over the wheels, toward the acceleration
/// (the cart-pole's steady lean). Its legs at θ put the wheels L0·sin θ from the hips; the body
/// and half the legs move with the hips (the share `m_b + m_l/2` of the mass M), so standing
/// needs the wheels (M/(m_b + m_l/2))·a·h/g further: with h ≈ r + L0·(m_b + m_l/2)/M that is
/// (L0 + r·M/(m_b + m_l/2))·a/g. Robot 90 0.1 s after enable (θ 0.9°, a −1.05 m/s²): 0.029 m;
/// it balanced at 0.034 m (θ 11°). At rest it is the lean itself.
pub fn static_offset_m(robot: &crate::robot::RobotParams, inp: &LeanInput) -> f32 {
    let moving = robot.body_mass_kg + 0.5 * 2.0 * robot.leg_mass_kg;
    let share = if moving > 0.0 { robot.total_mass_kg / moving } else { 1.0 };
    let lever_m = inp.l0_m + robot.wheel_radius_m * share;
    inp.l0_m * math::sin(inp.theta_rad) - lever_m * inp.accel_m_s2 / robot.gravity_m_s2.max(1.0)
}

impl BalanceLean {
    /// The leg angle (rad) the θ term holds at leg length `l0_m` (m).
    pub fn theta_rad(&self, l0_m: f32) -> f32 {
        if !(l0_m > 1e-3) || !self.offset_m.is_finite() {
            return 0.0;
        }
        math::asin((self.offset_m / l0_m).clamp(-0.6, 0.6))
    }

    /// One period (`k_theta`, `k_x`: the wheel row's θ and x gains at the present length).
    /// Returns the hold point's shift (m) to add to x_ref.
    pub fn update(
        &mut self,
        cfg: &BalanceLeanConfig,
        robot: &crate::robot::RobotParams,
        phase: LeanPhase,
        inp: &LeanInput,
        (k_theta, k_x): (f32, f32),
        dt_s: f32,
    ) -> f32 {
        let LeanInput { l0_m, x_err_m, v_m_s, .. } = *inp;
        // the window's clock runs while the lean learns (a stand-up from lying, a slip: paused)
        self.rest_s = match phase {
            LeanPhase::Commanded => f32::INFINITY,
            LeanPhase::Hold => self.rest_s,
            LeanPhase::Rest => self.rest_s + dt_s,
        };
        let settling = self.rest_s >= cfg.settle_start_s && self.rest_s < cfg.settle_end_s;
        let ok = x_err_m.is_finite() && v_m_s.is_finite() && l0_m > 1e-3 && k_theta.abs() > 1e-3 && k_x.is_finite();
        if !ok {
            return 0.0;
        }
        let theta = self.theta_rad(l0_m);
        // d(offset)/dθ at the present lean
        let per_rad = l0_m * math::cos(theta);
        let limit = l0_m * math::sin(cfg.limit_rad.clamp(0.0, 0.6));
        match phase {
            LeanPhase::Commanded | LeanPhase::Hold => 0.0,
            LeanPhase::Rest if settling => {
                let target = static_offset_m(robot, inp);
                let quiet = inp.pitch_rate_rad_s.abs() < cfg.quiet_pitch_rate_rad_s;
                if quiet && target.is_finite() && cfg.settle_tau_s > 0.0 {
                    let a = (dt_s / cfg.settle_tau_s).clamp(0.0, 1.0);
                    self.estimate_m = (self.estimate_m + a * (target - self.estimate_m)).clamp(-limit, limit);
                }
                if self.offset_m == 0.0 && self.estimate_m.abs() <= cfg.deadband_m {
                    return 0.0;
                }
                self.offset_m = self.estimate_m;
                cfg.settle_follow_per_s * x_err_m * dt_s
            }
            LeanPhase::Rest if v_m_s.abs() <= cfg.still_m_s && (self.offset_m != 0.0 || self.after_rise) => {
                self.transfer(cfg.transfer_per_s * x_err_m * dt_s, per_rad * k_x / k_theta, limit)
            }
            LeanPhase::Rest => 0.0,
        }
    }

    /// Moves `shift_m` of the position error onto the offset (`per_m`: offset per metre of
    /// hold point at the same wheel torque); returns the hold point's shift (0 beyond `limit_m`).
    fn transfer(&mut self, shift_m: f32, per_m: f32, limit_m: f32) -> f32 {
        let offset = self.offset_m - shift_m * per_m;
        if !(offset.abs() <= limit_m) {
            return 0.0;
        }
        self.offset_m = offset;
        shift_m
    }

    /// A lean past its settling window (tests).
    #[cfg(test)]
    fn settled() -> Self {
        BalanceLean { offset_m: 1e-4, rest_s: f32::INFINITY, estimate_m: 0.0, after_rise: false }
    }

    /// Forgets the lean (a new stand-up).
    pub fn reset(&mut self) {
        *self = BalanceLean::default();
    }

    /// s01lean (#17): the stand-up is a rise from lying. The settling is for a robot enabled
    /// standing, at its hold point: its roll has not begun and the estimate reads its lean at once.
    /// A robot rising from lying reaches Balance still driving its rise's travel back to the hold
    /// point (robot 16: 0.96 m rolled back, 0.2-0.3 m/s) and comes to rest with its lean held by
    /// the position error (robot 15: 0.28 m past it). Settling then, the lean stepped to the
    /// estimate (robot 96: -20 mm in 0.2 s at 0.4 m/s, 1.27 deg past upright) and the hold point
    /// followed at `settle_follow_per_s` (robot 16: the law's error, clamped at 0.4 m, swept to 0
    /// in ~0.25 s, 24 deg/s of pitch rate at 1.68 s). After a rise the rest's transfer moves the
    /// position error onto the lean without a torque step instead.
    pub fn after_rise(&mut self, cfg: &BalanceLeanConfig) {
        self.rest_s = self.rest_s.max(cfg.settle_end_s);
        self.after_rise = true;
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    const K: (f32, f32) = (-16.1, -8.5);
    const L0: f32 = 0.18;

    fn robot() -> crate::robot::RobotParams {
        crate::gains::ROBOT
    }

    fn rest(x_err_m: f32, v_m_s: f32) -> LeanInput {
        LeanInput { theta_rad: 0.19, pitch_rate_rad_s: 0.0, l0_m: L0, accel_m_s2: 0.0, x_err_m, v_m_s }
    }

    #[test]
    fn the_transfer_keeps_the_wheel_torque() {
        let cfg = BalanceLeanConfig::DEFAULT;
        let mut lean = BalanceLean::settled();
        let (theta, x_err) = (0.19f32, -0.3f32);
        let torque = |lean: f32, x_err: f32| -K.0 * (theta - lean) - K.1 * x_err;
        let before = torque(lean.theta_rad(L0), x_err);
        let shift = lean.update(&cfg, &robot(), LeanPhase::Rest, &rest(x_err, 0.0), K, 0.002);
        assert!(shift < 0.0 && lean.offset_m > 1e-4, "{shift} {}", lean.offset_m);
        assert!((torque(lean.theta_rad(L0), x_err - shift) - before).abs() < 1e-4);
    }

    #[test]
    fn a_long_rest_moves_the_whole_offset_onto_the_lean() {
        let cfg = BalanceLeanConfig::DEFAULT;
        let mut lean = BalanceLean::settled();
        let mut x_err = -0.3f32;
        for _ in 0..5000 {
            x_err -= lean.update(&cfg, &robot(), LeanPhase::Rest, &rest(x_err, 0.0), K, 0.002);
        }
        assert!(x_err.abs() < 1e-3, "{x_err}");
        assert!((lean.theta_rad(L0) - 0.3 * K.1 / K.0).abs() < 1e-3, "{}", lean.theta_rad(L0));
    }

    #[test]
    fn moving_or_holding_learns_nothing() {
        let cfg = BalanceLeanConfig::DEFAULT;
        let mut lean = BalanceLean::settled();
        assert_eq!(lean.update(&cfg, &robot(), LeanPhase::Rest, &rest(-0.3, 0.2), K, 0.002), 0.0);
        assert_eq!(lean.update(&cfg, &robot(), LeanPhase::Hold, &rest(-0.3, 0.0), K, 0.002), 0.0);
        assert_eq!(lean.update(&cfg, &robot(), LeanPhase::Rest, &rest(-0.3, f32::NAN), K, 0.002), 0.0);
        assert_eq!(lean.offset_m, 1e-4);
        // a robot that took up no lean is left alone
        let mut plain = BalanceLean { offset_m: 0.0, ..BalanceLean::settled() };
        assert_eq!(plain.update(&cfg, &robot(), LeanPhase::Rest, &rest(-0.3, 0.0), K, 0.002), 0.0);
        let mut start = BalanceLean::default();
        let small = LeanInput { theta_rad: 0.01, ..rest(0.01, 0.0) }; // 1.8 mm
        for _ in 0..200 {
            assert_eq!(start.update(&cfg, &robot(), LeanPhase::Rest, &small, K, 0.002), 0.0);
        }
        assert_eq!(start.offset_m, 0.0);
    }

    #[test]
    fn accelerating_backward_to_hold_the_pose_reads_a_lean_forward_of_vertical() {
        let inp = LeanInput {
            theta_rad: 0.016,
            pitch_rate_rad_s: 0.0,
            l0_m: 0.177,
            accel_m_s2: -1.05,
            x_err_m: 0.0,
            v_m_s: -0.1,
        };
        let offset = static_offset_m(&robot(), &inp);
        assert!((0.025..0.035).contains(&offset), "{offset}");
        // at rest it is the legs' own offset
        let still = LeanInput { accel_m_s2: 0.0, ..inp };
        assert!((static_offset_m(&robot(), &still) - 0.177 * libm::sinf(0.016)).abs() < 1e-6);
        // settling, the lean follows it and the hold point follows the robot
        let (cfg, mut lean) = (BalanceLeanConfig::DEFAULT, BalanceLean::default());
        let mut shift = 0.0;
        for _ in 0..500 {
            shift = lean.update(&cfg, &robot(), LeanPhase::Rest, &LeanInput { x_err_m: -0.05, ..inp }, K, 0.002);
        }
        assert!((lean.offset_m - offset).abs() < 1e-4, "{} {offset}", lean.offset_m);
        assert!(shift < 0.0);
        // rocking, it is not read
        let before = lean.offset_m;
        let rocking = LeanInput { pitch_rate_rad_s: 0.5, theta_rad: 0.3, ..inp };
        lean.update(&cfg, &robot(), LeanPhase::Rest, &rocking, K, 0.002);
        assert_eq!(lean.offset_m, before);
        // a command ends the window for good
        lean.update(&cfg, &robot(), LeanPhase::Commanded, &inp, K, 0.002);
        lean.update(&cfg, &robot(), LeanPhase::Rest, &LeanInput { theta_rad: 0.3, ..inp }, K, 0.002);
        assert_eq!(lean.offset_m, before);
    }

    #[test]
    fn the_angle_follows_the_leg_length_at_a_fixed_offset() {
        let lean = BalanceLean { offset_m: 0.03, rest_s: 0.0, estimate_m: 0.03, after_rise: false };
        assert!(lean.theta_rad(0.13) > 1.3 * lean.theta_rad(0.18));
        assert_eq!(lean.theta_rad(0.0), 0.0);
    }
}
