//! `wheelleg._native.step_batch`: one control period of N robots in one call, for the
//! Gymnasium environments (python/wheelleg/gym). Each robot is a `wheelleg._native.Plant`
//! (the one plant of `wheelleg.sim.Simulation`, crate wheelleg-sil) with its numpy random
//! streams and, in the "residual" and "command" modes, its core controller. The GIL is
//! released while the robots step, spread over `threads` OS threads (std::thread::scope);
//! each robot's period is exactly `Plant::run(1, ..)`, so a batch gives the trajectories of
//! the same robots stepped one by one.

// Fixed-size rows (the layouts' lengths) indexed within their own lengths.
#![allow(clippy::indexing_slicing)]

use numpy::{IntoPyArray, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use wheelleg_core::controller::{Controller, Telemetry};
use wheelleg_sil::layout::{COMMAND_LEN, DEVICES, MOTORS, READINGS, TRUTH_COLS};
use wheelleg_sil::plant::{command_of, LogRows, PeriodController, Plant, Readings};
use wheelleg_sil::SilError;

use crate::controller::PyController;
use crate::plant::{to_py, PyPlant, PyRandom};

/// What the per-robot action row means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// The six motor-frame torques, N·m (no controller runs).
    Torque,
    /// The core controller's torques plus these six, N·m.
    Residual,
    /// A Command vector (COMMAND_FIELDS order) for the core controller, in place of the
    /// plant's command in force (which stays the task's target).
    Command,
}

impl Mode {
    fn parse(s: &str) -> PyResult<Mode> {
        match s {
            "torque" => Ok(Mode::Torque),
            "residual" => Ok(Mode::Residual),
            "command" => Ok(Mode::Command),
            _ => Err(PyValueError::new_err(format!("mode must be torque, residual or command, got {s:?}"))),
        }
    }

    fn width(self) -> usize {
        if self == Mode::Command {
            COMMAND_LEN
        } else {
            MOTORS
        }
    }
}

/// The period controller of one robot: the action, with or without the core controller.
struct ActionController<'a> {
    mode: Mode,
    core: Option<&'a mut Controller>,
    action: [f64; COMMAND_LEN],
}

impl PeriodController for ActionController<'_> {
    fn telemetry_len(&self) -> usize {
        if self.core.is_some() {
            Telemetry::LEN
        } else {
            0
        }
    }

    fn step(
        &mut self,
        r: &Readings,
        command: &[f64; COMMAND_LEN],
        dt_s: f64,
        torques: &mut [f64; MOTORS],
        telemetry: &mut [f32],
    ) -> Result<(), SilError> {
        let Some(core) = self.core.as_deref_mut() else {
            torques.copy_from_slice(&self.action[..MOTORS]);
            return Ok(());
        };
        let cmd = if self.mode == Mode::Command { command_of(&self.action) } else { command_of(command) };
        let (act, tel) = core.step(&r.frame(), &cmd, dt_s as f32);
        for (m, t) in torques.iter_mut().enumerate() {
            let residual = if self.mode == Mode::Residual { self.action[m] } else { 0.0 };
            *t = f64::from(act.torque_nm[m]) + residual;
        }
        if telemetry.len() == Telemetry::LEN {
            tel.write_to(telemetry);
        }
        Ok(())
    }
}

/// One robot's share of a batch step.
struct Job<'a> {
    plant: &'a mut Plant,
    random: PyRandom,
    controller: ActionController<'a>,
    out: Result<LogRows, SilError>,
}

impl Job<'_> {
    fn run(&mut self) {
        self.out = self.plant.run(1, &mut self.controller, &mut self.random);
    }
}

/// Steps every job once, on up to `threads` threads (the calling one included).
fn run_all(jobs: &mut [Job<'_>], threads: usize) {
    let per = jobs.len().div_ceil(threads.max(1)).max(1);
    std::thread::scope(|s| {
        let mut chunks = jobs.chunks_mut(per);
        let first = chunks.next();
        for chunk in chunks {
            s.spawn(move || chunk.iter_mut().for_each(Job::run));
        }
        if let Some(chunk) = first {
            chunk.iter_mut().for_each(Job::run);
        }
    });
}

/// The outputs of a batch step, one row per robot.
#[derive(Default)]
struct Rows {
    sensor: Vec<f64>,
    fresh: Vec<f64>,
    command: Vec<f64>,
    telemetry: Vec<f32>,
    truth: Vec<f64>,
    torque_cmd_nm: Vec<f64>,
    torque_applied_nm: Vec<f64>,
    time_s: Vec<f64>,
    period: Vec<i64>,
    diverged: Vec<bool>,
}

impl Rows {
    fn push(&mut self, log: &LogRows, plant: &Plant) {
        self.period.push(plant.period());
        self.diverged.push(plant.diverged());
        self.sensor.extend_from_slice(&log.sensor);
        self.fresh.extend_from_slice(&log.fresh);
        self.command.extend_from_slice(&log.command);
        let mut tel = [0.0; Telemetry::LEN];
        let n = log.telemetry.len().min(Telemetry::LEN);
        tel[..n].copy_from_slice(&log.telemetry[..n]);
        self.telemetry.extend_from_slice(&tel);
        self.truth.extend_from_slice(&log.truth);
        self.torque_cmd_nm.extend_from_slice(&log.torque_cmd_nm);
        self.torque_applied_nm.extend_from_slice(&log.torque_applied_nm);
        self.time_s.extend_from_slice(&log.time_s);
    }

    fn into_dict(self, py: Python<'_>, n: usize) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("sensor", self.sensor.into_pyarray(py).reshape([n, READINGS])?)?;
        d.set_item("sensor_fresh", self.fresh.into_pyarray(py).reshape([n, DEVICES])?)?;
        d.set_item("command", self.command.into_pyarray(py).reshape([n, COMMAND_LEN])?)?;
        d.set_item("telemetry", self.telemetry.into_pyarray(py).reshape([n, Telemetry::LEN])?)?;
        d.set_item("truth", self.truth.into_pyarray(py).reshape([n, TRUTH_COLS])?)?;
        d.set_item("torque_cmd_nm", self.torque_cmd_nm.into_pyarray(py).reshape([n, MOTORS])?)?;
        d.set_item("torque_applied_nm", self.torque_applied_nm.into_pyarray(py).reshape([n, MOTORS])?)?;
        d.set_item("time_s", self.time_s.into_pyarray(py))?;
        d.set_item("period", self.period.into_pyarray(py))?;
        d.set_item("diverged", self.diverged.into_pyarray(py))?;
        Ok(d)
    }
}

/// One control period of each robot: `plants[i]` (wheelleg._native.Plant) with its random
/// streams `randoms[i]` and, for "residual"/"command", its core controller
/// `controllers[i]` (None in "torque" mode). `actions`: (N, 6) motor-frame N·m for
/// "torque" and "residual", (N, 8) Command vectors for "command". Returns the period's
/// rows by group (sensor, sensor_fresh, command in force, telemetry (zeros without a
/// controller), truth, torque_cmd_nm, torque_applied_nm, time_s, period (periods since reset after
/// this one), diverged (MuJoCo flagged a bad qacc since reset)), each (N, width) or (N,).
#[pyfunction]
#[pyo3(signature = (plants, randoms, controllers, actions, mode, threads=1))]
fn step_batch<'py>(
    py: Python<'py>,
    plants: Vec<Bound<'py, PyPlant>>,
    randoms: Vec<Bound<'py, PyAny>>,
    controllers: Vec<Option<Bound<'py, PyController>>>,
    actions: PyReadonlyArray2<'py, f64>,
    mode: &str,
    threads: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let mode = Mode::parse(mode)?;
    let n = plants.len();
    let a = actions.as_array();
    if randoms.len() != n || controllers.len() != n || a.nrows() != n || a.ncols() != mode.width() {
        return Err(PyValueError::new_err(format!(
            "step_batch: {n} plants need {n} randoms, {n} controllers and actions of shape ({n}, {}); got {}, {} and {:?}",
            mode.width(),
            randoms.len(),
            controllers.len(),
            a.shape()
        )));
    }
    let mut plant_refs = plants.iter().map(|p| p.try_borrow_mut()).collect::<Result<Vec<_>, _>>()?;
    let mut ctrl_refs = Vec::with_capacity(n);
    for c in &controllers {
        match (mode, c) {
            (Mode::Torque, _) => ctrl_refs.push(None),
            (_, Some(c)) => ctrl_refs.push(Some(c.try_borrow_mut()?)),
            (_, None) => {
                return Err(PyValueError::new_err(format!("step_batch: mode {mode:?} needs a controller per robot")))
            }
        }
    }
    let mut jobs = Vec::with_capacity(n);
    for (i, (p, c)) in plant_refs.iter_mut().zip(ctrl_refs.iter_mut()).enumerate() {
        let mut action = [0.0; COMMAND_LEN];
        for (j, v) in action.iter_mut().take(mode.width()).enumerate() {
            *v = a[[i, j]];
        }
        jobs.push(Job {
            plant: &mut p.inner,
            random: PyRandom::new(&randoms[i]),
            controller: ActionController { mode, core: c.as_mut().map(|c| &mut c.inner), action },
            out: Ok(LogRows::default()),
        });
    }
    py.allow_threads(|| run_all(&mut jobs, threads));
    let mut rows = Rows::default();
    for job in &mut jobs {
        match std::mem::replace(&mut job.out, Ok(LogRows::default())) {
            Ok(log) => rows.push(&log, job.plant),
            Err(e) => {
                return Err(job.random.err.take().unwrap_or_else(|| to_py(e)));
            }
        }
    }
    rows.into_dict(py, n)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(step_batch, m)?)?;
    Ok(())
}
