//! sidedrift (#17): a take-off that does not throw the robot sideways.
//!
//! A robot whose centre of mass is off to a side of its wheels jumps with roll
//! momentum it cannot keep: the wheels and shanks, still on the ground while
//! the rest rises, move relative to a centre of mass that is not between them
//! (≈ m_wheels · offset · extension speed). The legs' extension stop, in the air,
//! hands that momentum to the whole robot (20-24 deg of roll at touchdown
//! before legstop). legstop (`JumpConfig::thrust_roll_gain`) cancels it on the
//! ground: the leg on the centre of mass's side eases off late in the stroke, so
//! the body rolls toward that side at lift-off (−50 deg/s on campaign robot 8)
//! against the legs' momentum. But on the ground the wheels cannot slide
//! sideways, so a body rolling at ω with its centre of mass H above them moves
//! sideways at H·ω (truth, robot 8: 0.05 → 0.23 m/s in the last 12 ms, the far
//! wheel pushing alone): 6-7.5 cm per jump that no wheel can roll back.
//!
//! Pinned wheels and legs along the body's z axis put the centre of mass at
//! y_w − H·sin φ over the wheels, so at lift-off it moves sideways at
//! −Ḣ·φ − H·ω: a body rolled by φ = −H·ω/Ḣ the other way pushes along its tilted
//! legs just as much sideways the other way, and the take-off is straight up
//! with the roll momentum legstop needs. The crouch therefore rolls the body
//! toward the light side (the heavy side's leg longer) by an angle in
//! proportion to the load imbalance it stood with, the thrust extends both legs
//! from those lengths together, and the flight keeps them, so that the body
//! flies rolled by about that angle with both wheels level under it: the
//! landing rights it over the wheels, the way back of the sideways offset the
//! crouch's roll made.

use super::jump::JumpState;

/// Tuning of the rolled crouch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpRollConfig {
    /// The crouch's roll reference per unit of load imbalance (rad; the
    /// imbalance is (left − right) / (left + right) of the wheels' support
    /// standing, positive when the left carries more, and a positive roll
    /// lifts the left side). 0 crouches level. 0.5: s13 on default-campaign
    /// samples 0-111 (62 unpushed, 50 pushed) passed 95 of 112 runs (79 level;
    /// drift failures 24 -> 7; 96 and 8 with `flight_offset_m`), at 0.65: 90
    /// (8), at 0.8 (samples 0-47 and 8
    /// more): as 0.5 on the drift, more of the pushed runs' landings and
    /// lift-off detection failed. Robot 8 (imbalance ~0.08) wants ~0.8 to leave
    /// with no sideways speed at all (0.8: 0.01 m/s, 0.5: 0.12 m/s, level: 0.23), but a rolled
    /// crouch has legs of unequal length whose per-leg balance leans them
    /// unequally (robot 0: θ −0.22 / −0.13 rad, a slow yaw, crouches that time out).
    pub roll_per_imbalance_rad: f32,
    /// The crouch's roll reference is at most this (rad): 0.06 rad over the
    /// 0.32 m track is 2 cm of leg-length difference, which the longer leg's
    /// stroke gives up (robot 36 at 6.4 deg reached its extension stop at lift-off).
    pub max_roll_rad: f32,
    /// The crouch's roll reference walks to its value at this rate (rad/s): stepped
    /// at the crouch's start, the roll loop drove the light side's leg down alone, at
    /// 0.8 m/s, to the bottom of its stroke (campaign robot 34: the legs split, θ rates
    /// −1.65 / +0.23 rad/s, and the crouch yawed the robot 0.12 rad).
    pub roll_rate_rad_s: f32,
}

impl JumpRollConfig {
    /// The rolled crouch's tuning (the default; `Controller(rolled_crouch=False)` crouches level).
    pub const ROLLED: JumpRollConfig =
        JumpRollConfig { roll_per_imbalance_rad: 0.5, max_roll_rad: 0.06, roll_rate_rad_s: 0.3 };
}

/// On by default (#17): on the default campaign's 200 robots (s13 alone, same build otherwise)
/// the rolled crouch takes s13 from 161 to 175 passing runs (unpushed 82 -> 99 of 105, drift
/// failures 20 -> 3; pushed 79 -> 76 of 95). Two campaign robots are worse and carry strict
/// xfails: robot 0 (`test_landing_bounce`) lands at 9.1 deg of pitch (5.0 deg crouched level),
/// robot 115 (`test_jump_home`) rolls 0.175 m away after its landings (< 0.1 m level).
impl Default for JumpRollConfig {
    fn default() -> Self {
        Self::ROLLED
    }
}

/// What the jump keeps for the rolled crouch and thrust.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JumpRoll {
    /// The load imbalance standing, when the jump was asked for (dimensionless).
    imbalance: f32,
    /// Right leg's length minus the left's when the thrust began (m).
    thrust_dl_m: f32,
    /// The crouch's roll reference so far (rad), walking to its value (`JumpRollConfig::roll_rate_rad_s`).
    roll_rad: f32,
}

impl JumpRoll {
    /// A jump was asked for: the wheels' load `imbalance` standing (see `JumpRollConfig`).
    pub fn begin(&mut self, imbalance: f32) {
        let imbalance = if imbalance.is_finite() { imbalance.clamp(-1.0, 1.0) } else { 0.0 };
        *self = JumpRoll { imbalance, thrust_dl_m: 0.0, roll_rad: 0.0 };
    }

    /// Whether the crouch rolls the body now. Its light side's leg ends on the bottom
    /// of its stroke ~20 ms before the other (campaign robot 34: at 0.127 m, 1.4 cm
    /// short of the other): there the split's hip torque cannot bring the legs' angles
    /// together (0.156 / 0.226 rad), and each wheel's balance terms on its own leg's
    /// angle drove the wheels apart: the crouch yawed the robot 0.1 rad, the flight
    /// spun it back 0.2 rad and the travel estimate lost 5-6 cm a jump, which the
    /// landings rolled home (robots 34 and 115: 0.26-0.74 m). In a rolled crouch the
    /// wheels balance on the legs' mean.
    pub fn rolled(&self) -> bool {
        self.roll_rad != 0.0
    }

    /// The load imbalance the robot stood with before the crouch rolled it (dimensionless).
    pub fn imbalance(&self) -> f32 {
        self.imbalance
    }

    /// The thrust begins with legs of lengths `l0_m` (m, left, right).
    pub fn thrust_begins(&mut self, l0_m: [f32; 2]) {
        let dl = l0_m[1] - l0_m[0];
        self.thrust_dl_m = if dl.is_finite() { dl } else { 0.0 };
    }

    /// The crouch's roll (rad): in proportion to the imbalance, bounded.
    fn target_rad(&self, cfg: &JumpRollConfig) -> f32 {
        let limit = if cfg.max_roll_rad.is_finite() { cfg.max_roll_rad.abs() } else { 0.0 };
        let roll = (cfg.roll_per_imbalance_rad * self.imbalance).clamp(-limit, limit);
        if roll.is_finite() {
            roll
        } else {
            0.0
        }
    }

    /// One period `dt_s` (s) in jump state `state`: the roll walks to its value in the
    /// crouch and thrust, else it is 0.
    pub fn advance(&mut self, cfg: &JumpRollConfig, state: JumpState, dt_s: f32) {
        if !matches!(state, JumpState::Crouch | JumpState::Thrust) {
            self.roll_rad = 0.0;
            return;
        }
        let target = self.target_rad(cfg);
        let step = cfg.roll_rate_rad_s * dt_s;
        self.roll_rad = if step.is_finite() && step >= 0.0 {
            target.clamp(self.roll_rad - step, self.roll_rad + step)
        } else {
            target
        };
    }

    /// The roll reference (rad) in jump state `state`, from the operator's `cmd_rad`.
    pub fn roll_ref_rad(&self, state: JumpState, cmd_rad: f32) -> f32 {
        if !matches!(state, JumpState::Crouch | JumpState::Thrust) {
            return cmd_rad;
        }
        cmd_rad + self.roll_rad
    }

    /// How far (m) the crouch's mean leg length stays above the crouch length, for
    /// a robot whose legs are `half_track_m` (m) from its middle: half the rolled
    /// crouch's length difference, so that the shorter leg, not the mean, ends at
    /// the crouch length.
    pub fn crouch_lift_m(&self, cfg: &JumpRollConfig, half_track_m: f32) -> f32 {
        let lift = half_track_m * self.target_rad(cfg).abs();
        if lift.is_finite() {
            lift
        } else {
            0.0
        }
    }

    /// Leg `index`'s (0 left, 1 right) length `l0_m` (m) less its half of the
    /// difference the thrust began with: where it would be in a level thrust,
    /// for the stroke's stages (`JumpConfig::roll_share`): the longer leg of a
    /// rolled crouch reaches the stroke's middle early, and easing off from
    /// there rolled campaign robot 36 at −150 deg/s (0.48 m/s sideways).
    pub fn level_l0_m(&self, index: usize, l0_m: f32) -> f32 {
        let half = 0.5 * self.thrust_dl_m;
        if index == 0 {
            l0_m + half
        } else {
            l0_m - half
        }
    }

    /// What leg `index` (0 left, 1 right) adds to the common leg length in jump
    /// state `state` (m): in the flight its half of the difference the thrust
    /// began with, so that the wheels meet the ground together under a body
    /// that flies rolled (otherwise the light side's wheel lands first and the
    /// robot rolls onto it); 0 otherwise.
    pub fn flight_offset_m(&self, index: usize, state: JumpState) -> f32 {
        if !state.in_flight() {
            return 0.0;
        }
        let half = 0.5 * self.thrust_dl_m;
        if index == 0 {
            -half
        } else {
            half
        }
    }

    /// How much longer (m) leg `index` (0 left, 1 right) is than the other
    /// beyond the difference the thrust began with, from its plain lead `lead_m`:
    /// the thrust's sync (`JumpConfig::thrust_sync`) keeps the crouch's roll.
    pub fn sync_lead_m(&self, index: usize, lead_m: f32) -> f32 {
        let mine = if index == 0 { -self.thrust_dl_m } else { self.thrust_dl_m };
        lead_m - mine
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // copies and exact sums
mod tests {
    use super::*;

    #[test]
    fn the_crouch_rolls_the_heavy_side_up_by_the_imbalance_and_only_in_the_crouch_and_thrust() {
        let c = JumpRollConfig::ROLLED;
        let mut r = JumpRoll::default();
        r.begin(0.1);
        // it walks there at the configured rate
        r.advance(&c, JumpState::Crouch, 0.01);
        assert!((r.roll_ref_rad(JumpState::Crouch, 0.0) - c.roll_rate_rad_s * 0.01).abs() < 1e-6);
        r.advance(&c, JumpState::Crouch, 10.0);
        let crouch = r.roll_ref_rad(JumpState::Crouch, 0.0);
        assert!((crouch - c.roll_per_imbalance_rad * 0.1).abs() < 1e-6 && crouch > 0.0);
        assert_eq!(r.roll_ref_rad(JumpState::Thrust, 0.01), crouch + 0.01);
        for s in [JumpState::Idle, JumpState::Retract, JumpState::Land, JumpState::Recover, JumpState::Cooldown] {
            assert_eq!(r.roll_ref_rad(s, 0.02), 0.02, "{}", s.name());
        }
        r.advance(&c, JumpState::Land, 0.002);
        r.begin(-1.0);
        r.advance(&c, JumpState::Crouch, 10.0);
        assert_eq!(r.roll_ref_rad(JumpState::Crouch, 0.0), -c.max_roll_rad);
        r.begin(f32::NAN);
        r.advance(&c, JumpState::Crouch, 10.0);
        assert_eq!((r.imbalance(), r.roll_ref_rad(JumpState::Crouch, 0.0)), (0.0, 0.0));
    }

    #[test]
    fn the_crouch_stays_up_by_half_the_length_difference_its_roll_makes() {
        let c = JumpRollConfig::ROLLED;
        let mut r = JumpRoll::default();
        r.begin(-0.1);
        assert!((r.crouch_lift_m(&c, 0.16) - 0.16 * c.roll_per_imbalance_rad * 0.1).abs() < 1e-6);
        r.begin(0.0);
        assert_eq!(r.crouch_lift_m(&c, 0.16), 0.0);
        r.begin(1.0);
        assert_eq!(r.crouch_lift_m(&c, f32::NAN), 0.0);
    }

    #[test]
    fn the_thrust_keeps_the_length_difference_it_began_with() {
        let mut r = JumpRoll::default();
        r.thrust_begins([0.12, 0.14]);
        // The right leg 2 cm longer as it began: no lead for either.
        assert!(r.sync_lead_m(1, 0.02).abs() < 1e-6 && r.sync_lead_m(0, -0.02).abs() < 1e-6);
        // The left catching up by 1 cm is a 1 cm lead of the left's.
        assert!((r.sync_lead_m(0, -0.01) - 0.01).abs() < 1e-6);
        // Both legs at the mean's stage of the stroke.
        assert!((r.level_l0_m(0, 0.12) - 0.13).abs() < 1e-6 && (r.level_l0_m(1, 0.14) - 0.13).abs() < 1e-6);
        // In the flight the legs keep it: left 1 cm short of the mean, right 1 cm long.
        assert!((r.flight_offset_m(0, JumpState::Land) + 0.01).abs() < 1e-6);
        assert!((r.flight_offset_m(1, JumpState::Retract) - 0.01).abs() < 1e-6);
        assert_eq!(r.flight_offset_m(1, JumpState::Recover), 0.0);
        r.thrust_begins([0.12, f32::NAN]);
        assert_eq!(r.sync_lead_m(0, 0.005), 0.005);
    }
}
