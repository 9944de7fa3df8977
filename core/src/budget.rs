//! The LOS error budget: where a run's pointing error comes from, per source and per band of
//! the disturbance profile (issue 14, item 4).
//!
//! **Sources**, each from a time-domain run of the config with that source alone switched on
//! (the nonlinear friction has no frequency response to add up):
//! - `gyro_noise`: the payload gyro's noise and bias, on a base at rest, friction linear;
//! - `viscous_coupling`: the drone's rate dragging the payload through the viscous friction,
//!   ideal sensors;
//! - `coulomb_friction`: the same through the Coulomb (and breakaway) friction, the viscous off;
//! - `kinematic_coupling` (3-D only): the drone's rotation about axes the gimbal does not turn
//!   on (roll into the cross-elevation axis at a tilt angle, ...) reaching the LOS without any
//!   friction, ideal sensors. It is in every run on a moving base, so the two friction sources
//!   are what each adds to it (the difference of the squares);
//! - `ins_tracker_noise` (with a pointing loop): the INS attitude noise and drift and the
//!   tracker's noise, on a base at rest;
//! - `delay`: what the loop's computation delay adds, the full run's square less the square of
//!   the same loop without the delay. The four above are run without it, so that the squares of
//!   all five add up to the full run's square as far as the sources are independent and the
//!   friction linear in them: [`AxisBudget::closure`] says how far they do.
//!
//! A friction feedforward's model of a friction switched off is switched off with it (it would
//! otherwise push against a friction that is not there).
//!
//! The linear sources also have their figure **from the frequency response** (the discrete loop
//! of [`LoopModel`]: gyro noise through `θ/n = −I·R/(1 + P)`, INS noise through `P/(1 + P)`,
//! with `R` the closed rate loop from command to rate, `I` the angle's integrator and `P` the
//! pointing loop), beside the time-domain one as a check of both.
//!
//! **Bands**: the full run's LOS error (as its figure measures it: about zero with a pointing
//! loop, high-passed without) split by an exact periodogram (Parseval: the bands' squares add up
//! to the figure's square) into the bands of the disturbance profile of the axis' base axis, with
//! what lies below the first and above the last.
//!
//! **The noise-limited optimum** ([`bandwidth_sweep`]): the rate loops scaled in frequency (the
//! gain and every corner by one factor, so the crossover moves by about that factor): with a
//! noisy gyro a faster loop rejects more disturbance and passes more noise; the sweep finds the
//! bandwidth with the least total.

use std::f64::consts::TAU;

use realfft::RealFftPlanner;
use realfft::num_complex::Complex64;
use serde::Serialize;

use crate::gimbal_config::{GimbalAxis, GimbalConfig};
use crate::los_statistics::highpass;
use crate::profile::DisturbanceProfile;
use crate::rate_loop::LoopModel;
use crate::stabilization::{AxisRun, StabilizationError, body_rates, run_with_body_rates};
use crate::tune::TuneLimits;

/// A source of LOS error the budget runs alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    GyroNoise,
    ViscousCoupling,
    CoulombFriction,
    InsTrackerNoise,
    KinematicCoupling,
    Delay,
}

impl Source {
    pub fn name(self) -> &'static str {
        match self {
            Source::GyroNoise => "gyro_noise",
            Source::ViscousCoupling => "viscous_coupling",
            Source::CoulombFriction => "coulomb_friction",
            Source::InsTrackerNoise => "ins_tracker_noise",
            Source::KinematicCoupling => "kinematic_coupling",
            Source::Delay => "delay",
        }
    }
}

/// One source's part of an axis' figure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SourceShare {
    pub name: &'static str,
    /// Its figure alone, µrad (for `delay`, and for the friction in 3-D: the square root of
    /// what it adds to the square, negative where it took some away).
    pub urad: f64,
    /// Its square over the full run's square (negative for a delay that helped).
    pub share: f64,
    /// The same figure from the frequency response of the linear loop (linear sources only;
    /// the INS drift, the tracker and the friction are left out of it), µrad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency_response_urad: Option<f64>,
}

/// The figure's part in one frequency band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandShare {
    pub low_hz: f64,
    pub high_hz: f64,
    pub urad: f64,
}

/// The budget of one axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisBudget {
    #[serde(skip)]
    pub axis: GimbalAxis,
    /// The full run's figure (`los_rms_urad` of `eots simulate`), µrad.
    pub total_urad: f64,
    pub sources: Vec<SourceShare>,
    pub bands: Vec<BandShare>,
    pub dominant_source: &'static str,
    /// The band with the most of the figure, `[low_hz, high_hz]`.
    pub dominant_band: [f64; 2],
}

impl AxisBudget {
    /// The sources' squares added up, over the full run's square (1: the budget closes).
    pub fn closure(&self) -> f64 {
        self.sources.iter().map(|s| s.share).sum()
    }
}

/// The budget of both axes of `config` under `profile`.
pub fn budget(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
) -> Result<Vec<AxisBudget>, StabilizationError> {
    let moving = body_rates(config, profile)?;
    let at_rest = moving.clone().map(|r| vec![0.0; r.len()]);
    let run = |cfg: &GimbalConfig, rates: &[Vec<f64>; 3]| {
        run_with_body_rates(cfg, [&rates[0], &rates[1], &rates[2]])
    };
    let full = run(config, &moving)?;
    let mut undelayed = config.clone();
    undelayed.delay_samples = 0;
    let without_delay = run(&undelayed, &moving)?;
    let mut alone: Vec<(Source, Vec<AxisRun>)> = vec![
        (
            Source::GyroNoise,
            run(&only(&undelayed, Source::GyroNoise), &at_rest)?,
        ),
        (
            Source::ViscousCoupling,
            run(&only(&undelayed, Source::ViscousCoupling), &moving)?,
        ),
        (
            Source::CoulombFriction,
            run(&only(&undelayed, Source::CoulombFriction), &moving)?,
        ),
    ];
    if config.pointing_loop.is_some() {
        alone.push((
            Source::InsTrackerNoise,
            run(&only(&undelayed, Source::InsTrackerNoise), &at_rest)?,
        ));
    }
    // In 3-D the base's motion reaches the LOS without friction too: the friction sources are
    // what they add to that.
    let kinematic = match config.kinematics {
        Some(_) => Some(run(&only(&undelayed, Source::KinematicCoupling), &moving)?),
        None => None,
    };
    if let Some(k) = &kinematic {
        alone.push((Source::KinematicCoupling, k.clone()));
    }
    Ok(full
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let total = f.summary.los_rms_urad;
            let share = |urad2: f64| {
                if total > 0.0 {
                    urad2 / (total * total)
                } else {
                    0.0
                }
            };
            let mut sources: Vec<SourceShare> = alone
                .iter()
                .map(|(source, runs)| {
                    let alone = runs[i].summary.los_rms_urad;
                    let mut square = alone * alone;
                    if let (Source::ViscousCoupling | Source::CoulombFriction, Some(k)) =
                        (source, &kinematic)
                    {
                        square -= k[i].summary.los_rms_urad.powi(2);
                    }
                    SourceShare {
                        name: source.name(),
                        urad: signed_sqrt(square),
                        share: share(square),
                        frequency_response_urad: linear_figure_urad(&undelayed, f.axis, *source),
                    }
                })
                .collect();
            let nd = without_delay[i].summary.los_rms_urad;
            let added = total * total - nd * nd;
            sources.push(SourceShare {
                name: Source::Delay.name(),
                urad: signed_sqrt(added),
                share: share(added),
                frequency_response_urad: None,
            });
            let bands = band_split(config, f, profile);
            let dominant_source = sources
                .iter()
                .max_by(|a, b| a.share.total_cmp(&b.share))
                .map_or("", |s| s.name);
            let dominant_band = bands
                .iter()
                .max_by(|a, b| a.urad.total_cmp(&b.urad))
                .map_or([0.0; 2], |b| [b.low_hz, b.high_hz]);
            AxisBudget {
                axis: f.axis,
                total_urad: total,
                sources,
                bands,
                dominant_source,
                dominant_band,
            }
        })
        .collect())
}

/// `√|x|` with the sign of `x`: a part of a square that may be negative.
fn signed_sqrt(x: f64) -> f64 {
    x.signum() * x.abs().sqrt()
}

/// `config` with only `source` left of the error sources (the disturbance itself is chosen by
/// the base rates the run is given: at rest for the sensor noises).
pub fn only(config: &GimbalConfig, source: Source) -> GimbalConfig {
    let mut cfg = config.clone();
    for axis in GimbalAxis::ALL {
        let a = cfg.axis_mut(axis);
        if source != Source::GyroNoise {
            a.gyro.noise_density_rad_s_sqrt_hz = 0.0;
            a.gyro.bias_rad_s = 0.0;
        }
        let keep_coulomb = source == Source::CoulombFriction;
        let keep_viscous = !matches!(source, Source::CoulombFriction | Source::KinematicCoupling);
        let f = &mut a.plant.friction;
        if !keep_coulomb {
            f.static_nm = 0.0;
            f.coulomb_nm = 0.0;
        }
        if !keep_viscous {
            f.viscous_nm_s_per_rad = 0.0;
        }
        let r = &mut a.remedies;
        for (coulomb, viscous) in [
            r.friction_compensation
                .as_mut()
                .map(|m| (&mut m.coulomb_nm, &mut m.viscous_nm_s_per_rad)),
            r.base_rate_feedforward
                .as_mut()
                .map(|m| (&mut m.coulomb_nm, &mut m.viscous_nm_s_per_rad)),
        ]
        .into_iter()
        .flatten()
        {
            if !keep_coulomb {
                *coulomb = 0.0;
            }
            if !keep_viscous {
                *viscous = 0.0;
            }
        }
    }
    if let Some(p) = cfg.pointing_loop.as_mut()
        && source != Source::InsTrackerNoise
    {
        p.ins.attitude_noise_rad = 0.0;
        p.ins.drift_rad_s = 0.0;
        if let Some(t) = p.tracker.as_mut() {
            t.noise_rad = 0.0;
        }
    }
    cfg
}

/// A real function of frequency (a one-sided PSD, a squared response).
type OfFrequency<'a> = Box<dyn Fn(f64) -> f64 + 'a>;

/// The figure of a linear source from the loop's frequency response, µrad (`None` for the
/// others, and for an INS source whose tracker or drift the response leaves out).
pub fn linear_figure_urad(config: &GimbalConfig, axis: GimbalAxis, source: Source) -> Option<f64> {
    let a = config.axis(axis);
    let model = config.loop_model(axis);
    let design = &a.controller;
    let fs = config.loop_rate_hz;
    let bandwidth = config.pointing_loop.map(|p| p.bandwidth_hz);
    // One-sided PSD of the source and the response to it, at `f` Hz.
    let (psd, response): (OfFrequency<'_>, OfFrequency<'_>) = match source {
        Source::GyroNoise => {
            let n = a.gyro.noise_density_rad_s_sqrt_hz;
            (
                Box::new(move |_| n * n),
                Box::new(move |f| gyro_noise_to_los(&model, design, bandwidth, f).norm_sqr()),
            )
        }
        Source::InsTrackerNoise => {
            let p = config.pointing_loop.as_ref()?;
            if p.tracker.is_some() || p.ins.drift_rad_s != 0.0 {
                return None;
            }
            // White noise of σ per INS output, held over M loop periods.
            let sigma = p.ins.attitude_noise_rad;
            let m = (fs / p.ins.rate_hz).round().max(1.0);
            let bw = p.bandwidth_hz;
            (
                Box::new(move |f| {
                    let w = TAU * f / fs;
                    let dirichlet = if w == 0.0 {
                        m * m
                    } else {
                        ((m * w / 2.0).sin() / (w / 2.0).sin()).powi(2)
                    };
                    2.0 * sigma * sigma / (m * fs) * dirichlet
                }),
                Box::new(move |f| {
                    let l = model.pointing_open_loop(design, bw, f);
                    (l / (1.0 + l)).norm_sqr()
                }),
            )
        }
        _ => return None,
    };
    // The figure's own high-pass without a pointing loop (second-order Butterworth).
    let corner = config.simulation.jitter_highpass_hz;
    let highpass = move |f: f64| {
        if bandwidth.is_some() || corner <= 0.0 {
            1.0
        } else {
            let r = (f / corner).powi(4);
            r / (1.0 + r)
        }
    };
    // ∫ over (0, fs/2): log-spaced below 1 Hz (the integrator's 1/f²), linear above.
    let integrand = |f: f64| psd(f) * response(f) * highpass(f);
    let mut variance = 0.0;
    let low = 1e-3f64;
    let steps_log = 4000;
    let ratio = (1.0f64 / low).ln() / steps_log as f64;
    for k in 0..steps_log {
        let (f0, f1) = (
            low * (ratio * k as f64).exp(),
            low * (ratio * (k + 1) as f64).exp(),
        );
        variance += 0.5 * (integrand(f0) + integrand(f1)) * (f1 - f0);
    }
    let steps_lin = 20_000;
    let df = (fs / 2.0 - 1.0) / steps_lin as f64;
    for k in 0..steps_lin {
        let (f0, f1) = (1.0 + df * k as f64, 1.0 + df * (k + 1) as f64);
        variance += 0.5 * (integrand(f0) + integrand(f1)) * df;
    }
    Some(variance.sqrt() * 1e6)
}

/// LOS angle per gyro rate noise at `f_hz` (rad per rad/s): the noise enters the rate loop's
/// measurement, the closed loop turns it into rate, the rate integrates into angle, and a
/// pointing loop of `bandwidth_hz` (if any) pulls the angle back.
fn gyro_noise_to_los(
    model: &LoopModel,
    design: &crate::controller::RateController,
    bandwidth_hz: Option<f64>,
    f_hz: f64,
) -> Complex64 {
    let z = Complex64::from_polar(1.0, TAU * f_hz / model.loop_rate_hz);
    let integrator = (1.0 / model.loop_rate_hz) / (z - 1.0);
    let rate_per_command = model.rate_per_command(design, f_hz);
    let pointing = bandwidth_hz.map_or(Complex64::new(0.0, 0.0), |bw| {
        model.pointing_open_loop(design, bw, f_hz)
    });
    -integrator * rate_per_command / (1.0 + pointing)
}

/// The run's LOS error of one axis as its figure measures it, split into the profile's bands
/// (with what lies below and above them) by an exact periodogram.
fn band_split(
    config: &GimbalConfig,
    run: &AxisRun,
    profile: &DisturbanceProfile,
) -> Vec<BandShare> {
    let fs = config.loop_rate_hz;
    let first = (config.simulation.settle_s * fs).ceil() as usize;
    let measured: Vec<f64> = if run.trace.pointing_loop {
        run.trace.los_rad[first.min(run.trace.los_rad.len())..].to_vec()
    } else {
        let hp = highpass(&run.trace.los_rad, fs, config.simulation.jitter_highpass_hz);
        let los = &hp[first.min(hp.len())..];
        if config.simulation.jitter_highpass_hz > 0.0 {
            los.to_vec()
        } else {
            let mean = los.iter().sum::<f64>() / los.len().max(1) as f64;
            los.iter().map(|v| v - mean).collect()
        }
    };
    let n = measured.len();
    if n < 2 {
        return Vec::new();
    }
    let mut input = measured;
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut spectrum = fft.make_output_vec();
    // The lengths are the planner's own: it cannot fail.
    let _ = fft.process(&mut input, &mut spectrum);
    // Bin k's share of the mean square: |X_k|² / N², twice for the bins with a mirror.
    let nyquist_bin = n.is_multiple_of(2).then_some(n / 2);
    let power = |k: usize| {
        let twice = if k == 0 || Some(k) == nyquist_bin {
            1.0
        } else {
            2.0
        };
        twice * spectrum[k].norm_sqr() / (n as f64 * n as f64)
    };
    let base = config.axis(run.axis).base_axis;
    let mut edges = vec![0.0];
    for b in &profile.axes.get(base).bands {
        if b.selected_hz < fs / 2.0 && b.selected_hz > *edges.last().unwrap_or(&0.0) {
            edges.push(b.selected_hz);
        }
    }
    edges.push(fs / 2.0);
    let df = fs / n as f64;
    let mut sums = vec![0.0; edges.len() - 1];
    for k in 0..spectrum.len() {
        let f = k as f64 * df;
        // Band j holds (edges[j], edges[j + 1]]; DC goes to the first.
        let j = edges[1..].partition_point(|&e| e < f).min(sums.len() - 1);
        sums[j] += power(k);
    }
    sums.iter()
        .enumerate()
        .map(|(j, s)| BandShare {
            low_hz: edges[j],
            high_hz: edges[j + 1],
            urad: s.sqrt() * 1e6,
        })
        .collect()
}

/// One point of the bandwidth sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SweepPoint {
    /// The factor on the gain and on every corner frequency of both rate loops.
    pub scale: f64,
    pub crossover_hz: f64,
    pub gain_margin_db: f64,
    pub phase_margin_deg: f64,
    pub total_urad: f64,
    /// The gyro noise's part, from the frequency response, µrad.
    pub gyro_noise_urad: f64,
}

/// The bandwidth sweep of one axis and its least total.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandwidthSweep {
    #[serde(skip)]
    pub axis: GimbalAxis,
    pub points: Vec<SweepPoint>,
    /// The point with the least total among those with the margins of [`TuneLimits`]'s
    /// defaults (6 dB, 40°: a loop tuned to the edge of stability amplifies the noise and the
    /// disturbance at its crossover, and a real gimbal's plant is not the model's); `None` if
    /// no point has them.
    pub optimum: Option<SweepPoint>,
    /// The point with the least total of all the stable ones, margins aside.
    pub least: Option<SweepPoint>,
    /// Whether the total rises again beyond `least` toward faster loops: then the gyro noise
    /// (and the delay) set the least total, a noise-limited optimum; if not, the fastest stable
    /// loop of the sweep was still the best.
    pub noise_limited: bool,
}

/// Both rate loops of `config` scaled in frequency by each of `scales` (the loops that are not
/// stable, or whose lead pole would pass 45 % of the loop rate, left out), each run in full.
pub fn bandwidth_sweep(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
    scales: &[f64],
) -> Result<Vec<BandwidthSweep>, StabilizationError> {
    let moving = body_rates(config, profile)?;
    let mut points: [Vec<SweepPoint>; 2] = [Vec::new(), Vec::new()];
    for &scale in scales {
        let mut cfg = config.clone();
        let mut usable = true;
        for axis in GimbalAxis::ALL {
            let c = &mut cfg.axis_mut(axis).controller;
            c.kp_nm_s_per_rad *= scale;
            c.integrator_hz *= scale;
            c.boost_hz *= scale;
            c.lead_zero_hz *= scale;
            c.lead_pole_hz *= scale;
            usable &= c.lead_pole_hz < 0.45 * cfg.loop_rate_hz
                && crate::stability::loop_is_stable(&cfg.axis_loop(axis), &cfg.timing());
        }
        if !usable {
            continue;
        }
        let runs = run_with_body_rates(&cfg, [&moving[0], &moving[1], &moving[2]])?;
        for (i, r) in runs.iter().enumerate() {
            points[i].push(SweepPoint {
                scale,
                crossover_hz: r.margins.crossover_hz,
                gain_margin_db: r.margins.gain_margin_db,
                phase_margin_deg: r.margins.phase_margin_deg,
                total_urad: r.summary.los_rms_urad,
                gyro_noise_urad: linear_figure_urad(&cfg, r.axis, Source::GyroNoise)
                    .unwrap_or(f64::NAN),
            });
        }
    }
    let limits = TuneLimits::default();
    Ok(GimbalAxis::ALL
        .into_iter()
        .zip(points)
        .map(|(axis, points)| {
            let optimum = points
                .iter()
                .filter(|p| {
                    p.gain_margin_db >= limits.min_gain_margin_db
                        && p.phase_margin_deg >= limits.min_phase_margin_deg
                })
                .min_by(|a, b| a.total_urad.total_cmp(&b.total_urad))
                .copied();
            let least = points
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_urad.total_cmp(&b.1.total_urad));
            let noise_limited = least.is_some_and(|(i, _)| i + 1 < points.len());
            let least = least.map(|(_, p)| *p);
            BandwidthSweep {
                axis,
                points,
                optimum,
                least,
                noise_limited,
            }
        })
        .collect())
}

/// `n` factors spaced evenly in log from `low` to `high`.
pub fn log_scales(low: f64, high: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| low * (high / low).powf(k as f64 / (n.max(2) - 1) as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paper::paper_profile;

    fn config(yaml: &str, duration_s: f64) -> GimbalConfig {
        let mut cfg = GimbalConfig::from_yaml(yaml).unwrap();
        cfg.simulation.duration_s = duration_s;
        cfg
    }

    fn paper(duration_s: f64) -> GimbalConfig {
        config(include_str!("../../launch_configs/paper.yaml"), duration_s)
    }

    fn source<'a>(b: &'a AxisBudget, name: &str) -> &'a SourceShare {
        b.sources.iter().find(|s| s.name == name).unwrap()
    }

    #[test]
    fn the_sources_add_up_to_the_full_run_on_three_configs() {
        // Per axis with the pointing loop; 3-D pointed 45° / 30° on the rate loops; the best
        // remedies at 4 kHz. Measured (15 s): closure 1.03 / 0.93, 1.00 / 0.96, 0.99 / 1.01.
        let profile = paper_profile();
        for (name, yaml) in [
            ("paper", include_str!("../../launch_configs/paper.yaml")),
            (
                "paper_pointed",
                include_str!("../../launch_configs/paper_pointed.yaml"),
            ),
            (
                "paper_remedies",
                include_str!("../../launch_configs/paper_remedies.yaml"),
            ),
        ] {
            let cfg = config(yaml, 15.0);
            let full = crate::stabilization::run(&cfg, &profile).unwrap();
            let budgets = budget(&cfg, &profile).unwrap();
            for (b, f) in budgets.iter().zip(&full) {
                let what = format!("{name} {}", b.axis.name());
                assert_eq!(
                    b.total_urad, f.summary.los_rms_urad,
                    "{what}: the run's figure"
                );
                assert!(
                    (b.closure() - 1.0).abs() <= 0.1,
                    "{what}: the squares add up to {:.3} of the total's",
                    b.closure()
                );
                // The bands split the same figure exactly (Parseval).
                let bands2: f64 = b.bands.iter().map(|x| x.urad * x.urad).sum();
                assert!(
                    (bands2 / (b.total_urad * b.total_urad) - 1.0).abs() < 1e-9,
                    "{what}: bands {bands2} against {}",
                    b.total_urad
                );
                let names: Vec<&str> = b.sources.iter().map(|s| s.name).collect();
                assert_eq!(
                    names.contains(&"ins_tracker_noise"),
                    cfg.pointing_loop.is_some(),
                    "{what}: {names:?}"
                );
                assert_eq!(
                    names.contains(&"kinematic_coupling"),
                    cfg.kinematics.is_some(),
                    "{what}: {names:?}"
                );
                let top = b
                    .sources
                    .iter()
                    .max_by(|x, y| x.share.total_cmp(&y.share))
                    .unwrap();
                assert_eq!(b.dominant_source, top.name, "{what}");
            }
        }
    }

    #[test]
    fn the_linear_sources_agree_with_their_frequency_response() {
        let profile = paper_profile();
        for pointing in [true, false] {
            let mut cfg = paper(30.0);
            if !pointing {
                cfg.pointing_loop = None;
            }
            for b in budget(&cfg, &profile).unwrap() {
                for name in ["gyro_noise", "ins_tracker_noise"] {
                    if name == "ins_tracker_noise" && !pointing {
                        continue;
                    }
                    let s = source(&b, name);
                    let fr = s.frequency_response_urad.unwrap();
                    assert!(
                        (fr / s.urad - 1.0).abs() <= 0.1,
                        "{} {name} (pointing loop {pointing}): run {:.2}, response {fr:.2} µrad",
                        b.axis.name(),
                        s.urad
                    );
                }
            }
        }
    }

    #[test]
    fn a_source_that_is_not_there_takes_no_share() {
        let mut cfg = paper(8.0);
        for axis in GimbalAxis::ALL {
            cfg.axis_mut(axis).gyro.noise_density_rad_s_sqrt_hz = 0.0;
            cfg.axis_mut(axis).plant.friction.viscous_nm_s_per_rad = 0.0;
        }
        cfg.pointing_loop.as_mut().unwrap().ins.attitude_noise_rad = 0.0;
        for b in budget(&cfg, &paper_profile()).unwrap() {
            for name in ["gyro_noise", "viscous_coupling", "ins_tracker_noise"] {
                // (rounding: the frictionless payload's angle is integrated beside the base's)
                let urad = source(&b, name).urad;
                assert!(urad.abs() < 1e-9, "{} {name}: {urad} µrad", b.axis.name());
            }
            assert!(source(&b, "coulomb_friction").urad > 1.0);
        }
    }

    #[test]
    fn the_bandwidth_sweep_finds_the_least_total_within_the_margins() {
        // The rate loops alone with the MEMS gyro: its noise above 1 Hz hardly depends on the
        // bandwidth (the loop follows it below the crossover) until the crossover's peaking
        // amplifies it; measured (30 s): pan least at x1.44 (96 Hz), rising beyond.
        let mut cfg = paper(15.0);
        cfg.pointing_loop = None;
        let sweeps = bandwidth_sweep(&cfg, &paper_profile(), &log_scales(0.5, 2.0, 5)).unwrap();
        assert_eq!(sweeps.len(), 2);
        for s in &sweeps {
            let o = s.optimum.expect("a loop with the margins");
            assert!(
                o.gain_margin_db >= 6.0 && o.phase_margin_deg >= 40.0,
                "{o:?}"
            );
            let least = s.least.unwrap();
            assert!(least.total_urad <= o.total_urad);
            // Faster loops reject more disturbance: the crossover grows with the scale.
            assert!(
                s.points
                    .windows(2)
                    .all(|w| w[1].crossover_hz > w[0].crossover_hz),
                "{:?}",
                s.points
            );
        }
        let pan = &sweeps[0];
        assert!(pan.noise_limited, "{:?}", pan.points);
    }
}
