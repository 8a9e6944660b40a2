//! The IMU half of the sensor-frame assembly, written once for the firmware and the
//! SIL plant: one gyro + accelerometer sample (sensor frame, as
//! [`crate::protocol::bmi088::decode_sample`] gives it) → turned into the body frame by
//! the calibrated mounting ([`ImuMounting`], from the level calibration in flash) → the
//! attitude filter
//! ([`Ahrs`], aided by the body's acceleration the controller knows) → the
//! [`ImuReading`] of the [`crate::controller::SensorFrame`]: the filter's attitude,
//! the gyro with the filter's bias estimate removed, the specific force as measured.
//!
//! The motor half is the codecs' `motor_feedback` (protocol::cybergear, protocol::c620).

use crate::ahrs::{Ahrs, AhrsConfig};
use crate::controller::ImuReading;
use crate::gyro_scale::GyroScale;
use crate::imu_mounting::ImuMounting;

/// The on-board IMU pipeline: the mounting correction, the attitude filter and what it
/// makes of each sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuFrontend {
    ahrs: Ahrs,
    mounting: ImuMounting,
    /// the turntable's body-z scale correction (none until calibrated).
    gyro_scale: GyroScale,
}

impl ImuFrontend {
    /// A filter waiting for its first plausible accelerometer sample (power-up), for an
    /// IMU mounted as `mounting` (`ImuMounting::IDENTITY`: uncalibrated).
    pub fn new(config: AhrsConfig, mounting: ImuMounting) -> Self {
        ImuFrontend { ahrs: Ahrs::new(config), mounting, gyro_scale: GyroScale::NONE }
    }

    /// This frontend with the gyro's body-z rate corrected by `scale` (the flash record's).
    pub fn with_gyro_scale(self, scale: GyroScale) -> Self {
        ImuFrontend { gyro_scale: scale, ..self }
    }

    /// The gyro scale correction applied to every sample.
    pub fn gyro_scale(&self) -> GyroScale {
        self.gyro_scale
    }

    /// A filter already converged: a robot that was powered and still for a while, its
    /// sensor at attitude `sensor_quat_wxyz` (sensor → world, w x y z); the filter holds
    /// the body attitude the mounting makes of it.
    pub fn settled(config: AhrsConfig, mounting: ImuMounting, sensor_quat_wxyz: [f32; 4]) -> Self {
        let ahrs = Ahrs::settled(config, mounting.body_attitude(sensor_quat_wxyz));
        ImuFrontend { ahrs, mounting, gyro_scale: GyroScale::NONE }
    }

    /// The mounting correction applied to every sample.
    pub fn mounting(&self) -> &ImuMounting {
        &self.mounting
    }

    /// The attitude filter (its bias estimate and status).
    pub fn ahrs(&self) -> &Ahrs {
        &self.ahrs
    }

    /// One sample: gyro (rad/s) and specific force (m/s²), sensor frame, `dt_s` since the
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
        let gyro_rad_s = self.gyro_scale.correct(self.mounting.to_body(gyro_rad_s));
        let accel_m_s2 = self.mounting.to_body(accel_m_s2);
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
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing, clippy::float_cmp)]
mod tests {
    use super::*;

    const DT: f32 = 0.002;

    #[test]
    fn no_reading_before_the_filter_has_an_attitude() {
        let mut f = ImuFrontend::new(AhrsConfig::DEFAULT, ImuMounting::IDENTITY);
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
        let mut f = ImuFrontend::settled(AhrsConfig::DEFAULT, ImuMounting::IDENTITY, [1.0, 0.0, 0.0, 0.0]);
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
    fn the_gyro_scale_corrects_the_heading_rate() {
        // a gyro reading 0.4 % high about z, turning at 1 rad/s for 4 s: the
        // uncorrected heading turns 0.016 rad more than the body, the corrected one as much.
        let yaw = |f: &ImuFrontend| {
            let q = f.ahrs().quat_wxyz();
            libm::atan2f(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))
        };
        let mut read = [0.0f32; 2];
        for (k, scale) in [GyroScale::NONE, GyroScale::new(0.004)].into_iter().enumerate() {
            let mut f = ImuFrontend::settled(AhrsConfig::DEFAULT, ImuMounting::IDENTITY, [1.0, 0.0, 0.0, 0.0])
                .with_gyro_scale(scale);
            for _ in 0..(4.0 / DT) as usize {
                f.update([0.0, 0.0, 1.004], [0.0, 0.0, 9.81], [0.0; 3], DT);
            }
            read[k] = yaw(&f) - (4.0 - core::f32::consts::TAU);
        }
        // (the filter's integral takes a little of either: the difference is the correction's)
        assert!((read[0] - read[1] - 0.016).abs() < 1e-3, "{read:?} rad past the 4 rad turned");
        assert!(read[1].abs() < 0.25 * read[0].abs(), "{read:?} rad past the 4 rad turned");
    }

    #[test]
    fn the_aid_reaches_the_filter() {
        // Turning at 1.5 rad/s, 2.25 m/s² to the left: aided, the sample is gravity and used.
        let mut f = ImuFrontend::settled(AhrsConfig::DEFAULT, ImuMounting::IDENTITY, [1.0, 0.0, 0.0, 0.0]);
        f.update([0.0, 0.0, 1.5], [0.0, 2.25, 9.81], [0.0, 2.25, 0.0], DT);
        assert!(f.ahrs().status().accel_used);
        f.update([0.0, 0.0, 1.5], [0.0, 2.25, 9.81], [0.0; 3], DT);
        assert!(!f.ahrs().status().accel_used);
    }

    #[test]
    fn the_mounting_turns_the_samples_into_the_body_frame() {
        // A board pitched 2°, the body level: uncalibrated the filter reads the 2°, with
        // the mounting level (and the reading carries body-frame vectors).
        let m = ImuMounting::from_rotvec([0.0, 0.035, 0.0]);
        let a = [-(0.035f32.sin()) * 9.81, 0.0, 0.035f32.cos() * 9.81];
        let pitch = |q: [f32; 4]| 2.0 * q[2]; // small-angle pitch of a yaw-free attitude
        for (mounting, want) in [(ImuMounting::IDENTITY, 0.035), (m, 0.0)] {
            let mut f = ImuFrontend::new(AhrsConfig::DEFAULT, mounting);
            let mut r = None;
            for _ in 0..2000 {
                r = f.update([0.0; 3], a, [0.0; 3], DT);
            }
            let r = r.expect("initialised");
            assert!((pitch(r.quat_wxyz) - want).abs() < 1e-3, "{:?} → {:?}", mounting.rotvec_rad, r.quat_wxyz);
            assert!(r.accel_m_s2[0].abs() < 1e-4 || want > 0.0, "{:?}", r.accel_m_s2);
        }
        // Settled from the sensor's attitude: the body's.
        let q_s = [0.0175f32.cos(), 0.0, 0.0175f32.sin(), 0.0];
        let f = ImuFrontend::settled(AhrsConfig::DEFAULT, m, q_s);
        assert!(pitch(f.ahrs().quat_wxyz()).abs() < 1e-5, "{:?}", f.ahrs().quat_wxyz());
    }
}
