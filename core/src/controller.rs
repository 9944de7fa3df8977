//! The five rate-loop controller shapes of the paper's Table 3 and their disturbance responses.
//!
//! Each axis is a rate loop on the payload gyro: the motor torque is `T_m = −C(s)·ω`, with ω the
//! gimbal's inertial rate, around the plant `J·ω̇ = T_m + T_d − c·ω` (J inertia, c viscous
//! friction). The LOS angle is θ = ω/s, so the disturbance response is
//!
//! ```text
//! θ_LOS / T_d = 1 / (J s² + c s + s·C(s))
//! ```
//!
//! The shapes are built from physical corners so that this has exactly Table 3's form:
//!
//! | shape | C(s) | θ_LOS/T_d |
//! |---|---|---|
//! | P | `Kp` | `1 / (J s² + (c+Kp) s)` |
//! | PI | `Kp (1 + ωi/s)` | `1 / (J s² + (c+Kp) s + Kp ωi)` |
//! | PI(LPF) | `Kp (1 + ωi/s)(1 + ωb/s)` | `s / (J s³ + (c+Kp) s² + Kp(ωi+ωb) s + Kp ωi ωb)` |
//! | PI LEAD | `Kp (1 + ωi/s)(1 + s/ωz)/(1 + s/ωp)` | `(s/ωp + 1) / (cubic)` |
//! | PI(LPF) LEAD | `Kp (1 + ωi/s)(1 + ωb/s)(1 + s/ωz)/(1 + s/ωp)` | `(s²/ωp + s) / (quartic)` |
//!
//! "LPF" is read as a second integrating corner ωb in the low-frequency path (a low-frequency
//! boost): it is what puts the zero at the origin that Table 3 shows for the two LPF types, so a
//! constant disturbance torque leaves no steady LOS error (type 3 in Figure 6).

use std::f64::consts::TAU;

use realfft::num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::lti::{TransferFunction, polyadd, polymul};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerShape {
    P,
    Pi,
    PiLpf,
    PiLead,
    PiLpfLead,
}

impl ControllerShape {
    pub const ALL: [ControllerShape; 5] = [
        ControllerShape::P,
        ControllerShape::Pi,
        ControllerShape::PiLpf,
        ControllerShape::PiLead,
        ControllerShape::PiLpfLead,
    ];

    /// The JSON/YAML key: `p`, `pi`, `pi_lpf`, `pi_lead`, `pi_lpf_lead`.
    pub fn key(self) -> &'static str {
        match self {
            ControllerShape::P => "p",
            ControllerShape::Pi => "pi",
            ControllerShape::PiLpf => "pi_lpf",
            ControllerShape::PiLead => "pi_lead",
            ControllerShape::PiLpfLead => "pi_lpf_lead",
        }
    }

    /// The paper's name: "P", "PI", "PI(LPF)", "PI LEAD", "PI(LPF) LEAD".
    pub fn paper_name(self) -> &'static str {
        match self {
            ControllerShape::P => "P",
            ControllerShape::Pi => "PI",
            ControllerShape::PiLpf => "PI(LPF)",
            ControllerShape::PiLead => "PI LEAD",
            ControllerShape::PiLpfLead => "PI(LPF) LEAD",
        }
    }

    pub fn has_integrator(self) -> bool {
        self != ControllerShape::P
    }

    pub fn has_boost(self) -> bool {
        matches!(self, ControllerShape::PiLpf | ControllerShape::PiLpfLead)
    }

    pub fn has_lead(self) -> bool {
        matches!(self, ControllerShape::PiLead | ControllerShape::PiLpfLead)
    }

    /// The low-frequency type Figure 6 assigns.
    pub fn paper_type(self) -> i32 {
        match self {
            ControllerShape::P => 1,
            ControllerShape::Pi | ControllerShape::PiLead => 2,
            ControllerShape::PiLpf | ControllerShape::PiLpfLead => 3,
        }
    }
}

/// Rate-loop controller parameters in physical units. Corners a shape does not use are ignored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateController {
    pub shape: ControllerShape,
    /// Proportional gain from rate error to torque, N·m·s/rad.
    pub kp_nm_s_per_rad: f64,
    /// PI corner ωi/2π, Hz.
    pub integrator_hz: f64,
    /// Low-frequency boost ("LPF") corner ωb/2π, Hz.
    pub boost_hz: f64,
    /// Lead zero ωz/2π, Hz.
    pub lead_zero_hz: f64,
    /// Lead pole ωp/2π, Hz (above the zero).
    pub lead_pole_hz: f64,
}

/// The mechanical part of an axis that the linear analysis sees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearAxis {
    /// Inertia J, kg·m².
    pub inertia_kg_m2: f64,
    /// Viscous friction c, N·m·s/rad.
    pub viscous_nm_s_per_rad: f64,
}

impl RateController {
    fn corners(&self) -> (f64, f64, f64, f64) {
        (
            TAU * self.integrator_hz,
            TAU * self.boost_hz,
            TAU * self.lead_zero_hz,
            TAU * self.lead_pole_hz,
        )
    }

    /// C(s) as a transfer function (torque per rate error).
    pub fn transfer_function(&self) -> TransferFunction {
        let (wi, wb, wz, wp) = self.corners();
        let mut num = vec![self.kp_nm_s_per_rad];
        let mut den = vec![1.0];
        if self.shape.has_integrator() {
            num = polymul(&num, &[1.0, wi]);
            den = polymul(&den, &[1.0, 0.0]);
        }
        if self.shape.has_boost() {
            num = polymul(&num, &[1.0, wb]);
            den = polymul(&den, &[1.0, 0.0]);
        }
        if self.shape.has_lead() {
            num = polymul(&num, &[1.0 / wz, 1.0]);
            den = polymul(&den, &[1.0 / wp, 1.0]);
        }
        TransferFunction::new(num, den)
    }

    /// C(jω) evaluated directly from its factors (independent of [`Self::transfer_function`]).
    pub fn response(&self, s: Complex64) -> Complex64 {
        let (wi, wb, wz, wp) = self.corners();
        let one = Complex64::new(1.0, 0.0);
        let mut c = Complex64::new(self.kp_nm_s_per_rad, 0.0);
        if self.shape.has_integrator() {
            c *= one + wi / s;
        }
        if self.shape.has_boost() {
            c *= one + wb / s;
        }
        if self.shape.has_lead() {
            c *= (one + s / wz) / (one + s / wp);
        }
        c
    }

    /// θ_LOS / T_d in closed form, coefficients derived by hand from the physical parameters
    /// (see the module table), in descending powers of s.
    pub fn disturbance_to_los(&self, axis: &LinearAxis) -> TransferFunction {
        let (j, c, kp) = (
            axis.inertia_kg_m2,
            axis.viscous_nm_s_per_rad,
            self.kp_nm_s_per_rad,
        );
        let (wi, wb, wz, wp) = self.corners();
        let (a, b) = (1.0 / wp, 1.0 / wz);
        match self.shape {
            ControllerShape::P => TransferFunction::new(vec![1.0], vec![j, c + kp, 0.0]),
            ControllerShape::Pi => TransferFunction::new(vec![1.0], vec![j, c + kp, kp * wi]),
            ControllerShape::PiLpf => TransferFunction::new(
                vec![1.0, 0.0],
                vec![j, c + kp, kp * (wi + wb), kp * wi * wb],
            ),
            ControllerShape::PiLead => TransferFunction::new(
                vec![a, 1.0],
                vec![j * a, j + c * a + kp * b, c + kp + kp * wi * b, kp * wi],
            ),
            ControllerShape::PiLpfLead => TransferFunction::new(
                vec![a, 1.0, 0.0],
                vec![
                    j * a,
                    j + c * a + kp * b,
                    c + kp * (1.0 + b * (wi + wb)),
                    kp * ((wi + wb) + b * wi * wb),
                    kp * wi * wb,
                ],
            ),
        }
    }

    /// θ_LOS / T_d built numerically as `1 / (J s² + c s + s·C(s))` from C's polynomials: the
    /// cross-check of [`Self::disturbance_to_los`].
    pub fn disturbance_to_los_numeric(&self, axis: &LinearAxis) -> TransferFunction {
        let ctf = self.transfer_function();
        let plant = [axis.inertia_kg_m2, axis.viscous_nm_s_per_rad, 0.0];
        // (J s² + c s)·Cden + s·Cnum over Cden.
        let den = polyadd(&polymul(&plant, &ctf.den), &polymul(&[1.0, 0.0], &ctf.num));
        let tf = TransferFunction::new(ctf.den, den);
        // Both carry a common factor s for the integrating shapes; cancel it.
        cancel_common_s(tf)
    }

    /// LOS angle per base (drone) rate, the path that acts in flight: the base rate drags the
    /// gimbal through the bearing's viscous friction, `T_d = c (ω_base − ω)`, so
    /// `θ_LOS / ω_base = c · θ_LOS / T_d`.
    pub fn base_rate_to_los(&self, axis: &LinearAxis) -> TransferFunction {
        self.disturbance_to_los(axis)
            .scaled(axis.viscous_nm_s_per_rad)
    }
}

/// Remove factors s common to numerator and denominator (trailing zero coefficients).
fn cancel_common_s(tf: TransferFunction) -> TransferFunction {
    let mut num = tf.num;
    let mut den = tf.den;
    while num.len() > 1 && den.len() > 1 && num.last() == Some(&0.0) && den.last() == Some(&0.0) {
        num.pop();
        den.pop();
    }
    TransferFunction::new(num, den).trimmed()
}

/// The proportional gain that puts the rate loop's crossover near `crossover_hz`: at crossover
/// |C·G| = 1 with G = 1/(Js + c), so Kp ≈ |J·jωc + c|.
pub fn kp_for_crossover(axis: &LinearAxis, crossover_hz: f64) -> f64 {
    Complex64::new(
        axis.viscous_nm_s_per_rad,
        TAU * crossover_hz * axis.inertia_kg_m2,
    )
    .norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::low_frequency_type;

    fn pan() -> LinearAxis {
        // Table 4, pan axis (J in kg·m², see paper-tables.yaml).
        LinearAxis {
            inertia_kg_m2: 0.001670,
            viscous_nm_s_per_rad: 0.0017,
        }
    }

    fn controller(shape: ControllerShape) -> RateController {
        RateController {
            shape,
            kp_nm_s_per_rad: kp_for_crossover(&pan(), 40.0),
            integrator_hz: 8.0,
            boost_hz: 2.0,
            lead_zero_hz: 25.0,
            lead_pole_hz: 120.0,
        }
    }

    #[test]
    fn each_shape_has_the_table3_orders() {
        // (numerator degree, denominator degree, zero at the origin)
        let expected = [
            (ControllerShape::P, 0, 2, false),
            (ControllerShape::Pi, 0, 2, false),
            (ControllerShape::PiLpf, 1, 3, true),
            (ControllerShape::PiLead, 1, 3, false),
            (ControllerShape::PiLpfLead, 2, 4, true),
        ];
        for (shape, n, d, zero) in expected {
            let tf = controller(shape).disturbance_to_los(&pan());
            assert_eq!(tf.num.len() - 1, n, "{shape:?}");
            assert_eq!(tf.den.len() - 1, d, "{shape:?}");
            assert_eq!(tf.num.last() == Some(&0.0), zero, "{shape:?}");
            assert!(
                tf.num.iter().chain(&tf.den).all(|c| *c >= 0.0),
                "positive coefficients"
            );
        }
    }

    #[test]
    fn closed_form_matches_the_numerical_response_within_1e_9() {
        for shape in ControllerShape::ALL {
            let k = controller(shape);
            let closed = k.disturbance_to_los(&pan());
            let numeric = k.disturbance_to_los_numeric(&pan());
            for f in crate::lti::logspace_hz(1e-3, 1e3, 20) {
                let s = Complex64::new(0.0, TAU * f);
                // Directly from the physics, with C(jω) from its factors.
                let direct = 1.0
                    / (s * s * pan().inertia_kg_m2
                        + s * pan().viscous_nm_s_per_rad
                        + s * k.response(s));
                for tf in [&closed, &numeric] {
                    let v = tf.eval(s);
                    assert!(
                        (v - direct).norm() <= 1e-9 * direct.norm(),
                        "{shape:?} at {f} Hz"
                    );
                }
            }
            // And the coefficients themselves, normalized by the leading denominator term.
            let norm = |tf: &TransferFunction| -> Vec<f64> {
                let lead = tf.den[0];
                tf.num.iter().chain(&tf.den).map(|c| c / lead).collect()
            };
            for (a, b) in norm(&closed).iter().zip(norm(&numeric)) {
                assert!(
                    (a - b).abs() <= 1e-9 * a.abs().max(1e-300),
                    "{shape:?}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn low_frequency_types_are_those_of_figure6() {
        for shape in ControllerShape::ALL {
            let tf = controller(shape).disturbance_to_los(&pan());
            assert_eq!(
                low_frequency_type(|f| tf.at_hz(f), 40.0),
                shape.paper_type(),
                "{shape:?}"
            );
        }
    }

    #[test]
    fn kp_for_crossover_puts_the_p_loop_there() {
        let axis = pan();
        let k = controller(ControllerShape::P);
        let g = |f: f64| {
            let s = Complex64::new(0.0, TAU * f);
            k.response(s) / (s * axis.inertia_kg_m2 + axis.viscous_nm_s_per_rad)
        };
        let m = crate::lti::stability_margins(g, 0.01, 1e4);
        assert!((m.crossover_hz - 40.0).abs() < 1e-6, "{m:?}");
    }
}
