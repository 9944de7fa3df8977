//! Summary statistics of a signal, as a vibration engineer reads them.

use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SignalStats {
    pub mean: f64,
    /// Root mean square, mean included (the paper's "effective value").
    pub rms: f64,
    /// max |x|.
    pub peak: f64,
    /// peak / rms: about 1.41 for one sine, 3-4.5 for Gaussian noise.
    pub crest_factor: f64,
    /// Pearson kurtosis of the mean-removed signal: 3 for Gaussian, 1.5 for one sine.
    pub kurtosis: f64,
}

pub fn rms(x: &[f64]) -> f64 {
    mean_square(x).sqrt()
}

/// Largest |x|; 0 for an empty slice.
pub fn peak_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

pub fn mean_square(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64
}

pub fn signal_stats(x: &[f64]) -> SignalStats {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    let (mut m2, mut m4) = (0.0, 0.0);
    for v in x {
        let d = v - mean;
        let d2 = d * d;
        m2 += d2;
        m4 += d2 * d2;
    }
    m2 /= n;
    m4 /= n;
    let rms = rms(x);
    let peak = peak_abs(x);
    SignalStats {
        mean,
        rms,
        peak,
        crest_factor: if rms > 0.0 { peak / rms } else { 0.0 },
        kurtosis: if m2 > 0.0 { m4 / (m2 * m2) } else { 0.0 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_has_textbook_crest_factor_and_kurtosis() {
        let x: Vec<f64> = (0..100_000)
            .map(|i| 2.0 * (std::f64::consts::TAU * i as f64 / 1000.0).sin())
            .collect();
        let s = signal_stats(&x);
        assert!((s.rms - 2.0 / 2f64.sqrt()).abs() < 1e-9);
        assert!((s.crest_factor - 2f64.sqrt()).abs() < 1e-6);
        assert!((s.kurtosis - 1.5).abs() < 1e-6);
        assert!(s.mean.abs() < 1e-12);
    }
}
