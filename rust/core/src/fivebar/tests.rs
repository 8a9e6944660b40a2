//! Five-bar tests: an independent f64 oracle of the seed's equations
//! (2.1)–(2.4), finite differences, virtual power, round trips, garbage input.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic)]

use super::*;
use proptest::prelude::*;

const SEED: FiveBar = FiveBar::SEED;

/// Seed eq. 2.2 in f64: φ2 = 2·atan2(B0 + √(A0² + B0² − C0²), A0 + C0);
/// returns (L0, φ0).
fn fk64(phi1: f64, phi4: f64) -> Option<(f64, f64)> {
    let (l1, l2, l3, l4, l5) = (0.11f64, 0.18, 0.18, 0.11, 0.09);
    let (bx, by) = (l1 * phi1.cos(), l1 * phi1.sin());
    let (dx, dy) = (l5 + l4 * phi4.cos(), l4 * phi4.sin());
    let a0 = 2.0 * l2 * (dx - bx);
    let b0 = 2.0 * l2 * (dy - by);
    let bd2 = (dx - bx).powi(2) + (dy - by).powi(2);
    let c0 = l2 * l2 + bd2 - l3 * l3;
    let disc = a0 * a0 + b0 * b0 - c0 * c0;
    if disc <= 0.0 {
        return None;
    }
    let phi2 = 2.0 * (b0 + disc.sqrt()).atan2(a0 + c0);
    let cx = bx + l2 * phi2.cos();
    let cy = by + l2 * phi2.sin();
    Some(((cx - l5 / 2.0).hypot(cy), cy.atan2(cx - l5 / 2.0)))
}

/// Thigh angles below AE (a1 = π − φ1, a4 = φ4) over a range wider than the
/// robot's joint limits.
fn pose_strategy() -> impl Strategy<Value = (f32, f32)> {
    (-0.3f32..1.75, -0.3f32..1.75).prop_map(|(a1, a4)| (PI - a1, a4))
}

fn well_conditioned(p: &LegPose) -> bool {
    libm::sinf(p.phi3_rad - p.phi2_rad).abs() > 0.05 && libm::sinf(p.phi1_rad - p.phi2_rad).abs() > 0.05
}

#[test]
fn symmetric_pose_is_vertical_and_matches_design_figures() {
    // DESIGN.md §2: a = 0 gives L0 = 0.092 m; the stop a = 0.10472 gives 0.1040 m.
    let p = SEED.forward(PI, 0.0).unwrap();
    assert!((p.l0_m - 0.09152).abs() < 1e-4, "{}", p.l0_m);
    assert!((p.phi0_rad - PI / 2.0).abs() < 1e-5);
    let p = SEED.forward(PI - 0.10472, 0.10472).unwrap();
    assert!((p.l0_m - 0.10403).abs() < 1e-4, "{}", p.l0_m);
    let p = SEED.forward(PI - 1.6, 1.6).unwrap();
    assert!((p.l0_m - 0.28504).abs() < 1e-4, "{}", p.l0_m);
}

#[test]
fn forward_agrees_with_the_seed_formula() {
    let mut n = 0;
    for i in 0..40 {
        for k in 0..40 {
            let a1 = -0.3 + 2.0 * i as f32 / 39.0;
            let a4 = -0.3 + 2.0 * k as f32 / 39.0;
            let (phi1, phi4) = (PI - a1, a4);
            let (Ok(p), Some((l0, phi0))) = (SEED.forward(phi1, phi4), fk64(phi1 as f64, phi4 as f64)) else {
                continue;
            };
            assert!((p.l0_m as f64 - l0).abs() < 2e-6, "l0 at {phi1} {phi4}: {} vs {l0}", p.l0_m);
            assert!((p.phi0_rad as f64 - phi0).abs() < 2e-5, "phi0 at {phi1} {phi4}");
            n += 1;
        }
    }
    assert!(n > 1000, "only {n} reachable poses");
}

#[test]
fn unreachable_pose_is_an_error_not_nan() {
    // Hips 0.5 m apart with the thighs spread: |BD| = 0.72 m > L2 + L3.
    let wide = FiveBar { l5_m: 0.5, ..SEED };
    assert!(matches!(wide.forward(PI, 0.0), Err(Error::Unreachable { .. })));
    // Unequal shanks with the knees on top of each other: |BD| = 0 < |L2 − L3|.
    let uneven = FiveBar { l3_m: 0.15, l5_m: 0.02, l1_m: 0.01, l4_m: 0.01, ..SEED };
    assert!(matches!(uneven.forward(0.0, PI), Err(Error::Unreachable { .. })));
}

#[test]
fn non_finite_inputs_name_the_input() {
    assert!(matches!(SEED.forward(f32::NAN, 0.3), Err(Error::NonFinite { name: "phi1_rad", .. })));
    assert!(matches!(SEED.forward(2.0, f32::INFINITY), Err(Error::NonFinite { name: "phi4_rad", .. })));
    assert!(matches!(SEED.inverse(f32::NEG_INFINITY, 1.5), Err(Error::NonFinite { name: "l0_m", .. })));
    let p = SEED.forward(PI - 0.6, 0.6).unwrap();
    assert!(matches!(SEED.joint_torques(&p, f32::NAN, 0.0), Err(Error::NonFinite { name: "force_n", .. })));
    assert!(matches!(SEED.virtual_forces(&p, 0.0, f32::INFINITY), Err(Error::NonFinite { name: "t4_nm", .. })));
    assert!(matches!(SEED.virtual_forces(&p, f32::MAX, -f32::MAX), Err(Error::Overflow { .. })));
}

#[test]
fn geometry_is_validated() {
    assert!(matches!(FiveBar::new(0.11, -0.18, 0.18, 0.11, 0.09), Err(Error::OutOfRange { name: "l2_m", .. })));
    assert!(matches!(FiveBar::new(0.11, 0.18, f32::NAN, 0.11, 0.09), Err(Error::NonFinite { name: "l3_m", .. })));
    assert_eq!(FiveBar::new(0.11, 0.18, 0.18, 0.11, 0.09), Ok(SEED));
}

#[test]
fn inverse_out_of_reach_is_an_error() {
    assert!(matches!(SEED.inverse(0.40, PI / 2.0), Err(Error::OutOfWorkspace { .. })));
    assert!(matches!(SEED.inverse(0.0, PI / 2.0), Err(Error::OutOfWorkspace { .. })));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Analytic J against central differences of the f64 seed formula.
    #[test]
    fn jacobian_matches_finite_differences((phi1, phi4) in pose_strategy()) {
        let Ok(pose) = SEED.forward(phi1, phi4) else { return Ok(()) };
        prop_assume!(well_conditioned(&pose));
        let j = SEED.jacobian(&pose).unwrap().to_array();
        let h = 1e-6f64;
        let (p1, p4) = (phi1 as f64, phi4 as f64);
        let d = |a: Option<(f64, f64)>, b: Option<(f64, f64)>| {
            let (a, b) = (a.unwrap(), b.unwrap());
            ((a.0 - b.0) / (2.0 * h), (a.1 - b.1) / (2.0 * h))
        };
        let c1 = d(fk64(p1 + h, p4), fk64(p1 - h, p4));
        let c4 = d(fk64(p1, p4 + h), fk64(p1, p4 - h));
        let fd = [[c1.0, c4.0], [c1.1, c4.1]];
        for row in 0..2 {
            let scale = fd[row][0].abs().max(fd[row][1].abs());
            for col in 0..2 {
                let rel = (j[row][col] as f64 - fd[row][col]).abs() / scale;
                prop_assert!(rel <= 1e-3, "J[{row}][{col}] = {} vs fd {} (rel {rel})", j[row][col], fd[row][col]);
            }
        }
    }

    /// Virtual work: T1·φ̇1 + T4·φ̇4 = F·L̇0 + Tp·φ̇0.
    #[test]
    fn virtual_power_holds(
        (phi1, phi4) in pose_strategy(),
        f in -200f32..200.0, tp in -20f32..20.0, w1 in -30f32..30.0, w4 in -30f32..30.0,
    ) {
        let Ok(pose) = SEED.forward(phi1, phi4) else { return Ok(()) };
        prop_assume!(well_conditioned(&pose));
        let (t1, t4) = SEED.joint_torques(&pose, f, tp).unwrap();
        let (dl0, dphi0) = SEED.leg_velocity(&pose, w1, w4).unwrap();
        let joint = t1 * w1 + t4 * w4;
        let leg = f * dl0 + tp * dphi0;
        let scale = (t1 * w1).abs() + (t4 * w4).abs() + 1.0;
        prop_assert!((joint - leg).abs() <= 1e-4 * scale, "{joint} vs {leg}");
    }

    /// Inverse VMC undoes VMC.
    #[test]
    fn virtual_forces_invert_joint_torques(
        (phi1, phi4) in pose_strategy(), f in -200f32..200.0, tp in -20f32..20.0,
    ) {
        let Ok(pose) = SEED.forward(phi1, phi4) else { return Ok(()) };
        prop_assume!(well_conditioned(&pose));
        let (t1, t4) = SEED.joint_torques(&pose, f, tp).unwrap();
        let Ok((f2, tp2)) = SEED.virtual_forces(&pose, t1, t4) else { return Ok(()) };
        prop_assert!((f2 - f).abs() <= 1e-3 * (1.0 + f.abs()), "{f2} vs {f}");
        prop_assert!((tp2 - tp).abs() <= 1e-3 * (1.0 + tp.abs() + 0.2 * f.abs()), "{tp2} vs {tp}");
    }

    /// Shank rates against differences of the forward kinematics.
    #[test]
    fn shank_rates_match_finite_differences((phi1, phi4) in pose_strategy(), w1 in -5f32..5.0, w4 in -5f32..5.0) {
        let Ok(pose) = SEED.forward(phi1, phi4) else { return Ok(()) };
        prop_assume!(well_conditioned(&pose));
        let h = 1e-3f32;
        let (Ok(a), Ok(b)) = (SEED.forward(phi1 + w1 * h, phi4 + w4 * h), SEED.forward(phi1 - w1 * h, phi4 - w4 * h))
        else { return Ok(()) };
        let (w2, w3) = SEED.shank_rates(&pose, w1, w4).unwrap();
        let fd2 = (a.phi2_rad - b.phi2_rad) / (2.0 * h);
        let fd3 = (a.phi3_rad - b.phi3_rad) / (2.0 * h);
        prop_assert!((w2 - fd2).abs() <= 2e-2 * (1.0 + fd2.abs()), "{w2} vs {fd2}");
        prop_assert!((w3 - fd3).abs() <= 2e-2 * (1.0 + fd3.abs()), "{w3} vs {fd3}");
    }

    /// inverse ∘ forward returns the hip angles within 1e-5 rad.
    #[test]
    fn inverse_of_forward_is_identity(
        (phi1, phi4) in (-0.2f32..1.5, -0.2f32..1.5).prop_map(|(a1, a4)| (PI - a1, a4)),
    ) {
        let Ok(pose) = SEED.forward(phi1, phi4) else { return Ok(()) };
        // The inverse solves the triangles A-B-C and E-D-C; keep both open.
        let open = |x: f32| libm::sinf(x).abs() > 0.1;
        prop_assume!(open(pose.phi1_rad - pose.phi2_rad) && open(pose.phi4_rad - pose.phi3_rad));
        let (q1, q4) = SEED.inverse(pose.l0_m, pose.phi0_rad).unwrap();
        prop_assert!((q1 - phi1).abs() <= 1e-5, "phi1 {q1} vs {phi1}");
        prop_assert!((q4 - phi4).abs() <= 1e-5, "phi4 {q4} vs {phi4}");
    }

    /// Arbitrary f32 (NaN, ±inf, huge, subnormal): never a panic, never a NaN.
    #[test]
    fn garbage_never_panics_or_yields_nan(
        a in proptest::num::f32::ANY, b in proptest::num::f32::ANY,
        c in proptest::num::f32::ANY, d in proptest::num::f32::ANY,
    ) {
        if let Ok(p) = SEED.forward(a, b) {
            prop_assert!(p.l0_m.is_finite() && p.phi0_rad.is_finite());
            let results = [SEED.joint_torques(&p, c, d), SEED.virtual_forces(&p, c, d), SEED.leg_velocity(&p, c, d)];
            for (x, y) in results.into_iter().flatten() {
                prop_assert!(x.is_finite() && y.is_finite());
            }
        }
        if let Ok((x, y)) = SEED.inverse(a, b) { prop_assert!(x.is_finite() && y.is_finite()); }
        if let Ok(g) = FiveBar::new(a, b, c, d, a) {
            if let Ok(p) = g.forward(c, d) { prop_assert!(p.l0_m.is_finite()); }
        }
    }
}
