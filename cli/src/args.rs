//! Argument groups shared by several subcommands.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use eots_core::bands::{BandRule, EdgeRounding};
use eots_core::profile::DisturbanceProfile;
use eots_core::psd::{Detrend, Window};
use eots_core::sampling::SamplingPolicy;
use eots_core::standardize::{MeanHandling, PsdOptions, StandardizeOptions};
use eots_io::{ReadOptions, StampSource, UlogTopic};

#[derive(Clone, Copy, ValueEnum)]
pub enum UlogTopicArg {
    /// sensor_combined.gyro_rad (raw, all gyro samples)
    SensorCombined,
    /// vehicle_angular_velocity.xyz (filtered, bias-corrected)
    VehicleAngularVelocity,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum StampArg {
    /// the Imu message's header.stamp (sensor time)
    Header,
    /// the bag's receive (log) time
    Log,
}

/// Which stream of a log to read, and which part of it.
#[derive(Args, Clone)]
pub struct InputArgs {
    /// Imu topic in a bag (default: the only sensor_msgs/msg/Imu topic).
    #[arg(long)]
    pub topic: Option<String>,
    /// Gyro source in a PX4 ULog.
    #[arg(long, value_enum, default_value = "sensor-combined")]
    pub ulog_topic: UlogTopicArg,
    /// Timestamps to use from bags.
    #[arg(long, value_enum, default_value = "header")]
    pub stamp: StampArg,
    /// Start of the analysed window, s after the log's first sample (cut the take-off).
    #[arg(long = "from", value_name = "S")]
    pub from_s: Option<f64>,
    /// End of the analysed window, s after the log's first sample (cut the landing).
    #[arg(long = "to", value_name = "S")]
    pub to_s: Option<f64>,
    /// An interval longer than this many sample periods is a time jump and is refused.
    #[arg(long, default_value_t = 5.0, value_parser = finite_at_least_one)]
    pub max_gap_periods: f64,
    /// Relative timing jitter above which the log is resampled (band-limited) to its median rate.
    #[arg(long, default_value_t = 0.05, value_parser = finite_non_negative)]
    pub jitter_tolerance: f64,
}

impl InputArgs {
    pub fn read_options(&self) -> ReadOptions {
        ReadOptions {
            topic: self.topic.clone(),
            ulog_topic: match self.ulog_topic {
                UlogTopicArg::SensorCombined => UlogTopic::SensorCombined,
                UlogTopicArg::VehicleAngularVelocity => UlogTopic::VehicleAngularVelocity,
            },
            keep_messages: false,
            stamp: match self.stamp {
                StampArg::Header => StampSource::Header,
                StampArg::Log => StampSource::Log,
            },
        }
    }

    pub fn sampling_policy(&self) -> SamplingPolicy {
        SamplingPolicy {
            from_s: self.from_s,
            to_s: self.to_s,
            max_gap_periods: self.max_gap_periods,
            jitter_tolerance: self.jitter_tolerance,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum WindowArg {
    Boxcar,
    Hann,
    Hamming,
    Blackman,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum DetrendArg {
    None,
    Constant,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum EdgesArg {
    /// fmax · ratio^k exactly
    Exact,
    /// rounded to 0.01 Hz like Table 1 of the paper
    Paper,
}

/// Band and PSD choices of the standardization, each documented in `eots_core`.
#[derive(Args, Clone)]
pub struct AnalysisArgs {
    /// Top of the analysed range, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub fmax: f64,
    /// The 3/4 descent stops at the last edge not below this, Hz.
    #[arg(long, default_value_t = 0.1)]
    pub fmin: f64,
    /// Each band edge is this fraction of the one above.
    #[arg(long, default_value_t = 0.75)]
    pub ratio: f64,
    /// Band edge rounding.
    #[arg(long, value_enum, default_value = "exact")]
    pub edges: EdgesArg,
    /// PSD window.
    #[arg(long, value_enum, default_value = "boxcar")]
    pub window: WindowArg,
    /// Welch segment length, s (default: the whole window, i.e. the periodogram).
    #[arg(long, value_name = "S")]
    pub segment_s: Option<f64>,
    /// Welch segment overlap, fraction of a segment.
    #[arg(long, default_value_t = 0.5)]
    pub overlap: f64,
    /// Per-segment detrending.
    #[arg(long, value_enum, default_value = "none")]
    pub detrend: DetrendArg,
    /// Drop the record's mean (e.g. gyro bias) instead of booking it to the lowest band.
    #[arg(long)]
    pub remove_mean: bool,
}

impl AnalysisArgs {
    pub fn options(&self) -> StandardizeOptions {
        StandardizeOptions {
            bands: BandRule {
                fmax_hz: self.fmax,
                fmin_hz: self.fmin,
                ratio: self.ratio,
                rounding: match self.edges {
                    EdgesArg::Exact => EdgeRounding::Exact,
                    EdgesArg::Paper => EdgeRounding::Paper,
                },
            },
            psd: PsdOptions {
                window: match self.window {
                    WindowArg::Boxcar => Window::Boxcar,
                    WindowArg::Hann => Window::Hann,
                    WindowArg::Hamming => Window::Hamming,
                    WindowArg::Blackman => Window::Blackman,
                },
                segment_s: self.segment_s,
                overlap: self.overlap,
                detrend: match self.detrend {
                    DetrendArg::None => Detrend::None,
                    DetrendArg::Constant => Detrend::Constant,
                },
            },
            mean: if self.remove_mean {
                MeanHandling::Remove
            } else {
                MeanHandling::Keep
            },
        }
    }
}

/// The name under which the embedded paper profile is shown.
pub const EMBEDDED_PAPER: &str = eots_io::EMBEDDED_PAPER_PROFILE;

/// The folder of the node executables: `explicit` (`--node-dir`), else `$EOTS_NODE_DIR`, else
/// the folder of this `eots` binary.
pub fn node_dir(explicit: Option<&Path>) -> Result<PathBuf> {
    Ok(match (explicit, std::env::var_os("EOTS_NODE_DIR")) {
        (Some(d), _) => d.to_path_buf(),
        (None, Some(d)) => PathBuf::from(d),
        (None, None) => std::env::current_exe()?
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    })
}

/// A config's `profile` field for a config written elsewhere than `source` (the file it was
/// read from; `None`: the embedded paper config): the embedded profile stays embedded, a path
/// relative to `source`'s folder becomes absolute, so the written config still finds it.
pub fn profile_for_written_config(profile: &str, source: Option<&Path>) -> String {
    match source {
        _ if profile == EMBEDDED_PAPER => EMBEDDED_PAPER.to_string(),
        None => EMBEDDED_PAPER.to_string(),
        Some(cfg) => {
            let dir = cfg.parent().unwrap_or(Path::new("."));
            let p = dir.join(profile);
            p.canonicalize().unwrap_or(p).display().to_string()
        }
    }
}

/// Read a profile file, or the embedded paper profile when `path` is `None` or "paper".
pub fn load_profile(path: Option<&Path>) -> Result<(DisturbanceProfile, String)> {
    eots_io::load_profile(path).map_err(anyhow::Error::msg)
}

/// Output file kinds chosen by extension.
pub enum OutKind {
    Mcap,
    Csv,
}

pub fn out_kind(path: &Path) -> Result<OutKind> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("mcap") => Ok(OutKind::Mcap),
        Some("csv") => Ok(OutKind::Csv),
        _ => anyhow::bail!(
            "{}: output must end in .mcap (rosbag2 Imu bag) or .csv (EuRoC layout)",
            path.display()
        ),
    }
}

pub fn ensure_parent(path: &Path) -> Result<PathBuf> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create folder", dir.display()))?;
    }
    Ok(path.to_path_buf())
}

/// An argument group at the defaults its `#[arg]` attributes declare (no second copy of them).
pub fn defaults<T: clap::Args + clap::FromArgMatches>() -> T {
    let cmd = T::augment_args(clap::Command::new("defaults"));
    let matches = cmd.get_matches_from(["defaults"]);
    match T::from_arg_matches(&matches) {
        Ok(t) => t,
        Err(e) => unreachable!("argument group without required arguments: {e}"),
    }
}

/// A number clap takes for a limit that NaN or infinity would switch off.
fn finite_number(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!(
            "{v} would switch the check off; give a finite number"
        ))
    }
}

fn finite_at_least_one(text: &str) -> Result<f64, String> {
    match finite_number(text)? {
        v if v >= 1.0 => Ok(v),
        v => Err(format!("{v} is below 1 sample period")),
    }
}

fn finite_non_negative(text: &str) -> Result<f64, String> {
    match finite_number(text)? {
        v if v >= 0.0 => Ok(v),
        v => Err(format!("{v} is negative")),
    }
}
