//! `wheelleg._native.BatchStepper`: one control period of N robots in one call, for the
//! Gymnasium environments (python/wheelleg/gym). Each robot is a `wheelleg._native.Plant`
//! (the one plant of `wheelleg.sim.Simulation`, crate wheelleg-sil) with its numpy random
//! streams and, in the "residual" and "command" modes, its core controller. The GIL is
//! released while the robots step, shared by `threads` workers (the calling thread and a
//! persistent rayon pool; each robot kept on one worker from call to call, its rows written
//! there);
//! each robot's period is exactly `Plant::run(1, ..)` (`run_into` a log the stepper keeps),
//! so a batch gives the trajectories of the same robots stepped one by one. The observations
//! are written as one float32 array.

// Fixed-size rows (the layouts' lengths) indexed within their own lengths.
#![allow(clippy::indexing_slicing)]

use numpy::{IntoPyArray, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, PoisonError};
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
    /// the observation carries the telemetry (else none is written: ~1 % of a period)
    telemetry: bool,
}

impl PeriodController for ActionController<'_> {
    fn telemetry_len(&self) -> usize {
        if self.core.is_some() && self.telemetry {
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

    /// The core controller's known body acceleration feeds the attitude filter as on the
    /// robot (torque mode has no controller, so no aid).
    fn attitude_aid_m_s2(&self) -> [f32; 3] {
        self.core.as_deref().map_or([0.0; 3], Controller::attitude_aid_m_s2)
    }
}

/// One robot's share of a batch step: its periods run into its own log (kept by the
/// stepper, so nothing is allocated per period), then its rows of the call's outputs are
/// written on the same worker (its log still in cache, no serial pass after the batch).
struct Job<'a> {
    plant: &'a mut Plant,
    random: PyRandom,
    controller: ActionController<'a>,
    log: &'a mut LogRows,
    /// control periods to run in this call, the action held (0: the robot sits this call out)
    periods: usize,
    rows: RobotRows<'a>,
    out: Result<(), SilError>,
}

impl Job<'_> {
    fn run(&mut self) {
        if self.periods > 0 {
            self.out = self.plant.run_into(self.log, &mut self.controller, &mut self.random);
        }
        self.rows.write(self.log, self.periods, self.controller.telemetry);
        self.rows.period = self.plant.period();
        self.rows.diverged = self.plant.diverged();
    }
}

/// Runs the jobs on `threads` workers, each robot on the same worker call after call:
/// worker `w` owns the `w`-th contiguous share of the robots and runs them from the front; a
/// worker done with its own share takes the others' robots from their back (a descheduled
/// worker's share goes to the other, and only the last robots of a share ever move). Worker 0
/// is the calling thread (it starts at once and needs no waking at the end), the others the
/// pool's threads. A robot that stays on its worker finds its MuJoCo data and plant state in
/// that core's cache: handed out one at a time to whichever worker was free, the robots changed
/// cores from one call to the next and their physics cost ~14 % more per step on 2 threads
/// than on 1 (perf, 64 robots, frame_skip 10).
fn run_pinned(pool: Option<&rayon::ThreadPool>, threads: usize, jobs: &mut [Job<'_>]) {
    let per = jobs.len().div_ceil(threads.max(1)).max(1);
    let shares: Vec<Mutex<&mut [Job<'_>]>> = jobs.chunks_mut(per).map(Mutex::new).collect();
    let take = |share: &Mutex<&mut [Job<'_>]>, front: bool| -> bool {
        let job = {
            let mut left = share.lock().unwrap_or_else(PoisonError::into_inner);
            let rest = std::mem::take(&mut *left);
            let split = if front { rest.split_first_mut() } else { rest.split_last_mut() };
            split.map(|(job, rest)| {
                *left = rest;
                job
            })
        };
        job.map(Job::run).is_some()
    };
    let work = |me: usize| {
        if let Some(own) = shares.get(me) {
            while take(own, true) {}
        }
        for k in 1..shares.len() {
            if let Some(other) = shares.get((me + k) % shares.len()) {
                while take(other, false) {}
            }
        }
    };
    match pool {
        Some(pool) => pool.in_place_scope(|s| {
            s.spawn_broadcast(|_, ctx| work(ctx.index() + 1));
            work(0);
        }),
        None => work(0),
    }
}

/// The observation of one robot's period `k` as the gym defines it
/// (wheelleg.gym.observation_names): sensor, freshness, command in force, and the telemetry
/// if asked for, as float32. A non-finite element reads 0; returns whether all were finite.
fn write_observation(log: &LogRows, k: usize, telemetry: bool, out: &mut [f32]) -> bool {
    let ntel = if telemetry { log.telemetry.len() / log.n.max(1) } else { 0 };
    let tel = &log.telemetry[k * ntel..(k + 1) * ntel];
    let parts = log.sensor[k * READINGS..(k + 1) * READINGS]
        .iter()
        .chain(&log.fresh[k * DEVICES..(k + 1) * DEVICES])
        .chain(&log.command[k * COMMAND_LEN..(k + 1) * COMMAND_LEN])
        .map(|&v| v as f32)
        .chain(tel.iter().copied());
    let mut finite = true;
    for (o, v) in out.iter_mut().zip(parts) {
        finite &= v.is_finite();
        *o = if v.is_finite() { v } else { 0.0 };
    }
    finite
}

/// Whether every observation element of the log's periods before the last is finite (the
/// last one is checked as it is written).
fn earlier_periods_finite(log: &LogRows, telemetry: bool) -> bool {
    let before = log.n.saturating_sub(1);
    let ntel = if telemetry { log.telemetry.len() / log.n.max(1) } else { 0 };
    let mut f64s = log.sensor[..before * READINGS]
        .iter()
        .chain(&log.fresh[..before * DEVICES])
        .chain(&log.command[..before * COMMAND_LEN]);
    f64s.all(|v| (*v as f32).is_finite()) && log.telemetry[..before * ntel].iter().all(|v| v.is_finite())
}

/// Observation length: sensor, freshness, command, and the telemetry if asked for.
fn observation_len(telemetry: bool) -> usize {
    READINGS + DEVICES + COMMAND_LEN + if telemetry { Telemetry::LEN } else { 0 }
}

/// The outputs of a batch step: the observation of each robot's last period, and the
/// blocks of every period it ran, `periods` rows per robot (a robot that ran fewer repeats
/// its last row; one that ran none has zeros).
struct Rows {
    obs: Vec<f32>,
    command: Vec<f64>,
    truth: Vec<f64>,
    torque_cmd_nm: Vec<f64>,
    torque_applied_nm: Vec<f64>,
    time_s: Vec<f64>,
    /// rows per robot in the period blocks (the call's most periods)
    periods: usize,
}

/// One robot's rows of `Rows` (written by its job), and its flags.
struct RobotRows<'a> {
    obs: &'a mut [f32],
    command: &'a mut [f64],
    truth: &'a mut [f64],
    torque_cmd_nm: &'a mut [f64],
    torque_applied_nm: &'a mut [f64],
    time_s: &'a mut [f64],
    /// no element of its periods' observations was replaced
    finite: bool,
    /// periods since reset after this call
    period: i64,
    /// MuJoCo flagged a bad qacc since reset
    diverged: bool,
}

/// Copies a log's rows of `width` into `periods` rows of `out`, the last repeated.
fn fill(out: &mut [f64], rows: &[f64], n: usize, width: usize) {
    for (k, dst) in out.chunks_exact_mut(width.max(1)).enumerate() {
        let src = k.min(n.saturating_sub(1));
        if n > 0 {
            dst.copy_from_slice(&rows[src * width..(src + 1) * width]);
        }
    }
}

impl RobotRows<'_> {
    /// The rows of the `ran` periods in `log`.
    fn write(&mut self, log: &LogRows, ran: usize, telemetry: bool) {
        if ran > 0 {
            self.finite =
                write_observation(log, ran - 1, telemetry, self.obs) && earlier_periods_finite(log, telemetry);
        }
        fill(self.command, &log.command, ran, COMMAND_LEN);
        fill(self.truth, &log.truth, ran, TRUTH_COLS);
        fill(self.torque_cmd_nm, &log.torque_cmd_nm, ran, MOTORS);
        fill(self.torque_applied_nm, &log.torque_applied_nm, ran, MOTORS);
        fill(self.time_s, &log.time_s, ran, 1);
    }
}

impl Rows {
    /// Zeroed outputs for `n` robots of `periods` rows each (room for one row at least, so
    /// every robot has its rows to write; `into_dict` keeps `periods`).
    fn new(n: usize, periods: usize, telemetry: bool) -> Rows {
        let k = periods.max(1);
        Rows {
            obs: vec![0.0; n * observation_len(telemetry)],
            command: vec![0.0; n * k * COMMAND_LEN],
            truth: vec![0.0; n * k * TRUTH_COLS],
            torque_cmd_nm: vec![0.0; n * k * MOTORS],
            torque_applied_nm: vec![0.0; n * k * MOTORS],
            time_s: vec![0.0; n * k],
            periods,
        }
    }

    /// Each robot's rows, in order.
    fn per_robot(&mut self, telemetry: bool) -> impl Iterator<Item = RobotRows<'_>> {
        let k = self.periods.max(1);
        self.obs
            .chunks_exact_mut(observation_len(telemetry))
            .zip(self.command.chunks_exact_mut(k * COMMAND_LEN))
            .zip(self.truth.chunks_exact_mut(k * TRUTH_COLS))
            .zip(self.torque_cmd_nm.chunks_exact_mut(k * MOTORS))
            .zip(self.torque_applied_nm.chunks_exact_mut(k * MOTORS))
            .zip(self.time_s.chunks_exact_mut(k))
            .map(|(((((obs, command), truth), torque_cmd_nm), torque_applied_nm), time_s)| RobotRows {
                obs,
                command,
                truth,
                torque_cmd_nm,
                torque_applied_nm,
                time_s,
                finite: true,
                period: 0,
                diverged: false,
            })
    }

    /// The outputs as the dict `BatchStepper.step` returns, with each robot's flags.
    fn into_dict<'py>(mut self, py: Python<'py>, width: usize, flags: Flags) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let (n, k) = (flags.period.len(), self.periods);
        if k == 0 {
            for block in [
                &mut self.command,
                &mut self.truth,
                &mut self.torque_cmd_nm,
                &mut self.torque_applied_nm,
                &mut self.time_s,
            ] {
                block.clear();
            }
        }
        d.set_item("obs", self.obs.into_pyarray(py).reshape([n, width])?)?;
        d.set_item("finite", flags.finite.into_pyarray(py))?;
        d.set_item("command", self.command.into_pyarray(py).reshape([n, k, COMMAND_LEN])?)?;
        d.set_item("truth", self.truth.into_pyarray(py).reshape([n, k, TRUTH_COLS])?)?;
        d.set_item("torque_cmd_nm", self.torque_cmd_nm.into_pyarray(py).reshape([n, k, MOTORS])?)?;
        d.set_item("torque_applied_nm", self.torque_applied_nm.into_pyarray(py).reshape([n, k, MOTORS])?)?;
        d.set_item("time_s", self.time_s.into_pyarray(py).reshape([n, k])?)?;
        d.set_item("period", flags.period.into_pyarray(py))?;
        d.set_item("diverged", flags.diverged.into_pyarray(py))?;
        Ok(d)
    }
}

/// Each robot's flags after a batch step (see `RobotRows`).
#[derive(Default)]
struct Flags {
    finite: Vec<bool>,
    period: Vec<i64>,
    diverged: Vec<bool>,
}

/// Steps a batch of robots one control period per call on `threads` workers: the calling
/// thread and `threads - 1` persistent threads (a rayon pool made once), each robot on the
/// same worker from call to call unless another worker is free to take it (`run_pinned`);
/// each robot's period runs into a log kept here between calls.
#[pyclass(module = "wheelleg._native")]
pub struct BatchStepper {
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    logs: Vec<LogRows>,
}

#[pymethods]
impl BatchStepper {
    #[new]
    #[pyo3(signature = (threads=1))]
    fn new(threads: usize) -> PyResult<Self> {
        if threads == 0 {
            return Err(PyValueError::new_err("BatchStepper: threads must be at least 1, got 0"));
        }
        // the calling thread is the first worker: the pool has the others
        let pool = if threads > 1 {
            let built = rayon::ThreadPoolBuilder::new()
                .num_threads(threads - 1)
                .thread_name(|i| format!("wheelleg-gym-{i}"))
                .build()
                .map_err(|e| PyValueError::new_err(format!("BatchStepper: no pool of {threads} threads: {e}")))?;
            Some(built)
        } else {
            None
        };
        Ok(BatchStepper { pool, threads, logs: vec![] })
    }

    /// Worker threads.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// Width of an observation row (with or without the telemetry).
    #[staticmethod]
    fn observation_len(telemetry: bool) -> usize {
        observation_len(telemetry)
    }

    /// `periods[i]` control periods (default 1) of each robot, one robot's periods after the
    /// other's on a worker (its MuJoCo data stays in cache), its action held: `plants[i]`
    /// (wheelleg._native.Plant) with its random streams `randoms[i]` and, for
    /// "residual"/"command", its core controller `controllers[i]` (None in "torque" mode).
    /// `actions`: (N, 6) motor-frame N·m for "torque" and "residual", (N, 8) Command vectors
    /// for "command". A robot with 0 periods is not stepped. With K the most periods of any
    /// robot, returns obs (N, observation_len) float32 of each robot's last period (sensor,
    /// freshness, command in force, the controller's telemetry if `telemetry`; non-finite
    /// elements read 0), finite (N,) (no element of any of its periods' observations was
    /// replaced), the blocks of every period command, truth, torque_cmd_nm,
    /// torque_applied_nm (N, K, width) and time_s (N, K) (a robot that ran fewer than K
    /// repeats its last row), period (periods since reset after this call), diverged (MuJoCo
    /// flagged a bad qacc since reset), each (N,).
    #[pyo3(signature = (plants, randoms, controllers, actions, mode, telemetry=false, periods=None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        plants: Vec<Bound<'py, PyPlant>>,
        randoms: Vec<Bound<'py, PyAny>>,
        controllers: Vec<Option<Bound<'py, PyController>>>,
        actions: PyReadonlyArray2<'py, f64>,
        mode: &str,
        telemetry: bool,
        periods: Option<PyReadonlyArray1<'py, i64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mode = Mode::parse(mode)?;
        let n = plants.len();
        let a = actions.as_array();
        if randoms.len() != n || controllers.len() != n || a.nrows() != n || a.ncols() != mode.width() {
            return Err(PyValueError::new_err(format!(
                "BatchStepper.step: {n} plants need {n} randoms, {n} controllers and actions of shape ({n}, {}); got {}, {} and {:?}",
                mode.width(),
                randoms.len(),
                controllers.len(),
                a.shape()
            )));
        }
        let periods: Vec<usize> = match &periods {
            None => vec![1; n],
            Some(p) => p
                .as_array()
                .iter()
                .map(|&k| usize::try_from(k))
                .collect::<Result<_, _>>()
                .ok()
                .filter(|v: &Vec<usize>| v.len() == n)
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "BatchStepper.step: periods must be {n} counts >= 0, got {:?}",
                        p.as_array().to_vec()
                    ))
                })?,
        };
        if telemetry && mode == Mode::Torque {
            return Err(PyValueError::new_err(
                "BatchStepper.step: telemetry needs a controller (mode residual or command)",
            ));
        }
        let mut plant_refs = plants.iter().map(|p| p.try_borrow_mut()).collect::<Result<Vec<_>, _>>()?;
        let mut ctrl_refs = Vec::with_capacity(n);
        for c in &controllers {
            match (mode, c) {
                (Mode::Torque, _) => ctrl_refs.push(None),
                (_, Some(c)) => ctrl_refs.push(Some(c.try_borrow_mut()?)),
                (_, None) => {
                    return Err(PyValueError::new_err(format!(
                        "BatchStepper.step: mode {mode:?} needs a controller per robot"
                    )))
                }
            }
        }
        let ntel = if telemetry { Telemetry::LEN } else { 0 };
        self.logs.resize_with(n, || LogRows::with_rows(1, ntel));
        let mut rows = Rows::new(n, periods.iter().copied().max().unwrap_or(0), telemetry);
        let mut jobs = Vec::with_capacity(n);
        let robots =
            plant_refs.iter_mut().zip(ctrl_refs.iter_mut()).zip(self.logs.iter_mut()).zip(rows.per_robot(telemetry));
        for (i, (((p, c), log), robot_rows)) in robots.enumerate() {
            let k = periods[i];
            if k > 0 && log.n != k {
                *log = LogRows::with_rows(k, ntel);
            }
            let mut action = [0.0; COMMAND_LEN];
            for (j, v) in action.iter_mut().take(mode.width()).enumerate() {
                *v = a[[i, j]];
            }
            jobs.push(Job {
                plant: &mut p.inner,
                random: PyRandom::new(&randoms[i]),
                controller: ActionController { mode, core: c.as_mut().map(|c| &mut c.inner), action, telemetry },
                log,
                periods: k,
                rows: robot_rows,
                out: Ok(()),
            });
        }
        let pool = &self.pool;
        let threads = self.threads;
        py.allow_threads(|| run_pinned(pool.as_ref(), threads, &mut jobs));
        let mut flags = Flags::default();
        for job in &mut jobs {
            if let Err(e) = std::mem::replace(&mut job.out, Ok(())) {
                return Err(job.random.err.take().unwrap_or_else(|| to_py(e)));
            }
            flags.finite.push(job.rows.finite);
            flags.period.push(job.rows.period);
            flags.diverged.push(job.rows.diverged);
        }
        drop(jobs);
        rows.into_dict(py, observation_len(telemetry), flags)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<BatchStepper>()?;
    Ok(())
}
