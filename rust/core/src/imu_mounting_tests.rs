#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::float_cmp, clippy::panic)]

use super::*;
use proptest::prelude::*;

const DT: f32 = 0.002;
const G: f32 = 9.81;

fn gesture() -> RemoteState {
    RemoteState {
        left_x: -1.0,
        left_y: -1.0,
        right_x: 1.0,
        right_y: -1.0,
        switch_left: Switch::Down,
        switch_right: Switch::Down,
        ..RemoteState::NEUTRAL
    }
}

/// A sensor mounted with rotation `m` on a body at rest and level: what it reads
/// (gravity in the sensor frame: Rᵀ ẑ g).
fn reading_at_rest(m: ImuMounting) -> [f32; 3] {
    let r = m.matrix;
    [r[2][0] * G, r[2][1] * G, r[2][2] * G]
}

/// What a sensor mounted with rotation `m` reads on a body at rest pitched `pitch_rad` about
/// its (level) y axis — the robot lying on a bumper: Rᵀ g_body, g_body = g (−sin θ, 0, cos θ).
fn reading_pitched(m: ImuMounting, pitch_rad: f32) -> [f32; 3] {
    let r = m.matrix;
    let v = [-math::sin(pitch_rad) * G, 0.0, math::cos(pitch_rad) * G];
    [0, 1, 2].map(|i| r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2])
}

/// The two poses one after the other on a board mounted `truth`, the body pitched `pitch_rad` in
/// the second, each sample with the routine's own correction (as the frontend gives them).
fn two_poses(truth: ImuMounting, pitch_rad: f32) -> (ImuMounting, ImuMounting) {
    let level = reading_at_rest(truth);
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    let first = run(&mut cal, 2300, |_| ([0.0; 3], level)).expect("level pose");
    let lying = first.to_body(reading_pitched(truth, pitch_rad));
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, first);
    let second = run(&mut cal, 2300, |_| ([0.0; 3], lying)).expect("yaw pose");
    (first, second)
}

/// Deterministic pseudo-noise in [−a, a] (an LCG: the core has no RNG).
struct Noise(u32);
impl Noise {
    fn next(&mut self, a: f32) -> f32 {
        self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        ((self.0 >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0) * a
    }
}

/// Runs the routine on `samples(k)` for `periods`, the gesture held throughout.
fn run(
    cal: &mut LevelCalibration,
    periods: usize,
    mut samples: impl FnMut(usize) -> ([f32; 3], [f32; 3]),
) -> Option<ImuMounting> {
    let mut out = None;
    for k in 0..periods {
        if let Some(m) = cal.update(Some(&gesture()), Some(samples(k)), true, DT) {
            assert!(out.is_none(), "the result is given once");
            out = Some(m);
        }
    }
    out
}

#[test]
fn recovers_an_injected_misalignment_within_0_02_deg_in_noise() {
    let truth = ImuMounting::from_rotvec([0.03, -0.025, 0.01]);
    let a0 = reading_at_rest(truth);
    let mut noise = Noise(7);
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    let m = run(&mut cal, 3000, |_| {
        let gyro = [noise.next(0.007), noise.next(0.007), noise.next(0.007)];
        ([gyro[0], gyro[1], gyro[2]], [a0[0] + noise.next(0.05), a0[1] + noise.next(0.05), a0[2] + noise.next(0.05)])
    })
    .expect("calibrated");
    // Corrected, the reading at rest is gravity along body z: the tilt is gone.
    let body = m.to_body(a0);
    let tilt = math::atan2(math::hypot(body[0], body[1]), body[2]);
    assert!(tilt < 0.02f32.to_radians(), "left {} deg", tilt.to_degrees());
    // Roll and pitch of the mounting recovered; its yaw (0.01 rad) is not observable.
    assert!((m.rotvec_rad[0] - 0.03).abs() < 3e-4 && (m.rotvec_rad[1] + 0.025).abs() < 3e-4, "{:?}", m.rotvec_rad);
    assert!(m.rotvec_rad[2].abs() < 1e-6);
    // Timing: 2 s gesture, 0.5 s settling, 2 s average.
    assert!(matches!(cal.state(), LevelState::Done { average, .. } if (1000..=1001).contains(&average.n)));
}

#[test]
fn a_recalibration_refines_the_stored_mounting() {
    // The samples arrive corrected by a first, rough calibration; the second one finds
    // the rest and the composition matches the truth's tilt.
    let truth = ImuMounting::from_rotvec([0.02, 0.03, 0.0]);
    let rough = ImuMounting::from_rotvec([0.015, 0.02, 0.0]);
    let a_sensor = reading_at_rest(truth);
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, rough);
    let m = run(&mut cal, 3000, |_| ([0.0; 3], rough.to_body(a_sensor))).expect("calibrated");
    let body = m.to_body(a_sensor);
    assert!(math::hypot(body[0], body[1]) / body[2] < 1e-5, "{body:?}");
    assert!((m.rotvec_rad[0] - 0.02).abs() < 1e-4 && (m.rotvec_rad[1] - 0.03).abs() < 1e-4, "{:?}", m.rotvec_rad);
}

#[test]
fn a_moving_robot_is_refused() {
    // Rocking at 0.1 rad/s amplitude: no still average within the timeout.
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    let out = run(&mut cal, 6000, |k| {
        let w = 0.1 * math::sin(k as f32 * DT * 6.0);
        ([0.0, w, 0.0], [0.0, 0.0, G])
    });
    assert_eq!(out, None);
    assert_eq!(cal.state(), LevelState::Failed(LevelError::NotStill));
    // Carried (vibrating support): rates small but the specific force swings by 0.2 m/s².
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    let mut noise = Noise(3);
    assert_eq!(run(&mut cal, 3000, |_| ([0.0; 3], [noise.next(0.35), noise.next(0.35), G + noise.next(0.3)])), None);
    assert!(matches!(cal.state(), LevelState::Failed(LevelError::Noisy(s)) if s > 0.1), "{:?}", cal.state());
    // One bump restarts the average: the result comes 2 s after it, not before.
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    let out =
        run(&mut cal, 2400, |k| if k == 1800 { ([0.0, 0.5, 0.0], [0.0, 0.0, G]) } else { ([0.0; 3], [0.0, 0.0, G]) });
    assert_eq!(out, None);
    assert!(matches!(cal.state(), LevelState::Averaging { .. }));
    assert!(run(&mut cal, 700, |_| ([0.0; 3], [0.0, 0.0, G])).is_some());
}

#[test]
fn implausible_gravity_and_tilt_are_refused() {
    // An accelerometer reading 8 m/s² at rest (scale error, wrong range setting).
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    assert_eq!(run(&mut cal, 3000, |_| ([0.0; 3], [0.0, 0.0, 8.0])), None);
    assert!(matches!(cal.state(), LevelState::Failed(LevelError::Gravity(g)) if (g - 8.0).abs() < 1e-3));
    // Lying on one bumper: 10° of tilt is not a mounting error.
    let tilted = reading_at_rest(ImuMounting::from_rotvec([0.0, 0.175, 0.0]));
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    assert_eq!(run(&mut cal, 3000, |_| ([0.0; 3], tilted)), None);
    assert!(matches!(cal.state(), LevelState::Failed(LevelError::NotLevel(t)) if (t - 0.175).abs() < 1e-3));
    // No samples at all.
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    for _ in 0..6000 {
        cal.update(Some(&gesture()), None, true, DT);
    }
    assert_eq!(cal.state(), LevelState::Failed(LevelError::NoData));
}

#[test]
fn the_second_pose_finds_the_boards_yaw() {
    // Level on the stand, then lying on a bumper (38° nose up, the SIL's "lying" pose): the
    // first pose leaves the yaw, the second finds it and keeps the tilt.
    let truth = ImuMounting::from_rotvec([0.02, -0.015, 0.03]);
    let (first, second) = two_poses(truth, -0.66);
    assert!(first.rotvec_rad[2].abs() < 1e-6, "{:?}", first.rotvec_rad);
    assert!(
        second.rotvec_rad.iter().zip(truth.rotvec_rad).all(|(a, b)| (a - b).abs() < 2e-4),
        "{:?}",
        second.rotvec_rad
    );
    for pitch in [0.0, -0.66] {
        let b = second.to_body(reading_pitched(truth, pitch));
        assert!(b[1].abs() < 2e-3 && (b[0] + math::sin(pitch) * G).abs() < 2e-3, "{pitch}: {b:?}");
    }
    // Nose down on the other bumper: the same yaw.
    let (_, other) = two_poses(truth, 0.66);
    assert!((other.rotvec_rad[2] - 0.03).abs() < 2e-4, "{:?}", other.rotvec_rad);
    // Repeated, the second pose changes nothing; a level pose after it keeps the yaw.
    let again = second.to_body(reading_pitched(truth, -0.66));
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, second);
    let third = run(&mut cal, 2300, |_| ([0.0; 3], again)).expect("yaw pose again");
    assert!(
        third.rotvec_rad.iter().zip(second.rotvec_rad).all(|(a, b)| (a - b).abs() < 1e-5),
        "{:?}",
        third.rotvec_rad
    );
    let level = second.to_body(reading_at_rest(truth));
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, second);
    let fourth = run(&mut cal, 2300, |_| ([0.0; 3], level)).expect("level again");
    assert!((fourth.rotvec_rad[2] - 0.03).abs() < 2e-4, "{:?}", fourth.rotvec_rad);
}

#[test]
fn a_robot_lying_twisted_or_on_its_side_is_refused_in_the_second_pose() {
    // Lying on a bumper but turned 0.2 rad about its own z (a wheel off the floor, a twisted
    // support): the horizontal gravity is 0.2 rad off the x axis: NotSquare, nothing stored.
    let h = math::sin(0.66) * G;
    let a = [h * math::cos(0.2), h * math::sin(0.2), math::cos(0.66) * G];
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    assert_eq!(run(&mut cal, 3000, |_| ([0.0; 3], a)), None);
    assert!(
        matches!(cal.state(), LevelState::Failed(LevelError::NotSquare(y)) if (y.abs() - 0.2).abs() < 1e-3),
        "{:?}",
        cal.state()
    );
    // On its side (rolled 38°): all of the horizontal gravity is along y.
    let side = [0.0, math::sin(0.66) * G, math::cos(0.66) * G];
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    assert_eq!(run(&mut cal, 3000, |_| ([0.0; 3], side)), None);
    assert!(matches!(cal.state(), LevelState::Failed(LevelError::NotSquare(_))), "{:?}", cal.state());
    // Tilted beyond the second pose's 60° (standing on its nose): NotLevel as before.
    let nose = reading_pitched(ImuMounting::IDENTITY, 1.2);
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    assert_eq!(run(&mut cal, 3000, |_| ([0.0; 3], nose)), None);
    assert!(
        matches!(cal.state(), LevelState::Failed(LevelError::NotLevel(t)) if (t - 1.2).abs() < 1e-3),
        "{:?}",
        cal.state()
    );
}

#[test]
fn the_gesture_must_be_held_with_the_chassis_disabled_and_the_switch_aborts() {
    let g = gesture();
    assert!(level_gesture(&g, 0.9));
    for miss in [
        RemoteState { left_x: 1.0, ..g },
        RemoteState { right_x: -1.0, ..g },
        RemoteState { switch_left: Switch::Up, ..g },
    ] {
        assert!(!level_gesture(&miss, 0.9));
    }
    // The hip calibration's gesture is not this one.
    let hips = RemoteState { left_x: 1.0, right_x: -1.0, ..g };
    assert!(crate::calibration::start_gesture(&hips, 0.9) && !level_gesture(&hips, 0.9));
    let still = Some(([0.0; 3], [0.0, 0.0, G]));
    let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
    for _ in 0..2000 {
        cal.update(Some(&g), still, false, DT); // chassis enabled: never arms
    }
    assert_eq!(cal.state(), LevelState::Idle);
    for _ in 0..1100 {
        cal.update(Some(&g), still, true, DT);
    }
    assert!(matches!(cal.state(), LevelState::Settling { .. } | LevelState::Averaging { .. }), "{:?}", cal.state());
    let released = RemoteState { switch_right: Switch::Middle, ..g };
    assert_eq!(cal.update(Some(&released), still, true, DT), None);
    assert_eq!(cal.state(), LevelState::Failed(LevelError::Aborted));
    // The result is shown for 3 s, then Idle once the gesture is released.
    for _ in 0..1600 {
        cal.update(Some(&RemoteState::NEUTRAL), still, true, DT);
    }
    assert_eq!(cal.state(), LevelState::Idle);
}

#[test]
fn the_mounting_rotates_vectors_and_attitudes_consistently() {
    let m = ImuMounting::from_rotvec([0.0, 0.02, 0.0]);
    // gravity seen by a sensor pitched 0.02 rad (the SIL's misalignment test): back to z
    let a = [-(0.02f32.sin()) * G, 0.0, 0.02f32.cos() * G];
    let b = m.to_body(a);
    assert!(b[0].abs() < 1e-5 && (b[2] - G).abs() < 1e-4, "{b:?}");
    // the sensor's attitude is the body's turned by m: q_s = q_b ⊗ m → back to q_b
    let q_b = [1.0, 0.0, 0.0, 0.0];
    let q_s = quat_mul(q_b, quat_of_rotvec(m.rotvec_rad));
    let back = m.body_attitude(q_s);
    assert!((back[0] - 1.0).abs() < 1e-6 && back[2].abs() < 1e-6, "{back:?}");
    assert!((m.tilt_rad() - 0.02).abs() < 1e-5);
    assert_eq!(ImuMounting::from_rotvec([f32::NAN, 0.0, 0.0]), ImuMounting::IDENTITY);
    assert_eq!(ImuMounting::IDENTITY.to_body([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
}

proptest! {
    #[test]
    fn any_tilt_within_the_bound_is_recovered(rx in -0.06f32..0.06, ry in -0.06f32..0.06, rz in -0.05f32..0.05) {
        let truth = ImuMounting::from_rotvec([rx, ry, rz]);
        let a = reading_at_rest(truth);
        let mut cal = LevelCalibration::new(LevelConfig::DEFAULT, ImuMounting::IDENTITY);
        let m = run(&mut cal, 2300, |_| ([0.0; 3], a));
        let m = m.unwrap();
        let b = m.to_body(a);
        prop_assert!(math::hypot(b[0], b[1]) / b[2] < 2e-5, "{:?} → {:?}", truth.rotvec_rad, b);
    }

    #[test]
    fn any_mounting_within_the_bounds_is_recovered_from_the_two_poses(
        rx in -0.06f32..0.06, ry in -0.06f32..0.06, rz in -0.08f32..0.08, pitch in 0.45f32..0.9, nose_up: bool,
    ) {
        let truth = ImuMounting::from_rotvec([rx, ry, rz]);
        let (_, m) = two_poses(truth, if nose_up { -pitch } else { pitch });
        let err = m.rotvec_rad.iter().zip(truth.rotvec_rad).fold(0.0f32, |e, (a, b)| e.max((a - b).abs()));
        prop_assert!(err < 3e-4, "{:?} → {:?}", truth.rotvec_rad, m.rotvec_rad);
    }
}
