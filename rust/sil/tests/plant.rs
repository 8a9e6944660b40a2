//! The plant with MuJoCo, without Python: the library of the `mujoco` package in .venv (or
//! $WHEELLEG_PYTHON), the shipped scene, the core controller balancing the robot.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::float_cmp,
    missing_docs
)]

use std::path::{Path, PathBuf};
use std::process::Command;

use wheelleg_core::controller::Controller;
use wheelleg_sil::actuator::{CurrentLoop, Envelope, MotorConstants, MotorModel};
use wheelleg_sil::battery::BatteryModel;
use wheelleg_sil::bus::WheelDrive;
use wheelleg_sil::imu::ImuBiases;
use wheelleg_sil::layout::{COMMAND_LEN, MOTORS, READINGS, TRUTH_COLUMNS};
use wheelleg_sil::layout::{HIPS, MOTOR_JOINTS, PLANT_COLS, PLANT_COLUMNS};
use wheelleg_sil::mujoco::{library_in, Mujoco, Physics};
use wheelleg_sil::mujoco_sys::mjtObj;
use wheelleg_sil::plant::ThermalStart;
use wheelleg_sil::plant::{PeriodController, Plant, PlantConfig, PlantModels, Randomness, Readings};
use wheelleg_sil::timing::TimingModel;
use wheelleg_sil::SilError;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn mujoco() -> Mujoco {
    let python = std::env::var_os("WHEELLEG_PYTHON").map_or_else(|| root().join(".venv/bin/python"), PathBuf::from);
    let out = Command::new(&python)
        .args(["-c", "import mujoco, os; print(os.path.dirname(mujoco.__file__))"])
        .output()
        .unwrap_or_else(|e| panic!("{}: {e} (run scripts/setup.sh)", python.display()));
    let dir = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    Mujoco::load(&library_in(&dir).unwrap()).unwrap()
}

/// No noise, no loss: the streams are never asked.
struct Silent;

impl Randomness for Silent {
    fn imu_noise_block(&mut self) -> Result<Vec<f64>, SilError> {
        Err(SilError::Random("no noise here".into()))
    }
    fn loss_block(&mut self) -> Result<Vec<f64>, SilError> {
        Err(SilError::Random("no loss here".into()))
    }
}

/// A motor's envelope from the parameter file (as wheelleg.motors.MotorSpec derives it).
fn envelope(params: &toml::Table, motor: &str) -> Envelope {
    let t = params["motor"][motor].as_table().unwrap();
    let f = |k: &str| t[k].as_float().unwrap();
    let no_load = f("no_load_speed_rad_s");
    Envelope {
        peak_torque_nm: f("peak_torque_nm"),
        speed_droop_nm_per_rad_s: f("rated_torque_nm") / (no_load - f("rated_speed_rad_s")),
        no_load_speed_rad_s: no_load,
    }
}

fn config() -> PlantConfig {
    let text = std::fs::read_to_string(root().join("models/params.toml")).unwrap();
    let params: toml::Table = text.parse().unwrap();
    let (hip, wheel) = (envelope(&params, "hip"), envelope(&params, "wheel"));
    use wheelleg_core::protocol::c620;
    PlantConfig {
        envelopes: [hip, hip, hip, hip, wheel, wheel],
        wheel: WheelDrive {
            torque_constant_nm_per_a: f64::from(c620::M3508_TORQUE_CONSTANT_NM_PER_A),
            max_current_a: f64::from(c620::CURRENT_MAX_A),
        },
        quantise: true,
        envelope: true,
        latency_periods: 1,
        codec_bus: false,
        ahrs: true,
        noisy: false,
        remote: false,
        substeps: 2,
        models: PlantModels::default(),
    }
}

fn plant(cfg: PlantConfig) -> Plant {
    let mut p = Physics::load_xml(mujoco(), &root().join("models/scene.xml")).unwrap();
    p.reset_keyframe("standing").unwrap();
    Plant::new(p, cfg, ImuBiases::default()).unwrap()
}

fn column(name: &str) -> usize {
    TRUTH_COLUMNS.iter().take_while(|c| c.0 != name).map(|c| c.1).sum()
}

#[test]
fn the_core_controller_balances_the_robot_in_the_rust_loop() {
    for codec_bus in [false, true] {
        let mut plant = plant(PlantConfig { codec_bus, ..config() });
        let mut cmd = [0.0; COMMAND_LEN];
        cmd[0] = 1.0; // enable
        cmd[4] = 0.18; // leg length, m (wheelleg.sim.COMMAND_FIELDS default)
        cmd[7] = 1.0;
        for (i, v) in cmd.iter().enumerate() {
            plant.set_command_field(i, *v, 0).unwrap();
        }
        let mut controller = Controller::default();
        let log = plant.run(1500, &mut controller, &mut Silent).unwrap();
        assert!(!plant.diverged());
        let pitch = column("truth_pitch_rad");
        let z = column("truth_pos_m") + 2;
        let last = &log.truth[(log.n - 1) * 30..log.n * 30];
        assert!(last[pitch].abs() < 0.05, "codec {codec_bus}: pitch {} rad after 3 s", last[pitch]);
        assert!(last[z] > 0.15, "codec {codec_bus}: base height {} m: fell", last[z]);
        assert!(log.fresh.iter().all(|&f| f == 1.0));
    }
}

#[test]
fn a_silent_motor_applies_nothing_and_a_lossy_bus_asks_the_loss_stream() {
    let mut plant = plant(config());
    plant.set_powered(5, false);
    plant.set_offline(5, true);
    let log = plant.run(20, &mut Controller::default(), &mut Silent).unwrap();
    assert!(log.torque_applied_nm.chunks(6).all(|r| r[5] == 0.0));
    assert!(log.fresh.chunks(7).all(|r| r[5] == 0.0 && r[4] == 1.0));
    plant.set_can_loss(0.5, Some(1)).unwrap();
    let err = plant.run(1, &mut Controller::default(), &mut Silent).map(|_| ()).unwrap_err();
    assert!(matches!(err, SilError::Random(_)), "{err}");
}

/// Zero torque until `at` (a period), then `torque_nm` on every motor.
struct StepTorque {
    at: usize,
    k: usize,
    torque_nm: f64,
}

impl PeriodController for StepTorque {
    fn telemetry_len(&self) -> usize {
        0
    }
    fn step(
        &mut self,
        _: &Readings,
        _: &[f64; COMMAND_LEN],
        _: f64,
        t: &mut [f64; MOTORS],
        _: &mut [f32],
    ) -> Result<(), SilError> {
        *t = [if self.k >= self.at { self.torque_nm } else { 0.0 }; MOTORS];
        self.k += 1;
        Ok(())
    }
}

fn open_loop(cfg: PlantConfig, periods: usize) -> wheelleg_sil::plant::LogRows {
    let mut p = plant(cfg);
    p.run(periods, &mut StepTorque { at: 3, k: 0, torque_nm: 1.0 }, &mut Silent).unwrap()
}

#[test]
fn latency_as_a_time_acts_at_the_physics_step_after_it_elapses() {
    let by_periods = open_loop(config(), 8);
    let one_period = PlantModels { latency_s: Some(0.002), ..PlantModels::default() };
    let by_steps = open_loop(PlantConfig { latency_periods: 0, models: one_period, ..config() }, 8);
    // 2 ms at 1 ms steps = one 2 ms period: the very same run
    assert_eq!(by_periods.truth, by_steps.truth);
    assert_eq!(by_periods.torque_applied_nm, by_steps.torque_applied_nm);
    // 3 ms: the step sent at period 3 (step 6) acts from step 9, the second substep of period 4
    let three = PlantModels { latency_s: Some(0.003), ..PlantModels::default() };
    let late = open_loop(PlantConfig { latency_periods: 0, models: three, ..config() }, 8);
    let applied = |l: &wheelleg_sil::plant::LogRows, k: usize| l.torque_applied_nm[k * MOTORS];
    // (a quantised zero command is the field's nearest step to zero, not 0.0)
    assert_eq!(applied(&late, 4), applied(&late, 2)); // logged: the first substep of the period
    assert_eq!(applied(&late, 5), applied(&by_periods, 4));
    assert!((applied(&by_periods, 4) - 1.0).abs() < 1e-3);
    assert_ne!(late.truth, by_periods.truth);
}

#[test]
fn the_current_loop_shapes_the_applied_torque_and_the_reading_is_an_estimate() {
    let (tau, gain, offset, zero) = (0.5e-3, 0.9, 0.05, 0.01);
    let motor = MotorModel {
        current_tau_s: tau,
        strength: 0.8,
        reading_gain: gain,
        reading_offset_nm: offset,
        encoder_offset_rad: zero,
        backlash_rad: 0.0,
    };
    let models = PlantModels { motors: [motor; MOTORS], ..PlantModels::default() };
    let ideal = PlantConfig { latency_periods: 0, quantise: false, ..config() };
    let base = open_loop(ideal.clone(), 6);
    let log = open_loop(PlantConfig { models, ..ideal }, 6);
    // the loop's first and second physics steps after the command (dt 1 ms)
    let mut l = CurrentLoop::default();
    let first = l.step(1.0, tau, 1e-3);
    let second = l.step(1.0, tau, 1e-3);
    let m = 0; // left_hip_a: motor frame = joint frame
    let applied = log.torque_applied_nm[3 * MOTORS + m];
    assert!((applied - 0.8 * first).abs() < 1e-12, "applied {applied}, not a delayed command");
    assert_eq!(base.torque_applied_nm[3 * MOTORS + m], 1.0);
    // the next period reads the torque of the last physics step, through gain and offset
    let reading = log.sensor[4 * READINGS + 2 * MOTORS + m];
    assert!((reading - (gain * 0.8 * second + offset)).abs() < 1e-12, "reading {reading}");
    // the encoder's zero error: at period 0 the state is the same
    let angle = |l: &wheelleg_sil::plant::LogRows| l.sensor[m];
    assert!((angle(&log) - angle(&base) - zero).abs() < 1e-15);
}

fn plant_col(l: &wheelleg_sil::plant::LogRows, k: usize, name: &str, i: usize) -> f64 {
    let c: usize = PLANT_COLUMNS.iter().take_while(|c| c.0 != name).map(|c| c.1).sum();
    l.plant[k * PLANT_COLS + c + i]
}

const HIP_CONSTANTS: MotorConstants =
    MotorConstants { torque_constant_nm_per_a: 0.87, resistance_ohm: 0.45, rotor_inertia_kgm2: 1.2e-3 };

#[test]
fn the_battery_sags_by_its_resistance_times_the_motors_summed_current() {
    let pack = BatteryModel { cells: 6.0, open_circuit_v: 24.0, resistance_ohm: 0.5, capacity_ah: 2.2, rated_v: 24.0 };
    let models = PlantModels { constants: [HIP_CONSTANTS; MOTORS], battery: Some(pack), ..PlantModels::default() };
    let log = open_loop(PlantConfig { latency_periods: 0, quantise: false, models, ..config() }, 20);
    let k = 10;
    let v = plant_col(&log, k, "battery_voltage_v", 0);
    let i = plant_col(&log, k, "battery_current_a", 0);
    // 1 N·m on six motors at 0.87 N·m/A: 6.9 A of phase current, copper loss and motion
    assert!((plant_col(&log, k, "motor_current_a", 0) - 1.0 / 0.87).abs() < 1e-9);
    assert!(i > 6.0 * (1.0f64 / 0.87).powi(2) * 0.45 / 24.0, "bus current {i}");
    assert!(v < 24.0 - 0.4 * i && v > 23.0, "bus at {v} V for {i} A");
    // at rest before the step: no current, no sag
    assert!((plant_col(&log, 1, "battery_voltage_v", 0) - 24.0).abs() < 1e-9);
}

#[test]
fn a_hot_hip_raises_its_over_temperature_fault_and_stops_driving() {
    let thermal = ThermalStart { start_c: 79.999, ambient_c: 25.0 };
    let models =
        PlantModels { constants: [HIP_CONSTANTS; MOTORS], hip_thermal: Some(thermal), ..PlantModels::default() };
    for codec_bus in [false, true] {
        let log = open_loop(
            PlantConfig { latency_periods: 0, quantise: false, codec_bus, models: models.clone(), ..config() },
            40,
        );
        let hot = (0..40).find(|&k| plant_col(&log, k, "hip_over_temperature", 0) == 1.0).expect("a fault");
        assert!(hot > 3, "the fault came at period {hot}, before the torque");
        assert!(plant_col(&log, hot, "hip_temperature_c", 0) >= 80.0);
        for k in hot + 1..40 {
            assert_eq!(log.torque_applied_nm[k * MOTORS], 0.0, "period {k}");
        }
        assert!((log.torque_applied_nm[(hot + 1) * MOTORS + HIPS] - 1.0).abs() < 1e-3);
        // the wheels drive on
    }
}

#[test]
fn a_hot_wheel_motor_reports_its_temperature_and_its_c620_cuts_the_current_at_the_limit() {
    let wheel = MotorConstants { torque_constant_nm_per_a: 0.3, resistance_ohm: 0.194, rotor_inertia_kgm2: 7e-4 };
    let mut constants = [HIP_CONSTANTS; MOTORS];
    constants[HIPS..].fill(wheel);
    let thermal = ThermalStart { start_c: 124.995, ambient_c: 25.0 };
    let models = PlantModels { constants, wheel_thermal: Some(thermal), ..PlantModels::default() };
    let log = open_loop(PlantConfig { latency_periods: 0, quantise: false, models, ..config() }, 40);
    let hot = (0..40).find(|&k| plant_col(&log, k, "wheel_over_temperature", 0) == 1.0).expect("a fault");
    assert!(hot > 3, "the fault came at period {hot}, before the torque");
    assert!(plant_col(&log, hot, "wheel_temperature_c", 0) >= 125.0);
    assert!(plant_col(&log, 2, "wheel_temperature_c", 1) < 125.0); // idle: no heating before the step
    for k in hot + 1..40 {
        assert_eq!(log.torque_applied_nm[k * MOTORS + HIPS], 0.0, "period {k}");
    }
    // the hips drive on, and have no thermal model here
    assert!((log.torque_applied_nm[(hot + 1) * MOTORS] - 1.0).abs() < 1e-3);
    assert!(plant_col(&log, hot, "hip_temperature_c", 0).is_nan());
}

/// How far the left hip_a turns, rad, in 0.1 s of a constant hip torque on the robot floating
/// without gravity (a scene of its own around the shipped robot), its hips' Coulomb friction
/// (MuJoCo's frictionloss, the `[robot] hip_friction_nm` variant) set before the first step.
fn hip_travel_rad(friction_nm: f64, torque_nm: f64) -> f64 {
    let dir = std::env::temp_dir().join(format!("wheelleg_friction_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let robot = root().join("models/wheelleg.xml");
    let scene = dir.join("floating.xml");
    let xml = format!(
        "<mujoco><include file=\"{}\"/><option gravity=\"0 0 0\"/></mujoco>",
        robot.canonicalize().unwrap().display()
    );
    std::fs::write(&scene, xml).unwrap();
    let mut p = Physics::load_xml(mujoco(), &scene).unwrap();
    std::fs::remove_file(&scene).ok();
    p.reset_keyframe("standing").unwrap();
    for hip in &MOTOR_JOINTS[..HIPS] {
        let dof = p.jnt_dofadr(p.id(mjtObj::mjOBJ_JOINT, hip).unwrap());
        p.set_dof_frictionloss(dof, friction_nm);
    }
    let cfg = PlantConfig { latency_periods: 0, quantise: false, envelope: false, ..config() };
    let mut plant = Plant::new(p, cfg, ImuBiases::default()).unwrap();
    let log = plant.run(50, &mut StepTorque { at: 0, k: 0, torque_nm }, &mut Silent).unwrap();
    log.sensor[49 * READINGS] - log.sensor[0]
}

#[test]
fn hip_coulomb_friction_breaks_away_only_above_its_torque() {
    let (friction, below, above) = (0.2, 0.1, 0.4);
    let stuck = hip_travel_rad(friction, below);
    let free = hip_travel_rad(0.0, below);
    let broke = hip_travel_rad(friction, above);
    let free_above = hip_travel_rad(0.0, above);
    println!("hip travel in 0.1 s: {stuck:.2e} rad (0.1 N·m, 0.2 N·m friction), {free:.3} (no friction), {broke:.3} (0.4 N·m), {free_above:.3} (0.4 N·m, no friction)");
    // below the break-away torque the joint holds (MuJoCo's frictionloss is a soft constraint: it
    // creeps, measured 4 % of the frictionless travel)
    assert!(free.abs() > 0.05, "frictionless: {free} rad");
    assert!(stuck.abs() < 0.1 * free.abs(), "held: {stuck} rad");
    // above it the joint turns under the excess torque: 0.2 of 0.4 N·m, about half the free travel
    let share = broke.abs() / free_above.abs();
    assert!((0.4..0.65).contains(&share), "broke away: {broke} rad, {share} of the free travel");
}

#[test]
fn hip_backlash_holds_the_first_torque_in_its_dead_band() {
    let play = 0.0087;
    let motor = MotorModel { backlash_rad: play, ..MotorModel::default() };
    let models = PlantModels { motors: [motor; MOTORS], constants: [HIP_CONSTANTS; MOTORS], ..PlantModels::default() };
    let cfg = PlantConfig { latency_periods: 0, quantise: false, models, ..config() };
    let log = open_loop(cfg, 8);
    let base = open_loop(PlantConfig { latency_periods: 0, quantise: false, ..config() }, 8);
    // half the play at 1 N·m on the 1.2e-3 kg·m² rotor: sqrt(play·J) = 3.2 ms of no torque
    assert_eq!(base.torque_applied_nm[3 * MOTORS], 1.0);
    assert_eq!(log.torque_applied_nm[3 * MOTORS], 0.0);
    assert_eq!(log.torque_applied_nm[4 * MOTORS], 0.0);
    assert!(log.torque_applied_nm[5 * MOTORS] > 0.0);
    // the motor-side encoder crossed the band while the joint waited: the reading runs
    // ahead of the late-driven joint by up to half the play
    let ahead = log.sensor[5 * READINGS] - base.sensor[5 * READINGS];
    assert!(ahead > 0.0 && ahead <= 0.5 * play + 1e-4, "{ahead}");
}

#[test]
fn the_loaded_can_bus_delays_commands_and_the_1_khz_schedule_fits() {
    let can =
        PlantModels { timing: TimingModel { can_timing: true, ..TimingModel::default() }, ..PlantModels::default() };
    // 500 Hz: everything fits; the last hip's frame ends 1.12 ms after the tick
    let log = open_loop(PlantConfig { models: can.clone(), ..config() }, 50);
    assert!(log.fresh.iter().all(|&f| f == 1.0));
    let load = [plant_col(&log, 49, "can_load", 0), plant_col(&log, 49, "can_load", 1)];
    assert!((load[0] - 0.3375).abs() < 0.01 && (load[1] - 0.64).abs() < 0.01, "{load:?}");
    let mut p = plant(PlantConfig { models: can.clone(), ..config() });
    p.run(50, &mut StepTorque { at: 3, k: 0, torque_nm: 1.0 }, &mut Silent).unwrap();
    assert_eq!(p.frames_dropped(), [0; wheelleg_sil::bus::FRAMES]);
    // the hip's command lands a step later than the latency alone: frame time + 2 ms > 2 steps
    let ideal = open_loop(config(), 8);
    let applied = |l: &wheelleg_sil::plant::LogRows, k: usize, m: usize| l.torque_applied_nm[k * MOTORS + m];
    assert!((applied(&ideal, 4, 0) - 1.0).abs() < 1e-3);
    assert!((applied(&log, 4, 0) - 1.0).abs() > 0.5, "logged at the first step: not yet there");
    assert!((applied(&log, 5, 0) - 1.0).abs() < 1e-3);
    // 1 kHz on the firmware's schedule: the hips take turns, each answers every other
    // period, nothing is dropped and CAN2 carries what it does at 500 Hz
    let devices = wheelleg_sil::layout::DEVICES;
    let fast = open_loop(PlantConfig { substeps: 1, models: can.clone(), ..config() }, 200);
    for k in 2..200 {
        let fresh = &fast.fresh[k * devices..(k + 1) * devices];
        assert_eq!(fresh[..4].iter().filter(|&&f| f == 1.0).count(), 2, "period {k}: {fresh:?}");
        assert!(fresh[4..].iter().all(|&f| f == 1.0), "period {k}: {fresh:?}");
    }
    assert!((plant_col(&fast, 199, "can_load", 1) - 0.64).abs() < 0.01);
    // each hip's command still arrives on its turn and holds between turns
    for k in 10..200 {
        assert!((0..4).all(|m| (applied(&fast, k, m) - 1.0).abs() < 1e-3), "period {k}");
    }
    // every hip every period (not the firmware's schedule): 128 % of CAN2, replies miss their tick
    let mut every = can;
    every.timing.hip_divider = Some(1);
    let fast = open_loop(PlantConfig { substeps: 1, models: every, ..config() }, 200);
    let stale = (0..200 * devices).filter(|&i| fast.fresh[i] == 0.0).count();
    assert!(stale > 100, "{stale} stale readings");
    assert!(plant_col(&fast, 199, "can_load", 1) > 0.95);
}

#[test]
fn a_missing_model_element_is_named() {
    let p = Physics::load_xml(mujoco(), &root().join("models/wheelleg.xml"));
    // the robot alone has every element; a bad file names itself
    assert!(p.is_ok());
    let bad = Physics::load_xml(mujoco(), Path::new("/nonexistent/scene.xml")).map(|_| ()).unwrap_err();
    assert!(bad.to_string().contains("/nonexistent/scene.xml"), "{bad}");
}

#[test]
fn a_version_mismatch_names_both_versions() {
    let e = SilError::Version { path: "libmujoco.so.3.3.0".into(), library: 3_003_000, headers: 4_000_001 };
    let msg = e.to_string();
    assert!(msg.contains("3.3.0") && msg.contains("4.0.1") && msg.contains("gen_mujoco_bindings"), "{msg}");
}
