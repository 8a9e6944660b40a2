//! The controller's own past commands, per leg: the delay-aware LQR's input-history state.
//!
//! A command sent at tick k acts only after the latency (CAN frames, the motors' loops), so the
//! plant at tick k still feels u_{k−1} (and u_{k−2} with a longer latency). The design
//! (`lqr_design/delay.py`) augments the state with those inputs and gives gains on them
//! ([`Gains::k_history`]); the controller knows them exactly, since it sent them. What is kept is
//! what was commanded after the limits: each leg's wheel torque T and the virtual hip torque Tp
//! of its limited hip torques (inverse VMC), N·m.

use super::filters::clamp;
use crate::fivebar::Jacobian;
use crate::schedule::{Gains, HISTORY, HISTORY_COLUMNS, INPUTS};

/// The history terms apply only when the period is within this fraction of the design's
/// (the gains on u_{k−1} are per period: at another rate they would be wrong, and off is the
/// state feedback alone, which the design keeps stable at the delay it was made for).
pub const PERIOD_TOLERANCE: f32 = 0.1;

/// Past (T, Tp) commands of both legs, newest first (N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InputHistory {
    legs: [[[f32; INPUTS]; HISTORY]; 2],
}

impl InputHistory {
    /// True when `dt_s` is the period the gains were designed at (`period_s`, s).
    pub fn period_matches(dt_s: f32, period_s: f32) -> bool {
        period_s > 0.0 && (dt_s - period_s).abs() <= PERIOD_TOLERANCE * period_s
    }

    /// The history's share of leg `leg`'s (T, Tp) this period (N·m): −K_h·[u_{k−1}; u_{k−2}];
    /// zero when `applies` is false (another control period than the design's).
    pub fn feedback(&self, leg: usize, gains: &Gains, applies: bool) -> [f32; INPUTS] {
        let mut out = [0.0f32; INPUTS];
        let Some(past) = self.legs.get(leg) else { return out };
        if !applies {
            return out;
        }
        for (o, krow) in out.iter_mut().zip(&gains.k_history) {
            let flat = past.iter().flatten();
            *o = -krow.iter().zip(flat).map(|(k, u)| k * u).sum::<f32>();
        }
        out
    }

    /// Records this period's commands: per leg the limited wheel torque (N·m, clamped to
    /// `wheel_limit_nm`) and the virtual torque of the limited hip torques (T1, T4) through that
    /// leg's Jacobian (no Jacobian, or a singular one: no hip torque was meant, 0).
    pub fn record(
        &mut self,
        jacobians: [Option<&Jacobian>; 2],
        hip_nm: &[[f32; 2]; 2],
        wheel_nm: &[f32; 2],
        wheel_limit_nm: f32,
    ) {
        for (((past, j), h), w) in self.legs.iter_mut().zip(jacobians).zip(hip_nm).zip(wheel_nm) {
            let tp = j.and_then(|j| j.virtual_forces(h[0], h[1]).ok()).map_or(0.0, |(_, tp)| tp);
            let now = [finite_or_zero(clamp(*w, wheel_limit_nm)), finite_or_zero(tp)];
            past.rotate_right(1);
            if let Some(first) = past.first_mut() {
                *first = now;
            }
        }
    }

    /// The stored commands of leg `leg`, newest first (N·m), as the history columns.
    pub fn columns(&self, leg: usize) -> [f32; HISTORY_COLUMNS] {
        let mut out = [0.0f32; HISTORY_COLUMNS];
        if let Some(past) = self.legs.get(leg) {
            for (o, u) in out.iter_mut().zip(past.iter().flatten()) {
                *o = *u;
            }
        }
        out
    }
}

fn finite_or_zero(v: f32) -> f32 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)]
    use super::*;
    use crate::fivebar::FiveBar;
    use crate::gains::GAINS;

    fn jacobian() -> Jacobian {
        let fb = FiveBar::SEED;
        let pose = fb.forward(core::f32::consts::PI - 0.6, 0.6).unwrap_or_default();
        fb.jacobian(&pose).unwrap_or_default()
    }

    #[test]
    fn it_keeps_the_last_periods_newest_first() {
        let mut h = InputHistory::default();
        let j = jacobian();
        let hip = |tp: f32| j.joint_torques(0.0, tp).map(|(a, b)| [a, b]).unwrap_or_default();
        h.record([Some(&j), Some(&j)], &[hip(1.0), hip(-1.0)], &[0.5, -0.5], 6.0);
        h.record([Some(&j), Some(&j)], &[hip(2.0), hip(-2.0)], &[9.0, -1.5], 6.0);
        let c = h.columns(0);
        assert!((c[0] - 6.0).abs() < 1e-6, "clamped to the wheel limit: {c:?}");
        assert!((c[1] - 2.0).abs() < 1e-4 && (c[2] - 0.5).abs() < 1e-6 && (c[3] - 1.0).abs() < 1e-4, "{c:?}");
        let r = h.columns(1);
        assert!((r[0] + 1.5).abs() < 1e-6 && (r[1] + 2.0).abs() < 1e-4, "{r:?}");
        assert_eq!(h.columns(2), [0.0; HISTORY_COLUMNS]);
    }

    #[test]
    fn feedback_is_minus_the_gains_times_the_history_at_the_design_period_only() {
        let mut h = InputHistory::default();
        h.record([None, None], &[[0.0; 2]; 2], &[1.0, 0.0], 6.0);
        let g = GAINS.eval(0.18);
        let at = InputHistory::period_matches(GAINS.period_s, GAINS.period_s);
        let f = h.feedback(0, &g, at);
        assert!(at && (f[0] + g.k_history[0][0]).abs() < 1e-6 && (f[1] + g.k_history[1][0]).abs() < 1e-6);
        assert!(g.k_history[0][0] != 0.0 && g.k_history[1][1] != 0.0, "the design has history gains");
        assert!(!InputHistory::period_matches(0.5 * GAINS.period_s, GAINS.period_s));
        assert_eq!(h.feedback(0, &g, false), [0.0; INPUTS]);
        assert_eq!(h.feedback(1, &g, true), [0.0; INPUTS], "the right leg commanded nothing");
        assert_eq!(h.feedback(5, &g, true), [0.0; INPUTS]);
    }

    #[test]
    fn non_finite_commands_are_not_kept() {
        let mut h = InputHistory::default();
        h.record([None, None], &[[f32::NAN; 2]; 2], &[f32::NAN, f32::INFINITY], 6.0);
        assert!(h.columns(0).iter().chain(&h.columns(1)).all(|v| v.is_finite()));
    }
}
