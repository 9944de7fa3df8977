//! Disturbance standardization (paper §2.2): PSD, band powers, and the profile of a record.

use serde::{Deserialize, Serialize};

use crate::axis_profile::{AxisProfile, BandPower};
use crate::bands::{BandError, BandRule};
use crate::psd::{Detrend, Psd, PsdError, Welch, WelchConfig, Window};
use crate::sampling::UniformRecord;
use crate::series::BodyAxis;
use crate::stats::{SignalStats, signal_stats};

/// PSD estimator settings, in physical units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PsdOptions {
    pub window: Window,
    /// Welch segment length, s. `None`: one segment over the whole analysed window (the
    /// periodogram). That is the default because a flight is not stationary: Welch's
    /// overlapping tapers weight the middle of the record more than its ends, and on the real
    /// EuRoC flight Hann/100 s/50 % segments make the band powers sum to 0.88-1.08 of the raw
    /// mean square, where the periodogram gives it exactly. The band averaging then does the
    /// variance reduction that segment averaging would.
    pub segment_s: Option<f64>,
    /// Fraction of a segment shared with the next one, in [0, 1).
    pub overlap: f64,
    pub detrend: Detrend,
}

impl Default for PsdOptions {
    fn default() -> Self {
        PsdOptions {
            window: Window::Boxcar,
            segment_s: None,
            overlap: 0.5,
            detrend: Detrend::None,
        }
    }
}

/// What happens to the record's mean (a gyro bias, or a steady turn of the drone).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MeanHandling {
    /// The mean is part of the disturbance: its power (mean²) is booked to the band that holds
    /// 0 Hz, as the paper's 0-0.1 Hz band does. It is removed before the FFT all the same, so
    /// it cannot leak through the window's side lobes into the next bands.
    #[default]
    Keep,
    /// The mean is dropped (e.g. a gyro bias): raw RMS and band powers exclude it.
    Remove,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct StandardizeOptions {
    pub bands: BandRule,
    pub psd: PsdOptions,
    pub mean: MeanHandling,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StandardizeError {
    #[error(transparent)]
    Band(#[from] BandError),
    #[error(transparent)]
    Psd(#[from] PsdError),
    #[error(
        "sample rate {rate_hz:.3} Hz is too low for the {fmax_hz} Hz top band: it needs at least {needed_hz} Hz (or lower --fmax to {max_fmax_hz:.3})"
    )]
    RateTooLow {
        rate_hz: f64,
        fmax_hz: f64,
        needed_hz: f64,
        max_fmax_hz: f64,
    },
    #[error(
        "PSD resolution {df_hz:.4} Hz is coarser than the narrowest band ({min_bw_hz:.4} Hz): analyse at least {needed_s:.1} s (window is {have_s:.1} s) or raise --fmin"
    )]
    ResolutionTooCoarse {
        df_hz: f64,
        min_bw_hz: f64,
        needed_s: f64,
        have_s: f64,
    },
    #[error("PSD options: overlap must be in [0, 1) (got {0})")]
    BadOverlap(f64),
    #[error("PSD options: segment_s must be finite and > 0 (got {0})")]
    BadSegment(f64),
}

/// Standardization of one axis of one record.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisAnalysis {
    pub axis: BodyAxis,
    /// Statistics of the analysed raw signal (with the mean when it is kept).
    pub raw: SignalStats,
    /// PSD of the mean-removed signal.
    pub psd: Psd,
    pub profile: AxisProfile,
}

/// Check the options against a record before any FFT; returns the Welch segment length.
fn check(
    record_len: usize,
    rate_hz: f64,
    opts: &StandardizeOptions,
) -> Result<usize, StandardizeError> {
    let bands = opts.bands.bands()?;
    if rate_hz < 2.0 * opts.bands.fmax_hz * (1.0 - 1e-6) {
        return Err(StandardizeError::RateTooLow {
            rate_hz,
            fmax_hz: opts.bands.fmax_hz,
            needed_hz: 2.0 * opts.bands.fmax_hz,
            max_fmax_hz: rate_hz / 2.0,
        });
    }
    if !(0.0..1.0).contains(&opts.psd.overlap) {
        return Err(StandardizeError::BadOverlap(opts.psd.overlap));
    }
    let segment_len = match opts.psd.segment_s {
        None => record_len,
        Some(s) if s.is_finite() && s > 0.0 => ((s * rate_hz).round() as usize).min(record_len),
        Some(s) => return Err(StandardizeError::BadSegment(s)),
    };
    let df_hz = rate_hz / segment_len.max(1) as f64;
    let min_bw_hz = bands
        .iter()
        .map(|b| b.bandwidth_hz())
        .fold(f64::INFINITY, f64::min);
    if df_hz > min_bw_hz {
        return Err(StandardizeError::ResolutionTooCoarse {
            df_hz,
            min_bw_hz,
            needed_s: 1.0 / min_bw_hz,
            have_s: record_len as f64 / rate_hz,
        });
    }
    Ok(segment_len)
}

/// Standardize every axis of `record` (paper §2.2 and Eqs. 1-2).
pub fn standardize_record(
    record: &UniformRecord,
    opts: &StandardizeOptions,
) -> Result<Vec<AxisAnalysis>, StandardizeError> {
    let fs = record.sample_rate_hz;
    let segment_len = check(record.len(), fs, opts)?;
    let welch = Welch::new(WelchConfig {
        segment_len,
        overlap_len: ((segment_len as f64) * opts.psd.overlap).floor() as usize,
        window: opts.psd.window,
        detrend: opts.psd.detrend,
    })?;
    let bands = opts.bands.bands()?;
    BodyAxis::ALL
        .iter()
        .map(|&axis| {
            let x = record.axis(axis);
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
            let psd = welch.psd(&centred, fs)?;
            let (raw, dc_power) = match opts.mean {
                MeanHandling::Keep => (signal_stats(x), mean * mean),
                MeanHandling::Remove => (signal_stats(&centred), 0.0),
            };
            let band_powers = bands
                .iter()
                .map(|b| {
                    let mut power = psd.integrate(b.lower_hz, b.selected_hz);
                    if b.lower_hz == 0.0 {
                        power += dc_power;
                    }
                    BandPower::new(b.lower_hz, b.selected_hz, power / b.bandwidth_hz())
                })
                .collect();
            Ok(AxisAnalysis {
                axis,
                raw,
                psd,
                profile: AxisProfile {
                    raw_rms_rad_s: raw.rms,
                    bands: band_powers,
                },
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bands::EdgeRounding;

    fn record(fs: f64, n: usize, f: impl Fn(f64) -> [f64; 3]) -> UniformRecord {
        let mut rate: [Vec<f64>; 3] = Default::default();
        for i in 0..n {
            let v = f(i as f64 / fs);
            for (a, x) in rate.iter_mut().zip(v) {
                a.push(x);
            }
        }
        UniformRecord {
            t0_ns: 0,
            window_start_s: 0.0,
            sample_rate_hz: fs,
            rate_rad_s: rate,
            resampled: None,
            source: 0..n,
        }
    }

    /// A deterministic broadband test signal: many incommensurate sines plus a bias.
    fn broadband(t: f64) -> [f64; 3] {
        let mut v = [0.02, -0.01, 0.05];
        for k in 1..60 {
            let f = 0.07 * 1.13f64.powi(k);
            let a = 0.01 / (1.0 + f);
            v[0] += a * (std::f64::consts::TAU * f * t + k as f64).sin();
            v[1] += 0.5 * a * (std::f64::consts::TAU * f * t + 2.0 * k as f64).cos();
            v[2] += 2.0 * a * (std::f64::consts::TAU * f * 1.01 * t).sin();
        }
        v
    }

    #[test]
    fn band_powers_sum_to_signal_power() {
        let r = record(200.0, 200 * 150, broadband);
        for mean in [MeanHandling::Keep, MeanHandling::Remove] {
            let opts = StandardizeOptions {
                mean,
                ..Default::default()
            };
            for a in standardize_record(&r, &opts).unwrap() {
                let bands: f64 = a.profile.bands.iter().map(BandPower::mean_square).sum();
                let x = r.axis(a.axis);
                let m = x.iter().sum::<f64>() / x.len() as f64;
                let target = match mean {
                    MeanHandling::Keep => crate::stats::mean_square(x),
                    MeanHandling::Remove => crate::stats::mean_square(x) - m * m,
                };
                assert!(
                    (bands - target).abs() < 1e-9 * target,
                    "{:?} {mean:?}",
                    a.axis
                );
                assert_eq!(a.profile.bands.len(), 25);
            }
        }
    }

    #[test]
    fn welch_with_hann_keeps_parseval_on_a_long_stationary_signal() {
        // 2000 s of white noise plus a bias. Hann² sums to a constant at a 75 % overlap, so
        // Welch weights every interior sample alike; only the first and last 75 s count less,
        // which a stationary signal does not notice beyond 0.1 %.
        use rand_chacha::rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut uniform = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        let noise: Vec<[f64; 3]> = (0..200 * 2000)
            .map(|_| [0.1 + uniform(), uniform() * 0.2, -0.05 + uniform() * 3.0])
            .collect();
        let r = record(200.0, noise.len(), |t| noise[(t * 200.0).round() as usize]);
        let opts = StandardizeOptions {
            psd: PsdOptions {
                window: Window::Hann,
                segment_s: Some(100.0),
                overlap: 0.75,
                detrend: Detrend::None,
            },
            ..Default::default()
        };
        for a in standardize_record(&r, &opts).unwrap() {
            let bands: f64 = a.profile.bands.iter().map(BandPower::mean_square).sum();
            let target = crate::stats::mean_square(r.axis(a.axis));
            assert!(
                (bands - target).abs() < 1e-3 * target,
                "{:?}: {bands} vs {target}",
                a.axis
            );
        }
    }

    #[test]
    fn a_sine_lands_in_its_band_with_its_amplitude() {
        // 0.5 rad/s peak at 12 Hz: band (10.01, 13.35] gets amplitude 0.5 by Eq. 2.
        let r = record(400.0, 400 * 100, |t| {
            let s = 0.5 * (std::f64::consts::TAU * 12.0 * t).sin();
            [s, s, s]
        });
        let opts = StandardizeOptions {
            bands: BandRule {
                rounding: EdgeRounding::Paper,
                ..Default::default()
            },
            ..Default::default()
        };
        let a = &standardize_record(&r, &opts).unwrap()[0];
        let band = a
            .profile
            .bands
            .iter()
            .find(|b| b.selected_hz == 13.35)
            .unwrap();
        assert!(
            (band.amplitude_peak_rad_s - 0.5).abs() < 1e-9,
            "{}",
            band.amplitude_peak_rad_s
        );
    }

    #[test]
    fn too_low_rate_and_too_short_record_are_refused() {
        let slow = record(100.0, 100 * 200, broadband);
        let err = standardize_record(&slow, &StandardizeOptions::default()).unwrap_err();
        assert!(
            err.to_string().contains("too low for the 100 Hz top band"),
            "{err}"
        );
        let short = record(200.0, 200 * 10, broadband);
        let err = standardize_record(&short, &StandardizeOptions::default()).unwrap_err();
        assert!(
            matches!(err, StandardizeError::ResolutionTooCoarse { .. }),
            "{err}"
        );
    }
}
