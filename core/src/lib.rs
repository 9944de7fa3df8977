//! Pure numerics for line-of-sight stabilization of drone-mounted EOTS gimbals.
//!
//! No ROS, no files: readers and nodes live in other crates and hand this one plain samples.
//! The pipeline of the paper's §2.2, end to end:
//!
//! ```
//! use eots_core::{paper, sampling, series::RateSeries, standardize, synth};
//!
//! // A standardized disturbance signal from the paper profile (Eq. 3), seeded.
//! let profile = paper::paper_profile();
//! let yaw = synth::synthesize(&profile.axes.yaw.bands, 200.0, 200.0, 7, 2,
//!                             synth::SynthMethod::Sines).unwrap();
//!
//! // Standardize it back: PSD, 25 bands by the 3/4 rule, Eqs. 1-2.
//! let mut log = RateSeries::default();
//! for (i, w) in yaw.samples.iter().enumerate() {
//!     log.push(i as i64 * 5_000_000, [0.0, 0.0, *w]);
//! }
//! let record = sampling::regularize(&log, &Default::default()).unwrap();
//! let axes = standardize::standardize_record(&record, &Default::default()).unwrap();
//! let yaw_profile = &axes[2].profile;
//! assert_eq!(yaw_profile.bands.len(), 25);
//! assert!((yaw_profile.raw_rms_rad_s - 0.0559).abs() < 0.002);
//! ```
//!
//! Modules, in pipeline order: [`series`] (samples as read), [`sampling`] (validation and
//! resampling), [`psd`] (Welch), [`bands`] (the 3/4 rule, Eqs. 1-2), [`standardize`],
//! [`combine`] (several flights), [`profile`] (the YAML profile), [`synth`] (Eq. 3 and
//! random-phase), [`stats`], [`paper`] (the paper's own tables).

pub mod bands;
pub mod combine;
pub mod controller;
pub mod gimbal_config;
pub mod identify;
pub mod lti;
pub mod paper;
pub mod plant;
pub mod profile;
pub mod psd;
pub mod rate_loop;
pub mod sampling;
pub mod series;
pub mod simulate;
pub mod stabilization;
pub mod standardize;
pub mod stats;
pub mod synth;
pub mod tune;
