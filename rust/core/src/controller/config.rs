//! Every tunable of the chassis controller, with the seed robot's defaults.

use super::contact::ContactConfig;
use super::edge::EdgeConfig;
use super::estimator::VelocityEstimatorConfig;
use super::filters::Pid;
use super::io::MotorMap;
use super::jump::JumpConfig;
use crate::devices::{Device, DeviceConfig, MonitorConfig, WarningLevel};
use crate::gains::{GAINS, ROBOT};
use crate::robot::RobotParams;
use crate::schedule::GainTable;

/// Motor torque limits (N·m), what the drivers accept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// CyberGear hip motors: ±12 N·m peak.
    pub hip_torque_nm: f32,
    /// M3508 + C620 wheel motors: ±20 A × 0.3 N·m/A.
    pub wheel_torque_nm: f32,
    /// Largest leg force the length loop may ask for (N).
    pub leg_force_n: f32,
    /// Largest virtual hip torque (N·m).
    pub leg_torque_nm: f32,
}

/// Stand-up from lying: balance with a pitch reference that walks from the
/// lying pitch to the set point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandUpConfig {
    /// Rate at which the pitch reference moves from the lying pitch to the set point (rad/s).
    pub rise_pitch_rate_rad_s: f32,
    /// The stand-up is done when |φ − φ_ref| and |θ| are below this (rad)…
    pub done_angle_rad: f32,
    /// …and |φ̇| is below this (rad/s).
    pub done_rate_rad_s: f32,
    /// Give up (Fallen) after this long (s).
    pub timeout_s: f32,
}

/// Protection: when to stop trying.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProtectConfig {
    /// |φ| beyond this is beyond recovery (rad).
    pub max_pitch_rad: f32,
    /// |θ| beyond this is beyond recovery (rad).
    pub max_theta_rad: f32,
    /// …for at least this long (s).
    pub debounce_s: f32,
    /// Offline detection of the motors and the IMU (timeouts, warning levels).
    /// A device offline at [`WarningLevel::Severe`] or above (a hip motor, a
    /// wheel, the IMU) puts the chassis in `Fault`: torques off, re-armed by
    /// cycling `enable` once it is back. The remote is the
    /// [`crate::remote_map`]'s business (it ramps the command to a stop), so
    /// it is disabled here.
    pub devices: MonitorConfig,
    /// An IMU whose gyro and accelerometer samples repeat bit for bit this long
    /// is stuck (its data are not used and it times out like a silent one) (s).
    pub imu_stuck_s: f32,
}

// ---- edge (#17 structure): constants of the balance law's reference shaping and
// the jump's sequencing that used to be literals in controller/mod.rs ----

/// Reference shaping of the balance law and sequencing details of the jump.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawConfig {
    /// Largest position error the LQR sees (m): a long push must not saturate
    /// the wheels (K's x gain, ~10 N·m/m at standing height, times this is
    /// ~4 N·m per wheel of the motors' 6 N·m).
    pub max_x_error_m: f32,
    /// A speed command above this (m/s) is driving: the hold point follows the
    /// body, so stopping holds where the command ends, not where it began.
    pub driving_speed_m_s: f32,
    /// Bound on the commanded pitch set point (rad, ~20°): the gains are
    /// designed about the upright body, so set points stay near it.
    pub max_pitch_cmd_rad: f32,
    /// Bound on the commanded roll set point (rad, ~11°): the roll loop's
    /// leg-length differential is bounded (`roll_pid.out_limit`), so a larger
    /// set point would only wind its integrator up.
    pub max_roll_cmd_rad: f32,
    /// Rate at which the leg-length reference follows the command (m/s).
    pub leg_length_rate_m_s: f32,
    /// ... into the jump's crouch (m/s): fast, but slow enough that the crouch
    /// does not unload the wheels (twice the command rate).
    pub crouch_leg_rate_m_s: f32,
    /// ... in flight and at landing (m/s): the leg is set as fast as the length
    /// loop can follow (the flight of a jump lasts ~0.4 s).
    pub flight_leg_rate_m_s: f32,
    /// The jump's thrust starts from a crouch within this of `JumpConfig::crouch_l0_m` (m).
    pub crouch_done_tol_m: f32,
    /// "Settled" for the thrust: |θ̇| times this (s) below `JumpConfig::settle_theta_rad`,
    /// i.e. the leg would not drift past the bound within this horizon.
    pub settle_horizon_s: f32,
    /// Fraction of the hip torque limit the thrust asks for (dimensionless): the
    /// headroom keeps both hips below their clamp, which would change the ratio
    /// of T1 to T4 and so turn the thrust's force into a leg torque.
    pub thrust_torque_margin: f32,
    /// A jump that never left the ground ends its Land phase after this (s).
    pub land_no_liftoff_s: f32,
}

impl LawConfig {
    /// The values the suite was tuned with.
    pub const DEFAULT: LawConfig = LawConfig {
        max_x_error_m: 0.4,
        driving_speed_m_s: 1e-3,
        max_pitch_cmd_rad: 0.35,
        max_roll_cmd_rad: 0.2,
        leg_length_rate_m_s: 0.4,
        crouch_leg_rate_m_s: 0.8,
        flight_leg_rate_m_s: 10.0,
        crouch_done_tol_m: 0.005,
        settle_horizon_s: 0.1,
        thrust_torque_margin: 0.95,
        land_no_liftoff_s: 0.3,
    };
}

// ---- end of edge's block ----

/// The whole configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Geometry and masses.
    pub robot: RobotParams,
    /// LQR gain schedule.
    pub gains: GainTable,
    /// Motor calibration.
    pub motors: MotorMap,
    /// Torque limits.
    pub limits: Limits,
    /// Leg length: error (m) → force (N).
    pub leg_pid: Pid,
    /// Roll: error (rad) → leg-length differential (m).
    pub roll_pid: Pid,
    /// Yaw: angle error (rad) → wheel-torque differential (N·m).
    pub yaw_pid: Pid,
    /// Anti-split: θ_L − θ_R (rad) → hip torque (N·m), as tuned at
    /// [`Self::split_ref_l0_m`]; scaled down with shorter legs (see there).
    pub split_pid: Pid,
    /// Leg length (m) at which `split_pid` applies as given. Below it both gains
    /// scale with (L0 / this)²: the legs' swing inertia about the hips falls with
    /// L0², and with the same gains the split mode's bandwidth would climb into
    /// the one-period command delay (an 83 Hz limit cycle of ±7 N·m at L0 ≤ 0.13 m).
    pub split_ref_l0_m: f32,
    /// Pitch set-point integrator: error (rad) → pitch reference offset (rad).
    pub pitch_trim_pid: Pid,
    /// Speed ramp (m/s²).
    pub accel_limit_m_s2: f32,
    /// Friction-circle bound on |v·ω| (m/s²).
    pub lateral_accel_limit_m_s2: f32,
    /// Gain on the turning feed-forward M·v·ω·h / (2·b) (N) that loads the outer
    /// leg while `Command::turn_compensation` asks for it (dimensionless; 1: as
    /// derived, 0: none). A knob for robustness studies and the suite's mutants.
    pub turn_compensation_scale: f32,
    /// Fraction of half the body's weight M_body·g/2 (N) fed forward into each
    /// leg force (dimensionless; 1: as derived, 0: the length PID carries the
    /// whole weight). A knob for robustness studies and the suite's mutants.
    pub gravity_feedforward_scale: f32,
    /// Body velocity estimator.
    pub estimator: VelocityEstimatorConfig,
    /// Wheel torque is scaled by this while the wheels slip (traction control).
    pub slip_torque_scale: f32,
    /// Stand-up sequence.
    pub standup: StandUpConfig,
    /// Protection thresholds.
    pub protect: ProtectConfig,
    /// Support force and off-ground detection.
    pub contact: ContactConfig,
    /// Jumping.
    pub jump: JumpConfig,
    /// Reference shaping and jump sequencing (edge's block, see [`LawConfig`]).
    pub law: LawConfig,
    /// The edge machine's measured transitions (edge's block).
    pub edge: EdgeConfig,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            robot: ROBOT,
            gains: GAINS,
            motors: MotorMap::default(),
            limits: Limits {
                hip_torque_nm: ROBOT.hip_torque_max_nm,
                wheel_torque_nm: ROBOT.wheel_torque_max_nm,
                leg_force_n: 150.0,
                leg_torque_nm: 8.0,
            },
            leg_pid: Pid { kp: 600.0, ki: 300.0, kd: 40.0, i_limit: 20.0, out_limit: 120.0 },
            roll_pid: Pid { kp: 0.5, ki: 2.0, kd: 0.03, i_limit: 0.06, out_limit: 0.08 },
            yaw_pid: Pid { kp: 3.0, ki: 0.0, kd: 0.4, i_limit: 0.0, out_limit: 3.0 },
            split_pid: Pid { kp: 40.0, ki: 0.0, kd: 3.0, i_limit: 0.0, out_limit: 6.0 },
            split_ref_l0_m: ROBOT.standing_l0_m,
            pitch_trim_pid: Pid { kp: 0.0, ki: 0.5, kd: 0.0, i_limit: 0.2, out_limit: 0.2 },
            accel_limit_m_s2: 2.5,
            lateral_accel_limit_m_s2: 4.0,
            turn_compensation_scale: 1.0,
            gravity_feedforward_scale: 1.0,
            estimator: VelocityEstimatorConfig::default(),
            slip_torque_scale: 0.6,
            standup: StandUpConfig {
                rise_pitch_rate_rad_s: 1.5,
                done_angle_rad: 0.05,
                done_rate_rad_s: 0.3,
                timeout_s: 4.0,
            },
            protect: ProtectConfig {
                max_pitch_rad: 0.7,
                max_theta_rad: 1.1,
                debounce_s: 0.1,
                devices: MonitorConfig::DEFAULT.with(
                    Device::Remote,
                    DeviceConfig { timeout_us: 50_000, level: WarningLevel::Degraded, enabled: false },
                ),
                imu_stuck_s: 0.006,
            },
            contact: ContactConfig::default(),
            jump: JumpConfig::default(),
            law: LawConfig::DEFAULT,
            edge: EdgeConfig::DEFAULT,
        }
    }
}
