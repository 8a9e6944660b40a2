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
}

impl Default for MotorModel {
    fn default() -> Self {
        MotorModel {
            current_tau_s: 0.0,
            strength: 1.0,
            reading_gain: 1.0,
            reading_offset_nm: 0.0,
            encoder_offset_rad: 0.0,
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

/// Joint-frame commands in flight with a latency of whole physics steps: a command sent
/// before physics step s acts from step s + `steps`.
#[derive(Clone, Debug, PartialEq)]
pub struct TimedLine {
    steps: i64,
    line: VecDeque<(i64, [f64; MOTORS])>,
}

impl TimedLine {
    /// A line of `steps` physics steps of latency, empty.
    pub fn new(steps: usize) -> TimedLine {
        TimedLine { steps: steps as i64, line: VecDeque::new() }
    }

    /// A command sent before physics step `step`.
    pub fn push(&mut self, step: i64, joint: [f64; MOTORS]) {
        self.line.push_back((step + self.steps, joint));
    }

    /// The commands due at physics step `step`, oldest first (NaN: a lost command).
    pub fn due(&mut self, step: i64) -> impl Iterator<Item = [f64; MOTORS]> + '_ {
        let n = self.line.iter().take_while(|(s, _)| *s <= step).count();
        self.line.drain(..n).map(|(_, j)| j)
    }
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
    fn timed_line_delays_by_physics_steps() {
        let mut l = TimedLine::new(3);
        l.push(0, [1.0; MOTORS]);
        l.push(2, [2.0; MOTORS]);
        assert_eq!(l.due(2).count(), 0);
        assert_eq!(l.due(3).collect::<Vec<_>>(), vec![[1.0; MOTORS]]);
        assert_eq!(l.due(4).count(), 0);
        assert_eq!(l.due(5).collect::<Vec<_>>(), vec![[2.0; MOTORS]]);
        let mut z = TimedLine::new(0);
        z.push(7, [4.0; MOTORS]);
        assert_eq!(z.due(7).collect::<Vec<_>>(), vec![[4.0; MOTORS]]);
    }
}
