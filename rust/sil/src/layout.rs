//! The plant's layouts, declared once: motors, the sensor readings, the command, the
//! truth columns (exported to Python by name; wheelleg.sim.Log keeps these names).

/// Motors, in the order of every motor array (docs/conventions.md): MJCF joint (and
/// actuator) names.
pub const MOTOR_JOINTS: [&str; MOTORS] =
    ["left_hip_a", "left_hip_e", "right_hip_a", "right_hip_e", "left_wheel", "right_wheel"];
/// Number of motors.
pub const MOTORS: usize = 6;
/// Hips are motors 0..4 (CyberGear on CAN2), wheels 4..6 (C620 on CAN1).
pub const HIPS: usize = 4;
/// Motor-frame sign per motor: reading = sign·q + zero, τ_joint = sign·τ_command.
pub const MOTOR_SIGN: [f64; MOTORS] = [1.0, 1.0, -1.0, -1.0, 1.0, -1.0];
/// Motor-frame reading at q = 0 per motor, rad.
pub const MOTOR_ZERO_RAD: [f64; MOTORS] = [0.0, 0.0, 0.3, -0.3, 0.0, 0.0];
/// Devices with a freshness flag: the six motors, then the IMU.
pub const DEVICES: usize = MOTORS + 1;
/// Index of the IMU among the devices.
pub const IMU_DEVICE: usize = MOTORS;

/// The readings the controller gets, contiguous (Log names `sensor_<name>`).
pub const SENSOR_COLUMNS: [(&str, usize); 6] = [
    ("motor_angle_rad", MOTORS),
    ("motor_velocity_rad_s", MOTORS),
    ("motor_torque_nm", MOTORS),
    ("imu_quat_wxyz", 4),
    ("imu_gyro_rad_s", 3),
    ("imu_accel_m_s2", 3),
];
/// Values in one period's readings.
pub const READINGS: usize = 3 * MOTORS + 10;
/// Offset of the IMU block in the readings.
pub const IMU_OFFSET: usize = 3 * MOTORS;

/// Operator command fields (wheelleg.Command), in this order in every command vector.
pub const COMMAND_FIELDS: [&str; COMMAND_LEN] =
    ["enable", "jump", "speed_m_s", "yaw_rate_rad_s", "leg_length_m", "pitch_rad", "roll_rad", "turn_compensation"];
/// Number of command fields.
pub const COMMAND_LEN: usize = 8;
/// Which command fields are booleans (stored as 0.0 / 1.0).
pub const COMMAND_IS_BOOL: [bool; COMMAND_LEN] = [true, true, false, false, false, false, false, true];

/// Truth columns (Log names), all from MuJoCo and never seen by the controller. The
/// first [`KINEMATIC_COLS`] are sampled after `mj_step1`, the rest after `mj_step2`.
pub const TRUTH_COLUMNS: [(&str, usize); 16] = [
    ("truth_pos_m", 3),
    ("truth_quat_wxyz", 4),
    ("truth_roll_rad", 1),
    ("truth_pitch_rad", 1),
    ("truth_yaw_rad", 1),
    ("truth_phi_rad", 1),
    ("truth_vel_m_s", 3),
    ("truth_ang_vel_rad_s", 3),
    ("truth_forward_vel_m_s", 1),
    ("truth_wheel_forward_vel_m_s", 2),
    ("truth_wheel_slip_m_s", 2),
    ("truth_loop_gap_m", 2),
    ("truth_wheel_z_m", 2),
    ("truth_normal_force_n", 2),
    ("truth_body_ground_contact", 1),
    ("truth_body_any_contact", 1),
];
/// Truth columns written before `mj_step2`.
pub const KINEMATIC_COLS: usize = 26;
/// All truth columns.
pub const TRUTH_COLS: usize = KINEMATIC_COLS + 4;

/// The modelled parts' state per period (Log names `plant_<name>`; NaN where a model is off).
pub const PLANT_COLUMNS: [(&str, usize); 9] = [
    ("battery_voltage_v", 1),
    ("battery_current_a", 1),
    ("battery_soc", 1),
    ("motor_current_a", MOTORS),
    ("hip_temperature_c", HIPS),
    ("hip_over_temperature", HIPS),
    ("can_load", 2),
    ("wheel_temperature_c", MOTORS - HIPS),
    ("wheel_over_temperature", MOTORS - HIPS),
];
/// Values in one period's plant state.
pub const PLANT_COLS: usize = 3 + MOTORS + 2 * HIPS + 2 + 2 * (MOTORS - HIPS);

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::unwrap_used)] // exact values are what these tests check
mod tests {
    use super::*;

    #[test]
    fn widths_add_up() {
        assert_eq!(SENSOR_COLUMNS.iter().map(|c| c.1).sum::<usize>(), READINGS);
        assert_eq!(TRUTH_COLUMNS.iter().map(|c| c.1).sum::<usize>(), TRUTH_COLS);
        assert_eq!(PLANT_COLUMNS.iter().map(|c| c.1).sum::<usize>(), PLANT_COLS);
        let kin: usize = TRUTH_COLUMNS.iter().take_while(|c| c.0 != "truth_normal_force_n").map(|c| c.1).sum();
        assert_eq!(kin, KINEMATIC_COLS);
    }
}
