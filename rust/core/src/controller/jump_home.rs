//! takeoff, homehold (#17): the hold point through a jump, and the way back to
//! where the jump began.
//!
//! While a wheel is in the air the position hold point follows the robot: a
//! hard landing that fought its way back to the take-off point at once doubled
//! the falls at 5-6 ms latency. But a robot whose centre of mass is off its
//! hips (a payload, a CoM offset) balances with its legs leaning, their torque
//! held by a steady position error (0.1-0.24 m on the default campaign's
//! robots); landed at zero error, the wheels ran out with the leaning legs'
//! torque (0.1-0.3 m/s, 5-20 cm per jump, through Recover and Cooldown), the
//! hold point walked home only once the robot rolled slower than 0.1 m/s, and
//! the speed loop's integral learnt the run-out as an offset: five jumps in
//! place drifted 0.42 m (median of the campaign's unpushed robots). Now
//! - in the air the hold point follows the robot off by the offset it stood at
//!   when the jump was asked for, so it lands balanced as it stood;
//! - once the landing has settled (both wheels down and rolling with the body
//!   for `settle_s`, in Recover already) the hold point goes home at
//!   `return_m_s`, never more than `pull_m` beyond where the robot would stand
//!   and never away from home: the law's own position hold at a bounded error;
//! - until the robot has stopped there the speed loop's integral does not learn.

/// Tuning of [`JumpHome`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpHomeConfig {
    /// The hold point's pace toward the take-off point (m/s; 0: off, the hold
    /// stays where the robot landed). Fast enough to reach the pull's bound in
    /// ~0.2 s, slow enough that the law sees a ramp, not a step.
    pub return_m_s: f32,
    /// The most the hold point leads the robot toward home (m): the position
    /// error the way back shows the law (8.8 N·m/m × 0.1 m: 0.9 N·m of wheel
    /// torque; at the law's x/v gain ratio a return at ~0.12 m/s).
    pub pull_m: f32,
    /// The landing counts as settled once both wheels have been down and rolling
    /// with the body (no slip) this long (s): the touchdown's bounces and the
    /// wheels' spin-up are over, the travel terms safe again.
    pub settle_s: f32,
    /// The standing offset (robot − hold point) counted is at most this (m): a
    /// robot asked to jump while still running from a push is not standing off.
    pub max_offset_m: f32,
    /// A way back longer than this (m) is given up (the robot was carried off,
    /// not jumping in place): the hold stays where it is.
    pub max_return_m: f32,
    /// The way back is over once the hold point is home and the robot has
    /// rolled slower than this (m/s) for `calm_s` (s): the speed loop's integral
    /// learns again (a robot rolling home at 0.08 m/s taught it the roll, which
    /// undid the offset it had learnt: campaign robot 11, 0.06 m/s of bias lost;
    /// the run-out's turn-around, < 0.02 m/s for ~0.1 s, is no stop: robot 55).
    pub calm_m_s: f32,
    /// See `calm_m_s` (s).
    pub calm_s: f32,
}

impl Default for JumpHomeConfig {
    fn default() -> Self {
        JumpHomeConfig {
            return_m_s: 0.5,
            pull_m: 0.1,
            settle_s: 0.1,
            max_offset_m: 0.2,
            max_return_m: 1.0,
            calm_m_s: 0.02,
            calm_s: 0.3,
        }
    }
}

/// The take-off point a jump's hold point goes back to.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JumpHome {
    /// Where the hold point was when the jump was asked for (m, odometry).
    home_m: Option<f32>,
    /// Where the robot stood from its hold point then (m).
    offset_m: f32,
    /// How long the landing has been settled (s).
    settled_s: f32,
    /// How long the robot has been still with the hold point home (s).
    still_s: f32,
}

impl JumpHome {
    /// A jump begins with the hold point at `x_ref_m` (m) and the robot at
    /// `x_m` (m). A jump asked for on the way back keeps the first one's home.
    pub fn begin(&mut self, cfg: &JumpHomeConfig, x_m: f32, x_ref_m: f32) {
        if self.home_m.is_none() && x_ref_m.is_finite() {
            self.home_m = Some(x_ref_m);
            let max = cfg.max_offset_m.max(0.0);
            self.offset_m = if x_m.is_finite() { (x_m - x_ref_m).clamp(-max, max) } else { 0.0 };
        }
        self.settled_s = 0.0;
        self.still_s = 0.0;
    }

    /// Forgets the home (driving, a new stand-up, an abandoned jump).
    pub fn clear(&mut self) {
        self.home_m = None;
        self.settled_s = 0.0;
        self.still_s = 0.0;
    }

    /// The hold point while a wheel is in the air (m), for the robot at `x_m`
    /// (m): where it lands, off by the offset it stood at, so that touching
    /// down it balances as it stood (the law's position error is what held its
    /// leaning legs' torque; landed at zero error the wheels ran out with it).
    pub fn airborne_ref(&self, x_m: f32) -> f32 {
        if self.home_m.is_some() {
            x_m - self.offset_m
        } else {
            x_m
        }
    }

    /// Whether a way back is pending.
    pub fn pending(&self) -> bool {
        self.home_m.is_some()
    }

    /// One period: the hold point `x_ref_m` (m) for the robot at `x_m` (m),
    /// rolling at `v_m_s` (m/s). While `settled` (on the ground after the
    /// landing, rolling with the body) has held `settle_s`, it moves toward home
    /// at `return_m_s`, never more than `pull_m` ahead of the robot and never
    /// away from home; home reached and the robot stopped, it is forgotten.
    pub fn hold(&mut self, cfg: &JumpHomeConfig, x_m: f32, v_m_s: f32, x_ref_m: f32, settled: bool, dt_s: f32) -> f32 {
        let Some(home) = self.home_m else { return x_ref_m };
        let left = home - x_ref_m;
        if !(left.abs() <= cfg.max_return_m) || !(cfg.return_m_s > 0.0) || !x_m.is_finite() {
            self.clear();
            return x_ref_m;
        }
        self.settled_s = if settled { self.settled_s + dt_s } else { 0.0 };
        if self.settled_s < cfg.settle_s {
            return x_ref_m;
        }
        if left == 0.0 {
            // the way back is over once the robot has stopped (until then its roll is no offset to learn)
            self.still_s = if v_m_s.abs() <= cfg.calm_m_s { self.still_s + dt_s } else { 0.0 };
            if self.still_s >= cfg.calm_s {
                self.clear();
            }
            return home;
        }
        // Home, or as near it as the pull allows from where the robot is (off its standing offset).
        let pull = cfg.pull_m.max(0.0);
        let stands_at = x_m - self.offset_m;
        let target = home.clamp(stands_at - pull, stands_at + pull);
        let gain = (target - x_ref_m) * left.signum(); // > 0: the target is nearer home
        if !(gain > 0.0) {
            return x_ref_m; // the robot rolls away: the hold point waits, it never backs off
        }
        let pace = cfg.return_m_s * dt_s;
        if gain >= left.abs() && pace >= left.abs() {
            return home;
        }
        x_ref_m + pace.min(gain).copysign(left)
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    const DT: f32 = 0.002;

    /// The hold point after `t_s` settled, for a robot standing at `x_m`.
    fn held_for(h: &mut JumpHome, cfg: &JumpHomeConfig, x_m: f32, mut x_ref: f32, t_s: f32) -> f32 {
        let mut t = 0.0;
        while t < t_s {
            x_ref = h.hold(cfg, x_m, 0.0, x_ref, true, DT);
            t += DT;
        }
        x_ref
    }

    #[test]
    fn waits_for_the_landing_to_settle() {
        let cfg = JumpHomeConfig::default();
        let mut h = JumpHome::default();
        h.begin(&cfg, 0.0, 0.0);
        // a second request on the way keeps the first home
        h.begin(&cfg, 0.3, 0.3);
        // not settled (a bounce, a slip): held where it came down
        for _ in 0..1000 {
            assert_eq!(h.hold(&cfg, -0.15, 0.0, -0.1, false, DT), -0.1);
        }
        // settled, but not yet for settle_s
        let x_ref = held_for(&mut h, &cfg, -0.15, -0.1, 0.9 * cfg.settle_s);
        assert_eq!(x_ref, -0.1);
        // a bounce restarts the wait
        assert_eq!(h.hold(&cfg, -0.15, 0.0, -0.1, false, DT), -0.1);
        assert_eq!(held_for(&mut h, &cfg, -0.15, -0.1, 0.9 * cfg.settle_s), -0.1);
    }

    #[test]
    fn goes_home_at_its_pace_no_further_than_the_pull_ahead() {
        let cfg = JumpHomeConfig::default();
        let mut h = JumpHome::default();
        h.begin(&cfg, 0.0, 0.0);
        // the robot ran out to -0.15 past its landing at -0.1: the hold point leads it by the pull
        let x_ref = held_for(&mut h, &cfg, -0.15, -0.1, cfg.settle_s + 1.0);
        assert!((x_ref - (-0.15 + cfg.pull_m)).abs() < 1e-5, "{x_ref}");
        assert!(h.pending());
        // the robot a little nearer: the hold point at its pace, not in one step
        let next = h.hold(&cfg, -0.12, 0.0, x_ref, true, DT);
        assert!((next - x_ref - cfg.return_m_s * DT).abs() < 1e-6, "{next}");
        // rolling away again: the hold point does not back off
        assert_eq!(h.hold(&cfg, -0.5, 0.0, next, true, DT), next);
        // the hold point home, the robot still rolling: not yet over
        let mut x_ref = next;
        for _ in 0..500 {
            x_ref = h.hold(&cfg, -0.05, 2.0 * cfg.calm_m_s, x_ref, true, DT);
        }
        assert_eq!(x_ref, 0.0);
        assert!(h.pending());
        // stopped for a moment only (a run-out's turn-around): not yet over
        for _ in 0..((0.5 * cfg.calm_s / DT) as usize) {
            x_ref = h.hold(&cfg, -0.05, 0.0, x_ref, true, DT);
        }
        assert!(h.pending());
        assert_eq!(h.hold(&cfg, -0.05, 2.0 * cfg.calm_m_s, x_ref, true, DT), 0.0);
        // the robot within the pull of home and stopped: home, then forgotten
        let x_ref = held_for(&mut h, &cfg, -0.05, next, 1.0);
        assert_eq!(x_ref, 0.0);
        assert!(!h.pending());
        // a later period changes nothing
        assert_eq!(h.hold(&cfg, -0.05, 0.0, 0.0, true, DT), 0.0);
    }

    #[test]
    fn from_a_landing_ahead_of_home_too() {
        let cfg = JumpHomeConfig::default();
        let mut h = JumpHome::default();
        h.begin(&cfg, 0.2, 0.2);
        let x_ref = held_for(&mut h, &cfg, 0.28, 0.35, cfg.settle_s + 1.0);
        assert_eq!(x_ref, 0.2);
        assert!(!h.pending());
    }

    #[test]
    fn counts_the_pull_from_where_the_robot_stood() {
        let cfg = JumpHomeConfig::default();
        let mut h = JumpHome::default();
        // standing 0.12 m behind its hold point (a CoM offset) when the jump was asked for
        h.begin(&cfg, -0.12, 0.0);
        // landed and ran out to -0.2: 0.08 m behind where it took off, within the pull: home
        assert_eq!(held_for(&mut h, &cfg, -0.2, -0.15, cfg.settle_s + 1.0), 0.0);
        // an offset beyond max_offset_m counts as max_offset_m
        h.begin(&cfg, -1.0, 0.0);
        let x_ref = held_for(&mut h, &cfg, -0.5, -0.4, cfg.settle_s + 1.0);
        assert!((x_ref - (-0.5 + cfg.max_offset_m + cfg.pull_m)).abs() < 1e-5, "{x_ref}");
    }

    #[test]
    fn in_the_air_the_hold_point_keeps_the_standing_offset() {
        let cfg = JumpHomeConfig::default();
        let mut h = JumpHome::default();
        // no jump: where the robot is
        assert_eq!(h.airborne_ref(0.3), 0.3);
        // standing 0.12 m behind its hold point when the jump was asked for
        h.begin(&cfg, -0.12, 0.0);
        assert!((h.airborne_ref(-0.3) - (-0.18)).abs() < 1e-6);
        h.clear();
        assert_eq!(h.airborne_ref(-0.3), -0.3);
    }

    #[test]
    fn gives_up_far_off_and_when_switched_off() {
        let cfg = JumpHomeConfig::default();
        let mut h = JumpHome::default();
        // too far: given up
        h.begin(&cfg, 0.0, 0.0);
        assert_eq!(h.hold(&cfg, 2.0, 0.0, 2.0, true, DT), 2.0);
        assert!(!h.pending());
        // off: nothing moves
        h.begin(&cfg, 0.0, 0.0);
        let off = JumpHomeConfig { return_m_s: 0.0, ..cfg };
        assert_eq!(held_for(&mut h, &off, 0.2, 0.2, 1.0), 0.2);
        assert!(!h.pending());
    }
}
