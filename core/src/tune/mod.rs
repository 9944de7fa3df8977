//! Tuning: the controller corners and gain that minimize LOS jitter under a disturbance profile,
//! subject to the discrete loop's margins (with delay) and the torque limit.
//!
//! A compass (pattern) search in log-parameters — gain, PI corner, boost corner, lead zero, lead
//! pole/zero ratio — from the configured design: each step tries ×/÷ one factor per parameter,
//! keeps any improvement, and halves the factor when none helps. A candidate that violates a
//! margin is rejected before it is simulated, so most of the search costs only a frequency sweep.
//! Deterministic: the same config and seed give the same result.

pub mod robust;

use std::cell::Cell;

use serde::Serialize;

use crate::controller::RateController;
use crate::gimbal_config::{GimbalAxis, GimbalConfig};
use crate::lti::Margins;
use crate::profile::DisturbanceProfile;
use crate::simulate::{SimError, simulate_axis_pointed};
use crate::stabilization::axis_pointing;
use crate::stabilization::base_rate;
use crate::synth::SynthError;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TuneLimits {
    pub min_gain_margin_db: f64,
    pub min_phase_margin_deg: f64,
    /// Simulated time per evaluation, s (the settling time of the config is left out).
    pub evaluation_s: f64,
    pub max_evaluations: usize,
}

impl Default for TuneLimits {
    fn default() -> Self {
        TuneLimits {
            min_gain_margin_db: 6.0,
            min_phase_margin_deg: 40.0,
            evaluation_s: 20.0,
            max_evaluations: 300,
        }
    }
}

/// A design and how it does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Evaluated {
    pub controller: RateController,
    pub margins: Margins,
    pub los_rms_urad: f64,
    pub torque_peak_nm: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TuneResult {
    pub before: Evaluated,
    pub after: Evaluated,
    /// Candidates simulated / rejected by a margin before simulation.
    pub simulated: usize,
    pub rejected: usize,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TuneError {
    #[error(transparent)]
    Synth(#[from] SynthError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(
        "tune: the configured {axis} design violates the limits (gain margin {gm:.2} dB, phase margin {pm:.1}°, torque peak {torque:.4} N·m): start from a feasible design"
    )]
    InfeasibleStart {
        axis: &'static str,
        gm: f64,
        pm: f64,
        torque: f64,
    },
    #[error("tune: the set of plant variants is empty")]
    NoVariants,
    #[error("tune: a simulation thread panicked")]
    Panicked,
}

/// Search the design of `axis` under `profile`.
pub fn tune_axis(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
    axis: GimbalAxis,
    limits: &TuneLimits,
) -> Result<TuneResult, TuneError> {
    let mut cfg = config.clone();
    cfg.simulation.duration_s = limits.evaluation_s + cfg.simulation.settle_s;
    let base = base_rate(&cfg, profile, axis)?;
    let model = cfg.loop_model(axis);
    let torque_limit = cfg.axis(axis).actuator.torque_limit_nm;
    let margins_ok = |m: &Margins| {
        m.gain_margin_db >= limits.min_gain_margin_db
            && m.phase_margin_deg >= limits.min_phase_margin_deg
    };
    // Counters outside the closure that uses them.
    let (simulated, rejected) = (Cell::new(0usize), Cell::new(0usize));
    let evaluate = |c: RateController| -> Result<Option<Evaluated>, TuneError> {
        let margins = model.margins(&c);
        let mut axis_loop = cfg.axis_loop(axis);
        axis_loop.controller = c;
        if !margins_ok(&margins) {
            rejected.set(rejected.get() + 1);
            return Ok(None);
        }
        simulated.set(simulated.get() + 1);
        let trace = simulate_axis_pointed(
            &axis_loop,
            &base,
            &cfg.timing(),
            cfg.simulation.seed,
            crate::streams::gyro_noise(axis),
            axis_pointing(&cfg, axis),
            cfg.isolator.as_ref(),
        )?;
        let s = trace.summary(cfg.simulation.settle_s, cfg.simulation.jitter_highpass_hz)?;
        Ok(Some(Evaluated {
            controller: c,
            margins,
            los_rms_urad: s.los_rms_urad,
            torque_peak_nm: s.torque_peak_nm,
        }))
    };
    let start = cfg.axis(axis).controller;
    let before = match evaluate(start)? {
        Some(e) if e.torque_peak_nm < torque_limit => e,
        other => {
            let m = model.margins(&start);
            return Err(TuneError::InfeasibleStart {
                axis: axis.name(),
                gm: m.gain_margin_db,
                pm: m.phase_margin_deg,
                torque: other.map_or(f64::NAN, |e| e.torque_peak_nm),
            });
        }
    };
    let mut best = before;
    compass_search(
        start,
        cfg.loop_rate_hz / 2.0,
        &|| simulated.get() + rejected.get() >= limits.max_evaluations,
        &mut |c| {
            Ok(match evaluate(c)? {
                Some(e)
                    if e.torque_peak_nm < torque_limit && e.los_rms_urad < best.los_rms_urad =>
                {
                    best = e;
                    true
                }
                _ => false,
            })
        },
    )?;
    Ok(TuneResult {
        before,
        after: best,
        simulated: simulated.get(),
        rejected: rejected.get(),
    })
}

/// The pattern search both tuners share: from `start`, try ×/÷ one factor per parameter (gain,
/// PI corner, boost corner, lead zero with its pole, lead pole), keep any candidate `better`
/// says improves on the best so far, and halve the factor (in log) when none helps, down to 2 %,
/// or until `spent` says the evaluation budget is gone. A lead pole must stay above its zero and
/// below 0.9 × `nyquist_hz`.
pub(crate) fn compass_search(
    start: RateController,
    nyquist_hz: f64,
    spent: &dyn Fn() -> bool,
    better: &mut dyn FnMut(RateController) -> Result<bool, TuneError>,
) -> Result<(), TuneError> {
    let mut best = start;
    let mut factor: f64 = 1.6;
    while factor > 1.02 && !spent() {
        let mut improved = false;
        for param in 0..5 {
            for up in [true, false] {
                let k = if up { factor } else { 1.0 / factor };
                let mut c = best;
                match param {
                    0 => c.kp_nm_s_per_rad *= k,
                    1 if c.shape.has_integrator() => c.integrator_hz *= k,
                    2 if c.shape.has_boost() => c.boost_hz *= k,
                    3 if c.shape.has_lead() => {
                        let ratio = c.lead_pole_hz / c.lead_zero_hz;
                        c.lead_zero_hz *= k;
                        c.lead_pole_hz = c.lead_zero_hz * ratio;
                    }
                    4 if c.shape.has_lead() => c.lead_pole_hz *= k,
                    _ => continue,
                }
                if c.shape.has_lead()
                    && !(c.lead_pole_hz > c.lead_zero_hz && c.lead_pole_hz < 0.9 * nyquist_hz)
                {
                    continue;
                }
                if better(c)? {
                    best = c;
                    improved = true;
                }
                if spent() {
                    break;
                }
            }
        }
        if !improved {
            factor = factor.sqrt();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tuning_improves_a_detuned_design_within_the_limits() {
        let text = include_str!("../../../launch_configs/paper.yaml");
        let mut cfg = GimbalConfig::from_yaml(text).unwrap();
        cfg.simulation.settle_s = 1.0;
        // A timid pan design: a third of the gain, slow corners.
        let c = &mut cfg.pan.controller;
        c.kp_nm_s_per_rad /= 3.0;
        c.integrator_hz = 3.0;
        c.boost_hz = 1.0;
        let limits = TuneLimits {
            evaluation_s: 3.0,
            max_evaluations: 60,
            ..TuneLimits::default()
        };
        let profile = crate::paper::paper_profile();
        let r = tune_axis(&cfg, &profile, GimbalAxis::Pan, &limits).unwrap();
        assert!(r.after.los_rms_urad < 0.8 * r.before.los_rms_urad, "{r:?}");
        assert!(r.after.margins.gain_margin_db >= 6.0);
        assert!(r.after.margins.phase_margin_deg >= 40.0);
        assert!(r.after.torque_peak_nm < cfg.pan.actuator.torque_limit_nm);
        assert!(r.simulated + r.rejected <= 60);
        // Deterministic.
        assert_eq!(
            r,
            tune_axis(&cfg, &profile, GimbalAxis::Pan, &limits).unwrap()
        );
    }
}
