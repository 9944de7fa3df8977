//! The two-axis stabilization run of the paper's §2.4: the standardized disturbance of a
//! profile drives pan and tilt through their loops.

use crate::gimbal_config::{GimbalAxis, GimbalConfig};
use crate::gimbal_sim::{BaseRates, simulate_gimbal};
use crate::lti::Margins;
use crate::parallel::on_threads;
use crate::profile::DisturbanceProfile;
use crate::series::BodyAxis;
use crate::simulate::{AxisPointingSetup, AxisSummary, AxisTrace, SimError, simulate_axis_pointed};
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
    /// Margins of the pointing loop around it, when the config has one.
    pub pointing_margins: Option<Margins>,
}

/// The drone's rate about `body`, at the plant rate, one sample more than the run's periods.
pub fn body_rate(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
    body: BodyAxis,
) -> Result<Vec<f64>, SynthError> {
    let duration = config.simulation.duration_s + 1.0 / config.plant_rate_hz;
    Ok(synthesize(
        &profile.axes.get(body).bands,
        duration,
        config.plant_rate_hz,
        config.disturbance.seed,
        crate::streams::disturbance(body),
        config.disturbance.method,
    )?
    .samples)
}

/// The drone rate acting on `axis` in the per-axis model (its `base_axis`), at the plant rate.
pub fn base_rate(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
    axis: GimbalAxis,
) -> Result<Vec<f64>, SynthError> {
    body_rate(config, profile, config.axis(axis).base_axis)
}

/// Simulate both axes of `config` under `profile`: per axis, or in 3-D when the config has
/// `kinematics` (then roll is synthesized too). The axes (per axis: each one's synthesis and
/// run; in 3-D the three body rates' synthesis) go on threads of their own: each draws from
/// its own random streams, so the bits are those of one thread.
pub fn run(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
) -> Result<Vec<AxisRun>, StabilizationError> {
    match &config.kinematics {
        None => {
            let [pan, tilt] = on_threads(GimbalAxis::ALL, |axis| {
                let base = base_rate(config, profile, axis)?;
                run_axis(config, axis, &base)
            });
            Ok(vec![pan?, tilt?])
        }
        Some(_) => {
            let [roll, pitch, yaw] = body_rates(config, profile)?;
            run_with_body_rates(config, [&roll, &pitch, &yaw])
        }
    }
}

/// The drone's body rates [roll, pitch, yaw] at the plant rate, each synthesized on a thread.
pub fn body_rates(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
) -> Result<[Vec<f64>; 3], SynthError> {
    let [roll, pitch, yaw] = on_threads(BodyAxis::ALL, |b| body_rate(config, profile, b));
    Ok([roll?, pitch?, yaw?])
}

/// Simulate both axes driven by the drone's body rates (roll, pitch, yaw), sampled at the plant
/// rate — e.g. a flight log through [`resample_linear`]: in 3-D with `kinematics`, else each
/// axis on its `base_axis`.
pub fn run_with_body_rates(
    config: &GimbalConfig,
    body: [&[f64]; 3],
) -> Result<Vec<AxisRun>, StabilizationError> {
    let Some(k) = &config.kinematics else {
        let pick = |axis: GimbalAxis| body[config.axis(axis).base_axis.index()].to_vec();
        return run_with_base_rates(config, &[pick(GimbalAxis::Pan), pick(GimbalAxis::Tilt)]);
    };
    let loops = GimbalAxis::ALL.map(|a| config.axis_loop(a));
    let run = simulate_gimbal(
        [&loops[0], &loops[1]],
        k.joints(),
        BaseRates {
            roll: body[0],
            pitch: body[1],
            yaw: body[2],
        },
        &config.timing(),
        config.simulation.seed,
        GimbalAxis::ALL.map(crate::streams::gyro_noise),
        config.pointing_loop.as_ref(),
        config.isolator.as_ref(),
    )?;
    GimbalAxis::ALL
        .iter()
        .map(|&axis| {
            // The axis' trace in the LOS's terms: `los_rad` the 3-D LOS error in the axis'
            // sense, `joint_rad` the absolute encoder angle.
            let mut trace = run.axis(axis).clone();
            trace.los_rad = run.los_error_rad(axis).to_vec();
            trace.joint_rad = run
                .joints
                .iter()
                .map(|j| match axis {
                    GimbalAxis::Pan => j.pan_rad,
                    GimbalAxis::Tilt => j.tilt_rad,
                })
                .collect();
            axis_run(config, axis, trace)
        })
        .collect()
}

/// Simulate both axes driven by given base rates (pan, tilt), sampled at the plant rate, each
/// on its own (the per-axis model; each on a thread).
pub fn run_with_base_rates(
    config: &GimbalConfig,
    bases: &[Vec<f64>; 2],
) -> Result<Vec<AxisRun>, StabilizationError> {
    let [pan, tilt] = on_threads(GimbalAxis::ALL, |axis| {
        run_axis(config, axis, &bases[axis as usize])
    });
    Ok(vec![pan?, tilt?])
}

/// One axis of the per-axis model on `base`.
fn run_axis(
    config: &GimbalConfig,
    axis: GimbalAxis,
    base: &[f64],
) -> Result<AxisRun, StabilizationError> {
    let trace = simulate_axis_pointed(
        &config.axis_loop(axis),
        base,
        &config.timing(),
        config.simulation.seed,
        crate::streams::gyro_noise(axis),
        axis_pointing(config, axis),
        config.isolator.as_ref(),
    )?;
    axis_run(config, axis, trace)
}

/// The pointing loop of `axis` in the per-axis model of `config` (none without one): its
/// config and the random streams of the INS error about the axis' base axis and of the
/// tracker noise.
pub fn axis_pointing(config: &GimbalConfig, axis: GimbalAxis) -> Option<AxisPointingSetup<'_>> {
    config.pointing_loop.as_ref().map(|p| AxisPointingSetup {
        config: p,
        ins_stream: crate::streams::ins_error(config.axis(axis).base_axis),
        tracker_stream: crate::streams::tracker_noise(axis),
    })
}

fn axis_run(
    config: &GimbalConfig,
    axis: GimbalAxis,
    trace: AxisTrace,
) -> Result<AxisRun, StabilizationError> {
    let summary = trace.summary(
        config.simulation.settle_s,
        config.simulation.jitter_highpass_hz,
    )?;
    // The secant-corrected pan loop has the per-axis loop's gain at any tilt angle.
    let model = config.loop_model(axis);
    let design = &config.axis(axis).controller;
    Ok(AxisRun {
        axis,
        trace,
        summary,
        margins: model.margins(design),
        pointing_margins: config
            .pointing_loop
            .map(|p| model.pointing_margins(design, p.bandwidth_hz)),
    })
}

/// `samples` taken at `from_hz`, linearly interpolated onto `to_hz` for `duration_s` (plus the
/// closing sample the simulation needs). A flight log's rate is far below the plant's, so this
/// holds the drone's motion piecewise linear between log samples, adding no spectral content.
pub fn resample_linear(samples: &[f64], from_hz: f64, to_hz: f64, duration_s: f64) -> Vec<f64> {
    let n = (duration_s * to_hz).round() as usize + 1;
    let last = samples.len().saturating_sub(1);
    (0..n)
        .map(|i| {
            let pos = i as f64 * from_hz / to_hz;
            let k = (pos.floor() as usize).min(last.saturating_sub(1));
            let u = (pos - k as f64).clamp(0.0, 1.0);
            let a = samples.get(k).copied().unwrap_or(0.0);
            let b = samples.get(k + 1).copied().unwrap_or(a);
            a + u * (b - a)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_keeps_the_samples_and_interpolates_between() {
        let x = [0.0, 1.0, 4.0, 9.0];
        let y = resample_linear(&x, 1.0, 4.0, 3.0);
        assert_eq!(y.len(), 13);
        assert_eq!(y[0], 0.0);
        assert_eq!(y[4], 1.0);
        assert_eq!(y[8], 4.0);
        assert_eq!(y[12], 9.0);
        assert_eq!(y[6], 2.5);
    }
}
