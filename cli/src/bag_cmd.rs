//! `eots bag recover FILE --out FIXED.mcap`: save what a killed recorder left.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use eots_io::RecoverOptions;

#[derive(Args)]
pub struct BagArgs {
    #[command(subcommand)]
    pub command: BagCommand,
}

#[derive(Subcommand)]
pub enum BagCommand {
    /// Copy every message of an unfinished or damaged MCAP (after SIGKILL or power loss) that a
    /// chunk CRC vouches for into a valid file, and report what was lost or dropped and why.
    Recover(RecoverArgs),
}

#[derive(Args)]
pub struct RecoverArgs {
    /// The damaged MCAP (e.g. `run.mcap.partial`).
    pub input: PathBuf,
    /// Where to write the recovered MCAP.
    #[arg(long)]
    pub out: PathBuf,
    /// Also keep messages no CRC vouches for: chunks without a CRC (rosbag2 writes none) and
    /// records outside chunks. A damaged byte in them is then copied as it is.
    #[arg(long)]
    pub keep_unverified: bool,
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
    let options = RecoverOptions {
        keep_unverified: a.keep_unverified,
    };
    let r = eots_io::recover_mcap_with(&a.input, &out, &options)?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!(
        "recovered {} messages into {} ({} bytes, from {} bytes read); {} of {} chunks kept",
        r.message_count,
        out.display(),
        r.output_bytes,
        r.input_bytes,
        r.chunks_kept,
        r.chunks_read
    );
    for (topic, n) in &r.messages {
        println!("  {topic:<40} {n:>10}");
    }
    if let (Some(s), Some(e)) = (r.start_ns, r.end_ns) {
        println!("  time span {:.3} s", (e - s) as f64 * 1e-9);
    }
    for d in &r.dropped {
        println!("  dropped {d}");
    }
    for why in &r.channels_refused {
        println!("  channel refused: {why}");
    }
    if r.unverified_messages_kept > 0 {
        println!(
            "  kept {} messages no CRC vouches for (--keep-unverified)",
            r.unverified_messages_kept
        );
    }
    match &r.stopped_because {
        None => println!("  the input was complete: nothing was cut off"),
        Some(why) => println!("  lost: everything after the last complete record ({why})"),
    }
    Ok(())
}
