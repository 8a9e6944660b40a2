//! Hip zero calibration on the mechanical stops, started from the remote.
//!
//! **Start** ([`start_gesture`]): with the chassis disabled, both switches
//! down and both sticks held to their lower inner corners — left stick down
//! and right, right stick down and left — for [`CalibrationConfig::hold_s`]
//! (2 s). Driving never needs both sticks pulled down and inwards, and the
//! right switch down disables the chassis, so it cannot happen by accident
//! while the robot balances.
//!
//! **Procedure** (one [`HipCalibration::update`] per control period):
//! 1. *Pushing*: each hip gets a small torque towards its "lying" stop
//!    (q < 0, motor frame `sign · −push_nm`) until all four are still
//!    (|ω| < `still_speed_rad_s` for `still_s`), i.e. held on the stops;
//! 2. *Zeroing*: one CyberGear set-mechanical-zero frame (type 6) per hip;
//! 3. *Verifying*: every hip must report an angle within `verify_tol_rad` of
//!    0 in a fresh frame after the zero; the read-back angles are the new
//!    zero offsets (`config_store::calibrated`), which the firmware writes
//!    to flash.
//!
//! With [`CalibrationConfig::set_zero`] off (motors without a set-zero
//! command, and the SIL's CyberGear, which emulates none) steps 2–3 are
//! replaced by the mean reading of each hip over the still time: the reading
//! on the stop is the zero offset, the same zero the set-zero path reads
//! back as 0.
//!
//! Releasing the right switch from down, losing the remote or a hip, or a
//! timeout aborts with [`CalibrationError`]; the torques stop at once.
//! `Done` and `Failed` are held (for the indicator) for 3 s and then until
//! the gesture is released.

use crate::protocol::dbus::{RemoteState, Switch};

/// Tunables of the routine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationConfig {
    /// Time the start gesture must be held (s).
    pub hold_s: f32,
    /// Stick deflection that counts as "in the corner" (of 1).
    pub corner: f32,
    /// Torque pushing each hip onto its stop (N·m, motor shaft).
    pub push_nm: f32,
    /// Speed below which a hip counts as still (rad/s).
    pub still_speed_rad_s: f32,
    /// Time all four must be still (s).
    pub still_s: f32,
    /// Longest push before giving up (s).
    pub push_timeout_s: f32,
    /// Largest |angle| read back after the zero (rad).
    pub verify_tol_rad: f32,
    /// Periods after the zero frames whose readings are ignored (in flight).
    pub verify_skip_periods: u32,
    /// Longest wait for the read-back (s).
    pub verify_timeout_s: f32,
    /// `Done` / `Failed` are shown at least this long (s), then until the gesture is released.
    pub show_result_s: f32,
    /// Zero the motors (type-6 frame, read back ≈ 0); off: record the reading on the stop.
    pub set_zero: bool,
}

impl CalibrationConfig {
    /// Defaults: 2 s gesture, 0.5 N·m push, still for 0.5 s within 3 s,
    /// read-back within 0.01 rad in 0.2 s, result shown for 3 s.
    pub const DEFAULT: CalibrationConfig = CalibrationConfig {
        hold_s: 2.0,
        corner: 0.9,
        push_nm: 0.5,
        still_speed_rad_s: 0.05,
        still_s: 0.5,
        push_timeout_s: 3.0,
        verify_tol_rad: 0.01,
        verify_skip_periods: 2,
        verify_timeout_s: 0.2,
        show_result_s: 3.0,
        set_zero: true,
    };
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig::DEFAULT
    }
}

/// One hip's reading this period, in its motor frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HipReading {
    /// Shaft angle (rad).
    pub angle_rad: f32,
    /// Shaft speed (rad/s).
    pub speed_rad_s: f32,
    /// A new frame arrived this period.
    pub fresh: bool,
}

/// Why a calibration stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CalibrationError {
    /// The right switch left "down" or the remote was lost.
    Aborted,
    /// Hip `k` has no reading.
    HipOffline(usize),
    /// The hips did not come to rest on the stops in time.
    NotStill,
    /// Hip `k` did not read back ≈ 0 after the zero (its last angle, rad).
    ReadBack(usize, f32),
}

/// Where the routine is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CalibrationState {
    /// Waiting for the gesture.
    Idle,
    /// Gesture held for `held_s`.
    Armed {
        /// Time held (s).
        held_s: f32,
    },
    /// Pushing the hips onto the stops.
    Pushing {
        /// Time pushing (s).
        elapsed_s: f32,
        /// Time all four have been still (s).
        still_s: f32,
        /// Sum of each hip's readings while still (rad).
        sum_rad: [f32; 4],
        /// Readings summed.
        n: u32,
    },
    /// Set-zero frames go out this period.
    Zeroing,
    /// Waiting for the read-back.
    Verifying {
        /// Time since the zero (s).
        elapsed_s: f32,
        /// Periods since the zero.
        periods: u32,
        /// Hips read back within tolerance.
        verified: [bool; 4],
        /// Their read-back angles (rad).
        angle_rad: [f32; 4],
    },
    /// Calibrated: the read-back zero offsets (rad).
    Done {
        /// Offsets to store.
        zero_rad: [f32; 4],
    },
    /// Stopped.
    Failed(CalibrationError),
}

impl CalibrationState {
    /// The routine drives the hips (the controller's hip torques are overridden).
    pub fn drives_hips(&self) -> bool {
        matches!(
            self,
            CalibrationState::Pushing { .. } | CalibrationState::Zeroing | CalibrationState::Verifying { .. }
        )
    }
}

/// What the firmware does this period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CalibrationOutput {
    /// Hip torques (N·m, motor frames) while the routine drives them.
    pub hip_torque_nm: Option<[f32; 4]>,
    /// Send the set-mechanical-zero frame to every hip this period.
    pub set_zero: bool,
    /// Once, when verified: the zero offsets to write to flash.
    pub finished: Option<[f32; 4]>,
}

/// The start gesture: both switches down, left stick down-right, right stick down-left.
pub fn start_gesture(s: &RemoteState, corner: f32) -> bool {
    s.switch_left == Switch::Down
        && s.switch_right == Switch::Down
        && s.left_x >= corner
        && s.left_y <= -corner
        && s.right_x <= -corner
        && s.right_y <= -corner
}

/// The routine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HipCalibration {
    cfg: CalibrationConfig,
    /// Motor sign per hip (`MotorMap::sign`): reading = sign · q + zero.
    sign: [f32; 4],
    state: CalibrationState,
    /// Time `Done` / `Failed` has been shown (s).
    shown_s: f32,
}

impl HipCalibration {
    /// Idle, for hips with motor signs `sign`.
    pub fn new(cfg: CalibrationConfig, sign: [f32; 4]) -> Self {
        HipCalibration { cfg, sign, state: CalibrationState::Idle, shown_s: 0.0 }
    }

    /// Where the routine is.
    pub fn state(&self) -> CalibrationState {
        self.state
    }

    /// One period. `chassis_idle`: the controller is disabled (not driving).
    pub fn update(
        &mut self,
        remote: Option<&RemoteState>,
        hips: &[Option<HipReading>; 4],
        chassis_idle: bool,
        dt_s: f32,
    ) -> CalibrationOutput {
        use CalibrationState::*;
        let dt = if dt_s.is_finite() { dt_s.clamp(0.0, 0.1) } else { 0.0 };
        let gesture = remote.is_some_and(|s| start_gesture(s, self.cfg.corner));
        let switch_down = remote.is_some_and(|s| s.switch_right == Switch::Down);
        let offline = hips.iter().position(Option::is_none);
        let mut out = CalibrationOutput::default();
        let was_done = matches!(self.state, Done { .. });
        let was_result = matches!(self.state, Done { .. } | Failed(_));
        self.state = match self.state {
            Idle | Armed { .. } if !(gesture && chassis_idle && offline.is_none()) => Idle,
            Idle => Armed { held_s: 0.0 },
            Armed { held_s } if held_s + dt >= self.cfg.hold_s => {
                Pushing { elapsed_s: 0.0, still_s: 0.0, sum_rad: [0.0; 4], n: 0 }
            }
            Armed { held_s } => Armed { held_s: held_s + dt },
            Pushing { .. } | Zeroing | Verifying { .. } if !switch_down => Failed(CalibrationError::Aborted),
            Pushing { .. } | Zeroing | Verifying { .. } if offline.is_some() => {
                Failed(CalibrationError::HipOffline(offline.unwrap_or(0)))
            }
            Pushing { elapsed_s, still_s, sum_rad, n } => self.push(elapsed_s, still_s, sum_rad, n, hips, dt),
            Zeroing => {
                out.set_zero = true;
                Verifying { elapsed_s: 0.0, periods: 0, verified: [false; 4], angle_rad: [0.0; 4] }
            }
            Verifying { elapsed_s, periods, verified, angle_rad } => {
                self.verify(elapsed_s + dt, periods + 1, verified, angle_rad, hips)
            }
            Done { .. } | Failed(_) if gesture || self.shown_s < self.cfg.show_result_s => self.state,
            Done { .. } | Failed(_) => Idle,
        };
        self.shown_s =
            if was_result && matches!(self.state, Done { .. } | Failed(_)) { self.shown_s + dt } else { 0.0 };
        if let (Done { zero_rad }, false) = (self.state, was_done) {
            out.finished = Some(zero_rad);
        }
        if self.state.drives_hips() {
            let p = self.cfg.push_nm;
            out.hip_torque_nm = Some(self.sign.map(|s| -s * p));
        }
        out
    }

    fn push(
        &self,
        elapsed_s: f32,
        still_s: f32,
        mut sum_rad: [f32; 4],
        mut n: u32,
        hips: &[Option<HipReading>; 4],
        dt: f32,
    ) -> CalibrationState {
        let still = hips.iter().all(|h| h.is_some_and(|h| h.speed_rad_s.abs() < self.cfg.still_speed_rad_s));
        let still_s = if still { still_s + dt } else { 0.0 };
        if still {
            for (s, h) in sum_rad.iter_mut().zip(hips) {
                *s += h.map_or(0.0, |h| h.angle_rad);
            }
            n += 1;
        } else {
            (sum_rad, n) = ([0.0; 4], 0);
        }
        if still_s >= self.cfg.still_s && self.cfg.set_zero {
            CalibrationState::Zeroing
        } else if still_s >= self.cfg.still_s {
            CalibrationState::Done { zero_rad: sum_rad.map(|s| s / n.max(1) as f32) }
        } else if elapsed_s + dt > self.cfg.push_timeout_s {
            CalibrationState::Failed(CalibrationError::NotStill)
        } else {
            CalibrationState::Pushing { elapsed_s: elapsed_s + dt, still_s, sum_rad, n }
        }
    }

    fn verify(
        &self,
        elapsed_s: f32,
        periods: u32,
        mut verified: [bool; 4],
        mut angle_rad: [f32; 4],
        hips: &[Option<HipReading>; 4],
    ) -> CalibrationState {
        if periods > self.cfg.verify_skip_periods {
            for ((v, a), h) in verified.iter_mut().zip(angle_rad.iter_mut()).zip(hips) {
                if let Some(h) = h.filter(|h| h.fresh) {
                    *a = h.angle_rad;
                    *v = h.angle_rad.abs() <= self.cfg.verify_tol_rad;
                }
            }
        }
        if verified.iter().all(|&v| v) {
            CalibrationState::Done { zero_rad: angle_rad }
        } else if elapsed_s > self.cfg.verify_timeout_s {
            let k = verified.iter().position(|&v| !v).unwrap_or(0);
            CalibrationState::Failed(CalibrationError::ReadBack(k, angle_rad.get(k).copied().unwrap_or(f32::NAN)))
        } else {
            CalibrationState::Verifying { elapsed_s, periods, verified, angle_rad }
        }
    }
}

#[cfg(test)]
#[path = "calibration_tests.rs"]
mod tests;
