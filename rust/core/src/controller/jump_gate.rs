//! pushjump (#17): a jump asked for while the robot is being pushed waits for
//! the push to be over.
//!
//! The crouch shortens the legs at once, which takes support from the wheels
//! while the body drops; a push at that moment (the robot already running at
//! 0.2-0.25 m/s from it, one wheel unloaded by its side force) lifted both
//! wheels off in the crouch and pitched the body 9 deg (default campaign, s13
//! robot 119, jump 5: 9.2 deg landing peak; robot 37, jump 2: 6.1 deg). The
//! request is therefore kept until the robot balances calmly again (speed
//! near its reference, body not turning), at most `max_wait_s`: a jump asked
//! for is a jump made, the crouch's own settling (`JumpConfig::settle_*`)
//! still guards the thrust.

/// Tuning of [`JumpGate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpGateConfig {
    /// Calm: the speed estimate within this of its reference (m/s). Above the
    /// crouch's own `settle_speed_m_s` (0.1), which the crouch waits for anyway:
    /// this one only tells a push from standing.
    pub max_speed_err_m_s: f32,
    /// Calm: the body's pitch rate and roll rate below this (rad/s); standing,
    /// both stay within ~0.05 rad/s.
    pub max_rate_rad_s: f32,
    /// The longest a request waits (s): s13 asks every 2.5 s, and a jump that
    /// starts this late still lands (~0.7 s after its crouch) and recovers
    /// (0.3 + 0.8 s of Recover and Cooldown) before the next request.
    pub max_wait_s: f32,
}

impl Default for JumpGateConfig {
    fn default() -> Self {
        JumpGateConfig { max_speed_err_m_s: 0.15, max_rate_rad_s: 0.25, max_wait_s: 0.5 }
    }
}

/// What the robot is doing when a jump may start (estimates, nose up / left up +).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// Forward speed estimate less its reference (m/s).
    pub speed_err_m_s: f32,
    /// Body pitch rate (rad/s).
    pub pitch_rate_rad_s: f32,
    /// Body roll rate (rad/s).
    pub roll_rate_rad_s: f32,
    /// Both wheels on the ground (the contact estimates).
    pub grounded: bool,
}

impl JumpGateConfig {
    /// Whether the robot balances calmly enough to start a crouch (false for non-finite input).
    pub fn calm(&self, m: &Motion) -> bool {
        m.grounded
            && m.speed_err_m_s.abs() < self.max_speed_err_m_s
            && m.pitch_rate_rad_s.abs() < self.max_rate_rad_s
            && m.roll_rate_rad_s.abs() < self.max_rate_rad_s
    }
}

/// A jump request held until the robot is calm (or it has waited `max_wait_s`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JumpGate {
    /// How long the request held has waited (s); `None`: no request held.
    waiting_s: Option<f32>,
}

impl JumpGate {
    /// One period `dt_s` (s). `requested`: a new request (the rising edge, with the
    /// jump machine idle and both wheels down); `idle`: the machine could start a
    /// jump (idle, balancing). Returns whether the jump starts now: the robot is
    /// calm, or the request has waited `max_wait_s` with both wheels down.
    pub fn update(&mut self, cfg: &JumpGateConfig, requested: bool, idle: bool, motion: &Motion, dt_s: f32) -> bool {
        if requested {
            self.waiting_s = Some(0.0);
        }
        let Some(waited_s) = self.waiting_s else {
            return false;
        };
        if !idle {
            // The machine left Idle (an abort, the robot disabled): the request is void.
            self.waiting_s = None;
            return false;
        }
        let dt = if dt_s.is_finite() { dt_s.max(0.0) } else { 0.0 };
        if cfg.calm(motion) || (motion.grounded && !(waited_s < cfg.max_wait_s)) {
            self.waiting_s = None;
            return true;
        }
        self.waiting_s = Some(waited_s + dt);
        false
    }

    /// Whether a request is held.
    pub fn waiting(&self) -> bool {
        self.waiting_s.is_some()
    }

    /// Forgets a held request.
    pub fn clear(&mut self) {
        self.waiting_s = None;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const DT: f32 = 0.002;
    const STILL: Motion =
        Motion { speed_err_m_s: 0.01, pitch_rate_rad_s: 0.02, roll_rate_rad_s: -0.02, grounded: true };
    const PUSHED: Motion = Motion { speed_err_m_s: -0.23, pitch_rate_rad_s: 0.0, roll_rate_rad_s: 0.0, grounded: true };

    #[test]
    fn a_calm_robot_jumps_at_once() {
        let (c, mut g) = (JumpGateConfig::default(), JumpGate::default());
        assert!(g.update(&c, true, true, &STILL, DT));
        assert!(!g.waiting());
        assert!(!g.update(&c, false, true, &STILL, DT), "one request, one jump");
    }

    #[test]
    fn a_pushed_robot_waits_until_calm() {
        let (c, mut g) = (JumpGateConfig::default(), JumpGate::default());
        assert!(!g.update(&c, true, true, &PUSHED, DT));
        for _ in 0..50 {
            assert!(!g.update(&c, false, true, &PUSHED, DT));
        }
        assert!(g.waiting());
        assert!(g.update(&c, false, true, &STILL, DT), "calm again: the jump starts");
        assert!(!g.waiting());
        // Turning fast (pitch or roll) is no calm either.
        for m in [
            Motion { pitch_rate_rad_s: 0.5, ..STILL },
            Motion { roll_rate_rad_s: -0.5, ..STILL },
            Motion { speed_err_m_s: f32::NAN, ..STILL },
            Motion { grounded: false, ..STILL },
        ] {
            assert!(!c.calm(&m), "{m:?}");
        }
    }

    #[test]
    fn a_request_is_kept_no_longer_than_the_longest_wait() {
        let (c, mut g) = (JumpGateConfig::default(), JumpGate::default());
        assert!(!g.update(&c, true, true, &PUSHED, DT));
        let mut periods = 0;
        while !g.update(&c, false, true, &PUSHED, DT) {
            periods += 1;
            assert!(periods < 10_000);
        }
        let waited_s = periods as f32 * DT;
        assert!((waited_s - c.max_wait_s).abs() < 2.0 * DT, "{waited_s}");
        // ... but not while a wheel is off the ground.
        let lifted = Motion { grounded: false, ..PUSHED };
        assert!(!g.update(&c, true, true, &PUSHED, DT));
        for _ in 0..(2.0 * c.max_wait_s / DT) as usize {
            assert!(!g.update(&c, false, true, &lifted, DT));
        }
        assert!(g.update(&c, false, true, &PUSHED, DT), "down again after the longest wait: it starts");
    }

    #[test]
    fn a_machine_that_leaves_idle_voids_the_request() {
        let (c, mut g) = (JumpGateConfig::default(), JumpGate::default());
        assert!(!g.update(&c, true, true, &PUSHED, DT));
        assert!(!g.update(&c, false, false, &STILL, DT), "aborted, disabled");
        assert!(!g.waiting());
        assert!(!g.update(&c, false, true, &STILL, DT));
        g.update(&c, true, true, &PUSHED, DT);
        g.clear();
        assert!(!g.waiting());
    }
}
