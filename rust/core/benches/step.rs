//! Criterion benchmarks of the core's hot paths, each beside a baseline of
//! the same run: `Controller::step` against copying its inputs, and
//! `FiveBar::forward` + `jacobian` against `forward` alone.
//!
//! Run: `cargo bench -p wheelleg-core --bench step` (`wheelleg bench --cargo`
//! runs it and reports the ratios).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use core::hint::black_box;
use criterion::{criterion_group, criterion_main, Criterion};
use wheelleg_core::controller::{ImuReading, MotorFeedback};
use wheelleg_core::{Command, Controller, FiveBar, SensorFrame};

/// A balancing robot's readings: legs at L0 ≈ 0.18 m, level body (motor
/// frames of docs/conventions.md: right motors mirrored, zero offsets ±0.3).
fn standing_frame() -> SensorFrame {
    let (qa, qe) = (0.389_f32, 0.389_f32);
    let motor = |angle_rad: f32| MotorFeedback { angle_rad, velocity_rad_s: 0.01, torque_nm: 0.5 };
    SensorFrame {
        motors: [motor(qa), motor(qe), motor(-qa + 0.3), motor(-qe - 0.3), motor(0.0), motor(0.0)],
        imu: ImuReading { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0; 3], accel_m_s2: [0.0, 0.0, 9.81] },
        fresh: [true; 7],
    }
}

fn bench_step(c: &mut Criterion) {
    let frame = standing_frame();
    let command = Command { enable: true, ..Command::default() };
    let mut ctrl = Controller::default();
    // Balance mode: a few hundred periods of the stand-up from this pose
    for _ in 0..500 {
        ctrl.step(&frame, &command, 0.002);
    }
    let mut g = c.benchmark_group("controller");
    g.bench_function("baseline: copy the inputs", |b| b.iter(|| black_box((black_box(frame), black_box(command)))));
    g.bench_function("Controller::step", |b| b.iter(|| ctrl.step(black_box(&frame), black_box(&command), 0.002)));
    g.finish();
}

fn bench_fivebar(c: &mut Criterion) {
    let fb = FiveBar::default();
    let (phi1, phi4) = (core::f32::consts::PI - 0.6, 0.6);
    let mut g = c.benchmark_group("fivebar");
    g.bench_function("baseline: forward", |b| b.iter(|| fb.forward(black_box(phi1), black_box(phi4))));
    g.bench_function("forward + jacobian", |b| {
        b.iter(|| fb.forward(black_box(phi1), black_box(phi4)).and_then(|p| fb.jacobian(&p)))
    });
    g.finish();
}

criterion_group!(benches, bench_step, bench_fivebar);
criterion_main!(benches);
