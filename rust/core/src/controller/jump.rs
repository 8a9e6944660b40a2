//! The jump as an explicit state machine: crouch → thrust → retract in
//! flight → land → recover → cooldown.

/// Phase of a jump.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JumpState {
    /// No jump under way; a request starts one.
    Idle,
    /// Shortening the legs to store stroke for the thrust.
    Crouch,
    /// Full leg force until the legs are nearly straight.
    Thrust,
    /// In flight: legs pulled up for clearance.
    Retract,
    /// Legs out to the landing length, waiting for touchdown.
    Land,
    /// On the ground again: cushioning, balance at the landing length.
    Recover,
    /// Balancing normally; requests are ignored until it ends.
    Cooldown,
}

/// What moves the jump machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JumpEvent {
    /// The operator asked for a jump (rising edge), while balancing on the ground.
    Requested,
    /// The legs reached the crouch length (or the crouch timed out).
    Crouched,
    /// The legs reached the end of the thrust stroke (or the thrust timed out).
    Extended,
    /// The legs are up (or the retract time is over).
    Retracted,
    /// A wheel is on the ground again.
    TouchedDown,
    /// The current timed phase is over.
    Elapsed,
    /// Balance was lost or the robot was disabled: abandon the jump.
    Abort,
}

impl JumpState {
    /// All states, in telemetry-code order.
    pub const ALL: [JumpState; 7] = [
        JumpState::Idle,
        JumpState::Crouch,
        JumpState::Thrust,
        JumpState::Retract,
        JumpState::Land,
        JumpState::Recover,
        JumpState::Cooldown,
    ];

    /// Stable name, for logs and Python.
    pub const fn name(self) -> &'static str {
        match self {
            JumpState::Idle => "Idle",
            JumpState::Crouch => "Crouch",
            JumpState::Thrust => "Thrust",
            JumpState::Retract => "Retract",
            JumpState::Land => "Land",
            JumpState::Recover => "Recover",
            JumpState::Cooldown => "Cooldown",
        }
    }

    /// Numeric code for telemetry (index in [`JumpState::ALL`]).
    pub const fn code(self) -> u8 {
        match self {
            JumpState::Idle => 0,
            JumpState::Crouch => 1,
            JumpState::Thrust => 2,
            JumpState::Retract => 3,
            JumpState::Land => 4,
            JumpState::Recover => 5,
            JumpState::Cooldown => 6,
        }
    }

    /// The state after `event`; events that do not apply change nothing.
    pub const fn on(self, event: JumpEvent) -> JumpState {
        use JumpEvent as E;
        use JumpState as S;
        match (self, event) {
            (_, E::Abort) => S::Idle,
            (S::Idle, E::Requested) => S::Crouch,
            (S::Crouch, E::Crouched) => S::Thrust,
            (S::Thrust, E::Extended) => S::Retract,
            (S::Retract, E::Retracted) => S::Land,
            (S::Land, E::TouchedDown) => S::Recover,
            (S::Recover, E::Elapsed) => S::Cooldown,
            (S::Cooldown, E::Elapsed) => S::Idle,
            (s, _) => s,
        }
    }

    /// Whether the wheels are (meant to be) off the ground.
    pub const fn in_flight(self) -> bool {
        matches!(self, JumpState::Retract | JumpState::Land)
    }
}

/// Jump tuning (lengths in m, forces in N, times in s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpConfig {
    /// Leg length to crouch to (m).
    pub crouch_l0_m: f32,
    /// The thrust starts once both legs are this close to vertical and still (rad).
    pub settle_theta_rad: f32,
    /// Thrust anyway after crouching this long (s).
    pub crouch_timeout_s: f32,
    /// End of the thrust stroke (m).
    pub thrust_end_l0_m: f32,
    /// Upper bound on the thrust force (N); the hip torque limit binds first at most poses.
    pub thrust_force_n: f32,
    /// Give up thrusting after this long (s).
    pub thrust_timeout_s: f32,
    /// Leg length in flight (m).
    pub retract_l0_m: f32,
    /// Time allowed for the retraction (s).
    pub retract_s: f32,
    /// Leg length at touchdown (m).
    pub land_l0_m: f32,
    /// Longest wait for touchdown before recovering anyway (s): a 15 cm
    /// clearance jump is in the air for about 0.45 s.
    pub land_timeout_s: f32,
    /// Cushioning after touchdown (s).
    pub recover_s: f32,
    /// No new jump for this long after recovering (s).
    pub cooldown_s: f32,
    /// Leg angle held while falling off an edge (rad, negative = wheels ahead):
    /// swinging the legs forward pulls the rear knees clear of the edge.
    pub fall_theta_rad: f32,
    /// Leg length held while falling off an edge (m).
    pub fall_l0_m: f32,
    /// Stiffness and damping of the leg during retract/land (N/m, N·s/m).
    pub flight_kp: f32,
    /// See `flight_kp`.
    pub flight_kd: f32,
}

impl Default for JumpConfig {
    fn default() -> Self {
        JumpConfig {
            crouch_l0_m: 0.11,
            settle_theta_rad: 0.008,
            crouch_timeout_s: 0.8,
            thrust_end_l0_m: 0.265,
            thrust_force_n: 120.0,
            thrust_timeout_s: 0.3,
            retract_l0_m: 0.26,
            retract_s: 0.12,
            land_l0_m: 0.24,
            land_timeout_s: 1.0,
            recover_s: 0.3,
            cooldown_s: 0.8,
            fall_theta_rad: -0.6,
            fall_l0_m: 0.26,
            flight_kp: 900.0,
            flight_kd: 30.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::JumpEvent::*;
    use super::JumpState::*;
    use super::*;

    #[test]
    fn a_whole_jump() {
        let path = [Requested, Crouched, Extended, Retracted, TouchedDown, Elapsed, Elapsed];
        let states: [JumpState; 7] = {
            let mut s = Idle;
            path.map(|e| {
                s = s.on(e);
                s
            })
        };
        assert_eq!(states, [Crouch, Thrust, Retract, Land, Recover, Cooldown, Idle]);
    }

    #[test]
    fn touchdown_only_while_landing_and_abort() {
        // Retracting yanks the wheels up, which the support estimate can
        // mistake for ground contact: only Land listens for touchdown.
        assert_eq!(Retract.on(TouchedDown), Retract);
        assert_eq!(Land.on(TouchedDown), Recover);
        for s in JumpState::ALL {
            assert_eq!(s.on(Abort), Idle, "{}", s.name());
        }
    }

    #[test]
    fn events_out_of_order_change_nothing() {
        assert_eq!(Cooldown.on(Requested), Cooldown, "no jump during cooldown");
        assert_eq!(Crouch.on(Requested), Crouch);
        assert_eq!(Thrust.on(TouchedDown), Thrust);
        assert_eq!(Idle.on(TouchedDown), Idle);
        assert_eq!(Idle.on(Elapsed), Idle);
        assert_eq!(Crouch.on(Elapsed), Crouch);
        for (i, s) in JumpState::ALL.iter().enumerate() {
            assert_eq!(s.code() as usize, i);
            assert_eq!(s.in_flight(), matches!(s, Retract | Land));
        }
    }
}
