#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]

use super::*;
use proptest::prelude::*;

const DT: f32 = 0.002;

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-5
}

/// A remote with S2 in `right`, S1 in `left`, sticks centred.
fn remote(left: Switch, right: Switch) -> RemoteState {
    RemoteState { switch_left: left, switch_right: right, ..RemoteState::NEUTRAL }
}

/// A mapper that saw S2 down, then `state` once.
fn armed_with(state: &RemoteState) -> (RemoteMapper, Command) {
    let mut m = RemoteMapper::default();
    m.update(Some(&remote(Switch::Down, Switch::Down)), DT);
    let c = m.update(Some(state), DT);
    (m, c)
}

#[test]
fn starts_released_disarmed_with_default_leg() {
    let m = RemoteMapper::default();
    assert_eq!(m.link(), Link::Released);
    assert!(!m.armed());
    let c = m.command();
    assert!(!c.enable && !c.jump && c.turn_compensation);
    assert_eq!((c.speed_m_s, c.yaw_rate_rad_s, c.pitch_rad, c.roll_rad), (0.0, 0.0, 0.0, 0.0));
    assert_eq!(c.leg_length_m, ROBOT.standing_l0_m);
    assert_eq!(Link::Holding.name(), "holding");
}

#[test]
fn right_switch_enables_only_after_being_seen_down() {
    let mut m = RemoteMapper::default();
    // Transmitter left in "middle" at power-up: no enable.
    for _ in 0..10 {
        assert!(!m.update(Some(&remote(Switch::Down, Switch::Middle)), DT).enable);
    }
    assert!(!m.update(Some(&remote(Switch::Down, Switch::Down)), DT).enable);
    assert!(m.armed());
    assert!(m.update(Some(&remote(Switch::Down, Switch::Middle)), DT).enable);
    assert!(m.update(Some(&remote(Switch::Down, Switch::Up)), DT).enable);
    assert!(!m.update(Some(&remote(Switch::Down, Switch::Down)), DT).enable);
    assert_eq!(m.link(), Link::Online);
}

#[test]
fn deadband_shape() {
    let m = RemoteMapper::default();
    assert_eq!(m.shape(0.05), 0.0);
    assert_eq!(m.shape(-0.04), 0.0);
    assert!(close(m.shape(0.525), 0.5));
    assert!(close(m.shape(-0.525), -0.5));
    assert_eq!(m.shape(1.0), 1.0);
    assert_eq!(m.shape(-1.0), -1.0);
    assert_eq!(m.shape(3.0), 1.0);
    assert_eq!(m.shape(f32::NAN), 0.0);
}

#[test]
fn right_stick_y_drives_up_to_1_5_m_s() {
    let base = remote(Switch::Down, Switch::Middle);
    let (_, c) = armed_with(&RemoteState { right_y: 1.0, ..base });
    assert_eq!(c.speed_m_s, 1.5);
    let (_, c) = armed_with(&RemoteState { right_y: -0.525, ..base });
    assert!(close(c.speed_m_s, -0.75));
    let (_, c) = armed_with(&RemoteState { right_y: 0.03, ..base });
    assert_eq!(c.speed_m_s, 0.0);
    // Keyboard W is full speed; W with the stick back cancels.
    let (_, c) = armed_with(&RemoteState { keys: keys::W, ..base });
    assert_eq!(c.speed_m_s, 1.5);
    let (_, c) = armed_with(&RemoteState { keys: keys::S, right_y: 1.0, ..base });
    assert_eq!(c.speed_m_s, 0.0);
}

#[test]
fn right_stick_x_right_turns_right_with_negative_yaw_rate() {
    let base = remote(Switch::Down, Switch::Middle);
    let (_, c) = armed_with(&RemoteState { right_x: 1.0, ..base });
    assert_eq!(c.yaw_rate_rad_s, -3.0);
    let (_, c) = armed_with(&RemoteState { right_x: -0.525, ..base });
    assert!(close(c.yaw_rate_rad_s, 1.5));
    let (_, c) = armed_with(&RemoteState { keys: keys::A, ..base });
    assert_eq!(c.yaw_rate_rad_s, 3.0);
    let (_, c) = armed_with(&RemoteState { keys: keys::D, ..base });
    assert_eq!(c.yaw_rate_rad_s, -3.0);
}

#[test]
fn left_stick_y_integrates_leg_length_at_0_2_m_s_within_the_gain_range() {
    let up = RemoteState { left_y: 1.0, ..remote(Switch::Down, Switch::Middle) };
    let (mut m, c) = armed_with(&up);
    assert!(close(c.leg_length_m, ROBOT.standing_l0_m + 0.2 * DT));
    // 0.25 s at full deflection: +0.05 m (one more period already ran).
    for _ in 0..124 {
        m.update(Some(&up), DT);
    }
    assert!(close(m.command().leg_length_m, ROBOT.standing_l0_m + 0.05), "{}", m.command().leg_length_m);
    // Saturates at the table's maximum.
    for _ in 0..1000 {
        m.update(Some(&up), DT);
    }
    assert_eq!(m.command().leg_length_m, GAINS.l0_max_m);
    let down = RemoteState { left_y: -1.0, ..up };
    for _ in 0..1000 {
        m.update(Some(&down), DT);
    }
    assert_eq!(m.command().leg_length_m, GAINS.l0_min_m);
    // S1 up is a leg-height mode too; Shift raises from the keyboard.
    let shift = RemoteState { keys: keys::SHIFT, ..remote(Switch::Up, Switch::Middle) };
    m.update(Some(&shift), 0.05);
    assert!(close(m.command().leg_length_m, GAINS.l0_min_m + 0.01));
    // Held while S1 is in the posture mode.
    let posture = RemoteState { left_y: 1.0, ..remote(Switch::Middle, Switch::Middle) };
    let before = m.command().leg_length_m;
    m.update(Some(&posture), 0.05);
    assert_eq!(m.command().leg_length_m, before);
}

#[test]
fn another_robot_gets_its_own_leg_range_and_standing_leg() {
    let robot = RobotParams { standing_l0_m: 0.15, ..ROBOT };
    let gains = GainTable { l0_min_m: 0.09, l0_max_m: 0.2, ..GAINS };
    let cfg = RemoteMapConfig::for_robot(&robot, &gains);
    assert_eq!((cfg.leg_min_m, cfg.leg_max_m, cfg.leg_start_m), (0.09, 0.2, 0.15));
    assert_eq!(
        RemoteMapConfig { leg_min_m: 0.0, leg_max_m: 0.0, leg_start_m: 0.0, ..cfg },
        RemoteMapConfig { leg_min_m: 0.0, leg_max_m: 0.0, leg_start_m: 0.0, ..RemoteMapConfig::DEFAULT }
    );
    let mut m = RemoteMapper::new(cfg);
    assert_eq!(m.command().leg_length_m, 0.15);
    m.update(Some(&remote(Switch::Down, Switch::Down)), DT);
    let up = RemoteState { left_y: 1.0, ..remote(Switch::Down, Switch::Middle) };
    for _ in 0..1000 {
        m.update(Some(&up), DT);
    }
    assert_eq!(m.command().leg_length_m, 0.2);
}

#[test]
fn posture_mode_sets_pitch_and_roll_at_a_bounded_rate() {
    let s = RemoteState { left_y: 1.0, left_x: 1.0, ..remote(Switch::Middle, Switch::Middle) };
    let (mut m, c) = armed_with(&s);
    // First period: rate limited to 1 rad/s.
    assert!(close(c.pitch_rad, 1.0 * DT) && close(c.roll_rad, 1.0 * DT));
    for _ in 0..200 {
        m.update(Some(&s), DT);
    }
    let c = m.command();
    assert!(close(c.pitch_rad, 0.25) && close(c.roll_rad, 0.15), "{c:?}");
    // Back to the leg mode: both return to 0.
    for _ in 0..200 {
        m.update(Some(&remote(Switch::Down, Switch::Middle)), DT);
    }
    assert_eq!((m.command().pitch_rad, m.command().roll_rad), (0.0, 0.0));
}

#[test]
fn keyboard_trims_pitch() {
    let r = RemoteState { keys: keys::R, ..remote(Switch::Down, Switch::Middle) };
    let (mut m, _) = armed_with(&r);
    for _ in 0..99 {
        m.update(Some(&r), DT);
    }
    // 100 periods of R at 0.5 rad/s: 0.1 rad.
    assert!(close(m.command().pitch_rad, 0.1), "{}", m.command().pitch_rad);
    let v = RemoteState { keys: keys::V, ..r };
    for _ in 0..2000 {
        m.update(Some(&v), DT);
    }
    assert!(close(m.command().pitch_rad, -0.25));
}

#[test]
fn jump_fires_once_on_s1_middle_to_up_or_key_f() {
    let mid = remote(Switch::Middle, Switch::Middle);
    let up = remote(Switch::Up, Switch::Middle);
    let (mut m, c) = armed_with(&mid);
    assert!(!c.jump);
    assert!(m.update(Some(&up), DT).jump);
    assert!(!m.update(Some(&up), DT).jump, "one period only");
    // Down -> up is not an edge the switch can make; down -> middle is not a jump.
    assert!(!m.update(Some(&remote(Switch::Down, Switch::Middle)), DT).jump);
    assert!(!m.update(Some(&mid), DT).jump);
    let f = RemoteState { keys: keys::F, ..mid };
    assert!(m.update(Some(&f), DT).jump);
    assert!(!m.update(Some(&f), DT).jump);
    assert!(!m.update(Some(&mid), DT).jump);
    assert!(m.update(Some(&f), DT).jump);
}

#[test]
fn no_jump_edge_across_an_outage() {
    let (mut m, _) = armed_with(&remote(Switch::Middle, Switch::Middle));
    m.update(None, DT);
    assert!(!m.update(Some(&remote(Switch::Up, Switch::Middle)), DT).jump);
}

#[test]
fn turn_compensation_is_on() {
    let (_, c) = armed_with(&remote(Switch::Down, Switch::Middle));
    assert!(c.turn_compensation);
}

#[test]
fn offline_ramps_to_zero_then_disables_after_2_s() {
    let s = RemoteState { right_y: 1.0, right_x: -1.0, ..remote(Switch::Down, Switch::Middle) };
    let (mut m, c) = armed_with(&s);
    assert_eq!((c.speed_m_s, c.yaw_rate_rad_s), (1.5, 3.0));
    let leg = c.leg_length_m;
    let c = m.update(None, DT);
    assert_eq!(m.link(), Link::Holding);
    assert!(close(c.speed_m_s, 1.5 - 1.5 * DT) && close(c.yaw_rate_rad_s, 3.0 - 6.0 * DT));
    assert!(c.enable && !c.jump);
    // 0.5 s offline: speed 0.75, yaw 0.
    for _ in 0..249 {
        m.update(None, DT);
    }
    let c = m.command();
    assert!(close(c.speed_m_s, 0.75) && c.yaw_rate_rad_s == 0.0, "{c:?}");
    // 1.0 s: stopped, still enabled.
    for _ in 0..250 {
        m.update(None, DT);
    }
    assert!(m.command().speed_m_s == 0.0 && m.command().enable);
    // Just before 2 s: still enabled; at 2 s: released and disarmed.
    for _ in 0..499 {
        m.update(None, DT);
    }
    assert!(m.command().enable, "1.998 s offline");
    let c = m.update(None, DT);
    assert!(!c.enable);
    assert_eq!(m.link(), Link::Released);
    assert!(!m.armed());
    assert_eq!(c.leg_length_m, leg);
    // Back online with S2 still in middle: stays off until S2 goes down.
    assert!(!m.update(Some(&remote(Switch::Down, Switch::Middle)), DT).enable);
    m.update(Some(&remote(Switch::Down, Switch::Down)), DT);
    assert!(m.update(Some(&remote(Switch::Down, Switch::Middle)), DT).enable);
}

#[test]
fn short_outage_resumes_without_rearming() {
    let (mut m, _) = armed_with(&remote(Switch::Down, Switch::Middle));
    for _ in 0..500 {
        assert!(m.update(None, DT).enable);
    }
    assert!(m.update(Some(&remote(Switch::Down, Switch::Middle)), DT).enable);
    assert_eq!(m.link(), Link::Online);
}

#[test]
fn bad_dt_integrates_nothing() {
    let up = RemoteState { left_y: 1.0, ..remote(Switch::Down, Switch::Middle) };
    let (mut m, c) = armed_with(&up);
    for dt in [f32::NAN, -1.0, 0.0, f32::NEG_INFINITY] {
        assert_eq!(m.update(Some(&up), dt).leg_length_m, c.leg_length_m);
    }
    // A huge dt counts as MAX_DT_S.
    assert!(close(m.update(Some(&up), 1e9).leg_length_m, c.leg_length_m + 0.2 * MAX_DT_S));
}

fn state_strategy() -> impl Strategy<Value = Option<RemoteState>> {
    let sw = || prop_oneof![Just(Switch::Up), Just(Switch::Middle), Just(Switch::Down)];
    proptest::option::weighted(
        0.8,
        (proptest::array::uniform4(-1.0f32..=1.0), sw(), sw(), any::<u16>()).prop_map(|(st, l, r, k)| RemoteState {
            right_x: st[0],
            right_y: st[1],
            left_x: st[2],
            left_y: st[3],
            switch_left: l,
            switch_right: r,
            keys: k,
            ..RemoteState::NEUTRAL
        }),
    )
}

proptest! {
    #[test]
    fn every_command_is_finite_and_within_bounds(
        seq in proptest::collection::vec((state_strategy(), prop_oneof![Just(DT), -1.0f32..1.0]), 1..200)
    ) {
        let mut m = RemoteMapper::default();
        let c = RemoteMapConfig::DEFAULT;
        for (s, dt) in seq {
            let out = m.update(s.as_ref(), dt);
            prop_assert!(out.speed_m_s.abs() <= c.max_speed_m_s);
            prop_assert!(out.yaw_rate_rad_s.abs() <= c.max_yaw_rate_rad_s);
            prop_assert!(out.leg_length_m >= c.leg_min_m && out.leg_length_m <= c.leg_max_m);
            prop_assert!(out.pitch_rad.abs() <= c.max_pitch_rad + 1e-6);
            prop_assert!(out.roll_rad.abs() <= c.max_roll_rad + 1e-6);
            prop_assert!(out.turn_compensation);
            if s.is_none() {
                prop_assert!(!out.jump);
            }
        }
    }
}
