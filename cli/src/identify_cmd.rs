//! `eots identify`: inertia and friction of an axis from a motor experiment (paper Eqs. 4-5).
//!
//! The experiment file is CSV: a comment line `# torque_constant_nm_per_a: K`, a header
//! `record,test,t_s,current_a,rate_rad_s`, then one row per sample; `test` is `sawtooth` or
//! `sine`, `record` numbers each contiguous test run. `--generate` writes such a file from the
//! simulated plant of a config, so the round trip can be checked.
//!
//! `--live` and bags of a bench experiment: [`crate::identify_live`].

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use eots_core::gimbal_config::GimbalAxis;
use eots_core::identify::sequencer::BenchPlan;
use eots_core::identify::{
    Experiment, ExperimentPlan, TestKind, TestRecord, identify, run_experiments,
};
use eots_io::{CsvLine, CsvLineError, CsvLines};
use serde_json::json;

use crate::args::ensure_parent;
use crate::gimbal_cmd::load_config;

#[derive(Args)]
pub struct IdentifyArgs {
    /// Experiment: a motor experiment CSV, or a bag (MCAP, db3, rosbag2 folder) of a bench
    /// experiment's `identification/samples` (what `--live` records).
    #[arg(required_unless_present_any = ["generate", "live"])]
    pub experiment: Option<PathBuf>,
    /// Instead: run the experiments on the simulated plant of --config and write them here.
    #[arg(long, value_name = "OUT.csv")]
    pub generate: Option<PathBuf>,
    /// With --generate: gimbal configuration (default: the embedded paper config).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The axis: with --generate the one whose plant runs the experiments (default pan); with
    /// --live the ones identified, in turn (default both).
    #[arg(long, value_enum)]
    pub axis: Option<IdentifyAxis>,
    /// Identify through the node suite: start the `identifier` node (and, with --config, a
    /// simulated plant of that config as the "unknown" gimbal, in lockstep on a bench), record the
    /// experiment, write the identified config to --out. Without --config it talks to whatever
    /// plant answers on the topics (a real gimbal), on the wall clock, and starts none.
    #[arg(long)]
    pub live: bool,
    /// With --live: the nominal config the experiments are sized from (expected inertia and
    /// friction, torque limits); also the base of the written config. Default: the embedded
    /// paper config.
    #[arg(long, value_name = "NOMINAL.yaml")]
    pub nominal: Option<PathBuf>,
    /// With --live: where the identified gimbal config goes (the nominal config with the
    /// identified inertia, friction and gyro noise density).
    #[arg(long, value_name = "OUT.yaml")]
    pub out: Option<PathBuf>,
    /// With --live: abort beyond this gyro rate, rad/s.
    #[arg(long, value_name = "RAD_S", default_value_t = BenchPlan::DEFAULT.max_rate_rad_s)]
    pub max_rate_rad_s: f64,
    /// With --live: abort when a joint moves further than this from where it started, rad
    /// (a plan whose rate holds would travel further is refused before it starts).
    #[arg(long, value_name = "RAD", default_value_t = BenchPlan::DEFAULT.max_angle_rad)]
    pub max_angle_rad: f64,
    /// With --live: clamp every command to this, N·m (default: the nominal torque limit).
    #[arg(long, value_name = "NM")]
    pub max_torque_nm: Option<f64>,
    /// With --live: at rest first (gyro bias and noise density), s.
    #[arg(long, value_name = "S", default_value_t = BenchPlan::DEFAULT.rest_s)]
    pub rest_s: f64,
    /// With --live: the fastest constant-rate hold, rad/s (the others 1/2, 1/4, 1/8 of it);
    /// each travels this times --hold-s out and back: lower it for a gimbal of short travel.
    #[arg(long, value_name = "RAD_S", default_value_t = BenchPlan::DEFAULT.hold_max_rate_rad_s)]
    pub hold_max_rate_rad_s: f64,
    /// With --live: each rate hold, each way, s.
    #[arg(long, value_name = "S", default_value_t = BenchPlan::DEFAULT.hold_s)]
    pub hold_s: f64,
    /// With --live: folder of the node executables (default: $EOTS_NODE_DIR, else beside this
    /// `eots` binary).
    #[arg(long, value_name = "DIR")]
    pub node_dir: Option<PathBuf>,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn write_experiment(path: &Path, exp: &Experiment) -> Result<()> {
    let write = || -> Result<()> {
        let mut file = std::io::BufWriter::new(std::fs::File::create(ensure_parent(path)?)?);
        writeln!(
            file,
            "# eots motor experiment\n# torque_constant_nm_per_a: {}",
            exp.torque_constant_nm_per_a
        )?;
        let mut out = csv::Writer::from_writer(file);
        out.write_record(["record", "test", "t_s", "current_a", "rate_rad_s"])?;
        for (k, r) in exp.records.iter().enumerate() {
            for (i, (c, w)) in r.current_a.iter().zip(&r.rate_rad_s).enumerate() {
                out.write_record([
                    k.to_string(),
                    r.kind.name().to_string(),
                    (i as f64 / r.sample_rate_hz).to_string(),
                    c.to_string(),
                    w.to_string(),
                ])?;
            }
        }
        out.flush()?;
        Ok(())
    };
    write().with_context(|| format!("{}: cannot write", path.display()))
}

/// A record as read, before its sampling is checked.
struct RawRecord {
    id: usize,
    kind: TestKind,
    t_s: Vec<f64>,
    current_a: Vec<f64>,
    rate_rad_s: Vec<f64>,
}

fn read_experiment(path: &Path) -> Result<Experiment> {
    let file =
        std::fs::File::open(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let name = path.display();
    let mut kt = None;
    let mut records: Vec<RawRecord> = Vec::new();
    let mut header_seen = false;
    let mut lines = CsvLines::new(file);
    loop {
        let next = lines.next_line().map_err(|e| match e {
            CsvLineError::Io(err) => anyhow::anyhow!("{name}: cannot read: {err}"),
            CsvLineError::NotUtf8 { line } => {
                anyhow::anyhow!("{name}: line {line}: not UTF-8 text")
            }
        })?;
        let Some(row) = next else { break };
        let line_no = row.line;
        let cells = match row.content {
            CsvLine::Comment(comment) => {
                if let Some(v) = comment.strip_prefix("torque_constant_nm_per_a:") {
                    kt = Some(v.trim().parse::<f64>().map_err(|_| {
                        anyhow::anyhow!(
                            "{name}: line {line_no}: torque constant '{}' is not a number",
                            v.trim()
                        )
                    })?);
                }
                continue;
            }
            CsvLine::Fields(cells) => cells,
        };
        if !header_seen {
            if cells
                .iter()
                .ne(["record", "test", "t_s", "current_a", "rate_rad_s"])
            {
                bail!(
                    "{name}: line {line_no}: expected the header 'record,test,t_s,current_a,rate_rad_s'"
                );
            }
            header_seen = true;
            continue;
        }
        if cells.len() != 5 {
            bail!("{name}: line {line_no}: {} fields, expected 5", cells.len());
        }
        let num = |i: usize, what: &str| -> Result<f64> {
            let v: f64 = cells[i].parse().map_err(|_| {
                anyhow::anyhow!(
                    "{name}: line {line_no}: {what} '{}' is not a number",
                    &cells[i]
                )
            })?;
            if !v.is_finite() {
                bail!("{name}: line {line_no}: {what} is {v}");
            }
            Ok(v)
        };
        let record: usize = cells[0].parse().map_err(|_| {
            anyhow::anyhow!(
                "{name}: line {line_no}: record '{}' is not an integer",
                &cells[0]
            )
        })?;
        let kind = match &cells[1] {
            "sawtooth" => TestKind::Sawtooth,
            "sine" => TestKind::Sine,
            other => bail!("{name}: line {line_no}: test '{other}' is neither sawtooth nor sine"),
        };
        let (t, c, w) = (num(2, "t_s")?, num(3, "current_a")?, num(4, "rate_rad_s")?);
        match records.last_mut() {
            Some(r) if r.id == record => {
                if r.kind != kind {
                    bail!("{name}: line {line_no}: record {record} changes its test kind");
                }
                if t <= *r.t_s.last().unwrap_or(&f64::NEG_INFINITY) {
                    bail!("{name}: line {line_no}: t_s does not increase within record {record}");
                }
                r.t_s.push(t);
                r.current_a.push(c);
                r.rate_rad_s.push(w);
            }
            _ => records.push(RawRecord {
                id: record,
                kind,
                t_s: vec![t],
                current_a: vec![c],
                rate_rad_s: vec![w],
            }),
        }
    }
    let Some(kt) = kt else {
        bail!("{name}: no '# torque_constant_nm_per_a: K' line");
    };
    let records = records
        .into_iter()
        .map(|r| {
            let RawRecord {
                id: record,
                kind,
                t_s: t,
                current_a: c,
                rate_rad_s: w,
            } = r;
            if t.len() < 3 {
                bail!("{name}: record {record} has fewer than 3 samples");
            }
            let span = t[t.len() - 1] - t[0];
            let rate = (t.len() - 1) as f64 / span;
            let worst = t
                .windows(2)
                .map(|p| ((p[1] - p[0]) * rate - 1.0).abs())
                .fold(0.0, f64::max);
            if worst > 0.01 {
                bail!(
                    "{name}: record {record} is not uniformly sampled (an interval is {:.1} % off)",
                    worst * 100.0
                );
            }
            Ok(TestRecord {
                kind,
                sample_rate_hz: rate,
                current_a: c,
                rate_rad_s: w,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Experiment {
        torque_constant_nm_per_a: kt,
        records,
    })
}

/// `--axis` of `eots identify`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum IdentifyAxis {
    Pan,
    Tilt,
    Both,
}

impl IdentifyAxis {
    pub fn axes(self) -> Vec<GimbalAxis> {
        match self {
            IdentifyAxis::Pan => vec![GimbalAxis::Pan],
            IdentifyAxis::Tilt => vec![GimbalAxis::Tilt],
            IdentifyAxis::Both => GimbalAxis::ALL.to_vec(),
        }
    }
}

pub fn run(args: &IdentifyArgs) -> Result<()> {
    if args.live {
        return crate::identify_live::run_live(args);
    }
    if let Some(out) = &args.generate {
        let loaded = load_config(args.config.as_deref())?;
        let axis = match args.axis {
            None | Some(IdentifyAxis::Pan) => GimbalAxis::Pan,
            Some(IdentifyAxis::Tilt) => GimbalAxis::Tilt,
            Some(IdentifyAxis::Both) => bail!("--generate runs one axis: --axis pan or tilt"),
        };
        let a = loaded.config.axis(axis);
        let kt = a.actuator.torque_constant_nm_per_a;
        // Sawtooth to 3× breakaway over 4 s, sines at 0.5/1/2 Hz with 40× breakaway torque.
        let plan = ExperimentPlan {
            torque_constant_nm_per_a: kt,
            sample_rate_hz: loaded.config.plant_rate_hz,
            sine_hz: [0.5, 1.0, 2.0],
            sine_current_a: 40.0 * a.plant.friction.static_nm / kt,
            sawtooth_peak_a: 3.0 * a.plant.friction.static_nm / kt,
            sawtooth_ramp_s: 4.0,
            sawtooth_repeats: 4,
        };
        let exp = run_experiments(&a.plant, &plan);
        write_experiment(out, &exp)?;
        let truth = json!({
            "generated": out.display().to_string(), "config": loaded.name, "axis": axis.name(),
            "true": { "inertia_kg_m2": a.plant.inertia_kg_m2, "static_friction_nm": a.plant.friction.static_nm,
                      "viscous_nm_s_per_rad": a.plant.friction.viscous_nm_s_per_rad,
                      "coulomb_friction_nm": a.plant.friction.coulomb_nm },
        });
        if args.json {
            println!("{truth}");
        } else {
            println!(
                "experiment of the simulated {} plant written to {}",
                axis.name(),
                out.display()
            );
        }
        return Ok(());
    }
    let Some(path) = &args.experiment else {
        bail!("give an EXPERIMENT file, --generate OUT.csv or --live");
    };
    if crate::identify_live::is_bag(path) {
        return crate::identify_live::run_bag(path, args);
    }
    let exp = read_experiment(path)?;
    let id = identify(&exp).with_context(|| path.display().to_string())?;
    if args.json {
        let mut v = serde_json::to_value(id)?;
        v["experiment"] = json!(path.display().to_string());
        v["records"] = json!(exp.records.len());
        println!("{v}");
        return Ok(());
    }
    println!(
        "identified from {} ({} records):",
        path.display(),
        exp.records.len()
    );
    println!(
        "  inertia_kg_m2          {:.6e}  (Eq. 4; spread over frequencies {:.2} %)",
        id.inertia_kg_m2,
        id.inertia_spread * 100.0
    );
    println!(
        "  static_friction_nm     {:.6e}  (Eq. 5; max of {} breakaways)",
        id.static_friction_nm, id.breakaways
    );
    println!(
        "  viscous_nm_s_per_rad   {:.6e}  (least squares)",
        id.viscous_nm_s_per_rad
    );
    println!(
        "  coulomb_friction_nm    {:.6e}  (least squares)",
        id.coulomb_friction_nm
    );
    Ok(())
}
