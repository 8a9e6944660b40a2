//! The emulated robot in its scene, and the loop around a controller.
//!
//! Per control period: `mj_step1` (state at t_k) → friction patches, command ramps, the
//! remote → the readings (motor frames, bus, faults, IMU + AHRS) → the controller → the
//! command path (quantised or through the codecs, lost frames, latency) → forces and the
//! envelope → `mj_step2`, then the remaining substeps with `mj_step`, the envelope and the
//! forces applied before every physics step.
//!
//! What a lost or missing frame does (the SIL's assumptions): a lost feedback frame leaves
//! that device not fresh and the controller sees its last received value; a lost command
//! frame leaves the motor applying its last received command (the CyberGear's CAN timeout
//! is disabled from the factory; no C620 command watchdog is documented); one C620 frame
//! carries both wheel currents; an unpowered motor applies no torque and sends nothing.
//!
//! Sample instant: the readings are taken after `mj_step1`, so joint, quaternion and gyro
//! are those of the current state; the accelerometer needs forces, so it carries the
//! value of the last `mj_step2`, one physics step older.

use wheelleg_core::controller::{Command, ImuReading, MotorFeedback, SensorFrame};
use wheelleg_core::protocol::dbus::RemoteState;
use wheelleg_core::protocol::CanFrame;

use crate::actuator::{
    in_force, steps_after, Backlash, CurrentLoop, Envelope, LatencyLine, MotorConstants, MotorModel, TimedLine,
};
use crate::battery::{bus_current_a, Battery, BatteryModel};
use crate::bus::{CodecBus, Quantiser, WheelDrive, FRAMES, FRAME_BUS};
use crate::error::SilError;
use crate::imu::{Imu, ImuBiases, ImuModel, ImuSample, NOISE_COLS, WALK_COLS};
use crate::layout::{
    COMMAND_LEN, DEVICES, HIPS, IMU_DEVICE, IMU_OFFSET, MOTORS, MOTOR_JOINTS, MOTOR_SIGN, MOTOR_ZERO_RAD, PLANT_COLS,
    READINGS, TRUTH_COLS,
};
use crate::mujoco::Physics;
use crate::mujoco_sys::mjtObj;
use crate::remote::{link_code, RemoteLink};
use crate::thermal::{ThermalModel, Winding, CYBERGEAR, M3508};
use crate::timing::{firmware_hip_divider, jitters_s, CanSchedule, TimingModel, TIMING_COLS};
use crate::truth::TruthIds;
use wheelleg_core::gyro_scale::GyroScale;
use wheelleg_core::imu_mounting::ImuMounting;

/// The readings of one period as the controller gets them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Readings {
    /// Motor angle, velocity, torque (MOTORS each, motor frames), IMU quat, gyro, accel.
    pub values: [f64; READINGS],
    /// Freshness per device (6 motors, the IMU).
    pub fresh: [bool; DEVICES],
}

impl Readings {
    /// The core's SensorFrame of these readings (f32, as the firmware has them).
    pub fn frame(&self) -> SensorFrame {
        let v = |i: usize| self.values.get(i).copied().unwrap_or(f64::NAN) as f32;
        let mut f = SensorFrame::default();
        for (m, fb) in f.motors.iter_mut().enumerate() {
            *fb = MotorFeedback { angle_rad: v(m), velocity_rad_s: v(MOTORS + m), torque_nm: v(2 * MOTORS + m) };
        }
        let i = IMU_OFFSET;
        f.imu = ImuReading {
            quat_wxyz: [v(i), v(i + 1), v(i + 2), v(i + 3)],
            gyro_rad_s: [v(i + 4), v(i + 5), v(i + 6)],
            accel_m_s2: [v(i + 7), v(i + 8), v(i + 9)],
        };
        f.fresh = self.fresh;
        f
    }
}

/// The core Command of a command vector (COMMAND_FIELDS order).
pub fn command_of(c: &[f64; COMMAND_LEN]) -> Command {
    Command {
        enable: c[0] != 0.0,
        jump: c[1] != 0.0,
        speed_m_s: c[2] as f32,
        yaw_rate_rad_s: c[3] as f32,
        leg_length_m: c[4] as f32,
        pitch_rad: c[5] as f32,
        roll_rad: c[6] as f32,
        turn_compensation: c[7] != 0.0,
    }
}

fn command_values(c: &Command) -> [f64; COMMAND_LEN] {
    let b = |v: bool| if v { 1.0 } else { 0.0 };
    [
        b(c.enable),
        b(c.jump),
        f64::from(c.speed_m_s),
        f64::from(c.yaw_rate_rad_s),
        f64::from(c.leg_length_m),
        f64::from(c.pitch_rad),
        f64::from(c.roll_rad),
        b(c.turn_compensation),
    ]
}

/// A controller called once per period from the loop.
pub trait PeriodController {
    /// Telemetry values per period.
    fn telemetry_len(&self) -> usize;
    /// One period: readings and command in, motor-frame torques (N·m) and telemetry out.
    fn step(
        &mut self,
        r: &Readings,
        command: &[f64; COMMAND_LEN],
        dt_s: f64,
        torques: &mut [f64; MOTORS],
        telemetry: &mut [f32],
    ) -> Result<(), SilError>;
    /// The body acceleration the controller knows, for the next period's attitude filter
    /// (level heading frame, m/s²; `Controller::attitude_aid_m_s2`). Default: none.
    fn attitude_aid_m_s2(&self) -> [f32; 3] {
        [0.0; 3]
    }
}

impl PeriodController for wheelleg_core::controller::Controller {
    fn telemetry_len(&self) -> usize {
        wheelleg_core::controller::Telemetry::LEN
    }

    fn step(
        &mut self,
        r: &Readings,
        command: &[f64; COMMAND_LEN],
        dt_s: f64,
        torques: &mut [f64; MOTORS],
        telemetry: &mut [f32],
    ) -> Result<(), SilError> {
        let (act, tel) =
            wheelleg_core::controller::Controller::step(self, &r.frame(), &command_of(command), dt_s as f32);
        *torques = act.torque_nm.map(f64::from);
        tel.write_to(telemetry);
        Ok(())
    }

    fn attitude_aid_m_s2(&self) -> [f32; 3] {
        wheelleg_core::controller::Controller::attitude_aid_m_s2(self)
    }
}

/// The seeded random streams of the plant, in blocks (the caller's generator: the sequence
/// does not depend on how a run is split).
pub trait Randomness {
    /// The next block of IMU noise rows (a multiple of NOISE_COLS values, already scaled).
    fn imu_noise_block(&mut self) -> Result<Vec<f64>, SilError>;
    /// The next block of uniform [0, 1) draws, FRAMES per period, for CAN frame loss.
    fn loss_block(&mut self) -> Result<Vec<f64>, SilError>;
    /// The next block of IMU bias random-walk steps (a multiple of WALK_COLS, scaled to
    /// one sample); asked for only when `ImuModel::bias_walk` is on.
    fn imu_walk_block(&mut self) -> Result<Vec<f64>, SilError> {
        Err(SilError::Random("this random source has no IMU bias random walk".into()))
    }
    /// The next block of uniform [0, 1) draws, TIMING_COLS per period (control and IMU
    /// sample jitter); asked for only when `TimingModel::jittery` is on.
    fn timing_block(&mut self) -> Result<Vec<f64>, SilError> {
        Err(SilError::Random("this random source has no timing jitter stream".into()))
    }
}

/// A stream served from blocks.
#[derive(Clone, Debug, Default)]
struct Blocks {
    block: Vec<f64>,
    at: usize,
}

impl Blocks {
    fn next(&mut self, cols: usize, refill: impl FnOnce() -> Result<Vec<f64>, SilError>) -> Result<&[f64], SilError> {
        if self.at + cols > self.block.len() {
            let b = refill()?;
            if b.is_empty() || b.len() % cols != 0 {
                return Err(SilError::Random(format!(
                    "a random block must hold whole rows of {cols} values, got {}",
                    b.len()
                )));
            }
            self.block = b;
            self.at = 0;
        }
        let row = self.block.get(self.at..self.at + cols).unwrap_or(&[]);
        self.at += cols;
        Ok(row)
    }
}

/// How the robot is emulated (from Simulation's arguments and the parameter file).
#[derive(Clone, Debug)]
pub struct PlantConfig {
    /// Each motor's torque–speed envelope (MOTOR_JOINTS order).
    pub envelopes: [Envelope; MOTORS],
    /// The wheels' electrical numbers.
    pub wheel: WheelDrive,
    /// Quantise readings and commands (ideal bus).
    pub quantise: bool,
    /// Apply the envelopes.
    pub envelope: bool,
    /// Command latency, control periods.
    pub latency_periods: usize,
    /// Every frame through the codecs as bytes.
    pub codec_bus: bool,
    /// The quaternion from the on-board AHRS (else an attitude sensor).
    pub ahrs: bool,
    /// IMU noise is drawn (the noise model is not all zero).
    pub noisy: bool,
    /// The command comes from the DT7 remote.
    pub remote: bool,
    /// Physics steps per control period.
    pub substeps: usize,
    /// The actuator, sensor and timing imperfections (`Default`: none).
    pub models: PlantModels,
}

/// The plant's imperfection models; the default is the ideal plant of before.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlantModels {
    /// Per motor (MOTOR_JOINTS order): current loop, strength, torque reading, encoder
    /// zero, backlash.
    pub motors: [MotorModel; MOTORS],
    /// Per motor: torque constant, winding resistance, rotor inertia (used by the battery,
    /// thermal and backlash models only).
    pub constants: [MotorConstants; MOTORS],
    /// Command latency as a time, s, replacing `latency_periods` (None: whole periods, or
    /// latency_periods × the period once a timing model is on).
    pub latency_s: Option<f64>,
    /// The IMU's misalignment, scale errors and bias random walk.
    pub imu: ImuModel,
    /// The battery (None: the bus voltage is the envelopes' fixed one).
    pub battery: Option<BatteryModel>,
    /// The hips' winding temperature (CyberGear network, thermal::CYBERGEAR).
    pub hip_thermal: Option<ThermalStart>,
    /// The wheels' winding temperature (M3508 network, thermal::M3508).
    pub wheel_thermal: Option<ThermalStart>,
    /// Control and IMU jitter, CAN serialisation.
    pub timing: TimingModel,
}

/// Where a thermal model (the hips' or the wheels') starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalStart {
    /// Winding and housing temperature at reset, °C.
    pub start_c: f64,
    /// Ambient temperature, °C.
    pub ambient_c: f64,
}

impl PlantModels {
    /// The actuator path runs the models (else the ideal path, bit for bit as before).
    pub fn actuators_modelled(&self) -> bool {
        !self.motors.iter().all(MotorModel::ideal)
            || self.battery.is_some()
            || self.hip_thermal.is_some()
            || self.wheel_thermal.is_some()
    }

    /// Motor `m`'s thermal network and where it starts (None: no thermal model for it).
    pub fn thermal(&self, m: usize) -> Option<(&'static ThermalModel, ThermalStart)> {
        if m < HIPS {
            self.hip_thermal.map(|t| (&CYBERGEAR, t))
        } else {
            self.wheel_thermal.map(|t| (&M3508, t))
        }
    }

    /// Commands travel the timed line (a latency as a time, jitter or bus timing).
    pub fn timed(&self) -> bool {
        self.latency_s.is_some() || self.timing.control_jitter_s > 0.0 || self.timing.can_timing
    }
}

/// Faults in force.
#[derive(Clone, Debug, PartialEq)]
pub struct Faults {
    /// Devices whose feedback has stopped (6 motors, then the IMU).
    pub offline: [bool; DEVICES],
    /// Motors that execute commands.
    pub powered: [bool; MOTORS],
    /// The IMU repeats its last reading but reports it as fresh.
    pub imu_stuck: bool,
    /// Probability that a frame is lost, per frame of a period (see bus::FRAMES).
    pub loss: [f64; FRAMES],
}

impl Default for Faults {
    fn default() -> Self {
        Faults { offline: [false; DEVICES], powered: [true; MOTORS], imu_stuck: false, loss: [0.0; FRAMES] }
    }
}

impl Faults {
    fn any(&self) -> bool {
        self.offline.iter().any(|&o| o)
            || self.powered.iter().any(|&p| !p)
            || self.imu_stuck
            || self.loss.iter().any(|&p| p > 0.0)
    }

    fn lossy(&self) -> bool {
        self.loss.iter().any(|&p| p > 0.0)
    }
}

/// A world-frame force on a body's centre of mass until a physics step.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Force {
    body: usize,
    force_n: [f64; 3],
    end_step: i64,
}

/// A linear ramp of a command field over control periods.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Ramp {
    field: usize,
    from: f64,
    to: f64,
    start: i64,
    end: i64,
}

/// The log of a run, one row per control period.
#[derive(Clone, Debug, Default)]
pub struct LogRows {
    /// Rows.
    pub n: usize,
    /// Time since reset, s.
    pub time_s: Vec<f64>,
    /// Truth, TRUTH_COLS per row.
    pub truth: Vec<f64>,
    /// Readings, READINGS per row.
    pub sensor: Vec<f64>,
    /// Freshness flags (0/1), DEVICES per row.
    pub fresh: Vec<f64>,
    /// Telemetry, the controller's telemetry_len per row.
    pub telemetry: Vec<f32>,
    /// Command in force, COMMAND_LEN per row.
    pub command: Vec<f64>,
    /// The controller's motor-frame torques, N·m.
    pub torque_cmd_nm: Vec<f64>,
    /// Motor-frame torques acting after latency and envelope, N·m.
    pub torque_applied_nm: Vec<f64>,
    /// Remote link codes (NaN without a remote).
    pub remote_link: Vec<f64>,
    /// The modelled parts' state (layout::PLANT_COLUMNS), PLANT_COLS per row; NaN where a
    /// model is off.
    pub plant: Vec<f64>,
}

impl LogRows {
    /// A log of `n` periods with `ntel` telemetry values each (what `Plant::run_into` fills).
    pub fn with_rows(n: usize, ntel: usize) -> LogRows {
        LogRows {
            n,
            time_s: vec![0.0; n],
            truth: vec![0.0; n * TRUTH_COLS],
            sensor: vec![0.0; n * READINGS],
            fresh: vec![0.0; n * DEVICES],
            telemetry: vec![0.0; n * ntel],
            command: vec![0.0; n * COMMAND_LEN],
            torque_cmd_nm: vec![0.0; n * MOTORS],
            torque_applied_nm: vec![0.0; n * MOTORS],
            remote_link: vec![f64::NAN; n],
            plant: vec![f64::NAN; n * PLANT_COLS],
        }
    }
}

fn row<T>(v: &mut [T], k: usize, width: usize) -> &mut [T] {
    v.get_mut(k * width..(k + 1) * width).unwrap_or(&mut [])
}

/// The emulated robot.
pub struct Plant {
    p: Physics,
    cfg: PlantConfig,
    period_s: f64,
    qadr: [usize; MOTORS],
    dadr: [usize; MOTORS],
    act: [usize; MOTORS],
    imu_adr: [usize; 3],
    truth: TruthIds,
    default_wheel_friction: [f64; 2],
    quantiser: Quantiser,
    codec: Option<CodecBus>,
    /// the firmware's IMU mounting correction (its calibration record), from the next reset
    imu_correction: ImuMounting,
    /// the firmware's stored gyro scale (`set_gyro_scale`)
    gyro_scale: GyroScale,
    // -- state since reset
    readings: Readings,
    imu: Imu,
    noise: Blocks,
    losses: Blocks,
    lost: [bool; FRAMES],
    /// Frames lost since reset: feedback (6 motors), commands (4 hips, 1 C620 frame).
    pub frames_lost: [u64; FRAMES],
    latency: LatencyLine,
    timed: TimedLine,
    current: [CurrentLoop; MOTORS],
    motors_ideal: bool,
    walks: Blocks,
    timing_draws: Blocks,
    joint_command_nm: [f64; MOTORS],
    joint_applied_nm: [f64; MOTORS],
    /// torque the motor makes before the gearbox's backlash (what its current tells)
    joint_motor_nm: [f64; MOTORS],
    motor_current_a: [f64; MOTORS],
    backlash: [Backlash; MOTORS],
    battery: Option<Battery>,
    windings: [Winding; MOTORS],
    can: CanSchedule,
    /// feedback frames of the last period that missed this tick (bus timing)
    late_feedback: [bool; MOTORS],
    control_jitter_s: f64,
    imu_jitter_s: f64,
    last_imu: Option<ImuSample>,
    /// Faults in force.
    pub faults: Faults,
    remote: Option<RemoteLink>,
    period: i64,
    step: i64,
    command: [f64; COMMAND_LEN],
    ramps: Vec<Ramp>,
    forces: Vec<Force>,
    patches: Vec<(f64, f64, f64)>,
}

impl Plant {
    /// The plant of the robot in `p`'s model, reset with `biases`.
    pub fn new(p: Physics, cfg: PlantConfig, biases: ImuBiases) -> Result<Plant, SilError> {
        if cfg.substeps == 0 {
            return Err(SilError::Value("substeps must be at least 1".into()));
        }
        let joint = |j: &str| p.id(mjtObj::mjOBJ_JOINT, j);
        let mut qadr = [0; MOTORS];
        let mut dadr = [0; MOTORS];
        let mut act = [0; MOTORS];
        for (m, name) in MOTOR_JOINTS.iter().enumerate() {
            let j = joint(name)?;
            qadr[m] = p.jnt_qposadr(j);
            dadr[m] = p.jnt_dofadr(j);
            act[m] = p.id(mjtObj::mjOBJ_ACTUATOR, name)?;
        }
        let mut imu_adr = [0; 3];
        for (i, (name, dim)) in [("imu_quat", 4), ("imu_gyro", 3), ("imu_acc", 3)].into_iter().enumerate() {
            let (adr, d) = p.sensor(p.id(mjtObj::mjOBJ_SENSOR, name)?);
            if d != dim {
                return Err(SilError::Model(format!(
                    "the model's sensor {name:?} has {d} values, the plant needs {dim}"
                )));
            }
            imu_adr[i] = adr;
        }
        let truth = TruthIds::new(&p)?;
        let default_wheel_friction = truth.wheel_geom.map(|g| p.geom_friction(g));
        let period_s = cfg.substeps as f64 * p.timestep_s();
        let mut plant = Plant {
            quantiser: Quantiser::new(cfg.wheel),
            codec: cfg.codec_bus.then(|| CodecBus::new(cfg.wheel, period_s)),
            readings: Readings { values: [0.0; READINGS], fresh: [true; DEVICES] },
            imu: Imu::new(biases, cfg.ahrs),
            imu_correction: ImuMounting::IDENTITY,
            gyro_scale: GyroScale::NONE,
            timed: TimedLine::default(),
            current: [CurrentLoop::default(); MOTORS],
            motors_ideal: !cfg.models.actuators_modelled(),
            walks: Blocks::default(),
            timing_draws: Blocks::default(),
            joint_motor_nm: [0.0; MOTORS],
            motor_current_a: [0.0; MOTORS],
            backlash: [Backlash::default(); MOTORS],
            battery: None,
            windings: [Winding::at(&CYBERGEAR, 25.0); MOTORS],
            can: CanSchedule::default(),
            late_feedback: [false; MOTORS],
            control_jitter_s: 0.0,
            imu_jitter_s: 0.0,
            last_imu: None,
            noise: Blocks::default(),
            losses: Blocks::default(),
            lost: [false; FRAMES],
            frames_lost: [0; FRAMES],
            latency: LatencyLine::new(cfg.latency_periods),
            joint_command_nm: [0.0; MOTORS],
            joint_applied_nm: [0.0; MOTORS],
            faults: Faults::default(),
            remote: cfg.remote.then(|| RemoteLink::new(period_s)),
            period: 0,
            step: 0,
            command: [0.0; COMMAND_LEN],
            ramps: vec![],
            forces: vec![],
            patches: vec![],
            p,
            cfg,
            period_s,
            qadr,
            dadr,
            act,
            imu_adr,
            truth,
            default_wheel_friction,
        };
        plant.reset(biases, [0.0; COMMAND_LEN]);
        Ok(plant)
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Each motor's torque–speed envelope (MOTOR_JOINTS order).
    pub fn envelopes(&self) -> &[Envelope; MOTORS] {
        &self.cfg.envelopes
    }

    /// Back to the state after power-up, at the physics state in force (the caller has
    /// reset mjData to a keyframe): actuator path and latency zero, new IMU biases, the
    /// AHRS settled at the true attitude, no faults, no disturbances, `command`.
    pub fn reset(&mut self, biases: ImuBiases, command: [f64; COMMAND_LEN]) {
        self.imu = Imu::with_model(biases, self.cfg.ahrs, self.cfg.models.imu)
            .with_correction(self.imu_correction)
            .with_gyro_scale(self.gyro_scale);
        let a = self.imu_adr[0];
        self.imu.settle(core::array::from_fn(|i| self.p.sensordata(a + i)), self.cfg.noisy);
        self.readings = Readings { values: [0.0; READINGS], fresh: [true; DEVICES] };
        self.readings.values[IMU_OFFSET] = 1.0;
        self.noise = Blocks::default();
        self.losses = Blocks::default();
        self.lost = [false; FRAMES];
        self.frames_lost = [0; FRAMES];
        self.latency = LatencyLine::new(self.cfg.latency_periods);
        self.timed = TimedLine::default();
        self.current = [CurrentLoop::default(); MOTORS];
        self.walks = Blocks::default();
        self.timing_draws = Blocks::default();
        self.joint_command_nm = [0.0; MOTORS];
        self.joint_applied_nm = [0.0; MOTORS];
        self.joint_motor_nm = [0.0; MOTORS];
        self.motor_current_a = [0.0; MOTORS];
        self.backlash = [Backlash::default(); MOTORS];
        self.battery = self.cfg.models.battery.map(Battery::new);
        self.windings = core::array::from_fn(|m| {
            self.cfg.models.thermal(m).map_or(Winding::at(&CYBERGEAR, 25.0), |(net, t)| Winding::at(net, t.start_c))
        });
        self.can = CanSchedule::new(self.cfg.models.timing.expected_stuffing, self.hip_divider());
        self.late_feedback = [false; MOTORS];
        self.control_jitter_s = 0.0;
        self.imu_jitter_s = 0.0;
        self.last_imu = None;
        self.faults = Faults::default();
        if let Some(c) = self.codec.as_mut() {
            c.reset();
        }
        if let Some(r) = self.remote.as_mut() {
            r.reset();
        }
        self.period = 0;
        self.step = 0;
        self.command = command;
        self.ramps.clear();
        self.forces.clear();
        self.patches.clear();
        for (side, &g) in self.truth.wheel_geom.iter().enumerate() {
            self.p.set_geom_friction(g, self.default_wheel_friction[side]);
        }
    }

    // -- inputs --------------------------------------------------------------------------
    /// Control periods since reset.
    pub fn period(&self) -> i64 {
        self.period
    }

    /// Physics steps since reset.
    pub fn physics_step(&self) -> i64 {
        self.step
    }

    /// The command in force (COMMAND_FIELDS order).
    pub fn command(&self) -> [f64; COMMAND_LEN] {
        self.command
    }

    /// Sets command field `field` now, or ramps it linearly over `ramp_periods` (> 0); a
    /// new set point replaces a ramp of the field in progress.
    pub fn set_command_field(&mut self, field: usize, value: f64, ramp_periods: i64) -> Result<(), SilError> {
        let Some(c) = self.command.get_mut(field) else {
            return Err(SilError::Value(format!("command field index {field} is outside 0..{COMMAND_LEN}")));
        };
        self.ramps.retain(|r| r.field != field);
        if ramp_periods > 0 {
            self.ramps.push(Ramp { field, from: *c, to: value, start: self.period, end: self.period + ramp_periods });
        } else {
            *c = value;
        }
        Ok(())
    }

    /// A world-frame force (N) on `body`'s centre of mass for `steps` physics steps from now.
    pub fn add_force(&mut self, body: usize, force_n: [f64; 3], steps: i64) -> Result<(), SilError> {
        let (_, nbody, _) = self.p.counts();
        if body >= nbody || !force_n.iter().all(|f| f.is_finite()) {
            return Err(SilError::Value(format!("bad force {force_n:?} on body {body} (the model has {nbody})")));
        }
        self.forces.push(Force { body, force_n, end_step: self.step + steps.max(1) });
        Ok(())
    }

    /// A band x0 ≤ x ≤ x1 (world) where the wheels grip with sliding friction `mu`,
    /// switched per control period by each wheel centre's x (the caller gives the wheel
    /// geoms contact priority so their friction governs).
    pub fn add_friction_patch(&mut self, x0_m: f64, x1_m: f64, mu: f64) -> Result<(), SilError> {
        if !(x1_m > x0_m && mu > 0.0) {
            return Err(SilError::Value(format!("bad friction patch [{x0_m}, {x1_m}] with friction {mu}")));
        }
        self.patches.push((x0_m, x1_m, mu));
        Ok(())
    }

    /// The remote's state (sent with the next frame) and whether its receiver is online;
    /// an error without a remote.
    pub fn remote_mut(&mut self) -> Result<&mut RemoteLink, SilError> {
        self.remote
            .as_mut()
            .ok_or_else(|| SilError::Value("this plant takes its command from set_command, not a remote".into()))
    }

    /// Sets what the remote sends.
    pub fn set_remote_state(&mut self, s: RemoteState) -> Result<(), SilError> {
        self.remote_mut()?.state = s;
        Ok(())
    }

    /// Powers a motor down (no torque, no frames) or up (executes the next command it gets).
    pub fn set_powered(&mut self, motor: usize, powered: bool) {
        if let Some(p) = self.faults.powered.get_mut(motor) {
            *p = powered;
            if !powered {
                self.joint_command_nm[motor] = 0.0;
            }
        }
        self.faults_changed();
    }

    /// Stops (or resumes) a device's feedback.
    pub fn set_offline(&mut self, device: usize, offline: bool) {
        if let Some(o) = self.faults.offline.get_mut(device) {
            *o = offline;
        }
        self.faults_changed();
    }

    /// The firmware's IMU mounting correction (the level calibration in its flash record),
    /// in force from the next `reset` (the firmware reads its record at power-up).
    pub fn set_imu_correction(&mut self, correction: ImuMounting) {
        self.imu_correction = correction;
    }

    /// the firmware's gyro scale correction (the turntable calibration in its
    /// flash record), in force from the next `reset`.
    pub fn set_gyro_scale(&mut self, scale: GyroScale) {
        self.gyro_scale = scale;
    }

    /// The IMU repeats its last reading while reporting fresh data.
    pub fn set_imu_stuck(&mut self, stuck: bool) {
        self.faults.imu_stuck = stuck;
        self.faults_changed();
    }

    /// Loses each frame (both directions) on CAN `bus` (1: wheels, 2: hips, None: both)
    /// with `probability`; frames on the other bus are not lost.
    pub fn set_can_loss(&mut self, probability: f64, bus: Option<u8>) -> Result<(), SilError> {
        if !(0.0..=1.0).contains(&probability) {
            return Err(SilError::Value(format!("loss probability must be in [0, 1], got {probability}")));
        }
        self.faults.loss =
            core::array::from_fn(|f| if bus.map_or(true, |b| FRAME_BUS[f] == b) { probability } else { 0.0 });
        self.faults_changed();
        Ok(())
    }

    fn faults_changed(&mut self) {
        if !self.faults.any() {
            self.readings.fresh = [true; DEVICES];
            self.lost = [false; FRAMES];
        }
    }

    // -- the loop ------------------------------------------------------------------------
    /// Runs `n` control periods around `controller`; returns their log.
    pub fn run(
        &mut self,
        n: usize,
        controller: &mut dyn PeriodController,
        random: &mut dyn Randomness,
    ) -> Result<LogRows, SilError> {
        let mut log = LogRows::with_rows(n, controller.telemetry_len());
        self.run_into(&mut log, controller, random)?;
        Ok(log)
    }

    /// `run` into a log the caller keeps: `log.n` periods, every row overwritten (a caller
    /// that steps one period at a time, the gym's batches, allocates nothing per period).
    /// A log of another telemetry width is resized first.
    pub fn run_into(
        &mut self,
        log: &mut LogRows,
        controller: &mut dyn PeriodController,
        random: &mut dyn Randomness,
    ) -> Result<(), SilError> {
        let (n, ntel) = (log.n, controller.telemetry_len());
        if log.telemetry.len() != n * ntel || log.time_s.len() != n {
            *log = LogRows::with_rows(n, ntel);
        }
        let mut torques = [0.0; MOTORS];
        for k in 0..n {
            self.p.step1();
            if !self.patches.is_empty() {
                self.update_patches();
            }
            if !self.ramps.is_empty() {
                self.advance_ramps();
            }
            if let Some(r) = self.remote.as_mut() {
                let (cmd, link) = r.period(self.period, self.period_s)?;
                self.command = command_values(&cmd);
                log.remote_link[k] = link_code(link);
            }
            self.read(random, controller.attitude_aid_m_s2())?;
            for (f, &fresh) in row(&mut log.fresh, k, DEVICES).iter_mut().zip(&self.readings.fresh) {
                *f = if fresh { 1.0 } else { 0.0 };
            }
            log.time_s[k] = self.period as f64 * self.period_s;
            let truth = row(&mut log.truth, k, TRUTH_COLS);
            self.truth.kinematics(&self.p, truth);
            row(&mut log.sensor, k, READINGS).copy_from_slice(&self.readings.values);
            controller.step(
                &self.readings,
                &self.command,
                self.period_s,
                &mut torques,
                row(&mut log.telemetry, k, ntel),
            )?;
            self.command_torques(&torques)?;
            row(&mut log.torque_cmd_nm, k, MOTORS).copy_from_slice(&torques);
            row(&mut log.command, k, COMMAND_LEN).copy_from_slice(&self.command);
            self.physics_step_inputs();
            for (m, a) in row(&mut log.torque_applied_nm, k, MOTORS).iter_mut().enumerate() {
                *a = self.joint_applied_nm[m] * MOTOR_SIGN[m]; // joint frame → motor frame
            }
            self.plant_row(row(&mut log.plant, k, PLANT_COLS));
            self.p.step2();
            self.truth.contacts(&self.p, row(&mut log.truth, k, TRUTH_COLS));
            self.step += 1;
            for _ in 1..self.cfg.substeps {
                self.physics_step_inputs();
                self.p.step();
                self.step += 1;
            }
            self.period += 1;
        }
        Ok(())
    }

    /// MuJoCo has flagged a bad qacc since the last reset (the run diverged).
    pub fn diverged(&self) -> bool {
        self.p.bad_qacc_warnings() > 0
    }

    fn physics_step_inputs(&mut self) {
        if !self.forces.is_empty() {
            self.apply_forces();
        }
        self.actuate();
    }

    fn update_patches(&mut self) {
        for (side, &g) in self.truth.wheel_geom.iter().enumerate() {
            let x = self.p.geom_xpos(g, 0);
            let mut mu = self.default_wheel_friction[side];
            for &(x0, x1, f) in &self.patches {
                if x0 <= x && x <= x1 {
                    mu = f;
                }
            }
            self.p.set_geom_friction(g, mu);
        }
    }

    fn advance_ramps(&mut self) {
        let period = self.period;
        let cmd = &mut self.command;
        self.ramps.retain(|r| {
            let frac = ((period - r.start) as f64 / (r.end - r.start) as f64).min(1.0);
            if let Some(c) = cmd.get_mut(r.field) {
                *c = r.from + frac * (r.to - r.from);
            }
            frac < 1.0
        });
    }

    /// Before a physics step: clear the forces' bodies, drop the expired, add the rest.
    fn apply_forces(&mut self) {
        for f in &self.forces {
            for i in 0..3 {
                self.p.set_xfrc_applied(f.body, i, 0.0);
            }
        }
        let step = self.step;
        self.forces.retain(|f| f.end_step > step);
        for f in &self.forces {
            for (i, v) in f.force_n.iter().enumerate() {
                let x = self.p.xfrc_applied(f.body, i);
                self.p.set_xfrc_applied(f.body, i, x + v);
            }
        }
    }

    /// The readings of this period (after mj_step1).
    /// `aid_m_s2`: the controller's known acceleration for the attitude filter.
    fn read(&mut self, random: &mut dyn Randomness, aid_m_s2: [f32; 3]) -> Result<(), SilError> {
        self.imu.tick(self.period_s);
        if self.cfg.models.timing.jittery() {
            let u = self.timing_draws.next(TIMING_COLS, || random.timing_block())?;
            (self.control_jitter_s, self.imu_jitter_s) = jitters_s(&self.cfg.models.timing, u);
        }
        let mut raw = [[0.0; MOTORS]; 3];
        for m in 0..MOTORS {
            raw[0][m] = MOTOR_SIGN[m] * self.p.qpos(self.qadr[m]) + MOTOR_ZERO_RAD[m];
            raw[1][m] = MOTOR_SIGN[m] * self.p.qvel(self.dadr[m]);
            raw[2][m] = MOTOR_SIGN[m] * self.joint_applied_nm[m];
        }
        if !self.motors_ideal {
            for (m, model) in self.cfg.models.motors.iter().enumerate() {
                // the encoder and the current sit on the motor side of the gearbox
                raw[0][m] += model.encoder_offset_rad + MOTOR_SIGN[m] * self.backlash[m].gap_rad;
                raw[2][m] = model.reading(MOTOR_SIGN[m] * self.joint_motor_nm[m]);
            }
        }
        let faulty = self.faults.any() || self.cfg.models.timing.can_timing;
        if !faulty && self.codec.is_none() {
            let fb = self.quantised(raw);
            for (q, r) in fb.iter().enumerate() {
                self.readings.values[q * MOTORS..(q + 1) * MOTORS].copy_from_slice(r);
            }
            return self.read_imu(random, aid_m_s2);
        }
        self.draw_losses(random)?;
        let received: [bool; MOTORS] =
            core::array::from_fn(|m| self.faults.powered[m] && !self.faults.offline[m] && !self.lost[m]);
        let mut held: [[f64; MOTORS]; 3] =
            core::array::from_fn(|q| core::array::from_fn(|m| self.readings.values[q * MOTORS + m]));
        let temperatures: [(f64, bool); MOTORS] = core::array::from_fn(|m| self.motor_temperature(m));
        if let Some(bus) = self.codec.as_mut() {
            let mut frames: [Option<CanFrame>; MOTORS] = Default::default();
            for m in 0..MOTORS {
                if received[m] {
                    let (temperature_c, hot) = temperatures[m];
                    frames[m] = Some(bus.feedback_frame(m, [raw[0][m], raw[1][m], raw[2][m]], temperature_c, hot)?);
                }
            }
            bus.receive(&frames, &mut held, [raw[0][4], raw[0][5]])?;
        } else {
            let fb = self.quantised(raw);
            for m in (0..MOTORS).filter(|&m| received[m]) {
                for q in 0..3 {
                    held[q][m] = fb[q][m];
                }
            }
        }
        for (q, r) in held.iter().enumerate() {
            self.readings.values[q * MOTORS..(q + 1) * MOTORS].copy_from_slice(r);
        }
        self.readings.fresh[..MOTORS].copy_from_slice(&received);
        let imu_live = !self.faults.offline[IMU_DEVICE];
        self.readings.fresh[IMU_DEVICE] = imu_live;
        if imu_live && !self.faults.imu_stuck {
            self.read_imu(random, aid_m_s2)?;
        }
        Ok(())
    }

    fn quantised(&self, raw: [[f64; MOTORS]; 3]) -> [[f64; MOTORS]; 3] {
        if !self.cfg.quantise {
            return raw;
        }
        core::array::from_fn(|q| core::array::from_fn(|m| self.quantiser.feedback[q][m].apply(raw[q][m])))
    }

    fn read_imu(&mut self, random: &mut dyn Randomness, aid_m_s2: [f32; 3]) -> Result<(), SilError> {
        let [qa, ga, aa] = self.imu_adr;
        let now = ImuSample {
            quat_wxyz: core::array::from_fn(|i| self.p.sensordata(qa + i)),
            gyro_rad_s: core::array::from_fn(|i| self.p.sensordata(ga + i)),
            accel_m_s2: core::array::from_fn(|i| self.p.sensordata(aa + i)),
        };
        let s = match self.last_imu.replace(now) {
            Some(before) if self.imu_jitter_s > 0.0 => sample_between(&before, &now, self.imu_jitter_s / self.period_s),
            _ => now,
        };
        let noise = if self.cfg.noisy { Some(self.noise.next(NOISE_COLS, || random.imu_noise_block())?) } else { None };
        let walk = if self.cfg.models.imu.bias_walk {
            Some(self.walks.next(WALK_COLS, || random.imu_walk_block())?)
        } else {
            None
        };
        // no attitude yet (the filter restarts after a gap): stale, as on the robot
        let Some((q, g, a)) = self.imu.read_with(s, noise, walk, aid_m_s2) else {
            self.readings.fresh[IMU_DEVICE] = false;
            return Ok(());
        };
        self.readings.fresh[IMU_DEVICE] = true;
        let imu = &mut self.readings.values[IMU_OFFSET..];
        imu[..4].copy_from_slice(&q);
        imu[4..7].copy_from_slice(&g);
        imu[7..10].copy_from_slice(&a);
        Ok(())
    }

    /// This period's lost frames (feedback now, commands at `command_torques`).
    fn draw_losses(&mut self, random: &mut dyn Randomness) -> Result<(), SilError> {
        if !self.faults.lossy() {
            self.lost = [false; FRAMES];
        } else {
            let u = self.losses.next(FRAMES, || random.loss_block())?;
            for f in 0..FRAMES {
                self.lost[f] = u.get(f).copied().unwrap_or(1.0) < self.faults.loss[f];
                self.frames_lost[f] += u64::from(self.lost[f]);
            }
        }
        // a feedback frame the loaded bus delivered after this tick is not read now
        for (l, &late) in self.lost.iter_mut().zip(&self.late_feedback) {
            *l |= late;
        }
        Ok(())
    }

    /// Motor `m`'s winding temperature, °C, and its over-temperature fault (with its
    /// thermal model; else 25 °C, no fault).
    fn motor_temperature(&self, m: usize) -> (f64, bool) {
        match (self.cfg.models.thermal(m), self.windings.get(m)) {
            (Some(_), Some(w)) => (w.winding_c, w.fault),
            _ => (25.0, false),
        }
    }

    /// The modelled parts' state for the log (layout::PLANT_COLUMNS).
    fn plant_row(&self, out: &mut [f64]) {
        let mut v = [f64::NAN; PLANT_COLS];
        if let Some(b) = &self.battery {
            v[0] = b.voltage_v;
            v[1] = b.current_a;
            v[2] = b.soc;
        }
        if !self.motors_ideal {
            v[3..3 + MOTORS].copy_from_slice(&self.motor_current_a);
        }
        if self.cfg.models.hip_thermal.is_some() {
            for m in 0..HIPS {
                let (t, hot) = self.motor_temperature(m);
                v[3 + MOTORS + m] = t;
                v[3 + MOTORS + HIPS + m] = if hot { 1.0 } else { 0.0 };
            }
        }
        if self.cfg.models.timing.can_timing {
            let load = self.can.load();
            v[3 + MOTORS + 2 * HIPS] = load[0];
            v[4 + MOTORS + 2 * HIPS] = load[1];
        }
        if self.cfg.models.wheel_thermal.is_some() {
            let wheels = MOTORS - HIPS;
            for w in 0..wheels {
                let (t, hot) = self.motor_temperature(HIPS + w);
                v[5 + MOTORS + 2 * HIPS + w] = t;
                v[5 + MOTORS + 2 * HIPS + wheels + w] = if hot { 1.0 } else { 0.0 };
            }
        }
        out.copy_from_slice(&v);
    }

    /// Each hip is commanded every this many periods on CAN2: the timing model's, else the
    /// firmware's schedule at this control rate (bus timing only).
    pub fn hip_divider(&self) -> u32 {
        let control_hz = (1.0 / self.period_s).round() as u32;
        self.cfg.models.timing.hip_divider.unwrap_or_else(|| firmware_hip_divider(control_hz))
    }

    /// Frames the bus dropped for want of time, since reset (bus::FRAMES order).
    pub fn frames_dropped(&self) -> [u64; FRAMES] {
        self.can.dropped
    }

    /// Measured load of (CAN1, CAN2) since reset, 0..1 (0 without bus timing).
    pub fn bus_load(&self) -> [f64; 2] {
        self.can.load()
    }

    /// The controller's motor-frame torques (N·m) → what the motors will apply after the
    /// bus, lost frames and the latency line.
    fn command_torques(&mut self, torques: &[f64; MOTORS]) -> Result<(), SilError> {
        let tau: [f64; MOTORS] = core::array::from_fn(|m| if torques[m].is_finite() { torques[m] } else { 0.0 });
        let tau = if let Some(bus) = self.codec.as_ref() {
            bus.send_commands(&tau)?
        } else if self.cfg.quantise {
            core::array::from_fn(|m| self.quantiser.command[m].apply(tau[m]))
        } else {
            tau
        };
        let mut joint: [f64; MOTORS] = core::array::from_fn(|m| MOTOR_SIGN[m] * tau[m]);
        let faulty = self.faults.any();
        if faulty {
            // a lost frame never arrives: NaN keeps the last received command
            let lost_cmd = [self.lost[6], self.lost[7], self.lost[8], self.lost[9], self.lost[10], self.lost[10]];
            for m in (0..MOTORS).filter(|&m| lost_cmd[m]) {
                joint[m] = f64::NAN;
            }
        }
        if self.cfg.models.timed() {
            self.send_timed(joint);
            return Ok(());
        }
        let delayed = self.latency.push(joint);
        self.joint_command_nm = if faulty || self.latency.periods() > 0 {
            in_force(delayed, &self.joint_command_nm, &self.faults.powered)
        } else {
            delayed
        };
        Ok(())
    }

    /// The joint torques in force, through each motor's current loop, envelope and torque
    /// constant, to ctrl.
    /// This period's joint commands onto the timed line: each motor's acts after the latency,
    /// the control jitter and (bus timing) the end of its frame on the bus; a frame the bus
    /// could not send never arrives.
    fn send_timed(&mut self, joint: [f64; MOTORS]) {
        let m = &self.cfg.models;
        let latency_s = m.latency_s.unwrap_or(self.cfg.latency_periods as f64 * self.period_s);
        let dt = self.p.timestep_s();
        if !m.timing.can_timing {
            self.timed.push_at(self.step + steps_after(latency_s + self.control_jitter_s, dt), joint);
            return;
        }
        let tick_s = self.period as f64 * self.period_s;
        let frames = self.can.period(tick_s, self.period_s, self.control_jitter_s);
        for motor in 0..MOTORS {
            // a hip off its turn gets no command and sends no reply
            let off_turn = motor < HIPS && !frames.hip_scheduled[motor];
            self.late_feedback[motor] = frames.dropped[motor] || off_turn;
            let f = motor.min(HIPS); // both wheels share the C620 frame
            if frames.dropped[MOTORS + f] || off_turn {
                continue;
            }
            let mut one = [f64::NAN; MOTORS];
            one[motor] = joint[motor];
            self.timed.push_at(self.step + steps_after(latency_s + frames.command_done_s[f], dt), one);
        }
    }

    fn actuate(&mut self) {
        if self.cfg.models.timed() {
            let (command, powered) = (&mut self.joint_command_nm, &self.faults.powered);
            self.timed.take_due(self.step, |arrived| *command = in_force(arrived, command, powered));
        }
        if !self.motors_ideal {
            return self.actuate_modelled();
        }
        for m in 0..MOTORS {
            let tau = self.joint_command_nm[m];
            let out = if self.cfg.envelope { self.cfg.envelopes[m].limit(tau, self.p.qvel(self.dadr[m])) } else { tau };
            self.joint_applied_nm[m] = out;
            self.p.set_ctrl(self.act[m], out);
        }
    }

    /// `actuate` with the motor models: the commanded torque is the current loop's set
    /// point; the envelope at the battery's voltage limits the current delivered (nothing
    /// once the motor is over temperature); the torque constant scales it; the gearbox's
    /// backlash passes it to the joint. Then the battery and the windings take the step's
    /// currents.
    fn actuate_modelled(&mut self) {
        let dt = self.p.timestep_s();
        let volts = self.battery.as_ref().map(|b| (b.voltage_v, b.voltage_scale()));
        let mut bus_a = 0.0;
        for m in 0..MOTORS {
            let model = self.cfg.models.motors[m];
            let k = self.cfg.models.constants[m];
            let shaped = self.current[m].step(self.joint_command_nm[m], model.current_tau_s, dt);
            let w = self.p.qvel(self.dadr[m]);
            let env = match volts {
                Some((_, scale)) => self.cfg.envelopes[m].at_voltage(scale),
                None => self.cfg.envelopes[m],
            };
            let mut limited = if self.cfg.envelope { env.limit(shaped, w) } else { shaped };
            if self.motor_temperature(m).1 {
                limited = 0.0; // the CyberGear's fault, the C620's over-temperature cut-off
            }
            let motor_nm = model.strength * limited;
            let out = self.backlash[m].step(motor_nm, model.backlash_rad, k.rotor_inertia_kgm2, dt);
            self.motor_current_a[m] =
                if k.torque_constant_nm_per_a > 0.0 { limited / k.torque_constant_nm_per_a } else { 0.0 };
            if let Some((v, _)) = volts {
                let kt = model.strength * k.torque_constant_nm_per_a;
                bus_a += bus_current_a(motor_nm, w + self.backlash[m].gap_speed_rad_s, kt, k.resistance_ohm, v);
            }
            self.joint_motor_nm[m] = motor_nm;
            self.joint_applied_nm[m] = out;
            self.p.set_ctrl(self.act[m], out);
        }
        if let Some(b) = self.battery.as_mut() {
            b.step(bus_a, dt);
        }
        for m in 0..MOTORS {
            if let Some((net, t)) = self.cfg.models.thermal(m) {
                self.windings[m].step(net, self.motor_current_a[m], t.ambient_c, dt);
            }
        }
    }
}

/// The IMU sample taken `age` (a fraction of the period) before `now`, between the one
/// before and `now`: linear in the rates, normalised linear in the attitude.
fn sample_between(before: &ImuSample, now: &ImuSample, age: f64) -> ImuSample {
    let a = age.clamp(0.0, 1.0);
    let mix = |x: f64, y: f64| y + (x - y) * a;
    let q: [f64; 4] = core::array::from_fn(|i| mix(before.quat_wxyz[i], now.quat_wxyz[i]));
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    ImuSample {
        quat_wxyz: if n > 0.0 { q.map(|v| v / n) } else { now.quat_wxyz },
        gyro_rad_s: core::array::from_fn(|i| mix(before.gyro_rad_s[i], now.gyro_rad_s[i])),
        accel_m_s2: core::array::from_fn(|i| mix(before.accel_m_s2[i], now.accel_m_s2[i])),
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values are what these tests check
mod tests {
    use super::*;

    #[test]
    fn a_late_imu_sample_lies_between_the_two_ticks() {
        let before =
            ImuSample { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0, 1.0, 0.0], accel_m_s2: [0.0, 0.0, 9.0] };
        let now =
            ImuSample { quat_wxyz: [0.0, 1.0, 0.0, 0.0], gyro_rad_s: [0.0, 3.0, 0.0], accel_m_s2: [0.0, 0.0, 10.0] };
        assert_eq!(sample_between(&before, &now, 0.0), now);
        let mid = sample_between(&before, &now, 0.25);
        assert!((mid.gyro_rad_s[1] - 2.5).abs() < 1e-12 && (mid.accel_m_s2[2] - 9.75).abs() < 1e-12);
        let n: f64 = mid.quat_wxyz.iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-12);
        assert_eq!(sample_between(&before, &now, 1.0).gyro_rad_s, before.gyro_rad_s);
    }
}
