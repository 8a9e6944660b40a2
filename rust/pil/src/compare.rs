//! Host side of the PIL: the same recording through the host build of the
//! controller, compared value by value with the target's output.
//!
//! Pass criterion: for every step, every torque and telemetry value,
//! `|target − host| ≤ 1e-5 · max(|target|, |host|)`, or both below 1e-6 in
//! magnitude (relative error is meaningless at zero), or bit-identical
//! (NaN included). Any missing step or a missing `DONE` line fails.

use crate::frames::{self, OUTPUTS};
use std::process::ExitCode;
use wheelleg_core::controller::Controller;

const REL_TOL: f32 = 1e-5;
const ZERO_FLOOR: f32 = 1e-6;

struct Target {
    codec_ok: bool,
    cal: Option<(u64, u64)>,
    steps: Vec<(u64, Vec<u32>)>,
    done: Option<usize>,
}

fn parse(text: &str) -> Result<Target, String> {
    let mut t = Target { codec_ok: false, cal: None, steps: Vec::new(), done: None };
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
    for (k, (r, (_, got))) in records.iter().zip(&target.steps).enumerate() {
        let want = frames::step(&mut controller, r);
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
        let ticks_max = target.steps.iter().map(|s| s.0).max().unwrap_or(0);
        let n = target.steps.len().max(1) as u64;
        if ticks > 0 {
            let per_tick = instructions as f64 / ticks as f64;
            println!(
                "PIL: SysTick {ticks} ticks per {instructions} instructions (-icount): Controller::step ~{:.0} instructions mean, ~{:.0} max",
                ticks_all as f64 / n as f64 * per_tick,
                ticks_max as f64 * per_tick
            );
        }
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
