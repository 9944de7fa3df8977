//! `eots budget`: where the LOS error comes from, per source and per disturbance band, and the
//! loop bandwidth a noisy gyro allows (`eots_core::budget`).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use eots_core::budget::{self, AxisBudget, BandwidthSweep};
use serde_json::json;

use crate::args::ensure_parent;
use crate::gimbal_cmd::RunConfigArgs;

#[derive(Args)]
pub struct BudgetArgs {
    #[command(flatten)]
    pub run: RunConfigArgs,
    /// Factors of the bandwidth sweep: both rate loops' gain and corners scaled by each, from
    /// 1/F to F, this many (0: no sweep).
    #[arg(long, value_name = "N", default_value_t = 13)]
    pub sweep_points: usize,
    /// The sweep's widest factor F.
    #[arg(long, value_name = "F", default_value_t = 3.0)]
    pub sweep_span: f64,
    /// Write a PNG: the sources and the bands of each axis.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object on stdout instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &BudgetArgs) -> Result<()> {
    let loaded = args.run.load()?;
    let cfg = &loaded.config;
    cfg.validate().with_context(|| loaded.name.clone())?;
    if !(args.sweep_span >= 1.0 && args.sweep_span.is_finite()) {
        anyhow::bail!("--sweep-span {}: must be at least 1", args.sweep_span);
    }
    let budgets = budget::budget(cfg, &loaded.profile)?;
    let sweeps = if args.sweep_points > 0 {
        let scales = budget::log_scales(
            1.0 / args.sweep_span,
            args.sweep_span,
            args.sweep_points.max(2),
        );
        budget::bandwidth_sweep(cfg, &loaded.profile, &scales)?
    } else {
        Vec::new()
    };
    if let Some(path) = &args.plot {
        crate::plot::draw_budget(
            &ensure_parent(path)?,
            &format!("LOS error budget ({})", loaded.name),
            &budgets,
        )?;
    }
    if args.json {
        let axes: BTreeMap<&str, serde_json::Value> = budgets
            .iter()
            .map(|b| {
                let mut v = serde_json::to_value(b).unwrap_or_default();
                v["closure"] = json!(b.closure());
                v["noise_limited_optimum"] = sweeps
                    .iter()
                    .find(|s| s.axis == b.axis)
                    .map_or(serde_json::Value::Null, |s| json!(s));
                (b.axis.name(), v)
            })
            .collect();
        println!(
            "{}",
            json!({
                "config": loaded.name,
                "duration_s": cfg.simulation.duration_s,
                "settle_s": cfg.simulation.settle_s,
                "seed": cfg.simulation.seed,
                "pointing_loop": cfg.pointing_loop.is_some(),
                "figure": figure_name(cfg.pointing_loop.is_some(), cfg.simulation.jitter_highpass_hz),
                "axes": axes,
            })
        );
        return Ok(());
    }
    println!(
        "LOS error budget of {}: {} ({:.1} s runs, {:.1} s settling left out, seed {}); each source alone, the delay as what it adds",
        loaded.name,
        figure_name(
            cfg.pointing_loop.is_some(),
            cfg.simulation.jitter_highpass_hz
        ),
        cfg.simulation.duration_s,
        cfg.simulation.settle_s,
        cfg.simulation.seed
    );
    for b in &budgets {
        print_axis(b, sweeps.iter().find(|s| s.axis == b.axis));
    }
    if let Some(p) = &args.plot {
        println!("plot written to {}", p.display());
    }
    Ok(())
}

fn figure_name(pointing_loop: bool, highpass_hz: f64) -> String {
    if pointing_loop {
        "the whole pointing error (RMS about zero)".into()
    } else if highpass_hz > 0.0 {
        format!("the jitter above {highpass_hz} Hz")
    } else {
        "the jitter about the mean".into()
    }
}

fn print_axis(b: &AxisBudget, sweep: Option<&BandwidthSweep>) {
    println!(
        "\n{}: total {:.2} µrad; the sources' squares add up to {:.1} % of its square; dominant: {}, band {:.2}-{:.2} Hz",
        b.axis.name(),
        b.total_urad,
        100.0 * b.closure(),
        b.dominant_source,
        b.dominant_band[0],
        b.dominant_band[1]
    );
    let rows: Vec<Vec<String>> = b
        .sources
        .iter()
        .map(|s| {
            vec![
                s.name.to_string(),
                format!("{:.2}", s.urad),
                format!("{:.1}", 100.0 * s.share),
                s.frequency_response_urad
                    .map_or("-".into(), |f| format!("{f:.2}")),
            ]
        })
        .collect();
    print!(
        "{}",
        crate::table::render(
            &["source", "urad", "share_pct", "frequency_response_urad"],
            &rows
        )
    );
    // The bands that carry most of it, largest first, until 95 % of the square.
    let mut bands = b.bands.clone();
    bands.sort_by(|x, y| y.urad.total_cmp(&x.urad));
    let total2: f64 = b.bands.iter().map(|x| x.urad * x.urad).sum();
    let mut shown = 0.0;
    let mut rows = Vec::new();
    for band in &bands {
        if shown >= 0.95 * total2 || rows.len() >= 8 {
            break;
        }
        shown += band.urad * band.urad;
        rows.push(vec![
            format!("{:.2}", band.low_hz),
            format!("{:.2}", band.high_hz),
            format!("{:.2}", band.urad),
            format!("{:.1}", 100.0 * band.urad * band.urad / total2.max(1e-300)),
        ]);
    }
    print!(
        "{}",
        crate::table::render(&["low_hz", "high_hz", "urad", "share_pct"], &rows)
    );
    if let Some(s) = sweep {
        match s.optimum {
            Some(o) => println!(
                "bandwidth sweep (gains and corners scaled together): least total {:.2} µrad at crossover {:.1} Hz (x{:.2} of the config's loop; GM {:.1} dB, PM {:.1}°), among the loops with GM >= 6 dB and PM >= 40°",
                o.total_urad, o.crossover_hz, o.scale, o.gain_margin_db, o.phase_margin_deg
            ),
            None => println!("bandwidth sweep: no loop of the sweep has GM >= 6 dB and PM >= 40°"),
        }
        if let Some(l) = s.least {
            if s.noise_limited {
                println!(
                    "noise-limited optimum, margins aside: {:.2} µrad at crossover {:.1} Hz (x{:.2}); faster loops pass more gyro noise than they reject disturbance",
                    l.total_urad, l.crossover_hz, l.scale
                );
            } else {
                println!(
                    "no noise-limited optimum within stability: the fastest stable loop of the sweep ({:.1} Hz, GM {:.1} dB) was still the best, {:.2} µrad",
                    l.crossover_hz, l.gain_margin_db, l.total_urad
                );
            }
        }
        let rows: Vec<Vec<String>> = s
            .points
            .iter()
            .map(|p| {
                vec![
                    format!("{:.2}", p.scale),
                    format!("{:.1}", p.crossover_hz),
                    format!("{:.1}", p.gain_margin_db),
                    format!("{:.1}", p.phase_margin_deg),
                    format!("{:.2}", p.total_urad),
                    format!("{:.2}", p.gyro_noise_urad),
                ]
            })
            .collect();
        print!(
            "{}",
            crate::table::render(
                &[
                    "scale",
                    "crossover_hz",
                    "gain_margin_db",
                    "phase_margin_deg",
                    "total_urad",
                    "gyro_noise_urad"
                ],
                &rows
            )
        );
    }
}
