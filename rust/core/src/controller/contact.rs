//! Ground contact per leg: the support force estimate (seed §支持力解算) and
//! the off-ground detector built on it.
//!
//! F_N = F cos θ + Tp sin θ / L0 + m_w g + m_w z̈_w (the seed's formula), with
//! (F, Tp) from the measured hip torques through the inverse VMC and
//! z̈_w = z̈_M − L̈0 cos θ + 2 L̇0 θ̇ sin θ + L0 θ̈ sin θ + L0 θ̇² cos θ.
//! m_w g is the leg's weight as the five-bar's statics puts it
//! on the wheel at the pose (`leg_weight`, `ContactInput::weight_below_n`).
//! The sign of the Tp term is the seed's; against MuJoCo's contact force under
//! a sustained push (|θ| > 0.2 rad) it gives 4.7 N RMS error where the opposite
//! sign, which a massless-leg force balance suggests, gives 10.4 N: the leg's
//! own mass and inertia, which that balance leaves out, dominate there.
//! L̈0 and θ̈ are filtered derivatives of the kinematic rates, not double
//! differences of angles.

use super::filters::LowPass;
use crate::math::{cos, sin};

/// Tuning of the support-force estimate and the off-ground detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactConfig {
    /// Below this support force a leg is off the ground (N) — the seed's 3 N.
    pub liftoff_n: f32,
    /// `liftoff_n` after a jump's landing (its Recover and Cooldown) (N). The 3 N
    /// left an airborne wheel 1 N of margin there: with the body carried by the
    /// other wheel the estimate of an airborne, still leg reads +2.2 N (offline over
    /// 32 campaign runs of s13; +1.0 N in free fall) — the estimate counts the whole
    /// leg's mass at the wheel, where the hip bearings carry part of its weight — and
    /// hip friction not fitted came on top: wheels lifted after a one-sided landing
    /// hovered at 3-5 N and were declared 30-160 ms late. At 4 N: 7 -> 4 of those 32
    /// robots late. Not elsewhere: everywhere at 4 N, a 1 m drop at 0.5 m/s
    /// (s12_drop_100_v05, seed 0) took its edge push's end for a landing and fell.
    pub recover_liftoff_n: f32,
    /// Above this support force an airborne leg is on the ground again (N);
    /// the gap to `liftoff_n` is the hysteresis.
    pub touchdown_n: f32,
    /// F_N must stay below `liftoff_n` this long to declare lift-off (s).
    /// With the F_N filter's lag it must be shorter than the briefest flight
    /// worth telling (a wheel over a bump's edge, 12 ms in the campaign): at
    /// 6 ms such flights were declared just after the wheel had landed again,
    /// a false positive on the loaded wheel.
    pub liftoff_debounce_s: f32,
    /// F_N must stay above `touchdown_n` this long to declare touchdown (s).
    pub touchdown_debounce_s: f32,
    /// `liftoff_debounce_s` for a leg whose other wheel is loaded (its support
    /// above `touchdown_n`; off an edge both estimates fall together) (s). On
    /// bumps a wheel bounces off for 2-8 ms (MuJoCo's contact force at 0) while
    /// the estimate, which lags the truth by several ms, dips under `liftoff_n`
    /// around it: in 32 campaign runs of s07b, 30 of the 31 off-ground false
    /// positives were such real flights declared 2-12 ms after they had ended,
    /// the other wheel down. A bounce that short cannot be told while it lasts
    /// and is harmless (the other wheel holds the body); a longer flight still is
    /// declared, and a body in free fall declares it at once. The controller counts
    /// the other wheel as loaded only while rolling settled on the ground: after a
    /// landing (a drop's, a jump's) a wheel bounces off for 40-100 ms, which must be
    /// told within 20 ms (s12_drop_030_v05: 28 ms late with this debounce there).
    pub single_liftoff_debounce_s: f32,
    /// Time constant of the derivative filters for L̈0 and θ̈ (s).
    pub accel_tau_s: f32,
    /// Time constant of the F_N low-pass (s).
    pub force_tau_s: f32,
    /// Touchdown is not believed while the body falls faster than this
    /// fraction of g (a body in free fall is not standing on anything),
    /// and an unloaded wheel lifts off without the debounce.
    pub free_fall_fraction: f32,
    /// The fall must last this long to count (s).
    pub free_fall_confirm_s: f32,
    /// Scale on the mass below the leg (wheel + the leg's share at the wheel, kg)
    /// that the F_N estimate adds (dimensionless; 1: the robot's). A knob for
    /// robustness studies and the suite's mutants (a mis-weighed wheel).
    pub mass_scale: f32,
    /// A hip closer than this to its mechanical stop (reported angle, rad) may be
    /// pressed into it: the stop then carries load the motor's torque reading does
    /// not show, and a low support estimate is no lift-off. In 32 campaign runs of
    /// s13 every off-ground false positive on a wheel loaded beyond 100 N (10 of
    /// them, 126-271 N, at the landings' compression) came with a hip at 0.021 rad
    /// or less from its stop as reported (hip zero offsets ±0.035 rad); standing
    /// legs are ~0.5 rad from it, the shortest designed leg (0.11 m) 0.045 rad.
    pub stop_margin_rad: f32,
    /// While a jump thrusts or retracts (lift-off expected), a wheel rising over
    /// the floor faster than this is off the ground (m/s). The rise is the body's
    /// vertical speed (the accelerometer integrated from the thrust's start) less
    /// the hip's over the wheel (L̇0 cos θ − L0 θ̇ sin θ): on a floor it is 0, and
    /// at a take-off it reaches the body's 2-3 m/s as the legs stop extending. The
    /// force estimate there is no use: the hips run at their no-load speed (no
    /// torque) and the legs snap straight (±100 N terms), so it read lift-off
    /// 22-88 ms late in 59 of 320 take-offs of 32 campaign runs. Offline on the same
    /// runs the rise of a loaded wheel stayed within 0.36 m/s and at 0.6 m/s every
    /// take-off was seen within 16 ms.
    pub rise_speed_m_s: f32,
    /// Hip speed over which the hips' Coulomb friction reaches its full value in the
    /// friction model of the estimate (rad/s): sign(φ̇) smoothed, so that a still hip
    /// (stiction anywhere in ±friction) adds nothing.
    pub friction_speed_rad_s: f32,
    /// Memory of the hip-friction fit, in seconds of fitting samples (s): the fit
    /// forgets a sample's weight over this much further flight.
    pub friction_memory_s: f32,
    /// The fit is believed once the friction's leg-space support gain, squared and
    /// summed over its samples, reaches this ((N per N·m)² · s): about 20 ms of legs
    /// moving at full friction (gain ~25 N per N·m). Until then the friction is 0.
    pub friction_min_excitation: f32,
    /// Upper bound of the hip friction the fit may report (N·m); the campaign's
    /// robots have 0-0.2 N·m.
    pub friction_max_nm: f32,
    /// The fit takes samples of legs moving faster than this (m/s) ...
    pub friction_fit_min_speed_m_s: f32,
    /// ... and accelerating less than this (m/s²): a leg starting or stopping a
    /// move reads ±10 N of its links' inertia for a few ms.
    pub friction_fit_max_accel_m_s2: f32,
    // liftoff2 (#17): the friction the fit has not found
    /// Hip friction a robot may have beyond the fitted one (N·m): while a leg
    /// retracts, friction the estimate does not know holds part of the load and
    /// the torque reading shows less; a lift-off then needs the support plus
    /// that friction's reading under the threshold (not while a take-off is
    /// expected: the legs retract at full torque there). The fit finds a part of
    /// the friction at most (a lower bound), so the allowance comes on top of it:
    /// on 25 campaign robots of s13 it reported 0 N·m on 0.02-0.06 N·m robots and
    /// 0.05 on a 0.18 N·m one (its free-fall samples only retract, where an
    /// offset of the airborne reading pulls it down). On the ground at 3-15 N the
    /// estimate of a retracting leg read 1.85 N low (median; 0.67 × the robot's
    /// friction × the friction's gain, −1 N), an extending one 0.07 N: 8 of the 12
    /// s13 runs with off-ground false positives declared a retracting leg that
    /// still carried 3.4-9 N, 4-20 ms before it left the ground.
    pub friction_allowance_nm: f32,
    /// After a landing (a drop's, a jump's: the edge state machine's `Landed`)
    /// a leg on the ground this long has settled (s): `single_liftoff_debounce_s`
    /// applies to it beside a loaded wheel, as while rolling. In 25 campaign runs
    /// of s13 the wheels that bounced off after a landing (flights of 40-540 ms)
    /// had been on the ground 2-160 ms; the lift-offs 0.37-0.45 s after a touchdown
    /// were wheels unloading slowly in the Cooldown, and with the 4 ms debounce a
    /// 4 N threshold declared them 16-20 ms early, onto 4.2-4.5 N (false positives
    /// of robots 10 and 157; in the crouch, robots 47, 82 and 165, 1.4 s on the ground).
    pub landed_settle_s: f32,
    // liftlat (#17): the wheel load the robot stands on, measured
    /// Time constant of the measured static wheel load ([`StaticLoad`]) (s): long
    /// against a bump's or a push's unloading (0.05-0.3 s), so that it holds the
    /// robot's weight while a curb's corner unloads both wheels over 0.13 s.
    pub static_load_tau_s: f32,
}

impl Default for ContactConfig {
    fn default() -> Self {
        ContactConfig {
            liftoff_n: 3.0,
            recover_liftoff_n: 4.0,
            touchdown_n: 12.0,
            liftoff_debounce_s: 0.004,
            touchdown_debounce_s: 0.008,
            single_liftoff_debounce_s: 0.012,
            accel_tau_s: 0.002,
            force_tau_s: 0.004,
            free_fall_fraction: 0.6,
            free_fall_confirm_s: 0.004,
            mass_scale: 1.0,
            stop_margin_rad: 0.03,
            rise_speed_m_s: 0.6,
            friction_speed_rad_s: 1.0,
            friction_memory_s: 1.0,
            friction_min_excitation: 12.0,
            friction_max_nm: 0.5,
            friction_fit_min_speed_m_s: 0.1,
            friction_fit_max_accel_m_s2: 15.0,
            friction_allowance_nm: 0.1,
            landed_settle_s: 0.25,
            static_load_tau_s: 1.0,
        }
    }
}

/// What the estimate needs from one leg in one period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactInput {
    /// Measured virtual leg force (N), from the hip torques.
    pub force_n: f32,
    /// Measured virtual hip torque (N·m).
    pub torque_nm: f32,
    /// Leg angle θ (rad).
    pub theta_rad: f32,
    /// θ̇ (rad/s).
    pub dtheta_rad_s: f32,
    /// L0 (m).
    pub l0_m: f32,
    /// L̇0 (m/s).
    pub dl0_m_s: f32,
    /// Body vertical acceleration, gravity removed (m/s²).
    pub body_accel_up_m_s2: f32,
    /// Mass below the virtual leg force: the wheel and the share of the leg
    /// it carries (kg) (the seed's m_w, which has no leg mass at the wheel).
    pub wheel_mass_kg: f32,
    /// g (m/s²).
    pub gravity_m_s2: f32,
    // the five-bar's statics
    /// The support the weight of the leg and its wheel reads as at this pose (N),
    /// `leg_weight::weight_below_n`: it replaces `wheel_mass_kg` × g and scales with
    /// the body's vertical acceleration (g + z̈_M)/g; `wheel_mass_kg` stays for the
    /// wheel's acceleration relative to the body.
    pub weight_below_n: f32,
    /// The other leg's support estimate of the last period, 0 while it is
    /// declared off the ground (N).
    pub other_support_n: f32,
    /// The other leg's support estimate of the last period while the robot has
    /// landed and not yet rolls settled (the edge state `Landed`), 0 otherwise or
    /// while it is declared off the ground (N): see `landed_settle_s`.
    pub other_support_landed_n: f32,
    /// Distance of the leg's nearer hip from its mechanical stop, reported angle (rad).
    pub hip_stop_margin_rad: f32,
    /// A lift-off is under way by design (a jump's thrust and retraction): the
    /// wheel's rise over the floor is watched.
    pub takeoff_expected: bool,
    /// The virtual leg force and torque (N, N·m) that 1 N·m of Coulomb friction at
    /// each hip adds to the measured ones while the hips move (`friction_unit`).
    pub friction_unit: (f32, f32),
    /// A jump has landed and the robot settles (its Recover and Cooldown):
    /// `recover_liftoff_n` applies.
    pub after_landing: bool,
    // liftoff3 (#17): the hips' own inertia in a take-off
    /// Hip speeds (φ̇1, φ̇4) (rad/s).
    pub dphi_rad_s: (f32, f32),
    /// The virtual leg force and torque (N, N·m) that 1 N·m at hip 1 alone and at
    /// hip 4 alone adds to the measured ones (the inverse VMC's columns).
    pub hip_unit: [(f32, f32); 2],
    /// Rotational inertia each hip motor turns besides the leg's load (kg·m²):
    /// its rotor (armature) and the links it swings (`RobotParams::hip_inertia_kgm2`).
    pub hip_inertia_kgm2: f32,
}

/// One leg's contact estimate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactEstimate {
    /// Filtered support force (N).
    pub support_n: f32,
    /// Wheel vertical acceleration (m/s²).
    pub wheel_accel_up_m_s2: f32,
    /// True while the leg is on the ground (debounced, with hysteresis).
    pub grounded: bool,
    /// True in the one period where touchdown was declared.
    pub touched_down: bool,
}

/// The hips' Coulomb friction as the support estimate sees it, fitted in flight.
///
/// A hip motor moving its leg supplies the friction's torque on top of the
/// leg's dynamics, and the torque reading shows it: through the inverse VMC it
/// reads as leg force. In 32 campaign runs of s13 the estimate of an airborne
/// leg extending in the jump's Recover read +26.7 N per N·m of hip friction
/// (correlation 0.79 over the robots' 0-0.2 N·m), one retracting in the flight
/// −20.2 N per N·m (−0.89): 3-5 N on a 0.15 N·m robot, the 3 N lift-off
/// threshold's size, so those wheels were declared off 30-150 ms late. The robot
/// does not know its friction; a body in free fall stands on nothing, so there
/// the whole support estimate is the friction's and the links' inertia's: a
/// least-squares fit of it against the friction's leg-space gain and the legs'
/// acceleration. The flights' legs only retract, and other terms (torque-reading
/// offsets, the leg's weight model) fold into the fit: on campaign robots of
/// 0.17-0.19 N·m it reads 0.05-0.09 N·m on the left legs and 0.10-0.16 on the
/// right after the first jump, and ~0 on some: a part of it, in those runs never
/// more than the robot has.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HipFriction {
    /// Σ g·g, Σ g·a, Σ a·a over the fit's samples, forgetting (g: the friction's
    /// gain, N per N·m; a: the leg's length acceleration, m/s²; times s).
    sum_gg: f32,
    sum_ga: f32,
    sum_aa: f32,
    /// Σ g·r, Σ a·r (r: the residual support, N; times s).
    sum_gr: f32,
    sum_ar: f32,
    /// The fitted friction (N·m), 0 until the fit is believed.
    friction_nm: f32,
}

impl HipFriction {
    /// The fitted hip friction (N·m).
    pub fn friction_nm(&self) -> f32 {
        self.friction_nm
    }

    /// One free-fall sample: `residual_n`, the support read with no friction
    /// model, is `gain` (N per N·m) times the friction plus the legs' links'
    /// inertia, which the estimate leaves out, times `ddl0_m_s2` (the hips
    /// accelerate the thighs: 0.2-0.3 kg of apparent mass offline on the same runs).
    /// Both are fitted, so that a braking leg's inertia is not taken for friction;
    /// only the friction is taken out.
    fn fit(&mut self, cfg: &ContactConfig, gain: f32, ddl0_m_s2: f32, residual_n: f32, dt_s: f32) {
        let keep = 1.0 - (dt_s / cfg.friction_memory_s).min(1.0);
        let (g, a, r) = (gain, ddl0_m_s2, residual_n);
        self.sum_gg = keep * self.sum_gg + g * g * dt_s;
        self.sum_ga = keep * self.sum_ga + g * a * dt_s;
        self.sum_aa = keep * self.sum_aa + a * a * dt_s;
        self.sum_gr = keep * self.sum_gr + g * r * dt_s;
        self.sum_ar = keep * self.sum_ar + a * r * dt_s;
        // 2x2 normal equations; the ridge on the inertia (1 (m/s²)² · s) leaves it
        // out of a fit of legs that never accelerate.
        let aa = self.sum_aa + 1.0;
        let det = self.sum_gg * aa - self.sum_ga * self.sum_ga;
        let fitted = (self.sum_gr * aa - self.sum_ar * self.sum_ga) / det;
        if self.sum_gg >= cfg.friction_min_excitation && fitted.is_finite() {
            self.friction_nm = fitted.clamp(0.0, cfg.friction_max_nm);
        }
        if !(self.sum_gr.is_finite() && self.sum_gg.is_finite() && self.sum_ar.is_finite() && self.sum_aa.is_finite()) {
            *self = HipFriction::default();
        }
    }
}

/// The virtual leg force and torque (N, N·m) that 1 N·m of Coulomb friction at
/// each hip adds to the measured ones: the motors supply it in the direction the
/// hips turn (smoothed sign over `friction_speed_rad_s`), through the inverse VMC.
pub fn friction_unit(
    cfg: &ContactConfig,
    jacobian: &crate::fivebar::Jacobian,
    dphi1_rad_s: f32,
    dphi4_rad_s: f32,
) -> (f32, f32) {
    let sign = |w: f32| (w / cfg.friction_speed_rad_s).clamp(-1.0, 1.0);
    jacobian.virtual_forces(sign(dphi1_rad_s), sign(dphi4_rad_s)).unwrap_or((0.0, 0.0))
}

/// liftlat (#17): the static wheel load (half the robot's weight) as the support
/// estimate reads it, measured while the robot rolls settled on both wheels: the
/// mean of the two legs' support, low-passed over `static_load_tau_s`. A robot
/// lighter than its parameters (campaign bodies ×0.85-1.15, payloads 0-0.8 kg) or
/// whose estimate reads low stands on less than the nominal load: on the default
/// campaign's robot 188 of s07b (4.43 kg of 4.64 nominal) the larger support read
/// 18-21 N rolling over the bumps, under 0.9 of the nominal 22.7 N, so every bump
/// that dropped both wheels for 10 ms took the curb reach (legs to full length),
/// which threw a wheel off the floor (a late lift-off, an off-ground false
/// positive) and rolled the body 2.7°. The measured load there is ~19.5 N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticLoad {
    load_n: f32,
    nominal_n: f32,
}

impl StaticLoad {
    /// Starts at the robot's nominal static wheel load (N).
    pub fn new(nominal_n: f32) -> Self {
        StaticLoad { load_n: nominal_n, nominal_n }
    }

    /// The measured static wheel load (N).
    pub fn load_n(&self) -> f32 {
        self.load_n
    }

    /// One period: `settled` while both legs are on the ground and the robot rolls
    /// (no jump, no edge flight or landing); otherwise the load is held.
    pub fn update(&mut self, cfg: &ContactConfig, supports_n: [f32; 2], settled: bool, dt_s: f32) {
        if !settled {
            return;
        }
        let mean = 0.5 * (supports_n[0] + supports_n[1]);
        let k = (dt_s / (cfg.static_load_tau_s + dt_s)).clamp(0.0, 1.0);
        let v = self.load_n + k * (mean - self.load_n);
        // bounded: a stuck or wild torque reading does not move the reference far
        if v.is_finite() {
            self.load_n = v.clamp(0.5 * self.nominal_n, 1.5 * self.nominal_n);
        }
    }
}

/// Support-force estimator and off-ground detector of one leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegContact {
    grounded: bool,
    timer_s: f32,
    fall_time_s: f32,
    prev_dl0: f32,
    prev_dtheta: f32,
    ddl0: LowPass,
    ddtheta: LowPass,
    support: LowPass,
    primed: bool,
    /// The leg's load has been measured (support above `touchdown_n`) since the
    /// state was last set by assumption (`hold_grounded`, start-up).
    load_seen: bool,
    /// How long the support has stayed above `touchdown_n` while grounded (s).
    load_time_s: f32,
    /// How long the leg has been declared on the ground (s), capped.
    ground_time_s: f32,
    /// The wheel's upward speed over the floor since the take-off began (m/s).
    rise_m_s: f32,
    /// Last period's L̇0 cos θ − L0 θ̇ sin θ, the hip's rise over the wheel (m/s).
    prev_hip_rise_m_s: f32,
    /// `takeoff_expected` of the last period.
    watching: bool,
    /// The hips' friction, fitted in free fall.
    friction: HipFriction,
    /// liftoff3 (#17): last period's hip speeds and their filtered derivatives (rad/s, rad/s²).
    prev_dphi: (f32, f32),
    ddphi: [LowPass; 2],
}

impl Default for LegContact {
    fn default() -> Self {
        LegContact {
            grounded: true,
            timer_s: 0.0,
            fall_time_s: 0.0,
            prev_dl0: 0.0,
            prev_dtheta: 0.0,
            ddl0: LowPass::default(),
            ddtheta: LowPass::default(),
            support: LowPass::default(),
            primed: false,
            load_seen: false,
            load_time_s: 0.0,
            ground_time_s: 0.0,
            rise_m_s: 0.0,
            prev_hip_rise_m_s: 0.0,
            watching: false,
            friction: HipFriction::default(),
            prev_dphi: (0.0, 0.0),
            ddphi: [LowPass::default(); 2],
        }
    }
}

impl LegContact {
    /// Whether the leg is on the ground.
    pub fn grounded(&self) -> bool {
        self.grounded
    }

    /// The hips' friction the estimate takes out (N·m), fitted in flight.
    pub fn hip_friction_nm(&self) -> f32 {
        self.friction.friction_nm()
    }

    /// Declares the leg on the ground and restarts the debounce (used while the
    /// motors are not balancing: without hip torque there is no support estimate).
    pub fn hold_grounded(&mut self) {
        self.grounded = true;
        self.timer_s = 0.0;
        self.fall_time_s = 0.0;
        self.load_seen = false;
        self.load_time_s = 0.0;
        self.ground_time_s = 0.0;
    }

    /// Declares the leg off the ground and restarts the debounce (used while the
    /// legs push off an edge: the wheels pressing on its corner are not a landing).
    pub fn hold_airborne(&mut self) {
        self.grounded = false;
        self.timer_s = 0.0;
    }

    /// One period: estimate F_N and advance the detector.
    pub fn update(&mut self, cfg: &ContactConfig, x: &ContactInput, dt_s: f32) -> ContactEstimate {
        if !self.primed {
            self.prev_dl0 = x.dl0_m_s;
            self.prev_dtheta = x.dtheta_rad_s;
            self.prev_dphi = x.dphi_rad_s;
            self.primed = true;
        }
        let ddl0 = self.ddl0.update((x.dl0_m_s - self.prev_dl0) / dt_s, cfg.accel_tau_s, dt_s);
        let ddtheta = self.ddtheta.update((x.dtheta_rad_s - self.prev_dtheta) / dt_s, cfg.accel_tau_s, dt_s);
        self.prev_dl0 = x.dl0_m_s;
        self.prev_dtheta = x.dtheta_rad_s;

        let (s, c) = (sin(x.theta_rad), cos(x.theta_rad));
        let l0 = x.l0_m.max(1e-3);
        let wheel_accel = x.body_accel_up_m_s2 - ddl0 * c
            + 2.0 * x.dl0_m_s * x.dtheta_rad_s * s
            + l0 * ddtheta * s
            + l0 * x.dtheta_rad_s * x.dtheta_rad_s * c;
        // the body's own acceleration moves the leg as gravity does (a
        // body in free fall carries no weight of its leg: 0, as before the statics' weight
        // came in); the leg's motion in the body moves the mass at the wheel.
        let body_share = if x.gravity_m_s2 > 0.0 { x.body_accel_up_m_s2 / x.gravity_m_s2 } else { 0.0 };
        let raw = x.force_n * c
            + x.torque_nm * s / l0
            + x.weight_below_n * (1.0 + body_share)
            + x.wheel_mass_kg * (wheel_accel - x.body_accel_up_m_s2);
        // The support that 1 N·m of hip friction reads as (N per N·m).
        let friction_gain = x.friction_unit.0 * c + x.friction_unit.1 * s / l0;

        let falling_now = x.body_accel_up_m_s2 < -cfg.free_fall_fraction * x.gravity_m_s2;
        self.fall_time_s = if falling_now { self.fall_time_s + dt_s } else { 0.0 };
        // One odd accelerometer sample is not a fall.
        let falling = self.fall_time_s >= cfg.free_fall_confirm_s;
        // Off the ground under a body in free fall, the wheel carries nothing: what
        // the estimate reads is the hips' friction.
        // Only while the legs move steadily: their acceleration moves links whose
        // inertia the estimate leaves out (±10 N as a move starts or stops).
        let steady = x.dl0_m_s.abs() > cfg.friction_fit_min_speed_m_s && ddl0.abs() < cfg.friction_fit_max_accel_m_s2;
        if !self.grounded && falling && steady && raw.is_finite() && friction_gain.is_finite() {
            self.friction.fit(cfg, friction_gain, ddl0, raw, dt_s);
        }
        let raw = raw - self.friction.friction_nm() * friction_gain;
        // liftoff3 (#17): in a take-off, what accelerates the hips' own rotors and links
        let inertia_n = self.hip_inertia_support_n(cfg, x, (s, c), l0, dt_s);
        let raw = if x.takeoff_expected { raw - inertia_n } else { raw };
        let raw = if raw.is_finite() { raw } else { 0.0 };
        let support = self.support.update(raw, cfg.force_tau_s, dt_s);
        let rising = self.update_rise(cfg, x, (s, c), dt_s);
        let at_stop = x.hip_stop_margin_rad < cfg.stop_margin_rad;
        let liftoff_n = if x.after_landing { cfg.recover_liftoff_n } else { cfg.liftoff_n };

        // Debounced, hysteretic state: the condition to leave the state must
        // hold for its debounce time.
        // "On the ground" as assumed (start-up, the end of a stand-up) is no
        // measurement: a load never seen cannot be lost. Without this, a start
        // onto legs whose first torques are still in the command latency's
        // pipeline read as a lift-off just after the wheels touched down.
        // The load counts as measured once it held as long as a touchdown must: a
        // start from the keyframe rocks the robot, and a wheel that bounces off at
        // once read 12 N for 4 ms in its flight (the leg braking, s07a, campaign
        // robots 113 and 123), then the loss of that "load" was declared 2 ms after
        // the wheel had landed again under 44 N.
        let loaded_now = self.grounded && support > cfg.touchdown_n;
        self.load_time_s = if loaded_now { self.load_time_s + dt_s } else { 0.0 };
        self.load_seen |= self.load_time_s >= cfg.touchdown_debounce_s;
        // liftoff2 (#17): a retracting leg's reading may hide load held by friction
        // (not in a take-off, where the legs retract at full torque by design)
        let hidden_n = if x.takeoff_expected { 0.0 } else { cfg.friction_allowance_nm * (-friction_gain).max(0.0) };
        let leaving = if self.grounded {
            (self.load_seen && support + hidden_n < liftoff_n && !at_stop) || rising
        } else {
            support > cfg.touchdown_n && !falling
        };
        self.timer_s = if leaving { self.timer_s + dt_s } else { 0.0 };
        // An unloaded wheel under a body in free fall is off the ground: no need to wait.
        // liftoff2 (#17): beside a loaded wheel, settled after a landing as while rolling
        let settled = self.ground_time_s >= cfg.landed_settle_s && x.other_support_landed_n > cfg.touchdown_n;
        let debounce = match (self.grounded, falling || rising) {
            (true, true) => 0.0,
            (true, false) if x.other_support_n > cfg.touchdown_n || settled => cfg.single_liftoff_debounce_s,
            (true, false) => cfg.liftoff_debounce_s,
            (false, _) => cfg.touchdown_debounce_s,
        };
        let mut touched_down = false;
        if leaving && self.timer_s >= debounce {
            self.grounded = !self.grounded;
            touched_down = self.grounded;
            self.ground_time_s = 0.0;
            self.load_seen = self.grounded;
            self.timer_s = 0.0;
        }
        if self.grounded {
            self.ground_time_s = (self.ground_time_s + dt_s).min(1.0e3);
        }
        ContactEstimate { support_n: support, wheel_accel_up_m_s2: wheel_accel, grounded: self.grounded, touched_down }
    }

    /// The support the hips' own inertia reads as (N): each hip's torque
    /// `hip_inertia_kgm2` × φ̈ through the inverse VMC. In a jump's thrust a leg
    /// whose share of the thrust is cut (the roll share, jump::LoadBalance: 24 N
    /// beside 120 N) leaves the floor while it still extends, and its hips spend
    /// their 1.5-1.8 N·m speeding up from 17 to 30 rad/s: 17-37 N of support read
    /// on a wheel in the air (s13, campaign robots 10, 21, 53 ...).
    fn hip_inertia_support_n(
        &mut self,
        cfg: &ContactConfig,
        x: &ContactInput,
        sc: (f32, f32),
        l0: f32,
        dt_s: f32,
    ) -> f32 {
        let (s, c) = sc;
        let d1 = self.ddphi[0].update((x.dphi_rad_s.0 - self.prev_dphi.0) / dt_s, cfg.accel_tau_s, dt_s);
        let d4 = self.ddphi[1].update((x.dphi_rad_s.1 - self.prev_dphi.1) / dt_s, cfg.accel_tau_s, dt_s);
        self.prev_dphi = x.dphi_rad_s;
        let gain = |u: (f32, f32)| u.0 * c + u.1 * s / l0;
        let n = x.hip_inertia_kgm2 * (d1 * gain(x.hip_unit[0]) + d4 * gain(x.hip_unit[1]));
        if n.is_finite() {
            n
        } else {
            0.0
        }
    }

    /// Integrates the wheel's rise over the floor while a take-off is expected
    /// (from 0 at its start, when the wheel stands on the floor); true once it
    /// is faster than `rise_speed_m_s`. `sc`: sin θ, cos θ.
    fn update_rise(&mut self, cfg: &ContactConfig, x: &ContactInput, sc: (f32, f32), dt_s: f32) -> bool {
        let (s, c) = sc;
        let hip_rise = x.dl0_m_s * c - x.l0_m * x.dtheta_rad_s * s;
        self.rise_m_s = if x.takeoff_expected && self.watching {
            self.rise_m_s + x.body_accel_up_m_s2 * dt_s - (hip_rise - self.prev_hip_rise_m_s)
        } else {
            0.0
        };
        if !self.rise_m_s.is_finite() {
            self.rise_m_s = 0.0;
        }
        self.watching = x.takeoff_expected;
        self.prev_hip_rise_m_s = hip_rise;
        x.takeoff_expected && self.rise_m_s > cfg.rise_speed_m_s
    }
}

/// How far the leg's nearer hip is from its mechanical stop (rad): the stops
/// sit at φ1 = π − `hip_stop_rad` and φ4 = `hip_stop_rad` (io::MotorMap).
pub fn hip_stop_margin_rad(phi1_rad: f32, phi4_rad: f32, hip_stop_rad: f32) -> f32 {
    (core::f32::consts::PI - hip_stop_rad - phi1_rad).min(phi4_rad - hip_stop_rad)
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    #[test]
    fn held_airborne_needs_a_fresh_touchdown() {
        let cfg = ContactConfig::default();
        let mut c = LegContact::default();
        for _ in 0..20 {
            c.update(&cfg, &standing(30.0), 0.002);
        }
        assert!(c.grounded());
        c.hold_airborne();
        assert!(!c.grounded());
        // Loaded again: touchdown only after its debounce, and reported once.
        let e = c.update(&cfg, &standing(30.0), 0.002);
        assert!(!e.grounded && !e.touched_down);
        let events: usize = (0..20).map(|_| usize::from(c.update(&cfg, &standing(30.0), 0.002).touched_down)).sum();
        assert_eq!(events, 1);
        assert!(c.grounded());
    }

    #[test]
    fn a_start_onto_legs_not_yet_loaded_is_no_liftoff() {
        // The first periods of a start: the body falls the last millimetres onto
        // legs whose first torques are still in the command latency's pipeline
        // (measured force 0), then the load arrives. The wheels were on the
        // ground throughout: no lift-off may be declared.
        let cfg = ContactConfig::default();
        let mut c = LegContact::default();
        let falling = ContactInput { body_accel_up_m_s2: -9.81, ..standing(0.0) };
        for _ in 0..4 {
            assert!(c.update(&cfg, &falling, 0.002).grounded, "lift-off declared before any load was measured");
        }
        for _ in 0..50 {
            assert!(c.update(&cfg, &standing(25.0), 0.002).grounded);
        }
        // Once its load was measured, losing it is a lift-off again.
        let mut n = 0;
        while c.update(&cfg, &falling, 0.002).grounded {
            n += 1;
            assert!(n < 10, "lift-off not detected after the load was seen");
        }
        // Held grounded (a stand-up), the assumption is again no measurement.
        c.hold_grounded();
        for _ in 0..10 {
            assert!(c.update(&cfg, &falling, 0.002).grounded);
        }
    }

    #[test]
    fn a_load_read_for_a_moment_after_a_start_is_not_yet_a_measured_one() {
        // s07a on campaign robot 113: started from the keyframe, a wheel bounced off at
        // once; braking its leg read 12.5 N for 4 ms in that flight, then nothing while
        // it flew on, then it landed under 44 N. A load read that briefly is no measured
        // load whose loss would be a lift-off; one held for the touchdown's debounce is.
        let cfg = ContactConfig::default();
        let run = |loaded_periods: usize| {
            let mut c = LegContact::default();
            for _ in 0..loaded_periods {
                c.update(&cfg, &standing(12.5), 0.002);
            }
            (0..10).any(|_| !c.update(&cfg, &standing(-1.8), 0.002).grounded)
        };
        assert!(!run(2), "4 ms of load read after a start made its loss a lift-off");
        assert!(run(5), "a load held 10 ms was not lost as a lift-off");
    }

    #[test]
    fn a_brief_flight_is_declared_while_it_lasts() {
        // A wheel off a bump's edge for 12 ms (6 periods), then loaded again:
        // the lift-off must be declared within the flight, not after it.
        let cfg = ContactConfig::default();
        let mut c = LegContact::default();
        for _ in 0..50 {
            c.update(&cfg, &standing(20.0), 0.002);
        }
        let unloaded = standing(-0.183 * 9.81);
        let declared = (0..6).any(|_| !c.update(&cfg, &unloaded, 0.002).grounded);
        assert!(declared, "a 12 ms flight was not declared while it lasted");
    }

    #[test]
    fn a_bounce_beside_a_loaded_wheel_is_no_liftoff_a_flight_is() {
        // The wheel unloaded for 12 ms (6 periods, a bounce off a bump) while the
        // other wheel is loaded: no lift-off, where a leg whose partner is in the air
        // too declares it within the flight. 24 ms beside a loaded wheel: declared.
        let cfg = ContactConfig::default();
        let beside = |n: usize, other_n: f32| {
            let mut c = LegContact::default();
            for _ in 0..50 {
                c.update(&cfg, &standing(20.0), 0.002);
            }
            let dip = ContactInput { other_support_n: other_n, ..standing(-1.8) };
            (0..n).any(|_| !c.update(&cfg, &dip, 0.002).grounded)
        };
        assert!(!beside(6, 25.0), "a 12 ms bounce beside a loaded wheel was declared");
        assert!(beside(6, 0.0), "a 12 ms flight with the other wheel up was not declared");
        // Off an edge the other wheel unloads too: the short debounce.
        assert!(beside(6, 8.0), "a 12 ms flight beside an unloading wheel was not declared");
        assert!(beside(12, 25.0), "a 24 ms flight beside a loaded wheel was not declared");
    }

    #[test]
    fn a_take_off_is_seen_from_the_wheel_rise_not_the_force() {
        // A jump's thrust: the body accelerates up at 30 m/s² as fast as the legs
        // extend (the wheel stays on the floor); then the legs stop extending while
        // the body flies on at 3 m/s. The force estimate still reads 100 N (the hips
        // at their no-load speed, the legs snapping straight): only the wheel's rise
        // tells the lift-off, and only while a take-off is expected.
        let cfg = ContactConfig::default();
        let run = |expected: bool| {
            let mut c = LegContact::default();
            for _ in 0..50 {
                c.update(&cfg, &standing(20.0), 0.002);
            }
            let mut dl0 = 0.0;
            for _ in 0..50 {
                dl0 += 30.0 * 0.002;
                let thrust = ContactInput {
                    dl0_m_s: dl0,
                    body_accel_up_m_s2: 30.0,
                    takeoff_expected: expected,
                    ..standing(100.0)
                };
                assert!(
                    c.update(&cfg, &thrust, 0.002).grounded,
                    "lift-off declared while the wheel stood on the floor"
                );
            }
            (0..5).position(|k| {
                let dl0 = (3.0 - 1.0 * (k + 1) as f32).max(0.0);
                let flight = ContactInput { dl0_m_s: dl0, takeoff_expected: expected, ..standing(100.0) };
                !c.update(&cfg, &flight, 0.002).grounded
            })
        };
        assert_eq!(run(true), Some(0), "the wheel rising at 1 m/s was not a lift-off at once");
        assert_eq!(run(false), None, "without a take-off expected the rise alone declared a lift-off");
    }

    #[test]
    fn a_thrust_leg_whose_hips_only_speed_up_is_off_the_ground() {
        // s13 on campaign robot 10: a leg the roll share cut to ~24 N leaves the floor
        // while it still extends; its hips spend 1.5 N·m speeding up (550 rad/s²),
        // which through the inverse VMC reads as ~24 N of support. With the hips'
        // inertia taken out it is a lift-off within the 20 ms the scenario allows.
        let cfg = ContactConfig::default();
        let inertia_kgm2 = crate::gains::ROBOT.hip_inertia_kgm2;
        let unit_n_per_nm = 16.0; // virtual leg force of 1 N·m at one hip (θ = 0)
        let accel_rad_s2 = 550.0;
        let run = |inertia: f32, takeoff_expected: bool| {
            let mut c = LegContact::default();
            for _ in 0..50 {
                c.update(&cfg, &standing(60.0), 0.002);
            }
            let mut w = 17.0;
            (0..10).position(|_| {
                w += accel_rad_s2 * 0.002;
                let hover = ContactInput {
                    takeoff_expected,
                    dphi_rad_s: (w, -w),
                    hip_unit: [(unit_n_per_nm, 0.0), (-unit_n_per_nm, 0.0)],
                    hip_inertia_kgm2: inertia,
                    other_support_n: 0.0,
                    ..standing(2.0 * inertia_kgm2 * accel_rad_s2 * unit_n_per_nm - 0.183 * 9.81)
                };
                !c.update(&cfg, &hover, 0.002).grounded
            })
        };
        let declared = run(inertia_kgm2, true);
        assert!(declared.is_some_and(|k| k < 10), "the hovering leg was not declared off: {declared:?}");
        assert_eq!(run(0.0, true), None, "without the hips' inertia the test does not show the reading");
        // Only in a take-off: elsewhere the reading is left as it was.
        assert_eq!(run(inertia_kgm2, false), None, "the hips' inertia was taken out outside a take-off");
    }

    #[test]
    fn a_hip_at_its_stop_is_no_liftoff() {
        // The stop carries load the torque reading does not show: a leg pressed into
        // it reads an unloaded wheel (the landings' compression). Away from it the
        // same reading is a lift-off.
        let cfg = ContactConfig::default();
        let run = |margin_rad: f32| {
            let mut c = LegContact::default();
            for _ in 0..50 {
                c.update(&cfg, &standing(20.0), 0.002);
            }
            let dip = ContactInput { hip_stop_margin_rad: margin_rad, ..standing(-1.8) };
            (0..20).any(|_| !c.update(&cfg, &dip, 0.002).grounded)
        };
        assert!(!run(0.01), "a leg at its hip stop declared a lift-off");
        assert!(!run(-0.04), "a leg past its stop as reported (zero offset) declared a lift-off");
        assert!(run(0.3), "an unloaded leg away from its stops was not declared off the ground");
        // The margin: the nearer hip's reported distance from its stop.
        let stop = 0.1;
        assert!((hip_stop_margin_rad(core::f32::consts::PI - stop - 0.2, stop + 0.5, stop) - 0.2).abs() < 1e-6);
        assert!((hip_stop_margin_rad(core::f32::consts::PI - stop - 0.5, stop - 0.01, stop) + 0.01).abs() < 1e-6);
    }

    #[test]
    fn hip_friction_is_fitted_in_flight_and_an_extending_leg_in_the_air_is_seen() {
        // A robot with 0.2 N·m of hip friction, 25 N per N·m as leg force while the
        // legs move (+ extending, − retracting). After a landing the leg extends with
        // its wheel in the air (the other wheel holds the body): the reading of that
        // leg is the wheel's weight held up plus the friction, 5 N, over the 3 N
        // threshold — without a friction model no lift-off is ever declared. A jump's
        // flight (free fall, legs retracting) fits the friction, and then the same
        // airborne extension is declared within 20 ms, while a loaded leg extending
        // stays on the ground.
        let cfg = ContactConfig::default();
        let (friction_nm, unit_n) = (0.2, 25.0);
        let wheel_weight_n = 0.183 * 9.81;
        let recover = |c: &mut LegContact| {
            let landed = ContactInput { friction_unit: (unit_n, 0.0), ..standing(30.0) };
            for k in 0..100 {
                // the touchdown's debounce first
                let grounded = c.update(&cfg, &landed, 0.002).grounded;
                assert!(grounded || k < 5, "a loaded extending leg declared off");
            }
            // the wheel unloads over 20 ms as the body rises off it, then leaves the floor
            for k in 0..10 {
                let load_n = 30.0 * (1.0 - (k + 1) as f32 / 10.0);
                let unloading = ContactInput { other_support_n: 30.0, ..landed };
                let unloading = ContactInput { force_n: load_n - wheel_weight_n + friction_nm * unit_n, ..unloading };
                assert!(c.update(&cfg, &unloading, 0.002).grounded || load_n < 3.0, "declared off at {load_n} N");
            }
            let air = ContactInput {
                friction_unit: (unit_n, 0.0),
                other_support_n: 30.0,
                ..standing(-wheel_weight_n + friction_nm * unit_n)
            };
            (0..50).position(|_| !c.update(&cfg, &air, 0.002).grounded)
        };
        let mut c = LegContact::default();
        for _ in 0..50 {
            c.update(&cfg, &standing(20.0), 0.002);
        }
        assert_eq!(recover(&mut c), None, "without a friction model the airborne leg reads loaded");
        // The jump: the flight, body in free fall, legs retracting for 100 ms, then still.
        let mut c = LegContact::default();
        for _ in 0..50 {
            c.update(&cfg, &standing(20.0), 0.002);
        }
        for k in 0..100 {
            let (unit, dl0_m_s) = if k < 50 { (-unit_n, -0.3) } else { (0.0, 0.0) };
            let flight = ContactInput {
                body_accel_up_m_s2: -9.81,
                friction_unit: (unit, 0.0),
                dl0_m_s,
                ..standing(friction_nm * unit)
            };
            c.update(&cfg, &flight, 0.002);
        }
        assert!(!c.grounded());
        assert!((c.hip_friction_nm() - friction_nm).abs() < 0.01, "fitted {}", c.hip_friction_nm());
        let declared = recover(&mut c);
        assert!(matches!(declared, Some(k) if k < 10), "the airborne extending leg declared at {declared:?} periods");
        // Legs still in flight carry no friction: the fit is unchanged by them, and a
        // loaded, still leg reads its load.
        let e = c.update(&cfg, &standing(20.0), 0.002);
        assert!((c.hip_friction_nm() - friction_nm).abs() < 0.01 && e.support_n > 3.0);
    }

    #[test]
    fn a_leg_settled_after_a_landing_gets_the_debounce_beside_a_loaded_wheel() {
        // liftoff2 (#17): campaign robots 10 and 157 of s13, in a jump's Cooldown
        // (the edge state still `Landed`), 0.35 s after the touchdown: a wheel
        // unloading slowly beside the loaded other one was declared with the 4 ms
        // debounce 16-20 ms before it left, onto 4.2-4.5 N. Settled, it gets the
        // 12 ms of a rolling robot; a wheel bouncing off 50 ms after its touchdown
        // is declared within 12 ms.
        let cfg = ContactConfig::default();
        let run = |cfg: &ContactConfig, on_ground_periods: usize| {
            let mut c = LegContact::default();
            c.hold_airborne();
            let landed = ContactInput { other_support_landed_n: 25.0, ..standing(20.0) };
            for _ in 0..on_ground_periods {
                c.update(cfg, &landed, 0.002);
            }
            assert!(c.grounded());
            let dip = ContactInput { other_support_landed_n: 25.0, ..standing(-1.8) };
            (0..6).any(|_| !c.update(cfg, &dip, 0.002).grounded)
        };
        assert!(!run(&cfg, 175), "a leg 0.35 s on the ground after a landing was declared off in 12 ms");
        assert!(run(&cfg, 25), "a wheel bouncing off 50 ms after its touchdown was not declared within 12 ms");
        let unsettled = ContactConfig { landed_settle_s: 1.0e9, ..cfg };
        assert!(run(&unsettled, 175), "without the settle time the 12 ms dip reads as off");
    }

    #[test]
    fn a_retracting_leg_whose_friction_holds_load_is_not_declared_off() {
        // liftoff2 (#17): campaign robot 38 of s13 in a jump's Cooldown. The leg
        // retracts under a light load; the hips' friction (0.1 N·m, not fitted)
        // holds part of it, so the support reads 4.5 − 0.1 × 20 = 2.5 N: without an
        // allowance for the unfitted friction, a lift-off of a loaded wheel. Unloaded,
        // the same retracting leg reads −2 N and is declared; an extending one (the
        // friction adds to its reading) gets no allowance.
        let cfg = ContactConfig::default();
        let unit_n = -20.0; // retracting: 1 N·m of friction reads as −20 N
        let wheel_weight_n = 0.183 * 9.81;
        let run = |cfg: &ContactConfig, load_n: f32, unit_n: f32| {
            let mut c = LegContact::default();
            for _ in 0..50 {
                c.update(cfg, &standing(20.0), 0.002);
            }
            let read_n = load_n - wheel_weight_n + 0.1 * unit_n;
            let leg = ContactInput { friction_unit: (unit_n, 0.0), dl0_m_s: -0.2, ..standing(read_n) };
            (0..25).any(|_| !c.update(cfg, &leg, 0.002).grounded)
        };
        assert!(!run(&cfg, 4.5, unit_n), "a retracting leg carrying 4.5 N was declared off the ground");
        let no_allowance = ContactConfig { friction_allowance_nm: 0.0, ..cfg };
        assert!(run(&no_allowance, 4.5, unit_n), "without the allowance the 4.5 N leg reads as off");
        assert!(run(&cfg, 0.0, unit_n), "an unloaded retracting leg was not declared off");
        assert!(run(&cfg, 0.0, 20.0), "an unloaded extending leg was not declared off");
    }

    #[test]
    fn no_friction_is_fitted_on_the_ground_or_without_leg_motion() {
        let cfg = ContactConfig::default();
        let mut c = LegContact::default();
        for _ in 0..50 {
            c.update(&cfg, &standing(20.0), 0.002);
        }
        // Loaded and moving: a support reading, not friction.
        for _ in 0..200 {
            c.update(&cfg, &ContactInput { friction_unit: (25.0, 0.0), dl0_m_s: 0.3, ..standing(20.0) }, 0.002);
        }
        assert_eq!(c.hip_friction_nm(), 0.0);
        // In free fall with the legs still: nothing to fit from.
        for _ in 0..200 {
            c.update(&cfg, &ContactInput { body_accel_up_m_s2: -9.81, ..standing(2.0) }, 0.002);
        }
        assert!(!c.grounded());
        assert_eq!(c.hip_friction_nm(), 0.0);
    }

    #[test]
    fn the_static_load_is_measured_rolling_settled_and_held_otherwise() {
        // liftlat (#17): a robot 4 % lighter than its parameters whose estimate reads
        // 19.5 N a wheel: the reference follows it while settled on both wheels and
        // holds through a flight or a landing; a wild reading moves it only so far.
        let cfg = ContactConfig::default();
        let nominal_n = 22.7;
        let mut s = StaticLoad::new(nominal_n);
        assert_eq!(s.load_n(), nominal_n);
        for _ in 0..2500 {
            s.update(&cfg, [18.5, 20.5], true, 0.002);
        }
        assert!((s.load_n() - 19.5).abs() < 0.1, "{}", s.load_n());
        for _ in 0..500 {
            s.update(&cfg, [0.0, 0.0], false, 0.002);
        }
        assert!((s.load_n() - 19.5).abs() < 0.1, "not held: {}", s.load_n());
        for _ in 0..5000 {
            s.update(&cfg, [1.0e3, f32::NAN], true, 0.002);
            s.update(&cfg, [1.0e3, 1.0e3], true, 0.002);
        }
        assert!(s.load_n().is_finite() && s.load_n() <= 1.5 * nominal_n + 1e-3);
        // a curb's corner unloads both wheels over 0.13 s: the support passes 0.9 of
        // the measured load within a period of passing 0.9 of a fixed one
        let mut c = StaticLoad::new(nominal_n);
        let passed = |fixed: bool, c: &mut StaticLoad| {
            (0..65).position(|k| {
                let f = nominal_n * (1.0 - 0.5 * k as f32 / 65.0);
                let reference = if fixed { nominal_n } else { c.load_n() };
                c.update(&cfg, [f, f], true, 0.002);
                f < 0.9 * reference
            })
        };
        let (measured, fixed) = (passed(false, &mut c), passed(true, &mut StaticLoad::new(nominal_n)));
        assert!(matches!((measured, fixed), (Some(m), Some(f)) if m <= f + 1), "{measured:?} vs {fixed:?}");
    }

    fn standing(force_n: f32) -> ContactInput {
        ContactInput {
            force_n,
            torque_nm: 0.0,
            theta_rad: 0.0,
            dtheta_rad_s: 0.0,
            l0_m: 0.18,
            dl0_m_s: 0.0,
            body_accel_up_m_s2: 0.0,
            wheel_mass_kg: 0.183,
            gravity_m_s2: 9.81,
            weight_below_n: 0.183 * 9.81,
            other_support_n: 0.0,
            other_support_landed_n: 0.0,
            hip_stop_margin_rad: 0.5,
            takeoff_expected: false,
            friction_unit: (0.0, 0.0),
            after_landing: false,
            dphi_rad_s: (0.0, 0.0),
            hip_unit: [(0.0, 0.0); 2],
            hip_inertia_kgm2: 0.0,
        }
    }

    #[test]
    fn standing_support_is_leg_force_plus_wheel_weight() {
        let cfg = ContactConfig::default();
        let mut c = LegContact::default();
        let mut e = ContactEstimate::default();
        for _ in 0..100 {
            e = c.update(&cfg, &standing(20.0), 0.002);
        }
        assert!((e.support_n - (20.0 + 0.183 * 9.81)).abs() < 1e-3, "{}", e.support_n);
        assert!(e.grounded);
    }

    #[test]
    fn the_statics_weight_is_read_standing_and_none_of_it_in_free_fall() {
        // the five-bar's weight below the leg (7.37 N at 0.18 m) with the
        // lever rule's mass at the wheel (0.715 kg) for the wheel's own acceleration
        let cfg = ContactConfig::default();
        let leg = |x: ContactInput| ContactInput { weight_below_n: 7.37, wheel_mass_kg: 0.715, ..x };
        let settle = |x: ContactInput| {
            let mut c = LegContact::default();
            (0..50).fold(ContactEstimate::default(), |_, _| c.update(&cfg, &x, 0.002))
        };
        let standing_n = settle(leg(standing(20.0))).support_n;
        assert!((standing_n - 27.37).abs() < 1e-3, "{standing_n}");
        let falling_n = settle(leg(ContactInput { body_accel_up_m_s2: -9.81, ..standing(0.0) })).support_n;
        assert!(falling_n.abs() < 1e-3, "a leg in free fall read {falling_n} N");
    }

    #[test]
    fn liftoff_needs_the_debounce_and_touchdown_the_hysteresis() {
        let cfg = ContactConfig::default();
        let mut c = LegContact::default();
        for _ in 0..50 {
            c.update(&cfg, &standing(20.0), 0.002);
        }
        // Free fall: the body accelerates at −g, the leg pushes nothing.
        let air = ContactInput { body_accel_up_m_s2: -9.81, ..standing(0.0) };
        let mut n = 0;
        while c.update(&cfg, &air, 0.002).grounded {
            n += 1;
            assert!(n < 20, "lift-off not detected within 40 ms");
        }
        assert!(n <= 4, "in free fall lift-off needs only the fall confirmation ({n} samples)");
        // A body accelerating down hard on loaded wheels (settling, a dip) stays on the ground.
        let mut e = LegContact::default();
        for _ in 0..50 {
            assert!(e.update(&cfg, &ContactInput { body_accel_up_m_s2: -7.0, ..standing(20.0) }, 0.002).grounded);
        }
        // Unloaded but not falling (a light step): the debounce applies.
        let mut d = LegContact::default();
        for _ in 0..50 {
            d.update(&cfg, &standing(20.0), 0.002);
        }
        let light = standing(-1.8);
        let mut k = 0;
        while d.update(&cfg, &light, 0.002).grounded {
            k += 1;
            assert!(k < 20);
        }
        assert!(k >= 2, "declared after {k} samples: no debounce");
        // 5 N is inside the hysteresis band: still airborne.
        for _ in 0..20 {
            assert!(!c.update(&cfg, &standing(5.0 - 1.8), 0.002).grounded);
        }
        // A large support estimate while the body is in free fall is not a touchdown.
        for _ in 0..20 {
            assert!(!c.update(&cfg, &ContactInput { body_accel_up_m_s2: -9.81, ..standing(50.0) }, 0.002).grounded);
        }
        let mut touched = false;
        for _ in 0..20 {
            let e = c.update(&cfg, &standing(30.0), 0.002);
            touched |= e.touched_down;
        }
        assert!(c.grounded() && touched);
    }
}
