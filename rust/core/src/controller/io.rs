//! What the controller reads and writes, in the hardware's own terms.
//!
//! Motor readings arrive in each motor's frame (sign and zero offset per
//! motor, docs/conventions.md "Motor frames"); [`MotorMap`] is the calibration
//! that turns them into the seed's leg angles, and leg torques back into motor
//! commands.

use core::f32::consts::PI;

/// Motors in array order: hips left A, left E, right A, right E; wheels left, right.
pub const MOTORS: usize = 6;
/// Devices with a freshness flag: the six motors, then the IMU.
pub const DEVICES: usize = 7;
/// Index of the IMU in [`SensorFrame::fresh`].
pub const IMU_DEVICE: usize = 6;
/// Thigh angle below the AE line at the "lying down" mechanical stop (rad):
/// the robot's `hip_stop_rad`, generated from params.toml.
pub const HIP_STOP_RAD: f32 = crate::gains::ROBOT.hip_stop_rad;

/// One motor's feedback, in its own frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorFeedback {
    /// Shaft angle (rad).
    pub angle_rad: f32,
    /// Shaft speed (rad/s).
    pub velocity_rad_s: f32,
    /// Shaft torque (N·m), as the motor estimates it.
    pub torque_nm: f32,
}

/// IMU reading in the body frame (x forward, y left, z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuReading {
    /// Attitude body → world as a unit quaternion (w, x, y, z).
    pub quat_wxyz: [f32; 4],
    /// Angular rate (rad/s).
    pub gyro_rad_s: [f32; 3],
    /// Specific force (m/s²): +9.81 on z when level and at rest.
    pub accel_m_s2: [f32; 3],
}

impl Default for ImuReading {
    fn default() -> Self {
        ImuReading { quat_wxyz: [1.0, 0.0, 0.0, 0.0], gyro_rad_s: [0.0; 3], accel_m_s2: [0.0, 0.0, 9.81] }
    }
}

/// Everything the controller reads in one period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorFrame {
    /// Feedback of the six motors, order of [`MOTORS`].
    pub motors: [MotorFeedback; MOTORS],
    /// The IMU.
    pub imu: ImuReading,
    /// `fresh[d]`: device d delivered new data this period (motors, then IMU).
    pub fresh: [bool; DEVICES],
}

/// What the operator (remote, script, test) asks for. SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Torque on. Turning it off always disables; turning it on from
    /// `Disabled`/`Fallen`/`Fault` starts the stand-up.
    pub enable: bool,
    /// Forward speed (m/s).
    pub speed_m_s: f32,
    /// Yaw rate, counter-clockwise seen from above (rad/s).
    pub yaw_rate_rad_s: f32,
    /// Virtual leg length set point (m), clamped to the gain table's range.
    pub leg_length_m: f32,
    /// Body pitch set point, nose up positive (rad).
    pub pitch_rad: f32,
    /// Body roll set point, left side up positive (rad).
    pub roll_rad: f32,
    /// Centrifugal feed-forward on fast turns (leg-force differential ∝ M·v·ω).
    pub turn_compensation: bool,
    /// Jump: a rising edge starts one while balancing on the ground.
    pub jump: bool,
}

impl Default for Command {
    fn default() -> Self {
        Command {
            enable: false,
            speed_m_s: 0.0,
            yaw_rate_rad_s: 0.0,
            leg_length_m: crate::gains::ROBOT.standing_l0_m,
            pitch_rad: 0.0,
            roll_rad: 0.0,
            turn_compensation: true,
            jump: false,
        }
    }
}

/// Torques to send, in each motor's frame (N·m), order of [`MOTORS`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorCommand {
    /// Motor torques (N·m), finite and within each motor's limit.
    pub torque_nm: [f32; MOTORS],
}

/// Motor calibration: `reading = sign · q + zero_rad` with q the joint
/// coordinate of docs/conventions.md (hip: thigh angle past the stop).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorMap {
    /// +1 or −1 per motor.
    pub sign: [f32; MOTORS],
    /// Reading at q = 0 (rad).
    pub zero_rad: [f32; MOTORS],
    /// Thigh angle below the AE line at the mechanical stop, where q = 0 (rad):
    /// the robot's `hip_stop_rad` ([`HIP_STOP_RAD`] for the compiled-in robot).
    pub hip_stop_rad: f32,
}

impl Default for MotorMap {
    /// The seed robot's calibration (docs/conventions.md table).
    fn default() -> Self {
        MotorMap {
            sign: [1.0, 1.0, -1.0, -1.0, 1.0, -1.0],
            zero_rad: [0.0, 0.0, 0.3, -0.3, 0.0, 0.0],
            hip_stop_rad: HIP_STOP_RAD,
        }
    }
}

/// One leg's joint state in the seed's leg frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegJoints {
    /// Rear hip angle φ1 (rad).
    pub phi1_rad: f32,
    /// Front hip angle φ4 (rad).
    pub phi4_rad: f32,
    /// φ̇1 (rad/s).
    pub dphi1_rad_s: f32,
    /// φ̇4 (rad/s).
    pub dphi4_rad_s: f32,
    /// Measured torque on φ1 (N·m).
    pub t1_nm: f32,
    /// Measured torque on φ4 (N·m).
    pub t4_nm: f32,
}

impl MotorMap {
    /// Joint coordinate q of motor `m` from its reading.
    fn q(&self, m: usize, fb: &MotorFeedback) -> (f32, f32, f32) {
        let s = self.sign.get(m).copied().unwrap_or(1.0);
        let z = self.zero_rad.get(m).copied().unwrap_or(0.0);
        (s * (fb.angle_rad - z), s * fb.velocity_rad_s, s * fb.torque_nm)
    }

    /// Leg `leg` (0 left, 1 right) in the leg frame: φ1 = π − (stop + q_A),
    /// φ4 = stop + q_E; a torque on q_A is −T1.
    pub fn leg_joints(&self, frame: &SensorFrame, leg: usize) -> LegJoints {
        let a = 2 * leg;
        let fb = |m: usize| frame.motors.get(m).copied().unwrap_or_default();
        let (qa, wa, ta) = self.q(a, &fb(a));
        let (qe, we, te) = self.q(a + 1, &fb(a + 1));
        LegJoints {
            phi1_rad: PI - (self.hip_stop_rad + qa),
            phi4_rad: self.hip_stop_rad + qe,
            dphi1_rad_s: -wa,
            dphi4_rad_s: we,
            t1_nm: -ta,
            t4_nm: te,
        }
    }

    /// Wheel `leg` speed relative to its shank, positive rolling forward (rad/s).
    pub fn wheel_rate_rad_s(&self, frame: &SensorFrame, leg: usize) -> f32 {
        let m = 4 + leg;
        self.q(m, &frame.motors.get(m).copied().unwrap_or_default()).1
    }

    /// flightodo (#17): wheel `leg`'s measured torque, forward positive (N·m).
    pub fn wheel_torque_nm(&self, frame: &SensorFrame, leg: usize) -> f32 {
        let m = 4 + leg;
        self.q(m, &frame.motors.get(m).copied().unwrap_or_default()).2
    }

    /// Motor-frame commands from leg-frame torques: per leg (T1, T4) on
    /// (φ1, φ4) and the wheel torque (forward positive).
    pub fn to_motors(&self, hip_nm: [[f32; 2]; 2], wheel_nm: [f32; 2]) -> [f32; MOTORS] {
        // Joint torques: q_A = −φ1 direction, q_E = +φ4 direction.
        let joint = [-hip_nm[0][0], hip_nm[0][1], -hip_nm[1][0], hip_nm[1][1], wheel_nm[0], wheel_nm[1]];
        let mut out = [0.0; MOTORS];
        for ((o, j), s) in out.iter_mut().zip(joint).zip(self.sign) {
            *o = s * j;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::indexing_slicing, clippy::float_cmp)]
    use super::*;

    #[test]
    fn motor_map_round_trips_leg_torques() {
        let map = MotorMap::default();
        let out = map.to_motors([[1.0, 2.0], [3.0, 4.0]], [0.5, -0.5]);
        // Feed the commands back as torque feedback: the leg frame must see them again.
        let mut f = SensorFrame::default();
        for (m, t) in out.iter().enumerate() {
            f.motors[m].torque_nm = *t;
        }
        let l = map.leg_joints(&f, 0);
        let r = map.leg_joints(&f, 1);
        assert_eq!((l.t1_nm, l.t4_nm, r.t1_nm, r.t4_nm), (1.0, 2.0, 3.0, 4.0));
        assert_eq!(out[4], 0.5);
        assert_eq!(out[5], 0.5); // right wheel motor is mirrored
    }

    #[test]
    fn zero_reading_is_the_mechanical_stop() {
        let map = MotorMap::default();
        let mut f = SensorFrame::default();
        f.motors[2].angle_rad = 0.3; // right A reads its zero offset at the stop
        f.motors[3].angle_rad = -0.3;
        for leg in 0..2 {
            let j = map.leg_joints(&f, leg);
            assert!((j.phi1_rad - (PI - HIP_STOP_RAD)).abs() < 1e-6);
            assert!((j.phi4_rad - HIP_STOP_RAD).abs() < 1e-6);
        }
    }
}
