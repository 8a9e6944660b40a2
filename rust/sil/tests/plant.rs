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
use wheelleg_sil::actuator::Envelope;
use wheelleg_sil::bus::WheelDrive;
use wheelleg_sil::imu::ImuBiases;
use wheelleg_sil::layout::{COMMAND_LEN, TRUTH_COLUMNS};
use wheelleg_sil::mujoco::{library_in, Mujoco, Physics};
use wheelleg_sil::plant::{Plant, PlantConfig, Randomness};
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
