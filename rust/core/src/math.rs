//! Single-precision elementary functions for the controller.
//!
//! The Cortex-M4F's FPU does `f32` only. libm's `sinf`, `cosf`, `sincosf`,
//! `asinf`, `hypotf` and `fmaf` compute in `f64` (musl kernels), which on the
//! M4F is a software library call per operation (`__aeabi_dmul`, …) and made
//! up most of `Controller::step`'s cost. Every function here is pure `f32`
//! arithmetic (plus integer bit operations), so:
//!
//! - the M4F build has no soft-`f64` call on the controller's path (checked
//!   on the disassembly's call graph by `scripts/check_no_soft_f64.py`, run
//!   by `scripts/pil.sh`);
//! - host and target produce the same bits: IEEE-754 `f32` add, sub, mul,
//!   div and sqrt are correctly rounded on both, Rust never contracts
//!   `a * b + c` into a fused multiply-add, and no function here uses one.
//!
//! Accuracy against an `f64` reference, measured by the tests below over the
//! ranges the controller uses (and asserted): `sin`, `cos`, `sincos` ≤ 2 ulp
//! for |x| ≤ [`TRIG_2ULP_RANGE_RAD`] (measured 1.55 ulp for |x| ≤ 100, 1.60
//! up to 1000; the controller's angles stay within a few turns), ≤ 3 ulp up
//! to [`TRIG_REDUCTION_RANGE_RAD`] (measured 2.5); `asin`, `acos` ≤ 2 ulp on
//! [−1, 1] (measured 0.92); `atan2` ≤ 2 ulp (measured 1.44); `sqrt` correctly rounded;
//! `hypot` ≤ 2 ulp (measured 0.98). Beyond the reduction range the result stays within
//! [−1, 1] but is not accurate; NaN and ±∞ give NaN.

// The polynomial and split constants are written as published (more digits
// than an f32 holds); the compiler rounds them to the nearest f32.
#![allow(clippy::excessive_precision)]

use core::f32::consts::{FRAC_2_PI, FRAC_PI_4, TAU};

/// |x| up to which `sin`/`cos` are within 2 ulp (rad).
pub const TRIG_2ULP_RANGE_RAD: f32 = 1_000.0;
/// |x| up to which the Cody–Waite reduction is exact-product (rad): 2¹³
/// quadrants, the largest count for which `k · PIO2_1..3` is exact in `f32`.
pub const TRIG_REDUCTION_RANGE_RAD: f32 = 12_867.0;

// π/2 split into three 11-bit parts and an f32 remainder (Cody–Waite): for
// |k| < 2¹³ each `k · PIO2_i` (i ≤ 3) is exact, so the reduced argument
// carries only the rounding of the last two subtractions.
const PIO2_1: f32 = 1.570_312_5; // 0x1.92p0
const PIO2_2: f32 = 4.837_512_969_970_703e-4; // 0x1.fb4p-12
const PIO2_3: f32 = 7.549_533_620_476_723e-8; // 0x1.444p-24
const PIO2_4: f32 = 2.563_344_068_257_089_6e-12; // 0x1.68c234p-39

// Minimax polynomials on [−π/4, π/4] (Cephes sinf/cosf, S. L. Moshier):
// sin r = r + r³·(S1 + r²·(S2 + r²·S3)), cos r = 1 − r²/2 + r⁴·(C1 + r²·(C2 + r²·C3)).
const S1: f32 = -1.666_665_461_1e-1;
const S2: f32 = 8.332_160_873_6e-3;
const S3: f32 = -1.951_529_589_1e-4;
const C1: f32 = 4.166_664_568_298_827e-2;
const C2: f32 = -1.388_731_625_493_765e-3;
const C3: f32 = 2.443_315_711_809_948e-5;

/// x reduced to [−π/4, π/4] and its quadrant (k mod 4).
fn reduce(x: f32) -> (f32, u32) {
    if x.abs() <= FRAC_PI_4 {
        return (x, 0);
    }
    // Beyond the exact range: the exact remainder by f32(2π) (fmodf, integer
    // arithmetic) keeps the result bounded, not accurate.
    let x = if x.abs() <= TRIG_REDUCTION_RANGE_RAD { x } else { x % TAU };
    let half = if x < 0.0 { -0.5 } else { 0.5 };
    // `as i32` saturates (and maps NaN to 0); beyond the range the clamp in
    // `sincos` keeps the result bounded.
    let k = (x * FRAC_2_PI + half) as i32;
    let kf = k as f32;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    (r - kf * PIO2_4, (k & 3) as u32)
}

fn sin_kernel(r: f32) -> f32 {
    if r.abs() < 1.0e-4 {
        return r; // r³/6 is below half an ulp; keeps the sign of ±0
    }
    let z = r * r;
    r + r * z * (S1 + z * (S2 + z * S3))
}

fn cos_kernel(r: f32) -> f32 {
    let z = r * r;
    (1.0 - 0.5 * z) + z * z * (C1 + z * (C2 + z * C3))
}

/// Sine and cosine of `x` (rad) with one argument reduction; bit-identical
/// to [`sin`] and [`cos`]. NaN or infinite `x` gives NaN.
pub fn sincos(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    let (r, q) = reduce(x);
    let (s, c) = (sin_kernel(r), cos_kernel(r));
    let (s, c) = match q {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    };
    (s.clamp(-1.0, 1.0), c.clamp(-1.0, 1.0))
}

/// Sine of `x` (rad).
pub fn sin(x: f32) -> f32 {
    if !x.is_finite() {
        return f32::NAN;
    }
    let (r, q) = reduce(x);
    let s = match q {
        0 => sin_kernel(r),
        1 => cos_kernel(r),
        2 => -sin_kernel(r),
        _ => -cos_kernel(r),
    };
    s.clamp(-1.0, 1.0)
}

/// Cosine of `x` (rad).
pub fn cos(x: f32) -> f32 {
    if !x.is_finite() {
        return f32::NAN;
    }
    let (r, q) = reduce(x);
    let c = match q {
        0 => cos_kernel(r),
        1 => -sin_kernel(r),
        2 => -cos_kernel(r),
        _ => sin_kernel(r),
    };
    c.clamp(-1.0, 1.0)
}

/// Square root, correctly rounded (IEEE-754): libm's `sqrtf` is an integer
/// algorithm on the M4F (no `f64`) and the SSE instruction on x86-64.
pub fn sqrt(x: f32) -> f32 {
    libm::sqrtf(x)
}

/// x^y (libm's `powf`; the governor's leg-length fit, off the balance's path).
pub fn powf(x: f32, y: f32) -> f32 {
    libm::powf(x, y)
}

/// √(x² + y²) without intermediate overflow for the controller's magnitudes
/// (lengths in m, forces in N: far below 1e19).
pub fn hypot(x: f32, y: f32) -> f32 {
    sqrt(x * x + y * y)
}

/// atan2(y, x) in (−π, π]: libm's `atan2f` (musl), which is pure `f32`.
pub fn atan2(y: f32, x: f32) -> f32 {
    libm::atan2f(y, x)
}

// asin/acos: fdlibm's single-precision e_asinf.c / e_acosf.c (rational
// R(z) = z·P(z)/Q(z) on |x| < 1/2, and the half-angle identity with a split
// square root above), evaluated in f32 only.
const PIO2_HI: f32 = 1.570_796_251_3; // 0x3fc90fda
const PIO2_LO: f32 = 7.549_789_415_9e-8; // 0x33a22168
const PIO4_HI: f32 = 0.785_398_125_648_498_5; // 0x3f490fda
const P_S0: f32 = 1.666_658_669_7e-1;
const P_S1: f32 = -4.274_342_209_1e-2;
const P_S2: f32 = -8.656_363_003_0e-3;
const Q_S1: f32 = -7.066_296_339_0e-1;

fn asin_r(z: f32) -> f32 {
    let p = z * (P_S0 + z * (P_S1 + z * P_S2));
    let q = 1.0 + z * Q_S1;
    p / q
}

/// `s` with its low 12 mantissa bits cleared: `hi · hi` is exact.
fn split_hi(s: f32) -> f32 {
    f32::from_bits(s.to_bits() & 0xffff_f000)
}

/// Arcsine of `x` in [−π/2, π/2]; NaN outside [−1, 1].
pub fn asin(x: f32) -> f32 {
    let a = x.abs();
    if !(a <= 1.0) {
        return f32::NAN;
    }
    if a < 0.5 {
        if a < 1.0e-4 {
            return x; // x³/6 is below half an ulp
        }
        return x + x * asin_r(x * x);
    }
    let z = (1.0 - a) * 0.5;
    let s = sqrt(z);
    let r = asin_r(z);
    let t = if a > 0.975 {
        PIO2_HI - (2.0 * (s + s * r) - PIO2_LO)
    } else {
        let hi = split_hi(s);
        let c = (z - hi * hi) / (s + hi);
        let p = 2.0 * s * r - (PIO2_LO - 2.0 * c);
        let q = PIO4_HI - 2.0 * hi;
        PIO4_HI - (p - q)
    };
    if x < 0.0 {
        -t
    } else {
        t
    }
}

/// Arccosine of `x` in [0, π]; NaN outside [−1, 1].
pub fn acos(x: f32) -> f32 {
    let a = x.abs();
    if !(a <= 1.0) {
        return f32::NAN;
    }
    if a < 0.5 {
        return PIO2_HI - (x - (PIO2_LO - x * asin_r(x * x)));
    }
    if x < 0.0 {
        let z = (1.0 + x) * 0.5;
        let s = sqrt(z);
        let w = asin_r(z) * s - PIO2_LO;
        return 2.0 * (PIO2_HI - (s + w));
    }
    let z = (1.0 - x) * 0.5;
    let s = sqrt(z);
    if !(s > 0.0) {
        return 0.0; // x = 1 (the split below would divide 0 by 0)
    }
    let hi = split_hi(s);
    let c = (z - hi * hi) / (s + hi);
    2.0 * (hi + (asin_r(z) * s + c))
}

#[cfg(test)]
#[path = "math_tests.rs"]
mod tests;
