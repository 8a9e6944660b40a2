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
//! Longer legs lower the bound faster than Ω²·L/g alone: the reference robot
//! at 0.25 m legs held 8 rad/s and fell at 9 (Ω²·L/g 1.63 / 2.06), at 0.225 m
//! fell at 10.1 (2.34), and spun at its rim-speed bound with the legs at the
//! 0.27 m top of its range fell (seed 3). So the spin's ratio is the standing
//! leg's, scaled by (L0/L)^`spin_leg_exponent` for a leg L longer than L0
//! (the mean of the measured legs, low-passed, or the commanded leg length if
//! longer, so that extending during a spin slows the spin first).
//! Every limit comes from the robot constants ([`RobotParams`]) and the tuning
//! fractions of [`GovernorConfig`]; they are published in the telemetry.

use super::filters::{ramp, LowPass};
use super::telemetry::ChassisTelemetry;
use crate::math::{powf, sqrt};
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
    /// A leg L longer than the standing L0 allows Ω²·L/g ≤ `spin_gravity_ratio`
    /// · (L0/L)^`spin_leg_exponent` (dimensionless; 0: the standing bound at
    /// every leg length).
    pub spin_leg_exponent: f32,
    /// Time constant of the low-pass on the measured legs' mean (s): the spin's
    /// own rocking of the legs (±1 mm at the standing leg) does not cut the bound.
    pub spin_leg_filter_s: f32,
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
    /// The rim speed's yaw rate turning in place, b·ω = rim (rad/s).
    pub rim_yaw_rate_max_rad_s: f32,
    /// The spin's yaw-rate bound at the standing leg (rad/s).
    pub spin_yaw_rate_standing_rad_s: f32,
    /// The standing leg L0 the spin's bound is anchored at (m).
    pub standing_l0_m: f32,
    /// `GovernorConfig::spin_leg_exponent` (dimensionless, ≥ 0).
    pub spin_leg_exponent: f32,
    /// Largest horizontal acceleration, the friction circle's radius (m/s²).
    pub friction_accel_m_s2: f32,
    /// The friction circle's radius per unit of floor friction, `friction_fraction`·g
    /// (m/s²): a floor found more slippery than `friction_coefficient` shrinks it.
    pub friction_accel_per_mu_m_s2: f32,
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
            rim_yaw_rate_max_rad_s: pos(rim / b),
            spin_yaw_rate_standing_rad_s: spin,
            standing_l0_m: pos(robot.standing_l0_m),
            spin_leg_exponent: pos(cfg.spin_leg_exponent),
            friction_accel_m_s2: friction,
            friction_accel_per_mu_m_s2: pos(cfg.friction_fraction * robot.gravity_m_s2),
            accel_max_m_s2: accel,
            lateral_max_m_s2: pos(lateral_accel_limit_m_s2).min(friction),
            yaw_accel_max_rad_s2: pos(by_torque / b),
        }
    }
}

impl Envelope {
    /// Largest yaw rate (rad/s) with the legs at `leg_m` (m; non-finite or
    /// shorter than the standing leg: the standing bound): ≤ `yaw_rate_max_rad_s`,
    /// falling with the leg as Ω ∝ (L0/L)^((1 + exponent)/2).
    pub fn yaw_rate_max_at(&self, leg_m: f32) -> f32 {
        let l0 = self.standing_l0_m;
        if !(leg_m.is_finite() && leg_m > l0 && l0 > 0.0) {
            return self.yaw_rate_max_rad_s;
        }
        let spin = self.spin_yaw_rate_standing_rad_s * powf(l0 / leg_m, 0.5 * (1.0 + self.spin_leg_exponent));
        let spin = if spin.is_finite() { spin.max(0.0) } else { 0.0 };
        self.yaw_rate_max_rad_s.min(spin)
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
    /// Largest |v·ω| this period (m/s²): the envelope's, or less on a floor found slippery.
    pub lateral_max_m_s2: f32,
    /// Whether the command was cut (speed, yaw rate or their product).
    pub limited: bool,
}

/// The governor's state: the ramped yaw rate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Governor {
    /// Limits of this robot.
    pub envelope: Envelope,
    yaw_rate_rad_s: f32,
    /// Low-passed mean of the measured legs (m).
    leg: LowPass,
    /// The floor's friction as the wheels found it (dimensionless; ≤ 0 or
    /// non-finite: not known, the configured `friction_coefficient` holds).
    floor_mu: f32,
    last: Governed,
}

impl Governor {
    /// A governor for these limits, at rest.
    pub fn new(envelope: Envelope) -> Governor {
        let last = Governed { lateral_max_m_s2: envelope.lateral_max_m_s2, ..Governed::default() };
        Governor { envelope, yaw_rate_rad_s: 0.0, leg: LowPass::default(), floor_mu: 0.0, last }
    }

    /// The floor's friction as the wheels have found it (traction.rs' μ̂; ≤ 0 or
    /// non-finite: not known). Below the configured `friction_coefficient` it
    /// shrinks the friction circle: on a μ 0.4 floor the fixed 0.6 let the
    /// speed ramp and the turn ask for 1.5× what the tyres hold.
    pub fn set_floor_friction(&mut self, mu: f32) {
        self.floor_mu = if mu.is_finite() && mu > 0.0 { mu } else { 0.0 };
    }

    /// The envelope with the friction circle shrunk to the floor's friction
    /// where that is known and lower than the configured one.
    fn on_this_floor(&self) -> Envelope {
        let mut env = self.envelope;
        if self.floor_mu > 0.0 {
            let f = env.friction_accel_per_mu_m_s2 * self.floor_mu;
            env.friction_accel_m_s2 = env.friction_accel_m_s2.min(f);
            env.accel_max_m_s2 = env.accel_max_m_s2.min(f);
            env.lateral_max_m_s2 = env.lateral_max_m_s2.min(f);
        }
        env
    }

    /// Back to rest, starting from the yaw rate `yaw_rate_rad_s` (rad/s).
    pub fn reset(&mut self, yaw_rate_rad_s: f32) {
        self.yaw_rate_rad_s = if yaw_rate_rad_s.is_finite() { yaw_rate_rad_s } else { 0.0 };
        self.leg = LowPass::default();
        self.floor_mu = 0.0;
    }

    /// The leg length the spin is bounded at (m): the low-passed `measured_leg_m`
    /// (the legs' mean) or `commanded_leg_m` if longer; non-finite ones count as 0.
    fn spin_leg_m(&mut self, cfg: &GovernorConfig, measured_leg_m: f32, commanded_leg_m: f32, dt_s: f32) -> f32 {
        let finite = |x: f32| if x.is_finite() { x.max(0.0) } else { 0.0 };
        let tau_s = finite(cfg.spin_leg_filter_s);
        let measured = self.leg.update(finite(measured_leg_m), tau_s, finite(dt_s));
        if !measured.is_finite() {
            self.leg = LowPass::default(); // (τ = dt = 0) a NaN never stays in the filter
        }
        finite(measured).max(finite(commanded_leg_m))
    }

    /// Governs the operator's `speed_m_s` and `yaw_rate_rad_s` (any f32; a
    /// non-finite one counts as 0) given the speed reference `v_ref_m_s` the ramp
    /// is at, for one period of `dt_s`, with the legs measured at `legs_m.0`
    /// (their mean) and commanded to `legs_m.1` (m). The result's speed and yaw
    /// rate keep the ratio the operator asked for (the path's curvature) where
    /// they are cut.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        cfg: &GovernorConfig,
        half_track_m: f32,
        speed_m_s: f32,
        yaw_rate_rad_s: f32,
        v_ref_m_s: f32,
        legs_m: (f32, f32),
        dt_s: f32,
    ) -> Governed {
        let mut env = if cfg.enabled { self.on_this_floor() } else { self.envelope };
        let leg_m = self.spin_leg_m(cfg, legs_m.0, legs_m.1, dt_s);
        env.yaw_rate_max_rad_s = env.yaw_rate_max_at(leg_m);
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
        self.last = Governed {
            speed_m_s: v,
            yaw_rate_rad_s: w_ref,
            accel_max_m_s2: accel,
            yaw_rate_max_rad_s: w_max,
            lateral_max_m_s2: env.lateral_max_m_s2,
            limited,
        };
        self.last
    }

    /// Writes the limits and the last governed command into the telemetry.
    pub fn write_telemetry(&self, c: &mut ChassisTelemetry) {
        let e = &self.envelope;
        c.gov_speed_max_m_s = e.speed_max_m_s;
        c.gov_yaw_rate_max_rad_s = self.last.yaw_rate_max_rad_s;
        c.gov_accel_max_m_s2 = self.last.accel_max_m_s2;
        c.gov_lateral_max_m_s2 = self.last.lateral_max_m_s2;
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

    /// The reference robot's legs at its standing length, measured and commanded (m).
    const STANDING: (f32, f32) = (crate::gains::ROBOT.standing_l0_m, crate::gains::ROBOT.standing_l0_m);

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
        let mut out = gov.update(&g, big.half_track_m, 0.0, 50.0, 0.0, (big.standing_l0_m, big.standing_l0_m), 0.002);
        for _ in 0..500 {
            out = gov.update(&g, big.half_track_m, 0.0, 50.0, 0.0, (big.standing_l0_m, big.standing_l0_m), 0.002);
        }
        assert!(out.limited && (out.yaw_rate_rad_s - spin).abs() < 1e-4);
        assert!((out.yaw_rate_max_rad_s - spin).abs() < 1e-4);
    }

    #[test]
    fn the_spin_bound_falls_with_the_leg_length() {
        let c = ControllerConfig::default();
        let (g, r) = (c.governor, c.robot);
        let (l0, top) = (r.standing_l0_m, c.gains.l0_max_m);
        let (_, gov, _) = governor(true);
        let e = gov.envelope;
        // At the standing leg (and below) the reference robot keeps its rim-speed bound.
        assert_eq!(e.yaw_rate_max_at(l0), e.yaw_rate_max_rad_s);
        assert_eq!(e.yaw_rate_max_at(c.gains.l0_min_m), e.yaw_rate_max_rad_s);
        assert!((e.yaw_rate_max_rad_s - e.rim_yaw_rate_max_rad_s).abs() < 1e-6);
        // Longer: strictly lower, Ω²·L/g = ratio·(L0/L)^exponent once the spin binds.
        let mut last = e.yaw_rate_max_rad_s;
        for i in 1..=16 {
            let leg = l0 + (top - l0) * i as f32 / 16.0;
            let w = e.yaw_rate_max_at(leg);
            assert!(w < last, "{leg} m: {w} rad/s, not below {last}");
            last = w;
        }
        let ratio = last * last * top / r.gravity_m_s2;
        let fit = g.spin_gravity_ratio * powf(l0 / top, g.spin_leg_exponent);
        assert!((ratio - fit).abs() < 1e-4 * fit, "{ratio} vs {fit}");
        // Below what the reference robot fell at with 0.25 m legs (9 rad/s) from 0.25 m on.
        assert!(e.yaw_rate_max_at(0.25) < 8.0 && last < 8.0);
        for bad in [f32::NAN, f32::INFINITY, -1.0, 0.0] {
            assert_eq!(e.yaw_rate_max_at(bad), e.yaw_rate_max_rad_s);
        }
    }

    #[test]
    fn extending_the_legs_slows_the_spin() {
        let (cfg, mut gov, b) = governor(true);
        let c = ControllerConfig::default();
        let (l0, top) = (c.robot.standing_l0_m, c.gains.l0_max_m);
        let e = gov.envelope;
        let dt = 0.002;
        let mut out = gov.update(&cfg, b, 0.0, 50.0, 0.0, (l0, l0), dt);
        for _ in 0..1000 {
            out = gov.update(&cfg, b, 0.0, 50.0, 0.0, (l0, l0), dt);
        }
        assert!((out.yaw_rate_rad_s - e.yaw_rate_max_rad_s).abs() < 1e-4);
        // The legs still standing, the command at the top: the spin slows before they move.
        for _ in 0..1000 {
            out = gov.update(&cfg, b, 0.0, 50.0, 0.0, (l0, top), dt);
        }
        assert!((out.yaw_rate_rad_s - e.yaw_rate_max_at(top)).abs() < 1e-4);
        assert!((out.yaw_rate_max_rad_s - e.yaw_rate_max_at(top)).abs() < 1e-4);
        // The legs reach the top; commanded back to standing, they are still there:
        // still the top's bound.
        for _ in 0..1000 {
            gov.update(&cfg, b, 0.0, 50.0, 0.0, (top, top), dt);
        }
        out = gov.update(&cfg, b, 0.0, 50.0, 0.0, (top, l0), dt);
        assert!((out.yaw_rate_rad_s - e.yaw_rate_max_at(top)).abs() < 1e-3);
        // A measured rocking of ±1 mm about the standing leg, one period each: filtered out.
        let mut gov = Governor::new(e);
        for i in 0..2000 {
            let leg = l0 + if i % 50 < 25 { 0.001 } else { -0.001 };
            out = gov.update(&cfg, b, 0.0, 50.0, 0.0, (leg, l0), dt);
        }
        assert!(out.yaw_rate_rad_s > 0.99 * e.yaw_rate_max_rad_s);
    }

    #[test]
    fn a_slippery_floor_shrinks_the_friction_circle() {
        let (cfg, mut gov, b) = governor(true);
        let e = gov.envelope;
        let turn = |gov: &mut Governor| gov.update(&cfg, b, 1.5, 3.0, 1.5, STANDING, 0.002);
        let before = turn(&mut gov);
        // not known (0), or better than the configured μ: the envelope as it was
        for mu in [0.0, f32::NAN, 1.0] {
            gov.set_floor_friction(mu);
            assert_eq!(turn(&mut gov).lateral_max_m_s2, e.lateral_max_m_s2, "μ̂ {mu}");
        }
        // the wheels found μ 0.4: 0.7·0.4·g of acceleration, v·ω within it
        gov.set_floor_friction(0.4);
        let f = cfg.friction_fraction * 0.4 * crate::gains::ROBOT.gravity_m_s2;
        let out = turn(&mut gov);
        assert!((out.lateral_max_m_s2 - f).abs() < 1e-4, "{}", out.lateral_max_m_s2);
        assert!(out.lateral_max_m_s2 < before.lateral_max_m_s2);
        assert!((out.speed_m_s * out.yaw_rate_rad_s).abs() <= f * 1.0001);
        assert!(out.accel_max_m_s2 <= f && out.accel_max_m_s2 < e.accel_max_m_s2);
        // a new stand-up forgets the floor
        gov.reset(0.0);
        assert_eq!(turn(&mut gov).lateral_max_m_s2, e.lateral_max_m_s2);
        // off: the friction found is not used
        let (off, mut gov, _) = governor(false);
        gov.set_floor_friction(0.4);
        let out = gov.update(&off, b, 1.5, 3.0, 1.5, STANDING, 0.002);
        assert_eq!(out.lateral_max_m_s2, e.lateral_max_m_s2);
    }

    #[test]
    fn a_big_step_is_cut_to_the_envelope_keeping_the_curvature() {
        let (cfg, mut gov, b) = governor(true);
        let out = gov.update(&cfg, b, 3.0, 0.0, 0.0, STANDING, 0.002);
        assert!(out.limited);
        assert!((out.speed_m_s - gov.envelope.speed_max_m_s).abs() < 1e-5);
        let mut out = gov.update(&cfg, b, 2.0, 20.0, 0.0, STANDING, 0.002);
        for _ in 0..1000 {
            out = gov.update(&cfg, b, 2.0, 20.0, out.speed_m_s, STANDING, 0.002);
        }
        assert!((out.yaw_rate_rad_s / out.speed_m_s - 10.0).abs() < 1e-3);
        assert!(out.speed_m_s.abs() + b * out.yaw_rate_rad_s.abs() <= gov.envelope.rim_speed_max_m_s * 1.0001);
    }

    #[test]
    fn off_it_is_the_old_friction_circle_and_ramp() {
        let (cfg, mut gov, b) = governor(false);
        let c = ControllerConfig::default();
        let out = gov.update(&cfg, b, 3.0, 0.0, 0.0, STANDING, 0.002);
        assert_eq!((out.speed_m_s, out.yaw_rate_rad_s, out.limited), (3.0, 0.0, false));
        assert_eq!(out.accel_max_m_s2, c.accel_limit_m_s2);
        let out = gov.update(&cfg, b, 2.0, 8.0, 0.0, STANDING, 0.002);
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
                let out = gov.update(&cfg, b, v, w, v_ref, STANDING, dt);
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
