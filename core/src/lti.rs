//! Linear time-invariant systems in the vocabulary of python-control: transfer functions with
//! coefficients in descending powers of s, frequency responses, and stability margins of a loop
//! given by its frequency response (so that discrete loops with delay are handled alike).

use std::f64::consts::PI;

use realfft::num_complex::Complex64;
use serde::Serialize;

/// `num(s) / den(s)`, coefficients in descending powers of s (python-control's convention).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransferFunction {
    pub num: Vec<f64>,
    pub den: Vec<f64>,
}

/// Horner evaluation of a polynomial with descending coefficients.
pub fn polyval(coefficients: &[f64], s: Complex64) -> Complex64 {
    coefficients
        .iter()
        .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c)
}

/// Product of two polynomials (descending coefficients).
pub fn polymul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// Sum of two polynomials (descending coefficients, aligned at the constant term).
pub fn polyadd(a: &[f64], b: &[f64]) -> Vec<f64> {
    let n = a.len().max(b.len());
    let mut out = vec![0.0; n];
    for (i, x) in a.iter().rev().enumerate() {
        out[n - 1 - i] += x;
    }
    for (i, x) in b.iter().rev().enumerate() {
        out[n - 1 - i] += x;
    }
    out
}

impl TransferFunction {
    pub fn new(num: Vec<f64>, den: Vec<f64>) -> Self {
        TransferFunction { num, den }
    }

    /// Value at the complex frequency `s`.
    pub fn eval(&self, s: Complex64) -> Complex64 {
        polyval(&self.num, s) / polyval(&self.den, s)
    }

    /// Value at `j·2π·f`.
    pub fn at_hz(&self, f_hz: f64) -> Complex64 {
        self.eval(Complex64::new(0.0, 2.0 * PI * f_hz))
    }

    /// Series connection `self · other`.
    pub fn series(&self, other: &TransferFunction) -> TransferFunction {
        TransferFunction::new(
            polymul(&self.num, &other.num),
            polymul(&self.den, &other.den),
        )
    }

    /// Scale the numerator.
    pub fn scaled(&self, k: f64) -> TransferFunction {
        TransferFunction::new(self.num.iter().map(|c| c * k).collect(), self.den.clone())
    }

    /// The same function with leading zero coefficients dropped, so that orders mean something.
    pub fn trimmed(&self) -> TransferFunction {
        let trim = |p: &[f64]| -> Vec<f64> {
            let first = p
                .iter()
                .position(|c| *c != 0.0)
                .unwrap_or(p.len().saturating_sub(1));
            p[first..].to_vec()
        };
        TransferFunction::new(trim(&self.num), trim(&self.den))
    }
}

/// Log-spaced frequencies from `f0` to `f1` (inclusive), `per_decade` points per decade.
pub fn logspace_hz(f0: f64, f1: f64, per_decade: usize) -> Vec<f64> {
    let decades = (f1 / f0).log10();
    let n = ((decades * per_decade as f64).ceil() as usize).max(1);
    (0..=n)
        .map(|i| f0 * 10f64.powf(decades * i as f64 / n as f64))
        .collect()
}

/// Low-frequency "type" of a disturbance response in the paper's sense (Figure 6), read off the
/// response itself: the slope of |H| two decades below `f_ref`, in units of 20 dB/decade, plus
/// 2. An integrator-like response (−20 dB/dec, P control) is type 1, a flat one (PI) type 2, a
/// differentiator-like one (+20 dB/dec, PI with a low-frequency boost) type 3.
pub fn low_frequency_type(response: impl Fn(f64) -> Complex64, f_ref_hz: f64) -> i32 {
    let (f1, f2) = (f_ref_hz * 1e-4, f_ref_hz * 1e-3);
    let slope_db_per_decade = 20.0 * (response(f2).norm() / response(f1).norm()).log10();
    (slope_db_per_decade / 20.0).round() as i32 + 2
}

/// Stability margins of a loop `L(jω)`, as python-control's `stability_margins` reports them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Margins {
    /// Gain margin, dB: how much the loop gain may *rise* before instability, the smallest
    /// −20·log|L| over the −180° crossings where |L| < 1 (infinite if there is none). Crossings
    /// with |L| > 1 (a conditionally stable loop, e.g. with a double integrator) bound a gain
    /// *reduction* and are not counted.
    pub gain_margin_db: f64,
    /// Frequency of the phase crossover, Hz.
    pub phase_crossover_hz: f64,
    /// Phase margin, degrees, at the gain crossover (NaN when |L| > 1 over the whole sweep).
    pub phase_margin_deg: f64,
    /// Gain crossover frequency (|L| = 1), Hz; the loop's bandwidth.
    pub crossover_hz: f64,
    /// Peak of the sensitivity |1 / (1 + L)| over the sweep (≥ 1; 2 ≈ 6 dB is a usual limit).
    pub peak_sensitivity: f64,
}

/// Margins of the loop whose frequency response is `loop_fn(f_hz)`, over `[f0, f1]`. The phase is
/// unwrapped along a dense log sweep so that delays (phase falling without bound) are handled;
/// crossings are then refined by bisection. The lowest gain crossover is reported.
pub fn stability_margins(loop_fn: impl Fn(f64) -> Complex64, f0_hz: f64, f1_hz: f64) -> Margins {
    let freqs = logspace_hz(f0_hz, f1_hz, 400);
    let values: Vec<Complex64> = freqs.iter().map(|&f| loop_fn(f)).collect();
    let mut phase = Vec::with_capacity(values.len());
    let mut previous = values[0].arg();
    let mut offset = 0.0;
    for v in &values {
        let mut p = v.arg() + offset;
        while p - previous > PI {
            p -= 2.0 * PI;
            offset -= 2.0 * PI;
        }
        while p - previous < -PI {
            p += 2.0 * PI;
            offset += 2.0 * PI;
        }
        phase.push(p);
        previous = p;
    }
    let bisect = |mut a: f64, mut b: f64, g: &dyn Fn(f64) -> f64| {
        let ga = g(a);
        for _ in 0..100 {
            let m = (a * b).sqrt();
            if (g(m) > 0.0) == (ga > 0.0) {
                a = m;
            } else {
                b = m;
            }
        }
        (a * b).sqrt()
    };
    let mut crossover_hz = f64::NAN;
    // No gain crossover in the sweep: if |L| stays above 1 the loop has no margin to report
    // (NaN, which fails every `>=` test); if it stays below 1 the phase never matters.
    let mut phase_margin_deg = if values[values.len() - 1].norm() > 1.0 {
        f64::NAN
    } else {
        f64::INFINITY
    };
    for i in 1..freqs.len() {
        let (m0, m1) = (values[i - 1].norm(), values[i].norm());
        if (m0 - 1.0) * (m1 - 1.0) <= 0.0 && m0 != m1 {
            let f = bisect(freqs[i - 1], freqs[i], &|f| loop_fn(f).norm() - 1.0);
            // Phase at f continued from the unwrapped sweep, not the principal value.
            let p = phase[i - 1] + wrap(loop_fn(f).arg() - values[i - 1].arg());
            crossover_hz = f;
            // The unwrapped phase starts from a principal value, so whole turns are arbitrary.
            phase_margin_deg = wrap(p + PI).to_degrees();
            break;
        }
    }
    let mut gain_margin_db = f64::INFINITY;
    let mut phase_crossover_hz = f64::NAN;
    for i in 1..freqs.len() {
        // Crossings of −180° (mod 360°) in the unwrapped phase.
        let k0 = ((phase[i - 1] + PI) / (2.0 * PI)).floor();
        let k1 = ((phase[i] + PI) / (2.0 * PI)).floor();
        if k0 != k1 {
            let target = -PI + 2.0 * PI * k0.max(k1);
            let base = phase[i - 1];
            let v0 = values[i - 1];
            let f = bisect(freqs[i - 1], freqs[i], &|f| {
                base + wrap(loop_fn(f).arg() - v0.arg()) - target
            });
            let gm = -20.0 * loop_fn(f).norm().log10();
            if gm > 0.0 && gm < gain_margin_db {
                gain_margin_db = gm;
                phase_crossover_hz = f;
            }
        }
    }
    let peak_sensitivity = values
        .iter()
        .map(|l| 1.0 / (Complex64::new(1.0, 0.0) + l).norm())
        .fold(0.0, f64::max);
    Margins {
        gain_margin_db,
        phase_crossover_hz,
        phase_margin_deg,
        crossover_hz,
        peak_sensitivity,
    }
}

/// Angle wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomial_helpers() {
        assert_eq!(polymul(&[1.0, 2.0], &[1.0, 3.0]), vec![1.0, 5.0, 6.0]);
        assert_eq!(polyadd(&[1.0, 0.0, 0.0], &[2.0, 3.0]), vec![1.0, 2.0, 3.0]);
        let v = polyval(&[1.0, 5.0, 6.0], Complex64::new(-2.0, 0.0));
        assert_eq!(v, Complex64::new(0.0, 0.0));
    }

    #[test]
    fn margins_of_a_textbook_loop() {
        // L(s) = 1 / (s (s + 1)(s + 2)) scaled by 3: python-control gives gm = 2 (6.02 dB) at
        // ω = sqrt(2) rad/s.
        let l = TransferFunction::new(vec![3.0], vec![1.0, 3.0, 2.0, 0.0]);
        let m = stability_margins(|f| l.at_hz(f), 1e-3, 10.0);
        assert!(
            (m.gain_margin_db - 20.0 * 2f64.log10()).abs() < 1e-6,
            "{m:?}"
        );
        assert!((m.phase_crossover_hz - 2f64.sqrt() / (2.0 * PI)).abs() < 1e-6);
        assert!(m.phase_margin_deg > 0.0 && m.crossover_hz > 0.0);
        // A pure delay added lowers the phase margin by ω_c · T.
        let t = 0.05;
        let md = stability_margins(
            |f| l.at_hz(f) * Complex64::from_polar(1.0, -2.0 * PI * f * t),
            1e-3,
            10.0,
        );
        let drop = m.phase_margin_deg - md.phase_margin_deg;
        let expect = (2.0 * PI * m.crossover_hz * t).to_degrees();
        assert!((drop - expect).abs() < 1e-6, "{drop} vs {expect}");
    }

    #[test]
    fn low_frequency_type_reads_the_slope() {
        let integrator = TransferFunction::new(vec![1.0], vec![1.0, 1.0, 0.0]);
        let flat = TransferFunction::new(vec![1.0], vec![1.0, 1.0, 1.0]);
        let derivative = TransferFunction::new(vec![1.0, 0.0], vec![1.0, 1.0, 1.0, 1.0]);
        assert_eq!(low_frequency_type(|f| integrator.at_hz(f), 1.0), 1);
        assert_eq!(low_frequency_type(|f| flat.at_hz(f), 1.0), 2);
        assert_eq!(low_frequency_type(|f| derivative.at_hz(f), 1.0), 3);
    }
}
