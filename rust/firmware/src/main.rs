//! Example firmware for the RoboMaster development board C (STM32F407IG)
//! around `wheelleg-core`: the same codecs, device monitor, remote mapping
//! and chassis controller the SIL runs.
//!
//! - CAN1 (PD0 RX / PD1 TX, 1 Mbit/s): two C620 ESCs (ids 1 = left wheel,
//!   2 = right wheel), command frame 0x200, feedback 0x201/0x202.
//! - CAN2 (PB5 RX / PB6 TX, 1 Mbit/s): four CyberGear hip motors (motor ids
//!   1..=4: left A, left E, right A, right E), host id [`HOST_ID`].
//! - DBUS on USART3 RX (PC11, DMA1 stream 1), 100 kbit/s 8E1; the board
//!   inverts the signal in hardware (the F407 USART cannot).
//! - 500 Hz (or 1 kHz, feature `control-1khz`) control loop (`Ticker`): the
//!   device monitor, [`RemoteMapper`], [`Controller::step`], the motor
//!   frames; the buzzer (PD14, TIM4 CH3) and the RGB LED (PH10 B / PH11 G /
//!   PH12 R, on/off here) play the monitor's reminder.
//!
//! - IMU: BMI088 on SPI1 (PB3 SCK, PB4 MISO, PA7 MOSI; CS PA4 accelerometer,
//!   PB0 gyro), blocking transfers in the control loop. Registers, init
//!   sequence, scaling and axis mapping are the core's
//!   [`wheelleg_core::protocol::bmi088`]; every period both chip ids are
//!   checked, both data blocks read, and the core's IMU pipeline
//!   ([`ImuFrontend`]: the stored mounting correction, the Mahony filter aided
//!   by the controller's known acceleration, gyro-bias removal) turns them into
//!   the frame's reading; the level calibration ([`LevelCalibration`], its own
//!   remote gesture) measures the mounting and stores it with the hip zeros. A
//!   chip-id or SPI error leaves the IMU stale for that period; the device
//!   monitor times it out after 10 ms (controller `Fault`, motors limp).
#![no_std]
#![no_main]

use core::cell::RefCell;

use embassy_executor::Spawner;
use embassy_stm32::can::filter::Mask32;
use embassy_stm32::can::{
    self, Can, CanRx, Fifo, Rx0InterruptHandler, Rx1InterruptHandler, SceInterruptHandler, TxInterruptHandler,
};
use embassy_stm32::flash::{Blocking as FlashBlocking, Flash};
use embassy_stm32::gpio::{Level, Output, OutputType, Speed};
use embassy_stm32::mode::Blocking;
use embassy_stm32::spi::{self, Spi};
use embassy_stm32::time::Hertz;
use embassy_stm32::timer::low_level::CountingMode;
use embassy_stm32::timer::simple_pwm::{PwmPin, SimplePwm};
use embassy_stm32::{bind_interrupts, dma, peripherals, usart};
use embassy_sync::blocking_mutex::raw::CriticalSectionRawMutex;
use embassy_sync::blocking_mutex::Mutex;
use embassy_time::{Duration, Instant, Ticker, Timer};
use panic_halt as _;
use wheelleg_core::ahrs::AhrsConfig;
use wheelleg_core::calibration::{CalibrationConfig, CalibrationError, CalibrationState, HipCalibration, HipReading};
use wheelleg_core::config_store::{self, StoreStatus, StoredConfig};
use wheelleg_core::controller::io::IMU_DEVICE;
use wheelleg_core::controller::{Controller, ControllerConfig, ImuReading, Mode, SensorFrame, MOTORS};
use wheelleg_core::devices::{Device, DeviceMonitor, MonitorConfig, WarningLevel};
use wheelleg_core::gyro_scale::{TurnCalibration, TurnConfig};
use wheelleg_core::imu_frame::ImuFrontend;
use wheelleg_core::imu_mounting::{ImuMounting, LevelCalibration, LevelConfig, LevelState};
use wheelleg_core::indicator::{self, BuzzerTone};
use wheelleg_core::protocol::bmi088::{self, Bmi088Error, Chip, ImuSample, InitOp};
use wheelleg_core::protocol::bus_load::{ChassisBuses, MAX_LOAD_PERMILLE};
use wheelleg_core::protocol::cybergear::{self, CyberGearCommand, CyberGearFeedback, MotionCommand, MotorMode};
use wheelleg_core::protocol::{c620, dbus, CanFrame, CanId};
use wheelleg_core::remote_map::RemoteMapper;

bind_interrupts!(struct Irqs {
    CAN1_TX => TxInterruptHandler<peripherals::CAN1>;
    CAN1_RX0 => Rx0InterruptHandler<peripherals::CAN1>;
    CAN1_RX1 => Rx1InterruptHandler<peripherals::CAN1>;
    CAN1_SCE => SceInterruptHandler<peripherals::CAN1>;
    CAN2_TX => TxInterruptHandler<peripherals::CAN2>;
    CAN2_RX0 => Rx0InterruptHandler<peripherals::CAN2>;
    CAN2_RX1 => Rx1InterruptHandler<peripherals::CAN2>;
    CAN2_SCE => SceInterruptHandler<peripherals::CAN2>;
    USART3 => usart::InterruptHandler<peripherals::USART3>;
    DMA1_STREAM1 => dma::InterruptHandler<peripherals::DMA1_CH1>;
});

/// CAN id of this controller on CAN2 (CyberGear "host id").
const HOST_ID: u8 = 0xFD;
/// CyberGear motor ids, in [`Device`] order (left A, left E, right A, right E).
const HIP_MOTOR_IDS: [u8; 4] = [1, 2, 3, 4];
/// C620 ESC ids of the left and right wheel.
const WHEEL_ESC_IDS: [u8; 2] = [1, 2];
const HIP_DEVICES: [Device; 4] = [Device::LeftHipA, Device::LeftHipE, Device::RightHipA, Device::RightHipE];
const WHEEL_DEVICES: [Device; 2] = [Device::LeftWheel, Device::RightWheel];
/// Control rate (Hz): 500, or 1000 with the `control-1khz` feature.
#[cfg(not(feature = "control-1khz"))]
const CONTROL_HZ: u32 = 500;
/// Control rate (Hz): 500, or 1000 with the `control-1khz` feature.
#[cfg(feature = "control-1khz")]
const CONTROL_HZ: u32 = 1000;
/// The traffic of this configuration (worst-case stuffing) on the core's
/// schedule, the one the SIL plant runs too: four CyberGears commanded (and
/// answering) every period at 1 kHz would need 128 % of CAN2, so at 1 kHz
/// they take turns, each at 500 Hz (`ChassisBuses::scheduled`).
const BUSES: ChassisBuses = ChassisBuses::scheduled(CONTROL_HZ, 2, 4);
// 500 Hz: CAN1 33.7 %, CAN2 64.0 %; 1 kHz: CAN1 40.5 %, CAN2 64.0 %.
const _: () = assert!(BUSES.fits(MAX_LOAD_PERMILLE), "a CAN bus above 80 % load at this control rate");
/// Control period (s).
const DT_S: f32 = 1.0 / CONTROL_HZ as f32;

/// The calibration/configuration record: sector 11 of the F407's 1 MiB
/// (128 KiB at 0x080E_0000, offset from the flash base), kept out of the
/// program by memory.x.
const CONFIG_OFFSET: u32 = 0x000E_0000;
const CONFIG_SECTOR_LEN: u32 = 128 * 1024;
/// Bytes read and written: the record padded with 0xFF to a multiple of the
/// flash write size.
const CONFIG_IO_LEN: usize = 64;
const _: () = assert!(config_store::RECORD_LEN <= CONFIG_IO_LEN);
/// The buzzer timer (TIM4 on APB1, 84 MHz) and the seed's PWM period for
/// `buzzer_on(psc, pwm)` (ARR 20 999, DJI's C-board example).
const BUZZER_TIMER_HZ: u32 = 84_000_000;
const SEED_BUZZER_PERIOD_COUNTS: u32 = 21_000;
/// Beeps of the reminders (Hz).
const BEEP_HZ: u32 = 4_000;

/// Latest sensor data, written by the receive tasks, read by the loop.
#[derive(Clone, Copy)]
struct Inputs {
    hips: [Option<CyberGearFeedback>; 4],
    wheels: [Option<c620::C620Feedback>; 2],
    /// A motor delivered a frame since the loop last looked ([`MOTORS`] order).
    fresh: [bool; MOTORS],
    remote: Option<dbus::RemoteState>,
    monitor: DeviceMonitor,
    can_rejected: u32,
}

static SHARED: Mutex<CriticalSectionRawMutex, RefCell<Inputs>> = Mutex::new(RefCell::new(Inputs {
    hips: [None; 4],
    wheels: [None; 2],
    fresh: [false; MOTORS],
    remote: None,
    monitor: DeviceMonitor::new(MonitorConfig::DEFAULT),
    can_rejected: 0,
}));

fn now_us() -> u32 {
    // A wrapping 32-bit µs clock, as the monitor expects.
    Instant::now().as_micros() as u32
}

/// SPI clock during the init sequence (DJI's example stays below 2 MHz
/// there); 84 MHz APB2 / 64 = 1.3 MHz.
const IMU_SPI_INIT_HZ: u32 = 1_000_000;
/// SPI clock for the data reads (BMI088 ≤ 10 MHz); 84 MHz / 16 = 5.25 MHz.
const IMU_SPI_HZ: u32 = 5_000_000;
/// Tries of the init sequence at boot before the IMU is left offline.
const IMU_INIT_TRIES: u32 = 3;

/// The BMI088's two dies on SPI1, each with its chip select.
struct Bmi088 {
    spi: Spi<'static, Blocking, spi::mode::Master>,
    cs_accel: Output<'static>,
    cs_gyro: Output<'static>,
}

impl Bmi088 {
    /// One transfer in place with `chip` selected.
    fn transfer(&mut self, chip: Chip, buf: &mut [u8]) -> Result<(), Bmi088Error> {
        let cs = match chip {
            Chip::Accel => &mut self.cs_accel,
            Chip::Gyro => &mut self.cs_gyro,
        };
        cs.set_low();
        let result = self.spi.blocking_transfer_in_place(buf);
        cs.set_high();
        result.map_err(|_| Bmi088Error::Bus { chip })
    }

    /// One register (the accelerometer's reply has a dummy byte first).
    fn read_reg(&mut self, chip: Chip, reg: u8) -> Result<u8, Bmi088Error> {
        let mut buf = [0u8; bmi088::transfer_len(Chip::Accel, 1)];
        let n = bmi088::transfer_len(chip, 1);
        let buf = buf.get_mut(..n).ok_or(Bmi088Error::Length { expected: n, got: 0 })?;
        if let Some(first) = buf.first_mut() {
            *first = bmi088::read_header(reg);
        }
        self.transfer(chip, buf)?;
        bmi088::payload(chip, buf, 1)?.first().copied().ok_or(Bmi088Error::Length { expected: n, got: 0 })
    }

    fn write_reg(&mut self, chip: Chip, reg: u8, value: u8) -> Result<(), Bmi088Error> {
        let mut frame = bmi088::write_frame(reg, value);
        self.transfer(chip, &mut frame)
    }

    fn check_id(&mut self, chip: Chip) -> Result<(), Bmi088Error> {
        let (reg, _) = bmi088::chip_id_register(chip);
        bmi088::check_chip_id(chip, self.read_reg(chip, reg)?)
    }

    /// The core's [`bmi088::INIT_SEQUENCE`], step by step (117 ms of waits).
    async fn init(&mut self) -> Result<(), Bmi088Error> {
        for step in bmi088::INIT_SEQUENCE {
            match step.op {
                InitOp::DummyRead => {
                    let (reg, _) = bmi088::chip_id_register(step.chip);
                    let _ = self.read_reg(step.chip, reg)?;
                }
                InitOp::CheckChipId => self.check_id(step.chip)?,
                InitOp::Write { reg, value, verify } => {
                    self.write_reg(step.chip, reg, value)?;
                    if verify {
                        // ≥ 2 µs between accesses in normal mode, 450 µs suspended.
                        Timer::after_micros(500).await;
                        bmi088::check_written(step.chip, reg, value, self.read_reg(step.chip, reg)?)?;
                    }
                }
            }
            if step.wait_us > 0 {
                Timer::after_micros(u64::from(step.wait_us)).await;
            }
        }
        Ok(())
    }

    /// Both chip ids, then both data blocks: one body-frame sample.
    fn read_sample(&mut self) -> Result<ImuSample, Bmi088Error> {
        self.check_id(Chip::Accel)?;
        self.check_id(Chip::Gyro)?;
        let mut accel = [0u8; bmi088::transfer_len(Chip::Accel, bmi088::DATA_LEN)];
        let mut gyro = [0u8; bmi088::transfer_len(Chip::Gyro, bmi088::DATA_LEN)];
        if let (Some(a), Some(g)) = (accel.first_mut(), gyro.first_mut()) {
            *a = bmi088::read_header(bmi088::ACC_X_LSB);
            *g = bmi088::read_header(bmi088::GYRO_RATE_X_LSB);
        }
        self.transfer(Chip::Accel, &mut accel)?;
        self.transfer(Chip::Gyro, &mut gyro)?;
        bmi088::decode_sample(
            bmi088::payload(Chip::Accel, &accel, bmi088::DATA_LEN)?,
            bmi088::payload(Chip::Gyro, &gyro, bmi088::DATA_LEN)?,
        )
    }
}

/// The IMU: the BMI088 and the core's IMU pipeline (attitude filter, bias removal) fed by it.
struct Imu {
    dev: Bmi088,
    frontend: ImuFrontend,
    /// The init sequence succeeded.
    ready: bool,
    /// Time of the previous good sample (µs, wrapping), for the filter's dt.
    last_us: Option<u32>,
    /// Failed reads since boot, and the latest failure.
    errors: u32,
    last_error: Option<Bmi088Error>,
}

impl Imu {
    /// Runs the init sequence up to [`IMU_INIT_TRIES`] times, then switches
    /// the SPI clock up for the data reads.
    async fn init(&mut self) {
        for _ in 0..IMU_INIT_TRIES {
            match self.dev.init().await {
                Ok(()) => {
                    let mut fast = spi::Config::default();
                    fast.mode = spi::MODE_3;
                    fast.frequency = Hertz(IMU_SPI_HZ);
                    self.ready = self.dev.spi.set_config(&fast).is_ok();
                    return;
                }
                Err(e) => {
                    self.errors = self.errors.wrapping_add(1);
                    self.last_error = Some(e);
                }
            }
        }
    }

    /// The IMU reading of this period in the body frame (x forward, y left,
    /// z up), as [`ImuFrontend::update`] makes it, the filter aided by the
    /// controller's `aid_m_s2` (its previous period's known acceleration). `None`
    /// (stale) on a chip-id or SPI error, before a successful init, and until
    /// the filter has its first plausible accelerometer sample.
    fn read(&mut self, now_us: u32, aid_m_s2: [f32; 3]) -> Option<ImuReading> {
        if !self.ready {
            return None;
        }
        let sample = match self.dev.read_sample() {
            Ok(s) => s,
            Err(e) => {
                self.errors = self.errors.wrapping_add(1);
                self.last_error = Some(e);
                return None;
            }
        };
        // Measured dt (a late period is integrated as such); the filter
        // ignores dt outside (0, 50 ms], e.g. the first sample.
        let dt_s = self.last_us.map_or(0.0, |t| now_us.wrapping_sub(t) as f32 * 1e-6);
        self.last_us = Some(now_us);
        self.frontend.update(sample.gyro_rad_s, sample.accel_m_s2, aid_m_s2, dt_s)
    }
}

/// What the control step needs, gathered each period.
pub struct ControlInputs<'a> {
    /// Hip feedback in [`HIP_DEVICES`] order.
    pub hips: &'a [Option<CyberGearFeedback>; 4],
    /// Wheel feedback, left then right.
    pub wheels: &'a [Option<c620::C620Feedback>; 2],
    /// Motor `m` delivered a new frame this period ([`MOTORS`] order).
    pub fresh: [bool; MOTORS],
    /// Last good remote state, `None` while the monitor says it is offline.
    pub remote: Option<dbus::RemoteState>,
    /// IMU reading of this period.
    pub imu: Option<ImuReading>,
    /// Control period (s).
    pub dt_s: f32,
}

/// Motor set-points of one period.
#[derive(Clone, Copy, Default)]
pub struct ControlOutputs {
    /// Hip motor torques (N·m) in [`HIP_DEVICES`] order, motor frames.
    pub hip_torque_nm: [f32; 4],
    /// Wheel torque currents (A), left then right, ±[`c620::CURRENT_MAX_A`].
    pub wheel_current_a: [f32; 2],
    /// The controller drives the motors and a leg is off the ground.
    pub leg_off_ground: bool,
}

/// The chassis: controller, remote mapping and wheel odometry state.
struct Chassis {
    controller: Controller,
    remote: RemoteMapper,
    wheels: [c620::WheelOdometer; 2],
}

/// A CyberGear that reports a fault or is not running cannot deliver the
/// commanded torque: its frame does not count as fresh, so the controller
/// times it out.
fn hip_usable(fb: &CyberGearFeedback) -> bool {
    !fb.faults.any() && fb.mode == MotorMode::Run
}

/// The [`SensorFrame`] of this period, in the motors' own frames (the
/// controller's `MotorMap` applies sign and zero offset): CyberGear shaft
/// angle/speed/torque as reported; C620 rotor speed ÷ 3591/187 for the wheel
/// shaft, torque current × 0.3 N·m/A for its torque.
fn sensor_frame(inputs: &ControlInputs, wheels: &mut [c620::WheelOdometer; 2]) -> SensorFrame {
    let mut frame = SensorFrame::default();
    for (k, fb) in inputs.hips.iter().enumerate() {
        let (Some(fb), Some(slot), Some(fresh)) = (fb, frame.motors.get_mut(k), frame.fresh.get_mut(k)) else {
            continue;
        };
        *slot = fb.motor_feedback();
        *fresh = inputs.fresh.get(k).copied().unwrap_or(false) && hip_usable(fb);
    }
    for (w, (fb, odo)) in inputs.wheels.iter().zip(wheels.iter_mut()).enumerate() {
        let m = 4 + w;
        let (Some(fb), Some(slot), Some(fresh)) = (fb, frame.motors.get_mut(m), frame.fresh.get_mut(m)) else {
            continue;
        };
        let new = inputs.fresh.get(m).copied().unwrap_or(false);
        // speed-aided turn count: stays right through lost frames (c620::WheelOdometer)
        *slot = fb.motor_feedback(odo.update(if new { Some(fb) } else { None }, inputs.dt_s));
        *fresh = new;
    }
    if let (Some(imu), Some(fresh)) = (inputs.imu, frame.fresh.get_mut(IMU_DEVICE)) {
        frame.imu = imu;
        *fresh = true;
    }
    frame
}

/// One control period: remote → command, sensors → frame, the controller,
/// torques → motor set-points.
fn control_step(chassis: &mut Chassis, inputs: &ControlInputs) -> ControlOutputs {
    let command = chassis.remote.update(inputs.remote.as_ref(), inputs.dt_s);
    let frame = sensor_frame(inputs, &mut chassis.wheels);
    let (act, telemetry) = chassis.controller.step(&frame, &command, inputs.dt_s);
    let leg_off_ground = chassis.controller.mode().drives_motors() && telemetry.legs.iter().any(|l| l.grounded < 0.5);
    let [h0, h1, h2, h3, wl, wr] = act.torque_nm;
    let current = |t: f32| {
        let a = t / c620::M3508_TORQUE_CONSTANT_NM_PER_A;
        if a.is_nan() {
            0.0
        } else {
            a.clamp(-c620::CURRENT_MAX_A, c620::CURRENT_MAX_A)
        }
    };
    ControlOutputs { hip_torque_nm: [h0, h1, h2, h3], wheel_current_a: [current(wl), current(wr)], leg_off_ground }
}

/// The hips' readings for the calibration, motor frames.
fn hip_readings(hips: &[Option<CyberGearFeedback>; 4], fresh: &[bool; MOTORS]) -> [Option<HipReading>; 4] {
    core::array::from_fn(|k| {
        hips.get(k).copied().flatten().filter(hip_usable).map(|fb| HipReading {
            angle_rad: fb.angle_rad,
            speed_rad_s: fb.speed_rad_s,
            fresh: fresh.get(k).copied().unwrap_or(false),
        })
    })
}

/// The controller configuration with the stored hip zero offsets.
fn controller_config(stored: &StoredConfig) -> ControllerConfig {
    let mut cfg = ControllerConfig::default();
    cfg.motors = stored.apply(cfg.motors);
    cfg
}

/// The calibration the indicator shows: the level calibration's while it runs.
fn shown_calibration(hips: CalibrationState, level: LevelState) -> CalibrationState {
    match level {
        LevelState::Idle | LevelState::Armed { .. } => hips,
        LevelState::Settling { .. } | LevelState::Averaging { .. } => CalibrationState::Zeroing,
        LevelState::Done { .. } => CalibrationState::Done { zero_rad: [0.0; 4] },
        LevelState::Failed(_) => CalibrationState::Failed(CalibrationError::NotStill),
    }
}

/// Erases the config sector and writes `stored` (blocking, ~1–2 s for the
/// 128 KiB sector: only called with the chassis disabled).
fn store_config(flash: &mut Flash<'static, FlashBlocking>, stored: &StoredConfig) -> bool {
    let mut buf = [0xFFu8; CONFIG_IO_LEN];
    for (b, r) in buf.iter_mut().zip(config_store::encode(stored)) {
        *b = r;
    }
    flash.blocking_erase(CONFIG_OFFSET, CONFIG_OFFSET + CONFIG_SECTOR_LEN).is_ok()
        && flash.blocking_write(CONFIG_OFFSET, &buf).is_ok()
        && {
            let mut back = [0u8; CONFIG_IO_LEN];
            flash.blocking_read(CONFIG_OFFSET, &mut back).is_ok() && config_store::decode(&back) == Ok(*stored)
        }
}

/// Buzzer frequency and duty (per mille) for a tone, or the beeps' 4 kHz at 50 %.
fn buzzer_setting(tone: Option<BuzzerTone>) -> (u32, u32) {
    match tone {
        Some(t) => {
            (t.frequency_hz(BUZZER_TIMER_HZ, SEED_BUZZER_PERIOD_COUNTS), t.duty_permille(SEED_BUZZER_PERIOD_COUNTS))
        }
        None => (BEEP_HZ, 500),
    }
}

fn to_core_frame(frame: &can::Frame) -> Option<CanFrame> {
    let id = match frame.id() {
        can::Id::Standard(id) => CanId::Standard(id.as_raw()),
        can::Id::Extended(id) => CanId::Extended(id.as_raw()),
    };
    CanFrame::new(id, frame.data()).ok()
}

fn to_hal_frame(frame: &CanFrame) -> Option<can::Frame> {
    match frame.id {
        CanId::Standard(id) => can::Frame::new_standard(id, frame.payload()).ok(),
        CanId::Extended(id) => can::Frame::new_extended(id, frame.payload()).ok(),
    }
}

#[embassy_executor::task]
async fn can1_rx(mut rx: CanRx<'static>) {
    loop {
        let Ok(envelope) = rx.read().await else { continue };
        let t = now_us();
        let decoded = to_core_frame(&envelope.frame).map(|f| c620::decode_feedback(&f));
        SHARED.lock(|s| {
            let mut s = s.borrow_mut();
            match decoded {
                Some(Ok(fb)) => {
                    if let Some(k) = WHEEL_ESC_IDS.iter().position(|&id| id == fb.esc_id) {
                        if let (Some(slot), Some(&dev)) = (s.wheels.get_mut(k), WHEEL_DEVICES.get(k)) {
                            *slot = Some(fb);
                            s.monitor.mark_seen(dev, t);
                            if let Some(f) = s.fresh.get_mut(4 + k) {
                                *f = true;
                            }
                        }
                    }
                }
                _ => s.can_rejected = s.can_rejected.wrapping_add(1),
            }
        });
    }
}

#[embassy_executor::task]
async fn can2_rx(mut rx: CanRx<'static>) {
    loop {
        let Ok(envelope) = rx.read().await else { continue };
        let t = now_us();
        let decoded = to_core_frame(&envelope.frame).map(|f| cybergear::decode_feedback(&f));
        SHARED.lock(|s| {
            let mut s = s.borrow_mut();
            match decoded {
                Some(Ok(fb)) if fb.host_id == HOST_ID => {
                    if let Some(k) = HIP_MOTOR_IDS.iter().position(|&id| id == fb.motor_id) {
                        if let (Some(slot), Some(&dev)) = (s.hips.get_mut(k), HIP_DEVICES.get(k)) {
                            *slot = Some(fb);
                            s.monitor.mark_seen(dev, t);
                            if let Some(f) = s.fresh.get_mut(k) {
                                *f = true;
                            }
                        }
                    }
                }
                _ => s.can_rejected = s.can_rejected.wrapping_add(1),
            }
        });
    }
}

#[embassy_executor::task]
async fn dbus_rx(mut uart: usart::UartRx<'static, embassy_stm32::mode::Async>) {
    let mut receiver = dbus::RemoteReceiver::new();
    // Twice a frame, as DJI does, so a glued double frame is seen as bad.
    let mut buf = [0u8; 2 * dbus::FRAME_LEN];
    loop {
        let n = match uart.read_until_idle(&mut buf).await {
            Ok(n) => n,
            Err(_) => continue, // framing/parity/overrun: the frame is lost
        };
        let Some(bytes) = buf.get(..n) else { continue };
        if let Ok(state) = receiver.feed(bytes) {
            let t = now_us();
            SHARED.lock(|s| {
                let mut s = s.borrow_mut();
                s.remote = Some(state);
                s.monitor.mark_seen(Device::Remote, t);
            });
        }
    }
}

#[embassy_executor::main]
async fn main(spawner: Spawner) {
    let mut config = embassy_stm32::Config::default();
    {
        use embassy_stm32::rcc::*;
        // 12 MHz HSE -> PLL 168 MHz; APB1 42 MHz (CAN), APB2 84 MHz.
        config.rcc.hse = Some(Hse { freq: Hertz(12_000_000), mode: HseMode::Oscillator });
        config.rcc.pll_src = PllSource::HSE;
        config.rcc.pll = Some(Pll {
            prediv: PllPreDiv::DIV6,
            mul: PllMul::MUL168,
            divp: Some(PllPDiv::DIV2),
            divq: Some(PllQDiv::DIV7),
            divr: None,
        });
        config.rcc.ahb_pre = AHBPrescaler::DIV1;
        config.rcc.apb1_pre = APBPrescaler::DIV4;
        config.rcc.apb2_pre = APBPrescaler::DIV2;
        config.rcc.sys = Sysclk::PLL1_P;
    }
    let p = embassy_stm32::init(config);

    // CAN1 is the filter master; banks 0..14 to CAN1, 14..28 to CAN2.
    let mut can1 = Can::new(p.CAN1, p.PD0, p.PD1, Irqs);
    can1.modify_filters().set_split(14).enable_bank(0, Fifo::Fifo0, Mask32::accept_all());
    can1.modify_filters().slave_filters().enable_bank(14, Fifo::Fifo0, Mask32::accept_all());
    can1.set_bitrate(1_000_000);
    can1.enable().await;
    let mut can2 = Can::new(p.CAN2, p.PB5, p.PB6, Irqs);
    can2.set_bitrate(1_000_000);
    can2.enable().await;
    let (mut can1_tx, can1_rx_half) = can1.split();
    let (mut can2_tx, can2_rx_half) = can2.split();

    let mut uart_config = usart::Config::default();
    uart_config.baudrate = 100_000;
    uart_config.data_bits = usart::DataBits::DataBits8;
    uart_config.parity = usart::Parity::ParityEven;
    uart_config.stop_bits = usart::StopBits::STOP1;
    let dbus_uart = match usart::UartRx::new(p.USART3, p.PC11, p.DMA1_CH1, Irqs, uart_config) {
        Ok(u) => u,
        Err(_) => loop {
            cortex_m::asm::wfi();
        },
    };

    let mut led_r = Output::new(p.PH12, Level::Low, Speed::Low);
    let mut led_g = Output::new(p.PH11, Level::Low, Speed::Low);
    let mut led_b = Output::new(p.PH10, Level::Low, Speed::Low);
    let mut buzzer = SimplePwm::new(
        p.TIM4,
        None,
        None,
        Some(PwmPin::new(p.PD14, OutputType::PushPull)),
        None,
        Hertz(4_000),
        CountingMode::EdgeAlignedUp,
    );
    buzzer.ch3().set_duty_cycle_percent(0);
    buzzer.ch3().enable();

    // BMI088 on SPI1, mode 3 (DJI's choice; the chip takes 0 or 3).
    let mut imu_spi_config = spi::Config::default();
    imu_spi_config.mode = spi::MODE_3;
    imu_spi_config.frequency = Hertz(IMU_SPI_INIT_HZ);
    let mut imu = Imu {
        dev: Bmi088 {
            spi: Spi::new_blocking(p.SPI1, p.PB3, p.PA7, p.PB4, imu_spi_config),
            cs_accel: Output::new(p.PA4, Level::High, Speed::VeryHigh),
            cs_gyro: Output::new(p.PB0, Level::High, Speed::VeryHigh),
        },
        frontend: ImuFrontend::new(AhrsConfig::DEFAULT, ImuMounting::IDENTITY),
        ready: false,
        last_us: None,
        errors: 0,
        last_error: None,
    };
    imu.init().await;

    spawner.spawn(can1_rx(can1_rx_half).expect("can1 task"));
    spawner.spawn(can2_rx(can2_rx_half).expect("can2 task"));
    spawner.spawn(dbus_rx(dbus_uart).expect("dbus task"));

    // Enable the hip motors once (they answer with feedback frames).
    for &motor_id in HIP_MOTOR_IDS.iter() {
        if let Ok(frame) = cybergear::encode_command(&CyberGearCommand::Enable { host_id: HOST_ID, motor_id }) {
            if let Some(f) = to_hal_frame(&frame) {
                can2_tx.write(&f).await;
            }
        }
    }

    // Calibration and configuration from flash; a rejected record leaves the
    // defaults and plays the corrupt-configuration reminder.
    let mut flash = Flash::new_blocking(p.FLASH);
    let mut record = [0xFFu8; CONFIG_IO_LEN];
    let (mut stored, mut store_status) = match flash.blocking_read(CONFIG_OFFSET, &mut record) {
        Ok(()) => config_store::load(&record),
        Err(_) => (StoredConfig::default(), StoreStatus::Corrupt(config_store::StoreError::Short)),
    };
    let mut chassis = Chassis {
        controller: Controller::new(controller_config(&stored)),
        remote: RemoteMapper::default(),
        wheels: Default::default(),
    };
    let sign = ControllerConfig::default().motors.sign;
    let mut calibration = HipCalibration::new(CalibrationConfig::DEFAULT, [sign[0], sign[1], sign[2], sign[3]]);
    imu.frontend = ImuFrontend::new(AhrsConfig::DEFAULT, stored.imu_mounting).with_gyro_scale(stored.gyro_scale);
    let mut level = LevelCalibration::new(LevelConfig::DEFAULT, stored.imu_mounting);
    let mut turn = TurnCalibration::new(TurnConfig::DEFAULT);
    let mut buzzer_hz = BEEP_HZ;
    let mut ticker = Ticker::every(Duration::from_hz(u64::from(CONTROL_HZ)));
    let mut period: u32 = 0;
    loop {
        ticker.next().await;
        period = period.wrapping_add(1);
        let t = now_us();
        let imu_reading = imu.read(t, chassis.controller.attitude_aid_m_s2());
        let (inputs, report) = SHARED.lock(|s| {
            let mut s = s.borrow_mut();
            if imu_reading.is_some() {
                s.monitor.mark_seen(Device::Imu, t);
            }
            let report = s.monitor.update(t);
            let snapshot = *s;
            s.fresh = [false; MOTORS];
            (snapshot, report)
        });
        let remote = if report.is_offline(Device::Remote) { None } else { inputs.remote };
        let mut out = control_step(
            &mut chassis,
            &ControlInputs {
                hips: &inputs.hips,
                wheels: &inputs.wheels,
                fresh: inputs.fresh,
                remote,
                imu: imu_reading,
                dt_s: DT_S,
            },
        );
        // Hip zero calibration (chassis disabled only): it drives the hips,
        // sends the set-zero frames, and stores the verified offsets.
        let idle = chassis.controller.mode() == Mode::Disabled;
        let cal = calibration.update(remote.as_ref(), &hip_readings(&inputs.hips, &inputs.fresh), idle, DT_S);
        if let Some(t) = cal.hip_torque_nm {
            out.hip_torque_nm = t;
        }
        if cal.set_zero {
            for &motor_id in HIP_MOTOR_IDS.iter() {
                let zero = CyberGearCommand::SetMechanicalZero { host_id: HOST_ID, motor_id };
                if let Some(f) = cybergear::encode_command(&zero).ok().as_ref().and_then(to_hal_frame) {
                    can2_tx.write(&f).await;
                }
            }
        }
        if let Some(zero_rad) = cal.finished {
            stored = config_store::calibrated(&stored, zero_rad, CONTROL_HZ as u16);
            store_status = if store_config(&mut flash, &stored) {
                chassis.controller = Controller::new(controller_config(&stored));
                StoreStatus::Loaded
            } else {
                StoreStatus::Corrupt(config_store::StoreError::Crc { stored: 0, computed: 0 })
            };
        }

        // IMU level calibration (chassis disabled, lying level): the mounting goes to
        // flash with the hip zeros and into the frontend from the next sample.
        let sample = imu_reading.map(|r| (r.gyro_rad_s, r.accel_m_s2));
        if let Some(mounting) = level.update(remote.as_ref(), sample, idle, DT_S) {
            stored = config_store::level_calibrated(&stored, mounting, CONTROL_HZ as u16);
            store_status = if store_config(&mut flash, &stored) {
                imu.frontend = ImuFrontend::new(AhrsConfig::DEFAULT, mounting).with_gyro_scale(stored.gyro_scale);
                StoreStatus::Loaded
            } else {
                StoreStatus::Corrupt(config_store::StoreError::Crc { stored: 0, computed: 0 })
            };
        }

        // the gyro's turntable calibration (chassis disabled, lying level on the
        // table): the samples come corrected by the stored scale, the routine's is the residual.
        if let Some(residual) = turn.update(remote.as_ref(), sample, idle, DT_S) {
            let scale = stored.gyro_scale.then(residual);
            stored = config_store::turn_calibrated(&stored, scale, CONTROL_HZ as u16);
            store_status = if store_config(&mut flash, &stored) {
                imu.frontend = ImuFrontend::new(AhrsConfig::DEFAULT, stored.imu_mounting).with_gyro_scale(scale);
                StoreStatus::Loaded
            } else {
                StoreStatus::Corrupt(config_store::StoreError::Crc { stored: 0, computed: 0 })
            };
        }

        // Last line of defence: anything critical offline -> limp (the
        // controller is in Fault by then anyway).
        if report.highest_level >= WarningLevel::Critical {
            out = ControlOutputs::default();
        }

        // CAN1: one frame for both wheels (ESCs 1 and 2 of group 1-4).
        let [left_a, right_a] = out.wheel_current_a;
        let wheel_cmd = c620::C620Command {
            group: c620::EscGroup::Esc1To4,
            current_a: [left_a.clamp(-20.0, 20.0), right_a.clamp(-20.0, 20.0), 0.0, 0.0],
        };
        let wheel_frame = c620::encode_command(&wheel_cmd).unwrap_or_else(|_| {
            c620::encode_command(&c620::C620Command::zero(c620::EscGroup::Esc1To4)).unwrap_or(CanFrame {
                id: CanId::Standard(c620::COMMAND_ID_ESC_1_TO_4),
                len: 8,
                data: [0; 8],
            })
        });
        if let Some(f) = to_hal_frame(&wheel_frame) {
            let _ = can1_tx.try_write(&f);
        }

        // CAN2: pure-torque motion commands, saturated explicitly; at 1 kHz
        // the hips take turns (`ChassisBuses::hip_due`).
        for (k, (&motor_id, &torque_nm)) in HIP_MOTOR_IDS.iter().zip(out.hip_torque_nm.iter()).enumerate() {
            if !BUSES.hip_due(k as u32, period) {
                continue;
            }
            let (cmd, _clamped) = MotionCommand::torque(motor_id, torque_nm).clamped();
            if let Ok(frame) = cybergear::encode_command(&CyberGearCommand::Motion(cmd)) {
                if let Some(f) = to_hal_frame(&frame) {
                    can2_tx.write(&f).await;
                }
            }
        }

        // Indication (core::indicator priority): LED on/off per channel;
        // the reminders' beeps at 4 kHz, or the seed's continuous off-ground tone.
        let ind = indicator::indicate(&indicator::Inputs {
            offline: report,
            store: store_status,
            calibration: shown_calibration(calibration.state(), level.state()),
            leg_off_ground: out.leg_off_ground,
        });
        let r = ind.output_at(t);
        led_r.set_level(Level::from(r.led.r > 0));
        led_g.set_level(Level::from(r.led.g > 0));
        led_b.set_level(Level::from(r.led.b > 0));
        let (hz, duty_permille) = buzzer_setting(ind.tone);
        if hz != buzzer_hz {
            buzzer.set_frequency(Hertz(hz));
            buzzer_hz = hz;
        }
        let sounding = ind.tone.is_some() || r.buzzer_on;
        buzzer.ch3().set_duty_cycle_fraction(if sounding { duty_permille } else { 0 }, 1000);
    }
}
