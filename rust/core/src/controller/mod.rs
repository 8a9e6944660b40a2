//! The chassis controller (the seed's chassis task): one [`Controller::step`]
//! per control period turns a [`SensorFrame`] and a [`Command`] into motor
//! torques and a [`Telemetry`] record.
//!
//! Per period: sanitise the inputs and track device freshness → estimate
//! (attitude, leg state from five-bar forward kinematics and Jacobian rates,
//! support and off-ground, velocity and travel, unplanned flight) → mode
//! events and the jump's schedule (`jump_schedule.rs`) → the references
//! shared by both legs → the per-leg law of the current mode (stand-up or
//! balance: LQR with the scheduled K, leg-length PID with gravity
//! feed-forward, roll, yaw, anti-split and turning terms, VMC) → limits and
//! the motor mapping.

pub mod attitude_aid;
pub mod balance_lean; // the leg lean the robot balances at
pub mod config;
pub mod contact;
pub mod edge;
pub mod estimator;
pub mod filters;
pub mod flight_odometry; // the travel through a jump's thrust and flight
pub mod governor;
pub mod input_history; // the delay-aware law's input history
pub mod io;
pub mod jump;
pub mod jump_gate; // a jump asked for in a push waits for it to be over
pub mod jump_height; // the thrust sized to the clearance asked
pub mod jump_home; // the way back to the take-off point
pub mod jump_roll; // the rolled crouch, a take-off without a sideways throw
mod jump_schedule; // the jump machine's hooks of each period
pub mod landing_lean; // the flight's legs near the landing lean
pub mod leg_weight; // the links' weight below the virtual leg force
pub mod mode;
pub mod sitdown;
pub mod standup; // the stand-up from measured state
pub mod telemetry;
pub mod traction; // wheel torque within the floor's grip

pub use config::ControllerConfig;
pub use edge::{EdgeConfig, EdgeEvent, EdgeState};
pub use io::{ActuatorCommand, Command, ImuReading, MotorFeedback, MotorMap, SensorFrame, DEVICES, MOTORS};
pub use jump::{JumpEvent, JumpState};
pub use mode::{Event, Mode};
pub use sitdown::{SitDownEvent, SitDownState};
pub use telemetry::{ChassisTelemetry, LegTelemetry, Telemetry};

use crate::devices::{Device, DeviceMonitor, OfflineReport, WarningLevel};
use crate::fivebar::{Jacobian, LegPose};
use crate::math::sincos;
use contact::{ContactEstimate, ContactInput, LegContact};
use core::f32::consts::FRAC_PI_2;
use edge::{EdgeInput, EdgeMachine};
use estimator::{attitude, Attitude, SlipFollow, SlipPlace, TravelBias, VelocityEstimator};
use filters::{clamp, ramp, wrap_pi, Pid, PidState};
use traction::Traction;

/// Largest accepted control period (s); anything longer is a stalled loop.
pub const MAX_DT_S: f32 = 0.1;

/// Leg state derived from one leg's joints.
#[derive(Clone, Copy, Debug, Default)]
struct LegState {
    pose: LegPose,
    /// The five-bar Jacobian at `pose`, computed once a period (VMC, inverse VMC, rates).
    jacobian: Jacobian,
    theta_rad: f32,
    dtheta_rad_s: f32,
    /// Hip joint rates φ̇1, φ̇4 (rad/s).
    dphi_rad_s: [f32; 2],
    dl0_m_s: f32,
    /// Hip velocity relative to the wheel axle, forward (m/s).
    hip_rel_m_s: f32,
    /// Wheel-axle velocity from odometry, forward (m/s).
    wheel_m_s: f32,
    /// Wheel rate relative to its leg, forward (rad/s).
    wheel_rel_rad_s: f32,
    /// Measured virtual force and torque from the hip torques (N, N·m).
    force_meas_n: f32,
    torque_meas_nm: f32,
}

/// What the laws of a mode read in one period.
struct LawInput<'a> {
    cmd: &'a Command,
    att: &'a Attitude,
    legs: &'a [LegState; 2],
    v_est_m_s: f32,
    dt_s: f32,
}

/// What the laws of a mode write in one period (leg-frame torques and telemetry).
struct LawOutput<'a> {
    /// Per leg (T1, T4) on (φ1, φ4) (N·m).
    hip: &'a mut [[f32; 2]; 2],
    /// Per leg wheel torque, forward positive (N·m).
    wheel: &'a mut [f32; 2],
    tel: &'a mut Telemetry,
}

/// What the estimate stage of one period gives the rest of it.
#[derive(Clone, Copy, Debug)]
struct Estimate {
    att: Attitude,
    /// Per leg, `None` when its encoders describe an impossible pose.
    legs: [Option<LegState>; 2],
    /// Both legs' poses are known.
    legs_ok: bool,
    /// The odometry speed the velocity estimator was fed (m/s; coasting in the air).
    odometry_m_s: f32,
    v_est_m_s: f32,
    /// No wheel on the ground.
    airborne: bool,
}

/// The legs' mean wheel odometry of one period.
#[derive(Clone, Copy, Debug)]
struct WheelOdometry {
    /// The hips' forward speed from the wheels (m/s).
    speed_m_s: f32,
    /// The hips' forward speed relative to the wheel axles (m/s).
    hip_rel_m_s: f32,
    /// The legs' mean L0·sin θ (m), for the attitude aid.
    hips_ahead_m: f32,
    /// Both legs' poses are known.
    legs_ok: bool,
}

impl WheelOdometry {
    /// Each known leg counts half (the hips' speed from each wheel).
    fn of(legs: &[Option<LegState>; 2]) -> Self {
        let mut w = WheelOdometry { speed_m_s: 0.0, hip_rel_m_s: 0.0, hips_ahead_m: 0.0, legs_ok: true };
        for l in legs {
            match l {
                Some(s) => {
                    w.speed_m_s += 0.5 * (s.wheel_m_s + s.hip_rel_m_s);
                    w.hip_rel_m_s += 0.5 * s.hip_rel_m_s;
                    w.hips_ahead_m += 0.5 * s.pose.l0_m * crate::math::sin(s.theta_rad);
                }
                None => w.legs_ok = false,
            }
        }
        w
    }
}

/// References shared by both legs in one balance step.
#[derive(Clone, Copy, Debug, Default)]
struct Refs {
    x_err_m: f32,
    /// The leg lean the robot balances at (balance_lean.rs).
    lean: balance_lean::BalanceLean,
    v_ref_m_s: f32,
    v_est_m_s: f32,
    pitch_ref_rad: f32,
    /// Yaw-rate command after the friction circle (rad/s).
    yaw_rate_ref_rad_s: f32,
    /// Yaw loop's wheel-torque differential (N·m, right +).
    t_yaw_nm: f32,
    roll_ref_rad: f32,
    /// Roll loop's leg-length differential (m, right +).
    roll_dl_m: f32,
    /// Turning feed-forward on the leg force (N, right +).
    turn_df_n: f32,
    /// Anti-split hip torque (N·m, right +).
    split_nm: f32,
}

/// One leg as its law sees it.
#[derive(Clone, Copy, Debug)]
struct LegSide<'a> {
    leg: &'a LegState,
    /// 0 left, 1 right (the leg's input history).
    index: usize,
    /// −1 left, +1 right.
    side: f32,
    on_ground: bool,
}

/// The chassis controller. Fixed size, no allocation, deterministic.
#[derive(Clone, Debug)]
pub struct Controller {
    cfg: ControllerConfig,
    mode: Mode,
    standup_time_s: f32,
    tip_time_s: f32,
    clock_us: u32,
    monitor: DeviceMonitor,
    imu_unchanged_s: f32,
    last_good: SensorFrame,
    velocity: VelocityEstimator,
    x_m: f32,
    x_ref_m: f32,
    v_ref_m_s: f32,
    yaw_ref_rad: f32,
    pitch_ref_rad: f32,
    l0_ref_m: f32,
    leg_pid: [PidState; 2],
    roll_pid: PidState,
    yaw_pid: PidState,
    split_pid: PidState,
    pitch_trim: PidState,
    /// The speed loop's integral.
    travel_bias: TravelBias,
    /// The lean the θ term holds (balance_lean.rs).
    balance_lean: balance_lean::BalanceLean,
    /// The speed reference through a slip.
    slip_follow: SlipFollow,
    /// The way back to a jump's take-off point.
    jump_home: jump_home::JumpHome,
    /// The crouch's load on each wheel.
    load_balance: jump::LoadBalance,
    /// The request held through a push.
    jump_gate: jump_gate::JumpGate,
    /// The rolled crouch (jump_roll.rs).
    jump_roll: jump_roll::JumpRoll,
    /// What is left of the pitch trim's settling (s, config TrimSettleConfig).
    trim_settle_left_s: f32,
    /// Standing still in the settling window after the stand-up (TravelBias).
    rest_settling: bool,
    contact: [LegContact; 2],
    contact_est: [ContactEstimate; 2],
    jump: JumpState,
    jump_time_s: f32,
    jump_left_ground: bool,
    prev_jump: bool,
    /// The crouch's lean and pitch, kept for the flight and landing (jump.rs).
    takeoff: jump::Takeoff,
    /// The centre of mass's speed through a jump (flight_odometry.rs).
    jump_odometry: flight_odometry::JumpOdometry,
    /// The thrust's aim learned from the robot's own flights (jump_height.rs).
    jump_height: jump_height::HeightLearner,
    /// The wheels' readings of the last estimate, for the thrust's start.
    wheel_spins: [Option<flight_odometry::WheelSpin>; 2],
    /// Unplanned flight: rolling off an edge or a curb.
    edge: EdgeMachine,
    /// The known body acceleration for the next AHRS update (attitude_aid.rs).
    attitude_aid_m_s2: [f32; 3],
    /// The command governor (governor.rs).
    governor: governor::Governor,
    /// The controlled sit-down (sitdown.rs).
    sitdown: sitdown::SitDown,
    /// The commands of the last periods, the delay-aware LQR's state (input_history.rs).
    input_history: input_history::InputHistory,
    /// Each wheel's slip and the floor's friction as found (traction.rs).
    traction: Traction,
    /// The stand-up's direction (standup.rs).
    rise: standup::Rise,
    /// The wheel load the robot stands on, measured (contact.rs).
    static_load: contact::StaticLoad,
}

impl Default for Controller {
    fn default() -> Self {
        Self::new(ControllerConfig::default())
    }
}

impl Controller {
    /// A controller in `Disabled` with the given configuration.
    pub fn new(cfg: ControllerConfig) -> Self {
        Controller {
            cfg,
            mode: Mode::Disabled,
            standup_time_s: 0.0,
            tip_time_s: 0.0,
            clock_us: 0,
            monitor: DeviceMonitor::new(cfg.protect.devices),
            imu_unchanged_s: 0.0,
            last_good: SensorFrame::default(),
            velocity: VelocityEstimator::default(),
            x_m: 0.0,
            x_ref_m: 0.0,
            v_ref_m_s: 0.0,
            yaw_ref_rad: 0.0,
            pitch_ref_rad: 0.0,
            l0_ref_m: cfg.gains.l0_min_m,
            leg_pid: [PidState::default(); 2],
            roll_pid: PidState::default(),
            yaw_pid: PidState::default(),
            split_pid: PidState::default(),
            pitch_trim: PidState::default(),
            travel_bias: TravelBias::default(),
            slip_follow: SlipFollow::new(),
            trim_settle_left_s: 0.0,
            rest_settling: false,
            contact: [LegContact::default(); 2],
            contact_est: [ContactEstimate::default(); 2],
            balance_lean: balance_lean::BalanceLean::default(),
            static_load: contact::StaticLoad::new(0.5 * cfg.robot.total_mass_kg * cfg.robot.gravity_m_s2),
            jump: JumpState::Idle,
            jump_time_s: 0.0,
            jump_left_ground: false,
            prev_jump: false,
            takeoff: jump::Takeoff::default(),
            jump_odometry: flight_odometry::JumpOdometry::default(),
            jump_height: jump_height::HeightLearner::default(),
            wheel_spins: [None; 2],
            jump_home: jump_home::JumpHome::default(),
            load_balance: jump::LoadBalance::default(),
            jump_gate: jump_gate::JumpGate::default(),
            jump_roll: jump_roll::JumpRoll::default(),
            edge: EdgeMachine::default(),
            attitude_aid_m_s2: [0.0; 3],
            governor: governor::Governor::new(governor::Envelope::new(
                &cfg.governor,
                &cfg.robot,
                cfg.limits.wheel_torque_nm,
                cfg.accel_limit_m_s2,
                cfg.lateral_accel_limit_m_s2,
            )),
            sitdown: sitdown::SitDown::default(),
            input_history: input_history::InputHistory::default(),
            traction: Traction::new(&cfg.traction),
            rise: standup::Rise::default(),
        }
    }

    /// Back to the state of [`Controller::new`], keeping the configuration.
    pub fn reset(&mut self) {
        *self = Self::new(self.cfg);
    }

    /// The configuration in use.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// What the device monitor found this period (the firmware plays its reminder).
    pub fn offline_report(&self) -> OfflineReport {
        self.monitor.report()
    }

    /// True while the legs push off an edge after rolling off it ([`EdgeState::Push`]).
    pub fn fall_pushing(&self) -> bool {
        self.edge.state() == EdgeState::Push
    }

    /// The current phase of an unplanned flight (edge, curb).
    pub fn edge_state(&self) -> EdgeState {
        self.edge.state()
    }

    /// The body's acceleration known from this period's estimates (m/s², gravity
    /// excluded, level heading frame: forward, left, up), for the next sample's
    /// attitude filter ([`crate::imu_frame::ImuFrontend::update`]).
    pub fn attitude_aid_m_s2(&self) -> [f32; 3] {
        self.attitude_aid_m_s2
    }

    /// The current sit-down phase.
    pub fn sitdown_state(&self) -> sitdown::SitDownState {
        self.sitdown.state()
    }

    /// The current jump phase.
    pub fn jump_state(&self) -> JumpState {
        self.jump
    }

    /// One control period of `dt_s` seconds (0 < dt ≤ [`MAX_DT_S`]).
    ///
    /// Never panics; every output torque is finite and within its motor's
    /// limit. A bad `dt_s` or non-finite input values are reported in the
    /// telemetry (`bad_input`); non-finite device data are replaced by the
    /// device's last good data and the device counts as not fresh.
    ///
    /// The period reads: sanitise → estimate → mode events and the jump's
    /// schedule → the law of the mode (references, then the per-leg law) →
    /// limits and motor mapping → telemetry.
    pub fn step(&mut self, frame: &SensorFrame, command: &Command, dt_s: f32) -> (ActuatorCommand, Telemetry) {
        let mut tel = Telemetry::default();
        if !(dt_s > 0.0 && dt_s <= MAX_DT_S) {
            tel.chassis.bad_input = 1.0;
            tel.chassis.mode = f32::from(self.mode.code());
            return (ActuatorCommand::default(), tel);
        }
        // dt is in (0, 0.1] s here, so the cast cannot saturate.
        self.clock_us = self.clock_us.wrapping_add((dt_s * 1.0e6) as u32);
        let (frame, bad_frame) = self.sanitise(frame, dt_s);
        let (cmd, bad_cmd) = sanitise_command(command);
        let offline = self.monitor.update(self.clock_us);

        let est = self.estimate(&frame, dt_s);
        let before = self.mode;
        self.update_mode(&cmd, &est, offline.highest_level, dt_s);
        self.schedule_jump(&cmd, &est, dt_s);
        let cmd = self.update_sitdown(before, &cmd, &est, &offline, dt_s);
        let (hip, wheel) = self.law(&cmd, &est, dt_s, &mut tel);
        let (hip, torque_nm) = self.limit_and_map(hip, wheel);
        // What was commanded is the delay-aware law's input history next period.
        let jacobians = est.legs.each_ref().map(|l| l.as_ref().map(|l| &l.jacobian));
        self.input_history.record(jacobians, &hip, &wheel, self.cfg.limits.wheel_torque_nm);

        self.report(&mut tel, &est, &offline, &hip, bad_frame || bad_cmd, dt_s);
        (ActuatorCommand { torque_nm }, tel)
    }

    /// Estimate: attitude, leg states, support forces and off-ground, body
    /// velocity and travel, and the unplanned-flight (edge) state.
    fn estimate(&mut self, frame: &SensorFrame, dt_s: f32) -> Estimate {
        let att =
            attitude(frame.imu.quat_wxyz, frame.imu.gyro_rad_s, frame.imu.accel_m_s2, self.cfg.robot.gravity_m_s2);
        let legs = [self.leg_state(frame, 0, &att), self.leg_state(frame, 1, &att)];
        self.update_contact(&att, &legs, dt_s);
        let airborne = !self.contact_est.iter().any(|e| e.grounded);
        let wheels = WheelOdometry::of(&legs);
        let (odometry, v_est) = self.update_velocity(frame, &att, &legs, &wheels, airborne, dt_s);
        // What the wheels say the body's acceleration is, for the next attitude update.
        let aid = attitude_aid::AidInput {
            forward_accel_m_s2: self.velocity.wheel_accel_m_s2,
            v_m_s: v_est,
            yaw_rate_rad_s: att.yaw_rate_rad_s,
            hips_ahead_m: wheels.hips_ahead_m,
            grounded: !airborne && wheels.legs_ok,
            slip: self.velocity.slip,
        };
        self.attitude_aid_m_s2 = attitude_aid::known_acceleration(&self.cfg.attitude_aid, &aid);
        self.update_edge(&att, &legs, airborne, v_est, dt_s);
        Estimate { att, legs, legs_ok: wheels.legs_ok, odometry_m_s: odometry, v_est_m_s: v_est, airborne }
    }

    /// The body's speed: the wheels' odometry fused with the accelerometer, and
    /// the travel `x_m` it integrates. Returns the odometry the estimator was fed
    /// and the speed estimate (m/s).
    fn update_velocity(
        &mut self,
        frame: &SensorFrame,
        att: &Attitude,
        legs: &[Option<LegState>; 2],
        wheels: &WheelOdometry,
        airborne: bool,
        dt_s: f32,
    ) -> (f32, f32) {
        // On one wheel the airborne one spins free: the grounded wheel's alone.
        let odometry = self.one_wheel_odometry(legs, att.yaw_rate_rad_s).unwrap_or(wheels.speed_m_s);
        // In the air the wheels say nothing about the body: the estimate coasts,
        // in a jump's flight at the take-off speed (jump::Takeoff).
        let jump_flight = airborne && self.jump.in_flight();
        let jump_com_m_s = self.update_jump_odometry(frame, legs, airborne, dt_s);
        let odometry = if jump_flight {
            self.takeoff.speed_m_s
        } else if airborne {
            self.velocity.v_m_s
        } else {
            odometry
        };
        let v_est = if jump_flight {
            self.velocity.hold(&self.cfg.estimator, self.takeoff.speed_m_s, dt_s)
        } else {
            self.velocity.update(&self.cfg.estimator, att.accel_forward_m_s2, odometry, dt_s)
        };
        // x is the wheels' point, in the air too. Through a jump's thrust and flight
        // the centre of mass moves at its own speed and the wheels swing about it
        // (the estimate lags the legs' stroke there, flight_odometry.rs).
        let wheels_m_s = match jump_com_m_s {
            Some(com_m_s) => flight_odometry::flight_wheel_speed_m_s(&self.cfg.robot, com_m_s, wheels.hip_rel_m_s),
            None => v_est - wheels.hip_rel_m_s,
        };
        self.x_m += wheels_m_s * dt_s;
        (odometry, v_est)
    }

    /// The centre of mass's forward speed (m/s) through a jump's
    /// thrust (from `update_jump`'s start) and flight (flight_odometry.rs);
    /// at lift-off it is the take-off speed the flight holds. None outside them
    /// or with `VelocityEstimatorConfig::flight_odometry` off.
    fn update_jump_odometry(
        &mut self,
        frame: &SensorFrame,
        legs: &[Option<LegState>; 2],
        airborne: bool,
        dt_s: f32,
    ) -> Option<f32> {
        let r = self.cfg.robot.wheel_radius_m;
        let torques = [0, 1].map(|i| self.cfg.motors.wheel_torque_nm(frame, i));
        self.wheel_spins = core::array::from_fn(|i| {
            let l = legs.get(i).copied().flatten()?;
            Some(flight_odometry::WheelSpin {
                torque_nm: torques.get(i).copied().unwrap_or(0.0),
                rel_rad_s: l.wheel_rel_rad_s,
                world_rad_s: l.wheel_m_s / r,
            })
        });
        let input = flight_odometry::JumpOdometryInput {
            jumping: matches!(self.jump, JumpState::Thrust | JumpState::Retract | JumpState::Land),
            flight: airborne && self.jump.in_flight(),
        };
        let was = self.jump_odometry.phase();
        let com_m_s = self.jump_odometry.update(&self.cfg.robot, self.wheel_spins, input, dt_s)?;
        if !self.cfg.estimator.flight_odometry {
            return None;
        }
        if was == flight_odometry::OdometryPhase::Thrust
            && self.jump_odometry.phase() == flight_odometry::OdometryPhase::Flight
        {
            self.takeoff.speed_m_s = com_m_s;
        }
        Some(com_m_s)
    }

    /// The hips' forward speed (m/s) from the one wheel on the ground
    /// while the other is in the air, its rim speed carried to the centre with the
    /// yaw rate; None with both or neither down (or the option off). The airborne
    /// wheel spins under the balance law's torque: its rim speed is no travel.
    fn one_wheel_odometry(&self, legs: &[Option<LegState>; 2], yaw_rate_rad_s: f32) -> Option<f32> {
        if !self.cfg.estimator.one_wheel_odometry {
            return None;
        }
        let b = self.cfg.robot.half_track_m;
        let down = [self.contact_est[0].grounded, self.contact_est[1].grounded];
        let i = match down {
            [true, false] => 0,
            [false, true] => 1,
            _ => return None,
        };
        let side = if i == 0 { -1.0 } else { 1.0 }; // as in the law: left −1, right +1
        let l = legs.get(i)?.as_ref()?;
        Some(l.wheel_m_s + l.hip_rel_m_s - side * b * yaw_rate_rad_s)
    }

    /// Support force and off-ground per leg, from the hip torques.
    fn update_contact(&mut self, att: &Attitude, legs: &[Option<LegState>; 2], dt_s: f32) {
        let pushing = self.edge.hold_airborne(&self.cfg.edge); // edges (#17): corner or free fall
                                                               // estimation (#17): each leg's detector knows how loaded the other wheel was, while
                                                               // rolling settled on the ground (a jump's flight or a landing's bounces may be long)
        let rolling = self.edge.state() == EdgeState::Ground
            && !matches!(self.jump, JumpState::Thrust | JumpState::Retract | JumpState::Land);
        let load = |e: &ContactEstimate| if e.grounded && rolling { e.support_n } else { 0.0 };
        let other_n = [load(&self.contact_est[1]), load(&self.contact_est[0])];
        // liftoff2 (#17): after a landing, the other wheel's load for a leg settled on the ground
        let landed = self.edge.state() == EdgeState::Landed
            && !matches!(self.jump, JumpState::Thrust | JumpState::Retract | JumpState::Land);
        let load_landed = |e: &ContactEstimate| if e.grounded && landed { e.support_n } else { 0.0 };
        let other_landed_n = [load_landed(&self.contact_est[1]), load_landed(&self.contact_est[0])];
        // liftoff (#17): a jump's thrust and retraction are where its lift-off comes
        let takeoff_expected = matches!(self.jump, JumpState::Thrust | JumpState::Retract);
        for ((((c, est), l), other_support_n), other_support_landed_n) in
            self.contact.iter_mut().zip(&mut self.contact_est).zip(legs).zip(other_n).zip(other_landed_n)
        {
            if let Some(l) = l {
                let input = ContactInput {
                    force_n: l.force_meas_n,
                    torque_nm: l.torque_meas_nm,
                    theta_rad: l.theta_rad,
                    dtheta_rad_s: l.dtheta_rad_s,
                    l0_m: l.pose.l0_m,
                    dl0_m_s: l.dl0_m_s,
                    body_accel_up_m_s2: att.accel_up_m_s2,
                    wheel_mass_kg: self.cfg.contact.mass_scale
                        * (self.cfg.robot.wheel_mass_kg + self.cfg.robot.leg_mass_at_wheel_kg),
                    gravity_m_s2: self.cfg.robot.gravity_m_s2,
                    // the links' weight as the hips carry it at this pose
                    weight_below_n: self.cfg.contact.mass_scale
                        * leg_weight::weight_below_n(&self.cfg.robot, &l.pose, &l.jacobian, att.pitch_rad),
                    other_support_n,
                    other_support_landed_n,
                    // liftoff (#17): the hip stops' unseen load, a jump's take-off
                    hip_stop_margin_rad: contact::hip_stop_margin_rad(
                        l.pose.phi1_rad,
                        l.pose.phi4_rad,
                        self.cfg.motors.hip_stop_rad,
                    ),
                    takeoff_expected,
                    after_landing: matches!(self.jump, JumpState::Recover | JumpState::Cooldown),
                    // estimation (#17): the hips' friction as the torque reading shows it
                    friction_unit: contact::friction_unit(
                        &self.cfg.contact,
                        &l.jacobian,
                        l.dphi_rad_s[0],
                        l.dphi_rad_s[1],
                    ),
                    // liftoff3 (#17): the hips' own inertia in a take-off
                    dphi_rad_s: (l.dphi_rad_s[0], l.dphi_rad_s[1]),
                    hip_unit: [
                        l.jacobian.virtual_forces(1.0, 0.0).unwrap_or((0.0, 0.0)),
                        l.jacobian.virtual_forces(0.0, 1.0).unwrap_or((0.0, 0.0)),
                    ],
                    hip_inertia_kgm2: self.cfg.robot.hip_inertia_kgm2,
                };
                *est = c.update(&self.cfg.contact, &input, dt_s);
            }
            // The estimate rests on the hip torques: only while balancing does it
            // mean anything (disabled, the motors give none; standing up, the
            // wheels unload for a moment by design).
            if self.mode != Mode::Balance {
                c.hold_grounded();
                est.grounded = true;
            } else if pushing {
                // Pushing off an edge: the wheels pressing on its corner are no landing;
                // in a flight, support read while the body is in free fall is none (edges #17).
                c.hold_airborne();
                est.grounded = false;
            }
        }
        // liftlat (#17): the static wheel load, measured rolling settled on both wheels
        let settled = rolling && self.mode == Mode::Balance && self.jump == JumpState::Idle;
        let both_down = self.contact_est.iter().all(|e| e.grounded);
        self.static_load.update(&self.cfg.contact, self.contact_est.map(|e| e.support_n), settled && both_down, dt_s);
    }

    /// Unplanned flight (rolling off an edge or a curb): the edge machine, from
    /// the contact estimate, the speed at lift-off, the hips' pose, the
    /// wheels' support and how still body and legs are.
    fn update_edge(&mut self, att: &Attitude, legs: &[Option<LegState>; 2], airborne: bool, v_est_m_s: f32, dt_s: f32) {
        let jc = &self.cfg.jump;
        let pose_err = |target: [f32; 2]| {
            legs.iter().flatten().fold(0.0f32, |m, l| {
                m.max((l.pose.phi1_rad - target[0]).abs()).max((l.pose.phi4_rad - target[1]).abs())
            })
        };
        let legs_max = |f: fn(&LegState) -> f32| legs.iter().flatten().fold(0.0f32, |m, l| m.max(f(l)));
        let input = EdgeInput {
            active: self.mode == Mode::Balance,
            jumping: self.jump != JumpState::Idle,
            airborne,
            speed_m_s: v_est_m_s,
            push_pose_err_rad: pose_err(jc.push_phi_rad),
            tuck_pose_err_rad: pose_err(jc.tuck_phi_rad),
            accel_up_m_s2: att.accel_up_m_s2,
            gravity_m_s2: self.cfg.robot.gravity_m_s2,
            pitch_rate_rad_s: att.pitch_rate_rad_s,
            leg_rate_rad_s: legs_max(|l| l.dtheta_rad_s.abs()),
            leg_length_rate_m_s: legs_max(|l| l.dl0_m_s.abs()),
            // Slower than the push's window a roll-off is a step down
            step_down_below_m_s: if self.cfg.edge.step_down { jc.push_min_speed_m_s } else { 0.0 },
            // Of the load measured standing, not the nominal robot's
            support_fraction: self.contact_est.iter().fold(f32::NEG_INFINITY, |m, e| m.max(e.support_n))
                / self.static_load.load_n(),
            wheel_accel_up_m_s2: self.contact_est.map(|e| e.wheel_accel_up_m_s2),
            lowering: self.sitdown.state() != sitdown::SitDownState::Idle,
            // A bump under one wheel, not an edge (EdgeConfig::tip_leg_spread_m)
            leg_length_spread_m: match legs {
                [Some(l), Some(r)] => (l.pose.l0_m - r.pose.l0_m).abs(),
                _ => f32::INFINITY,
            },
            dt_s,
        };
        let push_wanted = |v: f32| v >= jc.push_min_speed_m_s && v < jc.push_max_speed_m_s;
        self.edge.update(&self.cfg.edge, &input, push_wanted, jc.push_s, dt_s);
    }

    /// Mode events, most severe last so it wins.
    ///
    /// Enable held in Disabled starts the stand-up once every device reports:
    /// Disabled with enable held happens only when the devices were not all
    /// there yet (Fallen and Fault re-arm through enable released), so an enable
    /// at power-up waits for the motors instead of faulting on the first period.
    fn update_mode(&mut self, cmd: &Command, est: &Estimate, worst: WarningLevel, dt_s: f32) {
        let devices_ok = worst < WarningLevel::Severe && est.legs_ok;
        let before = self.mode;
        if !cmd.enable {
            self.mode = self.mode.on(Event::EnableReleased);
        } else if self.mode == Mode::Disabled && devices_ok {
            self.mode = self.mode.on(Event::EnableRequested);
        }
        if !devices_ok {
            self.mode = self.mode.on(Event::DeviceLost);
        }
        if self.mode == Mode::StandUp && before != Mode::StandUp {
            let l0 = est.legs.iter().flatten().map(|l| 0.5 * l.pose.l0_m).sum::<f32>();
            self.enter_standup(&est.att, l0);
            self.rise = standup::Rise::start(est.att.pitch_rad, clamp(cmd.pitch_rad, self.cfg.law.max_pitch_cmd_rad));
            // From lying, the rest's lean takes the position error over without a torque step.
            if self.rise.from_lying(&self.cfg.standup) {
                self.balance_lean.after_rise(&self.cfg.balance_lean);
            }
        }
        if self.update_tip(&est.att, &est.legs, dt_s) {
            self.mode = self.mode.on(Event::Tipped);
        }
    }

    /// Leaving StandUp/Balance for Disabled or a Fault that leaves
    /// what it needs, the robot sits down before the torque goes off (sitdown.rs).
    /// Returns the command the law follows (the sit-down's while it runs).
    fn update_sitdown(
        &mut self,
        before: Mode,
        cmd: &Command,
        est: &Estimate,
        offline: &OfflineReport,
        dt_s: f32,
    ) -> Command {
        let sit_usable = est.legs_ok && self.cfg.sitdown.fault_allows(offline.offline_mask);
        let sit_requested = before.drives_motors() && matches!(self.mode, Mode::Disabled | Mode::Fault) && sit_usable;
        let sit_in = sitdown::SitDownInput {
            v_m_s: est.v_est_m_s,
            l0_m: est.legs.iter().flatten().map(|l| 0.5 * l.pose.l0_m).sum::<f32>(),
            l0_min_m: self.cfg.gains.l0_min_m,
            pitch_rad: est.att.pitch_rad,
            pitch_rate_rad_s: est.att.pitch_rate_rad_s,
        };
        let sit_cancel = self.mode.drives_motors() || !sit_usable;
        self.sitdown.update(&self.cfg.sitdown, sit_requested, sit_cancel, &sit_in, dt_s);
        if self.sitdown.active() {
            self.sitdown.command(cmd, self.cfg.gains.l0_min_m)
        } else {
            *cmd
        }
    }

    /// The law of the current mode: leg-frame hip torques (T1, T4) and wheel
    /// torques, zero where the mode drives no motors or a leg's pose is unknown.
    fn law(&mut self, cmd: &Command, est: &Estimate, dt_s: f32, tel: &mut Telemetry) -> ([[f32; 2]; 2], [f32; 2]) {
        let mut hip = [[0.0f32; 2]; 2];
        let mut wheel = [0.0f32; 2];
        if let (true, [Some(left), Some(right)]) = (self.mode.drives_motors() || self.sitdown.active(), est.legs) {
            let legs = [left, right];
            let input = LawInput { cmd, att: &est.att, legs: &legs, v_est_m_s: est.v_est_m_s, dt_s };
            let out = LawOutput { hip: &mut hip, wheel: &mut wheel, tel };
            match self.mode {
                Mode::StandUp => self.standup(&input, out),
                _ if self.sitdown.tipping() => self.sitdown_tip(&input, out),
                _ => self.balance(&input, out),
            }
        }
        (hip, wheel)
    }

    /// Limits, then the leg-frame torques into motor frames. Returns the
    /// limited hip torques (for the telemetry) and the motor torques (N·m).
    fn limit_and_map(&self, hip: [[f32; 2]; 2], wheel: [f32; 2]) -> ([[f32; 2]; 2], [f32; MOTORS]) {
        let lim = self.cfg.limits;
        let hip = hip.map(|h| h.map(|t| clamp(t, lim.hip_torque_nm)));
        let wheel = wheel.map(|t| clamp(t, lim.wheel_torque_nm));
        // MotorMap signs are ±1: the limits carry over to the motor frames.
        (hip, self.cfg.motors.to_motors(hip, wheel))
    }

    /// The period's chassis and per-leg state into the telemetry record.
    fn report(
        &self,
        tel: &mut Telemetry,
        est: &Estimate,
        offline: &OfflineReport,
        hip: &[[f32; 2]; 2],
        bad: bool,
        dt_s: f32,
    ) {
        let att = &est.att;
        let c = &mut tel.chassis;
        c.mode = f32::from(self.mode.code());
        c.standup_time_s = if self.mode == Mode::StandUp { self.standup_time_s } else { 0.0 };
        c.dt_s = dt_s;
        c.pitch_rad = att.pitch_rad;
        c.pitch_rate_rad_s = att.pitch_rate_rad_s;
        c.roll_rad = att.roll_rad;
        c.roll_rate_rad_s = att.roll_rate_rad_s;
        c.yaw_rad = att.yaw_rad;
        c.yaw_rate_rad_s = att.yaw_rate_rad_s;
        c.accel_forward_m_s2 = att.accel_forward_m_s2;
        c.v_odometry_m_s = est.odometry_m_s;
        c.v_est_m_s = est.v_est_m_s;
        c.v_innovation_m_s = self.velocity.innovation_m_s;
        c.slip = f32::from(u8::from(self.velocity.slip));
        c.x_m = self.x_m;
        c.x_ref_m = self.x_ref_m;
        c.v_ref_m_s = self.v_ref_m_s;
        c.yaw_ref_rad = self.yaw_ref_rad;
        c.bad_input = f32::from(u8::from(bad));
        c.offline_mask = f32::from(offline.offline_mask);
        c.offline_count = f32::from(offline.offline_count);
        c.warning_level = f32::from(offline.highest_level as u8);
        c.beep_count = f32::from(offline.reminder.beep_count);
        c.jump_state = f32::from(self.jump.code());
        c.airborne = f32::from(u8::from(est.airborne));
        c.edge_state = f32::from(self.edge.state().code());
        self.governor.write_telemetry(c);
        c.sitdown_state = f32::from(self.sitdown.state().code());
        c.sitdown_time_s = self.sitdown.time_s();
        c.travel_bias_m_s = self.travel_bias.bias_m_s;
        c.balance_lean_m = self.balance_lean.offset_m;
        c.traction_mu = self.traction.mu;
        for (((((t, l), h), e), slip), c) in tel
            .legs
            .iter_mut()
            .zip(&est.legs)
            .zip(hip)
            .zip(&self.contact_est)
            .zip(self.traction.slip_m_s)
            .zip(&self.contact)
        {
            t.wheel_slip_m_s = slip;
            t.hip_friction_nm = c.hip_friction_nm();
            t.support_n = e.support_n;
            t.wheel_accel_up_m_s2 = e.wheel_accel_up_m_s2;
            t.grounded = f32::from(u8::from(e.grounded));
            if let Some(l) = l {
                t.l0_m = l.pose.l0_m;
                t.phi0_rad = l.pose.phi0_rad;
                t.theta_rad = l.theta_rad;
                t.dtheta_rad_s = l.dtheta_rad_s;
                t.dl0_m_s = l.dl0_m_s;
            }
            t.t1_nm = h[0];
            t.t4_nm = h[1];
        }
    }

    /// Replaces non-finite device data by the last good data and tells the
    /// device monitor which devices delivered good data. Returns the frame to
    /// use and whether anything was bad.
    fn sanitise(&mut self, frame: &SensorFrame, dt_s: f32) -> (SensorFrame, bool) {
        let mut out = *frame;
        let mut bad = false;
        for ((o, fresh), (device, last)) in
            out.motors.iter_mut().zip(frame.fresh).zip(Device::ALL.iter().zip(self.last_good.motors))
        {
            let finite = o.angle_rad.is_finite() && o.velocity_rad_s.is_finite() && o.torque_nm.is_finite();
            bad |= !finite;
            if fresh && finite {
                self.monitor.mark_seen(*device, self.clock_us);
            } else {
                *o = last;
            }
        }
        let imu = &frame.imu;
        let imu_finite = imu.quat_wxyz.iter().chain(&imu.gyro_rad_s).chain(&imu.accel_m_s2).all(|v| v.is_finite());
        bad |= !imu_finite;
        // A stuck IMU that still says "fresh": real sensor noise never repeats a
        // whole sample to the bit, so an unchanged one for long enough is stale.
        let bits = |v: [f32; 3]| v.map(f32::to_bits);
        let unchanged = bits(imu.gyro_rad_s) == bits(self.last_good.imu.gyro_rad_s)
            && bits(imu.accel_m_s2) == bits(self.last_good.imu.accel_m_s2);
        self.imu_unchanged_s = if unchanged { self.imu_unchanged_s + dt_s } else { 0.0 };
        let stuck = self.imu_unchanged_s >= self.cfg.protect.imu_stuck_s;
        if frame.fresh.get(io::IMU_DEVICE).copied().unwrap_or(false) && imu_finite && !stuck {
            self.monitor.mark_seen(Device::Imu, self.clock_us);
        } else {
            out.imu = self.last_good.imu;
        }
        self.last_good = out;
        (out, bad)
    }

    /// Leg `leg`'s state, or `None` when its encoders describe an impossible pose.
    fn leg_state(&self, frame: &SensorFrame, leg: usize, att: &Attitude) -> Option<LegState> {
        let fb = &self.cfg.robot.five_bar;
        let j = self.cfg.motors.leg_joints(frame, leg);
        let pose = fb.forward(j.phi1_rad, j.phi4_rad).ok()?;
        let jacobian = fb.jacobian(&pose).ok()?;
        let (dl0, dphi0) = jacobian.leg_velocity(j.dphi1_rad_s, j.dphi4_rad_s).ok()?;
        let (dphi2, _) = fb.shank_rates(&pose, j.dphi1_rad_s, j.dphi4_rad_s).ok()?;
        // θ from the body-frame leg angle and the seed pitch (the seed's cal_leg_theta).
        let theta = pose.phi0_rad - att.pitch_rad - FRAC_PI_2;
        let dtheta = dphi0 - att.pitch_rate_rad_s;
        // The wheel turns relative to the rear shank, which turns at φ̇2 in the
        // body and the body at −φ̇ about +y: rolling speed = R·(q̇_w + φ̇2 − φ̇).
        let w_rel = self.cfg.motors.wheel_rate_rad_s(frame, leg);
        let wheel = self.cfg.robot.wheel_radius_m * (w_rel + dphi2 - att.pitch_rate_rad_s);
        let (s, c) = sincos(theta);
        // Inverse VMC of the measured hip torques; near a singular pose, nothing.
        let (force_meas, torque_meas) = jacobian.virtual_forces(j.t1_nm, j.t4_nm).unwrap_or((0.0, 0.0));
        Some(LegState {
            force_meas_n: force_meas,
            torque_meas_nm: torque_meas,
            pose,
            jacobian,
            theta_rad: theta,
            dtheta_rad_s: dtheta,
            dphi_rad_s: [j.dphi1_rad_s, j.dphi4_rad_s],
            dl0_m_s: dl0,
            hip_rel_m_s: dl0 * s + pose.l0_m * dtheta * c,
            wheel_m_s: wheel,
            wheel_rel_rad_s: w_rel,
        })
    }

    /// Debounced "beyond recovery" detector; true when the robot has tipped.
    fn update_tip(&mut self, att: &Attitude, legs: &[Option<LegState>; 2], dt_s: f32) -> bool {
        let p = self.cfg.protect;
        let beyond = !(att.pitch_rad.abs() <= p.max_pitch_rad)
            || legs.iter().flatten().any(|l| !(l.theta_rad.abs() <= p.max_theta_rad));
        // Lying down is where the stand-up starts: there only the time limit counts.
        let standing_up = self.mode == Mode::StandUp;
        // In an edge's flight the pitch is no fall yet (off 1 m at 0.7 m/s the body
        // passes 40 deg nose-up for > 0.1 s in the air and was declared Fallen before it landed);
        // the landing decides: from touchdown (`EdgeState::Landed`) the count runs again.
        let flying = self.edge.tip_grace(&self.cfg.edge);
        self.tip_time_s = if beyond && !standing_up && !flying { self.tip_time_s + dt_s } else { 0.0 };
        let timed_out = standing_up && self.standup_time_s > self.cfg.standup.timeout_s;
        self.tip_time_s >= p.debounce_s || timed_out
    }

    /// Resets the references to where the robot is (`l0_m`: mean leg length).
    fn enter_standup(&mut self, att: &Attitude, l0_m: f32) {
        self.standup_time_s = 0.0;
        self.tip_time_s = 0.0;
        self.x_ref_m = self.x_m;
        self.takeoff = jump::Takeoff::default();
        self.jump_odometry = flight_odometry::JumpOdometry::default();
        self.v_ref_m_s = 0.0;
        self.yaw_ref_rad = att.yaw_rad;
        self.pitch_ref_rad = att.pitch_rad;
        self.l0_ref_m = l0_m.clamp(self.cfg.gains.l0_min_m, self.cfg.gains.l0_max_m);
        self.leg_pid = [PidState::default(); 2];
        self.roll_pid = PidState::default();
        self.yaw_pid = PidState::default();
        self.split_pid = PidState::default();
        self.pitch_trim = PidState::default();
        self.travel_bias.reset();
        self.balance_lean.reset();
        self.slip_follow.reset();
        self.jump_home.clear();
        self.jump_gate.clear();
        self.trim_settle_left_s = self.cfg.trim_settle.settle_s;
        self.governor.reset(0.0);
        self.traction.reset(&self.cfg.traction);
    }

    /// Stand-up from any pose (lying: legs folded, body on its bumper): the
    /// balance law with the pitch reference walking from the pitch the robot
    /// starts at to the set point, never far ahead of the body, and the leg
    /// length from where it is to the command. The wheels of legs not yet under
    /// the body get a bounded torque while the hips push it up; done when the body is near its set point and body and legs are still
    /// (standup.rs).
    fn standup(&mut self, input: &LawInput<'_>, out: LawOutput<'_>) {
        let su = self.cfg.standup;
        let LawInput { cmd, att, legs, dt_s, .. } = *input;
        self.standup_time_s += dt_s;
        // While a leg is not yet under the body the reference follows the
        // measured body, not a clock (under the body the legs carry it: the ramp's pace).
        if legs.iter().any(|l| l.theta_rad.abs() > su.rise_lying_theta_rad) {
            self.pitch_ref_rad = self.rise.reference(self.pitch_ref_rad, att.pitch_rad, su.rise_pitch_lead_rad);
        }
        self.rise.update_hold(&su, input.v_est_m_s); // the rise brakes its travel
        self.balance(input, LawOutput { hip: &mut *out.hip, wheel: &mut *out.wheel, tel: &mut *out.tel });
        // A leg not yet under the body gets little wheel torque.
        for (w, l) in out.wheel.iter_mut().zip(legs.iter()) {
            *w = standup::bound_wheel(&su, *w, l.theta_rad);
        }
        let rise = standup::RiseState {
            pitch_err_rad: att.pitch_rad - cmd.pitch_rad,
            pitch_rate_rad_s: att.pitch_rate_rad_s,
            theta_rad: legs.map(|l| l.theta_rad),
            dtheta_rad_s: legs.map(|l| l.dtheta_rad_s),
            hold_rad: self.rise.travel_hold_rad(&su),
        };
        if standup::stood_up(&su, &rise) {
            self.mode = self.mode.on(Event::StoodUp);
        }
    }

    /// The sit-down's tip onto the rear bumper (the law: `SitDown::tip_torques`).
    fn sitdown_tip(&mut self, input: &LawInput<'_>, out: LawOutput<'_>) {
        let (cfg, att) = (&self.cfg, input.att);
        for ((l, h), w) in input.legs.iter().zip(out.hip.iter_mut()).zip(out.wheel.iter_mut()) {
            let j = &l.jacobian;
            (*h, *w) =
                self.sitdown.tip_torques(&cfg.sitdown, &cfg.robot, j, att.pitch_rad, att.pitch_rate_rad_s, l.pose.l0_m);
            if self.sitdown.state() == sitdown::SitDownState::Settle {
                *w -= cfg.sitdown.settle_brake_nm_s_m * l.wheel_m_s; // stopped, it goes limp
            }
        }
    }

    /// The balance law: the references shared by both legs, then per leg the
    /// LQR with the scheduled K, leg length, roll, yaw, anti-split and turning
    /// terms, through VMC.
    fn balance(&mut self, input: &LawInput<'_>, out: LawOutput<'_>) {
        let refs = self.references(input);
        self.update_traction(input); // slip and the floor's grip (traction.rs)
        let LawOutput { hip, wheel, tel } = out;
        let grounded = self.contact_est.map(|e| e.grounded);
        let mut pids = self.leg_pid;
        for (i, ((side, pid), on_ground)) in [-1.0f32, 1.0].into_iter().zip(&mut pids).zip(grounded).enumerate() {
            if let (Some(l), Some(h), Some(w), Some(t)) =
                (input.legs.get(i), hip.get_mut(i), wheel.get_mut(i), tel.legs.get_mut(i))
            {
                (*h, *w) = self.leg_law(input, &refs, LegSide { leg: l, index: i, side, on_ground }, pid, t);
            }
        }
        self.leg_pid = pids;
        self.traction.record(*wheel);
        let c = &mut tel.chassis;
        c.yaw_rate_ref_rad_s = refs.yaw_rate_ref_rad_s;
        c.pitch_ref_rad = refs.pitch_ref_rad;
        c.roll_ref_rad = refs.roll_ref_rad;
        c.t_yaw_nm = refs.t_yaw_nm;
        c.roll_dl_m = refs.roll_dl_m;
        c.turn_df_n = refs.turn_df_n;
    }

    /// The references shared by both legs this period (speed, travel, pitch,
    /// yaw, roll, turning, anti-split and leg length), advancing their state.
    fn references(&mut self, input: &LawInput<'_>) -> Refs {
        let cfg = self.cfg;
        let LawInput { cmd, att, legs, v_est_m_s: v_est, dt_s } = *input;
        // The spin's bound at the legs' mean length, or the commanded one if longer.
        let legs_m = (0.5 * (legs[0].pose.l0_m + legs[1].pose.l0_m), cmd.leg_length_m.min(cfg.gains.l0_max_m));
        let w_cmd = self.speed_reference(cmd, v_est, legs_m, dt_s);
        let pitch_ref_rad = self.pitch_reference(cmd, att, dt_s);
        let bias = self.learn_offsets(input);
        let x_err_m = clamp(self.x_m - self.x_ref_m, cfg.law.max_x_error_m);
        // Yaw: hold the integrated heading; differential wheel torque (right +).
        self.yaw_ref_rad = wrap_pi(self.yaw_ref_rad + w_cmd * dt_s);
        let yaw_err = wrap_pi(self.yaw_ref_rad - att.yaw_rad);
        let t_yaw = cfg.yaw_pid.update(&mut self.yaw_pid, yaw_err, w_cmd - att.yaw_rate_rad_s, dt_s).out;
        // Roll: leg-length differential (right +), from roll and roll rate.
        let roll_ref = clamp(cmd.roll_rad, cfg.law.max_roll_cmd_rad);
        self.jump_roll.advance(&cfg.jump_roll, self.jump, dt_s); // the rolled crouch
        let roll_ref = self.jump_roll.roll_ref_rad(self.jump, roll_ref);
        let roll_dl = cfg.roll_pid.update(&mut self.roll_pid, att.roll_rad - roll_ref, att.roll_rate_rad_s, dt_s).out;
        // Turning: the outer leg carries M·v·ω·h / (2·b) more.
        let h = 0.5 * (legs[0].pose.l0_m + legs[1].pose.l0_m) + cfg.robot.wheel_radius_m;
        let turn_df = if cmd.turn_compensation {
            cfg.turn_compensation_scale * cfg.robot.total_mass_kg * v_est * att.yaw_rate_rad_s * h
                / (2.0 * cfg.robot.half_track_m)
        } else {
            0.0
        };
        let split = self.split_torque(legs, dt_s);
        self.leg_length_reference(cmd, dt_s);
        self.update_hold_point(v_est, dt_s);
        Refs {
            x_err_m,
            v_ref_m_s: self.v_ref_m_s - bias,
            v_est_m_s: v_est,
            pitch_ref_rad,
            yaw_rate_ref_rad_s: w_cmd,
            t_yaw_nm: t_yaw,
            roll_ref_rad: roll_ref,
            roll_dl_m: roll_dl,
            turn_df_n: turn_df,
            split_nm: split,
            lean: self.balance_lean,
        }
    }

    /// The offsets the robot learns while balancing calmly: the speed loop's
    /// integral (returned, m/s) and the lean it balances at.
    fn learn_offsets(&mut self, input: &LawInput<'_>) -> f32 {
        let cfg = &self.cfg;
        let LawInput { v_est_m_s: v_est, dt_s, .. } = *input;
        // The speed loop's integral (estimator::TravelBias) learns on the ground only,
        // not in a jump (its crouch and landing are no offset; its cooldown balances as
        // any other period) and not on a jump's way home (the run-out is no offset either).
        let on_ground = self.contact_est.iter().all(|e| e.grounded) && !self.jump.in_flight();
        let jump_calm = matches!(self.jump, JumpState::Idle | JumpState::Cooldown);
        let going_home = self.jump_home.pending();
        let learn = self.mode == Mode::Balance && on_ground && !self.velocity.slip && jump_calm && !going_home;
        // Settling after the stand-up, rolling away from the hold point (TravelBiasConfig::settle_creep_m_s)
        let settling = self.rest_settling && (self.x_m - self.x_ref_m) * (v_est - self.v_ref_m_s) > 0.0;
        let bias =
            self.travel_bias.update(&cfg.travel_bias, v_est - self.v_ref_m_s, self.v_ref_m_s, learn, settling, dt_s);
        self.learn_lean(learn, input);
        bias
    }

    /// The position hold point `x_ref_m` through a jump or a wheel in the air.
    fn update_hold_point(&mut self, v_est_m_s: f32, dt_s: f32) {
        if !self.contact_est.iter().all(|e| e.grounded) {
            // A wheel in the air: travel is meaningless, hold where we land (a way
            // back at once after a hard landing makes falls); in a jump, off by the
            // offset the robot stood at (jump_home.rs).
            self.x_ref_m = self.jump_home.airborne_ref(self.x_m);
        }
        // Once the landing has settled, the hold point walks back to the take-off's
        // through Recover and Cooldown (jump_home.rs).
        let settled = self.mode == Mode::Balance
            && self.contact_est.iter().all(|e| e.grounded)
            && matches!(self.jump, JumpState::Recover | JumpState::Cooldown | JumpState::Idle)
            && !self.velocity.slip;
        self.x_ref_m = self.jump_home.hold(&self.cfg.jump_home, self.x_m, v_est_m_s, self.x_ref_m, settled, dt_s);
    }

    /// The lean learns standing still, on the ground, between jumps
    /// (`learn`: the speed bias's own gate), from the pose in its settling window (balance_lean.rs).
    fn learn_lean(&mut self, learn: bool, input: &LawInput<'_>) {
        use balance_lean::LeanPhase;
        let LawInput { cmd, att, legs, v_est_m_s, dt_s } = *input;
        let asked_rest = cmd.speed_m_s == 0.0
            && cmd.yaw_rate_rad_s == 0.0
            && cmd.pitch_rad == 0.0
            && !cmd.jump
            && self.jump == JumpState::Idle;
        let phase = if !asked_rest {
            LeanPhase::Commanded
        } else if learn && self.v_ref_m_s == 0.0 {
            LeanPhase::Rest
        } else {
            LeanPhase::Hold
        };
        let l0_m = 0.5 * (legs[0].pose.l0_m + legs[1].pose.l0_m);
        let g = self.cfg.gains.eval(l0_m);
        let inp = balance_lean::LeanInput {
            theta_rad: 0.5 * (legs[0].theta_rad + legs[1].theta_rad),
            pitch_rate_rad_s: att.pitch_rate_rad_s,
            l0_m,
            accel_m_s2: att.accel_forward_m_s2,
            x_err_m: self.x_m - self.x_ref_m,
            v_m_s: v_est_m_s,
        };
        let (cfg, robot) = (&self.cfg.balance_lean, &self.cfg.robot);
        self.x_ref_m += self.balance_lean.update(cfg, robot, phase, &inp, (g.k[0][0], g.k[0][2]), dt_s);
    }

    /// Each wheel's rim speed against its axle's speed from the body, and
    /// the floor's friction from a loaded wheel that slipped (traction.rs). Learns only
    /// while balancing with both wheels settled on the ground.
    fn update_traction(&mut self, input: &LawInput<'_>) {
        let cfg = &self.cfg;
        let b = cfg.robot.half_track_m;
        let mut wheels = [traction::WheelInput::default(); 2];
        for (((w, l), e), side) in wheels.iter_mut().zip(input.legs).zip(&self.contact_est).zip([-1.0f32, 1.0]) {
            *w = traction::WheelInput {
                rim_m_s: l.wheel_m_s,
                axle_m_s: input.v_est_m_s - l.hip_rel_m_s + side * b * input.att.yaw_rate_rad_s,
                load_n: e.support_n,
            };
        }
        let active = self.mode == Mode::Balance
            && self.contact_est.iter().all(|e| e.grounded)
            && self.jump == JumpState::Idle
            && self.edge.state() == EdgeState::Ground
            && !self.sitdown.active();
        let weight_n = cfg.robot.total_mass_kg * cfg.robot.gravity_m_s2;
        self.traction.update(&cfg.traction, &wheels, active, weight_n, cfg.robot.wheel_radius_m, input.dt_s);
    }

    /// Speed and yaw-rate commands through the friction circle, and the speed
    /// reference's ramp (or, while the wheels slip, the body's speed). Returns
    /// the yaw-rate command after the friction circle (rad/s).
    /// `legs_m`: the legs' measured mean and commanded length (m), for the governor.
    fn speed_reference(&mut self, cmd: &Command, v_est_m_s: f32, legs_m: (f32, f32), dt_s: f32) -> f32 {
        let cfg = &self.cfg;
        // Speed, yaw rate, v·ω and acceleration cut to the envelope (governor.rs),
        // its friction circle to the floor's friction where the wheels found it lower.
        self.governor.set_floor_friction(self.traction.known_mu(&cfg.traction));
        let gov = self.governor.update(
            &cfg.governor,
            cfg.robot.half_track_m,
            cmd.speed_m_s,
            cmd.yaw_rate_rad_s,
            self.v_ref_m_s,
            legs_m,
            dt_s,
        );
        let (v_cmd, w_cmd) = (gov.speed_m_s, gov.yaw_rate_rad_s);
        // Traction control: while the wheels slip, ask for no more speed change
        // than the body is actually making — once; slips that recur before the
        // reference is back at the command only bring it nearer
        // (estimator::SlipFollow: the bump field's ratchet and the landing's rebound).
        let ramped = ramp(self.v_ref_m_s, v_cmd, gov.accel_max_m_s2, dt_s);
        let place = match self.edge.state() {
            EdgeState::Ground => SlipPlace::Ground,
            EdgeState::Landed => SlipPlace::Landed,
            _ => SlipPlace::Air, // an edge's flight: the old rule
        };
        let refs = (self.v_ref_m_s, ramped, v_cmd);
        self.v_ref_m_s = self.slip_follow.update(&cfg.estimator, self.velocity.slip, place, refs, v_est_m_s, dt_s);
        if v_cmd.abs() > cfg.law.driving_speed_m_s {
            // Driving: no position error; the hold point is where the command ends.
            self.x_ref_m = self.x_m;
            self.jump_home.clear();
        }
        w_cmd
    }

    /// The pitch reference (rad): the command, walked to at the rise rate, plus
    /// the trim that learns the pitch the body balances at.
    fn pitch_reference(&mut self, cmd: &Command, att: &Attitude, dt_s: f32) -> f32 {
        let cfg = &self.cfg;
        // Pitch: during the rise the reference walks to the set point.
        // In the stand-up, held against the travel of the rise (standup.rs)
        let hold = if self.mode == Mode::StandUp { self.rise.hold_rad() } else { 0.0 };
        let pitch_target = clamp(cmd.pitch_rad, cfg.law.max_pitch_cmd_rad) + hold;
        self.pitch_ref_rad = ramp(self.pitch_ref_rad, pitch_target, cfg.standup.rise_pitch_rate_rad_s, dt_s);
        // The trim learns the pitch the body balances at; in the air the pitch is
        // whatever the flight made it (a drop's ~0.5 s nose-up spin wound it to
        // several degrees nose-down, which took 2 s to leak out after landing).
        let on_ground = self.contact_est.iter().all(|e| e.grounded) && !self.jump.in_flight();
        // Settling after the stand-up, standing still, the trim learns fast.
        // (The clock starts at the stand-up and runs in Balance; the first command to do
        // anything else ends it: a drive, a turn, a pitch set point, a jump.)
        let at_rest = self.v_ref_m_s == 0.0
            && cmd.yaw_rate_rad_s == 0.0
            && pitch_target == 0.0
            && !cmd.jump
            && self.jump == JumpState::Idle;
        if self.mode == Mode::Balance {
            self.trim_settle_left_s = if at_rest { (self.trim_settle_left_s - dt_s).max(0.0) } else { 0.0 };
        }
        let settle = &cfg.trim_settle;
        let started = self.trim_settle_left_s <= settle.settle_s - settle.start_s;
        let settling = self.mode == Mode::Balance && at_rest && self.trim_settle_left_s > 0.0 && started;
        self.rest_settling = settling;
        let trim_pid =
            if settling { Pid { ki: cfg.trim_settle.ki_per_s, ..cfg.pitch_trim_pid } } else { cfg.pitch_trim_pid };
        let trim = if self.mode == Mode::Balance && on_ground {
            trim_pid.update(&mut self.pitch_trim, pitch_target - att.pitch_rad, 0.0, dt_s).out
        } else if self.mode == Mode::Balance {
            cfg.pitch_trim_pid.update(&mut self.pitch_trim, 0.0, 0.0, dt_s).out
        } else {
            0.0
        };
        self.pitch_ref_rad + trim
    }

    /// Anti-split: PD on θ_L − θ_R into the hip torques (N·m), its gains scaled
    /// with the legs' swing inertia (∝ L0²) below the length they were tuned at.
    fn split_torque(&mut self, legs: &[LegState; 2], dt_s: f32) -> f32 {
        let cfg = &self.cfg;
        let split_scale = split_gain_scale(0.5 * (legs[0].pose.l0_m + legs[1].pose.l0_m), cfg.split_ref_l0_m);
        let split_pid = Pid { kp: cfg.split_pid.kp * split_scale, kd: cfg.split_pid.kd * split_scale, ..cfg.split_pid };
        split_pid
            .update(
                &mut self.split_pid,
                legs[0].theta_rad - legs[1].theta_rad,
                legs[0].dtheta_rad_s - legs[1].dtheta_rad_s,
                dt_s,
            )
            .out
    }

    /// Leg length: the command, or what the jump phase or a fall needs, walked
    /// to at that phase's rate.
    fn leg_length_reference(&mut self, cmd: &Command, dt_s: f32) {
        let cfg = &self.cfg;
        let (jc, law) = (cfg.jump, cfg.law);
        let (leg_target, leg_rate) = match self.jump {
            // The rolled crouch's shorter leg ends at the crouch length (jump_roll.rs)
            JumpState::Crouch => (jc.crouch_l0_m + self.crouch_lift_m(), law.crouch_leg_rate_m_s),
            JumpState::Retract => (jc.retract_l0_m, law.flight_leg_rate_m_s),
            JumpState::Land | JumpState::Recover => (jc.land_l0_m, law.flight_leg_rate_m_s),
            // Falling off an edge: legs long, which steepens the rear shanks so
            // they clear the edge, and gives the landing the most stroke.
            // Tipping over a curb's corner or stepping down from it, the legs
            // reach down (EdgeConfig::step_down_l0_fraction)
            _ if self.edge.reaching_down() => (
                cfg.gains.l0_min_m + cfg.edge.step_down_l0_fraction * (cfg.gains.l0_max_m - cfg.gains.l0_min_m),
                law.flight_leg_rate_m_s,
            ),
            _ if self.contact_est.iter().all(|e| !e.grounded) => (jc.fall_l0_m, law.flight_leg_rate_m_s),
            // The rise extends the legs slowly (StandUpConfig::rise_leg_rate_m_s)
            _ if self.mode == Mode::StandUp => (cmd.leg_length_m, cfg.standup.rise_leg_rate_m_s),
            _ => (cmd.leg_length_m, law.leg_length_rate_m_s),
        };
        let leg_target = leg_target.clamp(cfg.gains.l0_min_m, cfg.gains.l0_max_m);
        self.l0_ref_m = ramp(self.l0_ref_m, leg_target, leg_rate, dt_s);
    }

    /// One leg's law: LQR on its state error, virtual force and torque, then
    /// hip torques (T1, T4) (N·m) and the wheel torque (N·m, forward +).
    fn leg_law(
        &self,
        input: &LawInput<'_>,
        refs: &Refs,
        leg: LegSide<'_>,
        pid: &mut PidState,
        t: &mut LegTelemetry,
    ) -> ([f32; 2], f32) {
        let cfg = &self.cfg;
        let LegSide { leg: l, index, side, on_ground } = leg;
        // In the air only the leg-angle terms act (the leg is set for landing)
        // and the wheel is off; the thrust replaces the length loop.
        // Not in a jump's crouch, though: its drop unloads the wheels for a few tens of ms,
        // and the air law's edge-fall pose there swings the legs and whips the body.
        let air = (!on_ground && self.jump != JumpState::Crouch) || self.jump.in_flight();
        let g = cfg.gains.eval(l.pose.l0_m);
        let thrust = self.jump == JumpState::Thrust;
        let terms = self.lqr_terms(input, refs, l, &g.k);
        // The terms on this leg's own past commands (the latency's state, input_history.rs)
        let period_ok = input_history::InputHistory::period_matches(input.dt_s, cfg.gains.period_s);
        let [t_hist, tp_hist] = self.input_history.feedback(index, &g, period_ok);
        let t_lqr: f32 = terms[0].iter().sum::<f32>() + t_hist;
        let tp_split = side * refs.split_nm; // left: −split, right: +split
        let (f_thrust, tp_thrust) = if thrust { self.thrust_push(input, l, index) } else { (0.0, 0.0) };
        let tp_lqr = if air {
            self.air_leg_torque(l, input.att, &g.k)
        } else if thrust {
            // no history term: the thrust replaces the LQR's leg torque, whose past it describes
            tp_thrust + terms[1].iter().sum::<f32>() - terms[1][2] - terms[1][3]
        } else {
            terms[1].iter().sum::<f32>() + tp_hist
        };
        let tp = clamp(tp_lqr + tp_split, cfg.limits.leg_torque_nm);
        let l0_ref = if air {
            // A jump's flight keeps the rolled crouch's length difference (jump_roll.rs)
            (self.l0_ref_m + self.jump_roll.flight_offset_m(index, self.jump))
                .clamp(cfg.gains.l0_min_m, cfg.gains.l0_max_m)
        } else {
            (self.l0_ref_m + side * refs.roll_dl_m).clamp(cfg.gains.l0_min_m, cfg.gains.l0_max_m)
        };
        let f = if thrust {
            f_thrust
        } else if air {
            *pid = PidState::default();
            let reach = if self.edge.stepping_down() { cfg.edge.step_down_length_gain } else { 1.0 };
            clamp(
                reach * (cfg.jump.flight_kp * (l0_ref - l.pose.l0_m) - cfg.jump.flight_kd * l.dl0_m_s),
                cfg.limits.leg_force_n,
            )
        } else {
            leg_force(cfg, pid, l0_ref, l, side * refs.turn_df_n, input.dt_s, t)
        };
        let hip =
            if air && self.edge.state().hip_targets() { self.edge_hip_torques(l) } else { vmc(&l.jacobian, f, tp) };
        let wheel = if air {
            self.air_wheel_torque(l, input.att)
        } else if thrust {
            // Thrusting, the wheels only keep the robot from spinning (the leg-angle
            // and pitch terms, at a share: JumpConfig::thrust_wheel_scale): the travel
            // terms, with the estimate off while the legs extend, push at the contact
            // below the centre of mass and set the robot spinning; 60 ms of thrust is no
            // time to correct travel anyway, the landing holds where it lands.
            cfg.jump.thrust_wheel_scale * (t_lqr - terms[0][2] - terms[0][3]) + side * refs.t_yaw_nm
        } else {
            // Within the grip this wheel's load allows, the balance first (traction.rs)
            let scale = if self.velocity.slip { cfg.slip_torque_scale } else { 1.0 };
            let load_n = self.contact_est.get(index).map_or(0.0, |e| e.support_n);
            let cap_nm = self.traction.cap_nm(&cfg.traction, load_n, cfg.robot.wheel_radius_m);
            let spinning = self.traction.spinning.get(index).copied().unwrap_or(false);
            Traction::wheel_torque(scale, t_lqr, side * refs.t_yaw_nm, cap_nm, spinning)
        };

        t.l0_ref_m = l0_ref;
        (t.t_history_nm, t.tp_history_nm) = (t_hist, if air { 0.0 } else { tp_hist });
        t.k_clamped = f32::from(u8::from(g.clamped));
        t.t_wheel_nm = wheel;
        t.tp_nm = tp;
        t.f_n = f;
        t.tp_split_nm = tp_split;
        [t.t_theta, t.t_dtheta, t.t_x, t.t_dx, t.t_phi, t.t_dphi] = terms[0];
        [t.tp_theta, t.tp_dtheta, t.tp_x, t.tp_dx, t.tp_phi, t.tp_dphi] = terms[1];
        [t.k_t_theta, t.k_t_dtheta, t.k_t_x, t.k_t_dx, t.k_t_phi, t.k_t_dphi] = g.k[0];
        [t.k_tp_theta, t.k_tp_dtheta, t.k_tp_x, t.k_tp_dx, t.k_tp_phi, t.k_tp_dphi] = g.k[1];
        (hip, wheel)
    }

    /// The LQR's terms −K·e (rows: wheel torque, leg torque; N·m) on leg `l`'s
    /// state error against the references.
    fn lqr_terms(&self, input: &LawInput<'_>, refs: &Refs, l: &LegState, k: &[[f32; 6]; 2]) -> [[f32; 6]; 2] {
        let att = input.att;
        // A rolled crouch balances on the legs' mean (`JumpRoll::rolled`): their
        // mean angle and, for the lean's angle, their mean length (see `mean_l0_m`)
        let common = self.jump == JumpState::Crouch && self.jump_roll.rolled();
        let (theta_rad, dtheta_rad_s, hip_rel_m_s, lean_l0_m) = if common {
            let [a, b] = input.legs;
            (
                0.5 * (a.theta_rad + b.theta_rad),
                0.5 * (a.dtheta_rad_s + b.dtheta_rad_s),
                0.5 * (a.hip_rel_m_s + b.hip_rel_m_s),
                mean_l0_m(input.legs),
            )
        } else {
            (l.theta_rad, l.dtheta_rad_s, l.hip_rel_m_s, l.pose.l0_m)
        };
        // The lean it balances at (balance_lean.rs); not in the thrust, which
        // pushes from the crouch's pose as it is.
        let lean_rad = if self.jump == JumpState::Thrust { 0.0 } else { refs.lean.theta_rad(lean_l0_m) };
        let e = [
            theta_rad - lean_rad,
            dtheta_rad_s,
            refs.x_err_m,
            (refs.v_est_m_s - hip_rel_m_s) - refs.v_ref_m_s,
            att.pitch_rad - refs.pitch_ref_rad,
            att.pitch_rate_rad_s,
        ];
        let mut terms = [[0.0f32; 6]; 2];
        for (row, krow) in terms.iter_mut().zip(k) {
            for ((c, k), ej) in row.iter_mut().zip(krow).zip(e) {
                *c = -k * ej;
            }
        }
        terms
    }

    /// The thrust's virtual force (N) and leg torque (N·m) on leg `l`: it pushes the
    /// ground vertically (jump::JumpConfig::thrust), on top of the leg-angle and pitch
    /// terms (the travel terms left out, as for the wheel).
    fn thrust_push(&self, input: &LawInput<'_>, l: &LegState, index: usize) -> (f32, f32) {
        let cfg = &self.cfg;
        let (f, tp) = cfg.jump.thrust(
            &l.jacobian,
            l.pose.l0_m,
            l.theta_rad,
            cfg.limits.hip_torque_nm,
            cfg.law.thrust_torque_margin,
        );
        // The legs extend together (JumpConfig::thrust_sync)
        let sync = input.legs.get(1 - index.min(1)).map_or(1.0, |other| {
            let lead_m = self.jump_roll.sync_lead_m(index, l.pose.l0_m - other.pose.l0_m);
            cfg.jump.thrust_sync(lead_m, l.dl0_m_s - other.dl0_m_s)
        });
        // The stroke's second half shared by the crouch's load (JumpConfig::roll_share),
        // or the late part of a thrust the take-off speed ends (jump_height.rs), taken
        // from the prediction's take-off speed: the learned cut's left jumps rolling.
        let aim = jump_height::Aim::first(&cfg.jump);
        let level_l0 = self.jump_roll.level_l0_m(index, l.pose.l0_m); // as in a level thrust
        let stroke_l0 = jump_height::roll_share_l0_m(&cfg.jump, &cfg.robot, &aim, level_l0, l.dl0_m_s, l.theta_rad);
        let share = cfg.jump.roll_share(index, stroke_l0, self.takeoff.load_imbalance).unwrap_or(sync);
        (share * f, share * tp)
    }

    /// The wheel torque in the air (N·m): reaction wheels on the body's pitch where
    /// the flight needs them, else none.
    fn air_wheel_torque(&self, l: &LegState, att: &Attitude) -> f32 {
        let jc = &self.cfg.jump;
        if self.edge.state() == EdgeState::Brace {
            // Tucked after an edge push: the wheels as reaction wheels on pitch
            // (Brace is the phase after the tuck: its time gate is passed).
            jc.air_pitch_torque(jc.air_pitch_start_s, att.pitch_rad, att.pitch_rate_rad_s, l.wheel_rel_rad_s)
        } else if self.edge.state() == EdgeState::Fall && !self.jump.in_flight() {
            // Falling off an edge without the push, the same reaction wheels from
            // `air_pitch_start_s` after lift-off: the rear bumper clipping the edge's corner
            // sets the body spinning nose-down.
            jc.air_pitch_torque(self.edge.flight_s(), att.pitch_rad, att.pitch_rate_rad_s, l.wheel_rel_rad_s)
        } else if self.jump_air_hold() && l.dl0_m_s <= jc.flight_pitch_max_dl0_m_s {
            // The wheels hold the body at its take-off pitch through the flight
            let err = att.pitch_rad - self.takeoff.flight_pitch_rad(jc.flight_pitch_keep);
            jc.flight_pitch_torque(err, att.pitch_rate_rad_s, l.wheel_rel_rad_s)
        } else {
            0.0
        }
    }

    /// The virtual leg torque in the air (N·m): only the leg-angle terms act
    /// (travel means nothing, and the pitch terms would swing the heavy legs
    /// wildly). Falling off an edge, the leg is swung to vertical for the
    /// landing (θ → 0). In a jump's flight it is held square to the body
    /// instead (θ + φ = φ0 − π/2 → 0): the robot flies as one rigid body, so the
    /// spin the asymmetric linkage picks up while it moves is shared by the
    /// whole inertia instead of whipping the light body round (the jump's
    /// take-off is level, so this lands level).
    fn air_leg_torque(&self, l: &LegState, att: &Attitude, k: &[[f32; 6]; 2]) -> f32 {
        let jc = &self.cfg.jump;
        if self.edge.state().pushing_off() {
            // After an edge push: the legs stay square to the body (the tuck,
            // φ0 fixed: the robot turns as one body, slowly) unless the body
            // pitches so far nose-up that this would put the wheels more
            // than `push_land_theta_rad` ahead of the hips: from there on
            // they are held in the world, so the wheels land under the
            // centre of mass rather than ahead of it (a touchdown ahead of
            // it whips the body over backward).
            let (target, rate) = jc.push_land_theta(att.pitch_rad, att.pitch_rate_rad_s);
            -k[1][0] * (l.theta_rad - target) - k[1][1] * (l.dtheta_rad_s - rate)
        } else {
            // A wheel that leaves the ground in Recover (a bounce, or a loaded
            // wheel taken for one) keeps the flight's hold, not the edge fall's pose (jump_air_hold)
            let jump_air = self.jump_air_hold();
            let body = if jump_air { 1.0 } else { 0.0 };
            // Held to the body at the angle that lands at the balanced lean
            let theta_air = if jump_air {
                let t_s = if self.jump == JumpState::Retract { self.jump_time_s } else { jc.retract_s };
                self.takeoff.flight_target_walked_rad(
                    t_s,
                    jc.retract_s,
                    jc.land_l0_m,
                    jc.land_max_lean_ratio,
                    jc.flight_walk,
                )
            } else if self.edge.stepping_down() {
                self.cfg.edge.step_down_theta_rad
            } else {
                jc.fall_theta_rad
            };
            // And swung against the body's pitch from the take-off's (JumpConfig::flight_pitch_leg_gain)
            let g = if jump_air { jc.flight_pitch_leg_gain } else { 0.0 };
            let theta_air = theta_air - g * (att.pitch_rad - self.takeoff.flight_pitch_rad(jc.flight_pitch_keep));
            // But the wheels no further than a bound from the landing lean (landing_lean.rs)
            let theta_air = if jump_air {
                let land = self.takeoff.theta_at(jc.land_l0_m, jc.land_max_lean_ratio);
                self.cfg.landing_lean.bound(theta_air, att.pitch_rad, land)
            } else {
                theta_air
            };
            -k[1][0] * (l.theta_rad + body * att.pitch_rad - theta_air)
                - k[1][1] * (l.dtheta_rad_s + body * att.pitch_rate_rad_s + g * att.pitch_rate_rad_s)
        }
    }

    /// Whether the legs and wheels in the air hold the jump's flight pose and
    /// pitch: in the flight, and in Recover, where a wheel off the ground is the landing's
    /// bounce (or a loaded wheel taken for one), no edge: the edge fall's pose (legs swung to
    /// `fall_theta_rad`) would whip the body.
    fn jump_air_hold(&self) -> bool {
        self.jump.in_flight() || self.jump == JumpState::Recover
    }

    /// Pushing off an edge, then tucking: hip-angle targets, as both poses are
    /// set by the joint stops (the VMC terms go unused). (T1, T4) (N·m).
    fn edge_hip_torques(&self, l: &LegState) -> [f32; 2] {
        let jc = &self.cfg.jump;
        // The push pose, then (in Tuck) the targets walk to the tuck pose over
        // `tuck_ramp_s` from `push_s` after lift-off.
        let target =
            if self.edge.state() == EdgeState::Tuck { jc.push_target(self.edge.flight_s()) } else { jc.push_phi_rad };
        let q = [l.pose.phi1_rad, l.pose.phi4_rad];
        let kp = self.edge.push_strength(&self.cfg.edge) * jc.push_kp;
        let mut t_hip = [0.0f32; 2];
        for (((th, tq), q), w) in t_hip.iter_mut().zip(target).zip(q).zip(l.dphi_rad_s) {
            // The stiffness follows the roll-off speed (EdgeMachine::push_strength)
            *th = kp * (tq - q) - jc.push_kd * w;
        }
        t_hip
    }
}

/// Leg force: length PID (derivative on the measured L̇0) + gravity
/// feed-forward of half the body + an extra term (turning).
fn leg_force(
    cfg: &ControllerConfig,
    pid: &mut PidState,
    l0_ref_m: f32,
    leg: &LegState,
    extra_n: f32,
    dt_s: f32,
    t: &mut LegTelemetry,
) -> f32 {
    let terms = cfg.leg_pid.update(pid, l0_ref_m - leg.pose.l0_m, -leg.dl0_m_s, dt_s);
    let ff = cfg.gravity_feedforward_scale * 0.5 * cfg.robot.body_mass_kg * cfg.robot.gravity_m_s2;
    t.f_p = terms.p;
    t.f_i = terms.i;
    t.f_d = terms.d;
    t.f_ff = ff;
    clamp(terms.out + ff + extra_n, cfg.limits.leg_force_n)
}

/// (T1, T4) = Jᵀ (F, Tp); zero for a non-finite force or torque rather than anything wild.
fn vmc(j: &Jacobian, force_n: f32, torque_nm: f32) -> [f32; 2] {
    match j.joint_torques(force_n, torque_nm) {
        Ok((t1, t4)) => [t1, t4],
        Err(_) => [0.0, 0.0],
    }
}

/// Non-finite command fields become their safe defaults (and are reported).
fn sanitise_command(c: &Command) -> (Command, bool) {
    let d = Command::default();
    let pick = |v: f32, safe: f32| if v.is_finite() { (v, false) } else { (safe, true) };
    let (speed_m_s, b1) = pick(c.speed_m_s, 0.0);
    let (yaw_rate_rad_s, b2) = pick(c.yaw_rate_rad_s, 0.0);
    let (leg_length_m, b3) = pick(c.leg_length_m, d.leg_length_m);
    let (pitch_rad, b4) = pick(c.pitch_rad, 0.0);
    let (roll_rad, b5) = pick(c.roll_rad, 0.0);
    (Command { speed_m_s, yaw_rate_rad_s, leg_length_m, pitch_rad, roll_rad, ..*c }, b1 || b2 || b3 || b4 || b5)
}

/// The legs' mean length (m), at which the balance lean's angle is taken for both
/// legs: per leg, the lengths of a rolled crouch (up to 2 cm apart) give the legs
/// θ references apart that the anti-split, holding θ_L = θ_R, cannot meet.
fn mean_l0_m(legs: &[LegState; 2]) -> f32 {
    0.5 * (legs[0].pose.l0_m + legs[1].pose.l0_m)
}

/// The anti-split gains' scale at mean leg length `l0_m` (m): (L0 / ref)², at most 1
/// (the legs' swing inertia about the hips ∝ L0²); 1 when `ref_l0_m` is not positive
/// or a length is not finite.
fn split_gain_scale(l0_m: f32, ref_l0_m: f32) -> f32 {
    let r = l0_m / ref_l0_m;
    if ref_l0_m > 0.0 && r.is_finite() {
        (r * r).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests;
