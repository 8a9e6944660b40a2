//! takeoff (#17): the way back to where a jump began.
//!
//! While a wheel is in the air the position hold point follows the robot
//! (`x_ref = x`): a hard landing fought its way back to the take-off point at
//! once, which at 5-6 ms latency doubled the falls. So each jump landed the
//! hold point where it came down, and the jumps' travel added up: five jumps
//! in place drifted 0.40 m (median of the default campaign's unpushed robots;
//! the landing's run-out of 0.15-0.3 m/s and the thrust's 0.03-0.15 m/s kick
//! both landed on it). Here the hold point walks back to the take-off's at a
//! walking pace once the landing is over (the jump's cooldown and after), so
//! the robot rolls back slowly instead of either.

/// Tuning of [`JumpHome`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpHomeConfig {
    /// The hold point's pace back to the take-off point (m/s; 0: off, the hold
    /// stays where the robot landed). Slow against the law's own recovery from
    /// a landing (the run-out brakes at ~0.5 m/s²).
    pub return_m_s: f32,
    /// A way back longer than this (m) is given up (the robot was carried off,
    /// not jumping in place): the hold stays where it is.
    pub max_return_m: f32,
    /// The hold point walks only while the robot rolls slower than this (m/s):
    /// it waits while a landing's run-out, a push or a bounce is still being
    /// fought (walked through them regardless, a pushed robot at 5.5 ms latency
    /// fell after its third landing).
    pub calm_m_s: f32,
}

impl Default for JumpHomeConfig {
    fn default() -> Self {
        JumpHomeConfig { return_m_s: 0.1, max_return_m: 1.0, calm_m_s: 0.1 }
    }
}

/// The take-off point a jump's hold point walks back to.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JumpHome {
    /// Where the hold point was when the jump was asked for (m, odometry).
    home_m: Option<f32>,
}

impl JumpHome {
    /// A jump begins with the hold point at `x_ref_m` (m). A jump asked for on
    /// the way back keeps the first one's home.
    pub fn begin(&mut self, x_ref_m: f32) {
        if self.home_m.is_none() && x_ref_m.is_finite() {
            self.home_m = Some(x_ref_m);
        }
    }

    /// Forgets the home (driving, a new stand-up, an abandoned jump).
    pub fn clear(&mut self) {
        self.home_m = None;
    }

    /// Whether a way back is pending.
    pub fn pending(&self) -> bool {
        self.home_m.is_some()
    }

    /// One period: the hold point `x_ref_m` (m) one step nearer home while
    /// `walking` (on the ground, the landing over) and the robot rolls at
    /// `v_m_s` slower than `calm_m_s`; home reached, it is forgotten.
    pub fn walk(&mut self, cfg: &JumpHomeConfig, x_ref_m: f32, v_m_s: f32, walking: bool, dt_s: f32) -> f32 {
        let Some(home) = self.home_m else { return x_ref_m };
        let left = home - x_ref_m;
        if !(left.abs() <= cfg.max_return_m) || !(cfg.return_m_s > 0.0) {
            self.home_m = None;
            return x_ref_m;
        }
        if !walking || !(v_m_s.abs() <= cfg.calm_m_s) {
            return x_ref_m;
        }
        let step = cfg.return_m_s * dt_s;
        if left.abs() <= step {
            self.home_m = None;
            home
        } else {
            x_ref_m + step.copysign(left)
        }
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    #[test]
    fn walks_back_at_its_pace_and_only_when_asked() {
        let cfg = JumpHomeConfig::default();
        let dt = 0.002;
        let mut h = JumpHome::default();
        h.begin(0.0);
        // a second request on the way keeps the first home
        h.begin(0.3);
        // landing: held where it came down
        let mut x_ref = h.walk(&cfg, 0.2, 0.0, false, dt);
        assert_eq!(x_ref, 0.2);
        // the robot still running (a landing's run-out): it waits
        assert_eq!(h.walk(&cfg, 0.2, 2.0 * cfg.calm_m_s, true, dt), 0.2);
        let mut t = 0.0;
        while h.pending() {
            x_ref = h.walk(&cfg, x_ref, 0.0, true, dt);
            t += dt;
            assert!(t < 3.0, "never got home");
        }
        assert!(x_ref.abs() < 1e-6, "{x_ref}");
        assert!((t - 0.2 / cfg.return_m_s).abs() < 2.0 * dt, "{t} s for 0.2 m");
        // too far: given up
        h.begin(0.0);
        assert_eq!(h.walk(&cfg, 2.0, 0.0, true, dt), 2.0);
        assert!(!h.pending());
        // off: nothing moves
        h.begin(0.0);
        assert_eq!(h.walk(&JumpHomeConfig { return_m_s: 0.0, ..cfg }, 0.2, 0.0, true, dt), 0.2);
    }
}
