//! Physical constants of the robot the controller runs on.
//!
//! The values for the seed robot are generated from the MJCF model into
//! [`crate::gains::ROBOT`] by `python -m lqr_design`, so the controller and the
//! plant cannot drift apart.

use crate::fivebar::FiveBar;

/// Geometry and masses the controller needs (gravity feed-forward, wheel
/// odometry, yaw lever arm, turning compensation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotParams {
    /// Leg linkage (m).
    pub five_bar: FiveBar,
    /// Wheel radius (m).
    pub wheel_radius_m: f32,
    /// Half the distance between the wheels' contact points (m).
    pub half_track_m: f32,
    /// Body (chassis) mass, both halves (kg).
    pub body_mass_kg: f32,
    /// One leg's four links (kg).
    pub leg_mass_kg: f32,
    /// One wheel (kg).
    pub wheel_mass_kg: f32,
    /// The part of one leg's mass the wheel carries (lever rule about the leg's
    /// centre of mass, at the middle of the leg-length range) (kg). Together
    /// with the wheel it is the mass below the virtual leg force (the support
    /// estimate's weight of it is the statics', controller::leg_weight).
    pub leg_mass_at_wheel_kg: f32,
    /// Whole robot (kg).
    pub total_mass_kg: f32,
    /// Gravitational acceleration (m/s²).
    pub gravity_m_s2: f32,
    /// Hip encoder zero: thigh angle below the AE line at the "lying down"
    /// mechanical stop (rad); params.toml `thigh_stop_rad`.
    pub hip_stop_rad: f32,
    /// Leg length of the standing pose (m): the default leg-length command and
    /// the anti-split reference; params.toml `standing_l0_m`.
    pub standing_l0_m: f32,
    /// Hip motor peak torque (N·m); params.toml `[motor.hip] peak_torque_nm`.
    pub hip_torque_max_nm: f32,
    /// Wheel motor peak torque (N·m); params.toml `[motor.wheel] peak_torque_nm`.
    pub wheel_torque_max_nm: f32,
    /// Wheel motor no-load speed at the wheel (rad/s): the command governor's
    /// speed bound; params.toml `[motor.wheel] no_load_speed_rad_s`.
    pub wheel_no_load_speed_rad_s: f32,
    /// flightodo (#17): one wheel's inertia about its axle (kg·m²), the MJCF wheel
    /// bodies': the thrust's floor push from the wheel torque (flight_odometry.rs).
    pub wheel_inertia_kgm2: f32,
    /// flightodo (#17): the wheel joint's armature, the motor's reflected rotor
    /// inertia (kg·m²); params.toml `[motor.wheel] armature_kgm2`.
    pub wheel_armature_kgm2: f32,
    /// What one hip motor turns besides the leg's load (kg·m²): its rotor
    /// (`[motor.hip] armature_kgm2`), the thigh as a rod about the hip and half the
    /// shank's mass at the knee (lqr_design's `_hip_inertia`).
    pub hip_inertia_kgm2: f32,
    // the links' weight as the hips carry it (controller::leg_weight)
    /// One thigh (L1 or L4), a uniform rod (kg); params.toml `[leg] thigh_mass_kg`.
    pub thigh_mass_kg: f32,
    /// One shank (L2 or L3), a uniform rod (kg); params.toml `[leg] shank_mass_kg`. The
    /// rest of `leg_mass_kg` (the wheel motor) sits at the axle.
    pub shank_mass_kg: f32,
}
