//! `eots bag recover FILE --out FIXED.mcap`: save what a killed recorder left.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};

#[derive(Args)]
pub struct BagArgs {
    #[command(subcommand)]
    pub command: BagCommand,
}

#[derive(Subcommand)]
pub enum BagCommand {
    /// Copy every complete chunk of an unfinished MCAP (after SIGKILL or power loss) into a
    /// valid file, and report what was lost.
    Recover(RecoverArgs),
}

#[derive(Args)]
pub struct RecoverArgs {
    /// The damaged MCAP (e.g. `run.mcap.partial`).
    pub input: PathBuf,
    /// Where to write the recovered MCAP.
    #[arg(long)]
    pub out: PathBuf,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &BagArgs) -> Result<()> {
    match &args.command {
        BagCommand::Recover(a) => recover(a),
    }
}

fn recover(a: &RecoverArgs) -> Result<()> {
    if a.out == a.input {
        anyhow::bail!(
            "{}: --out must be another file than the input",
            a.out.display()
        );
    }
    let out = crate::args::ensure_parent(&a.out)?;
    let r = eots_io::recover_mcap(&a.input, &out)?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!(
        "recovered {} messages into {} ({} bytes, from {} bytes read)",
        r.message_count,
        out.display(),
        r.output_bytes,
        r.input_bytes
    );
    for (topic, n) in &r.messages {
        println!("  {topic:<40} {n:>10}");
    }
    if let (Some(s), Some(e)) = (r.start_ns, r.end_ns) {
        println!("  time span {:.3} s", (e - s) as f64 * 1e-9);
    }
    match &r.stopped_because {
        None => println!("  the input was complete: nothing was lost"),
        Some(why) => println!("  lost: everything after the last complete chunk ({why})"),
    }
    Ok(())
}
