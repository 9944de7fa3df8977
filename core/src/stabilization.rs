//! The two-axis stabilization run of the paper's §2.4: the standardized disturbance of a
//! profile drives pan and tilt through their loops.

use crate::gimbal_config::{GimbalAxis, GimbalConfig};
use crate::lti::Margins;
use crate::profile::DisturbanceProfile;
use crate::simulate::{AxisSummary, AxisTrace, SimError, simulate_axis};
use crate::synth::{SynthError, synthesize};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StabilizationError {
    #[error(transparent)]
    Synth(#[from] SynthError),
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// One axis of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisRun {
    pub axis: GimbalAxis,
    pub trace: AxisTrace,
    pub summary: AxisSummary,
    /// Margins of the discrete loop with delay and gyro filter.
    pub margins: Margins,
}

/// The drone rate acting on `axis`, at the plant rate, one sample more than the run's periods.
pub fn base_rate(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
    axis: GimbalAxis,
) -> Result<Vec<f64>, SynthError> {
    let a = config.axis(axis);
    let duration = config.simulation.duration_s + 1.0 / config.plant_rate_hz;
    Ok(synthesize(
        &profile.axes.get(a.base_axis).bands,
        duration,
        config.plant_rate_hz,
        config.disturbance.seed,
        a.base_axis.index() as u64,
        config.disturbance.method,
    )?
    .samples)
}

/// Simulate both axes of `config` under `profile`.
pub fn run(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
) -> Result<Vec<AxisRun>, StabilizationError> {
    GimbalAxis::ALL
        .iter()
        .map(|&axis| {
            let base = base_rate(config, profile, axis)?;
            // Gyro noise streams 16, 17: apart from the disturbance's per-body-axis streams.
            let trace = simulate_axis(
                &config.axis_loop(axis),
                &base,
                &config.timing(),
                config.simulation.seed,
                16 + axis as u64,
            )?;
            let summary = trace.summary(
                config.simulation.settle_s,
                config.simulation.jitter_highpass_hz,
            )?;
            let margins = config
                .loop_model(axis)
                .margins(&config.axis(axis).controller);
            Ok(AxisRun {
                axis,
                trace,
                summary,
                margins,
            })
        })
        .collect()
}
