#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::float_cmp, clippy::panic)]

use super::*;
use crate::controller::MotorMap;

const DT: f32 = 0.002;

fn sign() -> [f32; 4] {
    let s = MotorMap::default().sign;
    [s[0], s[1], s[2], s[3]]
}

fn gesture() -> RemoteState {
    RemoteState {
        left_x: 1.0,
        left_y: -1.0,
        right_x: -1.0,
        right_y: -1.0,
        switch_left: Switch::Down,
        switch_right: Switch::Down,
        ..RemoteState::NEUTRAL
    }
}

/// Four hips on a bench: each moves at 1 rad/s (joint) in the direction of
/// its torque until it reaches its stop at q = 0; a set-zero makes the
/// current reading the new 0 unless the motor ignores it.
struct Bench {
    q: [f32; 4],
    zero: [f32; 4],
    ignores_zero: Option<usize>,
    speed: [f32; 4],
}

impl Bench {
    fn new() -> Self {
        Bench {
            q: [0.3, 0.2, 0.25, 0.1],
            zero: MotorMap::default().zero_rad[..4].try_into().unwrap(),
            ignores_zero: None,
            speed: [0.0; 4],
        }
    }
    fn readings(&self) -> [Option<HipReading>; 4] {
        core::array::from_fn(|k| {
            Some(HipReading {
                angle_rad: sign()[k] * self.q[k] + self.zero[k],
                speed_rad_s: self.speed[k],
                fresh: true,
            })
        })
    }
    fn apply(&mut self, out: &CalibrationOutput) {
        for k in 0..4 {
            let tq_joint = out.hip_torque_nm.map_or(0.0, |t| sign()[k] * t[k]);
            let v = if tq_joint < 0.0 && self.q[k] > 0.0 { -1.0 } else { 0.0 };
            self.q[k] = (self.q[k] + v * DT).max(0.0);
            self.speed[k] = sign()[k] * v;
            if out.set_zero && self.ignores_zero != Some(k) {
                self.zero[k] -= sign()[k] * self.q[k] + self.zero[k];
            }
        }
    }
}

/// Runs `periods` periods with `remote`; returns the outputs.
fn run(
    cal: &mut HipCalibration,
    bench: &mut Bench,
    remote: Option<&RemoteState>,
    periods: usize,
) -> Vec<CalibrationOutput> {
    (0..periods)
        .map(|_| {
            let out = cal.update(remote, &bench.readings(), true, DT);
            bench.apply(&out);
            out
        })
        .collect()
}

#[test]
fn held_gesture_calibrates_on_the_stops_and_reads_back_zero() {
    let (mut cal, mut bench) = (HipCalibration::new(CalibrationConfig::DEFAULT, sign()), Bench::new());
    let outs = run(&mut cal, &mut bench, Some(&gesture()), 2000);
    assert!(matches!(cal.state(), CalibrationState::Done { .. }), "{:?}", cal.state());
    // Nothing moves during the 2 s hold.
    assert!(outs[..990].iter().all(|o| o.hip_torque_nm.is_none()));
    // The push is towards the stop: motor torque = sign · (−0.5 N·m).
    let push = outs.iter().find_map(|o| o.hip_torque_nm).unwrap();
    assert_eq!(push, sign().map(|s| -0.5 * s));
    assert_eq!(outs.iter().filter(|o| o.set_zero).count(), 1);
    let finished: Vec<_> = outs.iter().filter_map(|o| o.finished).collect();
    assert_eq!(finished.len(), 1);
    assert!(finished[0].iter().all(|z| z.abs() <= 0.01));
    assert!(bench.q.iter().all(|&q| q == 0.0), "on the stops: {:?}", bench.q);
    // Done (reached ~1.2 s ago) is shown for 3 s even when the gesture is released, then Idle.
    run(&mut cal, &mut bench, Some(&RemoteState::NEUTRAL), 800);
    assert!(matches!(cal.state(), CalibrationState::Done { .. }));
    run(&mut cal, &mut bench, Some(&RemoteState::NEUTRAL), 200);
    assert_eq!(cal.state(), CalibrationState::Idle);
}

#[test]
fn near_miss_gestures_do_not_arm() {
    let g = gesture();
    let misses = [
        RemoteState { switch_left: Switch::Middle, ..g },
        RemoteState { switch_right: Switch::Middle, ..g },
        RemoteState { left_x: 0.85, ..g },
        RemoteState { left_y: 0.0, ..g },
        RemoteState { right_x: 1.0, ..g },
        RemoteState { right_y: -0.5, ..g },
    ];
    for m in misses {
        assert!(!start_gesture(&m, 0.9));
        let (mut cal, mut bench) = (HipCalibration::new(CalibrationConfig::DEFAULT, sign()), Bench::new());
        assert!(run(&mut cal, &mut bench, Some(&m), 3000).iter().all(|o| o.hip_torque_nm.is_none()));
    }
    // Held 1.9 s then released: nothing.
    let (mut cal, mut bench) = (HipCalibration::new(CalibrationConfig::DEFAULT, sign()), Bench::new());
    assert!(run(&mut cal, &mut bench, Some(&g), 950).iter().all(|o| o.hip_torque_nm.is_none()));
    run(&mut cal, &mut bench, Some(&RemoteState::NEUTRAL), 1);
    assert!(run(&mut cal, &mut bench, Some(&g), 950).iter().all(|o| o.hip_torque_nm.is_none()));
    // Not while the chassis drives.
    let mut cal = HipCalibration::new(CalibrationConfig::DEFAULT, sign());
    for _ in 0..3000 {
        assert!(cal.update(Some(&g), &Bench::new().readings(), false, DT).hip_torque_nm.is_none());
    }
}

#[test]
fn switch_up_or_a_lost_hip_aborts_at_once() {
    let (mut cal, mut bench) = (HipCalibration::new(CalibrationConfig::DEFAULT, sign()), Bench::new());
    run(&mut cal, &mut bench, Some(&gesture()), 1010);
    assert!(matches!(cal.state(), CalibrationState::Pushing { .. }));
    let up = RemoteState { switch_right: Switch::Middle, ..gesture() };
    let out = cal.update(Some(&up), &bench.readings(), true, DT);
    assert_eq!(cal.state(), CalibrationState::Failed(CalibrationError::Aborted));
    assert!(out.hip_torque_nm.is_none());
    // The failure stays visible for 3 s, without torque, then Idle.
    let outs = run(&mut cal, &mut bench, Some(&up), 1490);
    assert_eq!(cal.state(), CalibrationState::Failed(CalibrationError::Aborted));
    assert!(outs.iter().all(|o| o.hip_torque_nm.is_none()));
    run(&mut cal, &mut bench, Some(&up), 20);
    assert_eq!(cal.state(), CalibrationState::Idle);

    let (mut cal, mut bench) = (HipCalibration::new(CalibrationConfig::DEFAULT, sign()), Bench::new());
    run(&mut cal, &mut bench, Some(&gesture()), 1010);
    let mut hips = bench.readings();
    hips[2] = None;
    let out = cal.update(Some(&gesture()), &hips, true, DT);
    assert_eq!(cal.state(), CalibrationState::Failed(CalibrationError::HipOffline(2)));
    assert!(out.hip_torque_nm.is_none());
    // The remote lost mid-way aborts too.
    let (mut cal, mut bench) = (HipCalibration::new(CalibrationConfig::DEFAULT, sign()), Bench::new());
    run(&mut cal, &mut bench, Some(&gesture()), 1010);
    cal.update(None, &bench.readings(), true, DT);
    assert_eq!(cal.state(), CalibrationState::Failed(CalibrationError::Aborted));
}

#[test]
fn a_motor_that_ignores_the_zero_fails_the_read_back() {
    let (mut cal, mut bench) = (HipCalibration::new(CalibrationConfig::DEFAULT, sign()), Bench::new());
    bench.ignores_zero = Some(3);
    let outs = run(&mut cal, &mut bench, Some(&gesture()), 2500);
    let CalibrationState::Failed(CalibrationError::ReadBack(3, angle)) = cal.state() else {
        panic!("{:?}", cal.state());
    };
    assert_eq!(angle, MotorMap::default().zero_rad[3]);
    assert!(outs.iter().all(|o| o.finished.is_none()));
    assert!(outs.last().unwrap().hip_torque_nm.is_none());
}

#[test]
fn hips_that_never_rest_time_out() {
    let mut cal = HipCalibration::new(CalibrationConfig::DEFAULT, sign());
    let mut k = 0u32;
    let mut last = CalibrationOutput::default();
    for _ in 0..3000 {
        k += 1;
        let v = if k % 2 == 0 { 0.3 } else { -0.3 };
        let hips = [Some(HipReading { angle_rad: 0.1, speed_rad_s: v, fresh: true }); 4];
        last = cal.update(Some(&gesture()), &hips, true, DT);
    }
    assert_eq!(cal.state(), CalibrationState::Failed(CalibrationError::NotStill));
    assert!(last.hip_torque_nm.is_none());
}

#[test]
fn without_set_zero_the_mean_reading_on_the_stop_is_the_zero() {
    // Encoders 0.02 rad off their nominal zero: the routine records the reading on
    // the stop (no set-zero frame goes out), and q = sign·(reading − zero) is 0 there.
    let cfg = CalibrationConfig { set_zero: false, ..CalibrationConfig::DEFAULT };
    let (mut cal, mut bench) = (HipCalibration::new(cfg, sign()), Bench::new());
    for z in bench.zero.iter_mut() {
        *z += 0.02;
    }
    let outs = run(&mut cal, &mut bench, Some(&gesture()), 2000);
    assert_eq!(outs.iter().filter(|o| o.set_zero).count(), 0);
    let finished: Vec<_> = outs.iter().filter_map(|o| o.finished).collect();
    assert_eq!(finished.len(), 1);
    for k in 0..4 {
        assert!((finished[0][k] - bench.zero[k]).abs() < 1e-6, "{k}: {:?} vs {:?}", finished[0], bench.zero);
    }
    assert!(bench.q.iter().all(|&q| q == 0.0));
}
