//! The LQR gain schedule: K(L0) from cubic fits, evaluated by Horner's rule.
//!
//! The coefficients are generated ([`crate::gains::GAINS`]); outside the
//! designed range the schedule clamps L0 and says so — it never extrapolates a
//! cubic.

/// Number of LQR states: θ, θ̇, x, ẋ, φ, φ̇.
pub const STATES: usize = 6;
/// Number of LQR inputs: wheel torque T, hip torque Tp.
pub const INPUTS: usize = 2;
/// Past control periods whose inputs the law may use (the delay-aware design's input history).
pub const HISTORY: usize = 2;
/// Input-history columns: u_{k−1}[T], u_{k−1}[Tp], u_{k−2}[T], u_{k−2}[Tp].
pub const HISTORY_COLUMNS: usize = INPUTS * HISTORY;

/// Cubic fits of every gain in the virtual leg length L0 (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainTable {
    /// Shortest leg the gains were designed for (m).
    pub l0_min_m: f32,
    /// Longest leg the gains were designed for (m).
    pub l0_max_m: f32,
    /// Control period the discrete gains were designed at (s); the input-history
    /// terms hold only at this period.
    pub period_s: f32,
    /// `coeffs[i][j] = [c0, c1, c2, c3]`: K_ij(L0) = c0 + c1·L0 + c2·L0² + c3·L0³.
    pub coeffs: [[[f32; 4]; STATES]; INPUTS],
    /// The same for the gains on the controller's own past inputs, columns
    /// [`HISTORY_COLUMNS`] (N·m per N·m).
    pub history_coeffs: [[[f32; 4]; HISTORY_COLUMNS]; INPUTS],
}

/// K at one leg length: `k[i][j]` maps state j to input i, u = −K (x − x_ref).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gains {
    /// The gain matrix (row 0 → T (N·m), row 1 → Tp (N·m)).
    pub k: [[f32; STATES]; INPUTS],
    /// Gains on the past inputs (columns: [`HISTORY_COLUMNS`]), u = −K x − K_h u_hist.
    pub k_history: [[f32; HISTORY_COLUMNS]; INPUTS],
    /// The leg length the gains were evaluated at, after clamping (m).
    pub l0_used_m: f32,
    /// True when the requested L0 was outside the table's range (or not finite).
    pub clamped: bool,
}

impl GainTable {
    /// The table with every gain multiplied by `factor` (K is linear in the
    /// coefficients); for robustness studies and the suite's mutants.
    pub fn scaled(self, factor: f32) -> GainTable {
        let mut t = self;
        for c in t.coeffs.iter_mut().flatten().flatten().chain(t.history_coeffs.iter_mut().flatten().flatten()) {
            *c *= factor;
        }
        t
    }

    /// K(L0). A non-finite L0 is treated as the middle of the range and flagged.
    pub fn eval(&self, l0_m: f32) -> Gains {
        let (l0, clamped) = if !l0_m.is_finite() {
            (0.5 * (self.l0_min_m + self.l0_max_m), true)
        } else if l0_m < self.l0_min_m {
            (self.l0_min_m, true)
        } else if l0_m > self.l0_max_m {
            (self.l0_max_m, true)
        } else {
            (l0_m, false)
        };
        let mut k = [[0.0; STATES]; INPUTS];
        for (row, coeff_row) in k.iter_mut().zip(&self.coeffs) {
            horner_row(row, coeff_row, l0);
        }
        let mut k_history = [[0.0; HISTORY_COLUMNS]; INPUTS];
        for (row, coeff_row) in k_history.iter_mut().zip(&self.history_coeffs) {
            horner_row(row, coeff_row, l0);
        }
        Gains { k, k_history, l0_used_m: l0, clamped }
    }
}

/// One row of gains at `l0` (m) from its cubics.
fn horner_row(row: &mut [f32], coeffs: &[[f32; 4]], l0: f32) {
    for (kij, c) in row.iter_mut().zip(coeffs) {
        // Horner: ((c3·L + c2)·L + c1)·L + c0, unfused (libm's fmaf
        // is software f64 on the M4F; Rust never contracts this)
        *kij = ((c[3] * l0 + c[2]) * l0 + c[1]) * l0 + c[0];
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::float_cmp)]
    use super::*;
    use crate::gains::{GAINS, ROBOT};
    use crate::FiveBar;

    #[test]
    fn a_scaled_table_scales_every_gain() {
        let t = GAINS.scaled(0.6);
        for l0 in [GAINS.l0_min_m, 0.2, GAINS.l0_max_m] {
            let (a, b) = (GAINS.eval(l0), t.eval(l0));
            for (ra, rb) in a.k.iter().zip(&b.k) {
                for (ka, kb) in ra.iter().zip(rb) {
                    assert!((kb - 0.6 * ka).abs() <= 1e-5 * ka.abs().max(1.0), "{ka} -> {kb}");
                }
            }
        }
    }

    #[test]
    fn horner_matches_the_power_series() {
        for i in 0..=20 {
            let l0 = GAINS.l0_min_m + (GAINS.l0_max_m - GAINS.l0_min_m) * i as f32 / 20.0;
            let g = GAINS.eval(l0);
            assert!(!g.clamped);
            for r in 0..INPUTS {
                for s in 0..STATES {
                    let c = GAINS.coeffs[r][s];
                    let l = l0 as f64;
                    let p = c[0] as f64 + c[1] as f64 * l + c[2] as f64 * l * l + c[3] as f64 * l * l * l;
                    assert!((g.k[r][s] as f64 - p).abs() <= 1e-4 * (1.0 + p.abs()), "K[{r}][{s}] at {l0}");
                }
            }
        }
    }

    #[test]
    fn outside_the_range_it_clamps_and_says_so() {
        let lo = GAINS.eval(GAINS.l0_min_m - 0.05);
        assert!(lo.clamped);
        assert_eq!(lo.k, GAINS.eval(GAINS.l0_min_m).k);
        assert_eq!(lo.l0_used_m, GAINS.l0_min_m);
        let hi = GAINS.eval(1.0);
        assert!(hi.clamped);
        assert_eq!(hi.k, GAINS.eval(GAINS.l0_max_m).k);
        let nan = GAINS.eval(f32::NAN);
        assert!(nan.clamped && nan.k.iter().flatten().all(|v| v.is_finite()));
    }

    #[test]
    fn generated_robot_is_the_seed_robot() {
        let s = FiveBar::SEED;
        let g = ROBOT.five_bar;
        for (a, b) in [(g.l1_m, s.l1_m), (g.l2_m, s.l2_m), (g.l3_m, s.l3_m), (g.l4_m, s.l4_m), (g.l5_m, s.l5_m)] {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        let sum = ROBOT.body_mass_kg + 2.0 * (ROBOT.leg_mass_kg + ROBOT.wheel_mass_kg);
        assert!((sum - ROBOT.total_mass_kg).abs() < 1e-4);
        assert!((ROBOT.total_mass_kg - 4.635).abs() < 1e-3);
    }
}
