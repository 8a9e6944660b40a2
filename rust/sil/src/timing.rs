//! When things happen on the robot: control-period jitter (the command leaves a little after
//! the period's tick), IMU sample-time jitter (the sample the controller gets is a little
//! older than the tick), and the CAN buses serialising their frames at the bit rate, so a
//! loaded bus delays frames and, past its capacity, drops them.
//!
//! Frame lengths are the core's (`wheelleg_core::protocol::bus_load`: worst-case bit
//! stuffing, classic CAN 2.0 at 1 Mbit/s), the one implementation the firmware's
//! compile-time bus check uses too; or, as an option, the stuff bits expected of random
//! data (one per 30 stuffed bits, below), the length an average frame has.

use wheelleg_core::protocol::bus_load::{
    frame_bits_nominal, frame_bits_worst_case, ChassisBuses, BITRATE_BIT_S, C620_FEEDBACK_HZ,
};

use crate::bus::FRAMES;
use crate::layout::{HIPS, MOTORS};

/// Uniform draws per control period: control jitter, IMU sample jitter.
pub const TIMING_COLS: usize = 2;

/// How much the timing varies.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimingModel {
    /// The command leaves uniformly within [0, this) after the period's tick, s.
    pub control_jitter_s: f64,
    /// The IMU sample is uniformly within [0, this) older than the tick, s.
    pub imu_jitter_s: f64,
    /// Serialise the CAN frames at the bus bit rate.
    pub can_timing: bool,
    /// Frame lengths with the stuff bits expected of random data instead of the worst case.
    pub expected_stuffing: bool,
    /// Each hip is commanded every this many periods (None: the firmware's schedule for the
    /// control rate, [`firmware_hip_divider`]; Some(1): every hip every period).
    pub hip_divider: Option<u32>,
}

impl TimingModel {
    /// Any jitter is drawn.
    pub fn jittery(&self) -> bool {
        self.control_jitter_s > 0.0 || self.imu_jitter_s > 0.0
    }
}

/// The firmware's hip turns at `control_hz` (`ChassisBuses::scheduled`: 1 at 500 Hz, 2 at
/// 1 kHz), for this plant's motors.
pub fn firmware_hip_divider(control_hz: u32) -> u32 {
    ChassisBuses::scheduled(control_hz, (MOTORS - HIPS) as u32, HIPS as u32).hip_divider
}

/// The jitters of one period, s, from two uniforms in [0, 1).
pub fn jitters_s(m: &TimingModel, u: &[f64]) -> (f64, f64) {
    let at = |i: usize| u.get(i).copied().unwrap_or(0.0).clamp(0.0, 1.0);
    (m.control_jitter_s * at(0), m.imu_jitter_s * at(1))
}

/// Data bits between stuff bits, expected, for independent fair bits: after a stuff bit
/// (a run of one) four more equal bits end the run of five, 2⁵ − 2 = 30 bits on average.
pub const EXPECTED_BITS_PER_STUFF_BIT: f64 = 30.0;

/// One frame's time on the wire, s (8 data bytes): worst-case stuffing, or the stuff bits
/// expected of random data (`expected_stuffing`).
pub fn frame_time_s(extended: bool, expected_stuffing: bool) -> f64 {
    let nominal = f64::from(frame_bits_nominal(extended, 8));
    let bits = if expected_stuffing {
        let stuffed = if extended { 54.0 + 64.0 } else { 34.0 + 64.0 }; // the stuffed span, as the core's
        nominal + stuffed / EXPECTED_BITS_PER_STUFF_BIT
    } else {
        f64::from(frame_bits_worst_case(extended, 8))
    };
    bits / f64::from(BITRATE_BIT_S)
}

/// What the buses did in one period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PeriodFrames {
    /// Per command frame (4 hips, 1 C620): the time from the period's tick to the end of
    /// the frame, s (the motor acts on it from then, plus the latency).
    pub command_done_s: [f64; HIPS + 1],
    /// Per frame (bus::FRAMES order): not delivered in time (a late feedback frame misses
    /// the next period; a command that could not start before the next tick is replaced).
    pub dropped: [bool; FRAMES],
    /// Per hip: the schedule commands it this period (else it gets no command and sends no
    /// reply; its motor keeps the last command).
    pub hip_scheduled: [bool; HIPS],
}

/// The two buses' schedules: each bus sends one frame at a time, in the order the frames
/// are queued (commands right after the controller, each hip's reply after its command, the
/// C620s' 1 kHz feedback at each millisecond), carrying the backlog over periods. The hips
/// are commanded on the firmware's turns (`ChassisBuses::hip_due`, periods counted from 1
/// as the firmware's loop does).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CanSchedule {
    /// When each bus (index 0: CAN1, 1: CAN2) is free, s since reset.
    busy_until_s: [f64; 2],
    /// Time each bus spent sending, s.
    pub busy_s: [f64; 2],
    /// Time covered, s.
    pub elapsed_s: f64,
    /// Frames dropped for want of bus time, per frame (bus::FRAMES order).
    pub dropped: [u64; FRAMES],
    /// Frame lengths with the expected stuffing (else the worst case).
    pub expected_stuffing: bool,
    /// Each hip is commanded every this many periods (0 or 1: every period).
    pub hip_divider: u32,
    /// Periods scheduled so far.
    periods: u32,
}

impl CanSchedule {
    /// An idle schedule with the frame lengths of `expected_stuffing` (see [`frame_time_s`]),
    /// each hip commanded every `hip_divider` periods.
    pub fn new(expected_stuffing: bool, hip_divider: u32) -> CanSchedule {
        CanSchedule { expected_stuffing, hip_divider, ..CanSchedule::default() }
    }

    /// Whether hip `m` is commanded in period `period` (the core's rule, the firmware's loop).
    fn hip_due(&self, m: usize, period: u32) -> bool {
        let hips =
            ChassisBuses { control_hz: 0, wheel_escs: 0, hip_motors: HIPS as u32, hip_divider: self.hip_divider };
        hips.hip_due(m as u32, period)
    }

    /// Sends `len_s` on `bus` from `ready_s` unless it could not start before `deadline_s`;
    /// the end time, or None (dropped).
    fn send(&mut self, bus: usize, ready_s: f64, len_s: f64, deadline_s: f64) -> Option<f64> {
        let start = ready_s.max(self.busy_until_s[bus]);
        if start >= deadline_s {
            return None;
        }
        self.busy_until_s[bus] = start + len_s;
        self.busy_s[bus] += len_s;
        Some(start + len_s)
    }

    /// The period from `tick_s` to `tick_s + period_s`, commands leaving `send_at_s` after
    /// the tick.
    pub fn period(&mut self, tick_s: f64, period_s: f64, send_at_s: f64) -> PeriodFrames {
        let next = tick_s + period_s;
        self.periods = self.periods.wrapping_add(1);
        let (std, ext) = (frame_time_s(false, self.expected_stuffing), frame_time_s(true, self.expected_stuffing));
        let mut out = PeriodFrames::default();
        // CAN1: the C620s answer at 1 kHz whatever the loop; the command frame in between
        let fb_period = 1.0 / f64::from(C620_FEEDBACK_HZ);
        let mut t = (tick_s / fb_period).ceil() * fb_period;
        let mut wheel_fb_late = false;
        let cmd_ready = tick_s + send_at_s;
        let mut cmd_sent = false;
        while t < next - 1e-12 || !cmd_sent {
            if !cmd_sent && (cmd_ready <= t || t >= next - 1e-12) {
                cmd_sent = true;
                match self.send(0, cmd_ready, std, next) {
                    Some(end) => out.command_done_s[HIPS] = end - tick_s,
                    None => out.dropped[MOTORS + HIPS] = true,
                }
                continue;
            }
            for _ in 0..2 {
                // two ESCs; a reply that ends after the next tick is not read there
                wheel_fb_late |= self.send(0, t, std, t + fb_period).map_or(true, |e| e > next);
            }
            t += fb_period;
        }
        out.dropped[HIPS] = wheel_fb_late;
        out.dropped[HIPS + 1] = wheel_fb_late;
        // CAN2: each due hip's motion command, then its type-2 reply
        for m in 0..HIPS {
            out.hip_scheduled[m] = self.hip_due(m, self.periods);
            if !out.hip_scheduled[m] {
                continue;
            }
            match self.send(1, cmd_ready, ext, next) {
                Some(end) => {
                    out.command_done_s[m] = end - tick_s;
                    out.dropped[m] = self.send(1, end, ext, next).map_or(true, |e| e > next);
                }
                None => {
                    out.dropped[MOTORS + m] = true;
                    out.dropped[m] = true; // no command, no reply
                }
            }
        }
        for (d, &x) in self.dropped.iter_mut().zip(&out.dropped) {
            *d += u64::from(x);
        }
        self.elapsed_s = next;
        out
    }

    /// Measured load of (CAN1, CAN2): time sending over time covered.
    pub fn load(&self) -> [f64; 2] {
        if self.elapsed_s <= 0.0 {
            return [0.0; 2];
        }
        self.busy_s.map(|b| b / self.elapsed_s)
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::unwrap_used)] // exact values are what these tests check
mod tests {
    use super::*;
    use wheelleg_core::protocol::bus_load::ChassisBuses;

    #[test]
    fn jitter_is_uniform_over_its_range() {
        let m = TimingModel { control_jitter_s: 2e-4, imu_jitter_s: 5e-4, ..TimingModel::default() };
        // a low-discrepancy sequence stands for the uniform stream here
        let n = 10_000;
        let draws: Vec<(f64, f64)> = (0..n)
            .map(|k| jitters_s(&m, &[(f64::from(k) + 0.5) / f64::from(n), (f64::from(k) * 0.618_034) % 1.0]))
            .collect();
        let (c, i): (Vec<f64>, Vec<f64>) = draws.into_iter().unzip();
        for (x, j) in [(c, 2e-4), (i, 5e-4)] {
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64;
            assert!(x.iter().all(|v| (0.0..j).contains(v)));
            assert!((mean - j / 2.0).abs() < 0.01 * j, "mean {mean}");
            assert!((var - j * j / 12.0).abs() < 0.01 * j * j / 12.0, "variance {var}");
            // ten equal bins hold a tenth each
            for b in 0..10 {
                let lo = j * f64::from(b) / 10.0;
                let k = x.iter().filter(|&&v| v >= lo && v < lo + j / 10.0).count();
                assert!((k as f64 / x.len() as f64 - 0.1).abs() < 0.005, "bin {b}: {k}");
            }
        }
        assert_eq!(jitters_s(&TimingModel::default(), &[0.7, 0.2]), (0.0, 0.0));
    }

    #[test]
    fn the_buses_serialise_at_the_bit_rate_and_the_load_is_the_cores() {
        let mut s = CanSchedule::default();
        let period = 0.002;
        let mut last = PeriodFrames::default();
        for k in 0..500 {
            last = s.period(f64::from(k) * period, period, 0.0);
        }
        assert!(!last.dropped.iter().any(|&d| d), "{last:?}");
        // hips queue one behind the other: command m ends after m replies and m + 1 commands
        let ext = 160e-6;
        for m in 0..HIPS {
            assert!((last.command_done_s[m] - (2 * m + 1) as f64 * ext).abs() < 1e-9, "hip {m}");
        }
        let core = ChassisBuses { control_hz: 500, wheel_escs: 2, hip_motors: 4, hip_divider: 1 };
        let load = s.load();
        assert!((load[0] * 1000.0 - f64::from(core.can1_load_permille())).abs() < 1.0, "{load:?}");
        assert!((load[1] * 1000.0 - f64::from(core.can2_load_permille())).abs() < 1.0, "{load:?}");
    }

    #[test]
    fn expected_stuffing_shortens_the_frames_and_the_load_against_the_worst_case() {
        // 8-byte frames: 111 / 131 bits unstuffed, 135 / 160 worst case, 114.3 / 134.9 expected
        assert!((frame_time_s(false, true) * 1e6 - (111.0 + 98.0 / 30.0)).abs() < 1e-9);
        assert!((frame_time_s(true, true) * 1e6 - (131.0 + 118.0 / 30.0)).abs() < 1e-9);
        assert!((frame_time_s(true, false) * 1e6 - 160.0).abs() < 1e-9);
        let load = |expected: bool, period: f64| {
            let mut s = CanSchedule::new(expected, 1);
            let mut dropped = 0;
            for k in 0..1000 {
                dropped += s.period(f64::from(k) * period, period, 0.0).dropped.iter().filter(|&&d| d).count();
            }
            (s.load(), dropped)
        };
        let ((worst, _), (avg, _)) = (load(false, 0.002), load(true, 0.002));
        for bus in 0..2 {
            let ratio = avg[bus] / worst[bus];
            assert!((0.83..0.87).contains(&ratio), "bus {bus}: {ratio}");
        }
        // at 1 kHz four hips need 4 × 2 × 134.9 µs = 1.08 ms of every 1 ms even so: still past capacity
        let (_, dropped) = load(true, 0.001);
        assert!(dropped > 100, "{dropped}");
    }

    #[test]
    fn at_1_khz_the_hips_take_the_firmwares_turns_and_fit() {
        assert_eq!(firmware_hip_divider(500), 1);
        assert_eq!(firmware_hip_divider(1000), 2);
        let mut s = CanSchedule::new(false, firmware_hip_divider(1000));
        let period = 0.001;
        let mut commanded = [0u32; HIPS];
        for k in 0..1000 {
            let p = s.period(f64::from(k) * period, period, 0.0);
            assert!(!p.dropped.iter().any(|&d| d), "period {k}: {p:?}");
            // two hips a period, each every other period: A joints in one, E joints in the next
            assert_eq!(p.hip_scheduled.iter().filter(|&&x| x).count(), 2, "period {k}");
            assert_eq!(
                p.hip_scheduled,
                if k % 2 == 0 { [false, true, false, true] } else { [true, false, true, false] }
            );
            for (c, &x) in commanded.iter_mut().zip(&p.hip_scheduled) {
                *c += u32::from(x);
            }
        }
        assert_eq!(commanded, [500; HIPS]);
        let core = ChassisBuses::scheduled(1000, 2, 4);
        let load = s.load();
        assert!((load[0] * 1000.0 - f64::from(core.can1_load_permille())).abs() < 1.0, "{load:?}");
        assert!((load[1] * 1000.0 - f64::from(core.can2_load_permille())).abs() < 1.0, "{load:?}");
    }

    #[test]
    fn past_capacity_the_bus_drops_frames() {
        // every hip every period (a schedule the firmware does not run): at 1 kHz four hips need 4 × 2 × 160 µs = 1.28 ms of every 1 ms: 128 % of CAN2
        let mut s = CanSchedule::default();
        let period = 0.001;
        let mut dropped = 0;
        for k in 0..1000 {
            let p = s.period(f64::from(k) * period, period, 0.0);
            dropped += p.dropped[..HIPS].iter().filter(|&&d| d).count();
        }
        assert!(dropped > 500, "{dropped} hip replies dropped");
        assert!(s.load()[1] > 0.95 && s.load()[1] < 1.001, "{:?}", s.load());
        // a late start delays the commands by as much
        let mut late = CanSchedule::default();
        let p = late.period(0.0, 0.002, 1e-4);
        assert!((p.command_done_s[0] - (1e-4 + 160e-6)).abs() < 1e-12);
    }
}
