//! jumpheight (#17): the thrust sized to the clearance the jump is for.
//!
//! Run to the legs' extension stop at the hips' limit, the reference robot's
//! wheels cleared 0.27 m where 0.15 m is asked (s13/s14/s15, the seed's 15 cm
//! obstacles): a longer flight than needed, which drifts further, lands harder
//! and pitches more. Here the thrust ends as soon as the body rises as fast as
//! the clearance asked (plus a margin) needs. A robot too weak to reach that
//! speed (low hip strength, a flat battery, a heavy payload) thrusts to the
//! end of the stroke at its limit, as before: the cut takes nothing from it.
//!
//! Take-off speed: with the wheels on the ground, the body and the part of the
//! legs the hips carry (`RobotParams::leg_mass_at_wheel_kg` is the rest) rise
//! at the legs' extension speed; when the thrust ends the flight's leg loop
//! pulls the wheels up, which shares that momentum with them, so the centre of
//! mass leaves at `m_above / m_total` of the body's speed and rises `v²/(2g)`.
//! Measured on the reference robot (s13, seed 0, thrust to the stop): the body
//! at 3.4 m/s, a flight of 0.47 s (2.3 m/s at the centre of mass, 0.68 of the
//! body's; the lever rule gives 0.69) and 0.27 m under the wheels
//! (2.3²/2g = 0.27 m). A thrust that ends short of the flight's leg length
//! (`JumpConfig::retract_l0_m`) sees the legs extend in the air, which lowers
//! the wheels under the centre of mass by that share of the extension: the
//! speed asked covers it.
//!
//! clearance (#17): the prediction misses by what the parameter file does not
//! know. The hips' torque keeps coming for the robot's latency after the cut
//! (~6 mm of clearance per ms, 0.5-6 ms over the default campaign), the body
//! is ±15 % heavier, a payload moves the masses: the first jump cleared
//! 0.162-0.269 m across the campaign's 200 robots, 0.211 m median, where
//! 0.165 m was aimed. [`HeightLearner`] times each flight (lift-off to
//! touchdown, which the contact estimate gives), finds the centre of mass's
//! take-off speed it took, and sizes the next thrust by what the robot did
//! against what was predicted ([`Aim::speed_scale`]), plus the height its
//! lower wheel lost to the body's roll at the flight's top ([`Aim::margin_m`]).

use super::jump::{JumpConfig, JumpState};
use crate::math::{cos, powf, sin, sqrt};
use crate::robot::RobotParams;

/// The share of a robot's mass that rises with the body while the wheels are
/// on the ground (dimensionless, 0-1): all but the wheels and the part of
/// each leg they carry. 1 for a robot without usable masses.
pub fn rising_mass_ratio(robot: &RobotParams) -> f32 {
    let below_kg = 2.0 * (robot.wheel_mass_kg + robot.leg_mass_at_wheel_kg);
    let ratio = (robot.total_mass_kg - below_kg) / robot.total_mass_kg;
    if ratio.is_finite() && ratio > 0.0 {
        ratio.min(1.0)
    } else {
        1.0
    }
}

/// How the next thrust is sized: what [`HeightLearner`] made of the flights
/// so far, or the parameter file's prediction before the first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aim {
    /// The centre of mass's take-off speed measured in flight over the one
    /// predicted from the body's speed at the cut (dimensionless): above 1,
    /// the robot leaves faster than the thrust's cut asked (latency, a lighter
    /// body), so the next cut comes earlier.
    pub speed_scale: f32,
    /// What the thrust aims above `JumpConfig::clearance_m` (m).
    pub margin_m: f32,
}

impl Aim {
    /// Before any flight: the prediction as it stands, with
    /// `JumpConfig::clearance_margin_m`.
    pub fn first(jc: &JumpConfig) -> Self {
        Self { speed_scale: 1.0, margin_m: jc.clearance_margin_m }
    }
}

/// The body's rise speed (m/s) at the end of a thrust that ends at leg
/// length `l0_m` (m) and clears `JumpConfig::clearance_m` plus
/// `aim.margin_m` under the wheels, divided by `aim.speed_scale`;
/// `f32::INFINITY` (no cut: the thrust runs to the stroke's end as before)
/// when no clearance is asked (`clearance_m` ≤ 0) or for non-finite input.
pub fn takeoff_body_speed_m_s(jc: &JumpConfig, robot: &RobotParams, aim: &Aim, l0_m: f32) -> f32 {
    let ratio = rising_mass_ratio(robot);
    let extension_m = (jc.retract_l0_m - l0_m).max(0.0);
    let height_m = jc.clearance_m + aim.margin_m;
    let rise_m = height_m + ratio * extension_m;
    let speed = sqrt(2.0 * robot.gravity_m_s2 * rise_m) / (ratio * aim.speed_scale);
    if jc.clearance_m > 0.0 && speed.is_finite() && speed > 0.0 {
        speed
    } else {
        f32::INFINITY
    }
}

/// Whether the thrust has given the body the rise the clearance needs: the
/// legs' mean rise speed (extension speed × cos θ) at their mean length is at
/// least [`takeoff_body_speed_m_s`]. `legs`: each leg's (L0 (m), L̇0 (m/s),
/// θ (rad, from the world vertical)); a missing leg or bad input: false (the
/// thrust runs to the stroke's end).
pub fn fast_enough(jc: &JumpConfig, robot: &RobotParams, aim: &Aim, legs: &[Option<(f32, f32, f32)>]) -> bool {
    let Some(mean) = mean_rise(legs) else { return false };
    mean.rise_m_s >= takeoff_body_speed_m_s(jc, robot, aim, mean.l0_m)
}

/// The legs' mean state (see [`mean_rise`]).
#[derive(Clone, Copy, Debug, PartialEq)]
struct MeanRise {
    /// Mean leg length (m).
    l0_m: f32,
    /// Mean vertical leg height, L0·cos θ (m).
    height_m: f32,
    /// Mean rise speed of the hips over the wheels, L̇0·cos θ (m/s).
    rise_m_s: f32,
}

/// The mean over `legs` ((L0 (m), L̇0 (m/s), θ (rad)) each); None for no
/// legs, a missing leg or non-finite input.
fn mean_rise(legs: &[Option<(f32, f32, f32)>]) -> Option<MeanRise> {
    let n = legs.len() as f32;
    let mut m = MeanRise { l0_m: 0.0, height_m: 0.0, rise_m_s: 0.0 };
    for leg in legs {
        let (l0, dl0, theta) = (*leg)?;
        let c = cos(theta);
        m.l0_m += l0 / n;
        m.height_m += l0 * c / n;
        m.rise_m_s += dl0 * c / n;
    }
    let finite = m.l0_m.is_finite() && m.height_m.is_finite() && m.rise_m_s.is_finite();
    (!legs.is_empty() && finite).then_some(m)
}

/// What [`HeightLearner::observe`] reads each control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Period<'a> {
    /// The jump machine's state after this period's update.
    pub state: JumpState,
    /// Each leg's (L0 (m), L̇0 (m/s), θ (rad, from the world vertical)).
    pub legs: &'a [Option<(f32, f32, f32)>],
    /// No wheel on the ground (the contact estimate).
    pub airborne: bool,
    /// The body's roll (rad).
    pub roll_rad: f32,
    /// The control period (s).
    pub dt_s: f32,
}

/// One jump as [`HeightLearner`] follows it, from the thrust's cut.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Flight {
    /// The aim the cut was made with.
    aim: Aim,
    /// The legs' mean length (m) and vertical height (m) at the cut.
    cut_l0_m: f32,
    cut_height_m: f32,
    /// Time with no wheel on the ground so far (s).
    airborne_s: f32,
    /// Σ roll·dt over that time (rad·s): the mean is the roll at the flight's
    /// top for a roll that grows steadily through it.
    roll_dt_rad_s: f32,
}

/// clearance (#17): learns each robot's jump height from its own flights
/// (see the module doc). Fed every control period by [`HeightLearner::observe`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeightLearner {
    /// The aim learned so far; None before the first flight.
    learned: Option<Aim>,
    /// The jump state of the last period.
    prev: JumpState,
    /// The flight being timed.
    flight: Option<Flight>,
}

impl Default for HeightLearner {
    fn default() -> Self {
        Self { learned: None, prev: JumpState::Idle, flight: None }
    }
}

impl HeightLearner {
    /// The aim of the next (or present) thrust.
    pub fn aim(&self, jc: &JumpConfig) -> Aim {
        self.learned.unwrap_or_else(|| Aim::first(jc))
    }

    /// One control period (see [`Period`]).
    pub fn observe(&mut self, jc: &JumpConfig, robot: &RobotParams, now: &Period) {
        let Period { state, legs, airborne, roll_rad, dt_s } = *now;
        let prev = core::mem::replace(&mut self.prev, state);
        match (prev, state) {
            // The legs the cut was decided on (this period's). Only a thrust
            // the take-off speed ended is timed: at the stroke's end the legs'
            // extension slows as the wheels are pulled up, and the speed then
            // read is no take-off speed (campaign robot 153: a scale of 1.34
            // read off its first jump, which the cut then left at 0.12 m).
            (JumpState::Thrust, JumpState::Retract) => {
                let aim = self.aim(jc);
                let by_speed = fast_enough(jc, robot, &aim, legs);
                self.flight = mean_rise(legs).filter(|_| by_speed).map(|c| Flight {
                    aim,
                    cut_l0_m: c.l0_m,
                    cut_height_m: c.height_m,
                    airborne_s: 0.0,
                    roll_dt_rad_s: 0.0,
                });
            }
            (JumpState::Land, JumpState::Recover) => {
                if let (Some(f), Some(td)) = (self.flight.take(), mean_rise(legs)) {
                    self.learn(jc, robot, &f, td.height_m);
                }
            }
            (_, JumpState::Retract | JumpState::Land) => {
                if let Some(f) = self.flight.as_mut().filter(|_| airborne) {
                    f.airborne_s += dt_s;
                    f.roll_dt_rad_s += roll_rad * dt_s;
                }
            }
            _ => self.flight = None,
        }
    }

    /// A flight of `f.airborne_s` that ended with the legs `td_height_m` (m)
    /// high: the centre of mass left at g·T/2 − Δ/T (Δ how much higher it sat
    /// over the wheels at the cut than at touchdown: the rising share of the
    /// legs' height change) and so rose v²/2g, against the rise the cut was
    /// made for (the clearance, the margin and the legs' extension in the air,
    /// as [`takeoff_body_speed_m_s`] counts them). The speed scale moves by
    /// the square root of their ratio (raised to `learn_gain`): the threshold
    /// the next cut is made at, not the model, is what is corrected, so a
    /// cut that comes late (the legs' reading jumps as the wheels leave) is
    /// made up for as well as a prediction that misses.
    fn learn(&mut self, jc: &JumpConfig, robot: &RobotParams, f: &Flight, td_height_m: f32) {
        let t_s = f.airborne_s;
        if !(t_s >= jc.learn_min_flight_s && t_s <= jc.land_timeout_s) {
            return; // no real flight (a jump that never left, a timeout)
        }
        let (ratio, g) = (rising_mass_ratio(robot), robot.gravity_m_s2);
        let com_m_s = 0.5 * g * t_s - ratio * (f.cut_height_m - td_height_m) / t_s;
        let rose_m = com_m_s * com_m_s / (2.0 * g);
        let asked_m = jc.clearance_m + f.aim.margin_m + ratio * (jc.retract_l0_m - f.cut_l0_m).max(0.0);
        // The first flight shows the robot's own miss (its latency, its masses):
        // all of it is taken; later ones differ by the jump's noise: part of it.
        let (gain, max_step) = match self.learned {
            None => (1.0, jc.learn_first_max_step),
            Some(_) => (jc.learn_gain, jc.learn_max_step),
        };
        let step = powf(rose_m / asked_m, 0.5 * gain).clamp(1.0 / max_step, max_step);
        let scale = (f.aim.speed_scale * step).clamp(jc.learn_scale_min, jc.learn_scale_max);
        let roll_top_rad = (f.roll_dt_rad_s / t_s).abs().min(jc.learn_max_roll_rad);
        let margin_m = jc.learned_margin_m + robot.half_track_m * sin(roll_top_rad);
        if com_m_s > 0.0 && scale.is_finite() && margin_m.is_finite() {
            self.learned = Some(Aim { speed_scale: scale, margin_m });
        }
    }
}

/// The leg length (m) [`JumpConfig::roll_share`] judges a leg's place in the
/// stroke by: its own `l0_m` (m), or the stroke's end once the body rises at
/// `roll_share_speed_fraction` of the take-off speed (`aim`) at that length (leg
/// extension speed `dl0_m_s` (m/s) × cos `theta_rad`): the thrust's last part,
/// which the take-off speed may end well before the stroke's second half.
pub fn roll_share_l0_m(
    jc: &JumpConfig,
    robot: &RobotParams,
    aim: &Aim,
    l0_m: f32,
    dl0_m_s: f32,
    theta_rad: f32,
) -> f32 {
    let late = dl0_m_s * cos(theta_rad) >= jc.roll_share_speed_fraction * takeoff_body_speed_m_s(jc, robot, aim, l0_m);
    if late {
        jc.thrust_end_l0_m
    } else {
        l0_m
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::float_cmp)]
mod tests {
    use super::*;
    use crate::controller::ControllerConfig;

    fn robot() -> RobotParams {
        ControllerConfig::default().robot
    }

    #[test]
    fn the_rising_mass_is_the_body_and_the_hips_share_of_the_legs() {
        let r = robot();
        let ratio = rising_mass_ratio(&r);
        let above = r.body_mass_kg + 2.0 * (r.leg_mass_kg - r.leg_mass_at_wheel_kg);
        assert!((ratio - above / r.total_mass_kg).abs() < 1e-3, "{ratio}");
        // The reference robot: 0.69 (the measured flight: 0.68 of the body's speed).
        assert!((0.6..0.75).contains(&ratio), "{ratio}");
        assert_eq!(rising_mass_ratio(&RobotParams { total_mass_kg: 0.0, ..r }), 1.0);
        assert_eq!(rising_mass_ratio(&RobotParams { total_mass_kg: f32::NAN, ..r }), 1.0);
    }

    #[test]
    fn the_take_off_speed_clears_the_height_asked() {
        let (jc, r) = (JumpConfig::default(), robot());
        let ratio = rising_mass_ratio(&r);
        let v = takeoff_body_speed_m_s(&jc, &r, &Aim::first(&jc), jc.retract_l0_m);
        // Ballistic: the centre of mass at ratio × v rises (ratio·v)²/2g.
        let rise_m = (ratio * v).powi(2) / (2.0 * r.gravity_m_s2);
        assert!((rise_m - (jc.clearance_m + jc.clearance_margin_m)).abs() < 1e-4, "{rise_m}");
        // Below the 3.4 m/s the hips reach at the stop: the cut binds on the reference robot.
        assert!(v > 2.0 && v < 3.2, "{v}");
        // Ended 5 cm short of the flight's length, the legs' extension in the air is made up for.
        let short = takeoff_body_speed_m_s(&jc, &r, &Aim::first(&jc), jc.retract_l0_m - 0.05);
        let rise_m = (ratio * short).powi(2) / (2.0 * r.gravity_m_s2);
        assert!((rise_m - ratio * 0.05 - (jc.clearance_m + jc.clearance_margin_m)).abs() < 1e-4, "{rise_m}");
        // Higher asked, faster; none asked: no cut.
        let higher = JumpConfig { clearance_m: 0.25, ..jc };
        assert!(takeoff_body_speed_m_s(&higher, &r, &Aim::first(&higher), jc.retract_l0_m) > v);
        let none = JumpConfig { clearance_m: 0.0, ..jc };
        assert_eq!(takeoff_body_speed_m_s(&none, &r, &Aim::first(&none), 0.2), f32::INFINITY);
        let below = JumpConfig { clearance_m: 0.01, clearance_margin_m: -0.05, ..jc };
        assert_eq!(
            takeoff_body_speed_m_s(&below, &r, &Aim::first(&below), jc.retract_l0_m),
            f32::INFINITY,
            "no real speed for a negative rise"
        );
        let nan = JumpConfig { clearance_m: f32::NAN, ..jc };
        assert_eq!(takeoff_body_speed_m_s(&nan, &r, &Aim::first(&nan), 0.2), f32::INFINITY);
    }

    #[test]
    fn the_thrust_ends_at_the_take_off_speed() {
        let (jc, r) = (JumpConfig::default(), robot());
        let l0 = 0.2;
        let v = takeoff_body_speed_m_s(&jc, &r, &Aim::first(&jc), l0);
        let both = |dl0: f32, theta: f32| [Some((l0, dl0, theta)), Some((l0, dl0, theta))];
        assert!(
            !fast_enough(&jc, &r, &Aim::first(&jc), &both(0.9 * v, 0.0)),
            "slower: on (a weak robot never gets past this)"
        );
        assert!(fast_enough(&jc, &r, &Aim::first(&jc), &both(1.01 * v, 0.0)));
        // Leaning, the body rises at L̇0·cos θ: the same extension speed is not yet enough.
        assert!(!fast_enough(&jc, &r, &Aim::first(&jc), &both(1.01 * v, 0.3)));
        // The mean of the legs; a missing leg, bad input or no cut asked: never.
        assert!(fast_enough(&jc, &r, &Aim::first(&jc), &[Some((l0, 1.2 * v, 0.0)), Some((l0, 0.9 * v, 0.0))]));
        assert!(!fast_enough(&jc, &r, &Aim::first(&jc), &[Some((l0, 2.0 * v, 0.0)), None]));
        assert!(!fast_enough(&jc, &r, &Aim::first(&jc), &both(f32::NAN, 0.0)));
        assert!(!fast_enough(&jc, &r, &Aim::first(&jc), &[]));
        let none = JumpConfig { clearance_m: 0.0, ..jc };
        assert!(!fast_enough(&none, &r, &Aim::first(&none), &both(100.0, 0.0)));
    }

    #[test]
    fn the_near_legs_easing_starts_in_the_thrusts_last_part() {
        let (jc, r) = (JumpConfig::default(), robot());
        let l0 = 0.15; // short of the stroke's middle
        let v = takeoff_body_speed_m_s(&jc, &r, &Aim::first(&jc), l0);
        assert_eq!(
            jc.roll_share(0, roll_share_l0_m(&jc, &r, &Aim::first(&jc), l0, 0.3 * v, 0.0), 0.1),
            None,
            "early: the legs together"
        );
        let late = roll_share_l0_m(&jc, &r, &Aim::first(&jc), l0, jc.roll_share_speed_fraction * v + 0.01, 0.0);
        assert_eq!(late, jc.thrust_end_l0_m);
        assert!(jc.roll_share(0, late, 0.1).is_some_and(|s| s < 1.0), "the near leg eases off");
        // Past the middle of the stroke as before; no cut asked or bad input: by length alone.
        assert_eq!(roll_share_l0_m(&jc, &r, &Aim::first(&jc), 0.22, 0.0, 0.0), 0.22);
        let none = JumpConfig { clearance_m: 0.0, ..jc };
        assert_eq!(roll_share_l0_m(&none, &r, &Aim::first(&none), l0, 100.0, 0.0), l0);
        assert_eq!(roll_share_l0_m(&jc, &r, &Aim::first(&jc), l0, f32::NAN, 0.0), l0);
    }

    /// One jump through the learner: a cut at `cut_m_s` (both legs, upright,
    /// at `cut_l0`), `flight_s` in the air rolled `roll_rad`, touchdown with
    /// the legs at the cut's length (Δ = 0).
    fn fly(h: &mut HeightLearner, jc: &JumpConfig, r: &RobotParams, cut_m_s: f32, flight_s: f32, roll_rad: f32) {
        let dt_s = 0.002;
        let cut_l0 = 0.2;
        let legs = [Some((cut_l0, cut_m_s, 0.0)); 2];
        let mut period = |state, airborne| {
            h.observe(jc, r, &Period { state, legs: &legs, airborne, roll_rad, dt_s });
        };
        period(JumpState::Thrust, false);
        period(JumpState::Retract, false);
        for _ in 0..(flight_s / dt_s).round() as usize {
            period(JumpState::Land, true);
        }
        period(JumpState::Recover, false);
    }

    /// The flight time of a centre of mass leaving at `com_m_s` and landing
    /// at the height it left from.
    fn flight_s(r: &RobotParams, com_m_s: f32) -> f32 {
        2.0 * com_m_s / r.gravity_m_s2
    }

    #[test]
    fn a_flight_higher_than_asked_cuts_the_next_thrust_earlier() {
        let (jc, r) = (JumpConfig::default(), robot());
        let ratio = rising_mass_ratio(&r);
        let first = Aim::first(&jc);
        let cut = takeoff_body_speed_m_s(&jc, &r, &first, 0.2) * 1.001;
        let mut h = HeightLearner::default();
        assert_eq!(h.aim(&jc), first, "before a flight: the prediction");
        // The robot left 4 % faster than predicted (its latency): 8 % higher.
        fly(&mut h, &jc, &r, cut, flight_s(&r, 1.04 * ratio * cut), 0.0);
        let aim = h.aim(&jc);
        // The first flight's miss is taken whole (within learn_first_max_step).
        assert!((aim.speed_scale - 1.04).abs() < 0.005, "{aim:?}");
        assert!((aim.margin_m - jc.learned_margin_m).abs() < 1e-4, "{aim:?}");
        // Repeated, the scale settles where the flight rises what the cut asked.
        for _ in 0..30 {
            let cut = takeoff_body_speed_m_s(&jc, &r, &h.aim(&jc), 0.2) * 1.001;
            fly(&mut h, &jc, &r, cut, flight_s(&r, 1.04 * ratio * cut), 0.0);
        }
        assert!((h.aim(&jc).speed_scale - 1.04).abs() < 0.005, "{:?}", h.aim(&jc));
        // A flight lower than asked (a push): the next cut comes later, a bounded step.
        let before = h.aim(&jc).speed_scale;
        let cut = takeoff_body_speed_m_s(&jc, &r, &h.aim(&jc), 0.2) * 1.001;
        fly(&mut h, &jc, &r, cut, flight_s(&r, 0.7 * ratio * cut), 0.0);
        let after = h.aim(&jc).speed_scale;
        assert!(after < before && after >= before / jc.learn_max_step - 1e-5, "{before} -> {after}");
    }

    #[test]
    fn the_roll_at_the_top_of_the_flight_is_aimed_over() {
        let (jc, r) = (JumpConfig::default(), robot());
        let cut = takeoff_body_speed_m_s(&jc, &r, &Aim::first(&jc), 0.2) * 1.001;
        let mut h = HeightLearner::default();
        fly(&mut h, &jc, &r, cut, flight_s(&r, rising_mass_ratio(&r) * cut), -0.1);
        let lower_wheel_m = r.half_track_m * sin(0.1);
        assert!((h.aim(&jc).margin_m - jc.learned_margin_m - lower_wheel_m).abs() < 1e-4, "{:?}", h.aim(&jc));
    }

    #[test]
    fn only_a_flight_the_take_off_speed_ended_teaches() {
        let (jc, r) = (JumpConfig::default(), robot());
        let first = Aim::first(&jc);
        let v = takeoff_body_speed_m_s(&jc, &r, &first, 0.2);
        let mut h = HeightLearner::default();
        // Cut at the stroke's end, slower than the take-off speed: nothing learned.
        fly(&mut h, &jc, &r, 0.9 * v, 0.45, 0.0);
        assert_eq!(h.aim(&jc), first);
        // A jump that barely left the ground, or never landed: nothing either.
        fly(&mut h, &jc, &r, 1.01 * v, 0.5 * jc.learn_min_flight_s, 0.0);
        fly(&mut h, &jc, &r, 1.01 * v, 1.5 * jc.land_timeout_s, 0.0);
        assert_eq!(h.aim(&jc), first);
        // An aborted jump forgets its cut.
        let legs = [Some((0.2, 1.01 * v, 0.0)); 2];
        let period = |state, airborne| Period { state, legs: &legs, airborne, roll_rad: 0.0, dt_s: 0.3 };
        let aborted = [
            (JumpState::Thrust, false),
            (JumpState::Retract, true),
            (JumpState::Idle, false),
            (JumpState::Land, true),
            (JumpState::Recover, false),
        ];
        for (state, airborne) in aborted {
            h.observe(&jc, &r, &period(state, airborne));
        }
        assert_eq!(h.aim(&jc), first);
    }
}
