//! Band-limited resampling onto a uniform grid (Lanczos, 16 taps), and what it does to a tone
//! on a record's own timestamps.

use super::{UniformRecord, sorted_intervals};
use crate::series::RateSeries;

/// Half-width of the resampling kernel in samples: Lanczos a = 8, 16 taps. Its power gain stays
/// within ±3 % up to 0.4 of the sample rate on a PX4 log (1.0 at 60 Hz, 1.03 at 100 Hz at
/// 250 Hz), where linear interpolation keeps 70 % at 60 Hz and 42 % at 100 Hz.
const LANCZOS_A: usize = 8;

/// The Lanczos kernel sinc(z)·sinc(z/a), `libm`'s sine so every machine gets the same bits.
pub(super) fn lanczos(z: f64) -> f64 {
    let a = LANCZOS_A as f64;
    if z == 0.0 {
        return 1.0;
    }
    if z.abs() >= a {
        return 0.0;
    }
    let pz = std::f64::consts::PI * z;
    a * libm::sin(pz) * libm::sin(pz / a) / (pz * pz)
}

/// Resamples channels sampled at (increasing) times `t` onto `t[0] + k·period_ns`, k = 0 ..
/// while within `t`.
///
/// A band-limited kernel assumes samples about a period apart, so intervals of about m ≥ 2
/// periods (logger dropouts) are first filled with m − 1 points: a lone missing sample by the
/// cubic through its four neighbours, longer gaps linearly (a cubic would overshoot there). The
/// filled sequence is then resampled by the normalized Lanczos sum. What is lost in a gap is
/// lost: [`resampling_response`] measures it.
pub(super) fn resample<const N: usize>(
    t: &[i64],
    channels: [&[f64]; N],
    period_ns: f64,
) -> [Vec<f64>; N] {
    let origin = t[0];
    let rel = |i: usize| (t[i] - origin) as f64;
    // 1. Fill the gaps.
    let mut ft: Vec<f64> = Vec::with_capacity(t.len());
    let mut fv: [Vec<f64>; N] = std::array::from_fn(|_| Vec::with_capacity(t.len()));
    for i in 0..t.len() {
        if i > 0 {
            let (ta, tb) = (rel(i - 1), rel(i));
            let m = ((tb - ta) / period_ns).round() as usize;
            for k in 1..m {
                let tk = ta + (tb - ta) * k as f64 / m as f64;
                ft.push(tk);
                for (dst, src) in fv.iter_mut().zip(&channels) {
                    dst.push(if m == 2 {
                        cubic_through_neighbours(t, src, i - 1, origin, tk)
                    } else {
                        src[i - 1] + (src[i] - src[i - 1]) * k as f64 / m as f64
                    });
                }
            }
        }
        ft.push(rel(i));
        for (dst, src) in fv.iter_mut().zip(&channels) {
            dst.push(src[i]);
        }
    }
    // 2. The normalized Lanczos sum at each grid time.
    let span = rel(t.len() - 1);
    let count = (span / period_ns).floor() as usize + 1;
    let mut out: [Vec<f64>; N] = std::array::from_fn(|_| Vec::with_capacity(count));
    let mut j = 0; // the last filled sample at or before the grid time
    let mut weights = [0.0; 2 * LANCZOS_A];
    for k in 0..count {
        let tk = k as f64 * period_ns;
        while j + 1 < ft.len() && ft[j + 1] <= tk {
            j += 1;
        }
        let lo = (j + 1).saturating_sub(LANCZOS_A);
        let hi = (j + LANCZOS_A + 1).min(ft.len());
        let mut sum = 0.0;
        for (w, i) in weights.iter_mut().zip(lo..hi) {
            *w = lanczos((tk - ft[i]) / period_ns);
            sum += *w;
        }
        for (dst, src) in out.iter_mut().zip(&fv) {
            let value = if sum.abs() > 0.5 {
                weights
                    .iter()
                    .zip(&src[lo..hi])
                    .map(|(w, v)| w * v)
                    .sum::<f64>()
                    / sum
            } else {
                // Far from uniform here: the kernel's weights mean nothing, take the line.
                let b = (j + 1).min(ft.len() - 1);
                let u = if b > j {
                    ((tk - ft[j]) / (ft[b] - ft[j])).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                src[j] + u * (src[b] - src[j])
            };
            dst.push(value);
        }
    }
    out
}

/// The cubic through the samples around the interval `a`..`a + 1` (fewer at the ends), at `tk`
/// (ns after `origin`).
pub(super) fn cubic_through_neighbours(
    t: &[i64],
    v: &[f64],
    a: usize,
    origin: i64,
    tk: f64,
) -> f64 {
    let lo = a.saturating_sub(1);
    let hi = (a + 2).min(t.len() - 1);
    let rel = |i: usize| (t[i] - origin) as f64;
    (lo..=hi)
        .map(|i| {
            let w: f64 = (lo..=hi)
                .filter(|&m| m != i)
                .map(|m| (tk - rel(m)) / (rel(i) - rel(m)))
                .product();
            w * v[i]
        })
        .sum()
}

/// What resampling an irregular record does to a sine at one frequency, measured by running
/// the same resampler over a unit complex exponential at the record's own timestamps.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ResampleResponse {
    pub frequency_hz: f64,
    /// Power of the resampled sine over its true power (1: kept; below: attenuated).
    pub power_gain: f64,
    /// Power of the difference from the true sine over its power: attenuation, phase and
    /// timing errors and what a gap loses, together.
    pub error_power_ratio: f64,
}

impl ResampleResponse {
    /// Power kept or added beyond ±10 % (what a band power sees, ±0.4 dB), or an error above a
    /// quarter of the power: the record's content at that frequency is not what the flight
    /// had, and the user must be told. (Stamps jittering by ±10 % leave an error of about 10 %
    /// at 0.4 of the rate, spread as noise over the spectrum, with the power within 5 %.)
    pub fn is_lossy(&self) -> bool {
        !(0.9..=1.1).contains(&self.power_gain) || self.error_power_ratio > 0.25
    }

    /// Amplitude change in dB (negative: attenuated).
    pub fn gain_db(&self) -> f64 {
        10.0 * self.power_gain.log10()
    }
}

/// How the resampling of `record` (made from `series` by [`regularize`]) treats a sine at
/// `frequency_hz`; `None` when the record was not resampled.
pub fn resampling_response(
    series: &RateSeries,
    record: &UniformRecord,
    frequency_hz: f64,
) -> Option<ResampleResponse> {
    record.resampled.as_ref()?;
    let t = series.t_ns.get(record.source.clone())?;
    if t.len() < 2 {
        return None;
    }
    let intervals = sorted_intervals(t);
    let period_ns = intervals[intervals.len() / 2] as f64;
    let omega = std::f64::consts::TAU * frequency_hz * 1e-9; // rad per ns
    let phase = |t_ns: f64| omega * t_ns;
    let re: Vec<f64> = t
        .iter()
        .map(|&ti| libm::cos(phase((ti - t[0]) as f64)))
        .collect();
    let im: Vec<f64> = t
        .iter()
        .map(|&ti| libm::sin(phase((ti - t[0]) as f64)))
        .collect();
    let [yr, yi] = resample(t, [&re, &im], period_ns);
    let (mut power, mut error) = (0.0, 0.0);
    for (k, (a, b)) in yr.iter().zip(&yi).enumerate() {
        let tk = k as f64 * period_ns;
        power += a * a + b * b;
        error += (a - libm::cos(phase(tk))).powi(2) + (b - libm::sin(phase(tk))).powi(2);
    }
    let n = yr.len() as f64;
    Some(ResampleResponse {
        frequency_hz,
        power_gain: power / n,
        error_power_ratio: error / n,
    })
}
