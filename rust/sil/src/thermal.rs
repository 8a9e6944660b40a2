//! A motor's winding temperature: two thermal nodes (winding, housing) heated by the
//! copper loss I²R and cooled to ambient, and the over-temperature fault the CyberGear
//! raises at its limit (the motor stops driving and reports the fault bit; the SIL keeps it
//! latched until reset).
//!
//! The constants are fitted to the CyberGear manual's overload curve at 25 °C (12 N·m for
//! 28 s, 10 N·m 60 s, 8 N·m 160 s, 6 N·m 700 s, 5 N·m 1800 s: the time from cold to the
//! fault at a constant torque) with the loss P = (τ/k_t)²·R, k_t = 0.87 N·m/A, R = 0.45 Ω
//! and the fault at 80 °C (the core's cybergear codec); the fit is least squares on the log
//! of the times (`the_fit_follows_the_cybergear_overload_curve` shows it, within 9 %).
//!
//! The wheels' M3508 P19 has no published overload curve: its network ([`M3508`]) holds the
//! datasheet's continuous rating (3 N·m, 10 A at 25 °C) at the C620's protection limit in
//! steady state, with the loss (τ/k_t)²·R, k_t = 0.3 N·m/A (the C620's current scale),
//! R = 0.194 Ω (the datasheet's phase resistance); the limit and the split into heat
//! capacities and resistances are assumptions (models/README.md).

/// The thermal network of one motor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalModel {
    /// Heat capacity of the winding, J/K.
    pub winding_j_per_k: f64,
    /// Thermal resistance winding → housing, K/W.
    pub winding_to_housing_k_per_w: f64,
    /// Heat capacity of the housing (stator iron, case), J/K.
    pub housing_j_per_k: f64,
    /// Thermal resistance housing → ambient, K/W.
    pub housing_to_ambient_k_per_w: f64,
    /// Winding resistance the loss is computed with, Ω.
    pub resistance_ohm: f64,
    /// Winding temperature of the over-temperature fault, °C.
    pub limit_c: f64,
}

/// The CyberGear's network, fitted to its overload curve (module docs).
pub const CYBERGEAR: ThermalModel = ThermalModel {
    winding_j_per_k: 33.37,
    winding_to_housing_k_per_w: 1.209,
    housing_j_per_k: 305.2,
    housing_to_ambient_k_per_w: 3.086,
    resistance_ohm: 0.45,
    limit_c: 80.0,
};

/// The M3508 P19's network: continuous rating at the limit in steady state (module docs).
/// Winding: ~40 g of copper (0.385 J/g·K); housing: the 365 g motor with its gearbox (~0.45
/// J/g·K); the two resistances add to (125 − 25) K / (10 A)²·0.194 Ω = 5.155 K/W.
pub const M3508: ThermalModel = ThermalModel {
    winding_j_per_k: 15.4,
    winding_to_housing_k_per_w: 1.5,
    housing_j_per_k: 164.0,
    housing_to_ambient_k_per_w: 3.655,
    resistance_ohm: 0.194,
    limit_c: 125.0,
};

/// The M3508 P19's continuous current (datasheet: 3 N·m rated at 0.3 N·m/A), A.
pub const M3508_CONTINUOUS_A: f64 = 10.0;

/// The CyberGear's torque constant the curve is read with, N·m/A.
pub const CYBERGEAR_TORQUE_CONSTANT_NM_PER_A: f64 = 0.87;

/// One motor's temperatures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Winding {
    /// Winding temperature, °C.
    pub winding_c: f64,
    /// Housing temperature, °C.
    pub housing_c: f64,
    /// The over-temperature fault (latched).
    pub fault: bool,
}

impl Winding {
    /// A motor of network `m` at `start_c` throughout.
    pub fn at(m: &ThermalModel, start_c: f64) -> Winding {
        Winding { winding_c: start_c, housing_c: start_c, fault: start_c >= m.limit_c }
    }

    /// `dt_s` carrying `current_a` at `ambient_c` (explicit Euler: the fastest time
    /// constant is ~40 s against a 1 ms step); raises the fault at the limit.
    pub fn step(&mut self, m: &ThermalModel, current_a: f64, ambient_c: f64, dt_s: f64) {
        let loss_w = current_a * current_a * m.resistance_ohm;
        let to_housing_w = (self.winding_c - self.housing_c) / m.winding_to_housing_k_per_w;
        let to_ambient_w = (self.housing_c - ambient_c) / m.housing_to_ambient_k_per_w;
        self.winding_c += (loss_w - to_housing_w) / m.winding_j_per_k * dt_s;
        self.housing_c += (to_housing_w - to_ambient_w) / m.housing_j_per_k * dt_s;
        if self.winding_c >= m.limit_c {
            self.fault = true;
        }
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::unwrap_used)] // exact values are what these tests check
mod tests {
    use super::*;

    /// Seconds from 25 °C to the fault at a constant torque (None: never within 2 h).
    fn time_to_fault_s(torque_nm: f64) -> Option<f64> {
        time_to_fault_of_s(&CYBERGEAR, torque_nm / CYBERGEAR_TORQUE_CONSTANT_NM_PER_A)
    }

    /// Seconds from 25 °C to network `m`'s fault at a constant current (None: never within 2 h).
    fn time_to_fault_of_s(m: &ThermalModel, i: f64) -> Option<f64> {
        let mut w = Winding::at(m, 25.0);
        let dt = 0.01;
        for k in 0..720_000 {
            w.step(m, i, 25.0, dt);
            if w.fault {
                return Some(f64::from(k + 1) * dt);
            }
        }
        None
    }

    #[test]
    fn the_fit_follows_the_cybergear_overload_curve() {
        let manual = [(12.0, 28.0), (10.0, 60.0), (8.0, 160.0), (6.0, 700.0), (5.0, 1800.0)];
        for (tau, want) in manual {
            let got = time_to_fault_s(tau).unwrap();
            let ratio = got / want;
            println!("{tau} N·m: manual {want} s, model {got:.1} s ({:+.1} %)", (ratio - 1.0) * 100.0);
            assert!((0.91..1.10).contains(&ratio), "{tau} N·m: {got} s vs the manual's {want} s");
        }
        // the rated 4 N·m runs for ever (continuous rating)
        assert_eq!(time_to_fault_s(4.0), None);
    }

    #[test]
    fn a_hot_motor_cools_to_ambient_and_an_idle_one_stays() {
        let mut w = Winding { winding_c: 70.0, housing_c: 50.0, fault: false };
        for _ in 0..100_000 {
            w.step(&CYBERGEAR, 0.0, 25.0, 0.1); // 10 000 s
        }
        assert!((w.winding_c - 25.0).abs() < 0.1 && (w.housing_c - 25.0).abs() < 0.1);
        let mut idle = Winding::at(&CYBERGEAR, 25.0);
        idle.step(&CYBERGEAR, 0.0, 25.0, 1.0);
        assert_eq!(idle, Winding::at(&CYBERGEAR, 25.0));
        assert!(Winding::at(&CYBERGEAR, 80.0).fault);
        assert!(!Winding::at(&M3508, 80.0).fault && Winding::at(&M3508, 125.0).fault);
    }

    #[test]
    fn the_m3508_holds_its_continuous_rating_and_faults_at_the_c620_peak_in_tens_of_seconds() {
        // steady state at the continuous current: just at the limit (the rating's definition)
        let rise_k = M3508_CONTINUOUS_A.powi(2)
            * M3508.resistance_ohm
            * (M3508.winding_to_housing_k_per_w + M3508.housing_to_ambient_k_per_w);
        assert!((25.0 + rise_k - M3508.limit_c).abs() < 0.05, "{rise_k} K");
        assert_eq!(time_to_fault_of_s(&M3508, 0.97 * M3508_CONTINUOUS_A), None);
        // the C620's 20 A (6 N·m, twice the rating) for a few tens of seconds, 15 A for minutes
        let peak = time_to_fault_of_s(&M3508, 20.0).unwrap();
        let high = time_to_fault_of_s(&M3508, 15.0).unwrap();
        println!("M3508 from 25 °C: 20 A faults after {peak:.1} s, 15 A after {high:.1} s");
        assert!((20.0..60.0).contains(&peak), "{peak} s at 20 A");
        assert!((90.0..900.0).contains(&high) && high > 3.0 * peak, "{high} s at 15 A");
        // the winding leads the housing: the fault comes long before the housing is warm
        let mut w = Winding::at(&M3508, 25.0);
        while !w.fault {
            w.step(&M3508, 20.0, 25.0, 0.01);
        }
        assert!(w.housing_c < 60.0, "housing {} °C at the fault", w.housing_c);
    }
}
