//! Offline monitor tests: start offline, time-outs, levels, wrap-around,
//! reminder patterns.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::panic, clippy::float_cmp)]

use super::*;
use proptest::prelude::*;

fn see_all(m: &mut DeviceMonitor, now_us: u32) {
    for d in Device::ALL {
        m.mark_seen(d, now_us);
    }
}

#[test]
fn devices_start_offline_until_seen() {
    let mut m = DeviceMonitor::default();
    let r = m.update(0);
    assert_eq!(r.offline_count, 8);
    assert_eq!(r.offline_mask, 0xFF);
    assert_eq!(r.highest_level, WarningLevel::Critical);
    // first device (in order) at the highest level: the left wheel.
    assert_eq!(r.worst_device, Some(Device::LeftWheel));
    assert_eq!(r.reminder.beep_count, 5);
    assert_eq!(r.reminder.rgb, Rgb { r: 255, g: 0, b: 0 });
    assert!(!m.is_online(Device::Imu));
    assert_eq!(m.since_seen_us(Device::Imu, 0), None);

    see_all(&mut m, 1_000);
    let r = m.update(1_500);
    assert!(r.all_online());
    assert_eq!(r, OfflineReport { reminder: Reminder::ALL_ONLINE, ..OfflineReport::ALL_ONLINE });
    assert_eq!(m.since_seen_us(Device::Imu, 1_500), Some(500));
}

#[test]
fn a_device_times_out_after_its_timeout_and_stays_offline() {
    let mut m = DeviceMonitor::default();
    see_all(&mut m, 0);
    // IMU timeout 10 ms: at exactly 10 ms still online, just after offline.
    for d in Device::ALL {
        if d != Device::Imu {
            m.mark_seen(d, 10_000);
        }
    }
    assert!(m.update(10_000).all_online());
    let r = m.update(10_001);
    assert_eq!(r.offline_devices().collect::<Vec<_>>(), vec![Device::Imu]);
    assert_eq!((r.offline_count, r.highest_level, r.worst_device), (1, WarningLevel::Critical, Some(Device::Imu)));
    assert_eq!(r.reminder.beep_count, Device::Imu.number());
    // Offline is sticky: a stale timestamp that looks recent again after the
    // clock wraps (2^32 µs later) does not bring it back.
    let r = m.update(10_001u32.wrapping_add(u32::MAX));
    assert!(r.is_offline(Device::Imu));
    m.mark_seen(Device::Imu, 20_000);
    assert!(!m.update(20_000).is_offline(Device::Imu));
}

#[test]
fn highest_level_and_count_over_several_devices() {
    let mut m = DeviceMonitor::default();
    see_all(&mut m, 0);
    m.mark_seen(Device::LeftWheel, 40_000);
    m.mark_seen(Device::RightWheel, 40_000);
    m.mark_seen(Device::Imu, 40_000);
    // hips (20 ms, severe) and remote (50 ms, degraded) silent since 0.
    let r = m.update(30_000);
    assert_eq!(r.offline_count, 4);
    assert_eq!(r.offline_mask, 0b0000_1111);
    assert_eq!((r.highest_level, r.worst_device), (WarningLevel::Severe, Some(Device::LeftHipA)));
    assert_eq!(r.reminder, Reminder::for_level(WarningLevel::Severe, Some(Device::LeftHipA)));
    m.mark_seen(Device::Imu, 45_000);
    let r = m.update(50_001);
    assert_eq!(r.offline_count, 5);
    assert!(r.is_offline(Device::Remote));
    assert_eq!(r.highest_level, WarningLevel::Severe);
    assert_eq!(m.report(), r);
    // only the remote left offline -> degraded, 8 beeps, yellow.
    for d in [Device::LeftHipA, Device::LeftHipE, Device::RightHipA, Device::RightHipE] {
        m.mark_seen(d, 50_001);
    }
    let r = m.update(50_002);
    assert_eq!((r.offline_count, r.highest_level, r.worst_device), (1, WarningLevel::Degraded, Some(Device::Remote)));
    assert_eq!(r.reminder.beep_count, 8);
    assert_eq!(r.reminder.rgb, Rgb { r: 255, g: 160, b: 0 });
}

#[test]
fn disabled_devices_are_never_reported() {
    let cfg = MonitorConfig::DEFAULT
        .with(Device::Remote, DeviceConfig { timeout_us: 50_000, level: WarningLevel::Degraded, enabled: false });
    let mut m = DeviceMonitor::new(cfg);
    for d in Device::ALL {
        if d != Device::Remote {
            m.mark_seen(d, 0);
        }
    }
    assert!(m.update(1).all_online());
    assert!(!m.is_online(Device::Remote));
    assert!(!m.config().get(Device::Remote).enabled);
}

#[test]
fn wrap_around_of_the_microsecond_clock() {
    let mut m = DeviceMonitor::default();
    let t0 = u32::MAX - 5_000; // 5 ms before the wrap
    see_all(&mut m, t0);
    // 9 ms later, across the wrap: all still online (shortest timeout 10 ms).
    assert!(m.update(t0.wrapping_add(9_000)).all_online());
    assert_eq!(m.since_seen_us(Device::Imu, t0.wrapping_add(9_000)), Some(9_000));
    // 10.001 ms later: the IMU is offline.
    assert!(m.update(t0.wrapping_add(10_001)).is_offline(Device::Imu));
}

#[test]
fn a_timestamp_slightly_after_now_counts_as_just_seen() {
    let mut m = DeviceMonitor::default();
    see_all(&mut m, 1_000_100);
    assert!(m.update(1_000_000).all_online());
    assert_eq!(elapsed_us(1_000_000, 1_000_100), 0);
    assert_eq!(elapsed_us(5, u32::MAX), 6);
}

#[test]
fn reminder_patterns() {
    // steady green, silent
    let r = Reminder::ALL_ONLINE;
    for t in [0u32, 123_456, 999_999_999] {
        assert_eq!(r.output_at(t), ReminderOutput { buzzer_on: false, led: Rgb { r: 0, g: 255, b: 0 } });
    }
    // critical, 3 beeps: on 0–100, 250–350, 500–600 ms, silent 750–1750, repeat at 1750.
    let r = Reminder::for_level(WarningLevel::Critical, Some(Device::RightHipA));
    assert_eq!(r.beep_count, 3);
    let on = |ms: u32| r.output_at(ms * 1000).buzzer_on;
    assert!(on(0) && on(99) && !on(100) && !on(249) && on(250) && on(599) && !on(600));
    assert!(!on(750) && !on(1749) && on(1750) && on(1750 + 250));
    // red blinking at 100 ms: lit 0–49, dark 50–99.
    assert_eq!(r.output_at(10_000).led, Rgb { r: 255, g: 0, b: 0 });
    assert_eq!(r.output_at(60_000).led, Rgb::OFF);
    // info: no beeps, blue blink 1 s.
    let r = Reminder::for_level(WarningLevel::Info, Some(Device::Remote));
    assert_eq!(r.beep_count, 0);
    assert!(!r.output_at(0).buzzer_on);
    assert_eq!(r.output_at(400_000).led, Rgb { r: 0, g: 0, b: 255 });
    assert_eq!(r.output_at(600_000).led, Rgb::OFF);
}

#[test]
fn device_names_and_indices() {
    for (i, d) in Device::ALL.iter().enumerate() {
        assert_eq!(d.index(), i);
        assert_eq!(Device::from_index(i), Some(*d));
        assert_eq!(usize::from(d.number()), i + 1);
    }
    assert_eq!(Device::from_index(8), None);
    assert_eq!(Device::LeftHipA.name(), "left_hip_a");
    assert_eq!(Device::Remote.name(), "remote");
    assert_eq!(WarningLevel::Critical.name(), "critical");
    assert!(WarningLevel::Critical > WarningLevel::Severe && WarningLevel::Info > WarningLevel::None);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    /// Against a simple model: online iff seen and (now − last) ≤ timeout at
    /// every update since, for arbitrary event sequences and a clock that
    /// starts anywhere (including just before the wrap).
    #[test]
    fn matches_a_reference_model(
        start in any::<u32>(),
        events in proptest::collection::vec((0u8..9, 0u32..30_000), 1..200),
    ) {
        let mut m = DeviceMonitor::default();
        let mut model: [Option<u32>; DEVICE_COUNT] = [None; DEVICE_COUNT];
        let mut now = start;
        for (what, dt) in events {
            now = now.wrapping_add(dt);
            if let Some(d) = Device::from_index(usize::from(what)) {
                m.mark_seen(d, now);
                model[d.index()] = Some(now);
            } else {
                let r = m.update(now);
                let mut count = 0;
                let mut highest = WarningLevel::None;
                for d in Device::ALL {
                    let cfg = MonitorConfig::DEFAULT.get(d);
                    let online = match model[d.index()] {
                        Some(t) if now.wrapping_sub(t) <= cfg.timeout_us => true,
                        _ => { model[d.index()] = None; false }
                    };
                    prop_assert_eq!(r.is_offline(d), !online, "{}", d.name());
                    if !online {
                        count += 1;
                        highest = highest.max(cfg.level);
                    }
                }
                prop_assert_eq!(r.offline_count, count);
                prop_assert_eq!(r.highest_level, highest);
                prop_assert_eq!(r.offline_mask.count_ones(), u32::from(r.offline_count));
            }
        }
    }
}
