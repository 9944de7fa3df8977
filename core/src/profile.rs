//! The disturbance profile: the standardized band table every later tool reads.
//!
//! A profile is a YAML file, written like a vibration-test breakpoint table: one row per band
//! with units in the field names, plus the options, source files and time windows that produced
//! it, so that a number in a report can be traced back to a flight.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

pub use crate::axis_profile::{AxisProfile, BandPower};
use crate::bands::peak_amplitude;
use crate::combine::Combine;
use crate::series::BodyAxis;
use crate::standardize::StandardizeOptions;

pub const PROFILE_FORMAT: &str = "eots-disturbance-profile/1";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileAxes {
    pub roll: AxisProfile,
    pub pitch: AxisProfile,
    pub yaw: AxisProfile,
}

impl ProfileAxes {
    pub fn get(&self, axis: BodyAxis) -> &AxisProfile {
        match axis {
            BodyAxis::Roll => &self.roll,
            BodyAxis::Pitch => &self.pitch,
            BodyAxis::Yaw => &self.yaw,
        }
    }

    pub fn get_mut(&mut self, axis: BodyAxis) -> &mut AxisProfile {
        match axis {
            BodyAxis::Roll => &mut self.roll,
            BodyAxis::Pitch => &mut self.pitch,
            BodyAxis::Yaw => &mut self.yaw,
        }
    }
}

/// Per-axis values, e.g. RMS of one source.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerAxis {
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl PerAxis {
    pub fn from_fn(mut f: impl FnMut(BodyAxis) -> f64) -> Self {
        PerAxis {
            roll: f(BodyAxis::Roll),
            pitch: f(BodyAxis::Pitch),
            yaw: f(BodyAxis::Yaw),
        }
    }

    pub fn get(&self, axis: BodyAxis) -> f64 {
        match axis {
            BodyAxis::Roll => self.roll,
            BodyAxis::Pitch => self.pitch,
            BodyAxis::Yaw => self.yaw,
        }
    }
}

/// Where one analysed record came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileSource {
    pub path: String,
    /// Container format, e.g. "MCAP", "EuRoC CSV".
    pub format: String,
    /// Topic or log field read, e.g. "/imu", "sensor_combined.gyro_rad".
    pub stream: String,
    /// Start of the analysed window, seconds after the log's first sample.
    pub window_start_s: f64,
    pub window_duration_s: f64,
    pub sample_rate_hz: f64,
    pub samples: usize,
    /// Set when irregular timing forced a resampling, with the reason.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resampled: Option<String>,
    pub raw_rms_rad_s: PerAxis,
}

/// Units of the fields, fixed by the format; a file claiming other units is refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Units {
    pub frequency: String,
    pub averaged_power: String,
    pub amplitude_peak: String,
    pub rms: String,
}

impl Default for Units {
    fn default() -> Self {
        Units {
            frequency: "Hz".into(),
            averaged_power: "(rad/s)^2/Hz".into(),
            amplitude_peak: "rad/s".into(),
            rms: "rad/s".into(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceProfile {
    pub format: String,
    pub description: String,
    pub created_by: String,
    pub units: Units,
    pub options: StandardizeOptions,
    /// How several records were merged into one profile.
    pub combine: Combine,
    pub sources: Vec<ProfileSource>,
    pub axes: ProfileAxes,
}

/// Everything but the band tables, serialized by serde; the tables are written by hand as
/// aligned rows.
#[derive(Serialize)]
struct ProfileHead<'a> {
    format: &'a str,
    description: &'a str,
    created_by: &'a str,
    units: &'a Units,
    options: &'a StandardizeOptions,
    combine: &'a Combine,
    sources: &'a [ProfileSource],
}

#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("profile is not valid YAML for {PROFILE_FORMAT}: {0}")]
    Yaml(String),
    #[error("profile: {field}: {reason}")]
    Invalid { field: String, reason: String },
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ProfileError {
    ProfileError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Shortest exact text of a float, in exponent form when plain decimals would be long.
fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-3..1e6).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl DisturbanceProfile {
    /// The profile as YAML text; [`DisturbanceProfile::from_yaml`] reads it back bit-exactly.
    pub fn to_yaml(&self) -> String {
        let head = ProfileHead {
            format: &self.format,
            description: &self.description,
            created_by: &self.created_by,
            units: &self.units,
            options: &self.options,
            combine: &self.combine,
            sources: &self.sources,
        };
        let mut out = String::new();
        out.push_str(
            "# EOTS disturbance profile: band powers of the drone body angular rate (paper §2.2).\n\
             # Each row: selected_hz = upper band edge; representative_hz and bandwidth_hz by Eq. 1;\n\
             # averaged_power = band integral of the PSD / bandwidth, (rad/s)^2/Hz;\n\
             # amplitude_peak_rad_s = sqrt(averaged_power * bandwidth_hz) * sqrt(2) (Eq. 2).\n",
        );
        // serde_yaml_ng only fails on maps with non-string keys, which ProfileHead has none of.
        out.push_str(&serde_yaml_ng::to_string(&head).unwrap_or_default());
        out.push_str("axes:\n");
        for axis in BodyAxis::ALL {
            let p = self.axes.get(axis);
            let _ = writeln!(out, "  {}:", axis.name());
            let _ = writeln!(out, "    raw_rms_rad_s: {}", number(p.raw_rms_rad_s));
            out.push_str("    bands:\n");
            let cells: Vec<[String; 5]> = p
                .bands
                .iter()
                .map(|b| {
                    [
                        number(b.selected_hz),
                        number(b.representative_hz),
                        number(b.bandwidth_hz),
                        number(b.averaged_power),
                        number(b.amplitude_peak_rad_s),
                    ]
                })
                .collect();
            let width = |c: usize| cells.iter().map(|r| r[c].len()).max().unwrap_or(0);
            let w: Vec<usize> = (0..5).map(width).collect();
            for r in &cells {
                let _ = writeln!(
                    out,
                    "      - {{selected_hz: {:>w0$}, representative_hz: {:>w1$}, bandwidth_hz: {:>w2$}, averaged_power: {:>w3$}, amplitude_peak_rad_s: {:>w4$}}}",
                    r[0],
                    r[1],
                    r[2],
                    r[3],
                    r[4],
                    w0 = w[0],
                    w1 = w[1],
                    w2 = w[2],
                    w3 = w[3],
                    w4 = w[4]
                );
            }
        }
        out
    }

    /// Parse and validate a profile. Every refusal names the field and the reason.
    pub fn from_yaml(text: &str) -> Result<Self, ProfileError> {
        let mut p: DisturbanceProfile = serde_yaml_ng::from_str(text)
            .map_err(|e| ProfileError::Yaml(e.to_string().replace('\n', " ")))?;
        p.validate()?;
        Ok(p)
    }

    /// Check the invariants a reader relies on; restores each band's `lower_hz`.
    pub fn validate(&mut self) -> Result<(), ProfileError> {
        if self.format != PROFILE_FORMAT {
            return Err(invalid(
                "format",
                format!("expected '{PROFILE_FORMAT}', got '{}'", self.format),
            ));
        }
        let units = Units::default();
        if self.units != units {
            return Err(invalid(
                "units",
                format!(
                    "must be frequency: {}, averaged_power: {}, amplitude_peak: {}, rms: {}",
                    units.frequency, units.averaged_power, units.amplitude_peak, units.rms
                ),
            ));
        }
        for axis in BodyAxis::ALL {
            let name = axis.name();
            let p = self.axes.get_mut(axis);
            if !(p.raw_rms_rad_s.is_finite() && p.raw_rms_rad_s >= 0.0) {
                return Err(invalid(
                    format!("axes.{name}.raw_rms_rad_s"),
                    "must be finite and >= 0",
                ));
            }
            if p.bands.is_empty() {
                return Err(invalid(format!("axes.{name}.bands"), "no bands"));
            }
            if p.bands.len() > crate::bands::MAX_BANDS {
                return Err(invalid(
                    format!("axes.{name}.bands"),
                    format!(
                        "{} bands is more than the {} a band rule makes",
                        p.bands.len(),
                        crate::bands::MAX_BANDS
                    ),
                ));
            }
            let mut lower = 0.0;
            let mut variance = 0.0;
            for (i, b) in p.bands.iter_mut().enumerate() {
                let field = |f: &str| format!("axes.{name}.bands[{i}].{f}");
                let close =
                    |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-12);
                let finite = [
                    b.selected_hz,
                    b.representative_hz,
                    b.bandwidth_hz,
                    b.averaged_power,
                    b.amplitude_peak_rad_s,
                ]
                .iter()
                .all(|v| v.is_finite());
                if !finite {
                    return Err(invalid(field("*"), "values must be finite numbers"));
                }
                if b.selected_hz <= lower {
                    return Err(invalid(
                        field("selected_hz"),
                        format!(
                            "{} Hz is not above the previous edge {lower} Hz: bands must ascend",
                            b.selected_hz
                        ),
                    ));
                }
                if !close(b.bandwidth_hz, b.selected_hz - lower) {
                    return Err(invalid(
                        field("bandwidth_hz"),
                        format!(
                            "{} Hz disagrees with Eq. 1 ({} - {lower} Hz)",
                            b.bandwidth_hz, b.selected_hz
                        ),
                    ));
                }
                if !close(b.representative_hz, (b.selected_hz + lower) / 2.0) {
                    return Err(invalid(
                        field("representative_hz"),
                        format!(
                            "{} Hz is not the band midpoint (Eq. 1)",
                            b.representative_hz
                        ),
                    ));
                }
                if b.averaged_power < 0.0 {
                    return Err(invalid(field("averaged_power"), "must be >= 0"));
                }
                let a = peak_amplitude(b.averaged_power, b.bandwidth_hz);
                if !close(b.amplitude_peak_rad_s, a) {
                    return Err(invalid(
                        field("amplitude_peak_rad_s"),
                        format!(
                            "{} rad/s disagrees with Eq. 2 ({a} rad/s)",
                            b.amplitude_peak_rad_s
                        ),
                    ));
                }
                b.lower_hz = lower;
                lower = b.selected_hz;
                variance += b.averaged_power * b.bandwidth_hz;
            }
            let max = crate::sampling::MAX_BODY_RATE_RAD_S;
            if variance.sqrt() > max {
                return Err(invalid(
                    format!("axes.{name}.bands[*].averaged_power"),
                    format!(
                        "the bands add up to {:e} rad/s RMS, beyond the {max} rad/s any body turns (wrong units?)",
                        variance.sqrt()
                    ),
                ));
            }
        }
        let edges = |a: &AxisProfile| a.bands.iter().map(|b| b.selected_hz).collect::<Vec<_>>();
        if edges(&self.axes.roll) != edges(&self.axes.pitch)
            || edges(&self.axes.roll) != edges(&self.axes.yaw)
        {
            return Err(invalid(
                "axes",
                "roll, pitch and yaw must share the same band edges",
            ));
        }
        Ok(())
    }

    /// Highest band edge, Hz.
    pub fn fmax_hz(&self) -> f64 {
        self.axes.roll.bands.last().map_or(0.0, |b| b.selected_hz)
    }
}
