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

use super::jump::JumpConfig;
use crate::math::{cos, sqrt};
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

/// The body's rise speed (m/s) at the end of a thrust that ends at leg
/// length `l0_m` (m) and clears `JumpConfig::clearance_m` plus
/// `clearance_margin_m` under the wheels; `f32::INFINITY` (no cut: the thrust
/// runs to the stroke's end as before) when no clearance is asked
/// (`clearance_m` ≤ 0) or for non-finite input.
pub fn takeoff_body_speed_m_s(jc: &JumpConfig, robot: &RobotParams, l0_m: f32) -> f32 {
    let ratio = rising_mass_ratio(robot);
    let extension_m = (jc.retract_l0_m - l0_m).max(0.0);
    let height_m = jc.clearance_m + jc.clearance_margin_m;
    let rise_m = height_m + ratio * extension_m;
    let speed = sqrt(2.0 * robot.gravity_m_s2 * rise_m) / ratio;
    if jc.clearance_m > 0.0 && speed.is_finite() {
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
pub fn fast_enough(jc: &JumpConfig, robot: &RobotParams, legs: &[Option<(f32, f32, f32)>]) -> bool {
    let n = legs.len() as f32;
    let (mut l0_m, mut rise_m_s) = (0.0, 0.0);
    for leg in legs {
        let Some((l0, dl0, theta)) = *leg else { return false };
        l0_m += l0 / n;
        rise_m_s += dl0 * cos(theta) / n;
    }
    !legs.is_empty() && rise_m_s >= takeoff_body_speed_m_s(jc, robot, l0_m)
}

/// The leg length (m) [`JumpConfig::roll_share`] judges a leg's place in the
/// stroke by: its own `l0_m` (m), or the stroke's end once the body rises at
/// `roll_share_speed_fraction` of the take-off speed at that length (leg
/// extension speed `dl0_m_s` (m/s) × cos `theta_rad`): the thrust's last part,
/// which the take-off speed may end well before the stroke's second half.
pub fn roll_share_l0_m(jc: &JumpConfig, robot: &RobotParams, l0_m: f32, dl0_m_s: f32, theta_rad: f32) -> f32 {
    let late = dl0_m_s * cos(theta_rad) >= jc.roll_share_speed_fraction * takeoff_body_speed_m_s(jc, robot, l0_m);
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
        let v = takeoff_body_speed_m_s(&jc, &r, jc.retract_l0_m);
        // Ballistic: the centre of mass at ratio × v rises (ratio·v)²/2g.
        let rise_m = (ratio * v).powi(2) / (2.0 * r.gravity_m_s2);
        assert!((rise_m - (jc.clearance_m + jc.clearance_margin_m)).abs() < 1e-4, "{rise_m}");
        // Below the 3.4 m/s the hips reach at the stop: the cut binds on the reference robot.
        assert!(v > 2.0 && v < 3.2, "{v}");
        // Ended 5 cm short of the flight's length, the legs' extension in the air is made up for.
        let short = takeoff_body_speed_m_s(&jc, &r, jc.retract_l0_m - 0.05);
        let rise_m = (ratio * short).powi(2) / (2.0 * r.gravity_m_s2);
        assert!((rise_m - ratio * 0.05 - (jc.clearance_m + jc.clearance_margin_m)).abs() < 1e-4, "{rise_m}");
        // Higher asked, faster; none asked: no cut.
        let higher = JumpConfig { clearance_m: 0.25, ..jc };
        assert!(takeoff_body_speed_m_s(&higher, &r, jc.retract_l0_m) > v);
        let none = JumpConfig { clearance_m: 0.0, ..jc };
        assert_eq!(takeoff_body_speed_m_s(&none, &r, 0.2), f32::INFINITY);
        let below = JumpConfig { clearance_m: 0.01, clearance_margin_m: -0.05, ..jc };
        assert_eq!(
            takeoff_body_speed_m_s(&below, &r, jc.retract_l0_m),
            f32::INFINITY,
            "no real speed for a negative rise"
        );
        assert_eq!(takeoff_body_speed_m_s(&JumpConfig { clearance_m: f32::NAN, ..jc }, &r, 0.2), f32::INFINITY);
    }

    #[test]
    fn the_thrust_ends_at_the_take_off_speed() {
        let (jc, r) = (JumpConfig::default(), robot());
        let l0 = 0.2;
        let v = takeoff_body_speed_m_s(&jc, &r, l0);
        let both = |dl0: f32, theta: f32| [Some((l0, dl0, theta)), Some((l0, dl0, theta))];
        assert!(!fast_enough(&jc, &r, &both(0.9 * v, 0.0)), "slower: on (a weak robot never gets past this)");
        assert!(fast_enough(&jc, &r, &both(1.01 * v, 0.0)));
        // Leaning, the body rises at L̇0·cos θ: the same extension speed is not yet enough.
        assert!(!fast_enough(&jc, &r, &both(1.01 * v, 0.3)));
        // The mean of the legs; a missing leg, bad input or no cut asked: never.
        assert!(fast_enough(&jc, &r, &[Some((l0, 1.2 * v, 0.0)), Some((l0, 0.9 * v, 0.0))]));
        assert!(!fast_enough(&jc, &r, &[Some((l0, 2.0 * v, 0.0)), None]));
        assert!(!fast_enough(&jc, &r, &both(f32::NAN, 0.0)));
        assert!(!fast_enough(&jc, &r, &[]));
        let none = JumpConfig { clearance_m: 0.0, ..jc };
        assert!(!fast_enough(&none, &r, &both(100.0, 0.0)));
    }

    #[test]
    fn the_near_legs_easing_starts_in_the_thrusts_last_part() {
        let (jc, r) = (JumpConfig::default(), robot());
        let l0 = 0.15; // short of the stroke's middle
        let v = takeoff_body_speed_m_s(&jc, &r, l0);
        assert_eq!(jc.roll_share(0, roll_share_l0_m(&jc, &r, l0, 0.3 * v, 0.0), 0.1), None, "early: the legs together");
        let late = roll_share_l0_m(&jc, &r, l0, jc.roll_share_speed_fraction * v + 0.01, 0.0);
        assert_eq!(late, jc.thrust_end_l0_m);
        assert!(jc.roll_share(0, late, 0.1).is_some_and(|s| s < 1.0), "the near leg eases off");
        // Past the middle of the stroke as before; no cut asked or bad input: by length alone.
        assert_eq!(roll_share_l0_m(&jc, &r, 0.22, 0.0, 0.0), 0.22);
        let none = JumpConfig { clearance_m: 0.0, ..jc };
        assert_eq!(roll_share_l0_m(&none, &r, l0, 100.0, 0.0), l0);
        assert_eq!(roll_share_l0_m(&jc, &r, l0, f32::NAN, 0.0), l0);
    }
}
