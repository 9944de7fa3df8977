//! From logged samples to a uniformly sampled record: the checks every log must pass.
//!
//! Flight logs are not lab recordings: loggers drop samples, clocks jump, drivers emit NaN.
//! A PSD silently computed over such data is wrong, so each defect is either refused with a
//! reason or, for mild timing jitter only, repaired by resampling — and the repair is reported.
//!
//! Resampling is band-limited (Lanczos, 16 taps): linear interpolation is a low-pass filter
//! (sinc² at the sample rate; averaged over where the grid falls between samples, it keeps
//! 2/3 + cos(2π f/fs)/3 of the power), which took 58 % of the power at 100 Hz out of a 250 Hz
//! PX4 log. What a record's own resampling does at a given frequency is measured on its own
//! timestamps by [`resampling_response`].

mod resample;

use resample::resample;
pub use resample::{ResampleResponse, resampling_response};

use std::ops::Range;

use crate::series::{BodyAxis, RateSeries};

/// Limits applied when turning a [`RateSeries`] into a [`UniformRecord`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplingPolicy {
    /// Start of the analysed window, seconds after the first sample.
    pub from_s: Option<f64>,
    /// End of the analysed window, seconds after the first sample.
    pub to_s: Option<f64>,
    /// An interval longer than this many nominal periods is a time jump (a gap): refused.
    pub max_gap_periods: f64,
    /// Intervals deviating from the nominal period by more than this fraction (relative) make
    /// the record irregular: it is then resampled onto the nominal grid.
    pub jitter_tolerance: f64,
}

impl Default for SamplingPolicy {
    fn default() -> Self {
        SamplingPolicy {
            from_s: None,
            to_s: None,
            max_gap_periods: 5.0,
            jitter_tolerance: 0.05,
        }
    }
}

/// A uniformly sampled, validated three-axis rate record.
#[derive(Debug, Clone, PartialEq)]
pub struct UniformRecord {
    /// Time of the first retained sample, source nanoseconds.
    pub t0_ns: i64,
    /// Offset of the window start from the log's first sample, seconds.
    pub window_start_s: f64,
    pub sample_rate_hz: f64,
    pub rate_rad_s: [Vec<f64>; 3],
    /// Set when the record had to be resampled, with the reason.
    pub resampled: Option<String>,
    /// The samples of the series the record was made from.
    pub source: Range<usize>,
}

impl UniformRecord {
    pub fn len(&self) -> usize {
        self.rate_rad_s[0].len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn duration_s(&self) -> f64 {
        self.len() as f64 / self.sample_rate_hz
    }

    pub fn axis(&self, axis: BodyAxis) -> &[f64] {
        &self.rate_rad_s[axis.index()]
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SamplingError {
    #[error("only {0} samples; at least 16 are needed")]
    TooFewSamples(usize),
    #[error(
        "{axis} rate is {value} at sample {index} (t = {t_s:.6} s): NaN/Inf values are refused"
    )]
    NonFinite {
        axis: &'static str,
        value: f64,
        index: usize,
        t_s: f64,
    },
    #[error(
        "{axis} rate is {value} rad/s at sample {index} (t = {t_s:.6} s): beyond {MAX_BODY_RATE_RAD_S} rad/s no body turns; a logging fault or the wrong units?"
    )]
    Implausible {
        axis: &'static str,
        value: f64,
        index: usize,
        t_s: f64,
    },
    #[error(
        "timestamps go backwards or repeat at sample {index} (t = {t_s:.6} s, {dt_s:.6} s after the previous one)"
    )]
    NotIncreasing { index: usize, t_s: f64, dt_s: f64 },
    #[error(
        "time jump of {gap_s:.6} s at t = {t_s:.6} s (nominal period {period_s:.6} s, limit {limit} periods): cut it out with --from/--to, or bridge it by linear interpolation with a larger --max-gap-periods"
    )]
    TimeJump {
        gap_s: f64,
        t_s: f64,
        period_s: f64,
        limit: f64,
    },
    #[error(
        "window --from {from_s} s --to {to_s} s selects fewer than 16 of the log's samples (log spans {span_s:.3} s)"
    )]
    EmptyWindow { from_s: f64, to_s: f64, span_s: f64 },
    #[error("--from/--to must be finite and from < to (got {from_s} .. {to_s})")]
    BadWindow { from_s: f64, to_s: f64 },
}

const MIN_SAMPLES: usize = 16;

/// Largest body rate taken for real, rad/s (57 000 °/s): gyros saturate far below (2000 °/s is
/// 35 rad/s), so a larger value is a logging fault or the wrong units, and its square would
/// overflow the PSD.
pub const MAX_BODY_RATE_RAD_S: f64 = 1000.0;

/// Validate and (if needed) resample `series` under `policy`.
pub fn regularize(
    series: &RateSeries,
    policy: &SamplingPolicy,
) -> Result<UniformRecord, SamplingError> {
    let n = series.len();
    if n < MIN_SAMPLES {
        return Err(SamplingError::TooFewSamples(n));
    }
    let first_ns = series.t_ns[0];
    let rel_s = |i: usize| (series.t_ns[i] - first_ns) as f64 * 1e-9;
    for i in 1..n {
        if series.t_ns[i] <= series.t_ns[i - 1] {
            return Err(SamplingError::NotIncreasing {
                index: i,
                t_s: rel_s(i),
                dt_s: (series.t_ns[i] - series.t_ns[i - 1]) as f64 * 1e-9,
            });
        }
    }

    let span_s = rel_s(n - 1);
    let from_s = policy.from_s.unwrap_or(0.0);
    let to_s = policy.to_s.unwrap_or(f64::INFINITY);
    if from_s.is_nan() || to_s.is_nan() || from_s >= to_s || from_s.is_infinite() {
        return Err(SamplingError::BadWindow { from_s, to_s });
    }
    let start = (0..n).find(|&i| rel_s(i) >= from_s).unwrap_or(n);
    let end = (start..n).find(|&i| rel_s(i) >= to_s).unwrap_or(n);
    if end - start < MIN_SAMPLES {
        return Err(SamplingError::EmptyWindow {
            from_s,
            to_s,
            span_s,
        });
    }

    for (axis, values) in BodyAxis::ALL.iter().zip(&series.rate_rad_s) {
        if let Some(i) = (start..end).find(|&i| !values[i].is_finite()) {
            return Err(SamplingError::NonFinite {
                axis: axis.name(),
                value: values[i],
                index: i,
                t_s: rel_s(i),
            });
        }
        if let Some(i) = (start..end).find(|&i| values[i].abs() > MAX_BODY_RATE_RAD_S) {
            return Err(SamplingError::Implausible {
                axis: axis.name(),
                value: values[i],
                index: i,
                t_s: rel_s(i),
            });
        }
    }

    let t = &series.t_ns[start..end];
    let intervals = sorted_intervals(t);
    let period_ns = intervals[intervals.len() / 2] as f64;
    for i in 1..t.len() {
        let dt = (t[i] - t[i - 1]) as f64;
        if dt > policy.max_gap_periods * period_ns {
            return Err(SamplingError::TimeJump {
                gap_s: dt * 1e-9,
                t_s: rel_s(start + i),
                period_s: period_ns * 1e-9,
                limit: policy.max_gap_periods,
            });
        }
    }
    let deviation = |dt: i64| (dt as f64 - period_ns).abs() / period_ns;
    let worst_jitter = intervals
        .iter()
        .map(|&dt| deviation(dt))
        .fold(0.0, f64::max);
    let irregular = intervals
        .iter()
        .filter(|&&dt| deviation(dt) > policy.jitter_tolerance)
        .count();
    let longest_ns = intervals.last().copied().unwrap_or(0);

    let window = |v: &Vec<f64>| v[start..end].to_vec();
    if worst_jitter <= policy.jitter_tolerance {
        // Regular: keep the samples as they are, at the mean rate of the window.
        let sample_rate_hz = (t.len() - 1) as f64 / ((t[t.len() - 1] - t[0]) as f64 * 1e-9);
        return Ok(UniformRecord {
            t0_ns: t[0],
            window_start_s: rel_s(start),
            sample_rate_hz,
            rate_rad_s: [
                window(&series.rate_rad_s[0]),
                window(&series.rate_rad_s[1]),
                window(&series.rate_rad_s[2]),
            ],
            resampled: None,
            source: start..end,
        });
    }

    // Irregular: band-limited resampling onto the nominal (median-interval) grid.
    let [x, y, z] = &series.rate_rad_s;
    let [x, y, z] = resample(
        t,
        [&x[start..end], &y[start..end], &z[start..end]],
        period_ns,
    );
    Ok(UniformRecord {
        t0_ns: t[0],
        window_start_s: rel_s(start),
        sample_rate_hz: 1e9 / period_ns,
        rate_rad_s: [x, y, z],
        source: start..end,
        resampled: Some(format!(
            "irregular sampling ({irregular} of {} intervals deviate more than {:.1} % from the median {:.6} s; longest {:.6} s): resampled (band-limited) to {:.3} Hz",
            intervals.len(),
            policy.jitter_tolerance * 100.0,
            period_ns * 1e-9,
            longest_ns as f64 * 1e-9,
            1e9 / period_ns
        )),
    })
}

/// The intervals between successive stamps, ascending: their middle one is the nominal period.
pub(super) fn sorted_intervals(t: &[i64]) -> Vec<i64> {
    let mut intervals: Vec<i64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    intervals.sort_unstable();
    intervals
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(t_ns: &[i64]) -> RateSeries {
        let mut s = RateSeries::default();
        for (i, &t) in t_ns.iter().enumerate() {
            s.push(t, [i as f64, 2.0 * i as f64, -(i as f64)]);
        }
        s
    }

    fn regular(n: usize, period_ns: i64) -> Vec<i64> {
        (0..n as i64).map(|i| 1_000 + i * period_ns).collect()
    }

    #[test]
    fn regular_log_is_kept_sample_for_sample() {
        let s = series(&regular(100, 5_000_000));
        let r = regularize(&s, &SamplingPolicy::default()).unwrap();
        assert_eq!(r.len(), 100);
        assert!((r.sample_rate_hz - 200.0).abs() < 1e-9);
        assert_eq!(r.rate_rad_s[1][7], 14.0);
        assert!(r.resampled.is_none());
    }

    #[test]
    fn window_cuts_take_off_and_landing() {
        let s = series(&regular(1000, 10_000_000));
        let policy = SamplingPolicy {
            from_s: Some(2.0),
            to_s: Some(5.0),
            ..SamplingPolicy::default()
        };
        let r = regularize(&s, &policy).unwrap();
        assert_eq!(r.len(), 300);
        assert_eq!(r.rate_rad_s[0][0], 200.0);
        assert!((r.window_start_s - 2.0).abs() < 1e-12);
    }

    #[test]
    fn defects_are_refused_with_reasons() {
        let mut t = regular(100, 1_000_000);
        t[50] = t[49];
        assert!(matches!(
            regularize(&series(&t), &SamplingPolicy::default()),
            Err(SamplingError::NotIncreasing { index: 50, .. })
        ));
        let mut t = regular(100, 1_000_000);
        for v in &mut t[60..] {
            *v += 1_000_000_000;
        }
        let err = regularize(&series(&t), &SamplingPolicy::default()).unwrap_err();
        assert!(matches!(err, SamplingError::TimeJump { .. }), "{err}");
        assert!(err.to_string().contains("time jump of 1.001"), "{err}");
        let mut s = series(&regular(100, 1_000_000));
        s.rate_rad_s[2][33] = f64::NAN;
        let err = regularize(&s, &SamplingPolicy::default()).unwrap_err();
        assert!(
            err.to_string().contains("yaw rate is NaN at sample 33"),
            "{err}"
        );
        assert!(regularize(&series(&regular(10, 1)), &SamplingPolicy::default()).is_err());
        let far = SamplingPolicy {
            from_s: Some(50.0),
            ..SamplingPolicy::default()
        };
        assert!(matches!(
            regularize(&series(&regular(100, 1_000_000)), &far),
            Err(SamplingError::EmptyWindow { .. })
        ));
    }

    #[test]
    fn jittery_log_is_resampled_and_says_so() {
        // 4 ms nominal with ±1 ms jitter: a constant stays exact, a slow ramp close.
        let t: Vec<i64> = (0..500i64)
            .map(|i| i * 4_000_000 + if i % 3 == 1 { 1_000_000 } else { 0 })
            .collect();
        let mut s = RateSeries::default();
        for &ti in &t {
            let ts = ti as f64 * 1e-9;
            s.push(ti, [ts, 2.0 * ts, 3.0]);
        }
        let r = regularize(&s, &SamplingPolicy::default()).unwrap();
        let why = r.resampled.as_deref().unwrap();
        assert!(
            why.contains("resampled (band-limited) to 250.000 Hz"),
            "{why}"
        );
        assert!((r.sample_rate_hz - 250.0).abs() < 1e-9);
        assert_eq!(r.source, 0..500);
        assert!(r.rate_rad_s[2].iter().all(|v| (v - 3.0).abs() < 1e-12));
        // Away from the ends, where the kernel is whole.
        let n = r.len();
        for (k, v) in r.rate_rad_s[1].iter().enumerate().take(n - 8).skip(8) {
            let truth = 2.0 * k as f64 * 0.004;
            assert!((v - truth).abs() < 1e-3, "{k}: {v} vs {truth}");
        }
    }

    /// Samples at about 250 Hz with ±10 % jitter and 2 % of them dropped, of an 80 Hz sine.
    fn irregular_sine(freq_hz: f64, seconds: f64, drop_every: u64) -> RateSeries {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(80);
        let mut s = RateSeries::default();
        let mut t_ns: i64 = 0;
        let mut i = 0u64;
        while (t_ns as f64) < seconds * 1e9 {
            i += 1;
            let dt = 4_000_000 + rng.random_range(-400_000..=400_000);
            t_ns += if i.is_multiple_of(drop_every) {
                2 * dt
            } else {
                dt
            };
            let v = libm::sin(std::f64::consts::TAU * freq_hz * t_ns as f64 * 1e-9);
            s.push(t_ns, [v, 0.5 * v, 0.0]);
        }
        s
    }

    fn rms(v: &[f64]) -> f64 {
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    }

    /// Linear interpolation kept 52 % of this 80 Hz sine's power (RMS 0.509 of 0.707, −28 %);
    /// the band-limited resampler keeps its RMS within 2 % (0.705), and its measured response
    /// says so (power gain 0.99).
    #[test]
    fn an_80_hz_sine_survives_resampling_of_an_irregular_log() {
        let s = irregular_sine(80.0, 30.0, 50);
        let r = regularize(&s, &SamplingPolicy::default()).unwrap();
        assert!(r.resampled.is_some());
        assert!(
            (r.sample_rate_hz - 250.0).abs() < 1.0,
            "{}",
            r.sample_rate_hz
        );
        let got = rms(&r.rate_rad_s[0]);
        let want = std::f64::consts::FRAC_1_SQRT_2;
        assert!((got / want - 1.0).abs() < 0.02, "RMS {got} vs {want}");
        let response = resampling_response(&s, &r, 80.0).unwrap();
        assert!((response.power_gain - 1.0).abs() < 0.03, "{response:?}");
        assert!(response.error_power_ratio < 0.05, "{response:?}");
        assert!(!response.is_lossy());
        // The response measured on the timestamps is what the sine got.
        assert!(((got / want).powi(2) - response.power_gain).abs() < 0.03);
        // A regular record is not resampled: no response to report.
        let regular = series(&regular(100, 4_000_000));
        let kept = regularize(&regular, &SamplingPolicy::default()).unwrap();
        assert_eq!(resampling_response(&regular, &kept, 80.0), None);
    }

    /// Every other sample missing: content above a quarter of the rate cannot come back, and
    /// the response at the top of the band says so.
    #[test]
    fn lost_content_is_reported_as_lossy() {
        let mut s = RateSeries::default();
        let mut t_ns = 0;
        for i in 0..4000 {
            // Runs of 20 samples at 4 ms, then 20 at 8 ms (every other sample dropped).
            t_ns += if (i / 20) % 2 == 0 {
                4_000_000
            } else {
                8_000_000
            };
            let v = libm::sin(std::f64::consts::TAU * 100.0 * t_ns as f64 * 1e-9);
            s.push(t_ns, [v, v, v]);
        }
        let policy = SamplingPolicy::default();
        let r = regularize(&s, &policy).unwrap();
        let at_100 = resampling_response(&s, &r, 100.0).unwrap();
        assert!(at_100.is_lossy(), "{at_100:?}");
        assert!(at_100.gain_db() < -1.0, "{at_100:?}");
        let at_10 = resampling_response(&s, &r, 10.0).unwrap();
        assert!(!at_10.is_lossy(), "{at_10:?}");
    }
}
