//! The command path to the joints: the latency line of whole control periods (or a
//! latency as a time, at physics-step resolution), lost and unpowered commands, each
//! motor's current (torque) loop and torque constant, the torque–speed envelopes, and the
//! torque the motor reports (an estimate from its current, with gain error and offset).

use std::collections::VecDeque;

use crate::layout::MOTORS;

/// A motor's torque–speed envelope (wheelleg.motors.MotorSpec, from the parameter file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Envelope {
    /// Peak torque, N·m.
    pub peak_torque_nm: f64,
    /// Slope of the voltage limit line, N·m per rad/s.
    pub speed_droop_nm_per_rad_s: f64,
    /// Speed where the voltage limit line reaches zero torque, rad/s.
    pub no_load_speed_rad_s: f64,
}

impl Envelope {
    /// The envelope at `scale` × the rated bus voltage: the back-EMF line's no-load speed
    /// moves with the voltage; its slope (winding resistance) and the peak (the driver's
    /// current limit) stay.
    pub fn at_voltage(&self, scale: f64) -> Envelope {
        Envelope { no_load_speed_rad_s: self.no_load_speed_rad_s * scale, ..*self }
    }

    /// The torque the motor delivers for `tau_nm` at joint speed `w_rad_s`: the peak, and
    /// while motoring (τ·ω > 0) the voltage limit line.
    pub fn limit(&self, tau_nm: f64, w_rad_s: f64) -> f64 {
        let mut cap = self.peak_torque_nm;
        if tau_nm * w_rad_s > 0.0 {
            let line = self.speed_droop_nm_per_rad_s * (self.no_load_speed_rad_s - w_rad_s.abs());
            cap = if line < 0.0 { 0.0 } else { line.min(cap) };
        }
        if tau_nm > cap {
            cap
        } else if tau_nm < -cap {
            -cap
        } else {
            tau_nm
        }
    }
}

/// Joint-frame commands in flight: what the controller sent `periods` ago acts now. NaN
/// marks a command that never arrived (a lost frame): the motor keeps its last one.
#[derive(Clone, Debug, PartialEq)]
pub struct LatencyLine {
    line: VecDeque<[f64; MOTORS]>,
}

impl LatencyLine {
    /// A line of `periods` commands, all zero.
    pub fn new(periods: usize) -> LatencyLine {
        LatencyLine { line: std::iter::repeat([0.0; MOTORS]).take(periods).collect() }
    }

    /// Its length in control periods.
    pub fn periods(&self) -> usize {
        self.line.len()
    }

    /// Puts this period's command in and returns the one that acts now.
    pub fn push(&mut self, joint: [f64; MOTORS]) -> [f64; MOTORS] {
        if self.line.is_empty() {
            return joint;
        }
        self.line.push_back(joint);
        self.line.pop_front().unwrap_or(joint)
    }
}

/// How one motor departs from an ideal torque source (`Default`: it does not).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorModel {
    /// Time constant of the closed current (torque) loop, s; 0: the command acts at once.
    pub current_tau_s: f64,
    /// Applied torque per commanded torque (the real torque constant over the nominal one).
    pub strength: f64,
    /// Reported torque per applied torque (the estimate from the q-axis current).
    pub reading_gain: f64,
    /// Offset of the reported torque, N·m (motor frame).
    pub reading_offset_nm: f64,
    /// Encoder zero error: reported angle − true angle, rad (motor frame).
    pub encoder_offset_rad: f64,
    /// Gearbox backlash, the total play between motor and joint, rad (0: none).
    pub backlash_rad: f64,
}

/// A motor's fixed electrical and mechanical numbers (what the battery, thermal and
/// backlash models compute with; they change nothing by themselves).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorConstants {
    /// Torque per phase current at the output, N·m/A.
    pub torque_constant_nm_per_a: f64,
    /// Winding (line) resistance, Ω.
    pub resistance_ohm: f64,
    /// Rotor inertia seen at the output (the joint's armature), kg·m².
    pub rotor_inertia_kgm2: f64,
}

impl Default for MotorModel {
    fn default() -> Self {
        MotorModel {
            current_tau_s: 0.0,
            strength: 1.0,
            reading_gain: 1.0,
            reading_offset_nm: 0.0,
            encoder_offset_rad: 0.0,
            backlash_rad: 0.0,
        }
    }
}

impl MotorModel {
    /// The model changes nothing (the ideal path is taken, bit for bit).
    #[allow(clippy::float_cmp)] // exactly the defaults
    pub fn ideal(&self) -> bool {
        *self == MotorModel::default()
    }

    /// The torque the motor reports for `applied_nm` (motor frame).
    pub fn reading(&self, applied_nm: f64) -> f64 {
        self.reading_gain * applied_nm + self.reading_offset_nm
    }
}

/// A first-order current (torque) loop, exact over a physics step of constant set point:
/// `output` is the mean torque over the step (what the joint's momentum integrates).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentLoop {
    /// Torque at the end of the last step, N·m.
    pub torque_nm: f64,
}

impl CurrentLoop {
    /// One physics step of `dt_s` towards `target_nm` with time constant `tau_s`; returns
    /// the mean torque over the step.
    pub fn step(&mut self, target_nm: f64, tau_s: f64, dt_s: f64) -> f64 {
        if tau_s <= 0.0 {
            self.torque_nm = target_nm;
            return target_nm;
        }
        let decay = (-dt_s / tau_s).exp();
        let gap = self.torque_nm - target_nm;
        self.torque_nm = target_nm + gap * decay;
        target_nm + gap * tau_s / dt_s * (1.0 - decay)
    }
}

/// Gearbox backlash between a motor and its joint: a dead band of `play` where no torque
/// passes. While the motor side is in the band it turns freely against the joint under its
/// own torque (its rotor inertia), and torque passes again once it meets the far flank; the
/// impact there is not modelled (the relative speed is lost). The joint keeps the armature
/// in MuJoCo (the rotor inertia is not taken out of it while in the band).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Backlash {
    /// Motor-side angle − joint angle, rad, within ±play/2 (the encoder sits on the motor side).
    pub gap_rad: f64,
    /// Its rate, rad/s.
    pub gap_speed_rad_s: f64,
}

impl Backlash {
    /// One physics step of `dt_s` with the motor torque `torque_nm`; returns the mean torque
    /// the joint gets over the step.
    pub fn step(&mut self, torque_nm: f64, play_rad: f64, inertia_kgm2: f64, dt_s: f64) -> f64 {
        if play_rad <= 0.0 || inertia_kgm2 <= 0.0 {
            return torque_nm;
        }
        let half = 0.5 * play_rad;
        let pushing = |gap: f64| (torque_nm > 0.0 && gap >= half) || (torque_nm < 0.0 && gap <= -half);
        if pushing(self.gap_rad) {
            self.gap_rad = self.gap_rad.clamp(-half, half);
            self.gap_speed_rad_s = 0.0;
            return torque_nm;
        }
        // free in the band: gap(t) = g + v t + a t²/2 until it meets a flank
        let (g, v, a) = (self.gap_rad, self.gap_speed_rad_s, torque_nm / inertia_kgm2);
        let end = g + v * dt_s + 0.5 * a * dt_s * dt_s;
        if end.abs() < half {
            self.gap_rad = end;
            self.gap_speed_rad_s = v + a * dt_s;
            return 0.0;
        }
        let flank = if end > 0.0 { half } else { -half };
        let hit = first_time_at(g - flank, v, a, dt_s);
        self.gap_rad = flank;
        self.gap_speed_rad_s = 0.0;
        if pushing(flank) {
            torque_nm * (dt_s - hit) / dt_s
        } else {
            0.0 // coasting into the flank it does not push
        }
    }
}

/// The first t in [0, dt] with d + v t + a t²/2 = 0 (d ≠ 0 of the sign the motion
/// removes); dt when there is none.
fn first_time_at(d: f64, v: f64, a: f64, dt: f64) -> f64 {
    let roots: [f64; 2] = if a.abs() < 1e-15 {
        [if v.abs() > 0.0 { -d / v } else { dt }, dt]
    } else {
        let disc = v * v - 2.0 * a * d;
        if disc < 0.0 {
            [dt, dt]
        } else {
            let r = disc.sqrt();
            [(-v - r) / a, (-v + r) / a]
        }
    };
    roots.into_iter().filter(|t| (0.0..=dt).contains(t)).fold(dt, f64::min)
}

/// Joint-frame commands in flight, each due at a physics step (a latency as a time, with
/// jitter and bus delays per motor): NaN marks a motor the entry does not command.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimedLine {
    line: VecDeque<(i64, [f64; MOTORS])>,
}

impl TimedLine {
    /// A command that acts from physics step `due_step`.
    pub fn push_at(&mut self, due_step: i64, joint: [f64; MOTORS]) {
        self.line.push_back((due_step, joint));
    }

    /// Hands the commands due by physics step `step` to `apply`, in the order they were sent,
    /// and drops them (no allocation: this runs every physics step).
    pub fn take_due(&mut self, step: i64, mut apply: impl FnMut([f64; MOTORS])) {
        self.line.retain(|(s, j)| {
            let now = *s <= step;
            if now {
                apply(*j);
            }
            !now
        });
    }

    /// Nothing in flight.
    pub fn is_empty(&self) -> bool {
        self.line.is_empty()
    }
}

/// Physics steps after the send step until a command `delay_s` old acts: the first step
/// that starts at or after it elapsed.
pub fn steps_after(delay_s: f64, timestep_s: f64) -> i64 {
    (delay_s / timestep_s - 1e-9).ceil().max(0.0) as i64
}

/// The command in force per motor after `arrived` (NaN: not arrived → keep `previous`);
/// an unpowered motor applies nothing.
pub fn in_force(arrived: [f64; MOTORS], previous: &[f64; MOTORS], powered: &[bool; MOTORS]) -> [f64; MOTORS] {
    core::array::from_fn(|m| {
        let a = arrived.get(m).copied().unwrap_or(0.0);
        if !powered.get(m).copied().unwrap_or(true) {
            0.0
        } else if a.is_nan() {
            previous.get(m).copied().unwrap_or(0.0)
        } else {
            a
        }
    })
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::unwrap_used)] // exact values are what these tests check
mod tests {
    use super::*;

    #[test]
    fn latency_line_delays_by_whole_periods() {
        let mut l = LatencyLine::new(2);
        let a = [1.0; MOTORS];
        let b = [2.0; MOTORS];
        assert_eq!(l.push(a), [0.0; MOTORS]);
        assert_eq!(l.push(b), [0.0; MOTORS]);
        assert_eq!(l.push([3.0; MOTORS]), a);
        assert_eq!(l.push([4.0; MOTORS]), b);
        assert_eq!(LatencyLine::new(0).push(a), a);
    }

    #[test]
    fn envelope_caps_at_peak_and_on_the_voltage_line_only_while_motoring() {
        let e = Envelope { peak_torque_nm: 6.0, speed_droop_nm_per_rad_s: 0.5, no_load_speed_rad_s: 30.0 };
        assert_eq!(e.limit(10.0, 0.0), 6.0);
        assert_eq!(e.limit(-10.0, 0.0), -6.0);
        assert_eq!(e.limit(10.0, 26.0), 2.0); // motoring at 26 rad/s: 0.5·(30 − 26)
        assert_eq!(e.limit(-10.0, 26.0), -6.0); // braking: the peak only
        assert_eq!(e.limit(1.0, 40.0), 0.0); // past no-load speed
    }

    #[test]
    fn a_sagging_battery_narrows_the_envelope_while_motoring_only() {
        let e = Envelope { peak_torque_nm: 6.0, speed_droop_nm_per_rad_s: 0.5, no_load_speed_rad_s: 30.0 };
        let sag = e.at_voltage(22.0 / 24.0); // a 6S pack near empty on a 24 V rated motor
        assert_eq!(sag.no_load_speed_rad_s, 27.5);
        assert_eq!(e.limit(10.0, 26.0), 2.0);
        assert_eq!(sag.limit(10.0, 26.0), 0.75); // 0.5·(27.5 − 26)
        assert_eq!(sag.limit(-10.0, 26.0), -6.0); // braking: the peak still
        assert_eq!(sag.limit(10.0, 0.0), 6.0);
        assert_eq!(e.at_voltage(1.0), e);
    }

    #[test]
    fn lost_commands_hold_and_unpowered_motors_apply_nothing() {
        let mut arrived = [1.0; MOTORS];
        arrived[2] = f64::NAN;
        let mut powered = [true; MOTORS];
        powered[5] = false;
        let got = in_force(arrived, &[9.0; MOTORS], &powered);
        assert_eq!(got, [1.0, 1.0, 9.0, 1.0, 1.0, 0.0]);
    }

    #[test]
    fn current_loop_rises_first_order_and_its_step_mean_conserves_impulse() {
        let (tau, dt) = (0.5e-3, 1e-3);
        let mut l = CurrentLoop::default();
        let first = l.step(1.0, tau, dt);
        // mean over the first step: 1 − τ/dt·(1 − e^(−dt/τ))
        assert!((first - (1.0 - 0.5 * (1.0 - (-2.0f64).exp()))).abs() < 1e-12);
        assert!((l.torque_nm - (1.0 - (-2.0f64).exp())).abs() < 1e-12);
        // 10–90 % rise time of a first-order loop: τ·ln 9
        let mut fine = CurrentLoop::default();
        let h = 1e-6;
        let (mut t10, mut t90, mut t) = (None, None, 0.0);
        while t90.is_none() {
            fine.step(1.0, tau, h);
            t += h;
            if t10.is_none() && fine.torque_nm >= 0.1 {
                t10 = Some(t);
            }
            if fine.torque_nm >= 0.9 {
                t90 = Some(t);
            }
        }
        let rise = t90.unwrap() - t10.unwrap();
        assert!((rise - tau * 9f64.ln()).abs() < 2e-6, "rise time {rise}");
        // the impulse over many steps equals the fine-grained one
        let mut a = CurrentLoop::default();
        let coarse: f64 = (0..5).map(|_| a.step(2.0, tau, dt) * dt).sum();
        let mut b = CurrentLoop::default();
        let finei: f64 = (0..5000).map(|_| b.step(2.0, tau, 1e-6) * 1e-6).sum();
        assert!((coarse - finei).abs() < 1e-8);
        // no loop: the command itself
        assert_eq!(CurrentLoop::default().step(3.0, 0.0, dt), 3.0);
    }

    #[test]
    fn reported_torque_carries_gain_and_offset_and_defaults_are_ideal() {
        let m = MotorModel { reading_gain: 0.95, reading_offset_nm: 0.05, ..MotorModel::default() };
        assert!((m.reading(2.0) - 1.95).abs() < 1e-12);
        assert!(!m.ideal());
        assert!(MotorModel::default().ideal());
        assert_eq!(MotorModel::default().reading(1.25), 1.25);
    }

    #[test]
    fn backlash_is_a_dead_band_on_torque_reversal() {
        let (play, j, dt) = (0.0087, 1.2e-3, 1e-4); // 0.5° of play, the hip armature
        let mut b = Backlash::default();
        // from the middle of the band: nothing passes until the flank is met
        let to_flank = (2.0 * 0.5 * play * j / 1.0f64).sqrt(); // half the play at 1 N·m
        let mut passed = vec![];
        for _ in 0..100 {
            passed.push(b.step(1.0, play, j, dt));
        }
        let dead = passed.iter().take_while(|&&t| t < 1.0).count() as f64 * dt;
        assert!((dead - to_flank).abs() <= dt, "dead time {dead} vs {to_flank}");
        assert_eq!(b.gap_rad, 0.5 * play);
        // the impulse lost is the torque over the dead time (mean torque per step)
        let lost = 100.0 * dt - passed.iter().sum::<f64>() * dt;
        assert!((lost - to_flank).abs() < 1e-9, "lost impulse {lost} vs {to_flank}");
        // reversal: the whole play to cross at −1 N·m
        let across = (2.0 * play * j / 1.0f64).sqrt();
        let rev: Vec<f64> = (0..200).map(|_| b.step(-1.0, play, j, dt)).collect();
        let lost_rev = 200.0 * dt + rev.iter().sum::<f64>() * dt;
        assert!((lost_rev - across).abs() < 1e-9, "reversal dead time {lost_rev} vs {across}");
        assert_eq!(b.gap_rad, -0.5 * play);
        // pushing on a flank passes everything; no play is no band
        assert_eq!(b.step(-0.3, play, j, dt), -0.3);
        assert_eq!(Backlash::default().step(2.0, 0.0, j, dt), 2.0);
        // zero torque in the band: it coasts, passes nothing
        let mut c = Backlash { gap_rad: 0.0, gap_speed_rad_s: 0.0 };
        assert_eq!(c.step(0.0, play, j, dt), 0.0);
        assert_eq!(c.gap_rad, 0.0);
    }

    #[test]
    fn timed_line_delays_by_physics_steps() {
        let mut l = TimedLine::default();
        l.push_at(3, [1.0; MOTORS]);
        l.push_at(5, [2.0; MOTORS]);
        l.push_at(4, [3.0; MOTORS]); // a motor whose frame came sooner
        let due = |l: &mut TimedLine, step| {
            let mut out = vec![];
            l.take_due(step, |j| out.push(j));
            out
        };
        assert!(due(&mut l, 2).is_empty());
        assert_eq!(due(&mut l, 3), vec![[1.0; MOTORS]]);
        assert_eq!(due(&mut l, 4), vec![[3.0; MOTORS]]);
        assert_eq!(due(&mut l, 9), vec![[2.0; MOTORS]]);
        assert!(l.is_empty());
        assert_eq!(steps_after(0.003, 0.001), 3);
        assert_eq!(steps_after(0.0031, 0.001), 4);
        assert_eq!(steps_after(0.0, 0.001), 0);
    }
}
