//! Controller tests: behaviour through `step` only, on synthetic sensor frames.
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::float_cmp)]

use super::*;
use proptest::prelude::*;

const DT: f32 = 0.002;

/// A frame of the robot standing still, level, both legs at L0 ≈ 0.18 m.
fn standing_frame() -> SensorFrame {
    let map = MotorMap::default();
    let q = 0.6 - io::HIP_STOP_RAD; // symmetric thigh angle 0.6 rad below AE
    let mut f = SensorFrame { fresh: [true; DEVICES], ..SensorFrame::default() };
    for m in 0..4 {
        f.motors[m].angle_rad = map.sign[m] * q + map.zero_rad[m];
    }
    f
}

fn enabled() -> Command {
    Command { enable: true, ..Command::default() }
}

/// A live IMU's last-bit noise: the controller treats bit-identical samples as a stuck IMU.
fn live(f: &SensorFrame) -> SensorFrame {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static TICK: AtomicUsize = AtomicUsize::new(0);
    let k = TICK.fetch_add(1, Ordering::Relaxed);
    let mut g = *f;
    g.imu.gyro_rad_s[2] += 1e-6 * (k % 5) as f32;
    g
}

/// One period with a live IMU.
fn step(c: &mut Controller, f: &SensorFrame, cmd: &Command, dt: f32) -> (ActuatorCommand, Telemetry) {
    c.step(&live(f), cmd, dt)
}

fn run(c: &mut Controller, f: &SensorFrame, cmd: &Command, n: usize) -> (ActuatorCommand, Telemetry) {
    let mut out = step(c, f, cmd, DT);
    for _ in 1..n {
        out = step(c, f, cmd, DT);
    }
    out
}

#[test]
fn disabled_outputs_nothing() {
    let mut c = Controller::default();
    let (a, t) = run(&mut c, &standing_frame(), &Command::default(), 10);
    assert_eq!(a.torque_nm, [0.0; MOTORS]);
    assert_eq!(c.mode(), Mode::Disabled);
    assert_eq!(t.chassis.mode, 0.0);
}

#[test]
fn enable_from_standing_goes_through_standup_to_balance() {
    let mut c = Controller::default();
    let f = standing_frame();
    // Already upright: the swing and the rise finish at once.
    let (_, t0) = step(&mut c, &f, &enabled(), DT);
    assert_ne!(c.mode(), Mode::Disabled);
    assert_ne!(t0.chassis.mode, 0.0);
    let (a, t) = run(&mut c, &f, &enabled(), 50);
    assert_eq!(c.mode(), Mode::Balance, "pitch {}", t.chassis.pitch_rad);
    // Holding the body up: both legs push (F > 0) with about half the body's weight.
    for leg in &t.legs {
        assert!((leg.l0_m - 0.1803).abs() < 1e-3);
        assert!(leg.f_n > 5.0 && leg.f_n < 60.0, "F = {}", leg.f_n);
    }
    assert!(a.torque_nm.iter().any(|v| *v != 0.0));
}

#[test]
fn forward_lean_drives_the_wheels_forward() {
    let mut c = Controller::default();
    let f = standing_frame();
    run(&mut c, &f, &enabled(), 50);
    // Body pitched nose down by 0.05 rad with the legs fixed to it: θ = +0.05
    // (wheel behind the hips): the wheels must drive forward to catch it.
    let mut g = f;
    let h = 0.5 * 0.05f32;
    g.imu.quat_wxyz = [libm::cosf(h), 0.0, libm::sinf(h), 0.0];
    g.imu.accel_m_s2 = [-9.81 * libm::sinf(0.05), 0.0, 9.81 * libm::cosf(0.05)];
    let (a, t) = step(&mut c, &g, &enabled(), DT);
    assert!(t.legs[0].theta_rad > 0.04);
    assert!(
        t.legs[0].t_wheel_nm > 0.0 && t.legs[1].t_wheel_nm > 0.0,
        "{:?}",
        (t.legs[0].t_wheel_nm, t.legs[1].t_wheel_nm)
    );
    // Motor frames: left wheel +, right wheel mirrored.
    assert!(a.torque_nm[4] > 0.0 && a.torque_nm[5] < 0.0);
}

#[test]
fn tipping_over_turns_torques_off_until_enable_is_cycled() {
    let mut c = Controller::default();
    let f = standing_frame();
    run(&mut c, &f, &enabled(), 50);
    let mut g = f;
    let h = -0.5 * 1.0f32; // nose up 1 rad
    g.imu.quat_wxyz = [libm::cosf(h), 0.0, libm::sinf(h), 0.0];
    let (a, _) = run(&mut c, &g, &enabled(), 100);
    assert_eq!(c.mode(), Mode::Fallen);
    assert_eq!(a.torque_nm, [0.0; MOTORS]);
    // Still enabled, upright again: stays Fallen (no thrashing).
    run(&mut c, &f, &enabled(), 10);
    assert_eq!(c.mode(), Mode::Fallen);
    run(&mut c, &f, &Command::default(), 1);
    assert_eq!(c.mode(), Mode::Disabled);
    run(&mut c, &f, &enabled(), 1);
    assert!(matches!(c.mode(), Mode::StandUp | Mode::Balance), "{:?}", c.mode());
}

#[test]
fn a_silent_device_is_a_fault() {
    let mut c = Controller::default();
    let mut f = standing_frame();
    run(&mut c, &f, &enabled(), 50);
    f.fresh[2] = false; // right hip A stops reporting
    run(&mut c, &f, &enabled(), 5);
    assert_eq!(c.mode(), Mode::Balance, "within the 20 ms timeout");
    let (a, t) = run(&mut c, &f, &enabled(), 10);
    assert_eq!(c.mode(), Mode::Fault);
    assert_eq!(t.chassis.offline_count, 1.0);
    assert_eq!(t.chassis.offline_mask, 4.0, "bit 2: right hip A");
    assert!(t.chassis.beep_count > 0.0, "the reminder beeps");
    // It comes back: still Fault until enable is cycled, then it stands up again.
    f.fresh[2] = true;
    run(&mut c, &f, &enabled(), 10);
    assert_eq!(c.mode(), Mode::Fault);
    run(&mut c, &f, &Command::default(), 1);
    run(&mut c, &f, &enabled(), 20);
    assert_eq!(c.mode(), Mode::Balance);
    assert_eq!(a.torque_nm, [0.0; MOTORS]);
}

#[test]
fn a_stuck_imu_that_still_says_fresh_is_a_fault() {
    let mut c = Controller::default();
    let mut f = standing_frame();
    // A live IMU: the noise changes every sample.
    for k in 0..50 {
        f.imu.gyro_rad_s[0] = 1e-4 * (k % 7) as f32;
        c.step(&f, &enabled(), DT);
    }
    assert_eq!(c.mode(), Mode::Balance);
    // Frozen to the bit, still flagged fresh: stuck after 6 ms, offline after the 10 ms timeout.
    let mut t = Telemetry::default();
    for _ in 0..12 {
        t = c.step(&f, &enabled(), DT).1;
    }
    assert_eq!(c.mode(), Mode::Fault, "warning level {}", t.chassis.warning_level);
    assert_eq!(t.chassis.offline_mask, 64.0, "bit 6: the IMU");
}

#[test]
fn bad_dt_and_non_finite_inputs_are_rejected_and_reported() {
    let mut c = Controller::default();
    let f = standing_frame();
    run(&mut c, &f, &enabled(), 50);
    for dt in [0.0, -0.002, f32::NAN, f32::INFINITY, 1.0] {
        let (a, t) = step(&mut c, &f, &enabled(), dt);
        assert_eq!(a.torque_nm, [0.0; MOTORS]);
        assert_eq!(t.chassis.bad_input, 1.0);
    }
    let mut g = f;
    g.motors[0].angle_rad = f32::NAN;
    let (a, t) = step(&mut c, &g, &Command { speed_m_s: f32::NAN, ..enabled() }, DT);
    assert_eq!(t.chassis.bad_input, 1.0);
    assert!(a.torque_nm.iter().all(|v| v.is_finite()));
    assert_eq!(c.mode(), Mode::Balance, "one bad sample is held over, not a fault");
}

#[test]
fn telemetry_names_match_values() {
    assert_eq!(ChassisTelemetry::NAMES.len(), ChassisTelemetry::LEN);
    assert_eq!(Telemetry::LEN, ChassisTelemetry::LEN + 2 * LegTelemetry::LEN);
    let mut t = Telemetry::default();
    t.chassis.slip = 1.0;
    t.legs[1].k_tp_dphi = 7.0;
    let mut buf = [0.0; Telemetry::LEN];
    assert_eq!(t.write_to(&mut buf), Telemetry::LEN);
    let slip = ChassisTelemetry::NAMES.iter().position(|n| *n == "slip").unwrap();
    assert_eq!(buf[slip], 1.0);
    let k_tp_dphi = LegTelemetry::NAMES.iter().position(|n| *n == "k_tp_dphi").unwrap();
    assert_eq!(buf[ChassisTelemetry::LEN + LegTelemetry::LEN + k_tp_dphi], 7.0);
}

fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![proptest::num::f32::ANY, -10.0f32..10.0]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    /// Arbitrary sensor values, commands and dt: never a panic, every torque
    /// finite and within its motor's limit.
    #[test]
    fn step_is_total(
        vals in proptest::collection::vec(any_f32(), 28),
        cmdv in proptest::collection::vec(any_f32(), 5),
        fresh in proptest::collection::vec(any::<bool>(), 7),
        dt in prop_oneof![Just(DT), any_f32()],
        steps in 1usize..20,
    ) {
        let mut c = Controller::default();
        let base = standing_frame();
        run(&mut c, &base, &enabled(), 30);
        let mut f = base;
        for m in 0..MOTORS {
            f.motors[m].angle_rad += vals[3 * m];
            f.motors[m].velocity_rad_s = vals[3 * m + 1];
            f.motors[m].torque_nm = vals[3 * m + 2];
        }
        f.imu.quat_wxyz = [vals[18], vals[19], vals[20], vals[21]];
        f.imu.gyro_rad_s = [vals[22], vals[23], vals[24]];
        f.imu.accel_m_s2 = [vals[25], vals[26], vals[27]];
        for (d, b) in fresh.iter().enumerate() { f.fresh[d] = *b; }
        let cmd = Command { speed_m_s: cmdv[0], yaw_rate_rad_s: cmdv[1], leg_length_m: cmdv[2], pitch_rad: cmdv[3], roll_rad: cmdv[4], ..enabled() };
        let lim = c.config().limits;
        for _ in 0..steps {
            let (a, _) = step(&mut c, &f, &cmd, dt);
            for (m, t) in a.torque_nm.iter().enumerate() {
                let limit = if m < 4 { lim.hip_torque_nm } else { lim.wheel_torque_nm };
                prop_assert!(t.is_finite() && t.abs() <= limit, "motor {m}: {t}");
            }
        }
    }
}

#[test]
fn split_gains_scale_with_the_legs_swing_inertia() {
    use super::split_gain_scale;
    assert!((split_gain_scale(0.09, 0.18) - 0.25).abs() < 1e-6);
    assert!((split_gain_scale(0.11, 0.18) - (0.11f32 / 0.18).powi(2)).abs() < 1e-6);
    assert_eq!(split_gain_scale(0.18, 0.18), 1.0);
    assert_eq!(split_gain_scale(0.27, 0.18), 1.0, "never above the tuned gains");
    assert_eq!(split_gain_scale(f32::NAN, 0.18), 1.0);
    assert_eq!(split_gain_scale(0.11, 0.0), 1.0, "0 turns the scaling off");
}

#[test]
fn enable_before_every_device_reports_waits_instead_of_faulting() {
    let mut c = Controller::default();
    let mut f = standing_frame();
    f.fresh[4] = false; // the left wheel's ESC has not sent a frame since power-up
    f.fresh[1] = false; // nor the left hip E
    let (a, _) = run(&mut c, &f, &enabled(), 40);
    assert_eq!(c.mode(), Mode::Disabled, "enable held while devices are missing: wait");
    assert_eq!(a.torque_nm, [0.0; MOTORS]);
    // They report: the stand-up starts with enable still held, and it balances.
    f.fresh = [true; DEVICES];
    run(&mut c, &f, &enabled(), 50);
    assert_eq!(c.mode(), Mode::Balance);
    // A device lost while balancing is still a fault, and stays one while enable is held.
    f.fresh[4] = false;
    run(&mut c, &f, &enabled(), 20);
    assert_eq!(c.mode(), Mode::Fault);
    f.fresh[4] = true;
    run(&mut c, &f, &enabled(), 20);
    assert_eq!(c.mode(), Mode::Fault, "re-arms only through enable released");
}

/// `f` with both legs' hips at (φ1, φ4) (rad), still.
fn with_hips(f: &SensorFrame, phi: [f32; 2]) -> SensorFrame {
    let map = MotorMap::default();
    let q = [core::f32::consts::PI - io::HIP_STOP_RAD - phi[0], phi[1] - io::HIP_STOP_RAD];
    let mut g = *f;
    for m in 0..4 {
        g.motors[m].angle_rad = map.sign[m] * q[m % 2] + map.zero_rad[m];
        g.motors[m].velocity_rad_s = 0.0;
        g.motors[m].torque_nm = 0.0;
    }
    g
}

#[test]
fn rolling_off_an_edge_slowly_pushes_off_it_then_tucks() {
    let jc = jump::JumpConfig::default();
    let ec = EdgeConfig::DEFAULT;
    for (speed_m_s, push) in [(0.5f32, true), (1.0, false)] {
        let mut c = Controller::default();
        let f = rolling(&mut c, speed_m_s);
        let (_, t) = run(&mut c, &f, &enabled(), 1);
        assert!((t.chassis.v_est_m_s - speed_m_s).abs() < 0.05, "v_est {}", t.chassis.v_est_m_s);
        // Free fall: the accelerometer reads nothing and the hips carry no load.
        let mut g = f;
        g.imu.accel_m_s2 = [0.0; 3];
        for m in 0..4 {
            g.motors[m].torque_nm = 0.0;
        }
        let (_, t) = run(&mut c, &g, &enabled(), 10);
        assert_eq!(t.chassis.airborne, 1.0);
        assert_eq!(c.fall_pushing(), push, "{speed_m_s} m/s");
        if !push {
            assert_eq!(c.edge_state(), EdgeState::Fall);
            continue;
        }
        // From the standing pose (φ1 ≈ 2.54, φ4 ≈ 0.6 rad): rear thigh back, front thigh down.
        for leg in &t.legs {
            assert!(leg.t1_nm > 0.0 && leg.t4_nm > 0.0, "{:?}", (leg.t1_nm, leg.t4_nm));
        }
        // The hips never get there (these legs do not move): the push lasts past
        // `push_s`, up to its safety bound.
        assert!(jc.push_s < ec.push_max_s);
        run(&mut c, &g, &enabled(), (jc.push_s / DT) as usize + 5);
        assert!(c.fall_pushing(), "the push is over when the hips are there");
        // At the push pose: the tuck (rear thigh forward).
        let (_, t) = run(&mut c, &with_hips(&g, jc.push_phi_rad), &enabled(), 2);
        assert_eq!(c.edge_state(), EdgeState::Tuck);
        for leg in &t.legs {
            assert!(leg.t1_nm < 0.0, "{}", leg.t1_nm);
        }
        // At the tuck pose: braced for the landing, the wheels as reaction wheels.
        run(&mut c, &with_hips(&g, jc.tuck_phi_rad), &enabled(), 2);
        assert_eq!(c.edge_state(), EdgeState::Brace);
    }
}

/// Balancing, rolling at `speed_m_s` for 1 s; returns the frame (on the ground,
/// the hips carrying the body: their torques as measured).
fn rolling(c: &mut Controller, speed_m_s: f32) -> SensorFrame {
    let mut f = standing_frame();
    let map = MotorMap::default();
    for m in 4..6 {
        f.motors[m].velocity_rad_s = map.sign[m] * speed_m_s / 0.05;
    }
    run(c, &f, &enabled(), 450);
    let (a, _) = run(c, &f, &enabled(), 1);
    for m in 0..4 {
        f.motors[m].torque_nm = a.torque_nm[m];
    }
    run(c, &f, &enabled(), 50);
    assert_eq!(c.mode(), Mode::Balance);
    f
}

#[test]
fn a_bounce_soon_after_a_landing_is_no_edge_to_push_off() {
    let jc = jump::JumpConfig::default();
    let ec = EdgeConfig::DEFAULT;
    let mut c = Controller::default();
    let f = rolling(&mut c, 0.5);
    let mut air = f;
    air.imu.accel_m_s2 = [0.0; 3];
    for m in 0..4 {
        air.motors[m].torque_nm = 0.0;
    }
    run(&mut c, &air, &enabled(), 10);
    assert!(c.fall_pushing(), "the first lift-off is an edge");
    // At the push pose, before push_s: pushing; then the tuck and the landing.
    run(&mut c, &with_hips(&air, jc.push_phi_rad), &enabled(), 2);
    assert!(c.fall_pushing());
    run(&mut c, &with_hips(&air, jc.push_phi_rad), &enabled(), (jc.push_s / DT) as usize);
    assert_eq!(c.edge_state(), EdgeState::Tuck);
    run(&mut c, &with_hips(&air, jc.tuck_phi_rad), &enabled(), 2);
    assert_eq!(c.edge_state(), EdgeState::Brace);
    let (_, t) = run(&mut c, &f, &enabled(), 50);
    assert_eq!(t.chassis.airborne, 0.0);
    assert_eq!(c.edge_state(), EdgeState::Landed);
    // Still rocking (the body pitching at twice the settle bound): a lift-off is the
    // rebound, however long after the landing it comes.
    let mut rocking = f;
    rocking.imu.gyro_rad_s[1] = -2.0 * ec.settle_pitch_rate_rad_s;
    run(&mut c, &rocking, &enabled(), 500);
    assert_eq!(c.edge_state(), EdgeState::Landed);
    run(&mut c, &air, &enabled(), 10);
    assert!(!c.fall_pushing(), "a bounce");
    assert_eq!(c.edge_state(), EdgeState::Fall);
    // Still on the ground long enough, the next lift-off is an edge again.
    run(&mut c, &f, &enabled(), (ec.settle_s / DT) as usize + 50);
    assert_eq!(c.edge_state(), EdgeState::Ground);
    // curbstep (#17): long enough at 0.5 m/s for the roll-off speed's low-pass (the rocking's
    // pitch rate moved the estimate) to read it: slower, the roll-off is a step down, no push
    run(&mut c, &f, &enabled(), (5.0 * ec.push_speed_filter_s / DT) as usize);
    run(&mut c, &air, &enabled(), 10);
    assert!(c.fall_pushing());
}

#[test]
fn the_pitch_trim_learns_nothing_in_the_air() {
    let mut c = Controller::default();
    let f = rolling(&mut c, 0.0);
    let (_, before) = run(&mut c, &f, &enabled(), 1);
    // Falling 0.5 s, the body turned 0.3 rad nose-up (the IMU's pitch about +y is nose-down).
    let mut air = f;
    air.imu.accel_m_s2 = [0.0; 3];
    for m in 0..4 {
        air.motors[m].torque_nm = 0.0;
    }
    // Lift-off is declared within a few periods of level free fall; then the body turns.
    run(&mut c, &air, &enabled(), 10);
    air.imu.quat_wxyz = [libm::cosf(-0.15), 0.0, libm::sinf(-0.15), 0.0];
    let (_, t) = run(&mut c, &air, &enabled(), 250);
    assert_eq!(t.chassis.airborne, 1.0);
    assert_eq!(c.mode(), Mode::Balance);
    let moved = (t.chassis.pitch_ref_rad - before.chassis.pitch_ref_rad).abs();
    assert!(moved < 1e-3, "the trim wound up by {moved} rad in the air");
}

#[test]
fn thrusting_the_wheels_ignore_travel_and_speed() {
    // Rolling at 0.3 m/s, then a jump: during the thrust the wheel torque is the
    // LQR's leg-angle and pitch terms only (the travel terms would spin the robot).
    let mut c = Controller::default();
    let mut f = standing_frame();
    let map = MotorMap::default();
    for m in 4..6 {
        f.motors[m].velocity_rad_s = map.sign[m] * 0.3 / 0.05;
    }
    run(&mut c, &f, &enabled(), 500);
    assert_eq!(c.mode(), Mode::Balance);
    let jump = Command { jump: true, ..enabled() };
    step(&mut c, &f, &jump, DT);
    assert_eq!(c.jump_state(), JumpState::Crouch);
    // The synthetic legs never shorten: the crouch times out into the thrust.
    let mut t = Telemetry::default();
    for _ in 0..1000 {
        if c.jump_state() == JumpState::Thrust {
            break;
        }
        t = step(&mut c, &f, &enabled(), DT).1;
    }
    assert_eq!(c.jump_state(), JumpState::Thrust);
    // and only `thrust_wheel_scale` of them (JumpConfig::thrust_wheel_scale)
    let share = c.config().jump.thrust_wheel_scale;
    assert!(share > 0.0 && share < 1.0, "{share}");
    for (leg, side) in t.legs.iter().zip([-1.0f32, 1.0]) {
        assert!(leg.t_dx.abs() > 0.1, "the speed term would act: {}", leg.t_dx);
        let attitude = leg.t_theta + leg.t_dtheta + leg.t_phi + leg.t_dphi + leg.t_history_nm;
        let attitude_only = share * attitude + side * t.chassis.t_yaw_nm;
        assert!((leg.t_wheel_nm - attitude_only).abs() < 1e-4, "{} vs {}", leg.t_wheel_nm, attitude_only);
    }
}

#[test]
fn the_set_point_and_travel_bounds_come_from_the_config() {
    // A wild pitch and roll command and a long push: the references stop at
    // `LawConfig`'s bounds, whatever they are set to.
    for scale in [1.0f32, 0.5] {
        let law = config::LawConfig {
            max_pitch_cmd_rad: scale * config::LawConfig::DEFAULT.max_pitch_cmd_rad,
            max_roll_cmd_rad: scale * config::LawConfig::DEFAULT.max_roll_cmd_rad,
            max_x_error_m: scale * config::LawConfig::DEFAULT.max_x_error_m,
            ..config::LawConfig::DEFAULT
        };
        let mut c = Controller::new(ControllerConfig { law, ..ControllerConfig::default() });
        // Rolling at 0.6 m/s with no speed command: the travel from the hold
        // point passes either bound within the second.
        let mut f = standing_frame();
        let map = MotorMap::default();
        for m in 4..6 {
            f.motors[m].velocity_rad_s = map.sign[m] * 0.6 / 0.05;
        }
        run(&mut c, &f, &enabled(), 50);
        assert_eq!(c.mode(), Mode::Balance);
        let cmd = Command { pitch_rad: 1.0, roll_rad: -1.0, ..enabled() };
        // 1 s at the rise rate walks the pitch reference well past either bound.
        let (_, t) = run(&mut c, &f, &cmd, 500);
        assert!((t.chassis.roll_ref_rad + law.max_roll_cmd_rad).abs() < 1e-6, "{}", t.chassis.roll_ref_rad);
        let trim_bound = c.config().pitch_trim_pid.out_limit;
        let pitch_ref = t.chassis.pitch_ref_rad;
        assert!((pitch_ref - law.max_pitch_cmd_rad).abs() <= trim_bound + 1e-6, "{pitch_ref}");
        // The position error the LQR sees: the x term is K·x_err, x_err at its bound.
        for leg in &t.legs {
            let x_err = -leg.t_x / leg.k_t_x;
            assert!((x_err.abs() - law.max_x_error_m).abs() < 1e-4, "{x_err}");
        }
    }
}
// ---- governor block (issue 17): the sit-down and the governor through `step` ----

#[test]
fn disabled_from_balance_it_sits_down_then_goes_limp_within_the_deadline() {
    let mut c = Controller::default();
    let f = standing_frame();
    run(&mut c, &f, &enabled(), 50);
    assert_eq!(c.mode(), Mode::Balance);
    let (a, t) = step(&mut c, &f, &Command::default(), DT);
    assert_eq!(c.mode(), Mode::Disabled);
    assert_eq!(c.sitdown_state(), SitDownState::Lower);
    assert_eq!(t.chassis.sitdown_state, f32::from(SitDownState::Lower.code()));
    assert!(a.torque_nm.iter().any(|v| *v != 0.0), "still holding the body up");
    // The synthetic frame never tips, so only the deadline ends it.
    let max_s = c.config().sitdown.max_s;
    let n = (max_s / DT) as usize + 2;
    let (a, t) = run(&mut c, &f, &Command::default(), n);
    assert_eq!(c.sitdown_state(), SitDownState::Off);
    assert_eq!(a.torque_nm, [0.0; MOTORS]);
    assert!(t.chassis.sitdown_time_s <= max_s + 3.0 * DT);
    // Re-enabled, it stands up again.
    run(&mut c, &f, &enabled(), 50);
    assert_eq!(c.mode(), Mode::Balance);
    assert_eq!(c.sitdown_state(), SitDownState::Idle);
}

#[test]
fn a_lost_hip_cuts_the_torque_at_once_a_lost_wheel_sits_down() {
    for (device, sits) in [(2usize, false), (4usize, true)] {
        let mut c = Controller::default();
        let mut f = standing_frame();
        run(&mut c, &f, &enabled(), 50);
        f.fresh[device] = false;
        let (a, _) = run(&mut c, &f, &enabled(), 15);
        assert_eq!(c.mode(), Mode::Fault);
        assert_eq!(c.sitdown_state().drives_motors(), sits, "device {device}");
        assert_eq!(a.torque_nm.iter().any(|v| *v != 0.0), sits, "device {device}");
    }
}

#[test]
fn without_the_knob_disable_cuts_the_torque_at_once() {
    let mut cfg = ControllerConfig::default();
    cfg.sitdown.enabled = false;
    let mut c = Controller::new(cfg);
    let f = standing_frame();
    run(&mut c, &f, &enabled(), 50);
    let (a, _) = step(&mut c, &f, &Command::default(), DT);
    assert_eq!(a.torque_nm, [0.0; MOTORS]);
}

#[test]
fn a_huge_command_is_governed_in_the_telemetry() {
    let mut c = Controller::default();
    let f = standing_frame();
    run(&mut c, &f, &enabled(), 50);
    let cmd = Command { speed_m_s: 1.0e6, yaw_rate_rad_s: -1.0e6, ..enabled() };
    let (_, t) = run(&mut c, &f, &cmd, 20);
    let ch = t.chassis;
    assert_eq!(ch.gov_limited, 1.0);
    let b = c.config().robot.half_track_m;
    assert!(ch.gov_speed_cmd_m_s.abs() + b * ch.yaw_rate_ref_rad_s.abs() <= ch.gov_speed_max_m_s * 1.0001);
    assert!(ch.gov_speed_max_m_s > 0.0 && ch.gov_accel_max_m_s2 > 0.0 && ch.gov_lateral_max_m_s2 > 0.0);
}

#[test]
fn the_law_feeds_back_its_own_last_commands_with_the_history_gains() {
    // dlqr (#17): the delay-aware design's terms on u_{k−1} are −K_h·(last wheel torque, last
    // virtual hip torque) of the same leg, at the design's period — and nothing at another.
    let mut c = Controller::default();
    let mut f = standing_frame();
    f.imu.gyro_rad_s[1] = -0.2; // a pitch rate, so that the law commands something
    let mut prev = step(&mut c, &f, &enabled(), DT).1;
    for _ in 0..5 {
        let t = step(&mut c, &f, &enabled(), DT).1;
        let k = c.config().gains.eval(t.legs[0].l0_m).k_history;
        for (leg, was) in t.legs.iter().zip(&prev.legs) {
            let want_t = -(k[0][0] * was.t_wheel_nm + k[0][1] * was.tp_nm);
            let want_tp = -(k[1][0] * was.t_wheel_nm + k[1][1] * was.tp_nm);
            assert!(was.t_wheel_nm.abs() > 0.01, "the law commanded nothing: {}", was.t_wheel_nm);
            assert!((leg.t_history_nm - want_t).abs() < 1e-3, "{} vs {want_t}", leg.t_history_nm);
            assert!((leg.tp_history_nm - want_tp).abs() < 1e-3, "{} vs {want_tp}", leg.tp_history_nm);
        }
        prev = t;
    }
    let t = step(&mut c, &f, &enabled(), 0.5 * DT).1;
    assert_eq!((t.legs[0].t_history_nm, t.legs[1].tp_history_nm), (0.0, 0.0), "not at the design period");
}

/// rest (#17): how far the pitch reference moves in 0.25 s standing 0.01 rad off its set point.
fn trim_step_rad(c: &mut Controller, f: &SensorFrame) -> f32 {
    let mut tilted = *f;
    tilted.imu.quat_wxyz = [libm::cosf(-0.005), 0.0, libm::sinf(-0.005), 0.0]; // 0.01 rad nose-up
    let (_, before) = run(c, &tilted, &enabled(), 1);
    let (_, after) = run(c, &tilted, &enabled(), 125);
    (after.chassis.pitch_ref_rad - before.chassis.pitch_ref_rad).abs()
}

#[test]
fn the_pitch_trim_settles_fast_after_the_stand_up_then_slowly() {
    let settle = ControllerConfig::default().trim_settle;
    let slow_ki = ControllerConfig::default().pitch_trim_pid.ki;
    // 1 s after the stand-up, standing still: the settling rate.
    let mut c = Controller::default();
    let f = rolling(&mut c, 0.0);
    let fast = trim_step_rad(&mut c, &f);
    assert!((fast - settle.ki_per_s * 0.01 * 0.25).abs() < 0.1 * fast, "settling: {fast} rad in 0.25 s");
    // Past the settling time: the slow rate.
    run(&mut c, &f, &enabled(), (settle.settle_s / DT) as usize);
    let slow = trim_step_rad(&mut c, &f);
    assert!((slow - slow_ki * 0.01 * 0.25).abs() < 0.1 * slow, "settled: {slow} rad in 0.25 s");
    // A drive command ends the settling, also when the robot is still again within its time.
    let mut c = Controller::default();
    let f = rolling(&mut c, 0.0);
    run(&mut c, &f, &Command { speed_m_s: 0.5, ..enabled() }, 50);
    run(&mut c, &f, &enabled(), 250);
    let after_drive = trim_step_rad(&mut c, &f);
    assert!((after_drive - slow_ki * 0.01 * 0.25).abs() < 0.1 * after_drive, "after a drive: {after_drive} rad");
}
