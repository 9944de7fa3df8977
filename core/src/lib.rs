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
//! [`axis_profile`] (one axis' bands), [`combine`] (several flights), [`profile`] (the YAML
//! profile), [`synth`] (Eq. 3 and random-phase), [`streams`] (which random stream draws what),
//! [`stats`], [`paper`] (the paper's own tables); then the loop: [`lti`], [`controller`],
//! [`plant`], [`rate_loop`], [`simulate`], [`kinematics`] and [`gimbal_sim`] (the two-axis gimbal in 3-D), [`pointing`] (the
//! angle loop around the rate loop), [`remedies`] (disturbance rejection beyond the loop gain),
//! [`los_statistics`], [`stability`], [`stabilization`], [`gimbal_config`], [`identify`],
//! [`tune`], [`budget`] (where the LOS error comes from).
//!
//! # The paper, item by item
//!
//! | Paper | What it is | Here |
//! |---|---|---|
//! | §2.1 | flight acquisition, 0-100 Hz | [`series::RateSeries`], [`sampling::regularize`] |
//! | Eq. 1 | band width and representative frequency | [`bands::BandRule::bands`], [`bands::Band::representative_hz`], [`axis_profile::BandPower::new`] |
//! | Eq. 2 | peak amplitude from averaged power | [`bands::peak_amplitude`] |
//! | Eq. 3 | standardized signal, sum of sines with random phases | [`synth::synthesize`] ([`synth::SynthMethod::Sines`]), [`synth::SineStream`] |
//! | Table 1 | band power of the standardized profile | [`paper::TABLE1_PRINTED`], [`paper::table1_completed`] |
//! | Table 2 | raw vs standardized RMS per axis | [`paper::TABLE2_RAW_RMS_RAD_S`], [`standardize::standardize_record`] |
//! | Table 3 | the five controller shapes and their θ_LOS/T_d | [`controller::ControllerShape`], [`controller::RateController::disturbance_to_los`] |
//! | Table 4 | inertia, static and viscous friction per axis | [`paper::TABLE4`], [`plant::AxisPlant`], `launch_configs/paper.yaml` |
//! | Eq. 4 | inertia from a sine test | [`identify::eq4_inertia_kg_m2`] |
//! | Eq. 5 | static friction from the breakaway current | [`identify::eq5_static_friction_nm`] |
//! | Fig. 7 | plant with friction in the PI(LPF) LEAD rate loop | [`plant::FixedStep`], [`rate_loop::DiscreteRateController`], [`simulate::simulate_axis`] |
//! | Table 5 | LOS RMS, µrad (pan 46, tilt 107) | [`paper::TABLE5_LOS_RMS_URAD`], [`stabilization::run`], [`los_statistics::LosStatistics`] |
//!
//! Beyond the paper: margins and the stability verdict ([`lti::stability_margins`],
//! [`stability::loop_is_stable`]), the gyro model ([`simulate::GyroModel`]), the tuner
//! ([`tune`]).

pub mod axis_profile;
pub mod bands;
pub mod budget;
pub mod combine;
pub mod controller;
pub mod gimbal_config;
pub mod gimbal_controller;
pub mod gimbal_sim;
pub mod identify;
pub mod isolator;
pub mod kinematics;
pub mod los_statistics;
pub mod lti;
pub mod paper;
pub mod parallel;
pub mod plant;
pub mod pointing;
pub mod profile;
pub mod psd;
pub mod rate_loop;
pub mod remedies;
pub mod sampling;
pub mod series;
pub mod simulate;
pub mod stability;
pub mod stabilization;
pub mod standardize;
pub mod stats;
pub mod streams;
pub mod synth;
pub mod tune;
