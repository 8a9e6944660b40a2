//! The stand-up from lying, driven by measured state (#17 campaign robots).
//!
//! The stand-up is the balance law with three changes, all read from the
//! measured body rather than a clock:
//!
//! - the pitch reference walks to the set point at the rise rate, and while a
//!   leg is not yet under the body it never leads the measured pitch by more
//!   than `rise_pitch_lead_rad`: lying, the law's pitch term (~65 N·m/rad of
//!   leg torque) opposes the leg-angle term that swings the legs under the
//!   body, and a reference that ran ahead of a body slowed by a load behind the
//!   axle or hip friction reversed the swing — the legs went forward, the body
//!   stayed on its bumper (once the legs are under it, the ramp's pace: held
//!   to the body all the way up, robots that rose anyway overshot more);
//! - a leg not yet under the body gets a bounded wheel torque (session 5's
//!   bound; taking it away while the wheel slipped got no low-μ robot of the
//!   campaign up and cost others overshoot, so it is not done). The bound is
//!   3 N·m, not 1.5 (lowmu, #17): with 1.5 the legs of a heavy rear-loaded
//!   robot came under the body late and the bound's end released the LQR's
//!   whole 6-9 N·m at once (the default campaign's pitch overshoot on robots
//!   48, 55, 88, 156, 163, 167: 1.1-5.9 deg; now within 1 deg);
//! - a robot lying on its rear bumper rises only where the floor's friction
//!   μ reaches d/h, its centre of mass's lean over the wheels (d behind the
//!   contact, h above it): with the bumper off the ground the wheels' friction
//!   (≤ μN, h below the CoM) must turn the robot against the normal force's
//!   moment N·d. Lying, d/h is 0.44 on the nominal robot and up to 0.72 with a
//!   rear payload; every pose the hips reach with the bumper down is worse
//!   (they can only lift the body's front, which turns it further nose-up).
//!   Of these variants only the pitch lead at 0.03 rad rose one robot below
//!   the bound (robot 28, 0.03 under it), at the cost of others' overshoot
//!   (README, Limits): the wheels at 0.5-6 N·m, the lead at 0.03 or 0.1 rad
//!   (0 on robot 25), the legs held short while out, the hips alone swinging
//!   the legs under the body with the wheels free (robot 25: the reaction
//!   tips the body over its bumper);
//! - while the robot moves, the set point is held toward the side the rise
//!   came from, in proportion to the speed (`Rise::update_hold`): rising from
//!   its rear bumper the robot rolls back (the wheels swing the legs under the
//!   body), a rear-loaded or heavy one at up to 1.7 m/s, and the lean that
//!   brakes that travel put the body 2-3 deg past upright at a set point of 0
//!   (the default campaign's pitch overshoot, 46 of 200 robots); held, the
//!   legs take the lean and the body arrives at upright as the robot stops;
//! - the legs' length reference walks at `rise_leg_rate_m_s` (0.25 m/s, not
//!   the balance's 0.4; `Controller::leg_length_reference`): pushed up at 0.4
//!   as the body turned upright, a rear-loaded robot hopped off its wheels
//!   (legs at their extension stop) and turned on past upright;
//! - the hand-over to balance comes when the body is near its set point and
//!   still, and the legs are under it and still — wherever the robot's own
//!   centre of mass puts them (a load behind the axle balances with the legs
//!   several degrees off vertical, which the old `|θ| small` test never saw).

use super::config::StandUpConfig;
use super::filters::clamp;

/// The rise's direction, fixed when the stand-up starts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rise {
    /// +1 when the set point lies above the pitch the robot started at, −1 below.
    toward: f32,
    /// The set point's offset while the robot brakes the travel of the rise (rad).
    hold_rad: f32,
    /// |set point − pitch| when the rise started (rad).
    start_err_rad: f32,
}

impl Rise {
    /// A rise from `pitch_rad` to `target_rad`.
    pub fn start(pitch_rad: f32, target_rad: f32) -> Self {
        Rise {
            toward: if target_rad >= pitch_rad { 1.0 } else { -1.0 },
            hold_rad: 0.0,
            start_err_rad: (target_rad - pitch_rad).abs(),
        }
    }

    /// The set point's offset at speed `v_m_s` (forward positive): against the
    /// speed, as the lean that brakes it, but only toward the side the rise
    /// came from (it keeps the body from crossing upright; a robot driving the
    /// other way brakes with a lean on that side, which is no overshoot).
    pub fn update_hold(&mut self, cfg: &StandUpConfig, v_m_s: f32) {
        let hold = clamp(-cfg.rise_hold_rad_per_m_s * v_m_s, cfg.rise_hold_max_rad);
        self.hold_rad = if hold * self.toward > 0.0 { 0.0 } else { hold };
    }

    /// The offset of the set point the rise walks to (rad; see `update_hold`).
    pub fn hold_rad(&self) -> f32 {
        self.hold_rad
    }

    /// The hold the hand-over waits out (rad, `StandUpConfig::done_hold_rad`):
    /// the rise's own, when it started from lying. A rise that started within
    /// the hand-over's angle of its set point (enabled standing) has no travel
    /// of its own to brake: a speed the robot has then came from elsewhere
    /// (rolling when enabled), and the hand-over does not wait for it.
    pub fn travel_hold_rad(&self, cfg: &StandUpConfig) -> f32 {
        if self.from_lying(cfg) {
            self.hold_rad
        } else {
            0.0
        }
    }

    /// The rise started beyond the hand-over's angle of its set point (from lying, not
    /// enabled standing): it has a travel of its own (`travel_hold_rad`).
    pub fn from_lying(&self, cfg: &StandUpConfig) -> bool {
        self.start_err_rad > cfg.done_angle_rad
    }

    /// The pitch reference of the rise (rad): `ref_rad` held to at most
    /// `lead_rad` ahead of the measured pitch in the rise's direction. Behind
    /// the body it stays free: a body that falls toward (or past) the set
    /// point faster than the ramp is held back by the law, not pulled on.
    pub fn reference(&self, ref_rad: f32, pitch_rad: f32, lead_rad: f32) -> f32 {
        if self.toward * (ref_rad - pitch_rad) > lead_rad {
            pitch_rad + self.toward * lead_rad
        } else {
            ref_rad
        }
    }
}

/// The wheel torque of a leg during the stand-up (N·m): bounded while the leg
/// is further than `rise_lying_theta_rad` from under the body.
pub fn bound_wheel(cfg: &StandUpConfig, torque_nm: f32, theta_rad: f32) -> f32 {
    if theta_rad.abs() > cfg.rise_lying_theta_rad {
        clamp(torque_nm, cfg.rise_lying_wheel_max_nm)
    } else {
        torque_nm
    }
}

/// The measured state the hand-over to balance is judged on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RiseState {
    /// Pitch minus its set point (rad).
    pub pitch_err_rad: f32,
    /// Pitch rate (rad/s).
    pub pitch_rate_rad_s: f32,
    /// Per leg: leg angle (rad) and its rate (rad/s).
    pub theta_rad: [f32; 2],
    /// See `theta_rad`.
    pub dtheta_rad_s: [f32; 2],
    /// The set point's hold against the rise's travel (rad, `Rise::travel_hold_rad`).
    pub hold_rad: f32,
}

/// Stood up: the body near its set point and still, the legs under it and
/// still, and the rise's travel braked (the hold nearly gone: the balance
/// has none).
pub fn stood_up(cfg: &StandUpConfig, s: &RiseState) -> bool {
    s.hold_rad.abs() < cfg.done_hold_rad
        && s.pitch_err_rad.abs() < cfg.done_angle_rad
        && s.pitch_rate_rad_s.abs() < cfg.done_rate_rad_s
        && s.theta_rad.iter().all(|t| t.abs() < cfg.done_leg_theta_rad)
        && s.dtheta_rad_s.iter().all(|r| r.abs() < cfg.done_leg_rate_rad_s)
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;
    use crate::controller::ControllerConfig;

    fn cfg() -> StandUpConfig {
        ControllerConfig::default().standup
    }

    #[test]
    fn the_reference_never_leads_the_body_by_more_than_the_lead() {
        // Lying nose-up at 0.66 rad, the set point 0: the reference may be at most 0.03 below the body.
        let down = Rise::start(0.66, 0.0);
        assert!((down.reference(0.2, 0.66, 0.03) - 0.63).abs() < 1e-6);
        // Within the lead it is left alone, and behind the body (above it) too.
        assert_eq!(down.reference(0.65, 0.66, 0.03), 0.65);
        assert_eq!(down.reference(0.7, 0.66, 0.03), 0.7);
        // A body past the set point leaves the reference at the set point (the law brings it back).
        assert_eq!(down.reference(0.0, -0.1, 0.03), 0.0);
        // The other way round (lying nose-down, the set point above).
        let up = Rise::start(-0.5, 0.0);
        assert!((up.reference(0.0, -0.5, 0.03) + 0.47).abs() < 1e-6);
        assert_eq!(up.reference(-0.6, -0.5, 0.03), -0.6);
        assert_eq!(up.reference(0.0, 0.1, 0.03), 0.0);
    }

    #[test]
    fn the_set_point_is_held_against_the_travel_on_the_side_the_rise_came_from() {
        let c = cfg();
        // Rising from the rear bumper (nose-up, set point below) while rolling back at 0.6 m/s:
        // the set point is held nose-up, in proportion, up to its bound.
        let mut down = Rise::start(0.66, 0.0);
        down.update_hold(&c, -0.6);
        assert!((down.hold_rad() - 0.6 * c.rise_hold_rad_per_m_s).abs() < 1e-6);
        down.update_hold(&c, -50.0);
        assert_eq!(down.hold_rad(), c.rise_hold_max_rad);
        // Rolling forward would hold it past upright: nothing.
        down.update_hold(&c, 0.6);
        assert_eq!(down.hold_rad(), 0.0);
        // Standing still: nothing; a bad speed gives nothing either.
        down.update_hold(&c, 0.0);
        assert_eq!(down.hold_rad(), 0.0);
        down.update_hold(&c, f32::NAN);
        assert_eq!(down.hold_rad(), 0.0);
        // Rising from the front bumper (nose-down) while rolling forward: held nose-down.
        let mut up = Rise::start(-0.5, 0.0);
        up.update_hold(&c, 0.6);
        assert!((up.hold_rad() + 0.6 * c.rise_hold_rad_per_m_s).abs() < 1e-6);
        assert_eq!(up.travel_hold_rad(&c), up.hold_rad(), "from lying the hand-over waits it out");
        up.update_hold(&c, -0.6);
        assert_eq!(up.hold_rad(), 0.0);
        // Enabled standing and rolling: a hold, but no travel of the rise's own to wait for.
        let mut standing = Rise::start(0.5 * c.done_angle_rad, 0.0);
        standing.update_hold(&c, -0.6);
        assert!(standing.hold_rad() > 0.0);
        assert_eq!(standing.travel_hold_rad(&c), 0.0);
    }

    #[test]
    fn a_leg_out_gets_a_bounded_wheel_torque() {
        let c = cfg();
        let out = c.rise_lying_theta_rad + 0.1;
        assert_eq!(bound_wheel(&c, -9.0, -out), -c.rise_lying_wheel_max_nm);
        assert_eq!(bound_wheel(&c, 9.0, out), c.rise_lying_wheel_max_nm);
        assert_eq!(bound_wheel(&c, f32::NAN, out), 0.0);
        // Under the body the balance law's torque passes unchanged.
        assert_eq!(bound_wheel(&c, -5.0, 0.5 * c.rise_lying_theta_rad), -5.0);
    }

    #[test]
    fn hands_over_when_still_wherever_the_legs_balance() {
        let c = cfg();
        // A load behind the axle: legs 9 degrees off vertical, body upright and still.
        let still = RiseState {
            pitch_err_rad: 0.01,
            pitch_rate_rad_s: 0.05,
            theta_rad: [0.16, 0.16],
            dtheta_rad_s: [0.02, -0.02],
            hold_rad: 0.0,
        };
        assert!(stood_up(&c, &still));
        // Still braking the rise's travel (robot 29: 0.07 rad of hold at 0.68 m/s): not yet.
        assert!(!stood_up(&c, &RiseState { hold_rad: 2.0 * c.done_hold_rad, ..still }));
        assert!(stood_up(&c, &RiseState { hold_rad: 0.5 * c.done_hold_rad, ..still }));
        assert!(!stood_up(&c, &RiseState { pitch_rate_rad_s: 2.0 * c.done_rate_rad_s, ..still }));
        assert!(!stood_up(&c, &RiseState { pitch_err_rad: 2.0 * c.done_angle_rad, ..still }));
        assert!(!stood_up(&c, &RiseState { dtheta_rad_s: [0.0, 2.0 * c.done_leg_rate_rad_s], ..still }));
        assert!(!stood_up(&c, &RiseState { theta_rad: [c.done_leg_theta_rad + 0.01, 0.0], ..still }));
        assert!(!stood_up(&c, &RiseState { pitch_err_rad: f32::NAN, ..still }));
    }
}
