//! The fit of a bench experiment ([`super::sequencer`]): inertia (Eq. 4) from the sine tests,
//! breakaway torque (Eq. 5) from the ramps, viscous and Coulomb friction by least squares on
//! the constant-rate holds, `T = c·ω + F_c·sgn(ω)`. Works on the recorded samples alone, so an
//! experiment recorded on the gimbal computer (the identifier's `identification/samples`
//! topic in an MCAP) is fitted anywhere.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

use super::sequencer::{Phase, Sample};
use super::{IdentifyError, eq4_inertia_kg_m2, eq5_static_friction_nm};

/// The joint angle has moved when it is this far from where the ramp started, rad (an 18-bit
/// encoder's step is 2.4e-5 rad).
pub const BREAKAWAY_ANGLE_RAD: f64 = 1e-5;

/// What the experiment says of one axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisFit {
    pub inertia_kg_m2: f64,
    pub static_nm: f64,
    pub coulomb_nm: f64,
    pub viscous_nm_s_per_rad: f64,
    /// The gyro's white-noise density at rest, from the PSD of the rest record over
    /// [`FitDetails::gyro_noise_band_hz`] (one-sided, as `gyro.noise_density_rad_s_sqrt_hz`).
    pub gyro_noise_density_rad_s_sqrt_hz: f64,
    pub fit: FitDetails,
}

/// How the values came about: every intermediate a reviewer needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitDetails {
    /// Mean and standard deviation of the gyro at rest, rad/s, and the standard error of
    /// that mean (a bias from a second at rest is a power-up estimate, not a calibration).
    pub gyro_bias_rad_s: f64,
    pub gyro_noise_rad_s: f64,
    pub gyro_bias_standard_error_rad_s: f64,
    /// The band the noise density is averaged over, Hz: above what a bench's slow motion
    /// reaches, below where a gyro's own anti-alias filter rolls off.
    pub gyro_noise_band_hz: [f64; 2],
    /// The torque at which each ramp moved the joint, N·m; `static_nm` is their median.
    pub breakaways_nm: Vec<f64>,
    pub sines: Vec<SineFit>,
    /// (max − min) / mean of the per-frequency inertias.
    pub inertia_spread: f64,
    pub holds: Vec<HoldFit>,
    /// RMS of the friction law's residual over the holds, N·m.
    pub friction_residual_rms_nm: f64,
    pub durations_s: Durations,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SineFit {
    pub frequency_hz: f64,
    pub torque_amplitude_nm: f64,
    pub rate_amplitude_rad_s: f64,
    pub inertia_kg_m2: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HoldFit {
    pub target_rad_s: f64,
    pub mean_rate_rad_s: f64,
    pub mean_torque_nm: f64,
}

/// Time spent in each experiment, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Durations {
    pub rest_s: f64,
    pub ramps_s: f64,
    pub sines_s: f64,
    pub holds_s: f64,
    pub coasts_s: f64,
    pub total_s: f64,
}

fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = x.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// Amplitude of the `f_hz` component of `x` (whole periods), by projection.
fn amplitude(x: &[f64], rate_hz: f64, f_hz: f64) -> f64 {
    let (mut a, mut b) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let ph = TAU * f_hz * i as f64 / rate_hz;
        a += v * ph.sin();
        b += v * ph.cos();
    }
    2.0 * a.hypot(b) / x.len() as f64
}

/// The white-noise density of the gyro at rest, (rad/s)/√Hz, and the band it is averaged over:
/// the mean of a Welch PSD (Hann, 50 % overlap, segments of a third of the record) between `fs/100` and
/// `fs/4`. A PSD, not `σ / √(fs/2)`: a real gyro's internal filter removes noise near Nyquist,
/// which the standard deviation would count as a lower density.
fn noise_density(rest_rad_s: &[f64], rate_hz: f64) -> Result<(f64, [f64; 2]), IdentifyError> {
    use crate::psd::{Detrend, Welch, WelchConfig, Window};
    let segment_len = 1usize << ((rest_rad_s.len() / 3).max(32).ilog2());
    let welch = Welch::new(WelchConfig {
        segment_len,
        overlap_len: segment_len / 2,
        window: Window::Hann,
        detrend: Detrend::Constant,
    })
    .map_err(|e| IdentifyError::Bad(format!("gyro noise at rest: {e}")))?;
    let psd = welch
        .psd(rest_rad_s, rate_hz)
        .map_err(|e| IdentifyError::Bad(format!("gyro noise at rest: {e}")))?;
    let band = [(rate_hz / 100.0).max(2.0 * psd.df_hz), rate_hz / 4.0];
    let in_band: Vec<f64> = (0..psd.density.len())
        .filter(|&k| (band[0]..=band[1]).contains(&psd.frequency_hz(k)))
        .map(|k| psd.density[k])
        .collect();
    if in_band.is_empty() {
        return Err(IdentifyError::Bad(format!(
            "gyro noise at rest: {} samples give no PSD bin in {:.1}-{:.1} Hz",
            rest_rad_s.len(),
            band[0],
            band[1]
        )));
    }
    Ok((mean(in_band.into_iter()).sqrt(), band))
}

/// Fit one axis' bench experiment, sampled at `loop_rate_hz`.
pub fn fit_bench_experiment(
    samples: &[Sample],
    loop_rate_hz: f64,
) -> Result<AxisFit, IdentifyError> {
    let dt = 1.0 / loop_rate_hz;
    let of = |pred: &dyn Fn(&Phase) -> bool| -> Vec<&Sample> {
        samples.iter().filter(|s| pred(&s.phase)).collect()
    };
    let rest: Vec<f64> = of(&|p| *p == Phase::Rest)
        .iter()
        .map(|s| s.rate_rad_s)
        .collect();
    if rest.len() < 10 {
        return Err(IdentifyError::Missing("rest"));
    }
    let bias = mean(rest.iter().copied());
    let noise = mean(rest.iter().map(|r| (r - bias).powi(2))).sqrt();
    let (noise_density, noise_band_hz) = noise_density(&rest, loop_rate_hz)?;

    // Eq. 5: the torque of the first sample at which the joint has moved.
    let ramps = samples
        .iter()
        .filter_map(|s| match s.phase {
            Phase::Ramp { index } => Some(index),
            _ => None,
        })
        .max()
        .map_or(0, |m| m + 1);
    let mut breakaways = Vec::new();
    for index in 0..ramps {
        let ramp = of(&|p| *p == Phase::Ramp { index });
        let Some(first) = ramp.first() else { continue };
        if let Some(k) = ramp
            .iter()
            .position(|s| (s.angle_rad - first.angle_rad).abs() > BREAKAWAY_ANGLE_RAD)
        {
            // The command of the period before: the joint sampled now moved under it.
            let torque = ramp[k.saturating_sub(1)].torque_nm.abs();
            breakaways.push(eq5_static_friction_nm(1.0, torque));
        }
    }
    if breakaways.is_empty() {
        return Err(IdentifyError::Missing("ramp that moved the joint"));
    }
    let mut sorted = breakaways.clone();
    sorted.sort_by(f64::total_cmp);
    let static_nm = if sorted.len() % 2 == 1 {
        sorted[sorted.len() / 2]
    } else {
        0.5 * (sorted[sorted.len() / 2 - 1] + sorted[sorted.len() / 2])
    };

    // Friction law by least squares on the holds' steady halves.
    let mut holds = Vec::new();
    let hold_keys: Vec<(usize, f64)> = {
        let mut keys: Vec<(usize, f64)> = Vec::new();
        for s in samples {
            if let Phase::Hold {
                index,
                target_rad_s,
                settling: false,
            } = s.phase
                && !keys.contains(&(index, target_rad_s))
            {
                keys.push((index, target_rad_s));
            }
        }
        keys
    };
    for (index, target) in hold_keys {
        let steady = of(&|p| {
            *p == Phase::Hold {
                index,
                target_rad_s: target,
                settling: false,
            }
        });
        holds.push(HoldFit {
            target_rad_s: target,
            mean_rate_rad_s: mean(steady.iter().map(|s| s.rate_rad_s - bias)),
            mean_torque_nm: mean(steady.iter().map(|s| s.torque_nm)),
        });
    }
    if holds.len() < 2 {
        return Err(IdentifyError::Missing("pair of rate holds"));
    }
    let (mut s_ww, mut s_ws, mut s_ss, mut s_wy, mut s_sy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for h in &holds {
        let (w, s, y) = (
            h.mean_rate_rad_s,
            h.mean_rate_rad_s.signum(),
            h.mean_torque_nm,
        );
        s_ww += w * w;
        s_ws += w * s;
        s_ss += s * s;
        s_wy += w * y;
        s_sy += s * y;
    }
    let det = s_ww * s_ss - s_ws * s_ws;
    if det.is_nan() || det.abs() <= 1e-300 {
        return Err(IdentifyError::Bad(
            "the holds do not determine the friction (one rate only?)".into(),
        ));
    }
    let viscous = (s_wy * s_ss - s_sy * s_ws) / det;
    let coulomb = (s_ww * s_sy - s_ws * s_wy) / det;
    let residual = mean(holds.iter().map(|h| {
        (h.mean_torque_nm - viscous * h.mean_rate_rad_s - coulomb * h.mean_rate_rad_s.signum())
            .powi(2)
    }))
    .sqrt();

    // Eq. 4 per frequency, the friction found above as damping (the Coulomb term's
    // fundamental, 4F_c/(π|θ̇|), acts as extra damping).
    let sine_count = samples
        .iter()
        .filter_map(|s| match s.phase {
            Phase::Sine { index, .. } => Some(index),
            _ => None,
        })
        .max()
        .map_or(0, |m| m + 1);
    let mut sines = Vec::new();
    for index in 0..sine_count {
        let steady = of(&|p| {
            *p == Phase::Sine {
                index,
                settling: false,
            }
        });
        let torque: Vec<f64> = steady.iter().map(|s| s.torque_nm).collect();
        let rate: Vec<f64> = steady.iter().map(|s| s.rate_rad_s).collect();
        // The test's frequency: the torque's, from its upward zero crossings.
        let ups: Vec<usize> = (1..torque.len())
            .filter(|&i| torque[i - 1] < 0.0 && torque[i] >= 0.0)
            .collect();
        if ups.len() < 2 {
            return Err(IdentifyError::Bad(format!(
                "sine test {index} has fewer than two periods"
            )));
        }
        let f = (ups.len() - 1) as f64 * loop_rate_hz / (ups[ups.len() - 1] - ups[0]) as f64;
        // Whole periods from the first crossing.
        let per = loop_rate_hz / f;
        let whole = (((torque.len() - ups[0]) as f64 / per).floor() * per).round() as usize;
        let span = ups[0]..ups[0] + whole;
        let t_amp = amplitude(&torque[span.clone()], loop_rate_hz, f);
        let w_amp = amplitude(&rate[span], loop_rate_hz, f);
        if w_amp.is_nan() || w_amp <= 0.0 {
            return Err(IdentifyError::Bad(format!("no rate response at {f:.2} Hz")));
        }
        let damping = viscous + 4.0 * coulomb / (PI * w_amp);
        sines.push(SineFit {
            frequency_hz: f,
            torque_amplitude_nm: t_amp,
            rate_amplitude_rad_s: w_amp,
            inertia_kg_m2: eq4_inertia_kg_m2(t_amp, w_amp, f, damping),
        });
    }
    if sines.is_empty() {
        return Err(IdentifyError::Missing("sine"));
    }
    let inertia = mean(sines.iter().map(|s| s.inertia_kg_m2));
    let (lo, hi) = sines
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.inertia_kg_m2), hi.max(s.inertia_kg_m2))
        });
    let count = |pred: &dyn Fn(&Phase) -> bool| of(pred).len() as f64 * dt;
    let durations = Durations {
        rest_s: count(&|p| *p == Phase::Rest),
        ramps_s: count(&|p| matches!(p, Phase::Ramp { .. })),
        sines_s: count(&|p| matches!(p, Phase::Sine { .. })),
        holds_s: count(&|p| matches!(p, Phase::Hold { .. })),
        coasts_s: count(&|p| *p == Phase::Coast),
        total_s: samples.len() as f64 * dt,
    };
    Ok(AxisFit {
        inertia_kg_m2: inertia,
        static_nm,
        coulomb_nm: coulomb,
        viscous_nm_s_per_rad: viscous,
        gyro_noise_density_rad_s_sqrt_hz: noise_density,
        fit: FitDetails {
            gyro_bias_rad_s: bias,
            gyro_noise_rad_s: noise,
            gyro_bias_standard_error_rad_s: noise / (rest.len() as f64).sqrt(),
            gyro_noise_band_hz: noise_band_hz,
            breakaways_nm: breakaways,
            sines,
            inertia_spread: (hi - lo) / inertia,
            holds,
            friction_residual_rms_nm: residual,
            durations_s: durations,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;
    use rand_chacha::rand_core::SeedableRng;

    /// Two seconds of white noise of density `d` at 1 kHz (the sequencer's rest), plus a
    /// bench's slow sway: the density comes back within 8 % (its standard error is 2.6 %,
    /// from 400 seeds with scipy's Welch), where `σ / √(fs/2)` would count the sway as noise.
    #[test]
    fn the_noise_density_at_rest_is_read_from_the_psd_band() {
        let (fs, d) = (1000.0, 1.4e-4);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let sigma = d * (fs / 2.0_f64).sqrt();
        for sway_rad_s in [0.0, 0.01] {
            let x: Vec<f64> = (0..2000)
                .map(|i| {
                    let t = i as f64 / fs;
                    sigma * crate::simulate::standard_normal(&mut rng)
                        + sway_rad_s * (TAU * 1.5 * t).sin()
                })
                .collect();
            let (got, band) = noise_density(&x, fs).unwrap();
            assert_eq!(band, [10.0, 250.0]);
            assert!(
                (got / d - 1.0).abs() < 0.08,
                "sway {sway_rad_s}: {got} vs {d}"
            );
            let rms = mean(x.iter().map(|v| v * v)).sqrt();
            if sway_rad_s > 0.0 {
                assert!(rms / (fs / 2.0).sqrt() > 2.0 * d, "the sway dominates σ");
            }
        }
        assert!(
            noise_density(&[0.0; 20], fs).is_err(),
            "too short for a PSD bin"
        );
    }
}
