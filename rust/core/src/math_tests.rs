//! Error bounds of `math` against `f64` references, in units in the last
//! place of the correctly rounded `f32` result.
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::float_cmp)]

use super::*;
use core::f64::consts::PI;
use proptest::prelude::*;

/// The bound every function is held to (ulp).
const MAX_ULP: f64 = 2.0;

/// |got − want| in ulps of `want` as an f32 (subnormal spacing below 2⁻¹²⁶).
fn ulps(got: f32, want: f64) -> f64 {
    if got.is_nan() && want.is_nan() {
        return 0.0;
    }
    let mag = want.abs().max(f64::from(f32::MIN_POSITIVE));
    let ulp = 2f64.powi(mag.log2().floor() as i32 - 23);
    (f64::from(got) - want).abs() / ulp
}

/// Largest error of `f` against `reference` over `xs`, with its argument.
fn worst(xs: impl Iterator<Item = f32>, f: impl Fn(f32) -> f32, reference: impl Fn(f64) -> f64) -> (f64, f32) {
    xs.map(|x| (ulps(f(x), reference(f64::from(x))), x)).fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

/// `n` evenly spaced f32 from `lo` to `hi`.
fn grid(lo: f32, hi: f32, n: u32) -> impl Iterator<Item = f32> {
    (0..=n).map(move |i| lo + (hi - lo) * (i as f32 / n as f32))
}

/// `n` consecutive f32 on each side of `x` (bit neighbours).
fn neighbours(x: f32, n: i32) -> impl Iterator<Item = f32> {
    (-n..=n).map(move |d| f32::from_bits((x.to_bits() as i32 + d) as u32))
}

/// The f32 nearest k·π/2 for k = −64..=64, and their bit neighbours: where
/// sin or cos is near zero and the argument reduction matters most.
fn near_quadrants() -> impl Iterator<Item = f32> {
    (-64..=64).filter(|&k| k != 0).flat_map(|k| neighbours((f64::from(k) * PI / 2.0) as f32, 300))
}

fn assert_bound(name: &str, (err, x): (f64, f32)) {
    assert!(err <= MAX_ULP, "{name}: {err:.3} ulp at x = {x:e} ({:#x})", x.to_bits());
}

#[test]
fn sin_cos_within_2_ulp_over_the_controller_range() {
    // Leg, attitude and heading angles stay within a few turns.
    let xs = || grid(-40.0, 40.0, 400_000).chain(near_quadrants()).chain(neighbours(FRAC_PI_4, 2000));
    assert_bound("sin", worst(xs(), sin, f64::sin));
    assert_bound("cos", worst(xs(), cos, f64::cos));
    // Tiny arguments (no reduction; the polynomial alone).
    let tiny = || grid(-1e-3, 1e-3, 100_000);
    assert_bound("sin tiny", worst(tiny(), sin, f64::sin));
    assert_bound("cos tiny", worst(tiny(), cos, f64::cos));
}

#[test]
fn sin_cos_within_their_bounds_up_to_the_reduction_range() {
    let xs = || grid(-TRIG_2ULP_RANGE_RAD, TRIG_2ULP_RANGE_RAD, 400_000);
    assert_bound("sin", worst(xs(), sin, f64::sin));
    assert_bound("cos", worst(xs(), cos, f64::cos));
    let xs = || grid(-TRIG_REDUCTION_RANGE_RAD, TRIG_REDUCTION_RANGE_RAD, 400_000);
    for (name, (err, x)) in [("sin", worst(xs(), sin, f64::sin)), ("cos", worst(xs(), cos, f64::cos))] {
        assert!(err <= 3.0, "{name}: {err:.3} ulp at {x:e}");
    }
}

#[test]
fn sincos_is_bit_identical_to_sin_and_cos() {
    for x in grid(-20.0, 20.0, 50_000).chain(near_quadrants()) {
        let (s, c) = sincos(x);
        assert_eq!(s.to_bits(), sin(x).to_bits(), "{x}");
        assert_eq!(c.to_bits(), cos(x).to_bits(), "{x}");
    }
}

#[test]
fn trig_outside_the_range_stays_bounded_and_nan_propagates() {
    for x in [1e5f32, -3e7, 1e30, f32::MAX, -f32::MAX] {
        let (s, c) = sincos(x);
        assert!((-1.0..=1.0).contains(&s) && (-1.0..=1.0).contains(&c), "{x}: {s} {c}");
    }
    for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        assert!(sin(x).is_nan() && cos(x).is_nan() && sincos(x).0.is_nan());
    }
    assert_eq!(sin(0.0).to_bits(), 0.0f32.to_bits());
    assert_eq!(sin(-0.0).to_bits(), (-0.0f32).to_bits());
    assert_eq!(cos(0.0), 1.0);
}

#[test]
fn asin_acos_within_2_ulp_on_the_whole_domain() {
    let xs = || {
        grid(-1.0, 1.0, 400_000)
            .chain([-1.0, 1.0, -0.5, 0.5, 0.975, -0.975].into_iter().flat_map(|x| neighbours(x, 3000)))
            .chain(grid(-1e-3, 1e-3, 20_000))
            .filter(|x| x.abs() <= 1.0)
    };
    assert_bound("asin", worst(xs(), asin, f64::asin));
    assert_bound("acos", worst(xs(), acos, f64::acos));
    assert!(asin(1.5).is_nan() && acos(-1.0001).is_nan() && asin(f32::NAN).is_nan());
    assert_eq!(asin(1.0), core::f32::consts::FRAC_PI_2);
    assert_eq!(acos(1.0), 0.0);
}

#[test]
fn atan2_sqrt_hypot_within_their_bounds() {
    let mut err = (0.0, 0.0, 0.0);
    for i in 0..=2000 {
        let a = i as f64 / 2000.0 * 2.0 * PI - PI;
        for r in [1e-3f32, 0.05, 0.3, 1.0, 9.81, 300.0] {
            let (y, x) = ((a.sin() * f64::from(r)) as f32, (a.cos() * f64::from(r)) as f32);
            let e = ulps(atan2(y, x), f64::from(y).atan2(f64::from(x)));
            let h = ulps(hypot(x, y), f64::from(x).hypot(f64::from(y)));
            err = (f64::max(err.0, e), f64::max(err.1, h), 0.0);
        }
    }
    assert!(err.0 <= MAX_ULP, "atan2 {} ulp", err.0);
    assert!(err.1 <= MAX_ULP, "hypot {} ulp", err.1);
    for x in grid(0.0, 100.0, 100_000).chain(neighbours(1.0, 1000)) {
        // f64 sqrt rounded to f32 is the correctly rounded f32 sqrt.
        assert_eq!(sqrt(x).to_bits(), (f64::from(x).sqrt() as f32).to_bits(), "sqrt {x}");
    }
    assert!(sqrt(-1.0).is_nan());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]

    #[test]
    fn prop_sin_cos(x in -TRIG_2ULP_RANGE_RAD..TRIG_2ULP_RANGE_RAD) {
        prop_assert!(ulps(sin(x), f64::from(x).sin()) <= MAX_ULP, "sin {:e}", x);
        prop_assert!(ulps(cos(x), f64::from(x).cos()) <= MAX_ULP, "cos {:e}", x);
    }

    #[test]
    fn prop_asin_acos(x in -1.0f32..=1.0) {
        prop_assert!(ulps(asin(x), f64::from(x).asin()) <= MAX_ULP, "asin {:e}", x);
        prop_assert!(ulps(acos(x), f64::from(x).acos()) <= MAX_ULP, "acos {:e}", x);
    }

    #[test]
    fn prop_atan2_hypot(y in -1e3f32..1e3, x in -1e3f32..1e3) {
        prop_assert!(ulps(atan2(y, x), f64::from(y).atan2(f64::from(x))) <= MAX_ULP, "atan2 {:e} {:e}", y, x);
        prop_assert!(ulps(hypot(x, y), f64::from(x).hypot(f64::from(y))) <= MAX_ULP, "hypot {:e} {:e}", x, y);
    }
}

#[test]
#[ignore = "prints the measured error table (cargo test -p wheelleg-core --release math_error_table -- --ignored --nocapture)"]
fn math_error_table() {
    for r in [1.0f32, 10.0, 40.0, 100.0, TRIG_2ULP_RANGE_RAD, 4096.0, TRIG_REDUCTION_RANGE_RAD] {
        let xs = || grid(-r, r, 2_000_000).chain(near_quadrants().filter(move |x| x.abs() <= r));
        let (s, sx) = worst(xs(), sin, f64::sin);
        let (c, cx) = worst(xs(), cos, f64::cos);
        println!("|x| <= {r:>8}: sin {s:.3} ulp (x = {sx:e}), cos {c:.3} ulp (x = {cx:e})");
    }
    let xs = || grid(-1.0, 1.0, 4_000_000);
    println!("asin {:?}", worst(xs(), asin, f64::asin));
    println!("acos {:?}", worst(xs(), acos, f64::acos));
    let (mut a, mut h) = (0.0f64, 0.0f64);
    for i in 0..=200_000 {
        let t = i as f64 / 200_000.0 * 2.0 * PI - PI;
        for r in [1e-3f64, 0.05, 0.3, 1.0, 9.81, 300.0] {
            let (y, x) = ((t.sin() * r) as f32, (t.cos() * r) as f32);
            a = a.max(ulps(atan2(y, x), f64::from(y).atan2(f64::from(x))));
            h = h.max(ulps(hypot(x, y), f64::from(x).hypot(f64::from(y))));
        }
    }
    println!("atan2 {a:.3} ulp, hypot {h:.3} ulp");
}
