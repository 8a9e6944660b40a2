//! The chassis mode machine: explicit states, explicit events, one place for
//! every transition.

/// Operating mode of the chassis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Torques off, waiting for `enable`. Entered from `StandUp`/`Balance`, the
    /// robot first sits down on its bumper (`sitdown.rs`, ≤ 1.5 s), then goes limp.
    Disabled,
    /// Getting up from lying (or any pose) into balance.
    StandUp,
    /// Balancing and driving.
    Balance,
    /// Tipped beyond recovery: torques off until `enable` is cycled.
    Fallen,
    /// A device went offline: torques off until it is back and `enable` is cycled.
    /// A lost wheel motor leaves enough for the sit-down first (`sitdown.rs`); a lost
    /// hip motor or IMU cuts every torque at once.
    Fault,
}

/// What can happen to the mode machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// `enable` went from off to on.
    EnableRequested,
    /// `enable` is off.
    EnableReleased,
    /// The stand-up reached a balanced pose.
    StoodUp,
    /// |φ| or |θ| beyond recovery, or the stand-up timed out.
    Tipped,
    /// A required device stopped reporting.
    DeviceLost,
}

impl Mode {
    /// All modes, in telemetry-code order.
    pub const ALL: [Mode; 5] = [Mode::Disabled, Mode::StandUp, Mode::Balance, Mode::Fallen, Mode::Fault];

    /// Stable name, for logs and Python.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Disabled => "Disabled",
            Mode::StandUp => "StandUp",
            Mode::Balance => "Balance",
            Mode::Fallen => "Fallen",
            Mode::Fault => "Fault",
        }
    }

    /// Numeric code for telemetry (index in [`Mode::ALL`]).
    pub const fn code(self) -> u8 {
        match self {
            Mode::Disabled => 0,
            Mode::StandUp => 1,
            Mode::Balance => 2,
            Mode::Fallen => 3,
            Mode::Fault => 4,
        }
    }

    /// Whether the motors are driven by this mode's own law (a sit-down may still
    /// drive them for a moment in `Disabled` and `Fault`).
    pub const fn drives_motors(self) -> bool {
        matches!(self, Mode::StandUp | Mode::Balance)
    }

    /// The mode after `event`. Events that do not apply leave the mode as is.
    pub const fn on(self, event: Event) -> Mode {
        match (self, event) {
            (_, Event::EnableReleased) => Mode::Disabled,
            (Mode::Disabled, Event::EnableRequested) => Mode::StandUp,
            (Mode::StandUp | Mode::Balance, Event::DeviceLost) => Mode::Fault,
            (Mode::StandUp, Event::StoodUp) => Mode::Balance,
            (Mode::StandUp | Mode::Balance, Event::Tipped) => Mode::Fallen,
            (m, _) => m,
        }
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;
    use Event::*;
    use Mode::*;

    #[test]
    fn every_transition() {
        assert_eq!(Disabled.on(EnableRequested), StandUp);
        assert_eq!(StandUp.on(StoodUp), Balance);
        assert_eq!(StandUp.on(Tipped), Fallen);
        assert_eq!(Balance.on(Tipped), Fallen);
        assert_eq!(StandUp.on(DeviceLost), Fault);
        assert_eq!(Balance.on(DeviceLost), Fault);
        for m in Mode::ALL {
            assert_eq!(m.on(EnableReleased), Disabled, "{}", m.name());
        }
    }

    #[test]
    fn events_that_do_not_apply_change_nothing() {
        // Fallen and Fault re-arm only through Disabled (enable cycled).
        for m in [Fallen, Fault] {
            for e in [EnableRequested, StoodUp, Tipped, DeviceLost] {
                assert_eq!(m.on(e), m);
            }
        }
        assert_eq!(Balance.on(StoodUp), Balance);
        assert_eq!(Balance.on(EnableRequested), Balance);
        assert_eq!(Disabled.on(Tipped), Disabled);
        assert_eq!(Disabled.on(DeviceLost), Disabled);
    }

    #[test]
    fn only_standup_and_balance_drive_motors() {
        let driven: [bool; 5] = Mode::ALL.map(Mode::drives_motors);
        assert_eq!(driven, [false, true, true, false, false]);
        for (i, m) in Mode::ALL.iter().enumerate() {
            assert_eq!(m.code() as usize, i);
        }
    }
}
