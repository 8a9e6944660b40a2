//! Every tunable of the chassis controller, with the seed robot's defaults.

use super::attitude_aid::AttitudeAidConfig; // attitude aid
use super::contact::ContactConfig;
use super::edge::{edge_hip_poses, EdgeConfig, EdgeScale};
use super::estimator::{TravelBiasConfig, VelocityEstimatorConfig};
use super::filters::Pid;
use super::governor::GovernorConfig;
use super::io::MotorMap;
use super::jump::JumpConfig;
use super::jump_gate::JumpGateConfig; // pushjump (#17)
use super::jump_home::JumpHomeConfig; // takeoff (#17)
use super::jump_roll::JumpRollConfig; // sidedrift (#17)
use super::landing_lean::LandingLeanConfig; // pushjump (#17)
use super::sitdown::{device_bit, SitDownConfig};
use super::traction::TractionConfig; // bumps (#17)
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
    /// The stand-up is done when |φ − φ_ref| is below this (rad)…
    pub done_angle_rad: f32,
    /// …and |φ̇| is below this (rad/s).
    pub done_rate_rad_s: f32,
    /// Give up (Fallen) after this long (s).
    pub timeout_s: f32,
    // ---- standup (#17 campaign robots): the wheels wait for the legs ----
    /// While a leg is further than this from under the body (|θ|, rad)...
    pub rise_lying_theta_rad: f32,
    /// ...its wheel torque is bounded to this (N·m). Lying, the LQR's θ term
    /// asks ~9 N·m of the wheels; on a nominal robot the legs swing under the
    /// body within 0.05 s and their θ̇ term cancels it, but legs slowed by hip
    /// friction (≥ 0.12 N·m) or a load behind the axle let the wheels' reaction
    /// tip the body further back, and the robot never got up.
    /// lowmu (#17): not too little either: at 1.5 N·m the legs of a heavy,
    /// rear-loaded robot came under the body only after 0.16 s, the LQR still
    /// asking ~9 N·m, and the bound's end released all of it at once — a
    /// 1.5 m/s roll-back braked by a saturated leg torque, the body 2-6 deg past
    /// upright. s01 on 80 default-campaign robots (samples 0-31 and every other
    /// with μ < 0.6 or a failure on main): 0.5 / 1 / 1.5 / 2 / 2.5 / 3 / 4 / 6 N·m
    /// pass 2 / 51 / 56 / 60 / 63 / 62 / 63 / 62; 3 is the plateau's middle.
    pub rise_lying_wheel_max_nm: f32,
    // ---- rise (#17 campaign robots): the rise follows the measured body (standup.rs) ----
    /// While a leg is not yet under the body (`rise_lying_theta_rad`) the pitch
    /// reference leads the measured pitch toward the set point by at most this
    /// (rad): a reference on a clock ran ahead of bodies slowed by a load behind
    /// the axle, and the law's pitch term swung the legs forward.
    pub rise_pitch_lead_rad: f32,
    /// The hand-over also needs every leg within this of vertical (rad; a load
    /// behind the axle balances with the legs ~0.16 rad off it)…
    pub done_leg_theta_rad: f32,
    /// …and every leg's θ̇ below this (rad/s).
    pub done_leg_rate_rad_s: f32,
    // ---- standup2 (#17 campaign robots): the rise brakes its own travel (standup.rs) ----
    /// The set point is held this far toward the side the rise came from per
    /// m/s of the speed the rise gave the robot (rad per m/s)... A robot rising
    /// from its rear bumper rolls back (the wheels swing the legs under the
    /// body): a rear-loaded one at up to 1.7 m/s, and braking that leaned the
    /// body 2-3 deg past upright (the default campaign's pitch overshoot).
    pub rise_hold_rad_per_m_s: f32,
    /// ...at most this (rad).
    pub rise_hold_max_rad: f32,
    // ---- standup3 (#17 campaign robots): the rise extends the legs slowly ----
    /// The leg-length reference's rate during the stand-up (m/s; balancing:
    /// `leg_length_rate_m_s`). The legs pushing the body up at 0.4 m/s while
    /// it turned upright launched a rear-loaded or heavy robot: the hips rose
    /// at 1.2 m/s, the legs hit their extension stop and the wheels left the
    /// floor for 0.15 s while the body turned on at -185 deg/s (3-12 deg of
    /// pitch overshoot). Default-campaign robots 0-127, robots > 1 deg: 0.4 m/s
    /// 6, 0.3 5, 0.25 5 (worst 5.9 deg), 0.2 6, 0.15 4, 0.1 40 (legs lag).
    pub rise_leg_rate_m_s: f32,
    // ---- stragglers (#17 campaign robot 29): the hand-over waits for the rise's travel to end ----
    /// The hand-over also needs the set point's hold (`rise_hold_rad_per_m_s`)
    /// below this (rad), i.e. the robot nearly stopped: the balance has no hold,
    /// so handing over while it still braked the rise's travel dropped the
    /// braking lean at once and the body crossed upright (robot 29: handed over
    /// at −0.68 m/s with 4.1° of hold, 1.06° of overshoot against 1°). Only for
    /// a rise from lying (`Rise::travel_hold_rad`).
    pub done_hold_rad: f32,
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
    // -- attitude aid (issue 17): the known acceleration fed to the AHRS ---------------
    /// The body acceleration from odometry fed to the attitude filter (attitude_aid.rs).
    pub attitude_aid: AttitudeAidConfig,
    // ---- governor block (issue 17: command governor, controlled sit-down) ----
    /// Command governor: speed, acceleration, yaw rate and v·ω cut to what the
    /// wheels and the floor allow while balancing (`governor.rs`).
    pub governor: GovernorConfig,
    /// Controlled sit-down before the torque goes off (`sitdown.rs`).
    pub sitdown: SitDownConfig,
    // ---- end of the governor block ----
    // -- delay (#17): robustness to the robot it is on --
    /// The speed loop's integral on the steady travel error (CoM offset, mass error).
    pub travel_bias: TravelBiasConfig,
    // ---- bumps (#17): traction on low-friction floors ----
    /// Each wheel's torque within the grip its load allows, once a slip has
    /// shown what the floor holds (`traction.rs`).
    pub traction: TractionConfig,
    // ---- end of the bumps block ----
    // -- rest (#17): balancing at rest on the robot it is on --
    /// The pitch trim's settling after the stand-up, at rest.
    pub trim_settle: TrimSettleConfig,
    // -- takeoff (#17): jumps in place --
    /// The hold point's way back to a jump's take-off point (`jump_home.rs`).
    pub jump_home: JumpHomeConfig,
    // -- startroll (#17): the lean a robot balances at --
    /// The leg lean learnt at rest as the θ term's reference (`balance_lean.rs`).
    pub balance_lean: crate::controller::balance_lean::BalanceLeanConfig,
    // -- pushjump (#17): jumps asked for in a push --
    /// A jump request held until the robot is calm (`jump_gate.rs`).
    pub jump_gate: JumpGateConfig,
    /// The flight's legs held near the landing lean (`landing_lean.rs`).
    pub landing_lean: LandingLeanConfig,
    // -- sidedrift (#17): the rolled crouch (`jump_roll.rs`) --
    /// The crouch's roll against the wheels' load imbalance.
    pub jump_roll: JumpRollConfig,
}

/// rest (#17): the pitch trim learns the pitch a robot balances at (CoM offset,
/// payload) fast for a while after the stand-up, standing still, and slowly from then
/// on. At its slow rate (`pitch_trim_pid.ki`, 0.5/s) a campaign robot took 2-3 s to
/// find its balance from the keyframe: a 0.5-1° pitch swing that made s02's pitch RMS
/// (0.15-0.22° on 22 % of the robots, 0.02-0.09° once settled). Fast all the time it
/// would wind up in every acceleration and every push (a push at rest needs the same lean as a
/// CoM offset: only the time tells them apart, the offset is there from the start).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrimSettleConfig {
    /// The trim's integral gain while settling (1/s).
    pub ki_per_s: f32,
    /// How long after the stand-up it settles (s); the first command to do anything but
    /// stand still (drive, turn, a pitch set point, a jump) ends it.
    pub settle_s: f32,
    /// It starts this long after the stand-up (s): the law's take-over from the
    /// stand-up is a transient, not an offset (as `TravelBiasConfig::settle_s`).
    /// Learnt from the start, it perturbed a drive that began at 0.3 s (s12's 1 m
    /// drop at 0.5 m/s, seed 1: a bounce after landing declared 90 ms late).
    pub start_s: f32,
}

/// The robot the mass-dependent PIDs were tuned on (the reference robot), and
/// how a robot's own constants scale them: a gain tuned as a force per metre on
/// a mass keeps its bandwidth on another mass when it scales with that mass.
/// For the reference robot every ratio is exactly 1 (its constants are these
/// numbers in f32), so its behaviour is the tuned one to the bit.
mod tuned {
    use crate::robot::RobotParams;

    /// Body mass the leg-length PID was tuned with (kg).
    const BODY_MASS_KG: f32 = 2.839;
    /// One leg's mass and the leg length the anti-split PD was tuned with (kg, m).
    const LEG_MASS_KG: f32 = 0.715;
    /// See `LEG_MASS_KG`.
    const STANDING_L0_M: f32 = 0.18;

    /// The leg-length PID (error m → force N) carries half the body on each
    /// leg: gains, integral bound and output bound scale with the body mass.
    pub fn body_mass_ratio(robot: &RobotParams) -> f32 {
        positive_or_one(robot.body_mass_kg / BODY_MASS_KG)
    }

    /// The anti-split PD (θ_L − θ_R rad → hip torque N·m) acts on the legs'
    /// swing inertia about the hips, ∝ leg mass × L0², taken at the standing
    /// leg (below it `split_gain_scale` scales with (L0 / standing)² as before).
    pub fn swing_inertia_ratio(robot: &RobotParams) -> f32 {
        let l = robot.standing_l0_m / STANDING_L0_M;
        positive_or_one(robot.leg_mass_kg / LEG_MASS_KG * l * l)
    }

    // -- ownrobot (#20): the roll loop's lever and the wheels' load --
    /// Half track the roll loop was tuned with (m).
    const HALF_TRACK_M: f32 = 0.1577;
    /// Whole robot the support-force thresholds were set on (kg).
    const TOTAL_MASS_KG: f32 = 4.635;

    /// The roll loop (roll rad → leg-length difference m) tilts the body by
    /// the difference over the track, 2·b: the same roll per radian of error
    /// takes a difference (gains, integral and output bounds) ∝ b.
    pub fn half_track_ratio(robot: &RobotParams) -> f32 {
        positive_or_one(robot.half_track_m / HALF_TRACK_M)
    }

    /// The lift-off and touchdown thresholds on the support force (N) are
    /// fractions of the static wheel load (3 N and 12 N of the reference
    /// robot's 22.7 N per wheel): they scale with the robot's weight.
    pub fn wheel_load_ratio(robot: &RobotParams) -> f32 {
        positive_or_one(robot.total_mass_kg / TOTAL_MASS_KG)
    }

    /// Wheel radius the yaw loop was tuned with (m).
    const WHEEL_RADIUS_M: f32 = 0.05;

    /// The yaw loop (heading error rad → differential wheel torque N·m) turns
    /// the robot's yaw inertia, ∝ M·b², through the lever b/r of a wheel
    /// torque: the same yaw bandwidth takes gains ∝ M·b·r.
    pub fn yaw_inertia_ratio(robot: &RobotParams) -> f32 {
        positive_or_one(wheel_load_ratio(robot) * half_track_ratio(robot) * wheel_radius_ratio(robot))
    }

    /// What a wheel's grip allows in torque, μ·M·g·r / 2: the yaw loop's torque
    /// bound scales with M·r, so a turn stopping hard does not spin the wheels
    /// of a lighter robot on smaller wheels (s22b: 47 rad/s at the stop).
    pub fn traction_torque_ratio(robot: &RobotParams) -> f32 {
        positive_or_one(wheel_load_ratio(robot) * wheel_radius_ratio(robot))
    }

    fn wheel_radius_ratio(robot: &RobotParams) -> f32 {
        positive_or_one(robot.wheel_radius_m / WHEEL_RADIUS_M)
    }

    /// A ratio that is not finite and positive (bad constants) changes nothing.
    fn positive_or_one(r: f32) -> f32 {
        if r.is_finite() && r > 0.0 {
            r
        } else {
            1.0
        }
    }
}

impl Default for ControllerConfig {
    /// The compiled-in robot ([`ROBOT`], [`GAINS`], generated by `python -m lqr_design`).
    fn default() -> Self {
        ControllerConfig::for_robot(ROBOT, GAINS)
    }
}

impl ControllerConfig {
    /// The configuration of the robot described by `robot` and `gains` (both
    /// written by `python -m lqr_design`, for a robot folder too): the firmware
    /// uses the compiled-in ones ([`Default`]), the Python bindings take a
    /// robot's at run time. What follows the robot: its constants and gains,
    /// the hip stop of the motor map, the torque limits, the anti-split
    /// reference length, the jump's leg lengths ([`JumpConfig::for_leg_range`]) and the
    /// edge push's and tuck's hip angles ([`edge_hip_poses`]).
    pub fn for_robot(robot: RobotParams, gains: GainTable) -> Self {
        ControllerConfig {
            robot,
            gains,
            motors: MotorMap { hip_stop_rad: robot.hip_stop_rad, ..MotorMap::default() },
            limits: Limits {
                hip_torque_nm: robot.hip_torque_max_nm,
                wheel_torque_nm: robot.wheel_torque_max_nm,
                leg_force_n: 150.0,
                leg_torque_nm: 8.0,
            },
            leg_pid: Pid { kp: 600.0, ki: 300.0, kd: 40.0, i_limit: 20.0, out_limit: 120.0 }
                .scaled_all(tuned::body_mass_ratio(&robot)),
            roll_pid: Pid { kp: 0.5, ki: 2.0, kd: 0.03, i_limit: 0.06, out_limit: 0.08 }
                .scaled_all(tuned::half_track_ratio(&robot)), // ownrobot (#20)
            // ownrobot (#20): the yaw loop on this robot's yaw inertia and grip
            yaw_pid: Pid {
                out_limit: 3.0 * tuned::traction_torque_ratio(&robot),
                ..Pid { kp: 3.0, ki: 0.0, kd: 0.4, i_limit: 0.0, out_limit: 3.0 }
                    .scaled(tuned::yaw_inertia_ratio(&robot))
            },
            // dlqr (#17 latency): 0.6x of the 40 / 3 it had. The split mode is the fastest loop
            // the law closes outside the delay-aware LQR; at 5.5 ms of command latency the old
            // gains rang at 31 Hz (5 N·m RMS of split torque: a rocking robot, late stand-ups).
            // With these the balance at 6 ms is as still as at 1 ms (they ring from 6.5 ms; 0.75x
            // rang at 6 ms); 0.4x would hold to 7.5 ms but lets five jumps see a false lift-off.
            split_pid: Pid { kp: 24.0, ki: 0.0, kd: 1.8, i_limit: 0.0, out_limit: 6.0 }
                .scaled(tuned::swing_inertia_ratio(&robot)),
            split_ref_l0_m: robot.standing_l0_m,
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
                rise_lying_theta_rad: 0.35,
                rise_lying_wheel_max_nm: 3.0, // lowmu (#17): 1.5 before (see the field)
                // rise (#17)
                rise_pitch_lead_rad: 0.05,
                done_leg_theta_rad: 0.35,
                done_leg_rate_rad_s: 0.3,
                // standup2 (#17): 0.1 rad per m/s, 0.12 rad at most
                rise_hold_rad_per_m_s: 0.1,
                rise_hold_max_rad: 0.12,
                // standup3 (#17): 0.25 m/s, clear of the 0.1 m/s cliff (see the field)
                rise_leg_rate_m_s: 0.25,
                done_hold_rad: 0.02, // stragglers (#17): the robot below 0.2 m/s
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
            // ownrobot (#20): the support-force thresholds as fractions of the wheel load
            contact: {
                let (c, r) = (ContactConfig::default(), tuned::wheel_load_ratio(&robot));
                ContactConfig {
                    liftoff_n: c.liftoff_n * r,
                    recover_liftoff_n: c.recover_liftoff_n * r, // contact (#17)
                    touchdown_n: c.touchdown_n * r,
                    ..c
                }
            },
            // -- ownrobot (#20): the edge push/tuck hip angles from the robot's five-bar --
            jump: {
                let (push_phi_rad, tuck_phi_rad) = edge_hip_poses(&robot.five_bar, gains.l0_min_m, gains.l0_max_m);
                let jc = JumpConfig {
                    push_phi_rad,
                    tuck_phi_rad,
                    ..JumpConfig::for_leg_range(gains.l0_min_m, gains.l0_max_m)
                };
                // edges (#20): the push's timing, speed window and gains on this robot's scale
                EdgeScale::of(&robot).push(jc)
            },
            law: LawConfig::DEFAULT,
            edge: EdgeScale::of(&robot).machine(EdgeConfig::DEFAULT), // edges (#20)
            attitude_aid: AttitudeAidConfig::default(),
            // ---- governor block ----
            governor: GovernorConfig {
                enabled: true,
                // 30 % of the no-load rim speed (2.5 m/s here) is left for balancing: a
                // forward lean is caught by running the wheels faster than the body, and
                // the M3508's torque falls to nothing over its last ~3 rad/s. 0.7 gives
                // 1.77 m/s, above the remote's 1.5 m/s full stick.
                wheel_speed_fraction: 0.7,
                // The balance's own wheel torque (the LQR's θ and φ terms) needs most of
                // the peak; a quarter of it accelerates the robot (12.9 m/s² here, so
                // the friction circle binds first on this robot).
                accel_torque_fraction: 0.25,
                // The low end of ordinary floors (campaigns draw 0.4-1.2; rubber on
                // tiles 0.6-0.8), so a command that is safe here is safe on most.
                friction_coefficient: 0.6,
                // Headroom on μ·g for the balance's own accelerations and for pushes
                // (0.7 · 0.6 · g = 4.1 m/s², above the 4 m/s² |v·ω| bound of before).
                friction_fraction: 0.7,
                // A hard turn must still leave some braking: 40 % of the bound.
                min_accel_fraction: 0.4,
                // The reference robot spins at its rim-speed bound, 11.2 rad/s, with
                // Ω²·L0/g = 2.30 at its 0.18 m standing leg and holds; a robot 1.25x
                // bigger held 10.0 rad/s (2.29) and grew a rocking at 10.5 (2.53) and
                // 11.2 (2.88). 2.35 leaves the reference's bound as it is.
                spin_gravity_ratio: 2.35,
                // Longer legs: the reference robot at 0.25 m held 8 rad/s, fell at 9
                // (Ω²·L/g 1.63 / 2.06); at 0.225 m fell at 10.1 (2.34); at its 0.27 m
                // top, spun at 11.2 rad/s, fell (seed 3). (L0/L)² gives 8.1 rad/s at
                // 0.225 m, 7.0 at 0.25, 6.2 at 0.27 (governor.rs).
                spin_leg_exponent: 2.0,
                // Slower than the spin's rocking of the legs (a few Hz), faster than
                // the leg's ramp (0.2 m/s): 0.1 s.
                spin_leg_filter_s: 0.1,
            },
            sitdown: SitDownConfig {
                enabled: true,
                // A wheel lost: the other wheel and both legs still balance for the
                // second it takes (its wheel torque is simply not applied). A hip
                // motor lost leaves that leg's pose unknown (no encoder) and its
                // length uncontrolled; the IMU lost leaves no attitude to balance
                // on: both cut the torque at once (README: the controlled sit-down).
                fault_devices_mask: device_bit(Device::LeftWheel) | device_bit(Device::RightWheel),
                // Nearly stopped before tipping, so the lean is not a fall forward.
                lowered_speed_m_s: 0.15,
                lowered_l0_tol_m: 0.003,
                // Braking from 1.5 m/s at 2.5 m/s² takes 0.6 s.
                lower_timeout_s: 0.6,
                // Backward onto the rear bumper, as in the `lying` pose (the stand-up
                // starts there). Holding a tilt makes the wheels accelerate backward
                // (g·tan φ), so a slow tip rolls far: at 1 rad/s the robot reached
                // 1.4 m/s and 0.63 m; at 1.6 rad/s the ~0.66 rad to the floor take
                // ~0.45 s, the bumper (0.19 m from the axles) lands at ~0.3 m/s and
                // the robot rolls ~0.13 m.
                tip_rate_rad_s: 1.6,
                // The hand-over from the leg force to the stops, and the tip's start:
                // at once, the body fell the last 6 mm onto the stops (sitdown.rs).
                tip_ramp_s: 0.15,
                // Time constant I/(2·D) ≈ 0.015 s for the robot's ~0.08 kg·m² about the
                // axles: fast against the tip's ~0.7 s, well below the 6 N·m wheel limit.
                tip_damping_nm_s: 3.0,
                // Holds the folded legs on their stops against the wheels' reaction
                // (well inside the CyberGear's 4 N·m rated torque).
                hip_press_nm: 1.5,
                // Tipped at least 0.3 rad (the bumper meets the floor near 0.66 rad)…
                seated_pitch_rad: 0.3,
                // …and stopped: a tenth of the tip rate.
                seated_rate_rad_s: 0.1,
                settle_s: 0.15,
                // 1.5 m/s of roll braked with 1.5 N·m (a wheel's grip under its ~30 N on the
                // bumper: ~2 N·m at 0.06-0.075 m of radius). variantfix: 1.25x robot's s16b,
                // the live wheel at torque-off 25.5 -> 14.5 rad/s, 13.2 -> 2.0 rad/s from 3.1 s; at
                // 1.5 its re-arm took 1.22 s (bound 1.2: slip flagged at the rise's start), 1.18 s at 1.0.
                settle_brake_nm_s_m: 1.0,
                // Issue 17: torque off within 1.5 s; 0.1 s of that is left for the
                // command latency and the motors' current loops.
                max_s: 1.4,
            },
            // -- delay (#17) --
            travel_bias: TravelBiasConfig::default(),
            traction: TractionConfig::DEFAULT, // bumps (#17)
            // -- rest (#17): 8x the trim's rate for 1.5 s: the take-over second and half as much
            // again, over before s08b's push at 2 s (learnt, it leant against the push: 1.65-1.7° of tip
            // instead of the LQR's 2.05° that s08b asks for) --
            trim_settle: TrimSettleConfig { ki_per_s: 4.0, settle_s: 1.5, start_s: 0.4 },
            jump_home: JumpHomeConfig::default(), // takeoff (#17)
            balance_lean: crate::controller::balance_lean::BalanceLeanConfig::DEFAULT, // startroll (#17)
            jump_gate: JumpGateConfig::default(), // pushjump (#17)
            landing_lean: LandingLeanConfig::default(), // pushjump (#17)
            jump_roll: JumpRollConfig::default(), // sidedrift (#17)
        }
    }
}

#[cfg(test)]
mod for_robot_tests {
    #![allow(clippy::float_cmp)] // copies, not computations
    use super::*;

    #[test]
    fn the_default_is_the_compiled_in_robot() {
        assert_eq!(ControllerConfig::default(), ControllerConfig::for_robot(ROBOT, GAINS));
    }

    #[test]
    fn another_robot_reaches_every_robot_dependent_tunable() {
        let robot = RobotParams {
            hip_stop_rad: 0.2,
            standing_l0_m: 0.15,
            hip_torque_max_nm: 9.0,
            wheel_torque_max_nm: 4.0,
            ..ROBOT
        };
        let gains = GainTable { l0_min_m: 0.09, l0_max_m: 0.21, ..GAINS };
        let c = ControllerConfig::for_robot(robot, gains);
        assert_eq!((c.robot, c.gains), (robot, gains));
        assert_eq!(c.motors.hip_stop_rad, 0.2);
        assert_eq!((c.limits.hip_torque_nm, c.limits.wheel_torque_nm), (9.0, 4.0));
        assert_eq!(c.split_ref_l0_m, 0.15);
        let (push, tuck) = edge_hip_poses(&robot.five_bar, 0.09, 0.21);
        let jc = JumpConfig { push_phi_rad: push, tuck_phi_rad: tuck, ..JumpConfig::for_leg_range(0.09, 0.21) };
        assert_eq!(c.jump, EdgeScale::of(&robot).push(jc), "edges (#20): the push's timing and gains too");
        assert_ne!(push, JumpConfig::default().push_phi_rad, "the push follows the leg range");
        assert_eq!(c.jump.crouch_l0_m, 0.09);
    }

    #[test]
    fn mass_dependent_pids_scale_with_the_robot() {
        let heavy =
            RobotParams { body_mass_kg: 2.0 * ROBOT.body_mass_kg, leg_mass_kg: 0.5 * ROBOT.leg_mass_kg, ..ROBOT };
        let (r, h) = (ControllerConfig::default(), ControllerConfig::for_robot(heavy, GAINS));
        assert!(
            (h.leg_pid.kp - 2.0 * r.leg_pid.kp).abs() < 1e-3
                && (h.leg_pid.out_limit - 2.0 * r.leg_pid.out_limit).abs() < 1e-3
        );
        assert!(
            (h.split_pid.kp - 0.5 * r.split_pid.kp).abs() < 1e-4
                && (h.split_pid.kd - 0.5 * r.split_pid.kd).abs() < 1e-5
        );
        assert_eq!(h.split_pid.out_limit, r.split_pid.out_limit, "a torque bound, not a gain");
        // the reference robot: exactly the tuned numbers
        assert_eq!((r.leg_pid.kp, r.leg_pid.i_limit, r.split_pid.kp), (600.0, 20.0, 24.0));
    }

    #[test]
    fn roll_yaw_and_contact_follow_the_robot_and_the_reference_keeps_its_tuning() {
        let r = ControllerConfig::default();
        // the reference robot: exactly the tuned numbers (every ratio is 1 in f32)
        assert_eq!((r.roll_pid.kp, r.roll_pid.out_limit, r.yaw_pid.kp, r.yaw_pid.out_limit), (0.5, 0.08, 3.0, 3.0));
        assert_eq!((r.contact.liftoff_n, r.contact.touchdown_n), (3.0, 12.0));
        assert_eq!(r.jump.push_phi_rad, JumpConfig::default().push_phi_rad);
        // smaller: 0.75 x the track, the wheel and the mass
        let small = RobotParams {
            half_track_m: 0.75 * ROBOT.half_track_m,
            wheel_radius_m: 0.75 * ROBOT.wheel_radius_m,
            total_mass_kg: 0.75 * ROBOT.total_mass_kg,
            ..ROBOT
        };
        let s = ControllerConfig::for_robot(small, GAINS);
        let close = |a: f32, b: f32| (a - b).abs() < 1e-5 * b.abs().max(1.0);
        assert!(close(s.roll_pid.kp, 0.75 * 0.5) && close(s.roll_pid.out_limit, 0.75 * 0.08));
        assert!(close(s.yaw_pid.kp, 0.75 * 0.75 * 0.75 * 3.0) && close(s.yaw_pid.kd, 0.421875 * 0.4));
        assert!(close(s.yaw_pid.out_limit, 0.75 * 0.75 * 3.0), "the grip bound: M·r");
        assert!(close(s.contact.liftoff_n, 0.75 * 3.0) && close(s.contact.touchdown_n, 0.75 * 12.0));
        assert!(close(s.contact.recover_liftoff_n, 0.75 * 4.0));
    }
}
