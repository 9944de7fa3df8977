//! The rate loop as it runs on the gimbal computer: the controller discretized by Tustin's rule
//! at the loop rate, with output saturation, anti-windup, and the discrete loop's frequency
//! response (ZOH plant, gyro filter, computation delay) for its stability margins.
//!
//! The controller is a cascade of the factors of [`RateController`]: a PI section, a boost
//! section, a lead section, and the gain. Each integrating section is a trapezoidal integrator,
//! so the discrete controller is exactly the Tustin transform of C(s); anti-windup freezes the
//! integrators while the torque is saturated and the error would drive it further.

use std::f64::consts::TAU;

use realfft::num_complex::Complex64;

use crate::controller::RateController;
use crate::lti::{Margins, stability_margins};
use crate::remedies::DisturbanceObserver;

/// Tustin (trapezoidal) integrator state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Integrator {
    state: f64,
    previous_input: f64,
}

impl Integrator {
    fn next(&self, input: f64, dt: f64) -> f64 {
        self.state + 0.5 * dt * (input + self.previous_input)
    }
}

/// `(1 + s/ωz) / (1 + s/ωp)` by Tustin: y = (b0 x + b1 x₁ − a1 y₁) / a0.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Lead {
    b0: f64,
    b1: f64,
    a0: f64,
    a1: f64,
    x1: f64,
    y1: f64,
}

impl Lead {
    fn new(zero_hz: f64, pole_hz: f64, dt: f64) -> Self {
        let (wz, wp, k) = (TAU * zero_hz, TAU * pole_hz, 2.0 / dt);
        Lead {
            b0: (wz + k) * wp / wz,
            b1: (wz - k) * wp / wz,
            a0: wp + k,
            a1: wp - k,
            x1: 0.0,
            y1: 0.0,
        }
    }

    fn output(&self, x: f64) -> f64 {
        (self.b0 * x + self.b1 * self.x1 - self.a1 * self.y1) / self.a0
    }
}

/// The discrete rate controller of one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteRateController {
    design: RateController,
    dt: f64,
    torque_limit_nm: f64,
    pi: Integrator,
    boost: Integrator,
    lead: Lead,
}

impl DiscreteRateController {
    pub fn new(design: RateController, loop_rate_hz: f64, torque_limit_nm: f64) -> Self {
        let dt = 1.0 / loop_rate_hz;
        DiscreteRateController {
            design,
            dt,
            torque_limit_nm,
            pi: Integrator::default(),
            boost: Integrator::default(),
            lead: Lead::new(design.lead_zero_hz, design.lead_pole_hz, dt),
        }
    }

    pub fn design(&self) -> &RateController {
        &self.design
    }

    /// Change gains and limit while running (a parameter set on the live node): the integrators
    /// and the lead's last input and output are kept, so the torque does not jump back to zero.
    pub fn retune(&mut self, design: RateController, torque_limit_nm: f64) {
        let mut lead = Lead::new(design.lead_zero_hz, design.lead_pole_hz, self.dt);
        (lead.x1, lead.y1) = (self.lead.x1, self.lead.y1);
        self.design = design;
        self.torque_limit_nm = torque_limit_nm;
        self.lead = lead;
    }

    /// One control period: rate error (command − measured), rad/s → motor torque, N·m.
    pub fn update(&mut self, rate_error_rad_s: f64) -> f64 {
        let d = &self.design;
        let (wi, wb) = (TAU * d.integrator_hz, TAU * d.boost_hz);
        let e = rate_error_rad_s;
        let pi_next = self.pi.next(e, self.dt);
        let u1 = if d.shape.has_integrator() {
            e + wi * pi_next
        } else {
            e
        };
        let boost_next = self.boost.next(u1, self.dt);
        let u2 = if d.shape.has_boost() {
            u1 + wb * boost_next
        } else {
            u1
        };
        let u3 = if d.shape.has_lead() {
            self.lead.output(u2)
        } else {
            u2
        };
        let raw = d.kp_nm_s_per_rad * u3;
        let torque = raw.clamp(-self.torque_limit_nm, self.torque_limit_nm);
        // Anti-windup by conditional integration: integrate unless saturated and the error
        // pushes further into saturation.
        let winding = torque != raw && e * raw > 0.0;
        if !winding {
            self.pi = Integrator {
                state: pi_next,
                previous_input: e,
            };
            self.boost = Integrator {
                state: boost_next,
                previous_input: u1,
            };
        }
        self.lead.x1 = u2;
        self.lead.y1 = u3;
        torque
    }
}

/// The factors of the open loop at one frequency.
struct LoopParts {
    /// The command per rate reference.
    controller: Complex64,
    /// The command per measured rate, with a minus (the controller's `C`, and with a
    /// disturbance observer its own path from the gyro).
    feedback: Complex64,
    plant: Complex64,
    gyro: Complex64,
    delay: Complex64,
}

/// Linear models of everything in the discrete loop besides the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopModel {
    pub inertia_kg_m2: f64,
    pub viscous_nm_s_per_rad: f64,
    pub loop_rate_hz: f64,
    /// Whole control periods between the gyro sample and the torque it causes.
    pub delay_samples: u32,
    /// First-order gyro bandwidth, Hz (`None`: ideal gyro).
    pub gyro_bandwidth_hz: Option<f64>,
    /// The disturbance observer around the controller, if any.
    pub disturbance_observer: Option<DisturbanceObserver>,
}

/// C(z) at `z`: the Tustin transform of the design, evaluated factor by factor as the
/// [`DiscreteRateController`] computes it.
pub fn discrete_controller_response(design: &RateController, dt: f64, z: Complex64) -> Complex64 {
    let one = Complex64::new(1.0, 0.0);
    let integrator = 0.5 * dt * (z + one) / (z - one);
    let mut c = Complex64::new(design.kp_nm_s_per_rad, 0.0);
    if design.shape.has_integrator() {
        c *= one + TAU * design.integrator_hz * integrator;
    }
    if design.shape.has_boost() {
        c *= one + TAU * design.boost_hz * integrator;
    }
    if design.shape.has_lead() {
        let l = Lead::new(design.lead_zero_hz, design.lead_pole_hz, dt);
        c *= (l.b0 * z + l.b1) / (l.a0 * z + l.a1);
    }
    c
}

impl LoopModel {
    /// Open loop L(e^{jωT}) = C(z) · G_zoh(z) · H_gyro(z) · z^−delay, at `f_hz` (with a
    /// disturbance observer `C` is its feedback path `(C + Q N) / (1 − Q z^−(1+d))`, `N` the
    /// nominal plant's inverse).
    pub fn open_loop(&self, design: &RateController, f_hz: f64) -> Complex64 {
        let p = self.parts(design, f_hz);
        p.feedback * p.plant * p.gyro * p.delay
    }

    /// The pointing loop around it at `f_hz`: its gain `2π · bandwidth_hz` per radian, the
    /// closed rate loop from rate command to the payload's rate (`C G z^−d / (1 + L)`: the gyro
    /// is inside the rate loop, not the angle's path), and the angle integrated over a period.
    pub fn pointing_open_loop(
        &self,
        design: &RateController,
        bandwidth_hz: f64,
        f_hz: f64,
    ) -> Complex64 {
        let z = Complex64::from_polar(1.0, TAU * f_hz / self.loop_rate_hz);
        let dt = 1.0 / self.loop_rate_hz;
        TAU * bandwidth_hz * self.rate_per_command(design, f_hz) * dt / (z - 1.0)
    }

    /// The closed rate loop from rate command to the payload's rate at `f_hz`,
    /// `C G z^−d / (1 + L)` (the gyro's noise reaches the rate through it too, with a minus).
    pub fn rate_per_command(&self, design: &RateController, f_hz: f64) -> Complex64 {
        let p = self.parts(design, f_hz);
        let l = p.feedback * p.plant * p.gyro * p.delay;
        p.controller * p.plant * p.delay / (1.0 + l)
    }

    fn parts(&self, design: &RateController, f_hz: f64) -> LoopParts {
        let dt = 1.0 / self.loop_rate_hz;
        let z = Complex64::from_polar(1.0, TAU * f_hz * dt);
        let (j, c) = (self.inertia_kg_m2, self.viscous_nm_s_per_rad);
        // Rate per torque 1/(Js + c) behind a zero-order hold (c < 0: the pole outside the
        // unit circle).
        let plant = if c != 0.0 {
            let p = (-c * dt / j).exp();
            (1.0 - p) / (c * (z - p))
        } else {
            dt / (j * (z - 1.0))
        };
        let gyro = match self.gyro_bandwidth_hz {
            Some(bw) => {
                let q = (-TAU * bw * dt).exp();
                (1.0 - q) * z / (z - q)
            }
            None => Complex64::new(1.0, 0.0),
        };
        let c = discrete_controller_response(design, dt, z);
        let (controller, feedback) = match &self.disturbance_observer {
            None => (c, c),
            Some(o) => {
                // u = [C r − (C + Q N) y] / (1 − Q z^−(1+d)): the observer takes off Q times
                // the nominal plant's torque for the measured rate less the applied command.
                let [b0, b1, b2, a1, a2] = o.q_coefficients(self.loop_rate_hz);
                let zi = z.inv();
                let q = (b0 + b1 * zi + b2 * zi * zi) / (1.0 + a1 * zi + a2 * zi * zi);
                let nominal =
                    o.inertia_kg_m2 * (1.0 - zi) / dt + o.viscous_nm_s_per_rad * 0.5 * (1.0 + zi);
                let den = 1.0 - q * zi.powi(o.delay_samples as i32 + 1);
                (c / den, (c + q * nominal) / den)
            }
        };
        LoopParts {
            controller,
            feedback,
            plant,
            gyro,
            delay: z.powi(-(self.delay_samples as i32)),
        }
    }

    /// Margins of the pointing loop of `bandwidth_hz` around this rate loop.
    pub fn pointing_margins(&self, design: &RateController, bandwidth_hz: f64) -> Margins {
        stability_margins(
            |f| self.pointing_open_loop(design, bandwidth_hz, f),
            1e-3,
            0.499 * self.loop_rate_hz,
        )
    }

    /// Margins of the discrete loop, from 1 mHz to just below Nyquist.
    pub fn margins(&self, design: &RateController) -> Margins {
        stability_margins(
            |f| self.open_loop(design, f),
            1e-3,
            0.499 * self.loop_rate_hz,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{ControllerShape, LinearAxis, kp_for_crossover};

    fn design(shape: ControllerShape) -> RateController {
        let axis = LinearAxis {
            inertia_kg_m2: 0.00167,
            viscous_nm_s_per_rad: 0.0017,
        };
        RateController {
            shape,
            kp_nm_s_per_rad: kp_for_crossover(&axis, 30.0),
            integrator_hz: 6.0,
            boost_hz: 1.5,
            lead_zero_hz: 20.0,
            lead_pole_hz: 90.0,
        }
    }

    #[test]
    fn discrete_controller_has_the_response_it_claims() {
        // Drive the controller with a cosine and compare the steady output with C(e^{jωT}).
        let fs = 1000.0;
        for shape in ControllerShape::ALL {
            let d = design(shape);
            let mut k = DiscreteRateController::new(d, fs, f64::INFINITY);
            let f = 8.0; // 125 samples per period
            let n = 20_000;
            let mut out = Vec::with_capacity(n);
            for i in 0..n {
                out.push(k.update((TAU * f * i as f64 / fs).cos()));
            }
            // The first trapezoid leaves a constant in the first integrator, so the double
            // integrator of the boost shapes adds a ramp: estimate it from the means of two
            // 10-period windows (the sine averages out) and remove it before the fit.
            let m = 1250;
            let mean = |a: usize| out[a..a + m].iter().sum::<f64>() / m as f64;
            let slope = (mean(n - m) - mean(n - 2 * m)) / m as f64;
            let (mut a, mut b) = (0.0, 0.0);
            for (i, y) in out.iter().enumerate().skip(n - m) {
                let ph = TAU * f * i as f64 / fs;
                let detrended = y - slope * i as f64;
                a += detrended * ph.sin();
                b += detrended * ph.cos();
            }
            // cos input: output = Re(C e^{jφ}) = C.re cos φ − C.im sin φ.
            let measured = Complex64::new(b, -a) * (2.0 / m as f64);
            let z = Complex64::from_polar(1.0, TAU * f / fs);
            let expect = discrete_controller_response(&d, 1.0 / fs, z);
            assert!(
                (measured - expect).norm() < 2e-3 * expect.norm(),
                "{shape:?}: {measured} vs {expect}"
            );
        }
    }

    #[test]
    fn saturation_and_anti_windup_bound_the_torque_and_the_integrators() {
        let mut k = DiscreteRateController::new(design(ControllerShape::PiLpfLead), 1000.0, 0.01);
        for _ in 0..5000 {
            let t = k.update(10.0);
            assert!(t.abs() <= 0.01);
        }
        // After a long saturation the integrators did not wind up: reversing the error brings
        // the torque off the limit within a few periods.
        let mut steps = 0;
        while k.update(-10.0) >= 0.01 - 1e-15 && steps < 1000 {
            steps += 1;
        }
        assert!(steps < 5, "took {steps} periods to leave saturation");
    }

    #[test]
    fn delay_costs_phase_margin_as_expected() {
        let base = LoopModel {
            inertia_kg_m2: 0.00167,
            viscous_nm_s_per_rad: 0.0017,
            loop_rate_hz: 1000.0,
            delay_samples: 0,
            gyro_bandwidth_hz: None,
            disturbance_observer: None,
        };
        let d = design(ControllerShape::PiLpfLead);
        let m0 = base.margins(&d);
        let m1 = LoopModel {
            delay_samples: 1,
            ..base
        }
        .margins(&d);
        assert!(m0.phase_margin_deg > m1.phase_margin_deg);
        let drop = m0.phase_margin_deg - m1.phase_margin_deg;
        // One 1 ms sample at the (nearly unchanged) crossover.
        let expect = 360.0 * m1.crossover_hz * 1e-3;
        assert!((drop - expect).abs() < 1.0, "{drop} vs {expect}");
        assert!(
            m1.gain_margin_db.is_finite() && m1.gain_margin_db > 0.0,
            "{m1:?}"
        );
    }

    /// The pointing loop sees the closed rate loop as about 1 well below its crossover: a
    /// 5 Hz angle loop crosses over at its bandwidth with nearly the integrator's 90° of phase;
    /// pushed toward the rate loop's crossover it loses its margins to the rate loop's lag.
    #[test]
    fn the_pointing_loop_crosses_over_at_its_bandwidth() {
        let model = LoopModel {
            inertia_kg_m2: 0.00167,
            viscous_nm_s_per_rad: 0.0017,
            loop_rate_hz: 1000.0,
            delay_samples: 1,
            gyro_bandwidth_hz: Some(400.0),
            disturbance_observer: None,
        };
        let d = design(ControllerShape::PiLpfLead);
        let slow = model.pointing_margins(&d, 5.0);
        // (This design's rate loop crosses over at 30 Hz: its peaking lifts 5 Hz by 10 %.)
        assert!((slow.crossover_hz / 5.0 - 1.0).abs() < 0.15, "{slow:?}");
        assert!(
            slow.phase_margin_deg > 80.0 && slow.gain_margin_db > 15.0,
            "{slow:?}"
        );
        let rate = model.margins(&d);
        let fast = model.pointing_margins(&d, 0.5 * rate.crossover_hz);
        assert!(
            fast.phase_margin_deg < slow.phase_margin_deg - 20.0,
            "{fast:?} vs {slow:?}"
        );
    }
}
