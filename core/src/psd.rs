//! Welch power spectral density, one-sided, in (unit)²/Hz.
//!
//! Numerically the same estimator as `scipy.signal.welch(x, fs, window, nperseg, noverlap,
//! detrend, scaling="density", average="mean")`: DFT-even ("periodic") windows, segments at a
//! fixed hop with the incomplete tail dropped, density scaling `1 / (fs · Σw²)`, and every bin
//! except DC and Nyquist doubled. Following RustFFT's planner pattern, [`Welch`] plans the FFT
//! once and reuses its buffers for every segment of a call.

use std::sync::Arc;

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use rustfft::{Fft, FftPlanner, num_complex::Complex};
use serde::{Deserialize, Serialize};

/// Taper applied to each segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Window {
    /// Rectangular: no taper. With one segment over the whole record this is the periodogram,
    /// whose integral equals the record's mean square exactly (Parseval).
    Boxcar,
    Hann,
    Hamming,
    Blackman,
}

impl Window {
    /// DFT-even window of length `n` (scipy's `get_window(name, n, fftbins=True)`).
    pub fn coefficients(self, n: usize) -> Vec<f64> {
        let tau_over_n = std::f64::consts::TAU / n as f64;
        (0..n)
            .map(|i| {
                let x = tau_over_n * i as f64;
                match self {
                    Window::Boxcar => 1.0,
                    Window::Hann => 0.5 - 0.5 * x.cos(),
                    Window::Hamming => 0.54 - 0.46 * x.cos(),
                    Window::Blackman => 0.42 - 0.5 * x.cos() + 0.08 * (2.0 * x).cos(),
                }
            })
            .collect()
    }

    pub fn name(self) -> &'static str {
        match self {
            Window::Boxcar => "boxcar",
            Window::Hann => "hann",
            Window::Hamming => "hamming",
            Window::Blackman => "blackman",
        }
    }
}

/// What is removed from each segment before the window is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Detrend {
    None,
    /// Subtract the segment mean (scipy's `detrend="constant"`).
    Constant,
}

/// Segmenting and tapering of a Welch estimate, in samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WelchConfig {
    pub segment_len: usize,
    pub overlap_len: usize,
    pub window: Window,
    pub detrend: Detrend,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PsdError {
    #[error("PSD: segment length must be at least 2 samples (got {0})")]
    SegmentTooShort(usize),
    #[error("PSD: overlap of {overlap} samples must be smaller than the segment of {segment}")]
    OverlapTooLarge { overlap: usize, segment: usize },
    #[error("PSD: {samples} samples are fewer than one segment of {segment}")]
    TooFewSamples { samples: usize, segment: usize },
    #[error("PSD: sample rate must be finite and > 0 (got {0})")]
    BadSampleRate(f64),
}

/// A one-sided PSD on the uniform grid `f_k = k · df_hz`, `k = 0 ..= segment_len / 2`.
#[derive(Debug, Clone, PartialEq)]
pub struct Psd {
    /// Bin spacing, Hz (= fs / segment_len).
    pub df_hz: f64,
    /// Density per bin, (unit)²/Hz.
    pub density: Vec<f64>,
    /// Number of averaged segments.
    pub segments: usize,
    /// True when the last bin is the Nyquist bin (even segment length).
    pub has_nyquist_bin: bool,
}

impl Psd {
    pub fn frequency_hz(&self, k: usize) -> f64 {
        k as f64 * self.df_hz
    }

    pub fn frequencies_hz(&self) -> Vec<f64> {
        (0..self.density.len())
            .map(|k| self.frequency_hz(k))
            .collect()
    }

    /// Σ P_k · df: the mean square the estimate accounts for.
    pub fn total_power(&self) -> f64 {
        self.density.iter().sum::<f64>() * self.df_hz
    }

    /// Integral of the density over `[lo_hz, hi_hz]`.
    ///
    /// Bin k stands for the interval `[f_k - df/2, f_k + df/2]` clipped to `[0, fs/2]`, its mass
    /// `P_k · df` spread evenly over that clipped interval. So the DC and Nyquist bins keep their
    /// whole mass, and integrals over adjacent bands that tile `[0, fs/2]` sum exactly to
    /// [`Psd::total_power`] — the paper's band powers then add up to the signal power.
    pub fn integrate(&self, lo_hz: f64, hi_hz: f64) -> f64 {
        let n = self.density.len();
        if n == 0 || hi_hz <= lo_hz {
            return 0.0;
        }
        let half = self.df_hz / 2.0;
        let top = (n - 1) as f64 * self.df_hz + if self.has_nyquist_bin { 0.0 } else { half };
        let first = ((lo_hz / self.df_hz - 0.5).floor().max(0.0)) as usize;
        let mut sum = 0.0;
        for k in first..n {
            let f = self.frequency_hz(k);
            let a = (f - half).max(0.0);
            let b = (f + half).min(top);
            if a >= hi_hz {
                break;
            }
            let overlap = b.min(hi_hz) - a.max(lo_hz);
            if overlap > 0.0 && b > a {
                sum += self.density[k] * self.df_hz * overlap / (b - a);
            }
        }
        sum
    }
}

/// A planned Welch estimator: FFT plan, window and scratch are built once.
///
/// Two real segments go through one complex FFT (one as the real part, one as the imaginary
/// part). Only the sum of their power spectra is needed, and that is
/// `(|Z_k|² + |Z_{N-k}|²) / 2` of the packed transform: no unpacking, and about 20 % less work
/// than two real FFTs.
pub struct Welch {
    config: WelchConfig,
    window: Vec<f64>,
    window_power: f64,
    fft: Arc<dyn Fft<f64>>,
}

/// Segments per unit of work (even, so pairs never straddle two units). Fixed rather than
/// derived from the core count, so that the summation order, and hence every bit of the
/// result, is the same on every machine.
const SEGMENTS_PER_CHUNK: usize = 8;

impl Welch {
    pub fn new(config: WelchConfig) -> Result<Self, PsdError> {
        if config.segment_len < 2 {
            return Err(PsdError::SegmentTooShort(config.segment_len));
        }
        if config.overlap_len >= config.segment_len {
            return Err(PsdError::OverlapTooLarge {
                overlap: config.overlap_len,
                segment: config.segment_len,
            });
        }
        let window = config.window.coefficients(config.segment_len);
        let window_power = window.iter().map(|w| w * w).sum();
        let fft = FftPlanner::<f64>::new().plan_fft_forward(config.segment_len);
        Ok(Welch {
            config,
            window,
            window_power,
            fft,
        })
    }

    pub fn config(&self) -> &WelchConfig {
        &self.config
    }

    /// Number of full segments that fit in `n` samples.
    pub fn segment_count(&self, n: usize) -> usize {
        let step = self.config.segment_len - self.config.overlap_len;
        if n < self.config.segment_len {
            0
        } else {
            (n - self.config.overlap_len) / step
        }
    }

    /// Estimate the PSD of `x` sampled at `sample_rate_hz`.
    pub fn psd(&self, x: &[f64], sample_rate_hz: f64) -> Result<Psd, PsdError> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(PsdError::BadSampleRate(sample_rate_hz));
        }
        let segments = self.segment_count(x.len());
        if segments == 0 {
            return Err(PsdError::TooFewSamples {
                samples: x.len(),
                segment: self.config.segment_len,
            });
        }
        let chunks: Vec<(usize, usize)> = (0..segments)
            .step_by(SEGMENTS_PER_CHUNK)
            .map(|s| (s, (s + SEGMENTS_PER_CHUNK).min(segments)))
            .collect();
        let threads = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .min(chunks.len());
        let partials: Vec<Vec<f64>> = if threads <= 1 {
            let mut work = self.workspace();
            chunks
                .iter()
                .map(|&(a, b)| self.sum_segments(x, a, b, &mut work))
                .collect()
        } else {
            // Threads take chunks from a shared counter (no thread idles while another has two
            // chunks left); each result lands in its chunk's slot, and the sum below runs in
            // chunk order whatever the thread count.
            let next = AtomicUsize::new(0);
            let slots: Mutex<Vec<Vec<f64>>> = Mutex::new(vec![Vec::new(); chunks.len()]);
            std::thread::scope(|scope| {
                for _ in 0..threads {
                    scope.spawn(|| {
                        let mut work = self.workspace();
                        loop {
                            let i = next.fetch_add(1, Ordering::Relaxed);
                            let Some(&(a, b)) = chunks.get(i) else { break };
                            let partial = self.sum_segments(x, a, b, &mut work);
                            if let Ok(mut slots) = slots.lock() {
                                slots[i] = partial;
                            }
                        }
                    });
                }
            });
            slots.into_inner().unwrap_or_default()
        };
        let bins = self.config.segment_len / 2 + 1;
        let mut density = vec![0.0; bins];
        for partial in &partials {
            for (d, p) in density.iter_mut().zip(partial) {
                *d += p;
            }
        }
        let has_nyquist_bin = self.config.segment_len.is_multiple_of(2);
        let scale = 1.0 / (sample_rate_hz * self.window_power * segments as f64);
        let last_doubled = if has_nyquist_bin { bins - 1 } else { bins };
        for (k, d) in density.iter_mut().enumerate() {
            let one_sided = if k == 0 || k >= last_doubled {
                1.0
            } else {
                2.0
            };
            *d *= scale * one_sided;
        }
        Ok(Psd {
            df_hz: sample_rate_hz / self.config.segment_len as f64,
            density,
            segments,
            has_nyquist_bin,
        })
    }

    fn workspace(&self) -> Workspace {
        Workspace {
            buffer: vec![Complex::new(0.0, 0.0); self.config.segment_len],
            scratch: vec![Complex::new(0.0, 0.0); self.fft.get_inplace_scratch_len()],
        }
    }

    fn segment<'a>(&self, x: &'a [f64], s: usize) -> (&'a [f64], f64) {
        let n = self.config.segment_len;
        let step = n - self.config.overlap_len;
        let segment = &x[s * step..s * step + n];
        let offset = match self.config.detrend {
            Detrend::None => 0.0,
            Detrend::Constant => sum(segment) / n as f64,
        };
        (segment, offset)
    }

    /// Σ |FFT(w · segment)|² over segments `first..last`, bins `0..=N/2`, unscaled.
    fn sum_segments(&self, x: &[f64], first: usize, last: usize, work: &mut Workspace) -> Vec<f64> {
        let n = self.config.segment_len;
        let mut acc = vec![0.0; n / 2 + 1];
        for s in (first..last).step_by(2) {
            let (a, off_a) = self.segment(x, s);
            if s + 1 < last {
                let (b, off_b) = self.segment(x, s + 1);
                for (((z, &va), &vb), &w) in work.buffer.iter_mut().zip(a).zip(b).zip(&self.window)
                {
                    *z = Complex::new((va - off_a) * w, (vb - off_b) * w);
                }
            } else {
                for ((z, &va), &w) in work.buffer.iter_mut().zip(a).zip(&self.window) {
                    *z = Complex::new((va - off_a) * w, 0.0);
                }
            }
            self.fft
                .process_with_scratch(&mut work.buffer, &mut work.scratch);
            // |A_k|² + |B_k|² = (|Z_k|² + |Z_{N-k}|²) / 2, and |Z_0|² at DC.
            let z = &work.buffer;
            acc[0] += z[0].norm_sqr();
            for (k, a) in acc.iter_mut().enumerate().skip(1) {
                *a += 0.5 * (z[k].norm_sqr() + z[n - k].norm_sqr());
            }
        }
        acc
    }
}

/// Sum with eight independent accumulators: the loop vectorizes instead of waiting on one
/// add chain (a plain `iter().sum()` costs a tenth of an FFT at these sizes).
fn sum(x: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let mut chunks = x.chunks_exact(8);
    for c in &mut chunks {
        for (a, v) in acc.iter_mut().zip(c) {
            *a += v;
        }
    }
    let tail: f64 = chunks.remainder().iter().sum();
    acc.iter().sum::<f64>() + tail
}

struct Workspace {
    buffer: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(n: usize, overlap: usize, window: Window) -> WelchConfig {
        WelchConfig {
            segment_len: n,
            overlap_len: overlap,
            window,
            detrend: Detrend::None,
        }
    }

    #[test]
    fn periodogram_integral_equals_mean_square() {
        let x: Vec<f64> = (0..1001)
            .map(|i| (i as f64 * 0.37).sin() * 2.0 + 0.3 + (i as f64 * 1.9).cos())
            .collect();
        let mean_square = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
        for n in [1001usize, 1000] {
            let psd = Welch::new(config(n, 0, Window::Boxcar))
                .unwrap()
                .psd(&x[..n], 50.0)
                .unwrap();
            let ms = x[..n].iter().map(|v| v * v).sum::<f64>() / n as f64;
            assert!((psd.total_power() - ms).abs() < 1e-12 * ms, "n={n}");
            // Integrating over [0, fs/2] in two pieces loses nothing, even at DC and Nyquist.
            let split = psd.integrate(0.0, 7.3) + psd.integrate(7.3, 25.0);
            assert!((split - ms).abs() < 1e-12 * ms, "n={n}: {split} vs {ms}");
        }
        assert!(mean_square > 0.0);
    }

    #[test]
    fn sine_power_lands_at_its_frequency() {
        let fs = 100.0;
        let x: Vec<f64> = (0..10_000)
            .map(|i| 3.0 * (std::f64::consts::TAU * 12.5 * i as f64 / fs).sin())
            .collect();
        let psd = Welch::new(config(1000, 500, Window::Hann))
            .unwrap()
            .psd(&x, fs)
            .unwrap();
        // A sine of peak 3 carries 4.5 units² of mean square, all within a few bins of 12.5 Hz.
        let near = psd.integrate(12.0, 13.0);
        assert!((near - 4.5).abs() < 1e-9, "{near}");
        assert_eq!(psd.segments, 19);
    }

    #[test]
    fn result_is_independent_of_chunking_and_threads() {
        let x: Vec<f64> = (0..200_000)
            .map(|i| ((i * 7919) % 1013) as f64 - 500.0)
            .collect();
        let welch = Welch::new(config(256, 128, Window::Hann)).unwrap();
        let a = welch.psd(&x, 1.0).unwrap();
        let mut work = welch.workspace();
        let serial = welch.sum_segments(&x, 0, welch.segment_count(x.len()), &mut work);
        let scale = 1.0 / (welch.window_power * a.segments as f64);
        let last = a.density.len() - 1;
        for (d, sv) in a.density[1..last].iter().zip(&serial[1..last]) {
            let rel = (d - 2.0 * sv * scale).abs() / d;
            assert!(rel < 1e-12);
        }
        assert_eq!(a, welch.psd(&x, 1.0).unwrap());
    }

    #[test]
    fn bad_configs_are_refused() {
        assert!(Welch::new(config(1, 0, Window::Hann)).is_err());
        assert!(Welch::new(config(8, 8, Window::Hann)).is_err());
        let w = Welch::new(config(8, 4, Window::Hann)).unwrap();
        assert!(w.psd(&[1.0; 7], 1.0).is_err());
        assert!(w.psd(&[1.0; 8], f64::NAN).is_err());
    }
}
