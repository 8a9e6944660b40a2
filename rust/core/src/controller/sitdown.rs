//! The controlled sit-down: before the torque goes off (enable released, or a
//! fault that leaves what it needs) the robot brakes to a stop and retracts its
//! legs to the shortest length under the balance law, then tips backward onto
//! its rear bumper at a controlled rate, then goes limp — instead of dropping
//! from standing height.
//!
//! The tip: the thighs are pressed onto their stops, so legs and body turn as
//! one rigid body about the wheel axles, and the wheel torque (whose reaction
//! pitches the robot) holds the tipping rate at `tip_rate_rad_s` against
//! gravity: T = −D·(φ̇ − ω_ref) − ½·M·g·h·sin φ per wheel, h the height of the
//! centre of mass above the axles. It ends on the bumper (the rate stops).
//!
//! An explicit state machine, driven by measured state (speed, leg length,
//! pitch, pitch rate), with one hard deadline (`SitDownConfig::max_s`) after
//! which the torque goes off whatever the state.

use super::io::Command;
use crate::devices::Device;
use crate::fivebar::Jacobian;
use crate::math::sin;
use crate::robot::RobotParams;

/// Phase of a sit-down.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SitDownState {
    /// No sit-down under way: the torque is what the mode says.
    Idle,
    /// Braking to a stop and retracting the legs, balancing.
    Lower,
    /// Tipping backward onto the rear bumper at a controlled rate.
    Lean,
    /// On the bumper: holding a moment so the body settles before going limp.
    Settle,
    /// Done: torque off until the mode drives the motors again.
    Off,
}

/// What moves the sit-down machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SitDownEvent {
    /// The mode left StandUp/Balance for Disabled or a Fault that allows a sit-down.
    Requested,
    /// Slow enough and the legs short: start the lean.
    Lowered,
    /// The body stopped on its bumper.
    Seated,
    /// The settle time is over, or the deadline passed.
    Elapsed,
    /// The mode drives the motors again (re-enabled), or a sit-down is not possible.
    Cancel,
}

impl SitDownState {
    /// All states, in telemetry-code order.
    pub const ALL: [SitDownState; 5] =
        [SitDownState::Idle, SitDownState::Lower, SitDownState::Lean, SitDownState::Settle, SitDownState::Off];

    /// Stable name, for logs and Python.
    pub const fn name(self) -> &'static str {
        match self {
            SitDownState::Idle => "Idle",
            SitDownState::Lower => "Lower",
            SitDownState::Lean => "Lean",
            SitDownState::Settle => "Settle",
            SitDownState::Off => "Off",
        }
    }

    /// Numeric code for telemetry (index in [`SitDownState::ALL`]).
    pub const fn code(self) -> u8 {
        match self {
            SitDownState::Idle => 0,
            SitDownState::Lower => 1,
            SitDownState::Lean => 2,
            SitDownState::Settle => 3,
            SitDownState::Off => 4,
        }
    }

    /// The state after `event`; events that do not apply change nothing.
    pub const fn on(self, event: SitDownEvent) -> SitDownState {
        use SitDownEvent as E;
        use SitDownState as S;
        match (self, event) {
            (_, E::Cancel) => S::Idle,
            (S::Idle | S::Off, E::Requested) => S::Lower,
            (S::Lower, E::Lowered) => S::Lean,
            (S::Lean, E::Seated) => S::Settle,
            (S::Lower | S::Lean | S::Settle, E::Elapsed) => S::Off,
            (s, _) => s,
        }
    }

    /// Whether the motors are driven (the sit-down law runs).
    pub const fn drives_motors(self) -> bool {
        matches!(self, SitDownState::Lower | SitDownState::Lean | SitDownState::Settle)
    }
}

/// Sit-down tuning. Values and reasons are in `ControllerConfig::default`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SitDownConfig {
    /// Off: the torque goes off at once, as before the sit-down (a knob for the
    /// suite's "old behaviour" runs).
    pub enabled: bool,
    /// Devices whose loss (Fault) still allows the sit-down, bit i =
    /// [`Device::index`]; any other lost device cuts the torque at once.
    pub fault_devices_mask: u8,
    /// The lean starts once |v| is below this (m/s)…
    pub lowered_speed_m_s: f32,
    /// …and the legs are within this of the shortest length (m).
    pub lowered_l0_tol_m: f32,
    /// Lean anyway after this long (s).
    pub lower_timeout_s: f32,
    /// Rate of the backward tip onto the rear bumper (rad/s, nose up).
    pub tip_rate_rad_s: f32,
    /// The tip rate asked for ramps from 0 over this long (s).
    pub tip_ramp_s: f32,
    /// Wheel torque per rad/s of tip-rate error, per wheel (N·m·s/rad).
    pub tip_damping_nm_s: f32,
    /// Torque pressing each thigh onto its stop during the tip (N·m).
    pub hip_press_nm: f32,
    /// Seated once the pitch is past this (rad, nose up)…
    pub seated_pitch_rad: f32,
    /// …and φ̇ has fallen below this (rad/s): the bumper stopped the tip.
    pub seated_rate_rad_s: f32,
    /// Hold on the bumper this long before going limp (s).
    pub settle_s: f32,
    /// Settling, each wheel brakes its axle's roll with this torque per m/s (N·m·s/m): the
    /// robot on its bumper goes limp stopped, not rolling (variantfix: one wheel lost, the
    /// other pivots the robot while it tips and coasted on at 20 rad/s after the torque went off).
    pub settle_brake_nm_s_m: f32,
    /// Torque off at the latest this long after the sit-down began (s).
    pub max_s: f32,
}

impl SitDownConfig {
    /// Whether a fault with these offline devices (bit mask as
    /// `OfflineReport::offline_mask`) leaves what the sit-down needs.
    pub const fn fault_allows(&self, offline_mask: u8) -> bool {
        offline_mask & !self.fault_devices_mask == 0
    }
}

/// What the sit-down measures each period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SitDownInput {
    /// Body speed estimate (m/s).
    pub v_m_s: f32,
    /// Mean leg length (m).
    pub l0_m: f32,
    /// Shortest leg length of the gain table (m).
    pub l0_min_m: f32,
    /// Body pitch, nose up (rad).
    pub pitch_rad: f32,
    /// Body pitch rate (rad/s).
    pub pitch_rate_rad_s: f32,
}

/// The sit-down machine and its clocks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SitDown {
    state: SitDownState,
    /// Time since the sit-down began (s).
    time_s: f32,
    /// Time in the current state (s).
    state_time_s: f32,
}

impl Default for SitDown {
    fn default() -> Self {
        SitDown { state: SitDownState::Idle, time_s: 0.0, state_time_s: 0.0 }
    }
}

impl SitDown {
    /// The current phase.
    pub fn state(&self) -> SitDownState {
        self.state
    }

    /// Time since the sit-down began (s); 0 when idle.
    pub fn time_s(&self) -> f32 {
        if self.state == SitDownState::Idle {
            0.0
        } else {
            self.time_s
        }
    }

    /// Whether the sit-down law drives the motors this period.
    pub fn active(&self) -> bool {
        self.state.drives_motors()
    }

    /// Advances the machine by `dt_s`. `requested`: the mode just went from a
    /// driving mode to one that sits down; `cancel`: the mode drives the motors
    /// itself again, or what the sit-down needs was lost (it ends at once).
    pub fn update(
        &mut self,
        cfg: &SitDownConfig,
        requested: bool,
        cancel: bool,
        m: &SitDownInput,
        dt_s: f32,
    ) -> SitDownState {
        self.time_s += dt_s;
        self.state_time_s += dt_s;
        let s = self.state;
        let event = if cancel || !cfg.enabled {
            Some(SitDownEvent::Cancel)
        } else if requested {
            Some(SitDownEvent::Requested)
        } else if s.drives_motors() && self.time_s >= cfg.max_s {
            Some(SitDownEvent::Elapsed)
        } else {
            match s {
                SitDownState::Lower
                    if (m.v_m_s.abs() < cfg.lowered_speed_m_s && m.l0_m - m.l0_min_m < cfg.lowered_l0_tol_m)
                        || self.state_time_s >= cfg.lower_timeout_s =>
                {
                    Some(SitDownEvent::Lowered)
                }
                SitDownState::Lean if self.seated(cfg, m) => Some(SitDownEvent::Seated),
                SitDownState::Settle if self.state_time_s >= cfg.settle_s => Some(SitDownEvent::Elapsed),
                _ => None,
            }
        };
        if let Some(e) = event {
            let next = s.on(e);
            if e == SitDownEvent::Requested {
                self.time_s = 0.0;
            }
            if next != s || e == SitDownEvent::Requested {
                self.state = next;
                self.state_time_s = 0.0;
            }
        }
        self.state
    }

    /// On the bumper: tipped past `seated_pitch_rad` and stopped.
    fn seated(&self, cfg: &SitDownConfig, m: &SitDownInput) -> bool {
        m.pitch_rad > cfg.seated_pitch_rad && m.pitch_rate_rad_s < cfg.seated_rate_rad_s
    }

    /// Whether the tip law drives the motors (Lean, Settle) instead of the balance law.
    pub fn tipping(&self) -> bool {
        matches!(self.state, SitDownState::Lean | SitDownState::Settle)
    }

    /// One leg's torques while tipping: hip (T1, T4) on (φ1, φ4) (N·m) handing
    /// the body's weight from the leg force (through the leg's Jacobian `j`) to
    /// the thighs' stops and then pressing them there, and the wheel torque,
    /// forward positive (N·m), from the body pitch `pitch_rad`, its rate and the
    /// leg length `l0_m`. Settling, the tip rate asked for is 0 (the robot rests
    /// on the bumper).
    pub fn tip_torques(
        &self,
        cfg: &SitDownConfig,
        robot: &RobotParams,
        j: &Jacobian,
        pitch_rad: f32,
        pitch_rate_rad_s: f32,
        l0_m: f32,
    ) -> ([f32; 2], f32) {
        // Both hand-overs ramp over `tip_ramp_s`: dropping the leg force at once let
        // the body fall the last 6 mm onto the stops (a 137 N blow that threw the
        // wheels off the floor, one spun to 52 rad/s), and so did a step of D·ω_ref.
        let ramp = if cfg.tip_ramp_s > 0.0 { (self.state_time_s / cfg.tip_ramp_s).clamp(0.0, 1.0) } else { 1.0 };
        let ramp = if self.state == SitDownState::Lean { ramp } else { 1.0 };
        let support_n = (1.0 - ramp) * 0.5 * robot.body_mass_kg * robot.gravity_m_s2;
        let (t1, t4) = j.joint_torques(support_n, 0.0).unwrap_or((0.0, 0.0));
        // q_A = −φ1 and q_E = +φ4 grow away from the stops (io.rs): press both back.
        let press = ramp * cfg.hip_press_nm;
        let hip = [t1 + press, t4 - press];
        let rate_ref = if self.state == SitDownState::Lean { ramp * cfg.tip_rate_rad_s } else { 0.0 };
        // The mass above the axles (body, and the legs' share not carried at the
        // wheel) sits about l0 above them.
        let above_kg = robot.total_mass_kg - 2.0 * (robot.wheel_mass_kg + robot.leg_mass_at_wheel_kg);
        let gravity_nm = 0.5 * above_kg * robot.gravity_m_s2 * l0_m * sin(pitch_rad);
        let wheel = -cfg.tip_damping_nm_s * (pitch_rate_rad_s - rate_ref) - gravity_nm;
        let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
        (hip.map(finite), finite(wheel))
    }
}

impl SitDown {
    /// The command the balance law follows while lowering: stopped, not
    /// turning, legs at their shortest `l0_min_m` (m), level.
    pub fn command(&self, operator: &Command, l0_min_m: f32) -> Command {
        Command {
            speed_m_s: 0.0,
            yaw_rate_rad_s: 0.0,
            leg_length_m: l0_min_m,
            pitch_rad: 0.0,
            roll_rad: 0.0,
            jump: false,
            ..*operator
        }
    }
}

/// The mask bit of `device` for [`SitDownConfig::fault_devices_mask`].
pub fn device_bit(device: Device) -> u8 {
    1u8.checked_shl(device.index() as u32).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)]
    use super::*;
    use crate::controller::ControllerConfig;
    use SitDownEvent as E;
    use SitDownState as S;

    fn input(v: f32, l0: f32, pitch: f32, rate: f32) -> SitDownInput {
        SitDownInput { v_m_s: v, l0_m: l0, l0_min_m: 0.11, pitch_rad: pitch, pitch_rate_rad_s: rate }
    }

    #[test]
    fn every_transition() {
        assert_eq!(S::Idle.on(E::Requested), S::Lower);
        assert_eq!(S::Lower.on(E::Lowered), S::Lean);
        assert_eq!(S::Lean.on(E::Seated), S::Settle);
        assert_eq!(S::Settle.on(E::Elapsed), S::Off);
        assert_eq!(S::Lower.on(E::Elapsed), S::Off);
        for s in S::ALL {
            assert_eq!(s.on(E::Cancel), S::Idle, "{}", s.name());
        }
        assert_eq!(S::Idle.on(E::Lowered), S::Idle);
        assert_eq!(S::Off.on(E::Seated), S::Off);
        for (i, s) in S::ALL.iter().enumerate() {
            assert_eq!(s.code() as usize, i);
        }
    }

    #[test]
    fn a_sit_down_runs_through_its_phases_on_measured_state() {
        let cfg = ControllerConfig::default().sitdown;
        let mut sd = SitDown::default();
        let dt = 0.002;
        assert_eq!(sd.update(&cfg, true, false, &input(1.0, 0.18, 0.0, 0.0), dt), S::Lower);
        assert_eq!(sd.update(&cfg, false, false, &input(1.0, 0.18, 0.0, 0.0), dt), S::Lower);
        assert_eq!(sd.update(&cfg, false, false, &input(0.0, 0.111, 0.0, 0.0), dt), S::Lean);
        assert!(sd.tipping());
        let seated = cfg.seated_pitch_rad;
        assert_eq!(sd.update(&cfg, false, false, &input(0.0, 0.11, 0.5 * seated, 0.0), dt), S::Lean);
        assert_eq!(sd.update(&cfg, false, false, &input(0.0, 0.11, 1.5 * seated, 1.0), dt), S::Lean);
        assert_eq!(sd.update(&cfg, false, false, &input(0.0, 0.11, 1.5 * seated, 0.0), dt), S::Settle);
        let mut t = 0.0;
        while sd.update(&cfg, false, false, &input(0.0, 0.11, 1.5 * seated, 0.0), dt) == S::Settle {
            t += dt;
        }
        assert!(t <= cfg.settle_s + dt);
        assert_eq!(sd.state(), S::Off);
        assert!(!sd.active());
    }

    #[test]
    fn the_deadline_holds_whatever_is_measured() {
        let cfg = ControllerConfig::default().sitdown;
        let mut sd = SitDown::default();
        let dt = 0.002;
        sd.update(&cfg, true, false, &input(3.0, 0.27, 0.0, 0.0), dt);
        let mut n = 0;
        while sd.active() {
            sd.update(&cfg, false, false, &input(3.0, 0.27, 0.0, 5.0), dt);
            n += 1;
            assert!(n < 10_000);
        }
        assert!((n as f32) * dt <= cfg.max_s + 2.0 * dt, "{n} periods");
        assert!(cfg.max_s <= 1.5);
    }

    #[test]
    fn the_tip_law_holds_the_rate_against_gravity() {
        let c = ControllerConfig::default();
        let cfg = c.sitdown;
        let mut sd = SitDown::default();
        sd.update(&cfg, true, false, &input(0.0, 0.11, 0.0, 0.0), 0.002);
        sd.update(&cfg, false, false, &input(0.0, 0.11, 0.0, 0.0), 0.002);
        assert!(sd.tipping());
        let fb = c.robot.five_bar;
        let j = fb.jacobian(&fb.forward(2.9, 0.24).unwrap_or_default()).unwrap_or_default();
        // At the start the leg force still carries the body and no tip is asked for.
        let (hip0, w0) = sd.tip_torques(&cfg, &c.robot, &j, 0.0, 0.0, 0.11);
        assert_eq!(w0, 0.0);
        assert_ne!(hip0, [cfg.hip_press_nm, -cfg.hip_press_nm]);
        // Once the hand-over is done, both thighs are pressed onto their stops…
        for _ in 0..200 {
            sd.update(&cfg, false, false, &input(0.0, 0.11, 0.1, 1.0), 0.002);
        }
        let (hip, _) = sd.tip_torques(&cfg, &c.robot, &j, 0.1, 1.0, 0.11);
        assert_eq!(hip, [cfg.hip_press_nm, -cfg.hip_press_nm]);
        // …and upright and still, the wheels push it over backward (a forward wheel
        // torque pitches the robot nose up).
        let (_, w) = sd.tip_torques(&cfg, &c.robot, &j, 0.0, 0.0, 0.11);
        assert!(w > 0.0);
        // At the rate asked for, the wheels only hold gravity (nose down: backward torque).
        let (_, w) = sd.tip_torques(&cfg, &c.robot, &j, 0.5, cfg.tip_rate_rad_s, 0.11);
        assert!(w < 0.0);
        // Tipping too fast: braked harder.
        let (_, w_fast) = sd.tip_torques(&cfg, &c.robot, &j, 0.5, 3.0 * cfg.tip_rate_rad_s, 0.11);
        assert!(w_fast < w);
        let (h, w) = sd.tip_torques(&cfg, &c.robot, &j, f32::NAN, f32::INFINITY, f32::NAN);
        assert!(w.is_finite() && h.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn re_enabling_or_the_knob_cancels() {
        let mut cfg = ControllerConfig::default().sitdown;
        let mut sd = SitDown::default();
        sd.update(&cfg, true, false, &input(0.0, 0.18, 0.0, 0.0), 0.002);
        assert!(sd.active());
        assert_eq!(sd.update(&cfg, false, true, &input(0.0, 0.18, 0.0, 0.0), 0.002), S::Idle);
        cfg.enabled = false;
        assert_eq!(sd.update(&cfg, true, false, &input(0.0, 0.18, 0.0, 0.0), 0.002), S::Idle);
    }

    #[test]
    fn which_faults_sit_down() {
        let cfg = ControllerConfig::default().sitdown;
        assert!(cfg.fault_allows(0));
        assert!(!cfg.fault_allows(device_bit(Device::Imu)));
        assert!(!cfg.fault_allows(device_bit(Device::RightHipA)));
    }
}
