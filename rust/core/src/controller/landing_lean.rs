//! pushjump (#17): in a jump's flight the wheels stay near where they land
//! under the centre of mass.
//!
//! The flight holds the body's pitch with the legs: they swing against the
//! body's pitch error (`JumpConfig::flight_pitch_leg_gain`, 5 rad per rad) and
//! the body turns back ~0.8 rad per radian. A robot that leaves the ground
//! turning (a push in its thrust or flight: 1-1.5 rad/s for the whole robot,
//! far more than the wheels' speed range can take up as reaction wheels) has
//! no pitch the legs can hold, and that swing put the wheels 0.5-0.75 rad off
//! the vertical at touchdown (the legs carry ~3/4 of the robot's inertia):
//! the landing impulse, far ahead of or behind the centre of mass, turned the
//! robot further and it fell (default campaign, s13 robots 30, 86, 153, 159).
//! The legs' target is therefore held within `max_dev_rad` of the landing lean
//! in the world (`Takeoff::theta_at`); past it the body takes the turn.

/// Tuning of the bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandingLeanConfig {
    /// The flight's leg-angle target stays within this (rad) of the landing
    /// lean, from the world vertical (a non-finite or negative bound: none).
    pub max_dev_rad: f32,
}

impl Default for LandingLeanConfig {
    fn default() -> Self {
        LandingLeanConfig { max_dev_rad: 0.25 }
    }
}

impl LandingLeanConfig {
    /// The legs' target angle to the body (θ + φ, rad) `target_rad` bounded so
    /// that at body pitch `pitch_rad` (rad, nose up +) the leg would stand within
    /// `max_dev_rad` of `land_theta_rad` (rad, from the world vertical).
    pub fn bound(&self, target_rad: f32, pitch_rad: f32, land_theta_rad: f32) -> f32 {
        let b = self.max_dev_rad;
        if !(b >= 0.0 && b.is_finite() && pitch_rad.is_finite() && land_theta_rad.is_finite()) {
            return target_rad;
        }
        (target_rad - pitch_rad).clamp(land_theta_rad - b, land_theta_rad + b) + pitch_rad
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // inside the bound the target is returned as it is
mod tests {
    use super::*;

    #[test]
    fn inside_the_bound_the_target_is_left_alone() {
        let c = LandingLeanConfig::default();
        let (land, pitch) = (0.1, -0.05);
        let target = land + pitch + 0.5 * c.max_dev_rad; // the leg 0.5 b behind the landing lean
        assert_eq!(c.bound(target, pitch, land), target);
    }

    #[test]
    fn beyond_it_the_leg_stops_at_the_bound_in_the_world() {
        let c = LandingLeanConfig::default();
        let (land, pitch) = (0.1, 0.2);
        for (target, world) in [(land + pitch + 1.0, land + c.max_dev_rad), (land + pitch - 1.0, land - c.max_dev_rad)]
        {
            let bounded = c.bound(target, pitch, land);
            assert!((bounded - pitch - world).abs() < 1e-6, "{target}: {bounded}");
        }
    }

    #[test]
    fn bad_input_or_no_bound_leaves_the_target() {
        let c = LandingLeanConfig::default();
        assert_eq!(c.bound(1.0, f32::NAN, 0.0), 1.0);
        assert_eq!(c.bound(1.0, 0.0, f32::INFINITY), 1.0);
        assert_eq!(LandingLeanConfig { max_dev_rad: f32::NAN }.bound(1.0, 0.0, 0.0), 1.0);
        assert_eq!(LandingLeanConfig { max_dev_rad: -1.0 }.bound(1.0, 0.0, 0.0), 1.0);
    }
}
