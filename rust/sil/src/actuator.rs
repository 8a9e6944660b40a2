//! The command path to the joints: the latency line of whole control periods, lost and
//! unpowered commands, and the motors' torque–speed envelopes.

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
    fn lost_commands_hold_and_unpowered_motors_apply_nothing() {
        let mut arrived = [1.0; MOTORS];
        arrived[2] = f64::NAN;
        let mut powered = [true; MOTORS];
        powered[5] = false;
        let got = in_force(arrived, &[9.0; MOTORS], &powered);
        assert_eq!(got, [1.0, 1.0, 9.0, 1.0, 1.0, 0.0]);
    }
}
