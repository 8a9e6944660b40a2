//! One DJI DT7 remote drives every operation: [`RemoteMapper`] turns the
//! last good [`RemoteState`] (or "offline") into the controller's
//! [`Command`] once per control period.
//!
//! | control | input | command |
//! |---|---|---|
//! | enable | right switch S2 middle or up (after S2 was seen down once) | `enable` |
//! | disable | right switch S2 down | `enable = false` |
//! | drive | right stick y (deadband), or W/S | `speed_m_s`, ±1.5 m/s |
//! | turn | right stick x (deadband), or A/D; right = turn right | `yaw_rate_rad_s`, ±3 rad/s, right is negative |
//! | leg height | left stick y with S1 down or up, or Shift/Ctrl | `leg_length_m` integrates at 0.2 m/s within the gain table's L0 range |
//! | body pitch | left stick y with S1 middle (up = nose up), plus R/V trim | `pitch_rad`, ±0.25 rad |
//! | body roll | left stick x with S1 middle (right = lean right) | `roll_rad`, ±0.15 rad |
//! | jump | S1 middle → up, or key F pressed | `jump` true for one period |
//! | turn compensation | always on | `turn_compensation` |
//!
//! Stand-up is the controller's: `enable` rising from `Disabled` starts it.
//!
//! Safety policy:
//! - **arming**: after power-up, and after the remote was lost for good, the
//!   right switch must be seen in *down* before middle/up enables — a robot
//!   never stands up because the transmitter was left switched on;
//! - **remote offline** (`update(None, ..)`): speed ramps to 0 at 1.5 m/s²,
//!   yaw rate at 6 rad/s², pitch and roll to 0 at the posture rate, the leg
//!   length is held, no jump; `enable` keeps its last value for
//!   [`RemoteMapConfig::offline_disable_s`] (2 s: the robot brakes while
//!   balancing instead of dropping), then goes false and the mapper disarms.
//!   A remote back within the 2 s resumes at once.
//!
//! Deadband: a stick value `v` maps to `sign(v)·(|v| − d)/(1 − d)`, zero inside
//! `d`, continuous and reaching ±1 at full deflection.

use crate::controller::Command;
use crate::gains::{GAINS, ROBOT};
use crate::protocol::dbus::{keys, RemoteState, Switch};
use crate::robot::RobotParams;
use crate::schedule::GainTable;

/// Largest period the mapper integrates over (s); longer calls count as this.
pub const MAX_DT_S: f32 = 0.1;
/// Slack on the offline timer (s): f32 sums of the period drift by a few µs.
const TIMER_SLACK_S: f32 = 1e-4;

/// Settings of [`RemoteMapper`]. All rates per second, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemoteMapConfig {
    /// Stick deadband, fraction of full deflection (0..1).
    pub deadband: f32,
    /// Forward speed at full right-stick deflection (m/s).
    pub max_speed_m_s: f32,
    /// Yaw rate at full right-stick deflection (rad/s).
    pub max_yaw_rate_rad_s: f32,
    /// Leg length change at full left-stick deflection (m/s).
    pub leg_rate_m_s: f32,
    /// Shortest leg length set point (m).
    pub leg_min_m: f32,
    /// Longest leg length set point (m).
    pub leg_max_m: f32,
    /// Leg length set point at start (m).
    pub leg_start_m: f32,
    /// Body pitch set point at full deflection, and bound of the trim (rad).
    pub max_pitch_rad: f32,
    /// Body roll set point at full deflection (rad).
    pub max_roll_rad: f32,
    /// Rate of the R/V pitch trim while a key is held (rad/s).
    pub key_pitch_rate_rad_s: f32,
    /// Largest rate of change of the pitch and roll set points (rad/s).
    pub posture_rate_rad_s: f32,
    /// Speed ramp-down while the remote is offline (m/s²).
    pub offline_speed_decel_m_s2: f32,
    /// Yaw-rate ramp-down while the remote is offline (rad/s²).
    pub offline_yaw_decel_rad_s2: f32,
    /// Time offline after which `enable` goes false (s).
    pub offline_disable_s: f32,
    /// Value of `Command::turn_compensation`.
    pub turn_compensation: bool,
}

impl RemoteMapConfig {
    /// The defaults of the table in the module docs, for the compiled-in robot.
    pub const DEFAULT: RemoteMapConfig = RemoteMapConfig::for_robot(&ROBOT, &GAINS);

    /// The mapper of the robot described by `robot` and `gains`: the leg-height
    /// set point moves within its gain table's leg range and starts at its
    /// standing leg; the rest (the operator's feel of the sticks) is the table's.
    pub const fn for_robot(robot: &RobotParams, gains: &GainTable) -> RemoteMapConfig {
        RemoteMapConfig {
            deadband: 0.05,
            max_speed_m_s: 1.5,
            max_yaw_rate_rad_s: 3.0,
            leg_rate_m_s: 0.2,
            leg_min_m: gains.l0_min_m,
            leg_max_m: gains.l0_max_m,
            leg_start_m: robot.standing_l0_m,
            max_pitch_rad: 0.25,
            max_roll_rad: 0.15,
            key_pitch_rate_rad_s: 0.5,
            posture_rate_rad_s: 1.0,
            offline_speed_decel_m_s2: 1.5,
            offline_yaw_decel_rad_s2: 6.0,
            offline_disable_s: 2.0,
            turn_compensation: true,
        }
    }
}

impl Default for RemoteMapConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The remote link as the mapper sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Link {
    /// A remote state arrived this period.
    Online,
    /// Offline for less than `offline_disable_s`: ramping down, enable held.
    Holding,
    /// Offline for longer (or never seen): enable false, disarmed.
    Released,
}

impl Link {
    /// Short name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            Link::Online => "online",
            Link::Holding => "holding",
            Link::Released => "released",
        }
    }
}

/// Remote → [`Command`], one [`RemoteMapper::update`] per control period.
/// Fixed size, `Copy`, no allocation; never panics (NaN or negative `dt_s`
/// counts as 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemoteMapper {
    cfg: RemoteMapConfig,
    link: Link,
    armed: bool,
    offline_s: f32,
    prev: Option<RemoteState>,
    out: Command,
    pitch_trim_rad: f32,
}

impl Default for RemoteMapper {
    fn default() -> Self {
        Self::new(RemoteMapConfig::DEFAULT)
    }
}

/// `x` clamped into `[lo, hi]`; NaN gives `lo` (callers pass finite bounds).
fn clamp_to(x: f32, lo: f32, hi: f32) -> f32 {
    if x.is_nan() {
        lo
    } else {
        x.max(lo).min(hi)
    }
}

/// Moves `current` toward `target` by at most `step` (≥ 0).
fn approach(current: f32, target: f32, step: f32) -> f32 {
    current + clamp_to(target - current, -step, step)
}

/// +1, −1 or 0 from a pair of keys.
fn key_axis(state: &RemoteState, plus: u16, minus: u16) -> f32 {
    f32::from(u8::from(state.key_pressed(plus))) - f32::from(u8::from(state.key_pressed(minus)))
}

impl RemoteMapper {
    /// A mapper that has not seen the remote yet: `Released`, disarmed.
    pub fn new(cfg: RemoteMapConfig) -> Self {
        let leg = clamp_to(cfg.leg_start_m, cfg.leg_min_m, cfg.leg_max_m);
        RemoteMapper {
            cfg,
            link: Link::Released,
            armed: false,
            offline_s: 0.0,
            prev: None,
            out: Command {
                enable: false,
                speed_m_s: 0.0,
                yaw_rate_rad_s: 0.0,
                leg_length_m: leg,
                pitch_rad: 0.0,
                roll_rad: 0.0,
                turn_compensation: cfg.turn_compensation,
                jump: false,
            },
            pitch_trim_rad: 0.0,
        }
    }

    /// The settings in use.
    pub fn config(&self) -> &RemoteMapConfig {
        &self.cfg
    }

    /// The link state after the last update.
    pub fn link(&self) -> Link {
        self.link
    }

    /// `true` once the right switch was seen down (see the arming policy).
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// The command of the last update.
    pub fn command(&self) -> Command {
        self.out
    }

    /// The stick value with the deadband removed, in [−1, 1]; 0 for NaN.
    pub fn shape(&self, v: f32) -> f32 {
        let d = clamp_to(self.cfg.deadband, 0.0, 0.99);
        let v = if v.is_nan() { 0.0 } else { clamp_to(v, -1.0, 1.0) };
        let mag = (v.abs() - d).max(0.0) / (1.0 - d);
        if v < 0.0 {
            -mag
        } else {
            mag
        }
    }

    /// One control period of `dt_s` seconds. `remote` is the last good state
    /// when the remote is online (the device monitor says so), `None` when it
    /// is offline.
    pub fn update(&mut self, remote: Option<&RemoteState>, dt_s: f32) -> Command {
        let dt = clamp_to(dt_s, 0.0, MAX_DT_S);
        match remote {
            Some(state) => self.online(state, dt),
            None => self.offline(dt),
        }
        self.out
    }

    fn online(&mut self, s: &RemoteState, dt: f32) {
        let c = self.cfg;
        self.link = Link::Online;
        self.offline_s = 0.0;
        if s.switch_right == Switch::Down {
            self.armed = true;
        }
        let prev = self.prev.replace(*s);

        let drive = clamp_to(self.shape(s.right_y) + key_axis(s, keys::W, keys::S), -1.0, 1.0);
        let turn = clamp_to(self.shape(s.right_x) - key_axis(s, keys::A, keys::D), -1.0, 1.0);
        let posture_mode = s.switch_left == Switch::Middle;

        let leg_stick = if posture_mode { 0.0 } else { self.shape(s.left_y) };
        let leg_rate = clamp_to(leg_stick + key_axis(s, keys::SHIFT, keys::CTRL), -1.0, 1.0);
        let leg = self.out.leg_length_m + leg_rate * c.leg_rate_m_s * dt;

        let trim_step = key_axis(s, keys::R, keys::V) * c.key_pitch_rate_rad_s * dt;
        self.pitch_trim_rad = clamp_to(self.pitch_trim_rad + trim_step, -c.max_pitch_rad, c.max_pitch_rad);
        let (pitch_target, roll_target) = if posture_mode {
            (self.shape(s.left_y) * c.max_pitch_rad + self.pitch_trim_rad, self.shape(s.left_x) * c.max_roll_rad)
        } else {
            (self.pitch_trim_rad, 0.0)
        };

        let switch_jump = prev.is_some_and(|p| p.switch_left == Switch::Middle) && s.switch_left == Switch::Up;
        let key_jump = prev.is_some_and(|p| !p.key_pressed(keys::F)) && s.key_pressed(keys::F);

        let step = c.posture_rate_rad_s * dt;
        self.out = Command {
            enable: self.armed && s.switch_right != Switch::Down,
            speed_m_s: drive * c.max_speed_m_s,
            // Stick right = turn right = clockwise seen from above = negative.
            yaw_rate_rad_s: -turn * c.max_yaw_rate_rad_s,
            leg_length_m: clamp_to(leg, c.leg_min_m, c.leg_max_m),
            pitch_rad: approach(self.out.pitch_rad, clamp_to(pitch_target, -c.max_pitch_rad, c.max_pitch_rad), step),
            roll_rad: approach(self.out.roll_rad, roll_target, step),
            turn_compensation: c.turn_compensation,
            jump: switch_jump || key_jump,
        };
    }

    fn offline(&mut self, dt: f32) {
        let c = self.cfg;
        // Edges need two consecutive online frames: nothing fires on reconnect.
        self.prev = None;
        self.offline_s += dt;
        if self.link != Link::Released && self.offline_s + TIMER_SLACK_S >= c.offline_disable_s {
            self.link = Link::Released;
        } else if self.link == Link::Online {
            self.link = Link::Holding;
        }
        let released = self.link == Link::Released;
        if released {
            self.armed = false;
            self.pitch_trim_rad = 0.0;
        }
        let posture = c.posture_rate_rad_s * dt;
        self.out = Command {
            enable: self.out.enable && !released,
            speed_m_s: approach(self.out.speed_m_s, 0.0, c.offline_speed_decel_m_s2 * dt),
            yaw_rate_rad_s: approach(self.out.yaw_rate_rad_s, 0.0, c.offline_yaw_decel_rad_s2 * dt),
            leg_length_m: self.out.leg_length_m,
            pitch_rad: approach(self.out.pitch_rad, 0.0, posture),
            roll_rad: approach(self.out.roll_rad, 0.0, posture),
            turn_compensation: c.turn_compensation,
            jump: false,
        };
    }
}

#[cfg(test)]
#[path = "remote_map_tests.rs"]
mod tests;
