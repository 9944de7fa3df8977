//! `eots tune --robust`: gains that hold on a set of plants around the config's (issue 13):
//! inertia, friction, gyro noise and delay varied within the config's `robust_tuning` bounds
//! (or the defaults), the margins held on every variant, the worst case (or a percentile) of
//! the LOS jitter minimised. `--evaluate` only scores the config's gains over the same set.

use std::time::Instant;

use anyhow::{Result, bail};
use eots_core::gimbal_config::GimbalAxis;
use eots_core::tune::TuneLimits;
use eots_core::tune::robust::{
    Objective, SetEvaluation, evaluate_over_set, robust_tune_axis, variants,
};
use serde_json::{Value, json};

use crate::tune_cmd::{TuneArgs, write_tuned};

fn nominal_json(e: &SetEvaluation) -> Value {
    json!({
        "los_rms_urad": e.nominal.los_rms_urad,
        "gain_margin_db": e.nominal.gain_margin_db,
        "phase_margin_deg": e.nominal.phase_margin_deg,
        "torque_peak_nm": e.nominal.torque_peak_nm,
    })
}

fn worst_json(e: &SetEvaluation) -> Value {
    json!({
        "los_rms_urad": e.worst_case.los_rms_urad,
        "variant": e.worst_case.variant,
        "gain_margin_db": e.min_gain_margin_db,
        "phase_margin_deg": e.min_phase_margin_deg,
        "margins_held": e.margins_held,
        "objective_urad": e.objective_urad,
    })
}

pub fn run(args: &TuneArgs, limits: TuneLimits) -> Result<()> {
    let loaded = crate::gimbal_cmd::load_config(args.config.as_deref())?;
    let bounds = loaded.config.robust_tuning.unwrap_or_default();
    if args.variants == 0 {
        bail!("--variants must be at least 1");
    }
    let objective = match args.percentile {
        None => Objective::WorstCase,
        Some(p) if (0.0..=100.0).contains(&p) => Objective::Percentile(p),
        Some(p) => bail!("--percentile must be in [0, 100] (got {p})"),
    };
    let set = variants(&bounds, args.variants, args.seed);
    let started = Instant::now();
    let mut tuned = loaded.config.clone();
    let mut rows = Vec::new();
    let (mut gains, mut nominal, mut worst, mut before_nominal, mut before_worst) = (
        serde_json::Map::new(),
        serde_json::Map::new(),
        serde_json::Map::new(),
        serde_json::Map::new(),
        serde_json::Map::new(),
    );
    let mut counts = serde_json::Map::new();
    for axis in GimbalAxis::ALL {
        let configured = loaded.config.axis(axis).controller;
        let (before, after, simulated, rejected) = if args.evaluate {
            let e = evaluate_over_set(
                &loaded.config,
                &loaded.profile,
                axis,
                configured,
                &limits,
                &set,
                objective,
            )?;
            (e.clone(), e, 1, 0)
        } else {
            let r = robust_tune_axis(
                &loaded.config,
                &loaded.profile,
                axis,
                &limits,
                &set,
                objective,
            )?;
            (r.before, r.after, r.simulated, r.rejected)
        };
        tuned.axis_mut(axis).controller = after.controller;
        gains.insert(axis.name().into(), json!(after.controller));
        nominal.insert(axis.name().into(), nominal_json(&after));
        worst.insert(axis.name().into(), worst_json(&after));
        before_nominal.insert(axis.name().into(), nominal_json(&before));
        before_worst.insert(axis.name().into(), worst_json(&before));
        counts.insert(
            axis.name().into(),
            json!({"simulated": simulated, "rejected_by_margins": rejected}),
        );
        rows.push((axis, before, after));
    }
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(out) = &args.out
        && !args.evaluate
    {
        write_tuned(args, &mut tuned, out)?;
    }
    if args.json {
        println!(
            "{}",
            json!({
                "config": loaded.name, "limits": limits, "bounds": bounds, "seed": args.seed,
                "objective": objective, "evaluate_only": args.evaluate,
                "gains": gains, "nominal": nominal, "worst_case": worst,
                "before": {"nominal": before_nominal, "worst_case": before_worst},
                "search": counts, "variants": set, "wall_s": wall_s,
                "out": if args.evaluate { None } else { args.out.as_ref() },
            })
        );
        return Ok(());
    }
    println!(
        "{} {} over {} plant variants (seed {}; inertia ±{:.0} %, breakaway ±{:.0} %, Coulomb ±{:.0} %, viscous ±{:.0} %, gyro noise ×{}-{}, +{} sample of delay on half; {} s per variant), {:.1} s",
        if args.evaluate {
            "evaluated"
        } else {
            "robustly tuned"
        },
        loaded.name,
        set.len(),
        args.seed,
        bounds.inertia * 100.0,
        bounds.static_friction * 100.0,
        bounds.coulomb_friction * 100.0,
        bounds.viscous * 100.0,
        bounds.gyro_noise_min,
        bounds.gyro_noise_max,
        bounds.extra_delay_samples,
        limits.evaluation_s,
        wall_s
    );
    let line = |label: &str, e: &SetEvaluation| {
        vec![
            label.to_string(),
            format!("{:.4}", e.controller.kp_nm_s_per_rad),
            format!("{:.2}", e.nominal.los_rms_urad),
            format!("{:.2}", e.worst_case.los_rms_urad),
            format!("{}", e.worst_case.variant),
            format!("{:.2}", e.min_gain_margin_db),
            format!("{:.1}", e.min_phase_margin_deg),
            (if e.margins_held { "yes" } else { "NO" }).to_string(),
        ]
    };
    for (axis, before, after) in &rows {
        println!("\n{}", axis.name());
        let mut table = vec![line("configured", before)];
        if !args.evaluate {
            table.push(line("robust", after));
        }
        print!(
            "{}",
            crate::table::render(
                &[
                    "",
                    "kp_nm_s_per_rad",
                    "nominal_los_rms_urad",
                    "worst_los_rms_urad",
                    "worst_variant",
                    "min_gain_margin_db",
                    "min_phase_margin_deg",
                    "margins_held",
                ],
                &table
            )
        );
    }
    if let (Some(out), false) = (&args.out, args.evaluate) {
        println!("\ntuned config written to {}", out.display());
    }
    Ok(())
}
