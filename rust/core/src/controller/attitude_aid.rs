//! The body's acceleration the controller knows, for the attitude filter.
//!
//! The accelerometer measures gravity minus the body's own acceleration. Unaided,
//! the filter rejects a sample more than 2° off its gravity estimate and, after 10 s
//! of rejection, trusts it again: a sustained turn at 1.5 m/s and 1.5 rad/s
//! (2.25 m/s² centripetal, 12.9° of apparent tilt) then drags roll and pitch ~8° off.
//! What the wheels say removes most of it: the forward acceleration of the hips
//! (the derivative of the leg-corrected wheel odometry, filtered as in the velocity
//! estimator) and the centripetal v·ψ̇. The hips (where the IMU sits) are not where the
//! robot turns about: the turning centre lies on the wheel axles' line and a leg that
//! leans puts the hips d = L0·sin θ ahead of it, so turning at ψ̇ they also accelerate
//! −ψ̇²·d along the heading (3 rad/s with a 7° lean: 0.2 m/s², 1.2° of pitch error, the
//! campaign's worst s04b runs). They go to [`crate::ahrs::Ahrs::update_aided`]
//! in the level heading frame (forward, left, up), one period late (the filter runs
//! before the controller).

/// Tuning of the attitude aid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeAidConfig {
    /// Feed the known acceleration to the attitude filter (false: zeros, the unaided filter).
    pub enabled: bool,
    /// Each component is clamped to ± this (m/s²): an estimate gone wrong (a slip, a
    /// bad frame) cannot tilt the filter by more than the clamp's angle.
    pub max_m_s2: f32,
}

impl Default for AttitudeAidConfig {
    fn default() -> Self {
        // 4 m/s²: the lateral acceleration limit of the speed/yaw-rate command.
        AttitudeAidConfig { enabled: true, max_m_s2: 4.0 }
    }
}

/// What the aid is made of, from the controller's estimates of this period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AidInput {
    /// Forward acceleration of the hips from wheel odometry (m/s²).
    pub forward_accel_m_s2: f32,
    /// Forward velocity estimate of the hips (m/s).
    pub v_m_s: f32,
    /// Yaw rate ψ̇ (rad/s).
    pub yaw_rate_rad_s: f32,
    /// How far the hips are ahead of the wheel axles along the heading (m): the
    /// legs' mean L0·sin θ.
    pub hips_ahead_m: f32,
    /// At least one wheel on the ground: the wheels say something about the body.
    pub grounded: bool,
    /// The wheels slip: their acceleration is not the body's.
    pub slip: bool,
}

/// The body's acceleration in the level heading frame (forward, left, up), m/s²,
/// gravity excluded; zeros when disabled, in the air, or for non-finite input.
pub fn known_acceleration(cfg: &AttitudeAidConfig, input: &AidInput) -> [f32; 3] {
    if !cfg.enabled || !input.grounded {
        return [0.0; 3];
    }
    let along = if input.slip { 0.0 } else { input.forward_accel_m_s2 };
    // the hips circle the turning centre on the axles' line: −ψ̇²·d toward it
    let forward = along - input.yaw_rate_rad_s * input.yaw_rate_rad_s * input.hips_ahead_m;
    let left = input.v_m_s * input.yaw_rate_rad_s;
    let lim = cfg.max_m_s2;
    let bounded = |v: f32| if v.is_finite() { v.clamp(-lim, lim) } else { 0.0 };
    [bounded(forward), bounded(left), 0.0]
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    fn turning() -> AidInput {
        AidInput {
            forward_accel_m_s2: 0.5,
            v_m_s: 1.5,
            yaw_rate_rad_s: 1.5,
            hips_ahead_m: 0.0,
            grounded: true,
            slip: false,
        }
    }

    #[test]
    fn forward_and_centripetal_terms() {
        let cfg = AttitudeAidConfig::default();
        assert_eq!(known_acceleration(&cfg, &turning()), [0.5, 2.25, 0.0]);
        // Turning right while reversing: v·ψ̇ is again toward the centre (left).
        let back = AidInput { v_m_s: -1.0, yaw_rate_rad_s: -1.0, ..turning() };
        assert_eq!(known_acceleration(&cfg, &back), [0.5, 1.0, 0.0]);
    }

    #[test]
    fn hips_ahead_of_the_axles_accelerate_toward_the_turning_centre() {
        // 3 rad/s with the hips 0.02 m behind the axles: 9 · 0.02 = 0.18 m/s² forward.
        let cfg = AttitudeAidConfig::default();
        let behind = AidInput { forward_accel_m_s2: 0.0, yaw_rate_rad_s: 3.0, hips_ahead_m: -0.02, ..turning() };
        let a = known_acceleration(&cfg, &behind);
        assert!((a[0] - 0.18).abs() < 1e-6 && (a[1] - 4.0).abs() < 1e-6, "{a:?}");
        // Either turning direction, and also while the wheels slip (it is kinematics, not odometry).
        let right = AidInput { yaw_rate_rad_s: -3.0, slip: true, ..behind };
        assert!((known_acceleration(&cfg, &right)[0] - 0.18).abs() < 1e-6);
    }

    #[test]
    fn none_when_disabled_airborne_or_non_finite_and_bounded() {
        let cfg = AttitudeAidConfig::default();
        let off = AttitudeAidConfig { enabled: false, ..cfg };
        assert_eq!(known_acceleration(&off, &turning()), [0.0; 3]);
        assert_eq!(known_acceleration(&cfg, &AidInput { grounded: false, ..turning() }), [0.0; 3]);
        assert_eq!(known_acceleration(&cfg, &AidInput { slip: true, ..turning() }), [0.0, 2.25, 0.0]);
        let wild = AidInput { forward_accel_m_s2: f32::NAN, v_m_s: 10.0, yaw_rate_rad_s: -10.0, ..turning() };
        assert_eq!(known_acceleration(&cfg, &wild), [0.0, -4.0, 0.0]);
    }
}
