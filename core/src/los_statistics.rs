//! The LOS figures of a run: jitter RMS above the high-pass corner, peak, wideband RMS and mean,
//! after the settling time. One function for `eots simulate` and the `los_analyzer` node, so
//! both give the same bits.

use serde::Serialize;

use crate::stats::{peak_abs, rms};

/// The settling time leaves nothing to measure.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("simulation: settle_s ({settle_s}) leaves nothing of the {duration_s} s run to measure")]
pub struct SettleTooLong {
    pub settle_s: f64,
    pub duration_s: f64,
}

/// LOS figures of a series sampled at the loop rate, after the settling time: what
/// [`AxisTrace::summary`](crate::simulate::AxisTrace::summary) reports, and what the `los_analyzer` node computes from the LOS topic
/// (the same function, hence the same bits).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LosStatistics {
    /// Index of the first sample measured (the end of the settling time).
    pub first_sample: usize,
    /// Jitter RMS: about the mean, above the high-pass corner when one is set, rad.
    pub rms_rad: f64,
    pub peak_rad: f64,
    /// RMS about the mean, all frequencies, rad.
    pub rms_wideband_rad: f64,
    pub mean_rad: f64,
    /// RMS about zero, all frequencies, rad: the whole pointing error, when zero is where the
    /// LOS should point (a pointing loop holds it there).
    pub rms_total_rad: f64,
    /// RMS about zero of what the jitter leaves out (below the high-pass corner, or the mean
    /// without one), rad: the drift.
    pub drift_rad: f64,
}

impl LosStatistics {
    /// With `jitter_highpass_hz` > 0 the LOS jitter is measured above that frequency
    /// (second-order Butterworth high-pass run over the whole series, so its transient dies in
    /// the settling time), as LOS jitter specifications are: below it a tracker, not the
    /// stabilization loop, holds the line of sight, and the gyro's angle random walk would
    /// otherwise grow with the run's length.
    pub fn of(
        los_rad: &[f64],
        rate_hz: f64,
        settle_s: f64,
        jitter_highpass_hz: f64,
    ) -> Result<Self, SettleTooLong> {
        let first = (settle_s * rate_hz).ceil() as usize;
        if first >= los_rad.len() {
            return Err(SettleTooLong {
                settle_s,
                duration_s: los_rad.len() as f64 / rate_hz,
            });
        }
        let los = &los_rad[first..];
        let mean = los.iter().sum::<f64>() / los.len() as f64;
        let wideband: Vec<f64> = los.iter().map(|v| v - mean).collect();
        let jitter = if jitter_highpass_hz > 0.0 {
            highpass(los_rad, rate_hz, jitter_highpass_hz)[first..].to_vec()
        } else {
            wideband.clone()
        };
        let drift: Vec<f64> = los.iter().zip(&jitter).map(|(x, j)| x - j).collect();
        Ok(Self {
            first_sample: first,
            rms_rad: rms(&jitter),
            peak_rad: peak_abs(&jitter),
            rms_wideband_rad: rms(&wideband),
            mean_rad: mean,
            rms_total_rad: rms(los),
            drift_rad: rms(&drift),
        })
    }

    /// The LOS figure a run reports, rad: the whole pointing error when a pointing loop holds
    /// the LOS at zero, else the jitter (a rate loop alone holds no angle).
    pub fn reported_rms_rad(&self, pointing_loop: bool) -> f64 {
        if pointing_loop {
            self.rms_total_rad
        } else {
            self.rms_rad
        }
    }
}

/// Second-order Butterworth high-pass (bilinear transform with pre-warping), zero initial state.
pub fn highpass(x: &[f64], rate_hz: f64, corner_hz: f64) -> Vec<f64> {
    let k = (std::f64::consts::PI * corner_hz / rate_hz).tan();
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (1.0 + k / q + k * k);
    let (b0, b1, b2) = (norm, -2.0 * norm, norm);
    let (a1, a2) = (2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm);
    // Start as if the input had always been at its first value: no step at t = 0.
    let first = x.first().copied().unwrap_or(0.0);
    let (mut x1, mut x2, mut y1, mut y2) = (first, first, 0.0, 0.0);
    x.iter()
        .map(|&v| {
            let y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            (x2, x1, y2, y1) = (x1, v, y1, y);
            y
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn jitter_highpass_passes_the_band_and_removes_drift() {
        let fs = 1000.0;
        let tone = |f: f64| -> Vec<f64> {
            (0..20_000)
                .map(|i| (TAU * f * i as f64 / fs).sin())
                .collect()
        };
        let steady = |y: &[f64]| crate::stats::rms(&y[10_000..]) * 2f64.sqrt();
        // Butterworth: |H| = 1/sqrt(1 + (fc/f)^4): 0.99995 at 10 fc, 0.0001 at fc/100, 1/√2 at fc.
        assert!((steady(&highpass(&tone(10.0), fs, 1.0)) - 0.99995).abs() < 1e-3);
        assert!((steady(&highpass(&tone(1.0), fs, 1.0)) - 0.5f64.sqrt()).abs() < 2e-3);
        let ramp: Vec<f64> = (0..20_000).map(|i| 1e-3 * i as f64).collect();
        assert!(
            highpass(&ramp, fs, 1.0)[19_999].abs() < 1e-4,
            "a ramp (drift) is removed"
        );
    }

    #[test]
    fn a_settling_time_past_the_end_is_refused() {
        let err = LosStatistics::of(&[0.0; 100], 1000.0, 0.5, 0.0).unwrap_err();
        assert!(err.to_string().contains("settle_s (0.5)"), "{err}");
    }
}
