//! Five-bar leg kinematics and virtual model control (seed §VMC).
//!
//! Leg frame (docs/conventions.md): rear hip A at (0, 0), front hip E at
//! (L5, 0), x forward, y toward the wheel (down). B = A + L1·(cos φ1, sin φ1),
//! D = E + L4·(cos φ4, sin φ4); the wheel axle C is where the circles of
//! radius L2 about B and L3 about D meet, below the hips. The virtual leg runs
//! from (L5/2, 0) to C with length L0 and angle φ0 (π/2 = perpendicular to AE).
//!
//! Unlike the seed's firmware, an unreachable pose is an error (no
//! `sqrt(ABS(x))`), singular poses are reported, and non-finite inputs never
//! propagate.

use crate::error::{finite, finite_output, Error};
use crate::math::{atan2, hypot, sin, sincos, sqrt};
use core::f32::consts::PI;

/// |sin(φ3 − φ2)| below this is a singular pose (the shanks are collinear).
const SHANK_SINGULAR_TOL: f32 = 1e-3;
/// |det J| (m) below this: (F, Tp) cannot be recovered from (T1, T4).
const DET_SINGULAR_TOL_M: f32 = 1e-5;
/// Virtual leg length (m) below which φ0 is undefined.
const MIN_L0_M: f32 = 1e-4;
/// Accepted link lengths (m): anything a legged robot could be built with.
const MIN_LINK_M: f32 = 1e-3;
const MAX_LINK_M: f32 = 10.0;

/// A point in the leg plane (m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Point {
    /// Forward coordinate (m).
    pub x_m: f32,
    /// Downward coordinate (m).
    pub y_m: f32,
}

impl Point {
    const fn new(x_m: f32, y_m: f32) -> Self {
        Point { x_m, y_m }
    }
}

/// Link lengths of a five-bar leg (m). `FiveBar::SEED` is the seed's robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FiveBar {
    /// Rear thigh A–B (m).
    pub l1_m: f32,
    /// Rear shank B–C (m).
    pub l2_m: f32,
    /// Front shank D–C (m).
    pub l3_m: f32,
    /// Front thigh E–D (m).
    pub l4_m: f32,
    /// Hip spacing A–E (m).
    pub l5_m: f32,
}

/// Everything the forward kinematics knows about one pose.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegPose {
    /// Rear hip angle φ1 (rad), as given.
    pub phi1_rad: f32,
    /// Front hip angle φ4 (rad), as given.
    pub phi4_rad: f32,
    /// Rear shank angle φ2 (rad), angle of B→C.
    pub phi2_rad: f32,
    /// Front shank angle φ3 (rad), angle of D→C.
    pub phi3_rad: f32,
    /// Rear knee B (m).
    pub b: Point,
    /// Front knee D (m).
    pub d: Point,
    /// Wheel axle C (m).
    pub c: Point,
    /// Virtual leg length (m).
    pub l0_m: f32,
    /// Virtual leg angle (rad); π/2 when the leg is perpendicular to AE.
    pub phi0_rad: f32,
}

/// J = ∂(L0, φ0)/∂(φ1, φ4) at one pose: `j[0]` is the L0 row (m/rad),
/// `j[1]` the φ0 row (rad/rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Jacobian {
    /// ∂L0/∂φ1 (m/rad).
    pub dl0_dphi1: f32,
    /// ∂L0/∂φ4 (m/rad).
    pub dl0_dphi4: f32,
    /// ∂φ0/∂φ1 (rad/rad).
    pub dphi0_dphi1: f32,
    /// ∂φ0/∂φ4 (rad/rad).
    pub dphi0_dphi4: f32,
}

impl Jacobian {
    /// VMC with this Jacobian: (T1, T4) = Jᵀ (F, Tp), N·m on φ1 and φ4, from the
    /// virtual force F (N, extends the leg) and torque Tp (N·m, +φ0). The same as
    /// [`FiveBar::joint_torques`] without recomputing J (a controller period uses
    /// it three times per leg; each J costs seven sines and cosines).
    pub fn joint_torques(&self, force_n: f32, torque_nm: f32) -> Result<(f32, f32), Error> {
        let f = finite("force_n", force_n)?;
        let tp = finite("torque_nm", torque_nm)?;
        let t1 = finite_output("t1_nm", self.dl0_dphi1 * f + self.dphi0_dphi1 * tp)?;
        let t4 = finite_output("t4_nm", self.dl0_dphi4 * f + self.dphi0_dphi4 * tp)?;
        Ok((t1, t4))
    }

    /// Inverse VMC with this Jacobian: hip torques (T1, T4) (N·m) to (F (N),
    /// Tp (N·m)) = J⁻ᵀ (T1, T4); see [`FiveBar::virtual_forces`].
    pub fn virtual_forces(&self, t1_nm: f32, t4_nm: f32) -> Result<(f32, f32), Error> {
        let t1 = finite("t1_nm", t1_nm)?;
        let t4 = finite("t4_nm", t4_nm)?;
        let det = self.det();
        if !(det.abs() >= DET_SINGULAR_TOL_M) {
            return Err(Error::Singular { what: "det J", value: det });
        }
        // Solve Jᵀ (F, Tp) = (T1, T4).
        let f = (self.dphi0_dphi4 * t1 - self.dphi0_dphi1 * t4) / det;
        let tp = (-self.dl0_dphi4 * t1 + self.dl0_dphi1 * t4) / det;
        Ok((finite_output("force_n", f)?, finite_output("torque_nm", tp)?))
    }

    /// Joint rates (φ̇1, φ̇4) (rad/s) to leg rates (L̇0 (m/s), φ̇0 (rad/s)) = J q̇;
    /// see [`FiveBar::leg_velocity`].
    pub fn leg_velocity(&self, dphi1_rad_s: f32, dphi4_rad_s: f32) -> Result<(f32, f32), Error> {
        let w1 = finite("dphi1_rad_s", dphi1_rad_s)?;
        let w4 = finite("dphi4_rad_s", dphi4_rad_s)?;
        let dl0 = finite_output("dl0_m_s", self.dl0_dphi1 * w1 + self.dl0_dphi4 * w4)?;
        let dphi0 = finite_output("dphi0_rad_s", self.dphi0_dphi1 * w1 + self.dphi0_dphi4 * w4)?;
        Ok((dl0, dphi0))
    }

    /// Determinant (m).
    pub fn det(&self) -> f32 {
        self.dl0_dphi1 * self.dphi0_dphi4 - self.dl0_dphi4 * self.dphi0_dphi1
    }

    /// Rows as a 2×2 array `[[∂L0/∂φ1, ∂L0/∂φ4], [∂φ0/∂φ1, ∂φ0/∂φ4]]`.
    pub fn to_array(&self) -> [[f32; 2]; 2] {
        [[self.dl0_dphi1, self.dl0_dphi4], [self.dphi0_dphi1, self.dphi0_dphi4]]
    }
}

/// Wraps an angle into (lo, lo + 2π].
fn wrap_from(angle_rad: f32, lo: f32) -> f32 {
    let two_pi = 2.0 * PI;
    let mut a = angle_rad;
    // Inputs are finite and come from atan2, so at most one turn is needed.
    if a <= lo {
        a += two_pi;
    } else if a > lo + two_pi {
        a -= two_pi;
    }
    a
}

/// The intersection of the circles (p0, r0) and (p1, r1) on the side of the
/// line p0→p1 given by `side` (+1: the side the line's normal (−ey, ex) points to).
fn circle_intersection(p0: Point, r0: f32, p1: Point, r1: f32, side: f32) -> Result<Point, Error> {
    let dx = p1.x_m - p0.x_m;
    let dy = p1.y_m - p0.y_m;
    let d = hypot(dx, dy);
    let min_m = if r0 > r1 { r0 - r1 } else { r1 - r0 };
    let max_m = r0 + r1;
    // Strict bounds: touching circles are a singular pose, treated as unreachable.
    if !(d > min_m && d < max_m) || d <= 0.0 {
        return Err(Error::Unreachable { bd_m: d, min_m, max_m });
    }
    let ex = dx / d;
    let ey = dy / d;
    let a = (r0 * r0 - r1 * r1 + d * d) / (2.0 * d);
    let h2 = r0 * r0 - a * a;
    if !(h2 > 0.0) {
        return Err(Error::Unreachable { bd_m: d, min_m, max_m });
    }
    let h = sqrt(h2);
    Ok(Point::new(p0.x_m + a * ex - side * h * ey, p0.y_m + a * ey + side * h * ex))
}

impl Default for FiveBar {
    fn default() -> Self {
        Self::SEED
    }
}

impl FiveBar {
    /// The seed robot's leg: L1..L5 = 0.11, 0.18, 0.18, 0.11, 0.09 m.
    pub const SEED: FiveBar = FiveBar { l1_m: 0.11, l2_m: 0.18, l3_m: 0.18, l4_m: 0.11, l5_m: 0.09 };

    /// A leg with the given link lengths (m), each finite and in [1 mm, 10 m].
    pub fn new(l1_m: f32, l2_m: f32, l3_m: f32, l4_m: f32, l5_m: f32) -> Result<Self, Error> {
        let check = |name: &'static str, value: f32| -> Result<f32, Error> {
            let v = finite(name, value)?;
            if (MIN_LINK_M..=MAX_LINK_M).contains(&v) {
                Ok(v)
            } else {
                Err(Error::OutOfRange { name, value, min: MIN_LINK_M, max: MAX_LINK_M })
            }
        };
        Ok(FiveBar {
            l1_m: check("l1_m", l1_m)?,
            l2_m: check("l2_m", l2_m)?,
            l3_m: check("l3_m", l3_m)?,
            l4_m: check("l4_m", l4_m)?,
            l5_m: check("l5_m", l5_m)?,
        })
    }

    /// Origin of the virtual leg, the midpoint of AE (m).
    fn leg_origin(&self) -> Point {
        Point::new(0.5 * self.l5_m, 0.0)
    }

    /// Forward kinematics (φ1, φ4) → [`LegPose`] (seed eqs. 2.1–2.4).
    pub fn forward(&self, phi1_rad: f32, phi4_rad: f32) -> Result<LegPose, Error> {
        let phi1 = finite("phi1_rad", phi1_rad)?;
        let phi4 = finite("phi4_rad", phi4_rad)?;
        // sincos: one argument reduction for both, bit-identical to sin and cos
        let ((s1, c1), (s4, c4)) = (sincos(phi1), sincos(phi4));
        let b = Point::new(self.l1_m * c1, self.l1_m * s1);
        let d = Point::new(self.l5_m + self.l4_m * c4, self.l4_m * s4);
        // Working branch: C on the +normal side of B→D, i.e. below the hips when
        // B is behind D. This is the seed's branch of eq. 2.2.
        let c = circle_intersection(b, self.l2_m, d, self.l3_m, 1.0)?;
        let phi2 = atan2(c.y_m - b.y_m, c.x_m - b.x_m);
        let phi3 = atan2(c.y_m - d.y_m, c.x_m - d.x_m);
        let o = self.leg_origin();
        let rx = c.x_m - o.x_m;
        let ry = c.y_m - o.y_m;
        let l0 = hypot(rx, ry);
        if l0 < MIN_L0_M {
            return Err(Error::Singular { what: "l0_m", value: l0 });
        }
        Ok(LegPose {
            phi1_rad: phi1,
            phi4_rad: phi4,
            phi2_rad: phi2,
            phi3_rad: phi3,
            b,
            d,
            c,
            l0_m: l0,
            phi0_rad: atan2(ry, rx),
        })
    }

    /// Inverse kinematics (L0, φ0) → (φ1, φ4) on the working branch: knees
    /// outside the hips (B behind A's line to C, D in front of E's).
    ///
    /// φ1 is returned in (−π/2, 3π/2], φ4 in (−π, π]; the result is checked
    /// by running the forward kinematics on it.
    pub fn inverse(&self, l0_m: f32, phi0_rad: f32) -> Result<(f32, f32), Error> {
        let l0 = finite("l0_m", l0_m)?;
        let phi0 = finite("phi0_rad", phi0_rad)?;
        let out = Error::OutOfWorkspace { l0_m: l0, phi0_rad: phi0 };
        if l0 < MIN_L0_M {
            return Err(out);
        }
        let o = self.leg_origin();
        let (s0, c0) = sincos(phi0);
        let c = Point::new(o.x_m + l0 * c0, o.y_m + l0 * s0);
        let a = Point::new(0.0, 0.0);
        let e = Point::new(self.l5_m, 0.0);
        let b = circle_intersection(a, self.l1_m, c, self.l2_m, 1.0).map_err(|_| out)?;
        let d = circle_intersection(e, self.l4_m, c, self.l3_m, -1.0).map_err(|_| out)?;
        let phi1 = wrap_from(atan2(b.y_m, b.x_m), -0.5 * PI);
        let phi4 = atan2(d.y_m, d.x_m - self.l5_m);
        // The forward branch must give back the requested C; otherwise the
        // requested point is only reachable with the linkage flipped.
        let pose = self.forward(phi1, phi4).map_err(|_| out)?;
        let tol_m = 1e-4 * (self.l1_m + self.l2_m);
        if hypot(pose.c.x_m - c.x_m, pose.c.y_m - c.y_m) > tol_m {
            return Err(out);
        }
        Ok((phi1, phi4))
    }

    /// The analytic Jacobian J = ∂(L0, φ0)/∂(φ1, φ4) at a pose.
    ///
    /// From the loop closure B + L2·u2 = D + L3·u3 (u = (cos, sin)), dotted
    /// with u3 to eliminate dφ3.
    pub fn jacobian(&self, pose: &LegPose) -> Result<Jacobian, Error> {
        let s32 = sin(pose.phi3_rad - pose.phi2_rad);
        if !(s32.abs() >= SHANK_SINGULAR_TOL) {
            return Err(Error::Singular { what: "sin(phi3 - phi2)", value: s32 });
        }
        if !(pose.l0_m >= MIN_L0_M) {
            return Err(Error::Singular { what: "l0_m", value: pose.l0_m });
        }
        // Normals n = (−sin, cos) of the thighs and of the rear shank.
        let (s1, c1) = sincos(pose.phi1_rad);
        let (s2, c2) = sincos(pose.phi2_rad);
        // dφ2 = (L4 sin(φ3−φ4) dφ4 − L1 sin(φ3−φ1) dφ1) / (L2 sin(φ3−φ2))
        let k1 = -self.l1_m * sin(pose.phi3_rad - pose.phi1_rad) / s32;
        let k4 = self.l4_m * sin(pose.phi3_rad - pose.phi4_rad) / s32;
        // ∂C/∂φ1 = L1·n1 + k1·n2 ; ∂C/∂φ4 = k4·n2
        let dc1x = -self.l1_m * s1 - k1 * s2;
        let dc1y = self.l1_m * c1 + k1 * c2;
        let dc4x = -k4 * s2;
        let dc4y = k4 * c2;
        let (s0, c0) = sincos(pose.phi0_rad);
        let inv_l0 = 1.0 / pose.l0_m;
        Ok(Jacobian {
            dl0_dphi1: c0 * dc1x + s0 * dc1y,
            dl0_dphi4: c0 * dc4x + s0 * dc4y,
            dphi0_dphi1: (-s0 * dc1x + c0 * dc1y) * inv_l0,
            dphi0_dphi4: (-s0 * dc4x + c0 * dc4y) * inv_l0,
        })
    }

    /// VMC: virtual force F (N, extends the leg) and torque Tp (N·m, +φ0) to
    /// hip torques (T1, T4) = Jᵀ (F, Tp), N·m on φ1 and φ4.
    pub fn joint_torques(&self, pose: &LegPose, force_n: f32, torque_nm: f32) -> Result<(f32, f32), Error> {
        finite("force_n", force_n)?;
        finite("torque_nm", torque_nm)?;
        self.jacobian(pose)?.joint_torques(force_n, torque_nm)
    }

    /// Inverse VMC (the seed's `Vmc_Negative_Dynamics`): measured hip torques
    /// (T1, T4) (N·m) to the virtual (F (N), Tp (N·m)) = J⁻ᵀ (T1, T4).
    pub fn virtual_forces(&self, pose: &LegPose, t1_nm: f32, t4_nm: f32) -> Result<(f32, f32), Error> {
        finite("t1_nm", t1_nm)?;
        finite("t4_nm", t4_nm)?;
        self.jacobian(pose)?.virtual_forces(t1_nm, t4_nm)
    }

    /// Joint rates (φ̇1, φ̇4) (rad/s) to shank rates (φ̇2, φ̇3) (rad/s). The
    /// wheel motor rides on the rear shank, so φ̇2 enters wheel odometry.
    pub fn shank_rates(&self, pose: &LegPose, dphi1_rad_s: f32, dphi4_rad_s: f32) -> Result<(f32, f32), Error> {
        let w1 = finite("dphi1_rad_s", dphi1_rad_s)?;
        let w4 = finite("dphi4_rad_s", dphi4_rad_s)?;
        let s32 = sin(pose.phi3_rad - pose.phi2_rad);
        if !(s32.abs() >= SHANK_SINGULAR_TOL) {
            return Err(Error::Singular { what: "sin(phi3 - phi2)", value: s32 });
        }
        // Loop closure dotted with u3 (for φ̇2) and with u2 (for φ̇3).
        let w2 = (self.l4_m * sin(pose.phi3_rad - pose.phi4_rad) * w4
            - self.l1_m * sin(pose.phi3_rad - pose.phi1_rad) * w1)
            / (self.l2_m * s32);
        let w3 = (self.l4_m * sin(pose.phi2_rad - pose.phi4_rad) * w4
            - self.l1_m * sin(pose.phi2_rad - pose.phi1_rad) * w1)
            / (self.l3_m * s32);
        Ok((finite_output("dphi2_rad_s", w2)?, finite_output("dphi3_rad_s", w3)?))
    }

    /// Joint rates (φ̇1, φ̇4) (rad/s) to leg rates (L̇0 (m/s), φ̇0 (rad/s)) = J q̇.
    pub fn leg_velocity(&self, pose: &LegPose, dphi1_rad_s: f32, dphi4_rad_s: f32) -> Result<(f32, f32), Error> {
        finite("dphi1_rad_s", dphi1_rad_s)?;
        finite("dphi4_rad_s", dphi4_rad_s)?;
        self.jacobian(pose)?.leg_velocity(dphi1_rad_s, dphi4_rad_s)
    }
}

#[cfg(test)]
mod tests;
