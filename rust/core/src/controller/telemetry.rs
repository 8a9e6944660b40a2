//! Every intermediate term of one control step, for logging and plotting.
//!
//! Flat `f32` records with their names, so the harness can log them into
//! preallocated arrays and the firmware can stream them without formatting.

macro_rules! record {
    ($(#[$meta:meta])* $name:ident { $( $(#[doc = $doc:expr])+ $field:ident ),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct $name { $( $(#[doc = $doc])+ pub $field: f32, )* }

        impl $name {
            /// Field names, in [`Self::to_array`] order.
            pub const NAMES: &'static [&'static str] = &[ $( stringify!($field) ),* ];
            /// Number of fields.
            pub const LEN: usize = Self::NAMES.len();
            /// The fields as an array, in [`Self::NAMES`] order.
            pub fn to_array(&self) -> [f32; Self::LEN] { [ $( self.$field ),* ] }
        }
    };
}

record! {
    /// Chassis-wide terms.
    ChassisTelemetry {
        /// Mode code ([`crate::controller::Mode::code`]).
        mode,
        /// Time since the stand-up began, 0 outside it (s).
        standup_time_s,
        /// Control period used (s).
        dt_s,
        /// Seed pitch φ, nose up (rad).
        pitch_rad,
        /// φ̇ (rad/s).
        pitch_rate_rad_s,
        /// Roll, left up (rad).
        roll_rad,
        /// Roll rate (rad/s).
        roll_rate_rad_s,
        /// Yaw (rad).
        yaw_rad,
        /// Yaw rate (rad/s).
        yaw_rate_rad_s,
        /// Forward acceleration, gravity removed (m/s²).
        accel_forward_m_s2,
        /// Hip velocity from wheel odometry (m/s).
        v_odometry_m_s,
        /// Kalman estimate of the hip velocity (m/s).
        v_est_m_s,
        /// Odometry − prediction (m/s).
        v_innovation_m_s,
        /// 1 while the wheels slip.
        slip,
        /// Wheel travel estimate (m).
        x_m,
        /// Position hold reference (m).
        x_ref_m,
        /// Ramped speed reference (m/s).
        v_ref_m_s,
        /// Yaw reference (rad).
        yaw_ref_rad,
        /// Yaw-rate reference after the friction-circle limit (rad/s).
        yaw_rate_ref_rad_s,
        /// Pitch reference used by the LQR (rad).
        pitch_ref_rad,
        /// Roll reference (rad).
        roll_ref_rad,
        /// Yaw wheel-torque differential, added to the right wheel (N·m).
        t_yaw_nm,
        /// Roll leg-length differential, added to the right leg (m).
        roll_dl_m,
        /// Turning feed-forward force, added to the right leg (N).
        turn_df_n,
        /// 1 when this step's input was rejected (bad dt or non-finite values).
        bad_input,
        /// Offline devices, bit i = device i (`crate::devices::Device::index`).
        offline_mask,
        /// Number of offline devices.
        offline_count,
        /// Highest warning level among them (`crate::devices::WarningLevel` as a number).
        warning_level,
        /// Buzzer beeps per group of the reminder (0 = silent).
        beep_count,
        /// Jump phase code ([`crate::controller::JumpState::code`]).
        jump_state,
        /// 1 while both wheels are off the ground.
        airborne,
        /// Edge/curb phase code ([`crate::controller::EdgeState::code`]).
        edge_state,
        /// Command governor: largest speed, driving straight (m/s).
        gov_speed_max_m_s,
        /// Command governor: largest yaw rate at the governed speed (rad/s).
        gov_yaw_rate_max_rad_s,
        /// Command governor: acceleration the speed ramp may use now (m/s²).
        gov_accel_max_m_s2,
        /// Command governor: largest |v·ω| (m/s²).
        gov_lateral_max_m_s2,
        /// Command governor: the governed speed command (m/s).
        gov_speed_cmd_m_s,
        /// 1 when the governor cut the command (speed, yaw rate or v·ω).
        gov_limited,
        /// Sit-down phase code ([`crate::controller::sitdown::SitDownState::code`]).
        sitdown_state,
        /// Time since the sit-down began, 0 when idle (s).
        sitdown_time_s,
        /// The speed loop's integral (`estimator::TravelBias`): the law's speed
        /// reference is `v_ref_m_s` minus this (m/s).
        travel_bias_m_s,
        // bumps (#17): traction (traction.rs)
        /// The floor's friction as the slipping wheels found it (≥ `TractionConfig::mu_release`: unknown).
        traction_mu,
        /// startroll (#17): the lean the θ term holds, as the wheels' horizontal offset from the hips (`balance_lean.rs`, m).
        balance_lean_m,
    }
}

record! {
    /// Terms of one leg (names get a `_l` / `_r` suffix in Python).
    LegTelemetry {
        /// Virtual leg length (m).
        l0_m,
        /// Estimated support (ground normal) force on the wheel (N).
        support_n,
        /// Wheel vertical acceleration from the leg kinematics (m/s²).
        wheel_accel_up_m_s2,
        /// 1 while this leg's wheel is on the ground.
        grounded,
        /// Virtual leg angle in the body frame (rad).
        phi0_rad,
        /// Leg angle from vertical θ (rad).
        theta_rad,
        /// θ̇ (rad/s).
        dtheta_rad_s,
        /// L̇0 (m/s).
        dl0_m_s,
        /// Leg length reference after roll compensation (m).
        l0_ref_m,
        /// 1 when the gain schedule clamped L0.
        k_clamped,
        /// Wheel torque before the limit (N·m).
        t_wheel_nm,
        /// Hip virtual torque (N·m).
        tp_nm,
        /// Leg force (N).
        f_n,
        /// Rear hip torque on φ1 after the limit (N·m).
        t1_nm,
        /// Front hip torque on φ4 after the limit (N·m).
        t4_nm,
        /// Wheel torque term −K₀ⱼ·e from θ (N·m).
        t_theta,
        /// Wheel torque term −K₀ⱼ·e from θ̇ (N·m).
        t_dtheta,
        /// Wheel torque term −K₀ⱼ·e from x (N·m).
        t_x,
        /// Wheel torque term −K₀ⱼ·e from ẋ (N·m).
        t_dx,
        /// Wheel torque term −K₀ⱼ·e from φ (N·m).
        t_phi,
        /// Wheel torque term −K₀ⱼ·e from φ̇ (N·m).
        t_dphi,
        /// Hip torque term −K₁ⱼ·e from θ (N·m).
        tp_theta,
        /// Hip torque term −K₁ⱼ·e from θ̇ (N·m).
        tp_dtheta,
        /// Hip torque term −K₁ⱼ·e from x (N·m).
        tp_x,
        /// Hip torque term −K₁ⱼ·e from ẋ (N·m).
        tp_dx,
        /// Hip torque term −K₁ⱼ·e from φ (N·m).
        tp_phi,
        /// Hip torque term −K₁ⱼ·e from φ̇ (N·m).
        tp_dphi,
        /// Anti-split hip torque (N·m).
        tp_split_nm,
        /// Leg-length PID proportional term (N).
        f_p,
        /// Leg-length PID integral term (N).
        f_i,
        /// Leg-length PID derivative term (N).
        f_d,
        /// Gravity feed-forward of the leg force (N).
        f_ff,
        /// Gain used, wheel row, θ column.
        k_t_theta,
        /// Gain used, wheel row, θ̇ column.
        k_t_dtheta,
        /// Gain used, wheel row, x column.
        k_t_x,
        /// Gain used, wheel row, ẋ column.
        k_t_dx,
        /// Gain used, wheel row, φ column.
        k_t_phi,
        /// Gain used, wheel row, φ̇ column.
        k_t_dphi,
        /// Gain used, hip row, θ column.
        k_tp_theta,
        /// Gain used, hip row, θ̇ column.
        k_tp_dtheta,
        /// Gain used, hip row, x column.
        k_tp_x,
        /// Gain used, hip row, ẋ column.
        k_tp_dx,
        /// Gain used, hip row, φ column.
        k_tp_phi,
        /// Gain used, hip row, φ̇ column.
        k_tp_dphi,
        // dlqr (#17 delay-aware gains): the law's terms on its own past commands
        /// Wheel torque from the input history, −K_h[T]·[u_{k−1}; …] (N·m).
        t_history_nm,
        /// Virtual hip torque from the input history, −K_h[Tp]·[u_{k−1}; …] (N·m).
        tp_history_nm,
        // bumps (#17): traction (traction.rs)
        /// Rim speed − the axle's speed from the body (m/s).
        wheel_slip_m_s,
        // liftoff2 (#17): the support estimate's friction model (contact.rs)
        /// The hips' Coulomb friction the support estimate takes out, fitted in flight (N·m).
        hip_friction_nm,
    }
}

/// All telemetry of one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// Chassis-wide terms.
    pub chassis: ChassisTelemetry,
    /// Per leg: 0 left, 1 right.
    pub legs: [LegTelemetry; 2],
}

impl Telemetry {
    /// Length of [`Self::write_to`]'s output: chassis, then left leg, then right leg.
    pub const LEN: usize = ChassisTelemetry::LEN + 2 * LegTelemetry::LEN;

    /// Writes chassis, left-leg and right-leg fields into `out`; returns how
    /// many were written (less than [`Self::LEN`] only if `out` is short).
    pub fn write_to(&self, out: &mut [f32]) -> usize {
        let c = self.chassis.to_array();
        let l = self.legs[0].to_array();
        let r = self.legs[1].to_array();
        let mut n = 0;
        for (o, v) in out.iter_mut().zip(c.iter().chain(l.iter()).chain(r.iter())) {
            *o = *v;
            n += 1;
        }
        n
    }
}
