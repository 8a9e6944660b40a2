//! Device offline detection (the seed's `detect_task`).
//!
//! Every device that sends data (four CyberGear hip motors, two C620 wheel
//! ESCs, the IMU, the remote) is marked seen when a **good** frame of it
//! arrives ([`DeviceMonitor::mark_seen`]); each control period
//! [`DeviceMonitor::update`] marks offline every device not seen within its
//! timeout and returns an [`OfflineReport`]: which devices are offline, how
//! many, the highest warning level among them, and the buzzer/RGB
//! [`Reminder`] the firmware plays. As in the seed, every device starts
//! offline until first seen, and an offline device stays offline until it
//! is seen again.
//!
//! Time is a monotonic `u32` microsecond counter (a free-running 32-bit
//! timer, wraps every 71.6 min). Intervals are taken as the wrapping
//! difference read as `i32`, so wrap-around is harmless and a timestamp
//! slightly *after* `now` (a frame stamped in an interrupt between reading
//! the clock and calling `update`) counts as "just seen". `update` must run
//! at least once per 2³¹ µs (35 min) — it runs every millisecond.

/// Number of monitored devices.
pub const DEVICE_COUNT: usize = 8;

/// A monitored device. Names follow the MJCF joints (docs/conventions.md):
/// hip A is the rear hip, hip E the front hip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Device {
    /// Left rear hip CyberGear (CAN2).
    LeftHipA = 0,
    /// Left front hip CyberGear (CAN2).
    LeftHipE = 1,
    /// Right rear hip CyberGear (CAN2).
    RightHipA = 2,
    /// Right front hip CyberGear (CAN2).
    RightHipE = 3,
    /// Left wheel M3508 / C620 (CAN1).
    LeftWheel = 4,
    /// Right wheel M3508 / C620 (CAN1).
    RightWheel = 5,
    /// On-board IMU (BMI088).
    Imu = 6,
    /// DR16 remote receiver (DBUS).
    Remote = 7,
}

impl Device {
    /// All devices, in index order.
    pub const ALL: [Device; DEVICE_COUNT] = [
        Device::LeftHipA,
        Device::LeftHipE,
        Device::RightHipA,
        Device::RightHipE,
        Device::LeftWheel,
        Device::RightWheel,
        Device::Imu,
        Device::Remote,
    ];

    /// Index into per-device arrays, 0..8.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The device at `index`, if any.
    pub fn from_index(index: usize) -> Option<Device> {
        Device::ALL.get(index).copied()
    }

    /// Number the buzzer beeps for this device (index + 1).
    pub fn number(self) -> u8 {
        self as u8 + 1
    }

    /// Name as in the MJCF / logs (`"left_hip_a"`, …, `"remote"`).
    pub fn name(self) -> &'static str {
        match self {
            Device::LeftHipA => "left_hip_a",
            Device::LeftHipE => "left_hip_e",
            Device::RightHipA => "right_hip_a",
            Device::RightHipE => "right_hip_e",
            Device::LeftWheel => "left_wheel",
            Device::RightWheel => "right_wheel",
            Device::Imu => "imu",
            Device::Remote => "remote",
        }
    }
}

/// How bad it is that a device is offline. Ordered: `None < … < Critical`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum WarningLevel {
    /// Nothing offline.
    None = 0,
    /// Worth knowing, the robot works on.
    Info = 1,
    /// The robot can stand but not be driven (e.g. remote lost: hold still).
    Degraded = 2,
    /// The robot cannot keep its posture (a hip motor lost: lie down).
    Severe = 3,
    /// The robot cannot balance (IMU or a wheel lost: motors off).
    Critical = 4,
}

impl WarningLevel {
    /// Short name for logs.
    pub fn name(self) -> &'static str {
        match self {
            WarningLevel::None => "none",
            WarningLevel::Info => "info",
            WarningLevel::Degraded => "degraded",
            WarningLevel::Severe => "severe",
            WarningLevel::Critical => "critical",
        }
    }
}

/// Offline detection settings of one device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeviceConfig {
    /// Longest silence (µs) before the device counts as offline.
    pub timeout_us: u32,
    /// Warning level while offline.
    pub level: WarningLevel,
    /// A disabled device is never reported offline (e.g. no remote fitted).
    pub enabled: bool,
}

/// Settings of every device, indexed by [`Device::index`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MonitorConfig {
    /// Per-device settings.
    pub devices: [DeviceConfig; DEVICE_COUNT],
}

const fn cfg(timeout_us: u32, level: WarningLevel) -> DeviceConfig {
    DeviceConfig { timeout_us, level, enabled: true }
}

impl MonitorConfig {
    /// Defaults for the 1 kHz loop: motors and ESCs report every 1 ms (20
    /// missed frames = offline), the IMU is read every 1 ms (10 ms), the
    /// remote sends every 14 ms (50 ms ≈ 3 frames lost; DJI uses 30 ms).
    pub const DEFAULT: MonitorConfig = MonitorConfig {
        devices: [
            cfg(20_000, WarningLevel::Severe),
            cfg(20_000, WarningLevel::Severe),
            cfg(20_000, WarningLevel::Severe),
            cfg(20_000, WarningLevel::Severe),
            cfg(20_000, WarningLevel::Critical),
            cfg(20_000, WarningLevel::Critical),
            cfg(10_000, WarningLevel::Critical),
            cfg(50_000, WarningLevel::Degraded),
        ],
    };

    /// Settings of `device`.
    pub fn get(&self, device: Device) -> DeviceConfig {
        self.devices.get(device.index()).copied().unwrap_or(cfg(0, WarningLevel::Critical))
    }

    /// A copy with `device`'s settings replaced.
    pub fn with(mut self, device: Device, config: DeviceConfig) -> Self {
        if let Some(slot) = self.devices.get_mut(device.index()) {
            *slot = config;
        }
        self
    }
}

impl Default for MonitorConfig {
    fn default() -> Self {
        MonitorConfig::DEFAULT
    }
}

/// An RGB LED colour (0..=255 per channel).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Rgb {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
}

impl Rgb {
    /// LED off.
    pub const OFF: Rgb = Rgb { r: 0, g: 0, b: 0 };
}

/// Beep on-time of one beep (ms).
pub const BEEP_ON_MS: u32 = 100;
/// Gap after each beep (ms).
pub const BEEP_OFF_MS: u32 = 150;
/// Silence after a group of beeps before the group repeats (ms).
pub const BEEP_PAUSE_MS: u32 = 1000;

/// What the buzzer and the RGB LED show for a report, as data; the firmware
/// plays it with [`Reminder::output_at`].
///
/// | highest level | LED                          | buzzer                        |
/// |---------------|------------------------------|-------------------------------|
/// | none          | green, steady                | silent                        |
/// | info          | blue, blinks every 1 s       | silent                        |
/// | degraded      | yellow, blinks every 500 ms  | beeps the worst device's number |
/// | severe        | orange, blinks every 250 ms  | beeps the worst device's number |
/// | critical      | red, blinks every 100 ms     | beeps the worst device's number |
///
/// The number is [`Device::number`] (1 = left hip A … 8 = remote): beeps of
/// 100 ms every 250 ms, then 1 s of silence, repeated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Reminder {
    /// Beeps per group, 0 = silent.
    pub beep_count: u8,
    /// LED colour while lit.
    pub rgb: Rgb,
    /// Full blink period (ms): lit for the first half; 0 = steady.
    pub blink_period_ms: u16,
}

/// Buzzer and LED at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ReminderOutput {
    /// Buzzer sounding.
    pub buzzer_on: bool,
    /// LED colour (`Rgb::OFF` in the dark half of a blink).
    pub led: Rgb,
}

impl Reminder {
    /// Everything online: steady green, silent.
    pub const ALL_ONLINE: Reminder = Reminder { beep_count: 0, rgb: Rgb { r: 0, g: 255, b: 0 }, blink_period_ms: 0 };

    /// The pattern for `level`, beeping `device`'s number from `Degraded` up.
    pub fn for_level(level: WarningLevel, device: Option<Device>) -> Reminder {
        let beeps = device.map_or(0, Device::number);
        match level {
            WarningLevel::None => Reminder::ALL_ONLINE,
            WarningLevel::Info => Reminder { beep_count: 0, rgb: Rgb { r: 0, g: 0, b: 255 }, blink_period_ms: 1000 },
            WarningLevel::Degraded => {
                Reminder { beep_count: beeps, rgb: Rgb { r: 255, g: 160, b: 0 }, blink_period_ms: 500 }
            }
            WarningLevel::Severe => {
                Reminder { beep_count: beeps, rgb: Rgb { r: 255, g: 64, b: 0 }, blink_period_ms: 250 }
            }
            WarningLevel::Critical => {
                Reminder { beep_count: beeps, rgb: Rgb { r: 255, g: 0, b: 0 }, blink_period_ms: 100 }
            }
        }
    }

    /// Buzzer and LED at time `now_us` (any monotonic µs clock; the pattern
    /// is periodic, so the phase is taken from the clock itself).
    pub fn output_at(&self, now_us: u32) -> ReminderOutput {
        let t_ms = now_us / 1000;
        let led = if self.blink_period_ms == 0 {
            self.rgb
        } else {
            let period = u32::from(self.blink_period_ms);
            if t_ms % period < period / 2 {
                self.rgb
            } else {
                Rgb::OFF
            }
        };
        let buzzer_on = if self.beep_count == 0 {
            false
        } else {
            let beep_ms = BEEP_ON_MS + BEEP_OFF_MS;
            let group_ms = u32::from(self.beep_count) * beep_ms;
            let phase = t_ms % (group_ms + BEEP_PAUSE_MS);
            phase < group_ms && phase % beep_ms < BEEP_ON_MS
        };
        ReminderOutput { buzzer_on, led }
    }
}

/// What one [`DeviceMonitor::update`] found. Fixed size, `Copy`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct OfflineReport {
    /// Bit `Device::index()` set = that device is offline.
    pub offline_mask: u8,
    /// Number of offline devices.
    pub offline_count: u8,
    /// Highest warning level among the offline devices.
    pub highest_level: WarningLevel,
    /// The first device (in [`Device::ALL`] order) at the highest level.
    pub worst_device: Option<Device>,
    /// Buzzer/LED pattern to play.
    pub reminder: Reminder,
}

impl OfflineReport {
    /// Nothing offline.
    pub const ALL_ONLINE: OfflineReport = OfflineReport {
        offline_mask: 0,
        offline_count: 0,
        highest_level: WarningLevel::None,
        worst_device: None,
        reminder: Reminder::ALL_ONLINE,
    };

    /// `true` if `device` is offline.
    pub fn is_offline(&self, device: Device) -> bool {
        self.offline_mask & (1 << device.index()) != 0
    }

    /// `true` if no device is offline.
    pub fn all_online(&self) -> bool {
        self.offline_mask == 0
    }

    /// Offline flags indexed by [`Device::index`].
    pub fn offline_flags(&self) -> [bool; DEVICE_COUNT] {
        Device::ALL.map(|d| self.is_offline(d))
    }

    /// The offline devices, in index order.
    pub fn offline_devices(&self) -> impl Iterator<Item = Device> + '_ {
        Device::ALL.into_iter().filter(move |&d| self.is_offline(d))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct DeviceState {
    last_seen_us: u32,
    online: bool,
    ever_seen: bool,
}

const NEVER_SEEN: DeviceState = DeviceState { last_seen_us: 0, online: false, ever_seen: false };

/// Microseconds from `then_us` to `now_us` on a wrapping clock; 0 if `then`
/// is (slightly) after `now`.
pub fn elapsed_us(now_us: u32, then_us: u32) -> u32 {
    let d = now_us.wrapping_sub(then_us) as i32;
    d.max(0) as u32
}

/// The offline monitor. `const`-constructible, so firmware can keep it in a
/// `static`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeviceMonitor {
    config: MonitorConfig,
    states: [DeviceState; DEVICE_COUNT],
    report: OfflineReport,
}

impl Default for DeviceMonitor {
    fn default() -> Self {
        DeviceMonitor::new(MonitorConfig::DEFAULT)
    }
}

impl DeviceMonitor {
    /// Every device offline (never seen). The stored report is computed at
    /// the first `update`.
    pub const fn new(config: MonitorConfig) -> Self {
        DeviceMonitor { config, states: [NEVER_SEEN; DEVICE_COUNT], report: OfflineReport::ALL_ONLINE }
    }

    /// The settings in use.
    pub fn config(&self) -> &MonitorConfig {
        &self.config
    }

    /// Records a good frame from `device` at `now_us`; the device is online
    /// from now on until it times out.
    pub fn mark_seen(&mut self, device: Device, now_us: u32) {
        if let Some(s) = self.states.get_mut(device.index()) {
            *s = DeviceState { last_seen_us: now_us, online: true, ever_seen: true };
        }
    }

    /// Times devices out and returns (and stores) the report.
    pub fn update(&mut self, now_us: u32) -> OfflineReport {
        let mut offline_mask = 0u8;
        let mut offline_count = 0u8;
        let mut highest_level = WarningLevel::None;
        let mut worst_device = None;
        for ((state, config), device) in self.states.iter_mut().zip(self.config.devices.iter()).zip(Device::ALL) {
            if state.online && elapsed_us(now_us, state.last_seen_us) > config.timeout_us {
                state.online = false;
            }
            if !config.enabled || state.online {
                continue;
            }
            offline_mask |= 1 << device.index();
            offline_count += 1;
            if worst_device.is_none() || config.level > highest_level {
                highest_level = config.level;
                worst_device = Some(device);
            }
        }
        self.report = OfflineReport {
            offline_mask,
            offline_count,
            highest_level,
            worst_device,
            reminder: Reminder::for_level(highest_level, worst_device),
        };
        self.report
    }

    /// The report of the last `update` (all online before the first).
    pub fn report(&self) -> OfflineReport {
        self.report
    }

    /// `true` if `device` was seen and has not timed out at the last
    /// `update` (or was seen since). Disabled devices report their real state.
    pub fn is_online(&self, device: Device) -> bool {
        self.states.get(device.index()).is_some_and(|s| s.online)
    }

    /// Time since `device` was last seen, or `None` if never.
    pub fn since_seen_us(&self, device: Device, now_us: u32) -> Option<u32> {
        let s = self.states.get(device.index())?;
        s.ever_seen.then(|| elapsed_us(now_us, s.last_seen_us))
    }
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
