//! Small discrete-time building blocks: PID, rate limiter, first-order low-pass.

/// A PID controller with derivative on the measurement rate supplied by the
/// caller (kinematic velocities are cleaner than differenced errors) and a
/// clamped integrator (anti-windup).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid {
    /// Proportional gain (output unit per error unit).
    pub kp: f32,
    /// Integral gain (output unit per error unit per second).
    pub ki: f32,
    /// Derivative gain (output unit per error-rate unit).
    pub kd: f32,
    /// Bound on |ki · ∫e| (output unit).
    pub i_limit: f32,
    /// Bound on |output| (output unit).
    pub out_limit: f32,
}

/// The integrator state of a [`Pid`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PidState {
    /// ki · ∫e dt, already clamped (output unit).
    pub integral: f32,
}

/// One PID evaluation with its terms, for telemetry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PidTerms {
    /// kp · error.
    pub p: f32,
    /// ki · ∫error.
    pub i: f32,
    /// kd · error rate.
    pub d: f32,
    /// Clamped sum.
    pub out: f32,
}

impl Pid {
    /// The same controller with kp, ki and kd multiplied by `factor` (limits kept);
    /// a negative factor flips the loop's sign.
    pub fn scaled(self, factor: f32) -> Pid {
        Pid { kp: self.kp * factor, ki: self.ki * factor, kd: self.kd * factor, ..self }
    }

    /// The PID with its gains and both bounds multiplied by `factor`: the same
    /// loop on a plant whose output is `factor` times larger (a heavier robot).
    pub fn scaled_all(self, factor: f32) -> Pid {
        Pid { i_limit: self.i_limit * factor, out_limit: self.out_limit * factor, ..self.scaled(factor) }
    }

    /// Advances the integrator by `dt_s` and returns the terms. `error` is
    /// set point − measurement, `error_rate` its time derivative.
    pub fn update(&self, state: &mut PidState, error: f32, error_rate: f32, dt_s: f32) -> PidTerms {
        state.integral = clamp(state.integral + self.ki * error * dt_s, self.i_limit);
        let p = self.kp * error;
        let d = self.kd * error_rate;
        PidTerms { p, i: state.integral, d, out: clamp(p + state.integral + d, self.out_limit) }
    }
}

/// Moves `current` toward `target` by at most `rate · dt_s`.
pub fn ramp(current: f32, target: f32, rate: f32, dt_s: f32) -> f32 {
    let step = rate * dt_s;
    current + clamp(target - current, step)
}

/// A first-order low-pass filter y' = (x − y)/τ, discretised exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LowPass {
    /// Current output.
    pub y: f32,
    primed: bool,
}

impl LowPass {
    /// Filters `x` with time constant `tau_s`; the first sample passes through.
    pub fn update(&mut self, x: f32, tau_s: f32, dt_s: f32) -> f32 {
        if !self.primed {
            self.y = x;
            self.primed = true;
        } else {
            let alpha = dt_s / (tau_s + dt_s);
            self.y += alpha * (x - self.y);
        }
        self.y
    }
}

/// Clamps `x` into [−limit, limit]; a NaN becomes 0 so it cannot reach a motor.
pub fn clamp(x: f32, limit: f32) -> f32 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-limit, limit)
    }
}

/// Wraps an angle into (−π, π].
pub fn wrap_pi(angle_rad: f32) -> f32 {
    use core::f32::consts::PI;
    let two_pi = 2.0 * PI;
    let a = angle_rad - two_pi * libm::floorf((angle_rad + PI) / two_pi);
    if a <= -PI {
        a + two_pi
    } else {
        a
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    #[test]
    fn a_scaled_pid_keeps_its_limits() {
        let pid = Pid { kp: 1.0, ki: 10.0, kd: 0.5, i_limit: 2.0, out_limit: 5.0 };
        assert_eq!(pid.scaled(-1.0), Pid { kp: -1.0, ki: -10.0, kd: -0.5, i_limit: 2.0, out_limit: 5.0 });
        let mut s = PidState::default();
        assert_eq!(pid.scaled(0.0).update(&mut s, 3.0, 1.0, 0.01).out, 0.0);
    }

    #[test]
    fn pid_integrator_is_clamped() {
        let pid = Pid { kp: 1.0, ki: 10.0, kd: 0.5, i_limit: 2.0, out_limit: 5.0 };
        let mut s = PidState::default();
        for _ in 0..1000 {
            pid.update(&mut s, 1.0, 0.0, 0.01);
        }
        assert!((s.integral - 2.0).abs() < 1e-6);
        let t = pid.update(&mut s, 10.0, 2.0, 0.01);
        assert_eq!(t.out, 5.0);
        assert_eq!(t.d, 1.0);
    }

    #[test]
    fn ramp_limits_the_rate() {
        assert!((ramp(0.0, 1.0, 2.0, 0.1) - 0.2).abs() < 1e-6);
        assert_eq!(ramp(0.95, 1.0, 2.0, 0.1), 1.0);
        assert!((ramp(0.0, -1.0, 2.0, 0.1) + 0.2).abs() < 1e-6);
    }

    #[test]
    fn clamp_kills_nan_and_wrap_stays_in_range() {
        assert_eq!(clamp(f32::NAN, 3.0), 0.0);
        assert_eq!(clamp(f32::INFINITY, 3.0), 3.0);
        for k in -20..20 {
            let a = wrap_pi(k as f32 * 0.7);
            assert!(a > -core::f32::consts::PI - 1e-6 && a <= core::f32::consts::PI + 1e-6);
            assert!((libm::sinf(a) - libm::sinf(k as f32 * 0.7)).abs() < 1e-4);
        }
    }

    #[test]
    fn low_pass_converges() {
        let mut f = LowPass::default();
        f.update(0.0, 0.1, 0.01);
        for _ in 0..200 {
            f.update(1.0, 0.1, 0.01);
        }
        assert!((f.y - 1.0).abs() < 1e-4);
    }
}
