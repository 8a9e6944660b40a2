//! The gyro's scale about the vertical and its turntable calibration.
//!
//! Without a magnetometer the heading is the integral of the gyro: a gyro that reads
//! (1 + e) times the rate turns the robot short by e of every angle asked for (the
//! BMI088's sensitivity tolerance is ±1 %; the typical plant's 0.4 % left s15's
//! 229° turn 0.9° short and s04a's 90° 0.36° short). The mounting calibration
//! (`imu_mounting`) sees gravity only and cannot show it; a known rotation can.
//! [`GyroScale`] is the correction the IMU frontend ([`crate::imu_frame::ImuFrontend`])
//! applies to the body-z rate of every sample, in the firmware and in the SIL.
//!
//! **Procedure** ([`TurnCalibration`], after the level calibration; the result goes to
//! flash with it, `config_store`): lay the robot level on its bumpers on a turntable with
//! an index stop (chassis disabled, hands off), and give the start gesture
//! ([`turn_gesture`]: both switches down, both sticks held to their *upper outer*
//! corners) for [`TurnConfig::hold_s`]. Then
//! 1. *Bias*: `bias_s` of still samples (every rate below `still_rate_rad_s`; a sample
//!    that is not restarts it): the gyro's rate about the measured vertical (the mean
//!    specific force's direction) at rest is its bias;
//! 2. *Turning*: turn the table by whole turns back onto its stop; the routine integrates
//!    the rate about that vertical;
//! 3. once the integral passed half a turn and the robot has been still for `settle_s`
//!    and then `bias_s` (a second average), the bias over the turn is interpolated
//!    between the two averages (a bias that walks linearly cancels), and the angle read
//!    over the whole turns it made is the scale: e = |∫| / (2π·n) − 1, refused beyond
//!    `max_error` (not a whole turn, or not a gyro).
//!
//! Limits: the bias left after the averages (their noise, the walk's departure from a line
//! over the turn) reads as scale (SIL, the typical plant's walk: ~2e-4, 0.05° on 229°); a tilt of
//! the table α reads as 1 − cos α (2°: 6e-4). The scale is measured about the body's z
//! axis, and only that axis is corrected: the heading is what it sets.
use crate::math;
use crate::protocol::dbus::{RemoteState, Switch};

/// Largest |scale error| a record may hold and the routine accepts (of 1).
pub const MAX_GYRO_SCALE_ERROR: f32 = 0.05;

/// The correction of the gyro's rate about the body's z axis: reading = (1 + e) · rate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GyroScale {
    /// The scale error e of the body-z rate (of 1; 0: uncalibrated).
    pub z_error: f32,
}

impl GyroScale {
    /// The uncalibrated gyro (no correction).
    pub const NONE: GyroScale = GyroScale { z_error: 0.0 };

    /// The correction of scale error `z_error` (a non-finite or implausible one: none).
    pub fn new(z_error: f32) -> GyroScale {
        if z_error.is_finite() && z_error.abs() <= MAX_GYRO_SCALE_ERROR {
            GyroScale { z_error }
        } else {
            GyroScale::NONE
        }
    }

    /// This correction followed by a residual one measured through it: (1 + e)(1 + r) − 1.
    pub fn then(&self, residual: GyroScale) -> GyroScale {
        GyroScale::new((1.0 + self.z_error) * (1.0 + residual.z_error) - 1.0)
    }

    /// A body-frame rate with its z component divided by (1 + e) (none: bit for bit).
    pub fn correct(&self, gyro_rad_s: [f32; 3]) -> [f32; 3] {
        if self.z_error == 0.0 {
            return gyro_rad_s;
        }
        let [x, y, z] = gyro_rad_s;
        [x, y, z / (1.0 + self.z_error)]
    }
}

/// Tunables of the turntable calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurnConfig {
    /// Time the start gesture must be held (s).
    pub hold_s: f32,
    /// Stick deflection that counts as "in the corner" (of 1).
    pub corner: f32,
    /// Length of the still average that gives the bias (s).
    pub bias_s: f32,
    /// Largest |rate| of a still sample (rad/s).
    pub still_rate_rad_s: f32,
    /// Still time after the turn before the second bias average (`bias_s` long) begins (s).
    pub settle_s: f32,
    /// Largest |scale error| accepted (of 1).
    pub max_error: f32,
    /// Longest the routine may take after the gesture (s).
    pub timeout_s: f32,
}

impl TurnConfig {
    /// Defaults: 2 s gesture, 2 s still average within 0.05 rad/s (the level routine's), a turn
    /// ended by 1 s of rest and a second 2 s average, scale within ±5 %, 60 s in all.
    pub const DEFAULT: TurnConfig = TurnConfig {
        hold_s: 2.0,
        corner: 0.9,
        bias_s: 2.0,
        still_rate_rad_s: 0.05,
        settle_s: 1.0,
        max_error: MAX_GYRO_SCALE_ERROR,
        timeout_s: 60.0,
    };
}

impl Default for TurnConfig {
    fn default() -> Self {
        TurnConfig::DEFAULT
    }
}

/// Why a turntable calibration stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TurnError {
    /// The right switch left "down", the remote was lost, or the chassis was enabled.
    Aborted,
    /// Not done within the timeout (not still for the bias, or never turned back to rest).
    Timeout,
    /// The angle read is this far (of 1) from whole turns, beyond `max_error`.
    NotWholeTurns(f32),
}

/// Where the routine is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TurnState {
    /// Waiting for the gesture.
    Idle,
    /// Gesture held for `held_s`.
    Armed {
        /// Time held (s).
        held_s: f32,
    },
    /// Averaging still samples: the bias about the vertical.
    Bias {
        /// Time since the start (s).
        elapsed_s: f32,
        /// Still time averaged (s).
        still_s: f32,
        /// Mean rate (rad/s, body frame) and mean specific force (m/s²) so far.
        gyro_rad_s: [f32; 3],
        /// Mean specific force (m/s², body frame).
        accel_m_s2: [f32; 3],
        /// Samples averaged.
        n: u32,
    },
    /// Integrating the turn.
    Turning {
        /// Time since the start (s).
        elapsed_s: f32,
        /// The vertical (unit, body frame).
        up: [f32; 3],
        /// The bias about it before the turn (rad/s).
        bias_rad_s: f32,
        /// The rate about it integrated since the bias average, bias not removed (rad).
        raw_rad: f32,
        /// Time integrated (s).
        turn_s: f32,
        /// Still time since the last moving sample (s).
        still_s: f32,
        /// The rate integrated over that still time (rad): the bias after the turn.
        still_rad: f32,
    },
    /// Calibrated.
    Done(GyroScale),
    /// Stopped.
    Failed(TurnError),
}

/// The start gesture: both switches down, left stick up-left, right stick up-right.
pub fn turn_gesture(s: &RemoteState, corner: f32) -> bool {
    s.switch_left == Switch::Down
        && s.switch_right == Switch::Down
        && s.left_x <= -corner
        && s.left_y >= corner
        && s.right_x >= corner
        && s.right_y >= corner
}

/// The routine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurnCalibration {
    cfg: TurnConfig,
    state: TurnState,
}

impl TurnCalibration {
    /// Idle.
    pub fn new(cfg: TurnConfig) -> Self {
        TurnCalibration { cfg, state: TurnState::Idle }
    }

    /// Where the routine is.
    pub fn state(&self) -> TurnState {
        self.state
    }

    /// One period: the remote, this period's IMU sample (gyro rad/s, specific force m/s²,
    /// body frame as the frontend's mounting makes it, *before* any scale correction;
    /// `None`: no sample), whether the chassis is disabled, the period (s). Returns the
    /// scale once, when it is accepted; the result holds until the gesture is given again.
    pub fn update(
        &mut self,
        remote: Option<&RemoteState>,
        sample: Option<([f32; 3], [f32; 3])>,
        chassis_idle: bool,
        dt_s: f32,
    ) -> Option<GyroScale> {
        use TurnState::*;
        let dt = if dt_s.is_finite() { dt_s.clamp(0.0, 0.1) } else { 0.0 };
        let gesture = remote.is_some_and(|s| turn_gesture(s, self.cfg.corner)) && chassis_idle;
        let keep = remote.is_some_and(|s| s.switch_right == Switch::Down) && chassis_idle;
        let running = matches!(self.state, Bias { .. } | Turning { .. });
        self.state = match self.state {
            _ if running && !keep => Failed(TurnError::Aborted),
            Bias { elapsed_s, .. } | Turning { elapsed_s, .. } if elapsed_s + dt > self.cfg.timeout_s => {
                Failed(TurnError::Timeout)
            }
            Idle | Armed { .. } if !gesture => Idle,
            Idle => Armed { held_s: 0.0 },
            Armed { held_s } if held_s + dt >= self.cfg.hold_s => {
                Bias { elapsed_s: 0.0, still_s: 0.0, gyro_rad_s: [0.0; 3], accel_m_s2: [0.0; 3], n: 0 }
            }
            Armed { held_s } => Armed { held_s: held_s + dt },
            Bias { .. } | Turning { .. } => self.step(sample, dt),
            // the result is shown while the gesture is held; released, the next one starts anew
            Done(_) | Failed(_) if gesture => self.state,
            Done(_) | Failed(_) => Idle,
        };
        match self.state {
            Done(scale) if running => Some(scale),
            _ => None,
        }
    }

    fn step(&self, sample: Option<([f32; 3], [f32; 3])>, dt: f32) -> TurnState {
        use TurnState::*;
        let still = |g: [f32; 3]| g.iter().all(|w| w.abs() < self.cfg.still_rate_rad_s);
        match (self.state, sample) {
            (Bias { elapsed_s, still_s, gyro_rad_s, accel_m_s2, n }, Some((g, a))) if still(g) => {
                let n = n + 1;
                let mean = |m: [f32; 3], v: [f32; 3]| {
                    let k = 1.0 / n as f32;
                    [m[0] + (v[0] - m[0]) * k, m[1] + (v[1] - m[1]) * k, m[2] + (v[2] - m[2]) * k]
                };
                let (gyro_rad_s, accel_m_s2) = (mean(gyro_rad_s, g), mean(accel_m_s2, a));
                if still_s + dt < self.cfg.bias_s {
                    return Bias { elapsed_s: elapsed_s + dt, still_s: still_s + dt, gyro_rad_s, accel_m_s2, n };
                }
                let norm = math::sqrt(dot(accel_m_s2, accel_m_s2)).max(1e-6);
                let up = [accel_m_s2[0] / norm, accel_m_s2[1] / norm, accel_m_s2[2] / norm];
                let bias_rad_s = dot(gyro_rad_s, up);
                Turning {
                    elapsed_s: elapsed_s + dt,
                    up,
                    bias_rad_s,
                    raw_rad: 0.0,
                    turn_s: 0.0,
                    still_s: 0.0,
                    still_rad: 0.0,
                }
            }
            (Bias { elapsed_s, .. }, _) => {
                // a moving sample (or none) restarts the average
                Bias { elapsed_s: elapsed_s + dt, still_s: 0.0, gyro_rad_s: [0.0; 3], accel_m_s2: [0.0; 3], n: 0 }
            }
            (Turning { elapsed_s, up, bias_rad_s, raw_rad, turn_s, still_s, still_rad }, Some((g, _))) => {
                let rate = dot(g, up);
                let (raw_rad, turn_s) = (raw_rad + rate * dt, turn_s + dt);
                // the second average: the still time's after its first settle_s (the turn's slow tail)
                let (still_s, still_rad) = match still(g) {
                    true if still_s + dt > self.cfg.settle_s => (still_s + dt, still_rad + rate * dt),
                    true => (still_s + dt, 0.0),
                    false => (0.0, 0.0),
                };
                let turned = (raw_rad - bias_rad_s * turn_s).abs() > core::f32::consts::PI;
                if turned && still_s >= self.cfg.settle_s + self.cfg.bias_s {
                    // the bias between the averages before and after, at the integral's middle (their
                    // centres are turn_s apart, the first bias_s / 2 before its start): a linear walk cancels
                    let after = still_rad / (still_s - self.cfg.settle_s).max(dt);
                    let w = ((turn_s + self.cfg.bias_s) / (2.0 * turn_s)).min(1.0);
                    let bias = bias_rad_s + (after - bias_rad_s) * w;
                    return self.result(raw_rad - bias * turn_s);
                }
                Turning { elapsed_s: elapsed_s + dt, up, bias_rad_s, raw_rad, turn_s, still_s, still_rad }
            }
            (Turning { elapsed_s, up, bias_rad_s, raw_rad, turn_s, .. }, None) => {
                // a gap: the rate is unknown, the angle is not integrated and the still time restarts
                Turning { elapsed_s: elapsed_s + dt, up, bias_rad_s, raw_rad, turn_s, still_s: 0.0, still_rad: 0.0 }
            }
            (s, _) => s,
        }
    }

    /// The scale of an angle `angle_rad` read over the nearest whole number of turns.
    fn result(&self, angle_rad: f32) -> TurnState {
        let turns = libm::roundf(angle_rad.abs() / core::f32::consts::TAU).max(1.0);
        let e = angle_rad.abs() / (core::f32::consts::TAU * turns) - 1.0;
        if e.abs() > self.cfg.max_error {
            TurnState::Failed(TurnError::NotWholeTurns(e))
        } else {
            TurnState::Done(GyroScale::new(e))
        }
    }
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::float_cmp)]
mod tests {
    use super::*;

    const DT: f32 = 0.002;

    fn gesture() -> RemoteState {
        RemoteState {
            switch_left: Switch::Down,
            switch_right: Switch::Down,
            left_x: -1.0,
            left_y: 1.0,
            right_x: 1.0,
            right_y: 1.0,
            ..RemoteState::NEUTRAL
        }
    }

    /// Runs the routine through the gesture and rest, a turn of `angle_rad` in 6 s at scale
    /// (1 + e) with gyro bias `bias` (its z part walking by `drift` rad/s per s), then rest.
    fn run(angle_rad: f32, e: f32, bias: [f32; 3], tilt_rad: f32) -> (Option<GyroScale>, TurnState) {
        run_drifting(angle_rad, e, bias, tilt_rad, 0.0)
    }

    fn run_drifting(
        angle_rad: f32,
        e: f32,
        bias: [f32; 3],
        tilt_rad: f32,
        drift: f32,
    ) -> (Option<GyroScale>, TurnState) {
        let mut c = TurnCalibration::new(TurnConfig::DEFAULT);
        let r = gesture();
        // the body tilted about x: the vertical in the body frame
        let up = [0.0, tilt_rad.sin(), tilt_rad.cos()];
        let accel = [9.81 * up[0], 9.81 * up[1], 9.81 * up[2]];
        let turn_s = 6.0f32;
        let mut out = None;
        let n = (20.0 / DT) as usize;
        for k in 0..n {
            let t = k as f32 * DT - 5.0; // the turn from 5 s on
            let rate = if (0.0..turn_s).contains(&t) {
                angle_rad / turn_s * (1.0 - (core::f32::consts::TAU * t / turn_s).cos())
            } else {
                0.0
            };
            let bz = bias[2] + drift * k as f32 * DT;
            let g = [bias[0], bias[1] + (1.0 + e) * rate * up[1], bz + (1.0 + e) * rate * up[2]];
            if let Some(s) = c.update(Some(&r), Some((g, accel)), true, DT) {
                assert!(out.is_none(), "the result comes once");
                out = Some(s);
            }
        }
        (out, c.state())
    }

    #[test]
    fn one_turn_reads_the_scale_error_with_the_bias_removed() {
        for e in [-0.01f32, 0.004, 0.02] {
            let (s, _) = run(core::f32::consts::TAU, e, [0.002, -0.001, 0.003], 0.0);
            let s = s.expect("calibrated");
            assert!((s.z_error - e).abs() < 2e-4, "e {e}: read {}", s.z_error);
        }
    }

    #[test]
    fn a_bias_walking_linearly_over_the_turn_cancels() {
        // 1e-4 rad/s per s: the bias before the turn alone reads 6e-4 rad/s less than its mean
        // over it (8 s on), 6e-4·6 s / 2π ≈ 6e-4 of scale; the mean of before and after does not.
        let (s, _) = run_drifting(core::f32::consts::TAU, 0.004, [0.0, 0.0, 0.002], 0.0, 1e-4);
        let s = s.expect("calibrated");
        assert!((s.z_error - 0.004).abs() < 1e-4, "read {}", s.z_error);
    }

    #[test]
    fn two_turns_either_way_and_a_tilted_table_read_the_same() {
        let (s, _) = run(-2.0 * core::f32::consts::TAU, 0.004, [0.0, 0.0, 0.003], 0.05);
        assert!((s.expect("calibrated").z_error - 0.004).abs() < 2e-4);
    }

    #[test]
    fn no_turn_or_not_whole_turns_are_refused() {
        let (s, state) = run(1.2 * core::f32::consts::PI, 0.0, [0.0; 3], 0.0);
        assert_eq!(s, None);
        assert!(matches!(state, TurnState::Failed(TurnError::NotWholeTurns(_))), "{state:?}");
        let (s, state) = run(0.0, 0.0, [0.0; 3], 0.0);
        assert_eq!(s, None);
        assert!(matches!(state, TurnState::Turning { .. }), "{state:?}");
    }

    #[test]
    fn releasing_the_right_switch_aborts() {
        let mut c = TurnCalibration::new(TurnConfig::DEFAULT);
        let still = Some(([0.0; 3], [0.0, 0.0, 9.81]));
        for _ in 0..((TurnConfig::DEFAULT.hold_s + 0.5) / DT) as usize {
            c.update(Some(&gesture()), still, true, DT);
        }
        assert!(matches!(c.state(), TurnState::Bias { .. }), "{:?}", c.state());
        let up = RemoteState { switch_right: Switch::Up, ..gesture() };
        c.update(Some(&up), still, true, DT);
        assert_eq!(c.state(), TurnState::Failed(TurnError::Aborted));
    }

    #[test]
    fn the_correction_divides_the_z_rate_only() {
        assert_eq!(GyroScale::NONE.correct([0.1, 0.2, 0.3]), [0.1, 0.2, 0.3]);
        let c = GyroScale::new(0.004).correct([0.1, 0.2, 1.004]);
        assert_eq!(&c[..2], &[0.1, 0.2]);
        assert!((c[2] - 1.0).abs() < 1e-6);
        assert_eq!(GyroScale::new(0.2), GyroScale::NONE);
        assert_eq!(GyroScale::new(f32::NAN), GyroScale::NONE);
    }
}
