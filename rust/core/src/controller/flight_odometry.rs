//! flightodo (#17): the travel estimate through a jump's thrust and flight.
//!
//! In the air the wheels measure nothing, so the travel has to come from what
//! the robot knew at lift-off. Two things were missing (s13 campaign, 32
//! robots, 160 jumps: 2.2 cm median, 4.1 cm 90th percentile lost per flight):
//!
//! - **The take-off speed.** The thrust is not purely vertical: the balance
//!   law's wheel torque during the 80 ms stroke pushes the floor, and the
//!   centre of mass leaves 0.05-0.11 m/s off the speed it had when the thrust
//!   began (the speed the flight used to hold). The wheels' odometry is no
//!   help there: at 3 m/s of leg extension every 0.01 rad of leg-angle error
//!   is 0.03 m/s of hip speed. The floor's horizontal push is measured
//!   instead, by momentum, from the wheel motors' torque: a wheel is driven by
//!   its torque T and held back by the floor's friction f, so
//!   f·R = T − I_a·ω̇_rel − I_w·ω̇_world (armature on the joint's rate, the
//!   wheel's own inertia on its world spin); integrated from the thrust's
//!   start to lift-off, Σ∫f dt over the robot's mass is the speed change.
//!   After lift-off f = 0, so the window may end late (the lift-off detector's
//!   10-20 ms) without error.
//! - **The legs' swing.** Ballistic, the centre of mass keeps its take-off
//!   speed, not the hips: the legs' retraction and landing swing move 31 % of
//!   the mass (wheels and the leg links' wheel-side share) relative to the
//!   hips, and the hips swing the other way. The wheels' point then moves at
//!   v_com − (1 − k)·d(L0·sin θ)/dt, k = the swinging share of the mass.

use crate::robot::RobotParams;

/// One wheel's reading for the momentum balance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelSpin {
    /// Measured wheel motor torque, forward positive (N·m).
    pub torque_nm: f32,
    /// Wheel rate relative to its leg, forward (rad/s).
    pub rel_rad_s: f32,
    /// Wheel rate in the world (rolling speed / radius), forward (rad/s).
    pub world_rad_s: f32,
}

/// The floor's horizontal impulse on the robot through a thrust (see the module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThrustMomentum {
    /// Σ ∫T dt over both wheels since `begin` (N·m·s).
    torque_impulse_nm_s: f32,
    start: [WheelSpin; 2],
    last: [WheelSpin; 2],
    /// Integrating: between a thrust's start and its lift-off.
    active: bool,
    /// A wheel went unread during the window: the impulse is unknown.
    lost: bool,
}

impl ThrustMomentum {
    /// The thrust begins: the wheels' spins now are the window's start.
    pub fn begin(&mut self, wheels: [Option<WheelSpin>; 2]) {
        let lost = wheels.iter().any(Option::is_none);
        let start = wheels.map(Option::unwrap_or_default);
        *self = ThrustMomentum { torque_impulse_nm_s: 0.0, start, last: start, active: true, lost };
    }

    /// Integrating (a thrust under way, not yet off the ground).
    pub fn active(&self) -> bool {
        self.active
    }

    /// One period of the thrust (no-op when not active).
    pub fn add(&mut self, wheels: [Option<WheelSpin>; 2], dt_s: f32) {
        if !self.active {
            return;
        }
        for (w, last) in wheels.iter().zip(self.last.iter_mut()) {
            match w {
                Some(w) => {
                    self.torque_impulse_nm_s += w.torque_nm * dt_s;
                    *last = *w;
                }
                None => self.lost = true,
            }
        }
    }

    /// Stop integrating (lift-off, or the jump is over); returns
    /// [`ThrustMomentum::speed_change_m_s`] of the whole window (0 if none was open).
    pub fn finish(&mut self, robot: &RobotParams) -> f32 {
        let dv = self.speed_change_m_s(robot);
        self.active = false;
        dv
    }

    /// The centre of mass's forward speed change since `begin` (m/s; 0 when not
    /// integrating, a wheel went unread or the numbers are not finite: the old
    /// hold of the thrust's start).
    pub fn speed_change_m_s(&self, robot: &RobotParams) -> f32 {
        if !self.active || self.lost {
            return 0.0;
        }
        let spin: f32 = self
            .start
            .iter()
            .zip(self.last.iter())
            .map(|(a, b)| {
                robot.wheel_armature_kgm2 * (b.rel_rad_s - a.rel_rad_s)
                    + robot.wheel_inertia_kgm2 * (b.world_rad_s - a.world_rad_s)
            })
            .sum();
        let dv = (self.torque_impulse_nm_s - spin) / (robot.wheel_radius_m * robot.total_mass_kg);
        if dv.is_finite() {
            dv
        } else {
            0.0
        }
    }
}

/// Where [`JumpOdometry`] is in a jump.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OdometryPhase {
    /// No jump's thrust, flight or landing: the wheels and the velocity estimate.
    #[default]
    Off,
    /// From the thrust's start to lift-off.
    Thrust,
    /// Ballistic, at the take-off speed, to touchdown.
    Flight,
}

/// What the jump machine and the estimators say this period, for [`JumpOdometry::update`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JumpOdometryInput {
    /// The jump machine is in Thrust, Retract or Land.
    pub jumping: bool,
    /// A jump's flight: off the ground in Retract or Land.
    pub flight: bool,
}

/// The centre of mass's forward speed through a jump: the thrust-start speed
/// plus the thrust's floor push, held in the flight (see the module doc). From
/// touchdown the velocity estimate has it again: the same balance through the
/// impact (the wheels spun up to 1 m/s of rim speed in 10 ms, bouncing) made
/// the landing's travel worse, 12 mm median per jump where the estimate loses 4.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JumpOdometry {
    momentum: ThrustMomentum,
    phase: OdometryPhase,
    /// The window's starting centre-of-mass speed (m/s).
    base_m_s: f32,
}

impl JumpOdometry {
    /// The thrust begins at centre-of-mass speed `v_m_s` (m/s; the crouch's,
    /// standing still, is the hips').
    pub fn begin(&mut self, wheels: [Option<WheelSpin>; 2], v_m_s: f32) {
        self.momentum.begin(wheels);
        self.phase = OdometryPhase::Thrust;
        self.base_m_s = if v_m_s.is_finite() { v_m_s } else { 0.0 };
    }

    /// Where the jump is.
    pub fn phase(&self) -> OdometryPhase {
        self.phase
    }

    /// One period: the centre of mass's forward speed (m/s) while a jump's
    /// thrust or flight has it from momentum, else None.
    pub fn update(
        &mut self,
        robot: &RobotParams,
        wheels: [Option<WheelSpin>; 2],
        s: JumpOdometryInput,
        dt_s: f32,
    ) -> Option<f32> {
        match self.phase {
            OdometryPhase::Off => return None,
            OdometryPhase::Thrust if s.flight => {
                self.base_m_s += self.momentum.finish(robot);
                self.phase = OdometryPhase::Flight;
            }
            OdometryPhase::Thrust if s.jumping => self.momentum.add(wheels, dt_s),
            OdometryPhase::Flight if s.flight => {}
            _ => {
                self.momentum.finish(robot);
                self.phase = OdometryPhase::Off;
                return None;
            }
        }
        Some(self.base_m_s + self.momentum.speed_change_m_s(robot))
    }
}

/// The share of the robot's mass that swings with the wheels relative to the
/// hips (dimensionless): both wheels and their legs' wheel-side shares.
pub fn swing_mass_share(robot: &RobotParams) -> f32 {
    let k = 2.0 * (robot.wheel_mass_kg + robot.leg_mass_at_wheel_kg) / robot.total_mass_kg;
    if k.is_finite() {
        k.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The wheels' point's forward speed in a ballistic flight (m/s): the centre
/// of mass at `com_m_s`, the wheels swinging at `hip_rel_m_s` (the hips'
/// speed relative to the wheels, d(L0·sin θ)/dt) about it.
pub fn flight_wheel_speed_m_s(robot: &RobotParams, com_m_s: f32, hip_rel_m_s: f32) -> f32 {
    com_m_s - (1.0 - swing_mass_share(robot)) * hip_rel_m_s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gains::ROBOT;

    fn spin(torque_nm: f32, rel_rad_s: f32, world_rad_s: f32) -> Option<WheelSpin> {
        Some(WheelSpin { torque_nm, rel_rad_s, world_rad_s })
    }

    #[test]
    fn torque_that_only_spins_the_wheels_moves_nothing() {
        // In the air (f = 0) a torque T for t spins the wheel by T·t / I: no push on the floor.
        let r = ROBOT;
        let i = r.wheel_armature_kgm2 + r.wheel_inertia_kgm2;
        let mut m = ThrustMomentum::default();
        m.begin([spin(0.0, 0.0, 0.0); 2]);
        let (t, dt) = (1.5, 0.002);
        let mut w = 0.0;
        for _ in 0..40 {
            w += t * dt / i;
            m.add([spin(t, w, w); 2], dt);
        }
        assert!(m.finish(&r).abs() < 1e-3);
    }

    #[test]
    fn a_rolling_push_is_the_torque_over_radius_and_mass() {
        // Wheels held at a steady spin: all of ∫T dt goes into the floor, f = T / R.
        let r = ROBOT;
        let mut m = ThrustMomentum::default();
        m.begin([spin(0.0, 1.0, 1.0); 2]);
        for _ in 0..50 {
            m.add([spin(-2.0, 1.0, 1.0); 2], 0.002);
        }
        let want = 2.0 * -2.0 * 0.1 / (r.wheel_radius_m * r.total_mass_kg);
        assert!((m.finish(&r) - want).abs() < 1e-4);
        assert!(!m.active());
        assert!(m.finish(&r).abs() < f32::MIN_POSITIVE, "a finished window says nothing more");
    }

    #[test]
    fn a_wheel_unread_gives_no_speed_change() {
        let mut m = ThrustMomentum::default();
        m.begin([spin(0.0, 0.0, 0.0); 2]);
        m.add([spin(3.0, 0.0, 0.0), None], 0.002);
        assert!(m.finish(&ROBOT).abs() < f32::MIN_POSITIVE);
    }

    fn input(jumping: bool, flight: bool) -> JumpOdometryInput {
        JumpOdometryInput { jumping, flight }
    }

    #[test]
    fn the_flight_holds_the_speed_the_thrust_left_with() {
        let r = ROBOT;
        let mut j = JumpOdometry::default();
        assert_eq!(j.update(&r, [spin(0.0, 0.0, 0.0); 2], input(false, false), 0.002), None);
        j.begin([spin(0.0, 0.0, 0.0); 2], 0.05);
        let mut v = 0.0;
        for _ in 0..40 {
            v = j.update(&r, [spin(-1.0, 0.0, 0.0); 2], input(true, false), 0.002).unwrap_or(f32::NAN);
        }
        let dv = -2.0 * 0.08 / (r.wheel_radius_m * r.total_mass_kg); // two wheels at −1 N·m for 0.08 s
        assert!((v - (0.05 + dv)).abs() < 1e-4, "{v}");
        // off the ground: the torque only spins the wheels, the speed holds
        let held = j.update(&r, [spin(-1.0, 0.0, 0.0); 2], input(true, true), 0.002);
        assert_eq!(j.phase(), OdometryPhase::Flight);
        assert!(held.is_some_and(|h| (h - v).abs() < 1e-6), "{held:?}");
        assert_eq!(j.update(&r, [spin(5.0, 0.0, 0.0); 2], input(true, true), 0.002), held);
        // touchdown: the velocity estimate has it again
        assert_eq!(j.update(&r, [spin(0.0, 0.0, 0.0); 2], input(false, false), 0.002), None);
        assert_eq!(j.phase(), OdometryPhase::Off);
    }

    #[test]
    fn a_jump_that_never_flies_gives_the_estimate_back() {
        let mut j = JumpOdometry::default();
        j.begin([spin(0.0, 0.0, 0.0); 2], 0.0);
        assert!(j.update(&ROBOT, [spin(1.0, 0.0, 0.0); 2], input(true, false), 0.002).is_some());
        assert_eq!(j.update(&ROBOT, [spin(1.0, 0.0, 0.0); 2], input(false, false), 0.002), None);
    }

    #[test]
    fn in_flight_the_wheels_swing_about_the_centre_of_mass() {
        let r = ROBOT;
        let k = swing_mass_share(&r);
        assert!(k > 0.2 && k < 0.4, "{k}");
        // legs swinging forward of the hips (hips back relative to the wheels) at 0.1 m/s:
        // the wheels move forward of the still centre of mass by (1 − k)·0.1.
        assert!((flight_wheel_speed_m_s(&r, 0.0, -0.1) - (1.0 - k) * 0.1).abs() < 1e-6);
    }
}
