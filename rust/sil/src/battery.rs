//! The battery behind both buses: a Li-ion pack of `cells` in series with an open-circuit
//! voltage that follows its state of charge and an internal resistance, so the bus voltage
//! sags under the motors' summed current (and rises when they brake). The motors' envelopes
//! follow that voltage (`Envelope::at_voltage`); each motor's bus current comes from its
//! power balance.

/// Open-circuit voltage of one Li-ion (LiPo) cell against state of charge, (SoC, V): a
/// typical discharge curve at low rate (assumption, models/README.md).
pub const CELL_OCV: [(f64, f64); 12] = [
    (0.0, 3.30),
    (0.05, 3.60),
    (0.1, 3.69),
    (0.2, 3.73),
    (0.3, 3.77),
    (0.4, 3.80),
    (0.5, 3.84),
    (0.6, 3.87),
    (0.7, 3.93),
    (0.8, 4.00),
    (0.9, 4.09),
    (1.0, 4.20),
];

/// Open-circuit voltage of one cell at state of charge `soc` (0..1), V.
pub fn cell_ocv_v(soc: f64) -> f64 {
    let s = soc.clamp(0.0, 1.0);
    for w in CELL_OCV.windows(2) {
        let ((s0, v0), (s1, v1)) = (w[0], w[1]);
        if s <= s1 {
            return v0 + (v1 - v0) * (s - s0) / (s1 - s0);
        }
    }
    CELL_OCV[CELL_OCV.len() - 1].1
}

/// The state of charge whose cell open-circuit voltage is `v` (clamped to the curve).
pub fn soc_of_cell_ocv(v: f64) -> f64 {
    for w in CELL_OCV.windows(2) {
        let ((s0, v0), (s1, v1)) = (w[0], w[1]);
        if v <= v1 {
            return if v <= v0 { s0 } else { s0 + (s1 - s0) * (v - v0) / (v1 - v0) };
        }
    }
    1.0
}

/// The pack's numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryModel {
    /// Cells in series.
    pub cells: f64,
    /// Open-circuit pack voltage at the start, V (sets the state of charge).
    pub open_circuit_v: f64,
    /// Internal resistance of the pack and its wiring, Ω.
    pub resistance_ohm: f64,
    /// Capacity, A·h.
    pub capacity_ah: f64,
    /// The motors' rated voltage, V (the envelopes of the parameter file hold there).
    pub rated_v: f64,
}

/// The pack as it discharges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    /// Its numbers.
    pub model: BatteryModel,
    /// State of charge, 0..1.
    pub soc: f64,
    /// Terminal (bus) voltage after the last step, V.
    pub voltage_v: f64,
    /// Current drawn in the last step, A (negative: charging from braking motors).
    pub current_a: f64,
}

impl Battery {
    /// A pack at its start voltage, no load.
    pub fn new(model: BatteryModel) -> Battery {
        let soc = soc_of_cell_ocv(model.open_circuit_v / model.cells);
        Battery { model, soc, voltage_v: model.cells * cell_ocv_v(soc), current_a: 0.0 }
    }

    /// Open-circuit voltage now, V.
    pub fn open_circuit_v(&self) -> f64 {
        self.model.cells * cell_ocv_v(self.soc)
    }

    /// Draws `current_a` for `dt_s`: the charge drains, the terminal voltage sags by I·R
    /// (floored at a tenth of the open-circuit voltage: a pack that cannot carry the
    /// current collapses, it does not reverse).
    pub fn step(&mut self, current_a: f64, dt_s: f64) {
        self.current_a = current_a;
        let cap_as = self.model.capacity_ah * 3600.0;
        if cap_as > 0.0 {
            self.soc = (self.soc - current_a * dt_s / cap_as).clamp(0.0, 1.0);
        }
        let ocv = self.open_circuit_v();
        self.voltage_v = (ocv - current_a * self.model.resistance_ohm).max(0.1 * ocv);
    }

    /// The bus voltage over the motors' rated voltage (the envelopes' scale).
    pub fn voltage_scale(&self) -> f64 {
        self.voltage_v / self.model.rated_v
    }
}

/// The bus current one motor draws, A: its electrical power (mechanical τ·ω plus the
/// winding's copper loss I²R, I = τ/k_t) over the bus voltage; negative while braking
/// returns more than the copper loss.
pub fn bus_current_a(
    torque_nm: f64,
    speed_rad_s: f64,
    torque_constant_nm_per_a: f64,
    resistance_ohm: f64,
    bus_v: f64,
) -> f64 {
    if torque_constant_nm_per_a <= 0.0 || bus_v <= 0.0 {
        return 0.0;
    }
    let i = torque_nm / torque_constant_nm_per_a;
    (torque_nm * speed_rad_s + i * i * resistance_ohm) / bus_v
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::unwrap_used)] // exact values are what these tests check
mod tests {
    use super::*;
    use crate::actuator::Envelope;

    const PACK: BatteryModel =
        BatteryModel { cells: 6.0, open_circuit_v: 24.0, resistance_ohm: 0.05, capacity_ah: 2.2, rated_v: 24.0 };

    #[test]
    fn the_ocv_curve_spans_a_6s_pack_and_inverts() {
        assert!((6.0 * cell_ocv_v(1.0) - 25.2).abs() < 1e-12);
        assert!((6.0 * cell_ocv_v(0.0) - 19.8).abs() < 1e-12);
        for k in 0..=100 {
            let s = f64::from(k) / 100.0;
            assert!((soc_of_cell_ocv(cell_ocv_v(s)) - s).abs() < 1e-9, "soc {s}");
        }
        // monotone: more charge, more voltage
        assert!(CELL_OCV.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 > w[0].1));
        let b = Battery::new(PACK);
        assert!((b.voltage_v - 24.0).abs() < 1e-9 && (b.soc - soc_of_cell_ocv(4.0)).abs() < 1e-12);
    }

    #[test]
    fn load_sags_the_bus_and_narrows_the_envelope_braking_lifts_it() {
        let mut b = Battery::new(PACK);
        b.step(40.0, 1e-3); // four hips at peak and both wheels pulling
        assert!((b.voltage_v - (b.open_circuit_v() - 2.0)).abs() < 1e-9, "{}", b.voltage_v);
        let e = Envelope { peak_torque_nm: 12.0, speed_droop_nm_per_rad_s: 0.49, no_load_speed_rad_s: 31.0 };
        let sagged = e.at_voltage(b.voltage_scale());
        assert!((sagged.no_load_speed_rad_s - 31.0 * 22.0 / 24.0).abs() < 1e-3);
        assert!(sagged.limit(12.0, 20.0) < e.limit(12.0, 20.0));
        b.step(-10.0, 1e-3);
        assert!(b.voltage_v > b.open_circuit_v());
    }

    #[test]
    fn charge_drains_with_the_ampere_hours_drawn() {
        let mut b = Battery::new(PACK);
        let s0 = b.soc;
        for _ in 0..3600 {
            b.step(2.2, 1.0); // 1 C for an hour drains 2.2 A·h: all of it
        }
        assert!(s0 < 1.0 && b.soc == 0.0);
        let mut c = Battery::new(PACK);
        c.step(22.0, 36.0); // 10 C for 36 s: 10 % of the charge
        assert!((s0 - c.soc - 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_motor_draws_its_power_over_the_bus_voltage() {
        // 4 N·m at 20 rad/s through 0.87 N·m/A and 0.45 Ω at 24 V
        let i = bus_current_a(4.0, 20.0, 0.87, 0.45, 24.0);
        let want = (80.0 + (4.0f64 / 0.87).powi(2) * 0.45) / 24.0;
        assert!((i - want).abs() < 1e-12);
        assert!(bus_current_a(-4.0, 20.0, 0.87, 0.45, 24.0) < 0.0); // braking regenerates
        assert!(bus_current_a(4.0, 0.0, 0.87, 0.45, 24.0) > 0.0); // stall: copper loss only
        assert_eq!(bus_current_a(4.0, 20.0, 0.0, 0.45, 24.0), 0.0);
    }
}
