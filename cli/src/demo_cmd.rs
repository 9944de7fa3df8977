//! `eots demo`: the main job on the embedded default, with no external file.
//!
//! 1. A flight-like disturbance is synthesized from the embedded paper profile by the
//!    random-phase method (broadband, like a real flight) and written as a rosbag2 MCAP bag.
//! 2. That bag is read back through the same reader a user's flight goes through, validated,
//!    and standardized with Table 1's band edges: the Table 1 and Table 2 analogues are printed.
//! 3. The standardized Eq. 3 signal is written as a second bag, with the profile and a plot.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use eots_core::combine::Combine;
use eots_core::synth::SynthMethod;
use serde_json::json;

use crate::args::{AnalysisArgs, EdgesArg, InputArgs, defaults, load_profile};
use crate::standardize_cmd::{standardize, write_profile};
use crate::synth_cmd::synthesize_profile;

#[derive(Args)]
pub struct DemoArgs {
    /// Folder for the demo's bags, profile and plots.
    #[arg(long, default_value = "bags/demo")]
    pub out_dir: PathBuf,
    /// Seed of the flight-like signal and of the standardized signal.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Length of the flight-like signal, s.
    #[arg(long = "duration", value_name = "S", default_value_t = 300.0)]
    pub duration_s: f64,
    /// Sample rate of the flight-like signal, Hz (the standardization needs >= 200).
    #[arg(long = "rate", value_name = "HZ", default_value_t = 400.0)]
    pub rate_hz: f64,
    /// Print one JSON object on stdout instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &DemoArgs) -> Result<()> {
    let dir = &args.out_dir;
    let flight_path = dir.join("flight.mcap");
    let profile_path = dir.join("profile.yaml");
    let standardized_path = dir.join("standardized.mcap");
    let plot_path = dir.join("standardize.png");
    let flight_plot_path = dir.join("flight.png");

    let (paper, name) = load_profile(None)?;
    let flight = synthesize_profile(
        paper,
        name,
        args.duration_s,
        args.rate_hz,
        args.seed,
        SynthMethod::RandomPhase,
    )?;
    flight.write(&flight_path, "/imu", "base_link")?;
    flight.plot(&flight_plot_path)?;

    let input: InputArgs = defaults();
    let mut analysis: AnalysisArgs = defaults();
    analysis.edges = EdgesArg::Paper;
    let s = standardize(
        std::slice::from_ref(&flight_path),
        &input,
        &analysis.options(),
        Combine::Mean,
        args.seed,
        !args.json,
    )?;
    write_profile(&s.profile, &profile_path)?;
    s.plot(&plot_path)?;
    let standardized = synthesize_profile(
        s.profile.clone(),
        profile_path.display().to_string(),
        s.duration_s,
        s.sample_rate_hz,
        args.seed,
        SynthMethod::Sines,
    )?;
    standardized.write(&standardized_path, "/imu", "base_link")?;

    let files = json!({
        "flight_mcap": flight_path,
        "flight_plot": flight_plot_path,
        "profile": profile_path,
        "standardize_plot": plot_path,
        "standardized_mcap": standardized_path,
    });
    if args.json {
        println!(
            "{}",
            json!({
                "flight": flight.to_json(Some(&flight_path)),
                "standardize": s.to_json(),
                "files": files,
            })
        );
        return Ok(());
    }
    println!(
        "1. flight-like disturbance: random-phase synthesis of the embedded paper profile, \
         {:.0} s at {:.0} Hz, seed {} -> {}",
        args.duration_s,
        args.rate_hz,
        args.seed,
        flight_path.display()
    );
    println!(
        "2. standardized {} (Table 1 edges):\n",
        flight_path.display()
    );
    s.print_tables();
    println!(
        "\n3. written: {} (profile), {} (Eq. 3 signal), {} and {} (plots)",
        profile_path.display(),
        standardized_path.display(),
        plot_path.display(),
        flight_plot_path.display()
    );
    Ok(())
}
