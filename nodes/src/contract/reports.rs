//! The JSON files the nodes write at `stats_path` / `summary_path` and `eots launch` reads back:
//! one typed struct per file, the same on both sides, and one spelling per input stream.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// An `f64` that may be NaN (no sample to take a figure from): JSON has no NaN, so it is
/// written as `null` (as serde_json writes a NaN) and read back as NaN.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_nan() {
            s.serialize_none()
        } else {
            s.serialize_f64(*v)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// An input stream a node watches, as every report spells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stream {
    /// `gimbal/effort_command`: the loop is open without it.
    EffortCommand,
    /// `disturbance/imu`: the simulated base stands still without it.
    Disturbance,
    /// `gimbal/los_error` (or the gyro-integrated LOS): what the analyzer measures.
    Los,
    /// `gimbal/gyro`: what the controller acts on.
    Gyro,
}

impl Stream {
    /// The stream in a log line.
    pub fn describe(self) -> &'static str {
        match self {
            Stream::EffortCommand => "effort command",
            Stream::Disturbance => "disturbance sample",
            Stream::Los => "LOS sample",
            Stream::Gyro => "gyro sample",
        }
    }
}

/// `gimbal_plant`'s stats file, by mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum PlantStats {
    Lockstep(LockstepStats),
    Realtime(RealtimeStats),
}

impl PlantStats {
    /// The input outages the watchdog acted on (none in lockstep, which waits instead).
    pub fn outages(&self) -> &[Outage] {
        match self {
            PlantStats::Lockstep(_) => &[],
            PlantStats::Realtime(r) => &r.outages,
        }
    }
}

/// A lockstep run: how fast the loop went over DDS.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LockstepStats {
    pub steps: u64,
    pub wall_s: f64,
    pub steps_per_s: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor: f64,
    pub commands_refused: u64,
}

/// A real-time run: how late the controller's answer to each gyro sample arrived.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RealtimeStats {
    pub periods: u64,
    /// Times the plant started a period more than a period late (once per hiccup: the periods
    /// it then runs back to back to catch up are not counted again).
    pub missed_cycles: u64,
    pub commands_refused: u64,
    /// Gyro publish → effort command received, µs.
    pub latency_samples: usize,
    #[serde(with = "nan_as_null")]
    pub latency_p50_us: f64,
    #[serde(with = "nan_as_null")]
    pub latency_p99_us: f64,
    #[serde(with = "nan_as_null")]
    pub latency_max_us: f64,
    /// Periods that started without the answer to the previous gyro sample.
    pub late_commands: u64,
    /// Every time an input stream fell silent past the watchdog, in order.
    pub outages: Vec<Outage>,
    /// Every period that started more than 5 ms late: the plant was not running.
    pub overruns: Vec<Overrun>,
}

/// An input stream that fell silent: effort commands (torque then zero) or the disturbance
/// (base rate then zero).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outage {
    pub stream: Stream,
    /// When the plant acted, s since the Unix epoch (wall clock: comparable across nodes).
    pub at_unix_s: f64,
    /// How long the stream had been silent then, ms: the watchdog time plus at most a period.
    pub silent_ms: f64,
    /// How long until the stream came back, s; `None` if it never did.
    pub lasted_s: Option<f64>,
}

/// A period the plant started late.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Overrun {
    /// When the late period started, s since the Unix epoch.
    pub at_unix_s: f64,
    pub late_ms: f64,
}

/// `recorder`'s stats file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecorderStats {
    pub topics: Vec<TopicReport>,
    pub message_count: u64,
    pub files: Vec<String>,
    pub bytes: u64,
    pub wall_s: f64,
    pub peak_rss_kib: Option<u64>,
    /// Why recording stopped early, if it did.
    pub error: Option<String>,
}

/// What one recorded topic received, and what the DDS sequence numbers say it missed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TopicReport {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub received: u64,
    /// Samples a publisher sent between two we received: lost on the way, or overwritten in a
    /// history too small.
    pub dds_sequence_gaps: u64,
    pub publishers: usize,
}

/// `stabilization_controller`'s stats file: the gyro stream as the loop got it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerStats {
    pub updates: u64,
    /// Not acted on for their age (history, or late).
    pub stale_samples: u64,
    /// Refused by the input guard (NaN, out of range, stamps).
    pub refused_samples: u64,
    /// Longest wall time between two acted-on samples, ms.
    #[serde(with = "nan_as_null")]
    pub largest_gyro_gap_ms: f64,
    /// Every gap longer than 5 ms, in order; the last one may still have been open at exit.
    pub gyro_gaps: Vec<WallGap>,
    /// Every time the controller itself did not run for more than 10 ms.
    pub pauses: Vec<WallGap>,
}

/// A wall-clock gap that ended at `ended_at_unix_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallGap {
    /// When the next sample came, s since the Unix epoch.
    pub ended_at_unix_s: f64,
    pub length_ms: f64,
}

/// `los_analyzer`'s summary file (`summary_path`): the run's LOS figures.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalyzerSummary {
    /// What was analysed (`los_error`: the simulator's truth; `gyro`: integrated gyro).
    pub source: String,
    pub loop_rate_hz: f64,
    pub settle_s: f64,
    pub jitter_highpass_hz: f64,
    /// Whether the config's pointing loop held the LOS (then `los_rms_urad` is the whole
    /// error).
    pub pointing_loop: bool,
    pub duration_s: f64,
    pub gaps: u64,
    /// Real time: gaps in the controller's effort commands (the loop open).
    pub command_gaps: u64,
    pub rejected: u64,
    /// Every gap, in order (the first [`MAX_LISTED_GAPS`]).
    pub gap_list: Vec<StreamGap>,
    pub axes: BTreeMap<String, AxisLosSummary>,
}

/// Most gaps an analyzer summary lists; the counts go on.
pub const MAX_LISTED_GAPS: usize = 1000;

/// The LOS figures of one axis, µrad (as `eots simulate --json` prints them).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AxisLosSummary {
    pub samples: usize,
    /// The whole pointing error with a pointing loop, else the jitter.
    #[serde(with = "nan_as_null")]
    pub los_rms_urad: f64,
    /// Above the jitter high-pass corner.
    #[serde(with = "nan_as_null")]
    pub los_jitter_urad: f64,
    /// Below it.
    #[serde(with = "nan_as_null")]
    pub los_drift_urad: f64,
    #[serde(with = "nan_as_null")]
    pub los_peak_urad: f64,
    #[serde(with = "nan_as_null")]
    pub los_rms_wideband_urad: f64,
    #[serde(with = "nan_as_null")]
    pub los_mean_urad: f64,
}

/// A stream that stopped for a while.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamGap {
    /// [`Stream::Los`] (the stream analysed) or [`Stream::EffortCommand`].
    pub stream: Stream,
    /// Stamp (LOS: message stamp; effort: send time) of the sample that ended the gap, s:
    /// since the Unix epoch in real time, simulated seconds in lockstep.
    pub resumed_at_s: f64,
    pub length_ms: f64,
}

/// Reads a report file; `None` if it is absent or not that report (a node killed before it
/// wrote one, or mid-write: the launcher then reports what it has).
pub fn read<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Option<T> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_have_one_spelling_on_the_wire() {
        let o = Outage {
            stream: Stream::EffortCommand,
            at_unix_s: 1.0,
            silent_ms: 50.0,
            lasted_s: None,
        };
        let text = serde_json::to_string(&o).unwrap();
        assert!(text.contains(r#""stream":"effort_command""#), "{text}");
        let plant = PlantStats::Realtime(RealtimeStats {
            outages: vec![o],
            ..Default::default()
        });
        let text = serde_json::to_string(&plant).unwrap();
        assert!(text.contains(r#""mode":"realtime""#), "{text}");
        assert_eq!(serde_json::from_str::<PlantStats>(&text).unwrap(), plant);
        // No latency sample: NaN figures go out as null and come back as NaN.
        let none = PlantStats::Realtime(RealtimeStats {
            latency_p50_us: f64::NAN,
            ..Default::default()
        });
        let text = serde_json::to_string(&none).unwrap();
        assert!(text.contains(r#""latency_p50_us":null"#), "{text}");
        let PlantStats::Realtime(back) = serde_json::from_str(&text).unwrap() else {
            panic!("{text}")
        };
        assert!(back.latency_p50_us.is_nan());
        // A misspelt stream is refused, not matched by accident.
        assert!(
            serde_json::from_str::<Outage>(
                r#"{"stream":"effort command","at_unix_s":1,"silent_ms":1,"lasted_s":null}"#
            )
            .is_err()
        );
    }
}
