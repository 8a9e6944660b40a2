//! the weight below the virtual leg force as the support
//! estimate reads it, from the five-bar's statics.
//!
//! The hips hold the links up as well as the body: part of each link's weight
//! reaches the floor through the wheel and part the hip bearings carry, and the
//! share moves with the pose. The estimate took it as one mass at the wheel (the
//! lever rule about the leg's centre of mass at mid-range, 0.532 kg); on the ideal
//! plant standing still that read 0.67 N low at L0 = 0.12 m, 0.34 N at the standing
//! 0.18 m and 0.09 N at 0.26 m (s11a, MuJoCo's contact force as the truth). By
//! virtual work with the body held, the floor's force N on the axle C balances the
//! hip torques and gravity's generalised force Q on the hips:
//! N (ĝ · ∂C/∂φ) = τ + Q, so the weight part of N is ĝ · (∂C/∂φ)⁻ᵀ Q (ĝ: world down
//! in the leg plane). Each link is a uniform rod, its centre halfway along: a thigh
//! half at its hip and half at its knee, a shank half at its knee and half at the
//! axle, with the wheel motor and the wheel. At the axle a mass reads its whole
//! weight; at the knees the pose's share (offline on the reference leg: 7.66, 7.37,
//! 7.14 N below the leg at 0.12, 0.18, 0.26 m against the 7.68, 7.36, 7.11 N the
//! truth asked, where the constant gave 7.01). The body's acceleration acts on the
//! links as gravity does, so the estimate scales this weight by (g + z̈_M)/g (a leg
//! falling freely with its body carries none of it, `contact`). With the lever rule's
//! mass for the free fall too, a drop off a platform's edge (s12, seed 3) read 0.36 N
//! more there, was declared off 2 ms later and the edge push's spin put the rear
//! bumper on the platform for a sample; with this weight's mass for the wheel's
//! acceleration as well, bumps (its ±100 m/s²) read ±3 N more and s07b lost 3 of 32
//! campaign robots (false positives, falls).

use crate::fivebar::{Jacobian, LegPose};
use crate::math::{cos, sin};
use crate::robot::RobotParams;

/// The support (N) the weight of the leg below the hips and its wheel reads as
/// at `pose`, with the body pitched `pitch_rad` (θ = φ0 − pitch − π/2); the
/// weight of all but the thighs' hip halves at the axle if the pose is singular.
pub fn weight_below_n(robot: &RobotParams, pose: &LegPose, jacobian: &Jacobian, pitch_rad: f32) -> f32 {
    let g = robot.gravity_m_s2;
    let fb = &robot.five_bar;
    let axle_kg = robot.wheel_mass_kg + robot.leg_mass_kg - 2.0 * robot.thigh_mass_kg - robot.shank_mass_kg;
    let knee_kg = 0.5 * (robot.thigh_mass_kg + robot.shank_mass_kg);
    let whole_n = (axle_kg + 2.0 * knee_kg) * g;
    // world down in the leg plane (x forward, y down): the leg's direction at θ = 0
    let down = (-sin(pitch_rad), cos(pitch_rad));
    let dot = |v: (f32, f32)| down.0 * v.0 + down.1 * v.1;
    // ∂C/∂φ1, ∂C/∂φ4 from J: C = O + L0 (cos φ0, sin φ0)
    let (s0, c0) = (sin(pose.phi0_rad), cos(pose.phi0_rad));
    let dc = |dl0: f32, dphi0: f32| (dl0 * c0 - pose.l0_m * dphi0 * s0, dl0 * s0 + pose.l0_m * dphi0 * c0);
    let dc1 = dc(jacobian.dl0_dphi1, jacobian.dphi0_dphi1);
    let dc4 = dc(jacobian.dl0_dphi4, jacobian.dphi0_dphi4);
    // the knees: B turns with φ1 alone, D with φ4 alone
    let knee1 = fb.l1_m * dot((-sin(pose.phi1_rad), cos(pose.phi1_rad)));
    let knee4 = fb.l4_m * dot((-sin(pose.phi4_rad), cos(pose.phi4_rad)));
    // the knees' generalised gravity force (N·m), and the floor force f with (∂C/∂φ)ᵀ f = Q
    let (q1, q4) = (knee_kg * g * knee1, knee_kg * g * knee4);
    let det = dc1.0 * dc4.1 - dc1.1 * dc4.0;
    let fx = (dc4.1 * q1 - dc1.1 * q4) / det;
    let fy = (-dc4.0 * q1 + dc1.0 * q4) / det;
    let n = axle_kg * g + dot((fx, fy));
    if n.is_finite() && det.abs() > 1e-6 {
        n
    } else {
        whole_n
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use core::f32::consts::FRAC_PI_2;

    fn at(l0_m: f32, phi0_rad: f32) -> (LegPose, Jacobian) {
        let fb = crate::gains::ROBOT.five_bar;
        let (p1, p4) = fb.inverse(l0_m, phi0_rad).unwrap();
        let pose = fb.forward(p1, p4).unwrap();
        (pose, fb.jacobian(&pose).unwrap())
    }

    #[test]
    fn a_shorter_leg_puts_more_of_its_weight_on_the_wheel() {
        // the offline statics of the module's note, level body, vertical leg
        let r = crate::gains::ROBOT;
        let n = |l0: f32| {
            let (p, j) = at(l0, FRAC_PI_2);
            weight_below_n(&r, &p, &j, 0.0)
        };
        for (l0, want) in [(0.12, 7.66), (0.18, 7.37), (0.26, 7.14)] {
            assert!((n(l0) - want).abs() < 0.02, "{l0}: {}", n(l0));
        }
        // between the axle's weight alone and the whole leg's
        let axle = (r.wheel_mass_kg + r.leg_mass_kg - 2.0 * r.thigh_mass_kg - r.shank_mass_kg) * r.gravity_m_s2;
        let whole = (r.wheel_mass_kg + r.leg_mass_kg) * r.gravity_m_s2;
        assert!(n(0.12) > n(0.26) && n(0.26) > axle && n(0.12) < whole);
    }

    #[test]
    fn a_pitched_body_with_a_vertical_leg_reads_the_same_weight() {
        // the linkage turned with the body: the leg still vertical (θ = 0)
        let r = crate::gains::ROBOT;
        let (p, j) = at(0.18, FRAC_PI_2);
        let level = weight_below_n(&r, &p, &j, 0.0);
        let (pp, jp) = at(0.18, FRAC_PI_2 + 0.2);
        let pitched = weight_below_n(&r, &pp, &jp, 0.2);
        // the five-bar is not symmetric about its leg once turned: a small change only
        assert!((pitched - level).abs() < 0.3, "{level} {pitched}");
    }

    #[test]
    fn a_singular_pose_reads_the_weight_off_the_hips() {
        let r = crate::gains::ROBOT;
        let (p, _) = at(0.18, FRAC_PI_2);
        let n = weight_below_n(&r, &p, &Jacobian::default(), 0.0);
        let off_hips_kg = r.wheel_mass_kg + r.leg_mass_kg - r.thigh_mass_kg;
        assert!((n - off_hips_kg * r.gravity_m_s2).abs() < 1e-4, "{n}");
    }
}
