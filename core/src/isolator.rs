//! A passive vibration isolator between the drone and the gimbal's base (wire-rope or
//! elastomer mounts): about each body axis the base turns with the drone through a damped
//! spring, so its rate is the drone's through the transmissibility
//! `T(s) = (2ζω_n s + ω_n²) / (s² + 2ζω_n s + ω_n²)`: 1 well below `natural_hz`, a resonance
//! peak of about `1 / (2ζ)` at it, falling at 20 dB/decade above it (where the drone's 49 Hz
//! and 87.5 Hz vibration lines are, for a mount tuned below them).
//!
//! The drone's INS stays on the drone: the pointing loop reads the drone's attitude, the gimbal
//! sits on the isolated base (the isolator's deflection is an error the loop does not see).

use serde::{Deserialize, Serialize};

/// The config's `isolator` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IsolatorConfig {
    /// Natural frequency of the mount about each axis, Hz.
    pub natural_hz: f64,
    /// Damping ratio ζ (wire rope: 0.05-0.2).
    pub damping: f64,
}

/// The isolator about one axis at a fixed sample rate: the bilinear transform of `T(s)`,
/// pre-warped at the natural frequency, in transposed direct form II.
#[derive(Debug, Clone)]
pub struct Isolator {
    b: [f64; 3],
    a: [f64; 2],
    state: [f64; 2],
}

impl Isolator {
    /// At rest on a drone turning at `initial_rad_s` (the base turning with it).
    pub fn new(config: &IsolatorConfig, rate_hz: f64, initial_rad_s: f64) -> Self {
        let w = std::f64::consts::TAU * config.natural_hz;
        let k = w / (w / (2.0 * rate_hz)).tan();
        let zwk = 2.0 * config.damping * w * k;
        let (w2, k2) = (w * w, k * k);
        let a0 = k2 + zwk + w2;
        let b = [(zwk + w2) / a0, 2.0 * w2 / a0, (w2 - zwk) / a0];
        let a = [(2.0 * w2 - 2.0 * k2) / a0, (k2 - zwk + w2) / a0];
        // The steady state of a constant input (the DC gain is 1: output = input).
        let s2 = (b[2] - a[1]) * initial_rad_s;
        let s1 = (b[1] - a[0]) * initial_rad_s + s2;
        Isolator {
            b,
            a,
            state: [s1, s2],
        }
    }

    /// The base's rate at the next sample, from the drone's, rad/s.
    pub fn step(&mut self, drone_rad_s: f64) -> f64 {
        let y = self.b[0] * drone_rad_s + self.state[0];
        self.state[0] = self.b[1] * drone_rad_s - self.a[0] * y + self.state[1];
        self.state[1] = self.b[2] * drone_rad_s - self.a[1] * y;
        y
    }

    /// A whole series of the drone's rate sampled at `rate_hz` from rest, as the base feels it
    /// (the first sample passes as it is: the mount at rest).
    pub fn filter(config: &IsolatorConfig, rate_hz: f64, drone_rad_s: &[f64]) -> Vec<f64> {
        let Some(&first) = drone_rad_s.first() else {
            return Vec::new();
        };
        let mut iso = Isolator::new(config, rate_hz, first);
        std::iter::once(first)
            .chain(drone_rad_s[1..].iter().map(|&x| iso.step(x)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use realfft::num_complex::Complex64;
    use std::f64::consts::TAU;

    /// A sine through the isolator comes out at |T(jω)| of the continuous mount (within 1 %
    /// at 10 kHz); a constant passes unchanged from the first sample.
    #[test]
    fn it_transmits_what_the_mount_transmits() {
        let cfg = IsolatorConfig {
            natural_hz: 15.0,
            damping: 0.1,
        };
        let fs = 10_000.0;
        for f in [1.0, 15.0, 49.0, 87.5] {
            let n = (fs * 4.0) as usize;
            let x: Vec<f64> = (0..n).map(|i| (TAU * f * i as f64 / fs).sin()).collect();
            let y = Isolator::filter(&cfg, fs, &x);
            // Amplitude over the last second, by correlation with the input's frequency.
            let m = fs as usize;
            let (mut a, mut b) = (0.0, 0.0);
            for (i, v) in y.iter().enumerate().skip(n - m) {
                let ph = TAU * f * i as f64 / fs;
                a += v * ph.sin();
                b += v * ph.cos();
            }
            let got = 2.0 * a.hypot(b) / m as f64;
            let w = TAU * cfg.natural_hz;
            let s = Complex64::new(0.0, TAU * f);
            let t =
                (2.0 * cfg.damping * w * s + w * w) / (s * s + 2.0 * cfg.damping * w * s + w * w);
            assert!(
                (got / t.norm() - 1.0).abs() < 0.01,
                "{f} Hz: {got} vs {}",
                t.norm()
            );
        }
        // (To rounding: the poles sit near z = 1, where the coefficients' last bits weigh
        // 1 / (1 + a1 + a2), about 5e4 here.)
        let constant = Isolator::filter(&cfg, fs, &[0.3; 1000]);
        assert!(
            constant.iter().all(|v| (v - 0.3).abs() < 1e-9),
            "{:?}",
            &constant[..5]
        );
    }
}
