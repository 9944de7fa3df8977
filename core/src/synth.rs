//! Standardized disturbance signals from band powers (paper Eq. 3 and a broadband variant).
//!
//! Every random choice comes from ChaCha8 seeded by the user's seed, one stream per axis, and
//! sines are evaluated with `libm` (a portable pure-Rust libm), so the same seed produces the
//! same bits on every machine.

use std::f64::consts::TAU;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::Rng;
use realfft::{RealFftPlanner, num_complex::Complex};
use serde::{Deserialize, Serialize};

use crate::profile::BandPower;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SynthMethod {
    /// Eq. 3: one sine per band at its representative frequency, peak amplitude from Eq. 2,
    /// random phase in [0, 2π). Its spectrum is one line per band.
    #[default]
    Sines,
    /// Random-phase multi-line: many equal lines inside each band carrying the band's power,
    /// built by one inverse FFT. Its PSD follows the profile's steps, like a vibration
    /// controller's random test.
    RandomPhase,
}

impl SynthMethod {
    pub fn name(self) -> &'static str {
        match self {
            SynthMethod::Sines => "sines",
            SynthMethod::RandomPhase => "random-phase",
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthError {
    #[error("synthesis: duration must be finite and > 0 s (got {0})")]
    BadDuration(f64),
    #[error("synthesis: rate must be finite and > 0 Hz (got {0})")]
    BadRate(f64),
    #[error("synthesis: {0} samples is more than the 2^31 allowed")]
    TooLong(f64),
}

/// A synthesized axis and what had to be left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Synthesized {
    pub samples: Vec<f64>,
    /// Mean square of the profile bands that lie at or above the output's Nyquist frequency and
    /// so could not be synthesized, (rad/s)².
    pub dropped_power: f64,
}

/// Minimum number of spectral lines in the narrowest band for [`SynthMethod::RandomPhase`];
/// the inverse FFT is made long enough to provide them, then cut to the requested length.
pub const MIN_LINES_PER_BAND: f64 = 8.0;

/// Uniform in [0, 1) from the top 53 bits of one draw: explicit, so that it cannot change with
/// the `rand` crate's float conversion.
pub(crate) fn unit_interval(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Phase uniform in [0, 2π).
fn random_phase(rng: &mut ChaCha8Rng) -> f64 {
    unit_interval(rng) * TAU
}

fn sample_count(duration_s: f64, rate_hz: f64) -> Result<usize, SynthError> {
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(SynthError::BadDuration(duration_s));
    }
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(SynthError::BadRate(rate_hz));
    }
    let n = (duration_s * rate_hz).round();
    if n > (1u64 << 31) as f64 {
        return Err(SynthError::TooLong(n));
    }
    Ok(n.max(1.0) as usize)
}

/// Synthesize one axis from its bands. `stream` separates the axes' random streams (use the
/// axis index) so that roll, pitch and yaw get independent phases from one seed.
pub fn synthesize(
    bands: &[BandPower],
    duration_s: f64,
    rate_hz: f64,
    seed: u64,
    stream: u64,
    method: SynthMethod,
) -> Result<Synthesized, SynthError> {
    let n = sample_count(duration_s, rate_hz)?;
    let mut rng = crate::streams::rng(seed, stream);
    Ok(match method {
        SynthMethod::Sines => sum_of_sines(bands, n, rate_hz, &mut rng),
        SynthMethod::RandomPhase => random_phase_lines(bands, n, rate_hz, &mut rng),
    })
}

/// Eq. 3: `S(t) = Σ A_n sin(2π f_n t + c_n)`.
fn sum_of_sines(bands: &[BandPower], n: usize, rate_hz: f64, rng: &mut ChaCha8Rng) -> Synthesized {
    let mut stream = SineStream::with_rng(bands, rate_hz, rng);
    let mut samples = Vec::with_capacity(n.next_multiple_of(ANCHOR_BLOCK));
    while samples.len() < n {
        stream.append_block(&mut samples);
    }
    samples.truncate(n);
    Synthesized {
        samples,
        dropped_power: stream.dropped_power(),
    }
}

/// Eq. 3 as an endless stream, block after block: what a live disturbance source publishes.
/// Its samples are bit for bit those of [`synthesize`] with [`SynthMethod::Sines`] and the same
/// seed, stream and rate, however long it runs.
#[derive(Debug, Clone)]
pub struct SineStream {
    /// (radians per sample, peak amplitude, phase) of every band below Nyquist, in band order.
    sines: Vec<(f64, f64, f64)>,
    dropped_power: f64,
    next_block: usize,
}

impl SineStream {
    /// The stream of one axis; `stream` as in [`synthesize`].
    pub fn new(
        bands: &[BandPower],
        rate_hz: f64,
        seed: u64,
        stream: u64,
    ) -> Result<Self, SynthError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(SynthError::BadRate(rate_hz));
        }
        Ok(Self::with_rng(
            bands,
            rate_hz,
            &mut crate::streams::rng(seed, stream),
        ))
    }

    fn with_rng(bands: &[BandPower], rate_hz: f64, rng: &mut ChaCha8Rng) -> Self {
        let nyquist = rate_hz / 2.0;
        let mut dropped_power = 0.0;
        let mut sines = Vec::with_capacity(bands.len());
        for band in bands {
            // Draw the phase even for dropped bands so that the phases of the other bands do
            // not depend on the output rate.
            let phase = random_phase(rng);
            if band.representative_hz >= nyquist {
                dropped_power += band.mean_square();
                continue;
            }
            sines.push((
                TAU * band.representative_hz / rate_hz,
                band.amplitude_peak_rad_s,
                phase,
            ));
        }
        Self {
            sines,
            dropped_power,
            next_block: 0,
        }
    }

    /// Mean square of the bands at or above Nyquist, left out, (rad/s)².
    pub fn dropped_power(&self) -> f64 {
        self.dropped_power
    }

    /// Samples per block.
    pub const BLOCK_LEN: usize = ANCHOR_BLOCK;

    /// Append the next [`Self::BLOCK_LEN`] samples to `out`.
    pub fn append_block(&mut self, out: &mut Vec<f64>) {
        let start = out.len();
        out.resize(start + ANCHOR_BLOCK, 0.0);
        let first_sample = self.next_block * ANCHOR_BLOCK;
        for group in self.sines.chunks(SINES_PER_PASS) {
            add_sines(&mut out[start..], first_sample, group);
        }
        self.next_block += 1;
    }
}

/// Samples between exact re-evaluations of each sine.
const ANCHOR_BLOCK: usize = 1024;

/// Sines advanced together in one pass over the samples: their rotations are independent, so
/// the CPU overlaps them instead of waiting on one sine's recurrence per sample.
const SINES_PER_PASS: usize = 4;

/// Add up to [`SINES_PER_PASS`] sines to one block of samples starting at sample index
/// `first_sample`, each sample receiving them in the order given (so the sum's rounding is
/// that of adding the bands one by one).
fn add_sines(block: &mut [f64], first_sample: usize, group: &[(f64, f64, f64)]) {
    const K: usize = SINES_PER_PASS;
    // Slots past the group keep zero amplitude: they add exactly zero.
    let (mut w, mut a, mut phase) = ([0.0; K], [0.0; K], [0.0; K]);
    for (i, &(wi, ai, pi)) in group.iter().enumerate() {
        (w[i], a[i], phase[i]) = (wi, ai, pi);
    }
    // Each sine advances by a fixed rotation per sample: a complex multiply instead of a libm
    // call, anchored on exact libm values at the block start so rounding cannot build up
    // (plain IEEE arithmetic: the same bits on every machine).
    let step_sin = w.map(libm::sin);
    let step_cos = w.map(libm::cos);
    let start = first_sample as f64;
    let phase0: [f64; K] = std::array::from_fn(|i| w[i] * start + phase[i]);
    let mut s = phase0.map(libm::sin);
    let mut c = phase0.map(libm::cos);
    for out in block {
        let terms: [f64; K] = std::array::from_fn(|i| a[i] * s[i]);
        let mut sum = *out;
        for term in terms {
            sum += term;
        }
        *out = sum;
        // Whole-array updates, which the compiler turns into SIMD.
        let next_s: [f64; K] = std::array::from_fn(|i| s[i] * step_cos[i] + c[i] * step_sin[i]);
        c = std::array::from_fn(|i| c[i] * step_cos[i] - s[i] * step_sin[i]);
        s = next_s;
    }
}

/// Equal-amplitude lines on the FFT grid inside each band, random phases, one inverse FFT.
fn random_phase_lines(
    bands: &[BandPower],
    n: usize,
    rate_hz: f64,
    rng: &mut ChaCha8Rng,
) -> Synthesized {
    let narrowest = bands
        .iter()
        .map(|b| b.bandwidth_hz)
        .fold(f64::INFINITY, f64::min);
    let needed = if narrowest.is_finite() {
        (MIN_LINES_PER_BAND * rate_hz / narrowest).ceil() as usize
    } else {
        0
    };
    // Even length keeps the grid symmetric; the Nyquist bin is never used for a line.
    let len = n.max(needed).max(2).next_multiple_of(2);
    let df = rate_hz / len as f64;
    let mut spectrum = vec![Complex::new(0.0, 0.0); len / 2 + 1];
    let mut dropped_power = 0.0;
    for band in bands {
        // Lines k with lower < f_k <= selected (the first band starts above DC) and f_k < fs/2.
        let first = ((band.lower_hz / df).floor() as usize + 1).max(1);
        let last = ((band.selected_hz / df).floor() as usize).min(len / 2 - 1);
        let power = band.mean_square();
        if last < first || band.lower_hz >= rate_hz / 2.0 {
            dropped_power += power;
            continue;
        }
        let covered = (band.selected_hz.min(rate_hz / 2.0) - band.lower_hz).max(0.0);
        // Part of a band straddling Nyquist is lost in proportion to its width.
        let kept = power * (covered / band.bandwidth_hz).min(1.0);
        dropped_power += power - kept;
        let lines = (last - first + 1) as f64;
        // x[i] = Σ a cos(2π k i / len + φ) needs X_k = a/2 · e^{iφ} in the unnormalized inverse.
        let half_amplitude = (2.0 * kept / lines).sqrt() / 2.0;
        for bin in &mut spectrum[first..=last] {
            let phi = random_phase(rng);
            *bin = Complex::from_polar(half_amplitude, phi);
        }
    }
    let inverse = RealFftPlanner::<f64>::new().plan_fft_inverse(len);
    let mut out = inverse.make_output_vec();
    if inverse.process(&mut spectrum, &mut out).is_err() {
        unreachable!("DC and Nyquist bins are left at zero and buffers come from the plan");
    }
    out.truncate(n);
    Synthesized {
        samples: out,
        dropped_power,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bands::peak_amplitude;

    fn band(lower_hz: f64, selected_hz: f64, averaged_power: f64) -> BandPower {
        BandPower::new(lower_hz, selected_hz, averaged_power)
    }

    #[test]
    fn eq3_single_band_matches_hand_computation() {
        let bands = [band(0.0, 2.0, 0.25)];
        let s = synthesize(&bands, 1.0, 100.0, 7, 0, SynthMethod::Sines).unwrap();
        let a = peak_amplitude(0.25, 2.0);
        assert!((a - 1.0).abs() < 1e-15);
        let phase = random_phase(&mut crate::streams::rng(7, 0));
        for (i, v) in s.samples.iter().enumerate() {
            let t = i as f64 / 100.0;
            let expect = a * (TAU * 1.0 * t + phase).sin();
            assert!((v - expect).abs() < 1e-12, "{i}");
        }
    }

    #[test]
    fn same_seed_same_bits_other_seed_other_signal() {
        let bands = [
            band(0.0, 0.1, 0.01),
            band(0.1, 5.0, 1e-3),
            band(5.0, 40.0, 1e-4),
        ];
        for method in [SynthMethod::Sines, SynthMethod::RandomPhase] {
            let a = synthesize(&bands, 20.0, 200.0, 42, 1, method).unwrap();
            let b = synthesize(&bands, 20.0, 200.0, 42, 1, method).unwrap();
            let c = synthesize(&bands, 20.0, 200.0, 43, 1, method).unwrap();
            let d = synthesize(&bands, 20.0, 200.0, 42, 2, method).unwrap();
            assert_eq!(a.samples, b.samples);
            assert_ne!(a.samples, c.samples);
            assert_ne!(a.samples, d.samples);
        }
    }

    #[test]
    fn the_sine_stream_gives_the_bits_of_the_batch_synthesis() {
        // Nine bands (three groups, the last one partial), one above Nyquist, and a length
        // that is not a whole number of blocks.
        let bands: Vec<_> = (0..9)
            .map(|i| {
                band(
                    i as f64 * 10.0,
                    i as f64 * 10.0 + 5.0,
                    1e-3 / (i + 1) as f64,
                )
            })
            .collect();
        let batch = synthesize(&bands, 20.3, 160.0, 9, 2, SynthMethod::Sines).unwrap();
        let mut stream = SineStream::new(&bands, 160.0, 9, 2).unwrap();
        let mut streamed = Vec::new();
        while streamed.len() < batch.samples.len() {
            stream.append_block(&mut streamed);
        }
        assert_eq!(streamed[..batch.samples.len()], batch.samples[..]);
        assert_eq!(stream.dropped_power(), batch.dropped_power);
        assert!(batch.dropped_power > 0.0);
    }

    #[test]
    fn random_phase_carries_exactly_the_band_power_over_its_period() {
        let bands = [band(0.0, 1.0, 0.5), band(1.0, 10.0, 0.02)];
        // 100 s at 100 Hz: the inverse FFT has exactly the requested length, so the signal is
        // periodic and its mean square is the sum of the line powers.
        let s = synthesize(&bands, 100.0, 100.0, 1, 0, SynthMethod::RandomPhase).unwrap();
        let ms = crate::stats::mean_square(&s.samples);
        assert!((ms - (0.5 + 0.18)).abs() < 1e-12, "{ms}");
        assert_eq!(s.dropped_power, 0.0);
    }

    #[test]
    fn bands_above_nyquist_are_dropped_and_counted() {
        let bands = [band(0.0, 10.0, 0.1), band(10.0, 60.0, 0.01)];
        let s = synthesize(&bands, 10.0, 50.0, 1, 0, SynthMethod::Sines).unwrap();
        assert!((s.dropped_power - 0.5).abs() < 1e-12);
        let r = synthesize(&bands, 10.0, 50.0, 1, 0, SynthMethod::RandomPhase).unwrap();
        assert!(
            r.dropped_power > 0.3 && r.dropped_power < 0.5,
            "{}",
            r.dropped_power
        );
        assert!(synthesize(&bands, 0.0, 50.0, 1, 0, SynthMethod::Sines).is_err());
        assert!(synthesize(&bands, 1.0, f64::NAN, 1, 0, SynthMethod::Sines).is_err());
    }
}
