//! `eots tune`: search the controller of each axis for the least LOS jitter under the profile,
//! within gain margin, phase margin and torque limits; report before and after.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use eots_core::gimbal_config::GimbalAxis;
use eots_core::stabilization;
use eots_core::tune::{TuneLimits, tune_axis};
use serde_json::json;

use crate::args::{ensure_parent, profile_for_written_config};
use crate::gimbal_cmd::load_config;

#[derive(Args)]
pub struct TuneArgs {
    /// Gimbal configuration YAML (default: the embedded launch_configs/paper.yaml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Smallest acceptable gain margin of the discrete loop with delay, dB.
    #[arg(long, default_value_t = 6.0)]
    pub min_gain_margin_db: f64,
    /// Smallest acceptable phase margin, degrees.
    #[arg(long, default_value_t = 40.0)]
    pub min_phase_margin_deg: f64,
    /// Simulated time per candidate, s.
    #[arg(long, default_value_t = 20.0)]
    pub evaluation_s: f64,
    /// Candidates per axis at most.
    #[arg(long, default_value_t = 300)]
    pub max_evaluations: usize,
    /// Write the config with the tuned controllers here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Tune against a set of plants around the config's (its `robust_tuning` bounds, or ±20 %
    /// inertia, ±50 % friction, gyro noise ×0.5-2, +1 sample of delay): the margins held on
    /// every variant, the worst-case LOS jitter minimised.
    #[arg(long)]
    pub robust: bool,
    /// With --robust: plants in the set (the nominal one included).
    #[arg(long, default_value_t = 32)]
    pub variants: usize,
    /// With --robust: seed of the variant draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// With --robust: minimise this percentile (0-100) of the set's LOS jitter instead of its
    /// worst case.
    #[arg(long, value_name = "P")]
    pub percentile: Option<f64>,
    /// With --robust: only score the config's gains over the set (no search).
    #[arg(long)]
    pub evaluate: bool,
}

pub fn run(args: &TuneArgs) -> Result<()> {
    let limits = TuneLimits {
        min_gain_margin_db: args.min_gain_margin_db,
        min_phase_margin_deg: args.min_phase_margin_deg,
        evaluation_s: args.evaluation_s,
        max_evaluations: args.max_evaluations,
    };
    if args.robust {
        return crate::tune_robust::run(args, limits);
    }
    let loaded = load_config(args.config.as_deref())?;
    let mut tuned = loaded.config.clone();
    // Each axis' search on a core of its own (independent: the same bits as one after the other).
    let searched = eots_core::parallel::on_threads(GimbalAxis::ALL, |axis| {
        tune_axis(&loaded.config, &loaded.profile, axis, &limits)
    });
    let mut results = Vec::new();
    for (axis, r) in GimbalAxis::ALL.into_iter().zip(searched) {
        let r = r?;
        tuned.axis_mut(axis).controller = r.after.controller;
        results.push((axis, r));
    }
    // Before/after over the config's full run, not the shorter evaluation runs.
    let full_before = stabilization::run(&loaded.config, &loaded.profile)?;
    let full_after = stabilization::run(&tuned, &loaded.profile)?;
    if let Some(out) = &args.out {
        write_tuned(args, &mut tuned, out)?;
    }
    let axes: serde_json::Map<String, serde_json::Value> = results
        .iter()
        .zip(full_before.iter().zip(&full_after))
        .map(|((axis, r), (b, a))| {
            (
                axis.name().to_string(),
                json!({
                    "before": { "controller": r.before.controller, "margins": r.before.margins,
                                "los_rms_urad": b.summary.los_rms_urad, "torque_peak_nm": b.summary.torque_peak_nm },
                    "after": { "controller": r.after.controller, "margins": r.after.margins,
                               "los_rms_urad": a.summary.los_rms_urad, "torque_peak_nm": a.summary.torque_peak_nm },
                    "simulated": r.simulated, "rejected_by_margins": r.rejected,
                }),
            )
        })
        .collect();
    if args.json {
        println!(
            "{}",
            json!({ "config": loaded.name, "limits": limits, "duration_s": loaded.config.simulation.duration_s, "axes": axes, "out": args.out })
        );
        return Ok(());
    }
    println!(
        "tuned {} (limits: gain margin >= {} dB, phase margin >= {}°, torque < limit; {} s per candidate)",
        loaded.name, limits.min_gain_margin_db, limits.min_phase_margin_deg, limits.evaluation_s
    );
    for ((axis, r), (b, a)) in results.iter().zip(full_before.iter().zip(&full_after)) {
        println!(
            "\n{} ({} candidates simulated, {} rejected by margins)",
            axis.name(),
            r.simulated,
            r.rejected
        );
        let row = |label: &str, e: &eots_core::tune::Evaluated, los: f64, torque: f64| {
            let c = &e.controller;
            vec![
                label.to_string(),
                format!("{:.4}", c.kp_nm_s_per_rad),
                format!("{:.2}", c.integrator_hz),
                format!("{:.2}", c.boost_hz),
                format!("{:.2}", c.lead_zero_hz),
                format!("{:.2}", c.lead_pole_hz),
                format!("{:.2}", e.margins.gain_margin_db),
                format!("{:.1}", e.margins.phase_margin_deg),
                format!("{:.1}", e.margins.crossover_hz),
                format!("{los:.2}"),
                format!("{torque:.5}"),
            ]
        };
        print!(
            "{}",
            crate::table::render(
                &[
                    "",
                    "kp_nm_s_per_rad",
                    "integrator_hz",
                    "boost_hz",
                    "lead_zero_hz",
                    "lead_pole_hz",
                    "gain_margin_db",
                    "phase_margin_deg",
                    "crossover_hz",
                    "los_rms_urad",
                    "torque_peak_nm"
                ],
                &[
                    row(
                        "before",
                        &r.before,
                        b.summary.los_rms_urad,
                        b.summary.torque_peak_nm
                    ),
                    row(
                        "after",
                        &r.after,
                        a.summary.los_rms_urad,
                        a.summary.torque_peak_nm
                    ),
                ]
            )
        );
    }
    if let Some(out) = &args.out {
        println!("\ntuned config written to {}", out.display());
    }
    Ok(())
}

/// Write `tuned` to `out`, its profile path still pointing where the config's did.
pub fn write_tuned(
    args: &TuneArgs,
    tuned: &mut eots_core::gimbal_config::GimbalConfig,
    out: &std::path::Path,
) -> Result<()> {
    // The profile path is relative to the config it came from: keep it pointing there.
    tuned.disturbance.profile =
        profile_for_written_config(&tuned.disturbance.profile, args.config.as_deref());
    std::fs::write(ensure_parent(out)?, tuned.to_yaml())
        .with_context(|| format!("{}: cannot write", out.display()))
}
