//! `eots`: line-of-sight stabilization toolkit for drone-mounted EOTS gimbals.
//!
//! Run `eots demo` for the main job on the embedded paper profile, `eots --help` for the rest.
//! Every failure ends with one line on stderr, `eots: error: …`, and exit code 2.

mod args;
mod bag_cmd;
mod budget_cmd;
mod demo_cmd;
mod gimbal_cmd;
mod identify_cmd;
mod identify_live;
mod info_cmd;
mod launch;
mod node_process;
mod paper_cmd;
mod plot;
mod progress;
mod run_bag;
mod standardize_cmd;
mod synth_cmd;
mod table;
mod tune_cmd;
mod tune_robust;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "eots",
    version,
    about = "Line-of-sight stabilization toolkit for drone EOTS gimbals: standardize flight disturbance, synthesize it (paper §2.1-2.2)",
    propagate_version = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Main job, no input needed: a flight-like disturbance from the embedded paper profile is
    /// written as an MCAP bag, read back, standardized and re-synthesized (Eq. 3).
    Demo(demo_cmd::DemoArgs),
    /// Standardize flight logs into a disturbance profile (PSD, 3/4-rule bands, Eqs. 1-2).
    Standardize(standardize_cmd::StandardizeArgs),
    /// Synthesize a disturbance signal from a profile (Eq. 3 sines or random-phase).
    Synth(synth_cmd::SynthArgs),
    /// List the topics of a bag (MCAP, rosbag2 directory or sqlite3), like `ros2 bag info`.
    Info(info_cmd::InfoArgs),
    /// Print the paper profile (Tables 1-2) as YAML.
    PaperProfile(paper_cmd::PaperArgs),
    /// Disturbance responses θ_LOS/T_d of the five Table 3 shapes, types and loop margins.
    Bode(gimbal_cmd::BodeArgs),
    /// Simulate the stabilized pan/tilt gimbal under the standardized disturbance (LOS in µrad).
    Simulate(gimbal_cmd::SimulateArgs),
    /// Identify inertia and friction from a motor experiment (Eqs. 4-5, least squares).
    Identify(identify_cmd::IdentifyArgs),
    /// Tune the controllers for the least LOS jitter within margin and torque limits.
    Tune(tune_cmd::TuneArgs),
    /// Where the LOS error comes from: per source and per disturbance band, and the loop
    /// bandwidth with the least total (the noise-limited optimum).
    Budget(budget_cmd::BudgetArgs),
    /// Run the ROS 2 node suite of a launch config, supervised, recorded, with the LOS summary.
    Launch(launch::LaunchArgs),
    /// Bag tools: `recover` an MCAP left unfinished by a crash.
    Bag(bag_cmd::BagArgs),
}

fn main() {
    // A corrupt file may make a third-party parser panic; eots_io turns that into an error,
    // and this keeps the panic text off stderr so the error stays one line.
    eots_io::silence_parser_panics();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version: stdout, exit 0
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            eprintln!("eots: error: a subcommand is required (see eots --help)");
            std::process::exit(2);
        }
        Err(e) => {
            // clap's message spans lines (what is wrong, then usage and tips): keep the part
            // before the usage, on one line.
            let text = e.render().to_string();
            let what: Vec<&str> = text
                .lines()
                .map(str::trim)
                .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
                .filter(|l| !l.is_empty())
                .collect();
            let what = what.join(" ");
            eprintln!(
                "eots: error: {} (see eots --help)",
                what.trim_start_matches("error: ")
            );
            std::process::exit(2);
        }
    };
    let result = match cli.command {
        Command::Demo(a) => demo_cmd::run(&a),
        Command::Standardize(a) => standardize_cmd::run(&a),
        Command::Synth(a) => synth_cmd::run(&a),
        Command::Info(a) => info_cmd::run(&a),
        Command::PaperProfile(a) => paper_cmd::run(&a),
        Command::Bode(a) => gimbal_cmd::run_bode(&a),
        Command::Simulate(a) => gimbal_cmd::run_simulate(&a),
        Command::Identify(a) => identify_cmd::run(&a),
        Command::Tune(a) => tune_cmd::run(&a),
        Command::Budget(a) => budget_cmd::run(&a),
        Command::Launch(a) => launch::run(&a),
        Command::Bag(a) => bag_cmd::run(&a),
    };
    if let Err(e) = result {
        eprintln!("eots: error: {}", one_line(&e));
        std::process::exit(2);
    }
}

/// The error and its causes on one line, each cause only if its text is not already shown (our
/// library errors print their source inside their own message).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line.replace(['\n', '\r'], " ")
}
