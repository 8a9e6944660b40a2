//! pushjump (#17): a jump asked for while the robot is being pushed waits for
//! the push to be over.
//!
//! The crouch shortens the legs at once, which takes support from the wheels
//! while the body drops; a push at that moment (the robot already running at
//! 0.2-0.25 m/s from it, one wheel unloaded by its side force) lifted both
//! wheels off in the crouch and pitched the body 9 deg (default campaign, s13
//! robot 119, jump 5: 9.2 deg landing peak; robot 37, jump 2: 6.1 deg). The
//! request is therefore kept until the robot balances calmly again (its speed
//! steady, body not turning), at most `max_wait_s`: a jump asked for is a jump
//! made, the crouch's own settling (`JumpConfig::settle_*`) still guards the
//! thrust. A push shows as the speed changing (2-2.5 m/s² in those two), not
//! as the speed itself: heavy, offset robots creep at a steady 0.1-0.25 m/s
//! (their travel bias) and waited for nothing (a speed test at 0.15 m/s delayed
//! robot 27's jump 3 by 0.28 s, its crouch then ran to its timeout and jump 4's
//! request came in the Cooldown: lost).

/// Tuning of [`JumpGate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpGateConfig {
    /// Calm: the speed estimate changing by less than this (m/s², low-passed
    /// over `accel_tau_s`): the pushes that spoiled a jump accelerated the robot at
    /// 1.9-2.3 m/s² when it was asked for; standing (creeping or not) or settling
    /// after a landing the robots changed speed at up to 0.5 m/s² then (s13 robots
    /// 27, 37, 119, 152).
    pub max_accel_m_s2: f32,
    /// Time constant of the speed change's low-pass (s).
    pub accel_tau_s: f32,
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
        JumpGateConfig { max_accel_m_s2: 1.0, accel_tau_s: 0.03, max_rate_rad_s: 0.25, max_wait_s: 0.5 }
    }
}

/// What the robot is doing when a jump may start (estimates, nose up / left up +).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// Forward speed estimate (m/s).
    pub speed_m_s: f32,
    /// Body pitch rate (rad/s).
    pub pitch_rate_rad_s: f32,
    /// Body roll rate (rad/s).
    pub roll_rate_rad_s: f32,
    /// Both wheels on the ground (the contact estimates).
    pub grounded: bool,
}

impl JumpGateConfig {
    /// Whether the robot balances calmly enough to start a crouch, its speed
    /// changing at `accel_m_s2` (m/s²) (false for non-finite input).
    pub fn calm(&self, m: &Motion, accel_m_s2: f32) -> bool {
        m.grounded
            && accel_m_s2.abs() < self.max_accel_m_s2
            && m.pitch_rate_rad_s.abs() < self.max_rate_rad_s
            && m.roll_rate_rad_s.abs() < self.max_rate_rad_s
    }
}

/// A jump request held until the robot is calm (or it has waited `max_wait_s`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JumpGate {
    /// How long the request held has waited (s); `None`: no request held.
    waiting_s: Option<f32>,
    /// The speed estimate of the last period (m/s), `None` before the first.
    last_speed_m_s: Option<f32>,
    /// The speed's change, low-passed (m/s²).
    accel_m_s2: f32,
}

impl JumpGate {
    /// One period `dt_s` (s). `requested`: a new request (the rising edge, with the
    /// jump machine idle and both wheels down); `idle`: the machine could start a
    /// jump (idle, balancing). Returns whether the jump starts now: the robot is
    /// calm, or the request has waited `max_wait_s` with both wheels down.
    pub fn update(&mut self, cfg: &JumpGateConfig, requested: bool, idle: bool, motion: &Motion, dt_s: f32) -> bool {
        self.track_accel(cfg, motion.speed_m_s, dt_s);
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
        if cfg.calm(motion, self.accel_m_s2) || (motion.grounded && !(waited_s < cfg.max_wait_s)) {
            self.waiting_s = None;
            return true;
        }
        self.waiting_s = Some(waited_s + dt);
        false
    }

    /// The speed estimate's change (first-order low-pass of its difference quotient).
    fn track_accel(&mut self, cfg: &JumpGateConfig, speed_m_s: f32, dt_s: f32) {
        if !(speed_m_s.is_finite() && dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        if let Some(last) = self.last_speed_m_s {
            let a = (dt_s / cfg.accel_tau_s.max(dt_s)).clamp(0.0, 1.0);
            self.accel_m_s2 += a * ((speed_m_s - last) / dt_s - self.accel_m_s2);
        }
        self.last_speed_m_s = Some(speed_m_s);
    }

    /// Whether a request is held.
    pub fn waiting(&self) -> bool {
        self.waiting_s.is_some()
    }

    /// Forgets a held request and the speed's history.
    pub fn clear(&mut self) {
        *self = JumpGate::default();
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const DT: f32 = 0.002;
    const STILL: Motion = Motion { speed_m_s: 0.0, pitch_rate_rad_s: 0.02, roll_rate_rad_s: -0.02, grounded: true };

    /// `n` periods of a robot at `speed` (m/s) speeding up at `accel` (m/s²); whether the jump started.
    fn run(g: &mut JumpGate, c: &JumpGateConfig, m: &mut Motion, accel: f32, n: usize) -> bool {
        let mut started = false;
        for _ in 0..n {
            m.speed_m_s += accel * DT;
            started |= g.update(c, false, true, m, DT);
        }
        started
    }

    #[test]
    fn a_calm_robot_jumps_at_once_even_creeping() {
        let c = JumpGateConfig::default();
        for speed in [0.0, -0.25] {
            let (mut g, mut m) = (JumpGate::default(), Motion { speed_m_s: speed, ..STILL });
            assert!(!run(&mut g, &c, &mut m, 0.0, 50), "no request, no jump");
            assert!(g.update(&c, true, true, &m, DT), "creeping at {speed} m/s is no push");
            assert!(!g.waiting());
            assert!(!g.update(&c, false, true, &m, DT), "one request, one jump");
        }
    }

    #[test]
    fn a_pushed_robot_waits_until_calm() {
        let (c, mut g, mut m) = (JumpGateConfig::default(), JumpGate::default(), STILL);
        assert!(!run(&mut g, &c, &mut m, 2.0, 50));
        assert!(!g.update(&c, true, true, &m, DT), "speeding up at 2 m/s²: held");
        assert!(!run(&mut g, &c, &mut m, 2.0, 50));
        assert!(g.waiting());
        assert!(run(&mut g, &c, &mut m, 0.0, 50), "steady again: the jump starts");
        assert!(!g.waiting() && m.speed_m_s > 0.15);
        // Turning fast (pitch or roll) is no calm either, nor a wheel in the air, nor bad input.
        for bad in [
            Motion { pitch_rate_rad_s: 0.5, ..STILL },
            Motion { roll_rate_rad_s: -0.5, ..STILL },
            Motion { pitch_rate_rad_s: f32::NAN, ..STILL },
            Motion { grounded: false, ..STILL },
        ] {
            assert!(!c.calm(&bad, 0.0), "{bad:?}");
        }
        assert!(c.calm(&STILL, 0.0) && !c.calm(&STILL, f32::NAN));
    }

    #[test]
    fn a_request_is_kept_no_longer_than_the_longest_wait() {
        let (c, mut g, mut m) = (JumpGateConfig::default(), JumpGate::default(), STILL);
        run(&mut g, &c, &mut m, 2.0, 50);
        assert!(!g.update(&c, true, true, &m, DT));
        let mut periods = 0;
        while !run(&mut g, &c, &mut m, 2.0, 1) {
            periods += 1;
            assert!(periods < 10_000);
        }
        let waited_s = periods as f32 * DT;
        assert!((waited_s - c.max_wait_s).abs() < 2.0 * DT, "{waited_s}");
        // ... but not while a wheel is off the ground.
        let mut lifted = Motion { grounded: false, ..m };
        assert!(!g.update(&c, true, true, &m, DT));
        assert!(!run(&mut g, &c, &mut lifted, 2.0, (2.0 * c.max_wait_s / DT) as usize));
        let mut down = Motion { grounded: true, ..lifted };
        assert!(run(&mut g, &c, &mut down, 2.0, 1), "down again after the longest wait: it starts");
    }

    #[test]
    fn a_machine_that_leaves_idle_voids_the_request() {
        let (c, mut g, mut m) = (JumpGateConfig::default(), JumpGate::default(), STILL);
        run(&mut g, &c, &mut m, 2.0, 50);
        assert!(!g.update(&c, true, true, &m, DT));
        assert!(!g.update(&c, false, false, &m, DT), "aborted, disabled");
        assert!(!g.waiting());
        assert!(!run(&mut g, &c, &mut m, 0.0, 50));
        g.update(&c, true, true, &m, DT);
        g.clear();
        assert!(!g.waiting());
    }
}
