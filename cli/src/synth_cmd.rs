//! `eots synth`: a standardized disturbance signal from a profile (Eq. 3 or random-phase).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use eots_core::profile::DisturbanceProfile;
use eots_core::psd::{Detrend, Psd, Welch, WelchConfig, Window};
use eots_core::series::{BodyAxis, RateSeries};
use eots_core::stats::{SignalStats, signal_stats};
use eots_core::synth::{SynthMethod, synthesize};
use eots_io::{ImuMcapWriter, write_rate_csv};
use serde_json::json;

use crate::args::{OutKind, ensure_parent, load_profile, out_kind};
use crate::plot::{self, AxisRow, Spectrum, Trace};
use crate::table;

#[derive(Clone, Copy, ValueEnum)]
pub enum MethodArg {
    /// Eq. 3: one sine per band, random phase
    Sines,
    /// many random-phase lines per band (inverse FFT): a PSD that follows the profile
    RandomPhase,
}

impl From<MethodArg> for SynthMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Sines => SynthMethod::Sines,
            MethodArg::RandomPhase => SynthMethod::RandomPhase,
        }
    }
}

#[derive(Args)]
pub struct SynthArgs {
    /// Profile YAML (from `eots standardize`); `paper` or omitted: the embedded paper profile.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Length of the signal, s.
    #[arg(long = "duration", value_name = "S", default_value_t = 60.0)]
    pub duration_s: f64,
    /// Sample rate, Hz.
    #[arg(long = "rate", value_name = "HZ", default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Seed of every random phase (ChaCha8, one stream per axis).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, value_enum, default_value = "sines")]
    pub method: MethodArg,
    /// Write the signal: .mcap (rosbag2 sensor_msgs/msg/Imu) or .csv (EuRoC layout).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Topic of the Imu messages in an MCAP output.
    #[arg(long, default_value = "/imu")]
    pub topic: String,
    /// frame_id of the Imu messages (REP 103 body frame of the drone).
    #[arg(long, default_value = "base_link")]
    pub frame_id: String,
    /// Write a PNG: the signal and its Welch PSD against the profile's band steps.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// A synthesized three-axis disturbance.
pub struct Synthesis {
    pub profile: DisturbanceProfile,
    pub profile_name: String,
    pub method: SynthMethod,
    pub seed: u64,
    pub rate_hz: f64,
    pub duration_s: f64,
    pub axes: [Vec<f64>; 3],
    pub dropped_power: [f64; 3],
}

pub fn synthesize_profile(
    profile: DisturbanceProfile,
    profile_name: String,
    duration_s: f64,
    rate_hz: f64,
    seed: u64,
    method: SynthMethod,
) -> Result<Synthesis> {
    let mut axes: [Vec<f64>; 3] = Default::default();
    let mut dropped_power = [0.0; 3];
    for axis in BodyAxis::ALL {
        let s = synthesize(
            &profile.axes.get(axis).bands,
            duration_s,
            rate_hz,
            seed,
            eots_core::streams::disturbance(axis),
            method,
        )?;
        axes[axis.index()] = s.samples;
        dropped_power[axis.index()] = s.dropped_power;
    }
    Ok(Synthesis {
        profile,
        profile_name,
        method,
        seed,
        rate_hz,
        duration_s,
        axes,
        dropped_power,
    })
}

impl Synthesis {
    pub fn samples(&self) -> usize {
        self.axes[0].len()
    }

    pub fn stats(&self, axis: BodyAxis) -> SignalStats {
        signal_stats(&self.axes[axis.index()])
    }

    /// Sample i's time, ns from the start of the signal.
    fn t_ns(&self, i: usize) -> i64 {
        (i as f64 * 1e9 / self.rate_hz).round() as i64
    }

    pub fn write(&self, path: &Path, topic: &str, frame_id: &str) -> Result<()> {
        let path = ensure_parent(path)?;
        match out_kind(&path)? {
            OutKind::Mcap => {
                let mut w = ImuMcapWriter::new(&path, topic, frame_id)?;
                for i in 0..self.samples() {
                    w.write(
                        self.t_ns(i),
                        [self.axes[0][i], self.axes[1][i], self.axes[2][i]],
                    )?;
                }
                w.finish()?;
            }
            OutKind::Csv => {
                let mut s = RateSeries::with_capacity(self.samples());
                for i in 0..self.samples() {
                    s.push(
                        self.t_ns(i),
                        [self.axes[0][i], self.axes[1][i], self.axes[2][i]],
                    );
                }
                write_rate_csv(&path, &s)?;
            }
        }
        Ok(())
    }

    /// Welch PSD of one synthesized axis (Hann, 50 %), for plots and checks: segments as long
    /// as the profile's narrowest band needs, within the signal.
    pub fn welch_psd(&self, axis: BodyAxis) -> Result<Psd> {
        let narrowest = self
            .profile
            .axes
            .get(axis)
            .bands
            .iter()
            .map(|b| b.bandwidth_hz)
            .fold(f64::INFINITY, f64::min);
        let wanted = (4.0 * self.rate_hz / narrowest).ceil() as usize;
        let n = self.samples();
        let segment_len = wanted.min(n).max(2);
        let welch = Welch::new(WelchConfig {
            segment_len,
            overlap_len: segment_len / 2,
            window: Window::Hann,
            detrend: Detrend::None,
        })?;
        Ok(welch.psd(&self.axes[axis.index()], self.rate_hz)?)
    }

    pub fn to_json(&self, out: Option<&Path>) -> serde_json::Value {
        let axes: BTreeMap<&str, serde_json::Value> = BodyAxis::ALL
            .iter()
            .map(|&axis| {
                let s = self.stats(axis);
                (
                    axis.name(),
                    json!({
                        "rms_rad_s": s.rms,
                        "profile_rms_rad_s": self.profile.axes.get(axis).band_rms_rad_s(),
                        "peak_rad_s": s.peak,
                        "crest_factor": s.crest_factor,
                        "kurtosis": s.kurtosis,
                        "mean_rad_s": s.mean,
                        "dropped_power_rad2_s2": self.dropped_power[axis.index()],
                    }),
                )
            })
            .collect();
        json!({
            "profile": self.profile_name,
            "method": self.method.name(),
            "seed": self.seed,
            "duration_s": self.duration_s,
            "sample_rate_hz": self.rate_hz,
            "samples": self.samples(),
            "out": out.map(|p| p.display().to_string()),
            "axes": axes,
        })
    }

    pub fn print_table(&self) {
        let rows: Vec<Vec<String>> = BodyAxis::ALL
            .iter()
            .map(|&axis| {
                let s = self.stats(axis);
                vec![
                    axis.name().to_string(),
                    format!("{:.5}", self.profile.axes.get(axis).band_rms_rad_s()),
                    format!("{:.5}", s.rms),
                    format!("{:.5}", s.peak),
                    format!("{:.2}", s.crest_factor),
                    format!("{:.2}", s.kurtosis),
                    table::sci(self.dropped_power[axis.index()]),
                ]
            })
            .collect();
        println!(
            "{} synthesis of {}: {:.1} s at {:.1} Hz ({} samples), seed {}",
            self.method.name(),
            self.profile_name,
            self.duration_s,
            self.rate_hz,
            self.samples(),
            self.seed
        );
        print!(
            "{}",
            table::render(
                &[
                    "axis",
                    "profile_rms_rad_s",
                    "rms_rad_s",
                    "peak_rad_s",
                    "crest_factor",
                    "kurtosis",
                    "dropped_power_rad2_s2",
                ],
                &rows
            )
        );
    }

    pub fn plot(&self, path: &Path) -> Result<()> {
        let psds: Vec<Psd> = BodyAxis::ALL
            .iter()
            .map(|&a| self.welch_psd(a))
            .collect::<Result<_>>()?;
        let rows: Vec<AxisRow> = BodyAxis::ALL
            .iter()
            .map(|&axis| AxisRow {
                axis: axis.name(),
                traces: vec![Trace {
                    label: self.method.name(),
                    samples: &self.axes[axis.index()],
                    sample_rate_hz: self.rate_hz,
                    color: plot::STANDARDIZED,
                }],
                spectra: vec![Spectrum {
                    label: "Welch PSD of the synthesized signal",
                    psd: &psds[axis.index()],
                    color: plot::RAW,
                }],
                bands: &self.profile.axes.get(axis).bands,
            })
            .collect();
        plot::draw_figure(
            &ensure_parent(path)?,
            &format!(
                "Synthesized disturbance ({}, seed {}) from {}",
                self.method.name(),
                self.seed,
                self.profile_name
            ),
            &rows,
        )
    }
}

pub fn run(args: &SynthArgs) -> Result<()> {
    if let Some(out) = &args.out {
        out_kind(out)?;
    }
    let (profile, name) = load_profile(args.profile.as_deref())?;
    let s = synthesize_profile(
        profile,
        name,
        args.duration_s,
        args.rate_hz,
        args.seed,
        args.method.into(),
    )
    .context("synth")?;
    if let Some(out) = &args.out {
        s.write(out, &args.topic, &args.frame_id)?;
    }
    if let Some(p) = &args.plot {
        s.plot(p)?;
    }
    if args.json {
        println!("{}", s.to_json(args.out.as_deref()));
    } else {
        s.print_table();
        if let Some(out) = &args.out {
            println!("signal written to {}", out.display());
        }
        if let Some(p) = &args.plot {
            println!("plot written to {}", p.display());
        }
    }
    Ok(())
}
