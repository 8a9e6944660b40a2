//! The IMU half of the sensor-frame assembly, written once for the firmware and the
//! SIL plant: one gyro + accelerometer sample (body frame, as
//! [`crate::protocol::bmi088::decode_sample`] gives it) → the attitude filter
//! ([`Ahrs`], aided by the body's acceleration the controller knows) → the
//! [`ImuReading`] of the [`crate::controller::SensorFrame`]: the filter's attitude,
//! the gyro with the filter's bias estimate removed, the specific force as measured.
//!
//! The motor half is the codecs' `motor_feedback` (protocol::cybergear, protocol::c620).

use crate::ahrs::{Ahrs, AhrsConfig};
use crate::controller::ImuReading;

/// The on-board IMU pipeline: the attitude filter and what it makes of each sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuFrontend {
    ahrs: Ahrs,
}

impl ImuFrontend {
    /// A filter waiting for its first plausible accelerometer sample (power-up).
    pub fn new(config: AhrsConfig) -> Self {
        ImuFrontend { ahrs: Ahrs::new(config) }
    }

    /// A filter already converged at `quat_wxyz` (body → world, w x y z): a robot that
    /// was powered and still for a while.
    pub fn settled(config: AhrsConfig, quat_wxyz: [f32; 4]) -> Self {
        ImuFrontend { ahrs: Ahrs::settled(config, quat_wxyz) }
    }

    /// The attitude filter (its bias estimate and status).
    pub fn ahrs(&self) -> &Ahrs {
        &self.ahrs
    }

    /// One sample: gyro (rad/s) and specific force (m/s²), body frame, `dt_s` since the
    /// previous sample; `aid_m_s2` is the body's known acceleration in the level heading
    /// frame (forward, left, up; m/s², gravity excluded — the controller's
    /// `attitude_aid_m_s2`, zeros for none). `None` until the filter has an attitude
    /// (no plausible accelerometer sample yet, or none since a gap in the data).
    pub fn update(
        &mut self,
        gyro_rad_s: [f32; 3],
        accel_m_s2: [f32; 3],
        aid_m_s2: [f32; 3],
        dt_s: f32,
    ) -> Option<ImuReading> {
        let quat_wxyz = self.ahrs.update_aided(gyro_rad_s, accel_m_s2, aid_m_s2, dt_s);
        if !self.ahrs.status().initialised {
            return None;
        }
        let bias = self.ahrs.gyro_bias_rad_s();
        let ([gx, gy, gz], [bx, by, bz]) = (gyro_rad_s, bias);
        let gyro_rad_s = [gx - bx, gy - by, gz - bz];
        Some(ImuReading { quat_wxyz, gyro_rad_s, accel_m_s2 })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]
mod tests {
    use super::*;

    const DT: f32 = 0.002;

    #[test]
    fn no_reading_before_the_filter_has_an_attitude() {
        let mut f = ImuFrontend::new(AhrsConfig::DEFAULT);
        // MuJoCo's accelerometer before the first step: not gravity.
        assert_eq!(f.update([0.0; 3], [0.0, 0.0, 0.1], [0.0; 3], DT), None);
        let r = f.update([0.1, 0.0, 0.0], [0.0, 0.0, 9.81], [0.0; 3], DT).expect("initialised");
        assert_eq!(r.accel_m_s2, [0.0, 0.0, 9.81]);
        assert_eq!(r.gyro_rad_s, [0.1, 0.0, 0.0]);
    }

    #[test]
    fn the_reading_carries_the_bias_corrected_gyro_and_the_filter_attitude() {
        // A gyro bias on x, level and still: after 60 s the reading's gyro is the rate
        // minus the learnt bias (≈ 0), the attitude level.
        let mut f = ImuFrontend::settled(AhrsConfig::DEFAULT, [1.0, 0.0, 0.0, 0.0]);
        let mut r = None;
        for _ in 0..(60.0 / DT) as usize {
            r = f.update([0.01, 0.0, 0.0], [0.0, 0.0, 9.81], [0.0; 3], DT);
        }
        let r = r.expect("settled");
        assert!(r.gyro_rad_s[0].abs() < 2e-4, "{:?}", r.gyro_rad_s);
        assert_eq!(r.gyro_rad_s[0], 0.01 - f.ahrs().gyro_bias_rad_s()[0]);
        assert_eq!(r.quat_wxyz, f.ahrs().quat_wxyz());
        assert!((r.quat_wxyz[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_aid_reaches_the_filter() {
        // Turning at 1.5 rad/s, 2.25 m/s² to the left: aided, the sample is gravity and used.
        let mut f = ImuFrontend::settled(AhrsConfig::DEFAULT, [1.0, 0.0, 0.0, 0.0]);
        f.update([0.0, 0.0, 1.5], [0.0, 2.25, 9.81], [0.0, 2.25, 0.0], DT);
        assert!(f.ahrs().status().accel_used);
        f.update([0.0, 0.0, 1.5], [0.0, 2.25, 9.81], [0.0; 3], DT);
        assert!(!f.ahrs().status().accel_used);
    }
}
