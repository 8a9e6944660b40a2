//! Traction control (#17, s07b on low-friction floors): each wheel's torque
//! kept within the grip the floor gives it.
//!
//! A wheel's torque beyond μ·N·r (friction × load × radius) moves nothing: it
//! spins the wheel, and a spinning tyre's friction all points along the spin,
//! so the wheel also loses its side grip. On the campaign's bump field at
//! μ ≈ 0.4 a wheel stopped against a 2–3 cm bump spun up to the motor's
//! no-load speed; the yaw loop, saturated at its 3 N·m (≈ 7× the 0.45 N·m a
//! wheel's grip allows there), then took the balance torque from the other
//! wheel, the legs tilted back by 0.4 rad and the robot fell after yawing ~100°.
//!
//! What this does, per wheel, while balancing on the ground:
//! - **slip**: the wheel's rim speed against the speed the body says its axle
//!   has (the hips' speed estimate, the leg's swing and the yaw rate times the
//!   half track);
//! - **friction estimate** μ̂: when a loaded wheel slips, the torque it was
//!   given over its load and radius is what the floor holds — read while the
//!   spin starts or keeps up, not while it dies down at the cap's own torque
//!   (that reading ratcheted μ̂ to its floor of 0.3 on every slippery robot),
//!   and, once known, moved only part of the way to a lower reading (a bump's
//!   load estimate makes the readings noisy, and the lowest of them is biased
//!   low); μ̂ creeps back up while the wheels grip, and above `mu_release`
//!   there is no cap at all (the nominal robot on its μ = 1 floor never sees
//!   one); below the governor's assumed 0.6 it shrinks the governor's friction
//!   circle (governor.rs);
//! - **cap** μ̂·N·r (its own load N: a wheel made light by a bump or a roll
//!   gets less): the yaw loop's differential gets only what the balance's
//!   share leaves of it; the balance's share itself is held to it only on a
//!   wheel that is spinning, until it grips again (a cap on a gripping wheel
//!   from a μ̂ learnt too low — a bump's tilted contact slips at a lower torque
//!   than the flat — starved the balance: robots fell forward at μ 0.6–1.2).

use super::filters::clamp;

/// Tuning of [`Traction`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TractionConfig {
    /// Off: no slip is looked for and no cap applies (the study's and mutants' knob).
    pub enabled: bool,
    /// A wheel whose rim runs this much faster or slower than its axle (m/s)
    /// spins. Measured on the default campaign's bump field: a wheel stopped
    /// by a bump at μ 0.4 passes 1.2 m/s within 40 ms; a tyre rolling up a
    /// 2.4 cm bump at μ 0.52 read 0.37 m/s (its axle's horizontal speed dips
    /// and the robot yaws), and there the cap left the body rolled 2.05° (1.62°
    /// uncapped). At 0.5 that robot is spared but one at μ 0.40 is caught late
    /// and rolls 2.58° (1.80° at 0.25).
    pub slip_m_s: f32,
    /// μ̂ is learnt only from a wheel loaded at least this fraction of half the
    /// robot's weight (a wheel bouncing off a bump slips with no load)...
    pub min_load_fraction: f32,
    /// ...and given at least this torque over the last periods (N·m): a wheel
    /// that slips at less is not held by friction but by nothing (settling
    /// onto the floor at the start, a wheel unloaded by the support estimate's lag).
    pub min_learn_torque_nm: f32,
    /// ...and only once the robot has balanced on the ground this long (s): a
    /// run that starts balancing settles its wheels onto the floor first (on
    /// the slope a wheel spun 1.2 m/s for the first 0.1 s at μ 1.16).
    pub settle_s: f32,
    /// The cap holds this fraction of the torque the slip was seen at
    /// (dimensionless): a tyre on the edge of its grip slips again at once.
    pub grip_margin: f32,
    /// μ̂ never goes below this (dimensionless): below it the robot cannot
    /// balance anyway, and a cap near zero would drop every wheel torque.
    pub mu_min: f32,
    /// μ̂ rises at this rate while no wheel slips (1/s): the floor may get
    /// better, and a slip seen once must not cap the wheels for good.
    pub mu_recover_per_s: f32,
    /// Above this μ̂ the cap is off (dimensionless): the estimate is "unknown".
    pub mu_release: f32,
    /// A spin whose slip has fallen below this fraction of its peak is dying
    /// down and teaches nothing (dimensionless). Not 1 (only new peaks): a wheel
    /// hopping on a bump zigzags up, its new peaks at the hops where its load
    /// reads too low to learn from, and it spun up to 2.6 m/s (μ 0.40).
    pub spin_down_fraction: f32,
    /// Once μ̂ is known, a slip that reads lower moves it this fraction of the
    /// way (dimensionless; 1: straight to the lowest reading). The readings are
    /// noisy (a bump's load estimate swings 5-35 N in 10 ms), and the lowest of
    /// them read μ 0.30 on a 0.41 floor: the cap then starved the balance and
    /// the yaw (s07b sample 79 turned 135° and fell forward).
    pub learn_gain: f32,
}

impl TractionConfig {
    /// The values the campaign was measured with.
    pub const DEFAULT: TractionConfig = TractionConfig {
        enabled: true,
        slip_m_s: 0.25,
        min_load_fraction: 0.5,
        min_learn_torque_nm: 0.3,
        settle_s: 0.5,
        grip_margin: 0.9,
        mu_min: 0.3,
        mu_recover_per_s: 0.2,
        mu_release: 2.0,
        spin_down_fraction: 0.9,
        learn_gain: 0.5,
    };
}

impl Default for TractionConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// One wheel as the traction control sees it in one period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelInput {
    /// Rim (rolling) speed from the wheel encoder and the leg's pose (m/s, forward).
    pub rim_m_s: f32,
    /// The axle's speed over the ground from the body: the hips' estimate less
    /// the hip's speed relative to the axle, plus side × half track × yaw rate (m/s).
    pub axle_m_s: f32,
    /// Estimated support force on the wheel (N).
    pub load_n: f32,
}

/// The floor's friction as the wheels have found it, and each wheel's slip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Traction {
    /// Friction estimate μ̂ (dimensionless; `mu_release` and above: unknown).
    pub mu: f32,
    /// Per wheel (left, right): rim − axle speed (m/s).
    pub slip_m_s: [f32; 2],
    /// Per wheel: spinning the way it is driven, beyond `slip_m_s`.
    pub spinning: [bool; 2],
    /// How long the robot has balanced on the ground without a break (s).
    active_s: f32,
    /// Per wheel: the largest |slip| of the spin under way (m/s; 0: gripping).
    spin_peak_m_s: [f32; 2],
    /// Per wheel: the torques it was given over the last periods (N·m), newest
    /// first: the slip seen now was caused up to the command latency earlier.
    last_nm: [[f32; HISTORY]; 2],
}

/// Periods of torque history a slip is laid at (6 ms of latency at 2 ms).
const HISTORY: usize = 4;

impl Default for Traction {
    fn default() -> Self {
        Traction {
            mu: TractionConfig::DEFAULT.mu_release,
            slip_m_s: [0.0; 2],
            spinning: [false; 2],
            active_s: 0.0,
            spin_peak_m_s: [0.0; 2],
            last_nm: [[0.0; HISTORY]; 2],
        }
    }
}

impl Traction {
    /// No friction known yet.
    pub fn new(cfg: &TractionConfig) -> Self {
        Traction { mu: cfg.mu_release, ..Traction::default() }
    }

    /// Forget the floor (a new stand-up: the robot may have been carried elsewhere).
    pub fn reset(&mut self, cfg: &TractionConfig) {
        *self = Traction::new(cfg);
    }

    /// One period while balancing on the ground (`active`), else only the
    /// slip is recorded. `weight_n`: the robot's whole weight (N); `radius_m`:
    /// the wheel radius (m).
    pub fn update(
        &mut self,
        cfg: &TractionConfig,
        wheels: &[WheelInput; 2],
        active: bool,
        weight_n: f32,
        radius_m: f32,
        dt_s: f32,
    ) {
        self.slip_m_s = wheels.map(|w| w.rim_m_s - w.axle_m_s);
        self.spinning = [false; 2];
        self.active_s = if active { self.active_s + dt_s } else { 0.0 };
        if !(cfg.enabled && active) {
            self.spin_peak_m_s = [0.0; 2];
            return;
        }
        let settled = self.active_s >= cfg.settle_s;
        for ((((w, s), hist), spinning), peak) in wheels
            .iter()
            .zip(self.slip_m_s)
            .zip(self.last_nm)
            .zip(self.spinning.iter_mut())
            .zip(self.spin_peak_m_s.iter_mut())
        {
            // Spinning the way it was driven (a wheel dragged along by the body
            // slips against its torque: that is no grip it was asked for).
            let t = hist[0];
            *spinning = s.abs() > cfg.slip_m_s && s * t > 0.0;
            let peak_nm = hist.iter().fold(0.0f32, |m, t| m.max(t.abs()));
            // Only while the spin is not dying down (its slip near its peak): a
            // wheel that spins down at the cap's own torque (0.9·μ̂·N·r) says
            // nothing of the floor, and learning from it ratcheted μ̂ down by the
            // margin every period to `mu_min` (on every s07b robot that slipped,
            // μ 0.40-0.64); one that spins on or up at it needs a lower cap.
            let growing = *spinning && s.abs() > cfg.spin_down_fraction * *peak;
            *peak = if *spinning { peak.max(s.abs()) } else { 0.0 };
            let learn = growing
                && settled
                && w.load_n >= cfg.min_load_fraction * 0.5 * weight_n
                && peak_nm >= cfg.min_learn_torque_nm
                && radius_m > 0.0;
            if learn {
                let seen = (peak_nm / (w.load_n * radius_m)).max(cfg.mu_min);
                self.mu = if self.mu >= cfg.mu_release {
                    seen // the first slip: the floor was not known at all
                } else if seen < self.mu {
                    self.mu - cfg.learn_gain * (self.mu - seen)
                } else {
                    self.mu
                };
            }
        }
        if !self.spinning.iter().any(|s| *s) {
            self.mu = (self.mu + cfg.mu_recover_per_s * dt_s).min(cfg.mu_release);
        }
    }

    /// The floor's friction as found (dimensionless), or 0 while it is not known
    /// (μ̂ at `mu_release`, or traction control off): for the command governor.
    pub fn known_mu(&self, cfg: &TractionConfig) -> f32 {
        if cfg.enabled && self.mu < cfg.mu_release {
            self.mu
        } else {
            0.0
        }
    }

    /// The largest torque a wheel with `load_n` may get (N·m); infinite while μ̂
    /// is unknown or traction control is off.
    pub fn cap_nm(&self, cfg: &TractionConfig, load_n: f32, radius_m: f32) -> f32 {
        if !cfg.enabled || self.mu >= cfg.mu_release {
            return f32::INFINITY;
        }
        cfg.grip_margin * self.mu * load_n.max(0.0) * radius_m
    }

    /// A wheel's torque (N·m) from the balance's share `balance_nm` and the yaw
    /// loop's differential `yaw_nm` (already signed for this wheel), both times
    /// `scale`, within `cap_nm`: the yaw gets only what the balance leaves, and
    /// the balance is held to the cap only while the wheel `spinning`.
    pub fn wheel_torque(scale: f32, balance_nm: f32, yaw_nm: f32, cap_nm: f32, spinning: bool) -> f32 {
        if !(cap_nm < f32::INFINITY) {
            return scale * (balance_nm + yaw_nm);
        }
        let balance = if spinning { clamp(scale * balance_nm, cap_nm) } else { scale * balance_nm };
        let yaw = clamp(scale * yaw_nm, (cap_nm - balance.abs()).max(0.0));
        balance + yaw
    }

    /// Records what each wheel was given this period (the next slip's torque).
    pub fn record(&mut self, wheel_nm: [f32; 2]) {
        for (hist, t) in self.last_nm.iter_mut().zip(wheel_nm) {
            hist.rotate_right(1);
            hist[0] = t;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)] // exact copies and infinities, not computations
    use super::*;

    const W: f32 = 45.0; // weight (N)
    const R: f32 = 0.05;

    fn wheel(rim: f32, axle: f32) -> WheelInput {
        WheelInput { rim_m_s: rim, axle_m_s: axle, load_n: 0.5 * W }
    }

    /// Balancing on the ground, gripping, long enough to learn.
    fn settled() -> Traction {
        let cfg = TractionConfig::DEFAULT;
        let mut t = Traction::default();
        for _ in 0..=(cfg.settle_s / 0.002) as usize {
            t.update(&cfg, &[wheel(0.5, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
        }
        t
    }

    #[test]
    fn gripping_wheels_leave_the_torque_alone() {
        let cfg = TractionConfig::DEFAULT;
        let mut t = Traction::default();
        t.record([3.0, -3.0]);
        for _ in 0..100 {
            t.record([3.0, -3.0]);
            t.update(&cfg, &[wheel(0.5, 0.45), wheel(0.5, 0.55)], true, W, R, 0.002);
        }
        assert_eq!(t.cap_nm(&cfg, 0.5 * W, R), f32::INFINITY);
        assert_eq!(Traction::wheel_torque(1.0, 2.0, 3.0, f32::INFINITY, true), 5.0);
    }

    #[test]
    fn a_spinning_wheel_teaches_the_floor_and_caps_both() {
        let cfg = TractionConfig::DEFAULT;
        let mut t = settled();
        // 0.5 N·m spun a wheel loaded with 22.5 N: μ ≈ 0.44
        t.record([0.2, 0.5]);
        t.record([0.2, 0.3]);
        t.update(&cfg, &[wheel(0.5, 0.5), wheel(1.2, 0.1)], true, W, R, 0.002);
        assert!((t.mu - 0.5 / (22.5 * R)).abs() < 1e-4, "{}", t.mu);
        let cap = t.cap_nm(&cfg, 22.5, R);
        assert!((cap - 0.9 * 0.5).abs() < 1e-4, "{cap}");
        assert!(t.spinning[1] && !t.spinning[0]);
        // the balance keeps its torque, the yaw gets what is left
        assert!((Traction::wheel_torque(1.0, 0.3, 3.0, cap, false) - cap).abs() < 1e-6);
        assert!((Traction::wheel_torque(1.0, 0.3, -3.0, cap, false) - (0.3 - (cap - 0.3))).abs() < 1e-6);
        assert!((Traction::wheel_torque(1.0, 3.3, -3.0, cap, true) - cap).abs() < 1e-6, "spinning: the cap");
        assert!((Traction::wheel_torque(1.0, 3.3, -3.0, cap, false) - 3.3).abs() < 1e-6, "gripping: the balance");
        // a light wheel gets less
        assert!(t.cap_nm(&cfg, 5.0, R) < 0.25 * cap);
    }

    #[test]
    fn a_wheel_spinning_down_at_the_cap_teaches_nothing() {
        let cfg = TractionConfig::DEFAULT;
        let mut t = settled();
        // 1 N·m spun the right wheel (22.5 N): μ̂ ≈ 0.89
        t.record([0.0, 1.0]);
        t.update(&cfg, &[wheel(0.5, 0.5), wheel(1.0, 0.5)], true, W, R, 0.002);
        let learnt = t.mu;
        assert!((learnt - 1.0 / (22.5 * R)).abs() < 1e-4, "{learnt}");
        // held to the cap, it spins down: still spinning, but gripping more every period
        let cap = t.cap_nm(&cfg, 22.5, R);
        for k in 0..20 {
            t.record([0.0, cap]);
            let rim = 0.95 - 0.01 * k as f32;
            t.update(&cfg, &[wheel(0.5, 0.5), wheel(rim, 0.5)], true, W, R, 0.002);
            assert!(t.spinning[1]);
            assert_eq!(t.mu, learnt, "period {k}: the cap's own torque taught μ̂ {}", t.mu);
        }
        // spinning up again beyond its peak at the cap: the cap was too high, and
        // μ̂ moves `learn_gain` of the way to what this slip read
        t.record([0.0, cap]);
        t.update(&cfg, &[wheel(0.5, 0.5), wheel(1.1, 0.5)], true, W, R, 0.002);
        let seen = cap / (22.5 * R);
        assert!((t.mu - (learnt - cfg.learn_gain * (learnt - seen))).abs() < 1e-4, "{}", t.mu);
    }

    #[test]
    fn one_low_reading_moves_a_known_estimate_only_part_way() {
        let cfg = TractionConfig::DEFAULT;
        let mut t = settled();
        t.record([1.0, 0.0]); // μ̂ ≈ 0.89 from the first slip (unknown before: taken as read)
        t.update(&cfg, &[wheel(1.0, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
        let first = t.mu;
        assert!((first - 1.0 / (22.5 * R)).abs() < 1e-4);
        for _ in 0..HISTORY {
            t.record([0.0, 0.0]);
            t.update(&cfg, &[wheel(0.5, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
            // grips again
        }
        // a new spin reads 0.44 (a bump's load estimate): halfway there, not all the way
        let after_grip = t.mu;
        t.record([0.5, 0.0]);
        t.update(&cfg, &[wheel(1.0, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
        let seen = 0.5 / (22.5 * R);
        assert!((t.mu - (after_grip - cfg.learn_gain * (after_grip - seen))).abs() < 1e-4, "{}", t.mu);
        assert!(t.mu > seen + 0.1);
        // a reading above the estimate does not raise it (that is the slow recovery's job)
        for _ in 0..HISTORY {
            t.record([0.0, 0.0]);
            t.update(&cfg, &[wheel(0.5, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
        }
        let before = t.mu;
        t.record([3.0, 0.0]);
        t.update(&cfg, &[wheel(1.0, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
        assert!(t.mu <= before + cfg.mu_recover_per_s * 0.002 + 1e-6);
    }

    #[test]
    fn the_estimate_recovers_and_releases() {
        let cfg = TractionConfig::DEFAULT;
        let mut t = settled();
        t.record([0.3, 0.0]); // 0.27 seen
        t.update(&cfg, &[wheel(1.5, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
        assert!((t.mu - cfg.mu_min).abs() < 1e-6, "never below mu_min");
        t = settled();
        t.record([1.0, 0.0]);
        t.update(&cfg, &[wheel(1.5, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
        assert!(t.mu < 1.0);
        let steps = ((cfg.mu_release - t.mu) / (cfg.mu_recover_per_s * 0.002)) as usize + 2;
        for _ in 0..steps {
            t.update(&cfg, &[wheel(0.5, 0.5), wheel(0.5, 0.5)], true, W, R, 0.002);
        }
        assert_eq!(t.cap_nm(&cfg, 22.5, R), f32::INFINITY);
    }

    #[test]
    fn unloaded_braking_inactive_or_disabled_teach_nothing() {
        let cfg = TractionConfig::DEFAULT;
        let spin = [wheel(1.5, 0.5), wheel(0.5, 0.5)];
        let mut t = Traction::default();
        t.record([0.5, 0.0]);
        t.update(&cfg, &spin, true, W, R, 0.002);
        assert_eq!(t.mu, cfg.mu_release, "not settled yet");
        t = settled();
        t.record([0.5, 0.0]);
        t.update(&cfg, &[WheelInput { load_n: 2.0, ..spin[0] }, spin[1]], true, W, R, 0.002);
        assert_eq!(t.mu, cfg.mu_release, "a bouncing wheel");
        t = settled();
        t.record([0.2, 0.0]);
        t.update(&cfg, &spin, true, W, R, 0.002);
        assert_eq!(t.mu, cfg.mu_release, "a wheel given almost nothing");
        assert!(t.spinning[0], "still spinning");
        t.record([-0.5, 0.0]);
        t.update(&cfg, &spin, true, W, R, 0.002);
        assert_eq!(t.mu, cfg.mu_release, "dragged while braking");
        t.record([0.5, 0.0]);
        t.update(&cfg, &spin, false, W, R, 0.002);
        assert_eq!(t.mu, cfg.mu_release, "not balancing on the ground");
        let off = TractionConfig { enabled: false, ..cfg };
        t.update(&off, &spin, true, W, R, 0.002);
        assert_eq!(t.mu, cfg.mu_release, "disabled");
        assert!((t.slip_m_s[0] - 1.0).abs() < 1e-6, "the slip is still reported");
    }
}
