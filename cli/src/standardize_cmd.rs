//! `eots standardize`: flight logs → disturbance profile (paper §2.2).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use eots_core::combine::Combine;
use eots_core::profile::{
    AxisProfile, DisturbanceProfile, PROFILE_FORMAT, PerAxis, ProfileAxes, ProfileSource, Units,
};
use eots_core::sampling::{ResampleResponse, UniformRecord, regularize, resampling_response};
use eots_core::series::BodyAxis;
use eots_core::standardize::{AxisAnalysis, StandardizeOptions, standardize_record};
use eots_core::stats::rms;
use eots_core::synth::{SynthMethod, synthesize};
use eots_io::{FlightLog, read_flight_log};
use serde_json::json;

use crate::args::{AnalysisArgs, InputArgs, ensure_parent};
use crate::plot::{self, AxisRow, Spectrum, Trace};
use crate::progress::Progress;
use crate::table;

#[derive(Args)]
pub struct StandardizeArgs {
    /// Flight logs: MCAP file, rosbag2 directory (mcap or sqlite3), .db3, EuRoC CSV, PX4 ULog.
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
    /// How several inputs merge per band: mean, max (envelope) or pNN (percentile, e.g. p95).
    #[arg(long, default_value = "mean")]
    pub combine: Combine,
    /// Seed of the random phases of the standardized signal (Eq. 3) used for the RMS check.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the profile (YAML) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a PNG: raw vs standardized time series and PSD with band steps, per axis.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object on stdout instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// One analysed input.
pub struct AnalysedRecord {
    pub log: FlightLog,
    pub record: UniformRecord,
    pub axes: Vec<AxisAnalysis>,
    /// When the record was resampled: what that does at the top of the analysed band.
    pub resampling: Option<ResampleResponse>,
}

/// Everything `standardize` found, ready to print, plot or save.
pub struct Standardization {
    pub records: Vec<AnalysedRecord>,
    pub profile: DisturbanceProfile,
    /// Eq. 3 signal synthesized from the profile over the inputs' duration, per axis.
    pub standardized: [Vec<f64>; 3],
    pub sample_rate_hz: f64,
    pub duration_s: f64,
    pub samples: usize,
    pub seed: u64,
    /// RMS of all raw samples of all inputs pooled, per axis.
    pub raw_rms_rad_s: PerAxis,
}

/// What a lossy resampling does at the top band, in one line.
fn lossy_note(r: &ResampleResponse) -> String {
    format!(
        "irregular timing: resampling keeps {:.0} % of the power at {} Hz ({:+.1} dB, error {:.0} % of it), so the top bands are not what was flown; cut the irregular part with --from/--to",
        100.0 * r.power_gain,
        r.frequency_hz,
        r.gain_db(),
        100.0 * r.error_power_ratio
    )
}

fn in_file(path: &Path) -> impl Fn(String) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("{}: {e}", path.display())
}

/// Read, validate and standardize every input, combine them, and synthesize the Eq. 3 check.
pub fn standardize(
    inputs: &[PathBuf],
    input: &InputArgs,
    opts: &StandardizeOptions,
    combine: Combine,
    seed: u64,
    show_progress: bool,
) -> Result<Standardization> {
    let read_opts = input.read_options();
    let policy = input.sampling_policy();
    let mut records = Vec::with_capacity(inputs.len());
    for path in inputs {
        let progress = Progress::new(show_progress, &format!("reading {}", path.display()));
        let log = read_flight_log(path, &read_opts, &mut |d, t| progress.update(d, t))?;
        drop(progress);
        let err = in_file(path);
        let record = regularize(&log.series, &policy).map_err(|e| err(e.to_string()))?;
        let axes = standardize_record(&record, opts).map_err(|e| err(e.to_string()))?;
        // Irregular timing costs content near the top band however it is resampled (a gap
        // holds nothing): measured on the log's own stamps, and said when it matters.
        let resampling = resampling_response(&log.series, &record, opts.bands.fmax_hz);
        if let Some(r) = resampling.filter(ResampleResponse::is_lossy) {
            eprintln!("eots: warning: {}: {}", path.display(), lossy_note(&r));
        }
        records.push(AnalysedRecord {
            log,
            record,
            axes,
            resampling,
        });
    }

    let samples: usize = records.iter().map(|r| r.record.len()).sum();
    let duration_s: f64 = records.iter().map(|r| r.record.duration_s()).sum();
    let sample_rate_hz = records
        .iter()
        .map(|r| r.record.sample_rate_hz)
        .fold(f64::INFINITY, f64::min);
    let raw_rms_rad_s = PerAxis::from_fn(|axis| {
        let total: f64 = records
            .iter()
            .map(|r| r.axes[axis.index()].raw.rms.powi(2) * r.record.len() as f64)
            .sum();
        (total / samples as f64).sqrt()
    });

    let mut combined = Vec::with_capacity(3);
    for axis in BodyAxis::ALL {
        let per_record: Vec<&AxisProfile> = records
            .iter()
            .map(|r| &r.axes[axis.index()].profile)
            .collect();
        let mut p = combine.apply(&per_record)?;
        p.raw_rms_rad_s = raw_rms_rad_s.get(axis);
        combined.push(p);
    }
    let [roll, pitch, yaw]: [AxisProfile; 3] = combined
        .try_into()
        .map_err(|_| anyhow::anyhow!("internal: three axes expected"))?;

    let sources = records
        .iter()
        .map(|r| ProfileSource {
            path: r.log.path.display().to_string(),
            format: r.log.format.to_string(),
            stream: r.log.source.clone(),
            window_start_s: r.record.window_start_s,
            window_duration_s: r.record.duration_s(),
            sample_rate_hz: r.record.sample_rate_hz,
            samples: r.record.len(),
            resampled: r.record.resampled.clone(),
            raw_rms_rad_s: PerAxis::from_fn(|a| r.axes[a.index()].raw.rms),
        })
        .collect();
    let profile = DisturbanceProfile {
        format: PROFILE_FORMAT.into(),
        description: format!(
            "Standardized from {} record(s), combined by {combine}.",
            records.len()
        ),
        created_by: format!("eots {} standardize", env!("CARGO_PKG_VERSION")),
        units: Units::default(),
        options: *opts,
        combine,
        sources,
        axes: ProfileAxes { roll, pitch, yaw },
    };

    // The Eq. 3 check signal of each axis on a core (its own random stream: the same bits).
    let [roll, pitch, yaw] = eots_core::parallel::on_threads(BodyAxis::ALL, |axis| {
        synthesize(
            &profile.axes.get(axis).bands,
            duration_s,
            sample_rate_hz,
            seed,
            eots_core::streams::disturbance(axis),
            SynthMethod::Sines,
        )
        .map(|s| s.samples)
    });
    let standardized = [roll?, pitch?, yaw?];
    Ok(Standardization {
        records,
        profile,
        standardized,
        sample_rate_hz,
        duration_s,
        samples,
        seed,
        raw_rms_rad_s,
    })
}

impl Standardization {
    pub fn standardized_rms(&self, axis: BodyAxis) -> f64 {
        rms(&self.standardized[axis.index()])
    }

    pub fn to_json(&self) -> serde_json::Value {
        let axes: BTreeMap<&str, serde_json::Value> = BodyAxis::ALL
            .iter()
            .map(|&axis| {
                let p = self.profile.axes.get(axis);
                (
                    axis.name(),
                    json!({
                        "raw_rms_rad_s": self.raw_rms_rad_s.get(axis),
                        "standardized_rms_rad_s": self.standardized_rms(axis),
                        "band_rms_rad_s": p.band_rms_rad_s(),
                        "bands": p.bands,
                    }),
                )
            })
            .collect();
        let sources: Vec<serde_json::Value> = self
            .records
            .iter()
            .zip(&self.profile.sources)
            .map(|(r, s)| {
                let mut v = serde_json::to_value(s).unwrap_or_default();
                v["notes"] = json!(r.log.notes);
                v["resampling"] = match &r.resampling {
                    Some(resp) => json!({
                        "frequency_hz": resp.frequency_hz,
                        "power_gain": resp.power_gain,
                        "gain_db": resp.gain_db(),
                        "error_power_ratio": resp.error_power_ratio,
                        "lossy": resp.is_lossy(),
                    }),
                    None => serde_json::Value::Null,
                };
                v
            })
            .collect();
        json!({
            "sample_rate_hz": self.sample_rate_hz,
            "duration_s": self.duration_s,
            "samples": self.samples,
            "seed": self.seed,
            "standardized_method": SynthMethod::Sines.name(),
            "combine": self.profile.combine.to_string(),
            "options": self.profile.options,
            "sources": sources,
            "axes": axes,
        })
    }

    /// The Table 1 and Table 2 analogues, and where the data came from.
    pub fn print_tables(&self) {
        let rows: Vec<Vec<String>> = self
            .profile
            .sources
            .iter()
            .zip(&self.records)
            .map(|(s, r)| {
                vec![
                    s.path.clone(),
                    s.format.clone(),
                    s.stream.clone(),
                    format!("{:.2}", s.window_start_s),
                    format!("{:.2}", s.window_duration_s),
                    format!("{:.3}", s.sample_rate_hz),
                    s.samples.to_string(),
                    s.resampled
                        .iter()
                        .cloned()
                        .chain(
                            r.resampling
                                .filter(ResampleResponse::is_lossy)
                                .map(|r| lossy_note(&r)),
                        )
                        .chain(r.log.notes.iter().cloned())
                        .collect::<Vec<_>>()
                        .join("; "),
                ]
            })
            .collect();
        println!("Sources");
        print!(
            "{}",
            table::render(
                &[
                    "path",
                    "format",
                    "stream",
                    "from_s",
                    "duration_s",
                    "rate_hz",
                    "samples",
                    "notes"
                ],
                &rows
            )
        );
        let p = &self.profile.axes;
        let rows: Vec<Vec<String>> = (0..p.roll.bands.len())
            .map(|k| {
                let b = &p.roll.bands[k];
                let mut row = vec![
                    format!("{:.4}", b.selected_hz),
                    format!("{:.4}", b.representative_hz),
                    format!("{:.4}", b.bandwidth_hz),
                ];
                for axis in BodyAxis::ALL {
                    row.push(table::sci(p.get(axis).bands[k].averaged_power));
                }
                for axis in BodyAxis::ALL {
                    row.push(table::sci(p.get(axis).bands[k].amplitude_peak_rad_s));
                }
                row
            })
            .collect();
        println!(
            "\nTable 1 analogue: band powers [(rad/s)^2/Hz] and Eq. 2 peak amplitudes [rad/s]"
        );
        print!(
            "{}",
            table::render(
                &[
                    "selected_hz",
                    "representative_hz",
                    "bandwidth_hz",
                    "roll_power",
                    "pitch_power",
                    "yaw_power",
                    "roll_peak_rad_s",
                    "pitch_peak_rad_s",
                    "yaw_peak_rad_s",
                ],
                &rows
            )
        );
        let rows: Vec<Vec<String>> = BodyAxis::ALL
            .iter()
            .map(|&axis| {
                let raw = self.raw_rms_rad_s.get(axis);
                let std = self.standardized_rms(axis);
                vec![
                    axis.name().to_string(),
                    format!("{raw:.4}"),
                    format!("{std:.4}"),
                    format!("{:+.2}", 100.0 * (std - raw) / raw),
                ]
            })
            .collect();
        println!(
            "\nTable 2 analogue: RMS of raw and standardized (Eq. 3, seed {}, {:.1} s at {:.1} Hz)",
            self.seed, self.duration_s, self.sample_rate_hz
        );
        print!(
            "{}",
            table::render(
                &[
                    "axis",
                    "raw_rms_rad_s",
                    "standardized_rms_rad_s",
                    "difference_%"
                ],
                &rows
            )
        );
    }

    /// Raw and standardized signal and PSD of the first input, with the profile's band steps.
    pub fn plot(&self, path: &Path) -> Result<()> {
        let first = &self.records[0];
        let rows: Vec<AxisRow> = BodyAxis::ALL
            .iter()
            .map(|&axis| AxisRow {
                axis: axis.name(),
                traces: vec![
                    Trace {
                        label: "raw",
                        samples: first.record.axis(axis),
                        sample_rate_hz: first.record.sample_rate_hz,
                        color: plot::RAW,
                    },
                    Trace {
                        label: "standardized (Eq. 3)",
                        samples: &self.standardized[axis.index()],
                        sample_rate_hz: self.sample_rate_hz,
                        color: plot::STANDARDIZED,
                    },
                ],
                spectra: vec![Spectrum {
                    label: "raw PSD",
                    psd: &first.axes[axis.index()].psd,
                    color: plot::GREY,
                }],
                bands: &self.profile.axes.get(axis).bands,
            })
            .collect();
        plot::draw_figure(
            &ensure_parent(path)?,
            &format!("Disturbance standardization: {}", first.log.path.display()),
            &rows,
        )
    }
}

/// The profile YAML at `path`, whole or not at all (a full disk leaves no empty file).
pub fn write_profile(profile: &DisturbanceProfile, path: &Path) -> Result<()> {
    eots_io::write_file_atomically(&ensure_parent(path)?, profile.to_yaml().as_bytes())?;
    Ok(())
}

pub fn run(args: &StandardizeArgs) -> Result<()> {
    let s = standardize(
        &args.inputs,
        &args.input,
        &args.analysis.options(),
        args.combine,
        args.seed,
        !args.json,
    )?;
    if let Some(out) = &args.out {
        write_profile(&s.profile, out)?;
    }
    if let Some(p) = &args.plot {
        s.plot(p)?;
    }
    if args.json {
        println!("{}", s.to_json());
    } else {
        s.print_tables();
        if let Some(out) = &args.out {
            println!("\nprofile written to {}", out.display());
        }
        if let Some(p) = &args.plot {
            println!("plot written to {}", p.display());
        }
    }
    Ok(())
}
