//! The DT7 remote link: the DR16 receiver sends one DBUS frame every 14 ms while it is
//! online; the firmware's device monitor times it out after 50 ms without a frame
//! (rust/core/src/devices MonitorConfig::DEFAULT), and every control period the latest
//! frame (or nothing, once timed out) goes through the core's RemoteMapper.

use wheelleg_core::controller::Command;
use wheelleg_core::protocol::dbus::{self, RemoteState, FRAME_LEN};
use wheelleg_core::remote_map::{Link, RemoteMapConfig, RemoteMapper};

use crate::error::SilError;

/// The DR16's frame period, s.
pub const DBUS_PERIOD_S: f64 = 0.014;
/// The firmware's receiver timeout, s.
pub const REMOTE_TIMEOUT_S: f64 = 0.050;

/// The log's code of a mapper link state.
pub fn link_code(l: Link) -> f64 {
    match l {
        Link::Online => 0.0,
        Link::Holding => 1.0,
        Link::Released => 2.0,
    }
}

/// The emulated remote, its receiver and the firmware's mapper.
#[derive(Clone, Debug)]
pub struct RemoteLink {
    mapper: RemoteMapper,
    /// what the operator holds (sent with the next frame)
    pub state: RemoteState,
    /// the receiver sends frames
    pub online: bool,
    frame: Option<[u8; FRAME_LEN]>,
    /// control period of the last frame
    frame_period: Option<i64>,
    every_periods: i64,
    timeout_periods: f64,
}

impl RemoteLink {
    /// A link polled every `period_s` (frames on the control periods nearest 14 ms apart).
    pub fn new(period_s: f64) -> RemoteLink {
        RemoteLink {
            mapper: RemoteMapper::new(RemoteMapConfig::DEFAULT),
            state: RemoteState::NEUTRAL,
            online: true,
            frame: None,
            frame_period: None,
            every_periods: ((DBUS_PERIOD_S / period_s).round_ties_even() as i64).max(1),
            timeout_periods: REMOTE_TIMEOUT_S / period_s,
        }
    }

    /// The firmware's mapper set up for another robot (`RemoteMapConfig::for_robot`), back at power-up.
    pub fn set_mapper_config(&mut self, cfg: RemoteMapConfig) {
        self.mapper = RemoteMapper::new(cfg);
    }

    /// Back to power-up: no frame, mapper released and disarmed, sticks neutral.
    pub fn reset(&mut self) {
        self.mapper = RemoteMapper::new(*self.mapper.config());
        self.state = RemoteState::NEUTRAL;
        self.online = true;
        self.frame = None;
        self.frame_period = None;
    }

    /// Control period `k` of `dt_s`: a frame if one is due, the monitor, the mapper →
    /// the Command of this period and the mapper's link after it.
    pub fn period(&mut self, k: i64, dt_s: f64) -> Result<(Command, Link), SilError> {
        if self.online && self.frame_period.map_or(true, |p| k - p >= self.every_periods) {
            self.frame =
                Some(dbus::encode_dbus(&self.state).map_err(|e| SilError::Value(format!("remote state: {e}")))?);
            self.frame_period = Some(k);
        }
        let timed_out = self.frame_period.map_or(true, |p| (k - p) as f64 > self.timeout_periods);
        let state = match (&self.frame, timed_out) {
            (Some(f), false) => Some(dbus::parse_dbus(f).map_err(|e| SilError::Value(format!("DBUS frame: {e}")))?),
            _ => None,
        };
        let cmd = self.mapper.update(state.as_ref(), dt_s as f32);
        Ok((cmd, self.mapper.link()))
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::unwrap_used)] // exact values are what these tests check
mod tests {
    use super::*;

    #[test]
    fn a_frame_every_7_periods_and_a_timeout_after_50_ms() {
        let mut r = RemoteLink::new(0.002);
        let mut sent = vec![];
        for k in 0..30 {
            let before = r.frame_period;
            assert!(r.period(k, 0.002).is_ok());
            if r.frame_period != before {
                sent.push(k);
            }
        }
        assert_eq!(sent, vec![0, 7, 14, 21, 28]);
        r.online = false;
        let mut links = vec![];
        for k in 30..60 {
            links.push(r.period(k, 0.002).map(|(_, l)| l).ok());
        }
        // last frame at 28: timed out once k − 28 > 25 periods, i.e. from k = 54
        assert!(links[..24].iter().all(|l| *l == Some(Link::Online)), "{links:?}");
        assert!(links[24..].iter().all(|l| *l != Some(Link::Online)), "{links:?}");
    }
}
