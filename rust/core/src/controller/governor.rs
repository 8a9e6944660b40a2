//! The command governor: what the operator asks for, cut to what the robot can
//! do while it balances.
//!
//! A `Command` is a wish. The wheels' rim speed is bounded by the wheel motor's
//! no-load speed, and balancing needs some of it: the outer wheel of a turn runs
//! at |v| + b·|ω|, so speed and yaw rate share one budget. The floor bounds the
//! total horizontal acceleration (the friction circle): the lateral v·ω of a
//! turn and the speed ramp share μ·g. The wheel torque bounds the acceleration
//! too (M·a = 2·T/r), but on the reference robot the friction binds first.
//! A spin in place bounds the yaw rate by the robot's size too: turning at Ω, a
//! body leaning by φ at height h is flung outward by M·Ω²·h·φ while gravity pulls
//! it by M·g·φ, so the balance (designed for g) sees a gravity of g + Ω²·h. A
//! robot of 1.25× the reference's lengths and masses spinning at the reference's
//! rim-speed-bound 11.2 rad/s grew a forward rocking (wheel ±14 rad/s, roll 1.6°)
//! until a wheel unloaded at the stop and spun past the motor's knee (s22b);
//! at 10.0 rad/s it holds, with the same Ω²·h/g as the reference at 11.2.
//! Every limit comes from the robot constants ([`RobotParams`]) and the tuning
//! fractions of [`GovernorConfig`]; they are published in the telemetry.

use super::filters::ramp;
use super::telemetry::ChassisTelemetry;
use crate::math::sqrt;
use crate::robot::RobotParams;

/// The governor's tuning: fractions of the robot's physical limits (dimensionless
/// unless named otherwise). Values and reasons are in `ControllerConfig::default`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GovernorConfig {
    /// Off: the command passes as before the governor (only the speed ramp
    /// `accel_limit_m_s2` and the |v·ω| bound `lateral_accel_limit_m_s2`).
    /// A knob for the suite's "ungoverned" runs.
    pub enabled: bool,
    /// Largest commanded rim speed of the outer wheel, as a fraction of the
    /// wheel's no-load rim speed ω₀·r.
    pub wheel_speed_fraction: f32,
    /// Largest commanded acceleration, as a fraction of what the wheels' peak
    /// torque gives the whole robot, 2·T_max / (M·r).
    pub accel_torque_fraction: f32,
    /// Tyre–floor friction coefficient the friction circle assumes.
    pub friction_coefficient: f32,
    /// Fraction of μ·g the commanded horizontal acceleration may use.
    pub friction_fraction: f32,
    /// Braking along the path always gets at least this fraction of the
    /// acceleration bound, however hard the robot turns.
    pub min_accel_fraction: f32,
    /// Largest Ω²·L0/g of a spin (Ω the yaw rate, L0 the standing leg length,
    /// the hips' height above the axles): the centrifugal share of the gravity the
    /// balance sees, which scales with the robot's size where the rim-speed
    /// bound does not.
    pub spin_gravity_ratio: f32,
}

/// The limits the governor derived from the robot (constant for one robot).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Envelope {
    /// Largest outer-wheel rim speed, |v| + b·|ω| (m/s).
    pub rim_speed_max_m_s: f32,
    /// Largest speed, driving straight (m/s).
    pub speed_max_m_s: f32,
    /// Largest yaw rate (rad/s): the rim speed's turning in place, or the
    /// spin's `spin_gravity_ratio` where that is lower.
    pub yaw_rate_max_rad_s: f32,
    /// Largest horizontal acceleration, the friction circle's radius (m/s²).
    pub friction_accel_m_s2: f32,
    /// Largest speed-ramp acceleration (m/s²).
    pub accel_max_m_s2: f32,
    /// Largest |v·ω| (m/s²).
    pub lateral_max_m_s2: f32,
    /// Largest yaw-rate ramp (rad/s²): the rims' acceleration b·ω̇ within what the
    /// wheel torque gives (a yaw-rate step then cannot run the yaw reference away
    /// from a robot that cannot follow; a ramp within the friction circle instead,
    /// 26 rad/s², cost s15's turn 1.1° of the 229° it asks for).
    pub yaw_accel_max_rad_s2: f32,
}

impl Envelope {
    /// The limits of `robot` under `cfg`; `accel_limit_m_s2` and
    /// `lateral_accel_limit_m_s2` are the controller's own (comfort) bounds,
    /// which the physical ones can only tighten. Every field is finite and ≥ 0.
    pub fn new(
        cfg: &GovernorConfig,
        robot: &RobotParams,
        wheel_torque_nm: f32,
        accel_limit_m_s2: f32,
        lateral_accel_limit_m_s2: f32,
    ) -> Envelope {
        let pos = |x: f32| if x.is_finite() { x.max(0.0) } else { 0.0 };
        let r = robot.wheel_radius_m;
        let b = robot.half_track_m;
        let rim = pos(cfg.wheel_speed_fraction * robot.wheel_no_load_speed_rad_s * r);
        let by_torque = pos(cfg.accel_torque_fraction * 2.0 * wheel_torque_nm / (robot.total_mass_kg * r));
        let friction = pos(cfg.friction_fraction * cfg.friction_coefficient * robot.gravity_m_s2);
        let accel = pos(accel_limit_m_s2).min(by_torque).min(friction);
        let spin = pos(sqrt(pos(cfg.spin_gravity_ratio * robot.gravity_m_s2 / robot.standing_l0_m)));
        Envelope {
            rim_speed_max_m_s: rim,
            speed_max_m_s: rim,
            yaw_rate_max_rad_s: pos(rim / b).min(spin),
            friction_accel_m_s2: friction,
            accel_max_m_s2: accel,
            lateral_max_m_s2: pos(lateral_accel_limit_m_s2).min(friction),
            yaw_accel_max_rad_s2: pos(by_torque / b),
        }
    }
}

/// The governed command of one period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Governed {
    /// Speed the ramp heads for (m/s).
    pub speed_m_s: f32,
    /// Yaw rate to follow (rad/s), ramped.
    pub yaw_rate_rad_s: f32,
    /// Acceleration the speed ramp may use this period (m/s²).
    pub accel_max_m_s2: f32,
    /// Yaw rate allowed at the governed speed (rad/s).
    pub yaw_rate_max_rad_s: f32,
    /// Whether the command was cut (speed, yaw rate or their product).
    pub limited: bool,
}

/// The governor's state: the ramped yaw rate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Governor {
    /// Limits of this robot.
    pub envelope: Envelope,
    yaw_rate_rad_s: f32,
    last: Governed,
}

impl Governor {
    /// A governor for these limits, at rest.
    pub fn new(envelope: Envelope) -> Governor {
        Governor { envelope, yaw_rate_rad_s: 0.0, last: Governed::default() }
    }

    /// Back to rest, starting from the yaw rate `yaw_rate_rad_s` (rad/s).
    pub fn reset(&mut self, yaw_rate_rad_s: f32) {
        self.yaw_rate_rad_s = if yaw_rate_rad_s.is_finite() { yaw_rate_rad_s } else { 0.0 };
    }

    /// Governs the operator's `speed_m_s` and `yaw_rate_rad_s` (any f32; a
    /// non-finite one counts as 0) given the speed reference `v_ref_m_s` the ramp
    /// is at, for one period of `dt_s`. The result's speed and yaw rate keep the
    /// ratio the operator asked for (the path's curvature) where they are cut.
    pub fn update(
        &mut self,
        cfg: &GovernorConfig,
        half_track_m: f32,
        speed_m_s: f32,
        yaw_rate_rad_s: f32,
        v_ref_m_s: f32,
        dt_s: f32,
    ) -> Governed {
        let env = self.envelope;
        let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
        let (mut v, mut w) = (finite(speed_m_s), finite(yaw_rate_rad_s));
        let mut limited = false;
        if cfg.enabled {
            // The outer wheel's rim speed: scale both so it fits.
            let rim = v.abs() + half_track_m * w.abs();
            if rim > env.rim_speed_max_m_s {
                let s = if rim > 0.0 { env.rim_speed_max_m_s / rim } else { 0.0 };
                v *= s;
                w *= s;
                limited = true;
            }
            // The spin's bound on the yaw rate (the robot's size): both scaled.
            if w.abs() > env.yaw_rate_max_rad_s {
                let s = env.yaw_rate_max_rad_s / w.abs();
                v *= s;
                w *= s;
                limited = true;
            }
        }
        // The friction circle's lateral part: scale both so |v·ω| fits.
        let lateral = (v * w).abs();
        if lateral > env.lateral_max_m_s2 {
            let s = if lateral.is_finite() && lateral > 0.0 { sqrt(env.lateral_max_m_s2 / lateral) } else { 0.0 };
            v *= s;
            w *= s;
            limited = true;
        }
        let (w_ref, accel) = if cfg.enabled {
            let w_ref = ramp(self.yaw_rate_rad_s, w, env.yaw_accel_max_rad_s2, dt_s);
            // What the turn leaves of the friction circle goes to the speed ramp.
            let lat = (finite(v_ref_m_s) * w_ref).abs();
            let f = env.friction_accel_m_s2;
            let left = sqrt((f * f - lat * lat).max(0.0));
            let floor = cfg.min_accel_fraction.clamp(0.0, 1.0) * env.accel_max_m_s2;
            (w_ref, left.clamp(floor, env.accel_max_m_s2))
        } else {
            (w, env.accel_max_m_s2)
        };
        self.yaw_rate_rad_s = w_ref;
        let room = ((env.rim_speed_max_m_s - v.abs()).max(0.0) / half_track_m.max(1e-3)).min(env.yaw_rate_max_rad_s);
        let w_max = if v.abs() > 1e-3 { room.min(env.lateral_max_m_s2 / v.abs()) } else { room };
        self.last =
            Governed { speed_m_s: v, yaw_rate_rad_s: w_ref, accel_max_m_s2: accel, yaw_rate_max_rad_s: w_max, limited };
        self.last
    }

    /// Writes the limits and the last governed command into the telemetry.
    pub fn write_telemetry(&self, c: &mut ChassisTelemetry) {
        let e = &self.envelope;
        c.gov_speed_max_m_s = e.speed_max_m_s;
        c.gov_yaw_rate_max_rad_s = self.last.yaw_rate_max_rad_s;
        c.gov_accel_max_m_s2 = self.last.accel_max_m_s2;
        c.gov_lateral_max_m_s2 = e.lateral_max_m_s2;
        c.gov_speed_cmd_m_s = self.last.speed_m_s;
        c.gov_limited = f32::from(u8::from(self.last.limited));
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)]
    use super::*;
    use crate::controller::ControllerConfig;
    use proptest::prelude::*;

    fn governor(enabled: bool) -> (GovernorConfig, Governor, f32) {
        let c = ControllerConfig::default();
        let g = GovernorConfig { enabled, ..c.governor };
        let env = Envelope::new(&g, &c.robot, c.limits.wheel_torque_nm, c.accel_limit_m_s2, c.lateral_accel_limit_m_s2);
        (g, Governor::new(env), c.robot.half_track_m)
    }

    #[test]
    fn the_envelope_comes_from_the_robot() {
        let c = ControllerConfig::default();
        let (_, gov, _) = governor(true);
        let e = gov.envelope;
        let r = c.robot;
        let rim = c.governor.wheel_speed_fraction * r.wheel_no_load_speed_rad_s * r.wheel_radius_m;
        assert!((e.speed_max_m_s - rim).abs() < 1e-6);
        // On the reference robot the rim speed binds the spin, not its size.
        assert!((e.yaw_rate_max_rad_s - rim / r.half_track_m).abs() < 1e-4);
        let spin = sqrt(c.governor.spin_gravity_ratio * r.gravity_m_s2 / r.standing_l0_m);
        assert!(spin > e.yaw_rate_max_rad_s);
        // Below the no-load rim speed, above what the remote asks for straight (1.5 m/s).
        assert!(e.speed_max_m_s < r.wheel_no_load_speed_rad_s * r.wheel_radius_m);
        assert!(e.speed_max_m_s > 1.5);
        assert!(e.accel_max_m_s2 <= c.accel_limit_m_s2 && e.accel_max_m_s2 > 0.0);
        assert!(e.lateral_max_m_s2 <= e.friction_accel_m_s2);
    }

    #[test]
    fn a_weaker_wheel_lowers_the_limits() {
        let c = ControllerConfig::default();
        let g = c.governor;
        let slow = RobotParams { wheel_no_load_speed_rad_s: 0.5 * c.robot.wheel_no_load_speed_rad_s, ..c.robot };
        let a = Envelope::new(&g, &c.robot, c.limits.wheel_torque_nm, 100.0, 100.0);
        let b = Envelope::new(&g, &slow, 0.1 * c.limits.wheel_torque_nm, 100.0, 100.0);
        assert!((b.speed_max_m_s - 0.5 * a.speed_max_m_s).abs() < 1e-5);
        assert!(b.accel_max_m_s2 < a.accel_max_m_s2);
    }

    #[test]
    fn a_bigger_robot_spins_slower() {
        // Every length and mass 1.25x (tests/robot_variants.py): the same rim-speed
        // bound on the yaw rate (r and b both 1.25x), but the spin's, 1/sqrt(1.25) of
        // the reference's, binds.
        let c = ControllerConfig::default();
        let (g, r) = (c.governor, c.robot);
        let k = 1.25;
        let big = RobotParams {
            wheel_radius_m: k * r.wheel_radius_m,
            half_track_m: k * r.half_track_m,
            standing_l0_m: k * r.standing_l0_m,
            total_mass_kg: k * r.total_mass_kg,
            ..r
        };
        let a = Envelope::new(&g, &r, c.limits.wheel_torque_nm, 100.0, 100.0);
        let b = Envelope::new(&g, &big, c.limits.wheel_torque_nm, 100.0, 100.0);
        let spin = sqrt(g.spin_gravity_ratio * r.gravity_m_s2 / big.standing_l0_m);
        assert!((b.yaw_rate_max_rad_s - spin).abs() < 1e-4 && spin < a.yaw_rate_max_rad_s);
        assert_eq!(b.rim_speed_max_m_s, k * a.rim_speed_max_m_s);
        let mut gov = Governor::new(b);
        let mut out = gov.update(&g, big.half_track_m, 0.0, 50.0, 0.0, 0.002);
        for _ in 0..500 {
            out = gov.update(&g, big.half_track_m, 0.0, 50.0, 0.0, 0.002);
        }
        assert!(out.limited && (out.yaw_rate_rad_s - spin).abs() < 1e-4);
        assert!((out.yaw_rate_max_rad_s - spin).abs() < 1e-4);
    }

    #[test]
    fn a_big_step_is_cut_to_the_envelope_keeping_the_curvature() {
        let (cfg, mut gov, b) = governor(true);
        let out = gov.update(&cfg, b, 3.0, 0.0, 0.0, 0.002);
        assert!(out.limited);
        assert!((out.speed_m_s - gov.envelope.speed_max_m_s).abs() < 1e-5);
        let mut out = gov.update(&cfg, b, 2.0, 20.0, 0.0, 0.002);
        for _ in 0..1000 {
            out = gov.update(&cfg, b, 2.0, 20.0, out.speed_m_s, 0.002);
        }
        assert!((out.yaw_rate_rad_s / out.speed_m_s - 10.0).abs() < 1e-3);
        assert!(out.speed_m_s.abs() + b * out.yaw_rate_rad_s.abs() <= gov.envelope.rim_speed_max_m_s * 1.0001);
    }

    #[test]
    fn off_it_is_the_old_friction_circle_and_ramp() {
        let (cfg, mut gov, b) = governor(false);
        let c = ControllerConfig::default();
        let out = gov.update(&cfg, b, 3.0, 0.0, 0.0, 0.002);
        assert_eq!((out.speed_m_s, out.yaw_rate_rad_s, out.limited), (3.0, 0.0, false));
        assert_eq!(out.accel_max_m_s2, c.accel_limit_m_s2);
        let out = gov.update(&cfg, b, 2.0, 8.0, 0.0, 0.002);
        assert!(((out.speed_m_s * out.yaw_rate_rad_s) - c.lateral_accel_limit_m_s2).abs() < 1e-4);
    }

    fn any_f32() -> impl Strategy<Value = f32> {
        prop_oneof![proptest::num::f32::ANY, -100.0f32..100.0]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]
        /// Whatever is asked, period after period, the governed command stays in the envelope.
        #[test]
        fn the_governed_command_stays_within_the_limits(
            cmds in proptest::collection::vec((any_f32(), any_f32()), 1..40),
        ) {
            let (cfg, mut gov, b) = governor(true);
            let e = gov.envelope;
            let mut v_ref = 0.0f32;
            let mut w_prev = 0.0f32;
            let dt = 0.002;
            for (v, w) in cmds {
                let out = gov.update(&cfg, b, v, w, v_ref, dt);
                for x in [out.speed_m_s, out.yaw_rate_rad_s, out.accel_max_m_s2, out.yaw_rate_max_rad_s] {
                    prop_assert!(x.is_finite());
                }
                let tol = 1.0 + 1e-4;
                prop_assert!(out.speed_m_s.abs() + b * out.yaw_rate_rad_s.abs() <= e.rim_speed_max_m_s * tol + 1e-4
                    || out.yaw_rate_rad_s.abs() < w_prev.abs());
                prop_assert!(out.speed_m_s.abs() <= e.speed_max_m_s * tol);
                prop_assert!(out.yaw_rate_rad_s.abs() <= e.yaw_rate_max_rad_s * tol);
                prop_assert!((out.speed_m_s * out.yaw_rate_rad_s).abs() <= e.lateral_max_m_s2 * tol + 1e-4
                    || out.yaw_rate_rad_s.abs() < w_prev.abs());
                prop_assert!((out.yaw_rate_rad_s - w_prev).abs() <= e.yaw_accel_max_rad_s2 * dt * tol + 1e-6);
                prop_assert!(out.accel_max_m_s2 >= 0.0 && out.accel_max_m_s2 <= e.accel_max_m_s2 * tol);
                v_ref = ramp(v_ref, out.speed_m_s, out.accel_max_m_s2, dt);
                prop_assert!(v_ref.abs() <= e.speed_max_m_s * tol);
                w_prev = out.yaw_rate_rad_s;
            }
        }
    }
}
