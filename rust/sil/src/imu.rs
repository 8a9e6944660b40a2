//! The IMU as the controller gets it: the model's gyro, accelerometer and attitude
//! sensors plus a constant bias and white noise (BMI088-class, drawn by the caller's
//! seeded stream), and the firmware's IMU pipeline (the core's `ImuFrontend`: the Mahony
//! AHRS aided by the controller's known acceleration, gyro-bias removal) run on the
//! noisy samples at the control period — what the firmware gives the controller. An `ImuModel` adds the mounting misalignment, scale
//! errors and a bias random walk (its steps drawn by the caller's seeded stream too).

use wheelleg_core::ahrs::AhrsConfig;
use wheelleg_core::gyro_scale::GyroScale;
use wheelleg_core::imu_frame::ImuFrontend;
use wheelleg_core::imu_mounting::ImuMounting;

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

/// Random-walk steps per sample: gyro bias (3), accelerometer bias (3), already scaled.
pub const WALK_COLS: usize = 6;

/// How long [`Imu::settle`]'s robot has stood still with its filter running: 500 samples
/// 0.04 s apart, 20 s (below the filter's gap limit `AhrsConfig::dt_max_s`, 0.05 s, so that a
/// reset costs 500 filter updates, not 10 000). The bias loop's slow pole (ωn = 0.45 rad/s,
/// ζ = 1.1: 0.29 rad/s) leaves 0.3 % of the bias after 20 s.
const SETTLE_STILL_STEPS: usize = 500;
const SETTLE_STILL_DT_S: f32 = 0.04;

/// How the IMU departs from the noise-and-constant-bias sensor (`Default`: it does not).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuModel {
    /// Rotation of the sensor frame against the body frame (rotation vector x, y, z), rad.
    pub misalignment_rad: [f64; 3],
    /// Gyro scale error (reading = (1 + e)·rate).
    pub gyro_scale_error: f64,
    /// Accelerometer scale error.
    pub accel_scale_error: f64,
    /// The biases random-walk (steps from `Randomness::imu_walk_block`).
    pub bias_walk: bool,
}

impl ImuModel {
    /// The model changes nothing.
    pub fn ideal(&self) -> bool {
        *self == ImuModel::default()
    }
}

/// Vector `v` of frame A in frame B, where `q` rotates B into A (v_B = q* ⊗ v_A ⊗ q).
pub fn rotate_into(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let conj = [q[0], -q[1], -q[2], -q[3]];
    let r = quat_mul(quat_mul(conj, [0.0, v[0], v[1], v[2]]), q);
    [r[1], r[2], r[3]]
}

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
    model: ImuModel,
    mount: [f64; 4],
    /// the random walks' present values: gyro (3) rad/s, accelerometer (3) m/s²
    walk: [f64; WALK_COLS],
    ahrs: Option<ImuFrontend>,
    /// time since the filter's last sample, s (a long outage is a gap it restarts after)
    elapsed_s: f64,
    /// the firmware's stored mounting correction (its level calibration), applied in the frontend
    correction: ImuMounting,
    /// the firmware's stored gyro scale (its turntable calibration), in the frontend
    gyro_scale: GyroScale,
}

impl Imu {
    /// An IMU with these biases; `ahrs`: the quaternion comes from the on-board filter
    /// (else from an attitude sensor with the small noise and bias).
    pub fn new(biases: ImuBiases, ahrs: bool) -> Imu {
        Imu::with_model(biases, ahrs, ImuModel::default())
    }

    /// An IMU with these biases and `model`'s imperfections.
    pub fn with_model(biases: ImuBiases, ahrs: bool, model: ImuModel) -> Imu {
        let [tx, ty] = biases.tilt_rad;
        let [mx, my, mz] = model.misalignment_rad;
        Imu {
            biases,
            quat_bias: small_rotation(tx, ty, 0.0),
            model,
            mount: small_rotation(mx, my, mz),
            walk: [0.0; WALK_COLS],
            ahrs: ahrs.then(|| ImuFrontend::new(AhrsConfig::DEFAULT, ImuMounting::IDENTITY)),
            elapsed_s: 0.0,
            correction: ImuMounting::IDENTITY,
            gyro_scale: GyroScale::NONE,
        }
    }

    /// This IMU with the firmware's mounting correction `correction` (its calibration record).
    pub fn with_correction(mut self, correction: ImuMounting) -> Imu {
        self.correction = correction;
        self.ahrs =
            self.ahrs.map(|_| ImuFrontend::new(AhrsConfig::DEFAULT, correction).with_gyro_scale(self.gyro_scale));
        self
    }

    /// This IMU with the firmware's gyro scale correction `scale` (its calibration record).
    pub fn with_gyro_scale(mut self, scale: GyroScale) -> Imu {
        self.gyro_scale = scale;
        self.ahrs = self.ahrs.map(|f| f.with_gyro_scale(scale));
        self
    }

    /// Starts the filter where a robot powered and still for a while would have it: at the
    /// true attitude tilted by the mounting bias (less the firmware's correction), converged,
    /// its integral holding the gyro's bias: it has been run over 20 s of still samples
    /// carrying this sensor's gyro bias (`noisy`: as `read_with` with noise adds it), their
    /// specific force the gravity of that attitude (so the attitude stays where it is put).
    /// (Started with the bias unlearnt, the filter learnt a 0.1–0.3°/s bias over the first
    /// ~10 s of every run, and each jump's flight and landing integrated it: 0.2–0.5° of the
    /// default campaign's s13 attitude errors.)
    pub fn settle(&mut self, true_quat_wxyz: [f64; 4], noisy: bool) {
        if self.ahrs.is_some() {
            let tilted = quat_mul(true_quat_wxyz, self.quat_bias);
            let sensor = if self.model.ideal() { tilted } else { quat_mul(tilted, self.mount) };
            let mut frontend = ImuFrontend::settled(AhrsConfig::DEFAULT, self.correction, sensor.map(|v| v as f32))
                .with_gyro_scale(self.gyro_scale);
            let g = f64::from(AhrsConfig::DEFAULT.gravity_m_s2);
            let accel = rotate_into(sensor, [0.0, 0.0, g]).map(|v| v as f32);
            let gyro = if noisy { self.biases.gyro_rad_s.map(|v| v as f32) } else { [0.0; 3] };
            for _ in 0..SETTLE_STILL_STEPS {
                frontend.update(gyro, accel, [0.0; 3], SETTLE_STILL_DT_S);
            }
            self.ahrs = Some(frontend);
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
    /// (quat, gyro with the filter's bias estimate removed, accel); `None` while the filter
    /// has no attitude (the firmware reports the IMU stale then).
    pub fn read(&mut self, s: ImuSample, noise: Option<&[f64]>) -> Option<([f64; 4], [f64; 3], [f64; 3])> {
        self.read_with(s, noise, None, [0.0; 3])
    }

    /// The sensor's own errors on a true sample: mounting rotation, scale, walked biases.
    fn imperfect(&mut self, s: ImuSample, walk: Option<&[f64]>) -> ImuSample {
        let m = self.model;
        let q = quat_mul(s.quat_wxyz, self.mount);
        let mut gyro = rotate_into(self.mount, s.gyro_rad_s).map(|v| v * (1.0 + m.gyro_scale_error));
        let mut accel = rotate_into(self.mount, s.accel_m_s2).map(|v| v * (1.0 + m.accel_scale_error));
        if let Some(w) = walk {
            for (b, d) in self.walk.iter_mut().zip(w) {
                *b += d;
            }
        }
        for i in 0..3 {
            gyro[i] += self.walk[i];
            accel[i] += self.walk[3 + i];
        }
        ImuSample { quat_wxyz: q, gyro_rad_s: gyro, accel_m_s2: accel }
    }

    /// The random walks' present values: gyro (3) rad/s, accelerometer (3) m/s².
    pub fn walked_biases(&self) -> [f64; WALK_COLS] {
        self.walk
    }

    /// As `read`, with this sample's random-walk steps (`WALK_COLS` values) or none, and
    /// the controller's known acceleration `aid_m_s2` for the filter (level heading frame,
    /// m/s²; `Controller::attitude_aid_m_s2`).
    pub fn read_with(
        &mut self,
        s: ImuSample,
        noise: Option<&[f64]>,
        walk: Option<&[f64]>,
        aid_m_s2: [f32; 3],
    ) -> Option<([f64; 4], [f64; 3], [f64; 3])> {
        let s = if self.model.ideal() { s } else { self.imperfect(s, walk) };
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
        if let Some(frontend) = self.ahrs.as_mut() {
            let dt_s = self.elapsed_s as f32;
            self.elapsed_s = 0.0;
            let r = frontend.update(gyro.map(|v| v as f32), accel.map(|v| v as f32), aid_m_s2, dt_s)?;
            return Some((r.quat_wxyz.map(f64::from), r.gyro_rad_s.map(f64::from), r.accel_m_s2.map(f64::from)));
        }
        Some((q, gyro, accel))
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
        let (q, g, a) = imu.read(s, Some(&noise)).unwrap();
        assert_eq!(q, [1.0, 0.0, 0.0, 0.0]);
        assert!((g[0] - 0.011).abs() < 1e-15 && (a[1] - 0.02).abs() < 1e-15 && (a[2] - 10.31).abs() < 1e-12);
    }

    #[test]
    fn a_settled_filter_holds_a_still_attitude_and_resets_its_clock_per_sample() {
        let mut imu = Imu::new(ImuBiases::default(), true);
        imu.settle([1.0, 0.0, 0.0, 0.0], false);
        let s = ImuSample { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0; 3], accel_m_s2: [0.0, 0.0, 9.81] };
        for _ in 0..100 {
            imu.tick(0.002);
            let (q, _, _) = imu.read(s, None).unwrap();
            assert!((q[0] - 1.0).abs() < 1e-6);
        }
        assert_eq!(imu.elapsed_s, 0.0);
    }

    #[test]
    fn a_settled_filter_has_learnt_the_gyro_bias() {
        // A robot powered and still for a while with 0.005 rad/s (0.29°/s) of gyro bias:
        // settled, the filter holds the tilt on the gyro alone for 2 s (unlearnt, it drifts
        // 0.57°), and it starts where it is put (level).
        let biases = ImuBiases { gyro_rad_s: [0.005, -0.004, 0.0], accel_m_s2: [0.0; 3], tilt_rad: [0.0; 2] };
        let mut imu = Imu::new(biases, true);
        imu.settle([1.0, 0.0, 0.0, 0.0], true);
        let blind = ImuSample { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0; 3], accel_m_s2: [f64::NAN; 3] };
        let mut q = [0.0; 4];
        for _ in 0..1000 {
            imu.tick(0.002);
            q = imu.read(blind, Some(&[0.0; NOISE_COLS])).unwrap().0;
        }
        let tilt = 2.0 * q[1].hypot(q[2]).atan2(q[0]);
        assert!(tilt < 0.02f64.to_radians(), "tilt {}° after 2 s on the gyro", tilt.to_degrees());
        // Without noise the samples carry no bias, and the settled filter learnt none.
        let mut quiet = Imu::new(biases, true);
        quiet.settle([1.0, 0.0, 0.0, 0.0], false);
        for _ in 0..1000 {
            quiet.tick(0.002);
            q = quiet.read(blind, None).unwrap().0;
        }
        assert!((q[0] - 1.0).abs() < 1e-9, "{q:?}");
    }

    #[test]
    fn the_controllers_aid_reaches_the_filter() {
        // 15 s of a level turn, 2.25 m/s² to the left: the aided filter stays level, the
        // unaided one is dragged off once its recovery trusts the accelerometer.
        let tilt_after = |aid: [f32; 3]| {
            let mut imu = Imu::new(ImuBiases::default(), true);
            imu.settle([1.0, 0.0, 0.0, 0.0], false);
            let mut q = [1.0, 0.0, 0.0, 0.0];
            for k in 0..7500 {
                let yaw = 1.5 * 0.002 * f64::from(k + 1);
                let s = ImuSample {
                    quat_wxyz: [(0.5 * yaw).cos(), 0.0, 0.0, (0.5 * yaw).sin()],
                    gyro_rad_s: [0.0, 0.0, 1.5],
                    accel_m_s2: [0.0, 2.25, 9.81],
                };
                imu.tick(0.002);
                q = imu.read_with(s, None, None, aid).unwrap().0;
            }
            // tilt of the estimate: the angle of its z axis from vertical
            (1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])).acos()
        };
        assert!(tilt_after([0.0, 2.25, 0.0]) < 1e-3);
        assert!(tilt_after([0.0; 3]) > 0.05);
    }

    #[test]
    fn misalignment_rotates_the_vectors_and_scale_and_walk_add() {
        let model = ImuModel { misalignment_rad: [0.0, 0.02, 0.0], ..ImuModel::default() };
        let mut imu = Imu::with_model(ImuBiases::default(), false, model);
        let s = ImuSample { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0; 3], accel_m_s2: [0.0, 0.0, 9.81] };
        let (q, _, a) = imu.read(s, None).unwrap();
        // gravity seen by a sensor pitched 0.02 rad: a tilt of 0.02 rad on the x axis
        assert!((a[0] / a[2] + 0.02f64.tan()).abs() < 1e-12, "{a:?}");
        assert!((q[2] - 0.01f64.sin()).abs() < 1e-12);
        let model = ImuModel { gyro_scale_error: 0.01, bias_walk: true, ..ImuModel::default() };
        let mut imu = Imu::with_model(ImuBiases::default(), false, model);
        let s = ImuSample { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [1.0, 0.0, 0.0], accel_m_s2: [0.0; 3] };
        let step = [0.001, 0.0, 0.0, 0.0, 0.0, 0.002];
        imu.read_with(s, None, Some(&step), [0.0; 3]);
        let (_, g, a) = imu.read_with(s, None, Some(&step), [0.0; 3]).unwrap();
        assert!((g[0] - (1.01 + 0.002)).abs() < 1e-12 && (a[2] - 0.004).abs() < 1e-12);
        assert_eq!(imu.walked_biases(), [0.002, 0.0, 0.0, 0.0, 0.0, 0.004]);
        assert!(ImuModel::default().ideal());
    }

    #[test]
    fn the_firmwares_mounting_correction_gives_the_body_attitude() {
        // A board pitched 0.02 rad on a level body: the filter reads 0.02 rad, corrected ~0.
        let model = ImuModel { misalignment_rad: [0.0, 0.02, 0.0], ..ImuModel::default() };
        let s = ImuSample { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0; 3], accel_m_s2: [0.0, 0.0, 9.81] };
        for (correction, want) in [(ImuMounting::IDENTITY, 0.02), (ImuMounting::from_rotvec([0.0, 0.02, 0.0]), 0.0)] {
            let mut imu = Imu::with_model(ImuBiases::default(), true, model).with_correction(correction);
            imu.settle([1.0, 0.0, 0.0, 0.0], false);
            let mut q = [0.0; 4];
            for _ in 0..500 {
                imu.tick(0.002);
                q = imu.read(s, None).unwrap().0;
            }
            assert!((2.0 * q[2] - want).abs() < 1e-4, "{q:?}");
        }
    }
}
