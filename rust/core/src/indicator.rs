//! What the buzzer and the RGB LED show, in priority order:
//!
//! 1. a device offline — the device monitor's reminder (`devices::Reminder`);
//! 2. the flash configuration rejected at boot — [`CONFIG_CORRUPT`]: magenta,
//!    blinking every 200 ms, 10 beeps per group;
//! 3. the hip calibration — running: cyan blinking every 250 ms, silent;
//!    done: cyan steady, one beep; failed: cyan blinking every 100 ms, 3 beeps;
//! 4. a leg off the ground while the chassis drives — the seed's continuous
//!    off-ground tone (`buzzer_on(25, 10000)`, [`OFF_GROUND_TONE`]) under the
//!    steady green LED;
//! 5. otherwise steady green, silent.

use crate::calibration::CalibrationState;
use crate::config_store::StoreStatus;
use crate::devices::{OfflineReport, Reminder, ReminderOutput, Rgb, WarningLevel};

/// The seed's buzzer setting for the off-ground tone: TIM4 prescaler and
/// compare value of `buzzer_on(psc, pwm)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BuzzerTone {
    /// Timer prescaler.
    pub psc: u16,
    /// Compare value (pulse width in timer counts).
    pub pwm: u16,
}

impl BuzzerTone {
    /// Tone frequency (Hz) on a timer clocked at `timer_clock_hz` with
    /// `period_counts` counts per PWM period (ARR + 1).
    pub const fn frequency_hz(&self, timer_clock_hz: u32, period_counts: u32) -> u32 {
        let period = if period_counts == 0 { 1 } else { period_counts };
        timer_clock_hz / (self.psc as u32 + 1) / period
    }

    /// Duty cycle (per mille) for `period_counts` counts per period.
    pub const fn duty_permille(&self, period_counts: u32) -> u32 {
        let period = if period_counts == 0 { 1 } else { period_counts };
        let d = self.pwm as u32 * 1000 / period;
        if d > 1000 {
            1000
        } else {
            d
        }
    }
}

/// `buzzer_on(25, 10000)` while a leg is off the ground.
pub const OFF_GROUND_TONE: BuzzerTone = BuzzerTone { psc: 25, pwm: 10_000 };

/// Configuration rejected at boot (CRC, magic, version or value).
pub const CONFIG_CORRUPT: Reminder =
    Reminder { beep_count: 10, rgb: Rgb { r: 255, g: 0, b: 255 }, blink_period_ms: 200 };
/// Hip calibration running.
pub const CALIBRATING: Reminder = Reminder { beep_count: 0, rgb: Rgb { r: 0, g: 255, b: 255 }, blink_period_ms: 250 };
/// Hip calibration verified and stored.
pub const CALIBRATED: Reminder = Reminder { beep_count: 1, rgb: Rgb { r: 0, g: 255, b: 255 }, blink_period_ms: 0 };
/// Hip calibration failed.
pub const CALIBRATION_FAILED: Reminder =
    Reminder { beep_count: 3, rgb: Rgb { r: 0, g: 255, b: 255 }, blink_period_ms: 100 };

/// Which source the indication comes from (highest priority first).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Source {
    /// A device is offline.
    Offline,
    /// The flash configuration was rejected.
    ConfigCorrupt,
    /// The hip calibration.
    Calibration,
    /// A leg is off the ground.
    OffGround,
    /// Nothing to report.
    AllGood,
}

/// The state the indication is chosen from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// The device monitor's report this period.
    pub offline: OfflineReport,
    /// What the boot-time configuration read found.
    pub store: StoreStatus,
    /// The hip calibration.
    pub calibration: CalibrationState,
    /// The controller drives the motors and a leg is not grounded
    /// (telemetry `grounded_l`/`grounded_r`).
    pub leg_off_ground: bool,
}

/// Buzzer and LED for one period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Indication {
    /// Where it comes from.
    pub source: Source,
    /// LED pattern and beeps.
    pub reminder: Reminder,
    /// A continuous tone instead of the beeps (the off-ground reminder).
    pub tone: Option<BuzzerTone>,
}

impl Indication {
    /// LED and beeps at `now_us` (the tone, if any, is on all the time).
    pub fn output_at(&self, now_us: u32) -> ReminderOutput {
        self.reminder.output_at(now_us)
    }
}

/// The indication of `inputs`, by the priority of the module docs.
pub fn indicate(inputs: &Inputs) -> Indication {
    let of = |source, reminder| Indication { source, reminder, tone: None };
    if inputs.offline.highest_level > WarningLevel::None {
        return of(Source::Offline, inputs.offline.reminder);
    }
    if matches!(inputs.store, StoreStatus::Corrupt(_)) {
        return of(Source::ConfigCorrupt, CONFIG_CORRUPT);
    }
    match inputs.calibration {
        CalibrationState::Idle | CalibrationState::Armed { .. } => {}
        CalibrationState::Done { .. } => return of(Source::Calibration, CALIBRATED),
        CalibrationState::Failed(_) => return of(Source::Calibration, CALIBRATION_FAILED),
        _ => return of(Source::Calibration, CALIBRATING),
    }
    if inputs.leg_off_ground {
        return Indication { source: Source::OffGround, reminder: Reminder::ALL_ONLINE, tone: Some(OFF_GROUND_TONE) };
    }
    of(Source::AllGood, Reminder::ALL_ONLINE)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::calibration::CalibrationError;
    use crate::config_store::StoreError;
    use crate::devices::{Device, DeviceMonitor, MonitorConfig};

    fn all_online() -> OfflineReport {
        let mut m = DeviceMonitor::new(MonitorConfig::DEFAULT);
        for d in Device::ALL {
            m.mark_seen(d, 0);
        }
        m.update(1000)
    }

    fn quiet() -> Inputs {
        Inputs {
            offline: all_online(),
            store: StoreStatus::Loaded,
            calibration: CalibrationState::Idle,
            leg_off_ground: false,
        }
    }

    #[test]
    fn off_ground_tone_only_when_nothing_else_is_wrong() {
        assert_eq!(indicate(&quiet()).source, Source::AllGood);
        assert_eq!(indicate(&quiet()).tone, None);
        let air = Inputs { leg_off_ground: true, ..quiet() };
        let i = indicate(&air);
        assert_eq!((i.source, i.tone), (Source::OffGround, Some(OFF_GROUND_TONE)));
        assert_eq!(OFF_GROUND_TONE, BuzzerTone { psc: 25, pwm: 10_000 });
        // On the C board's TIM4 (84 MHz, ARR 20 999): 153 Hz at 47.6 % duty.
        assert_eq!(OFF_GROUND_TONE.frequency_hz(84_000_000, 21_000), 153);
        assert_eq!(OFF_GROUND_TONE.duty_permille(21_000), 476);
        assert_eq!(OFF_GROUND_TONE.duty_permille(5_000), 1000);
        // Below the offline reminders: a lost remote wins, with its beeps and no tone.
        let mut m = DeviceMonitor::new(MonitorConfig::DEFAULT);
        for d in Device::ALL.into_iter().filter(|d| *d != Device::Remote) {
            m.mark_seen(d, 0);
        }
        let lost = Inputs { offline: m.update(1000), ..air };
        let i = indicate(&lost);
        assert_eq!((i.source, i.tone), (Source::Offline, None));
        assert_eq!(i.reminder.beep_count, Device::Remote.number());
    }

    #[test]
    fn priority_order() {
        let corrupt = StoreStatus::Corrupt(StoreError::Magic);
        let failed = CalibrationState::Failed(CalibrationError::NotStill);
        let everything = Inputs { store: corrupt, calibration: failed, leg_off_ground: true, ..quiet() };
        assert_eq!(indicate(&everything).source, Source::ConfigCorrupt);
        assert_eq!(indicate(&everything).reminder, CONFIG_CORRUPT);
        let cal = Inputs { store: StoreStatus::Empty, ..everything };
        assert_eq!(indicate(&cal).reminder, CALIBRATION_FAILED);
        let running = Inputs { calibration: CalibrationState::Zeroing, ..cal };
        assert_eq!(indicate(&running).reminder, CALIBRATING);
        let done = Inputs { calibration: CalibrationState::Done { zero_rad: [0.0; 4] }, ..cal };
        assert_eq!(indicate(&done).reminder, CALIBRATED);
        let armed = Inputs { calibration: CalibrationState::Armed { held_s: 1.0 }, ..cal };
        assert_eq!(indicate(&armed).source, Source::OffGround);
        // The corrupt pattern is distinct from every device's and from all-online.
        for d in Device::ALL {
            assert_ne!(CONFIG_CORRUPT.beep_count, d.number());
        }
        assert!(indicate(&everything).output_at(0).buzzer_on);
    }
}
