//! The truth the scenarios judge (never seen by the controller): base pose and velocity,
//! wheel speeds and slip, the five-bar loop gaps, wheel contact forces and body contacts.

use crate::error::SilError;
use crate::layout::KINEMATIC_COLS;
use crate::mujoco::Physics;
use crate::mujoco_sys::mjtObj;

/// |contact normal z| above which a surface is ground-like (floor, slope, step top), not a wall.
const GROUND_NORMAL_Z: f64 = 0.5;
/// The robot's sides, in the order of every left/right pair.
pub const SIDES: [&str; 2] = ["left", "right"];

/// The model elements the truth reads, resolved once by name.
#[derive(Clone, Debug)]
pub struct TruthIds {
    root_q: usize,
    root_v: usize,
    wheel_body: [usize; 2],
    /// The wheel geoms (left, right).
    pub wheel_geom: [usize; 2],
    gap_b: [usize; 2],
    gap_d: [usize; 2],
    wheel_radius_m: f64,
    /// per geom: the wheel side (0, 1) or -1
    geom_wheel_side: Vec<i8>,
    /// per geom: part of the robot's body tree
    geom_robot: Vec<bool>,
}

impl TruthIds {
    /// Resolves the truth's elements in `p`'s model.
    pub fn new(p: &Physics) -> Result<TruthIds, SilError> {
        let root = p.id(mjtObj::mjOBJ_JOINT, "root")?;
        let base = p.id(mjtObj::mjOBJ_BODY, "base")?;
        let each = |obj: mjtObj, fmt: &dyn Fn(&str) -> String| -> Result<[usize; 2], SilError> {
            Ok([p.id(obj, &fmt(SIDES[0]))?, p.id(obj, &fmt(SIDES[1]))?])
        };
        let wheel_body = each(mjtObj::mjOBJ_BODY, &|s| format!("{s}_wheel"))?;
        let wheel_geom = each(mjtObj::mjOBJ_GEOM, &|s| format!("{s}_wheel"))?;
        let (ngeom, _, _) = p.counts();
        let robot_root = p.body_root(base);
        let mut geom_wheel_side = vec![-1i8; ngeom];
        for (side, &g) in wheel_geom.iter().enumerate() {
            if let Some(s) = geom_wheel_side.get_mut(g) {
                *s = side as i8;
            }
        }
        Ok(TruthIds {
            root_q: p.jnt_qposadr(root),
            root_v: p.jnt_dofadr(root),
            wheel_body,
            wheel_geom,
            gap_b: each(mjtObj::mjOBJ_SITE, &|s| format!("{s}_c_b"))?,
            gap_d: each(mjtObj::mjOBJ_SITE, &|s| format!("{s}_c_d"))?,
            wheel_radius_m: p.geom_size(wheel_geom[0], 0),
            geom_wheel_side,
            geom_robot: (0..ngeom).map(|g| p.body_root(p.geom_body(g)) == robot_root).collect(),
        })
    }

    /// The kinematic truth at the control instant (after mj_step1) into row[..KINEMATIC_COLS].
    pub fn kinematics(&self, p: &Physics, row: &mut [f64]) {
        let q = |i: usize| p.qpos(self.root_q + i);
        let (w, x, y, z) = (q(3), q(4), q(5), q(6));
        let vel: [f64; 6] = core::array::from_fn(|i| p.qvel(self.root_v + i));
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        // heading: body x axis on the ground plane (x forward at start)
        let (hx, hy) = (yaw.cos(), yaw.sin());
        let mut out = [0.0; KINEMATIC_COLS];
        out[..11].copy_from_slice(&[q(0), q(1), q(2), w, x, y, z, roll, pitch, yaw, -pitch]);
        out[11..17].copy_from_slice(&vel);
        out[17] = hx * vel[0] + hy * vel[1];
        for side in 0..2 {
            let b = self.wheel_body[side];
            let [wx, wy, wz, vx, vy, _] = p.body_velocity(b);
            // column 1 of the body's rotation: the wheel's axle (its y axis)
            let spin = wx * p.xmat(b, 1) + wy * p.xmat(b, 4) + wz * p.xmat(b, 7);
            let fwd = hx * vx + hy * vy;
            out[18 + side] = fwd;
            out[20 + side] = fwd - spin * self.wheel_radius_m;
            let d: [f64; 3] =
                core::array::from_fn(|k| p.site_xpos(self.gap_b[side], k) - p.site_xpos(self.gap_d[side], k));
            out[22 + side] = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            out[24 + side] = p.xpos(b, 2);
        }
        for (r, v) in row.iter_mut().zip(out) {
            *r = v;
        }
    }

    /// Wheel normal forces and body contacts (after mj_step2: the constraint forces are
    /// known) into row[KINEMATIC_COLS..].
    pub fn contacts(&self, p: &Physics, row: &mut [f64]) {
        let mut out = [0.0; 4]; // normal left, right, body-ground, body-any
        let side = |g: usize| self.geom_wheel_side.get(g).copied().unwrap_or(-1);
        let robot = |g: usize| self.geom_robot.get(g).copied().unwrap_or(false);
        for (i, c) in p.contacts().enumerate() {
            let [g1, g2] = c.geom;
            let s = side(g1).max(side(g2));
            if s >= 0 {
                out[s as usize] += p.contact_force(i)[0];
            } else if robot(g1) != robot(g2) {
                out[3] = 1.0;
                if c.normal_z.abs() > GROUND_NORMAL_Z {
                    out[2] = 1.0;
                }
            }
        }
        for (r, v) in row.iter_mut().skip(KINEMATIC_COLS).zip(out) {
            *r = v;
        }
    }
}
