//! `eots bode` and `eots simulate`: the controller shapes of Table 3 in frequency and in time
//! (paper §2.3-2.4), on a gimbal configuration.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use eots_core::controller::ControllerShape;
use eots_core::gimbal_config::{GimbalAxis, shape_from_key};
use eots_core::lti::{logspace_hz, low_frequency_type};
use eots_core::series::BodyAxis;
use eots_core::stabilization;
use serde_json::json;

use crate::args::ensure_parent;
use crate::plot::{self, BodeCurve};

pub use eots_io::LoadedConfig;

/// Read `path` (or the embedded paper config) and its profile, relative to the config's folder.
pub fn load_config(path: Option<&Path>) -> Result<LoadedConfig> {
    eots_io::load_gimbal_config(path).map_err(anyhow::Error::msg)
}

#[derive(Clone, Copy, ValueEnum)]
pub enum AxisArg {
    Pan,
    Tilt,
}

fn axes(arg: Option<AxisArg>) -> Vec<GimbalAxis> {
    match arg {
        None => GimbalAxis::ALL.to_vec(),
        Some(AxisArg::Pan) => vec![GimbalAxis::Pan],
        Some(AxisArg::Tilt) => vec![GimbalAxis::Tilt],
    }
}

#[derive(Args)]
pub struct BodeArgs {
    /// Gimbal configuration YAML (default: the embedded launch_configs/paper.yaml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Only this axis.
    #[arg(long, value_enum)]
    pub axis: Option<AxisArg>,
    /// Write a PNG: |θ_LOS/T_d| and phase of the five shapes (the paper's Figure 6).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run_bode(args: &BodeArgs) -> Result<()> {
    let loaded = load_config(args.config.as_deref())?;
    let cfg = &loaded.config;
    let freqs = logspace_hz(1e-2, cfg.loop_rate_hz / 2.0, 50);
    let mut out = BTreeMap::new();
    let mut groups = Vec::new();
    let mut curves_data: Vec<(GimbalAxis, ControllerShape, Vec<f64>, Vec<f64>)> = Vec::new();
    for axis in axes(args.axis) {
        let linear = cfg.linear_axis(axis);
        let model = cfg.loop_model(axis);
        let mut controllers = BTreeMap::new();
        for shape in ControllerShape::ALL {
            let design = eots_core::controller::RateController {
                shape,
                ..cfg.axis(axis).controller
            };
            let tf = design.disturbance_to_los(&linear);
            let base_tf = design.base_rate_to_los(&linear);
            let m = model.margins(&design);
            let ty = low_frequency_type(|f| tf.at_hz(f), m.crossover_hz.max(1.0));
            controllers.insert(
                shape.key(),
                json!({
                    "num": tf.num, "den": tf.den, "type": ty,
                    "gain_margin_db": m.gain_margin_db, "phase_margin_deg": m.phase_margin_deg,
                    "crossover_hz": m.crossover_hz, "peak_sensitivity": m.peak_sensitivity,
                    "phase_crossover_hz": m.phase_crossover_hz,
                    "base_rate_to_los": { "num": base_tf.num, "den": base_tf.den },
                }),
            );
            let response: Vec<_> = freqs.iter().map(|&f| tf.at_hz(f)).collect();
            let mag = response.iter().map(|v| 20.0 * v.norm().log10()).collect();
            let phase = response.iter().map(|v| v.arg() * 180.0 / PI).collect();
            curves_data.push((axis, shape, mag, phase));
        }
        out.insert(axis.name(), json!({ "controllers": controllers }));
    }
    if let Some(path) = &args.plot {
        for axis in axes(args.axis) {
            let curves: Vec<BodeCurve> = curves_data
                .iter()
                .filter(|(a, ..)| *a == axis)
                .enumerate()
                .map(|(i, (_, shape, mag, phase))| BodeCurve {
                    label: shape.paper_name(),
                    f_hz: &freqs,
                    magnitude_db: mag,
                    phase_deg: phase,
                    color: plot::PALETTE[i % plot::PALETTE.len()],
                })
                .collect();
            groups.push((axis.name(), curves));
        }
        plot::draw_bode(
            &ensure_parent(path)?,
            &format!(
                "Disturbance response θ_LOS/T_d of the Table 3 shapes ({})",
                loaded.name
            ),
            &groups,
        )?;
    }
    let report = json!({ "config": loaded.name, "axes": out });
    if args.json {
        println!("{report}");
        return Ok(());
    }
    for (axis, v) in &out {
        println!(
            "{axis} (discrete loop at {} Hz, {} sample delay)",
            cfg.loop_rate_hz, cfg.delay_samples
        );
        let rows: Vec<Vec<String>> = ControllerShape::ALL
            .iter()
            .map(|s| {
                let c = &v["controllers"][s.key()];
                let f = |k: &str| {
                    c[k].as_f64()
                        .map_or("inf".to_string(), |x| format!("{x:.2}"))
                };
                vec![
                    s.paper_name().to_string(),
                    format!(
                        "{}/{}",
                        c["num"].as_array().map_or(0, |a| a.len() - 1),
                        c["den"].as_array().map_or(0, |a| a.len() - 1)
                    ),
                    c["type"].to_string(),
                    f("gain_margin_db"),
                    f("phase_margin_deg"),
                    f("crossover_hz"),
                ]
            })
            .collect();
        print!(
            "{}",
            crate::table::render(
                &[
                    "controller",
                    "num/den order",
                    "type",
                    "gain_margin_db",
                    "phase_margin_deg",
                    "crossover_hz"
                ],
                &rows
            )
        );
    }
    if let Some(p) = &args.plot {
        println!("plot written to {}", p.display());
    }
    Ok(())
}

/// The gimbal config a run loads and what the command line changes in it (`simulate` and
/// `budget` share these).
#[derive(Args)]
pub struct RunConfigArgs {
    /// Gimbal configuration YAML (default: the embedded launch_configs/paper.yaml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Leave the config's pointing loop out: the rate loops alone (what the paper simulates),
    /// `los_rms_urad` then the jitter.
    #[arg(long)]
    pub no_pointing_loop: bool,
    /// Simulated time of a run, s (default: the config's).
    #[arg(long = "duration", value_name = "S")]
    pub duration_s: Option<f64>,
    /// Seed of the disturbance phases and every noise (default: the config's).
    #[arg(long)]
    pub seed: Option<u64>,
}

impl RunConfigArgs {
    /// The config with the command line's changes, not yet validated (a caller may change
    /// more first).
    pub fn load(&self) -> Result<LoadedConfig> {
        let mut loaded = load_config(self.config.as_deref())?;
        let cfg = &mut loaded.config;
        if self.no_pointing_loop {
            cfg.pointing_loop = None;
        }
        if let Some(d) = self.duration_s {
            cfg.simulation.duration_s = d;
        }
        if let Some(seed) = self.seed {
            cfg.simulation.seed = seed;
            cfg.disturbance.seed = seed;
        }
        Ok(loaded)
    }
}

#[derive(Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub run: RunConfigArgs,
    /// Controller shape on both axes instead of the configured one: p, pi, pi_lpf, pi_lead, pi_lpf_lead.
    #[arg(long)]
    pub controller: Option<String>,
    /// Drive the gimbal with a flight log's angular rate instead of the config's profile
    /// (MCAP, rosbag2, .db3, EuRoC CSV, PX4 ULog; pan and tilt take their configured body axes).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    #[command(flatten)]
    pub input: crate::args::InputArgs,
    /// Write the run at the loop rate: .mcap (the node suite's gyro, joint_states, effort and
    /// los_error topics) or .csv (t_s, then per axis LOS, rate, torque, friction, base rate).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a PNG of the LOS angle against time per axis (the paper's Figure 9).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run_simulate(args: &SimulateArgs) -> Result<()> {
    let mut loaded = args.run.load()?;
    let cfg = &mut loaded.config;
    if let Some(name) = &args.controller {
        let Some(shape) = shape_from_key(name) else {
            bail!("--controller '{name}': expected one of p, pi, pi_lpf, pi_lead, pi_lpf_lead");
        };
        for axis in GimbalAxis::ALL {
            cfg.axis_mut(axis).controller.shape = shape;
        }
    }
    cfg.validate().with_context(|| loaded.name.clone())?;
    if let Some(out) = args
        .out
        .as_ref()
        .filter(|o| !matches!(o.extension().and_then(|e| e.to_str()), Some("csv" | "mcap")))
    {
        bail!("{}: --out must end in .mcap or .csv", out.display());
    }
    let (runs, disturbance) = match &args.log {
        None => (
            stabilization::run(cfg, &loaded.profile)?,
            format!("profile of {}", loaded.name),
        ),
        Some(path) => {
            let log = eots_io::read_flight_log(path, &args.input.read_options(), &mut |_, _| {})?;
            let record =
                eots_core::sampling::regularize(&log.series, &args.input.sampling_policy())
                    .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            // The log's length bounds the run (less one sample, so interpolation never runs out).
            let available = record.duration_s() - 1.0 / record.sample_rate_hz;
            if args.run.duration_s.is_none() || cfg.simulation.duration_s > available {
                cfg.simulation.duration_s = available;
            }
            cfg.validate()
                .with_context(|| format!("{} with {}", loaded.name, path.display()))?;
            let [roll, pitch, yaw] = BodyAxis::ALL.map(|b| {
                stabilization::resample_linear(
                    record.axis(b),
                    record.sample_rate_hz,
                    cfg.plant_rate_hz,
                    cfg.simulation.duration_s,
                )
            });
            (
                stabilization::run_with_body_rates(cfg, [&roll, &pitch, &yaw])?,
                format!("{} ({}, {})", path.display(), log.format, log.source),
            )
        }
    };
    if let Some(out) = args
        .out
        .as_ref()
        .filter(|o| o.extension().is_some_and(|e| e == "mcap"))
    {
        crate::run_bag::write(&ensure_parent(out)?, &runs, cfg.loop_rate_hz)?;
    } else if let Some(out) = &args.out {
        write_trace_csv(&ensure_parent(out)?, &runs, cfg.loop_rate_hz)
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    if let Some(path) = &args.plot {
        let los: Vec<Vec<f64>> = runs
            .iter()
            .map(|r| r.trace.los_rad.iter().map(|v| v * 1e6).collect())
            .collect();
        let rows: Vec<(&str, &[f64], f64)> = runs
            .iter()
            .zip(&los)
            .map(|(r, l)| (r.axis.name(), l.as_slice(), cfg.loop_rate_hz))
            .collect();
        plot::draw_los(
            &ensure_parent(path)?,
            &format!("LOS response ({})", loaded.name),
            &rows,
        )?;
    }
    let shape = cfg.pan.controller.shape;
    let axes_json: BTreeMap<&str, serde_json::Value> = runs
        .iter()
        .map(|r| {
            let s = &r.summary;
            (
                r.axis.name(),
                json!({
                    "los_rms_urad": s.los_rms_urad, "los_peak_urad": s.los_peak_urad,
                    "los_rms_wideband_urad": s.los_rms_wideband_urad, "los_mean_urad": s.los_mean_urad,
                    "los_jitter_urad": s.los_jitter_urad, "los_drift_urad": s.los_drift_urad,
                    "jitter_highpass_hz": cfg.simulation.jitter_highpass_hz,
                    "torque_rms_nm": s.torque_rms_nm, "torque_peak_nm": s.torque_peak_nm,
                    "disturbance_rms_rad_s": s.disturbance_rms_rad_s,
                    "stuck_fraction": s.stuck_fraction,
                    "gain_margin_db": r.margins.gain_margin_db,
                    "phase_margin_deg": r.margins.phase_margin_deg,
                    "crossover_hz": r.margins.crossover_hz,
                    // The angle loop around the rate loop (null without one).
                    "pointing_loop": r.pointing_margins.map(|m| json!({
                        "gain_margin_db": m.gain_margin_db,
                        "phase_margin_deg": m.phase_margin_deg,
                        "crossover_hz": m.crossover_hz,
                    })),
                    "base_axis": cfg.axis(r.axis).base_axis.name(),
                    "remedies": cfg.axis(r.axis).remedies.names(),
                }),
            )
        })
        .collect();
    if args.json {
        println!(
            "{}",
            json!({
                "config": loaded.name, "controller": shape.key(), "disturbance": disturbance,
                "duration_s": cfg.simulation.duration_s, "settle_s": cfg.simulation.settle_s,
                "seed": cfg.simulation.seed, "axes": axes_json,
                "pointing_loop": cfg.pointing_loop.is_some(),
                // Disturbance-rejection remedies switched on, on either axis.
                "remedies": remedies_on(cfg),
                "kinematics": cfg.kinematics.map(|k| json!({
                    "model": "3d", "pan_rad": k.pan_rad, "tilt_rad": k.tilt_rad,
                })),
            })
        );
        return Ok(());
    }
    println!(
        "{} on {} driven by {}: {:.1} s ({:.1} s settling left out), seed {}",
        shape.paper_name(),
        loaded.name,
        disturbance,
        cfg.simulation.duration_s,
        cfg.simulation.settle_s,
        cfg.simulation.seed
    );
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let s = &r.summary;
            vec![
                format!("{} <- {}", r.axis.name(), cfg.axis(r.axis).base_axis.name()),
                format!("{:.4}", s.disturbance_rms_rad_s),
                format!("{:.1}", s.los_rms_urad),
                format!("{:.1}", s.los_peak_urad),
                format!("{:.5}", s.torque_rms_nm),
                format!("{:.5}", s.torque_peak_nm),
                format!("{:.2}", r.margins.gain_margin_db),
                format!("{:.1}", r.margins.phase_margin_deg),
            ]
        })
        .collect();
    if let Some(p) = &cfg.pointing_loop {
        println!(
            "pointing loop at {} Hz on the encoders and the INS{}: los_rms_urad is the whole pointing error; {}",
            p.bandwidth_hz,
            if p.tracker.is_some() {
                " with a video tracker"
            } else {
                ""
            },
            runs.iter()
                .map(|r| format!(
                    "{} jitter {:.1} µrad, drift {:.1} µrad",
                    r.axis.name(),
                    r.summary.los_jitter_urad,
                    r.summary.los_drift_urad
                ))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    print!(
        "{}",
        crate::table::render(
            &[
                "axis",
                "disturbance_rms_rad_s",
                "los_rms_urad",
                "los_peak_urad",
                "torque_rms_nm",
                "torque_peak_nm",
                "gain_margin_db",
                "phase_margin_deg"
            ],
            &rows
        )
    );
    Ok(())
}

/// The remedies switched on on either axis, each once, in the order [`AxisRemedies::names`]
/// lists them.
///
/// [`AxisRemedies::names`]: eots_core::remedies::AxisRemedies::names
fn remedies_on(cfg: &eots_core::gimbal_config::GimbalConfig) -> Vec<&'static str> {
    let mut on: Vec<&'static str> = Vec::new();
    for axis in GimbalAxis::ALL {
        for name in cfg.axis(axis).remedies.names() {
            if !on.contains(&name) {
                on.push(name);
            }
        }
    }
    if cfg.isolator.is_some() {
        on.push("isolator");
    }
    on
}

/// `simulate --out X.csv`: `t_s`, then per axis LOS, rate, torque, friction and base rate, one
/// row per loop period.
fn write_trace_csv(path: &Path, runs: &[stabilization::AxisRun], loop_rate_hz: f64) -> Result<()> {
    let mut out = csv::Writer::from_path(path)?;
    let mut header = vec!["t_s".to_string()];
    for r in runs {
        let a = r.axis.name();
        header.extend(
            [
                "los_rad",
                "rate_rad_s",
                "torque_nm",
                "friction_nm",
                "base_rate_rad_s",
            ]
            .map(|q| format!("{a}_{q}")),
        );
    }
    out.write_record(&header)?;
    for i in 0..runs[0].trace.los_rad.len() {
        out.write_field((i as f64 / loop_rate_hz).to_string())?;
        for r in runs {
            let t = &r.trace;
            for v in [
                t.los_rad[i],
                t.rate_rad_s[i],
                t.torque_nm[i],
                t.friction_nm[i],
                t.base_rate_rad_s[i],
            ] {
                out.write_field(v.to_string())?;
            }
        }
        out.write_record(None::<&[u8]>)?;
    }
    out.flush()?;
    Ok(())
}
