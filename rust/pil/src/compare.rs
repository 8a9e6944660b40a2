//! Host side of the PIL: the same recording through the host build of the
//! controller, compared value by value with the target's output.
//!
//! Pass criterion: for every step, every torque and telemetry value,
//! `|target − host| ≤ 1e-5 · max(|target|, |host|)`, or both below 1e-6 in
//! magnitude (relative error is meaningless at zero), or bit-identical
//! (NaN included). Any missing step or a missing `DONE` line fails.
//!
//! Instructions per step (SysTick ticks × instructions per tick under
//! `-icount`, deterministic) are reported per mode, per jump phase and in
//! flight, from the host's telemetry of the same step. It fails when any step
//! costs more than [`STEP_BUDGET_INSTRUCTIONS`] or when the recording never
//! reaches one of those rows.

use crate::frames::{self, OUTPUTS};
use std::process::ExitCode;
use wheelleg_core::controller::{ChassisTelemetry, Controller, JumpState, Mode};

/// Worst case allowed for one `Controller::step` (instructions): a 1 kHz
/// loop at 168 MHz leaves 168 000 cycles per period for CAN, DBUS and the IMU too.
pub const STEP_BUDGET_INSTRUCTIONS: f64 = 25_000.0;

/// Instruction counts of the steps in one row of the report.
#[derive(Default)]
struct Row {
    n: u64,
    sum: f64,
    max: f64,
    max_step: usize,
}

impl Row {
    fn add(&mut self, step: usize, instructions: f64) {
        self.n += 1;
        self.sum += instructions;
        if instructions > self.max {
            self.max = instructions;
            self.max_step = step;
        }
    }
}

/// Output index of a chassis telemetry field (after the six torques).
fn chassis_index(name: &str) -> usize {
    6 + ChassisTelemetry::NAMES.iter().position(|n| *n == name).unwrap_or(0)
}

/// The report's rows a step belongs to: its mode, its jump phase (not Idle),
/// "airborne" while both wheels are off the ground.
fn rows_of(outputs: &[f32; OUTPUTS]) -> Vec<String> {
    let at = |name: &str| outputs.get(chassis_index(name)).copied().unwrap_or(f32::NAN);
    let mut rows = Vec::new();
    if let Some(m) = Mode::ALL.iter().find(|m| f32::from(m.code()) == at("mode")) {
        rows.push(format!("mode {}", m.name()));
    }
    if let Some(j) = JumpState::ALL.iter().find(|j| f32::from(j.code()) == at("jump_state")) {
        if *j != JumpState::Idle {
            rows.push(format!("jump {}", j.name()));
        }
    }
    if at("airborne") > 0.5 {
        rows.push("airborne".to_string());
    }
    rows
}

/// Every row the recording must reach.
fn required_rows() -> Vec<String> {
    let modes = Mode::ALL.iter().map(|m| format!("mode {}", m.name()));
    let jumps = JumpState::ALL.iter().filter(|j| **j != JumpState::Idle).map(|j| format!("jump {}", j.name()));
    modes.chain(jumps).chain(["airborne".to_string()]).collect()
}

const REL_TOL: f32 = 1e-5;
const ZERO_FLOOR: f32 = 1e-6;

struct Target {
    codec_ok: bool,
    /// (name, ticks, calls) of the math benchmarks.
    benches: Vec<(String, u64, u64)>,
    cal: Option<(u64, u64)>,
    steps: Vec<(u64, Vec<u32>)>,
    done: Option<usize>,
}

fn parse(text: &str) -> Result<Target, String> {
    let mut t = Target { codec_ok: false, benches: Vec::new(), cal: None, steps: Vec::new(), done: None };
    for (i, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        let num = |s: Option<&str>| -> Result<u64, String> {
            s.and_then(|s| s.parse().ok()).ok_or_else(|| format!("line {}: bad number in {line:?}", i + 1))
        };
        match w.next() {
            Some("CODEC") => t.codec_ok = num(w.next())? == 1,
            Some("CAL") => t.cal = Some((num(w.next())?, num(w.next())?)),
            Some("S") => {
                let step = num(w.next())?;
                if step as usize != t.steps.len() {
                    return Err(format!("line {}: step {step} out of order", i + 1));
                }
                let ticks = num(w.next())?;
                let vals = w
                    .map(|h| u32::from_str_radix(h, 16).map_err(|_| format!("line {}: bad hex {h:?}", i + 1)))
                    .collect::<Result<Vec<_>, _>>()?;
                if vals.len() != OUTPUTS {
                    return Err(format!("line {}: {} values, expected {OUTPUTS}", i + 1, vals.len()));
                }
                t.steps.push((ticks, vals));
            }
            Some("DONE") => t.done = Some(num(w.next())? as usize),
            Some("BENCH") => {
                let name = w.next().unwrap_or("?").to_string();
                t.benches.push((name, num(w.next())?, num(w.next())?));
            }
            _ => {} // QEMU / other chatter
        }
    }
    Ok(t)
}

pub fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: wheelleg-pil <qemu output file>");
        return ExitCode::from(2);
    };
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("FAIL: cannot read {path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let target = match parse(&text) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("FAIL: {e}");
            return ExitCode::FAILURE;
        }
    };
    let records: Vec<_> = match frames::records(frames::RECORDING) {
        Ok(r) => r.collect(),
        Err(e) => {
            eprintln!("FAIL: recording: {e:?}");
            return ExitCode::FAILURE;
        }
    };
    let mut failures = Vec::new();
    if !target.codec_ok {
        failures.push("target codec smoke check failed or missing".to_string());
    }
    if target.done != Some(records.len()) || target.steps.len() != records.len() {
        failures.push(format!(
            "target ran {} of {} steps (DONE: {:?})",
            target.steps.len(),
            records.len(),
            target.done
        ));
    }

    let mut controller = Controller::default();
    let (mut max_rel, mut max_abs, mut exact, mut total) = (0.0f32, 0.0f32, 0usize, 0usize);
    let mut worst = (0usize, 0usize);
    let per_tick = match target.cal {
        Some((instructions, ticks)) if ticks > 0 => instructions as f64 / ticks as f64,
        _ => {
            failures.push("target calibration line (CAL) missing".to_string());
            0.0
        }
    };
    let mut rows: Vec<(String, Row)> = required_rows().into_iter().map(|r| (r, Row::default())).collect();
    for (k, (r, (ticks, got))) in records.iter().zip(&target.steps).enumerate() {
        frames::begin(&mut controller, r);
        let want = frames::step(&mut controller, r);
        for name in rows_of(&want) {
            if let Some((_, row)) = rows.iter_mut().find(|(n, _)| *n == name) {
                row.add(k, *ticks as f64 * per_tick);
            }
        }
        for (j, (&w, &g)) in want.iter().zip(got).enumerate() {
            total += 1;
            let g = f32::from_bits(g);
            if w.to_bits() == g.to_bits() {
                exact += 1;
                continue;
            }
            let d = (w - g).abs();
            let scale = w.abs().max(g.abs());
            max_abs = max_abs.max(d);
            if !d.is_finite() {
                failures.push(format!("step {k} output {j}: host {w} target {g}"));
                continue;
            }
            if scale < ZERO_FLOOR {
                continue;
            }
            let rel = d / scale;
            if rel > max_rel {
                max_rel = rel;
                worst = (k, j);
            }
            if rel > REL_TOL && failures.len() < 20 {
                failures.push(format!("step {k} output {j}: host {w:e} target {g:e} (rel {rel:e})"));
            }
        }
    }
    println!(
        "PIL: {} steps x {OUTPUTS} outputs compared ({total} values), {exact} bit-identical, max relative difference {max_rel:e} (step {}, output {}), max absolute {max_abs:e}",
        target.steps.len().min(records.len()),
        worst.0,
        worst.1
    );
    if let Some((instructions, ticks)) = target.cal {
        let ticks_all: u64 = target.steps.iter().map(|s| s.0).sum();
        let (k_max, ticks_max) = target.steps.iter().map(|s| s.0).enumerate().max_by_key(|s| s.1).unwrap_or((0, 0));
        let n = target.steps.len().max(1) as u64;
        let max = ticks_max as f64 * per_tick;
        println!(
            "PIL: SysTick {ticks} ticks per {instructions} instructions (-icount): Controller::step ~{:.0} instructions mean, ~{max:.0} max (step {k_max})",
            ticks_all as f64 / n as f64 * per_tick,
        );
        if max > STEP_BUDGET_INSTRUCTIONS {
            failures.push(format!("step {k_max}: ~{max:.0} instructions, budget {STEP_BUDGET_INSTRUCTIONS:.0}"));
        }
    }
    if let Some(&(_, loop_ticks, _)) = target.benches.first() {
        let per_call = |ticks: u64, calls: u64| (ticks as f64 - loop_ticks as f64) * per_tick / calls.max(1) as f64;
        let cost: Vec<String> =
            target.benches.iter().skip(1).map(|(n, t, c)| format!("{n} ~{:.0}", per_call(*t, *c))).collect();
        println!("PIL: instructions per call on the M4F (loop subtracted): {}", cost.join(", "));
    }
    println!("PIL: instructions per Controller::step by mode, jump phase and flight (budget {STEP_BUDGET_INSTRUCTIONS:.0} max):");
    for (name, row) in &rows {
        if row.n == 0 {
            failures.push(format!("the recording never reaches {name}"));
            continue;
        }
        println!(
            "PIL:   {name:<16} {:>5} steps  ~{:>6.0} mean  ~{:>6.0} max (step {})",
            row.n,
            row.sum / row.n as f64,
            row.max,
            row.max_step
        );
    }
    if failures.is_empty() {
        println!("PIL: PASS");
        ExitCode::SUCCESS
    } else {
        for f in &failures {
            eprintln!("FAIL: {f}");
        }
        ExitCode::FAILURE
    }
}
