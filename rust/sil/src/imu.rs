//! The IMU as the controller gets it: the model's gyro, accelerometer and attitude
//! sensors plus a constant bias and white noise (BMI088-class, drawn by the caller's
//! seeded stream), and the on-board attitude filter (the core's Mahony AHRS) run on the
//! noisy samples at the control period, with its gyro bias estimate removed — what the
//! firmware gives the controller.

use wheelleg_core::ahrs::{Ahrs, AhrsConfig};

/// Constant IMU errors drawn once per seed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuBiases {
    /// Gyro bias, rad/s.
    pub gyro_rad_s: [f64; 3],
    /// Accelerometer bias, m/s².
    pub accel_m_s2: [f64; 3],
    /// Attitude error (roll, pitch) of the mounting, rad.
    pub tilt_rad: [f64; 2],
}

/// Noise values per sample: gyro (3), accelerometer (3), attitude rotation vector (3).
pub const NOISE_COLS: usize = 9;

/// One raw sample of the model's IMU sensors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Attitude body → world (w, x, y, z).
    pub quat_wxyz: [f64; 4],
    /// Angular velocity, body frame, rad/s.
    pub gyro_rad_s: [f64; 3],
    /// Specific force, body frame, m/s².
    pub accel_m_s2: [f64; 3],
}

/// Hamilton product a ⊗ b.
pub fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// Unit quaternion of the rotation vector (rx, ry, rz), rad.
pub fn small_rotation(rx: f64, ry: f64, rz: f64) -> [f64; 4] {
    let angle = (rx * rx + ry * ry + rz * rz).sqrt();
    if angle < 1e-12 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let s = (0.5 * angle).sin() / angle;
    [(0.5 * angle).cos(), rx * s, ry * s, rz * s]
}

/// The IMU and its attitude filter.
#[derive(Clone, Debug)]
pub struct Imu {
    biases: ImuBiases,
    quat_bias: [f64; 4],
    ahrs: Option<Ahrs>,
    /// time since the filter's last sample, s (a long outage is a gap it restarts after)
    elapsed_s: f64,
}

impl Imu {
    /// An IMU with these biases; `ahrs`: the quaternion comes from the on-board filter
    /// (else from an attitude sensor with the small noise and bias).
    pub fn new(biases: ImuBiases, ahrs: bool) -> Imu {
        let [tx, ty] = biases.tilt_rad;
        Imu {
            biases,
            quat_bias: small_rotation(tx, ty, 0.0),
            ahrs: ahrs.then(|| Ahrs::new(AhrsConfig::DEFAULT)),
            elapsed_s: 0.0,
        }
    }

    /// Starts the filter where a robot powered and still for a while would have it: at the
    /// true attitude tilted by the mounting bias, converged (no warm-up).
    pub fn settle(&mut self, true_quat_wxyz: [f64; 4]) {
        if self.ahrs.is_some() {
            let q = quat_mul(true_quat_wxyz, self.quat_bias).map(|v| v as f32);
            self.ahrs = Some(Ahrs::settled(AhrsConfig::DEFAULT, q));
        }
        self.elapsed_s = 0.0;
    }

    /// The attitude carries a mounting tilt (the reference plant's exact test: a drawn tilt
    /// never gives w exactly 1; without a noise model there is no tilt).
    #[allow(clippy::float_cmp)]
    fn tilted(&self) -> bool {
        self.quat_bias[0] != 1.0
    }

    /// One control period passes (whether or not a sample is read).
    pub fn tick(&mut self, period_s: f64) {
        self.elapsed_s += period_s;
    }

    /// The reading of one sample with `noise` (NOISE_COLS values, already scaled) or none:
    /// (quat, gyro with the filter's bias estimate removed, accel).
    pub fn read(&mut self, s: ImuSample, noise: Option<&[f64]>) -> ([f64; 4], [f64; 3], [f64; 3]) {
        let (mut q, mut gyro, mut accel) = (s.quat_wxyz, s.gyro_rad_s, s.accel_m_s2);
        let b = &self.biases;
        if let Some(w) = noise {
            let w = |i: usize| w.get(i).copied().unwrap_or(0.0);
            for i in 0..3 {
                gyro[i] += b.gyro_rad_s[i] + w(i);
                accel[i] += b.accel_m_s2[i] + w(3 + i);
            }
            // error rotation in the body frame: q_meas = q_true ⊗ bias ⊗ noise
            q = quat_mul(quat_mul(q, self.quat_bias), small_rotation(w(6), w(7), w(8)));
        } else if self.tilted() {
            q = quat_mul(q, self.quat_bias);
        }
        if let Some(ahrs) = self.ahrs.as_mut() {
            q = ahrs.update(gyro.map(|v| v as f32), accel.map(|v| v as f32), self.elapsed_s as f32).map(f64::from);
            self.elapsed_s = 0.0;
            let bias = ahrs.gyro_bias_rad_s();
            for i in 0..3 {
                gyro[i] -= f64::from(bias[i]);
            }
        }
        (q, gyro, accel)
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::unwrap_used)] // exact values are what these tests check
mod tests {
    use super::*;

    #[test]
    fn small_rotation_is_a_unit_quaternion_of_the_angle() {
        let q = small_rotation(0.3, 0.0, 0.0);
        assert!((q[0] - 0.15f64.cos()).abs() < 1e-15 && (q[1] - 0.15f64.sin()).abs() < 1e-15);
        assert_eq!(small_rotation(0.0, 0.0, 0.0), [1.0, 0.0, 0.0, 0.0]);
        let n: f64 = quat_mul(q, small_rotation(0.1, -0.2, 0.3)).iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-12);
    }

    #[test]
    fn biases_and_noise_add_to_the_sample_without_a_filter() {
        let biases = ImuBiases { gyro_rad_s: [0.01, 0.0, 0.0], accel_m_s2: [0.0, 0.02, 0.0], tilt_rad: [0.0, 0.0] };
        let mut imu = Imu::new(biases, false);
        let s = ImuSample { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0; 3], accel_m_s2: [0.0, 0.0, 9.81] };
        let noise = [0.001, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0];
        let (q, g, a) = imu.read(s, Some(&noise));
        assert_eq!(q, [1.0, 0.0, 0.0, 0.0]);
        assert!((g[0] - 0.011).abs() < 1e-15 && (a[1] - 0.02).abs() < 1e-15 && (a[2] - 10.31).abs() < 1e-12);
    }

    #[test]
    fn a_settled_filter_holds_a_still_attitude_and_resets_its_clock_per_sample() {
        let mut imu = Imu::new(ImuBiases::default(), true);
        imu.settle([1.0, 0.0, 0.0, 0.0]);
        let s = ImuSample { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0; 3], accel_m_s2: [0.0, 0.0, 9.81] };
        for _ in 0..100 {
            imu.tick(0.002);
            let (q, _, _) = imu.read(s, None);
            assert!((q[0] - 1.0).abs() < 1e-6);
        }
        assert_eq!(imu.elapsed_s, 0.0);
    }
}
