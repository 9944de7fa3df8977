//! `eots info`: what a bag holds, like `ros2 bag info`.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use eots_io::{bag_info, bag_info_indexed};

use crate::table;

#[derive(Args)]
pub struct InfoArgs {
    /// MCAP file, rosbag2 directory (mcap or sqlite3) or .db3 file.
    pub bag: PathBuf,
    /// Read and check every message (each chunk's CRC too) instead of counting from the MCAP
    /// summary: slower by the bag's size, and it finds damage inside the chunks.
    #[arg(long)]
    pub verify: bool,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &InfoArgs) -> Result<()> {
    let info = if args.verify {
        bag_info(&args.bag)?
    } else {
        bag_info_indexed(&args.bag)?
    };
    if args.json {
        println!("{}", serde_json::to_string(&info)?);
        return Ok(());
    }
    println!("bag:       {} ({})", info.path.display(), info.format);
    for f in &info.files {
        println!("file:      {}", f.display());
    }
    println!(
        "messages:  {}{}",
        info.message_count,
        if info.verified {
            " (every message read and checked)"
        } else {
            " (from the summary; --verify reads and checks every message)"
        }
    );
    if let (Some(a), Some(b)) = (info.start_ns, info.end_ns) {
        println!("duration:  {:.3} s", (b - a) as f64 * 1e-9);
    }
    let rows: Vec<Vec<String>> = info
        .topics
        .iter()
        .map(|t| {
            vec![
                t.name.clone(),
                t.type_name.clone(),
                t.serialization_format.clone(),
                t.message_count.to_string(),
            ]
        })
        .collect();
    print!(
        "{}",
        table::render(&["topic", "type", "serialization", "messages"], &rows)
    );
    Ok(())
}
