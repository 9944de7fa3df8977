//! Writes a deterministic Imu MCAP, for checking that other readers decode what we write.
//!
//! ```text
//! cargo run -p eots-io --example write_imu_mcap -- OUT.mcap [COUNT] [--rosbag2]
//! ```
//!
//! Sample `i` (0-based) is stamped `1_000_000_000 + 5_000_000 * i` ns (200 Hz) with angular
//! velocity `x = 0.001 i`, `y = -i / 7`, `z = 0.25 (i mod 13) - 1.5` rad/s: one IEEE operation
//! each, so any language recomputes the exact same doubles. `--rosbag2` also writes
//! `metadata.yaml` beside the file, making its folder a rosbag2 bag.

use std::path::PathBuf;
use std::process::ExitCode;

use eots_io::ImuMcapWriter;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let rosbag2 = args.iter().any(|a| a == "--rosbag2");
    let positional: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let Some(out) = positional.first().map(PathBuf::from) else {
        eprintln!("usage: write_imu_mcap OUT.mcap [COUNT] [--rosbag2]");
        return ExitCode::from(2);
    };
    let count: u64 = match positional.get(1).map(|s| s.parse()) {
        None => 1000,
        Some(Ok(n)) => n,
        Some(Err(_)) => {
            eprintln!("COUNT must be a whole number");
            return ExitCode::from(2);
        }
    };
    match write(&out, count, rosbag2) {
        Ok(written) => {
            println!("wrote {written} Imu messages to {}", out.display());
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("{err}");
            ExitCode::from(2)
        }
    }
}

fn write(out: &std::path::Path, count: u64, rosbag2: bool) -> Result<u64, eots_io::WriteError> {
    let mut writer = ImuMcapWriter::new(out, "/imu", "base_link")?;
    if rosbag2 {
        let dir = match out.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
            _ => PathBuf::from("."),
        };
        writer.write_rosbag2_metadata(&dir);
    }
    for i in 0..count {
        let t_ns = 1_000_000_000 + 5_000_000 * i as i64;
        let n = i as f64;
        writer.write(t_ns, [0.001 * n, -n / 7.0, 0.25 * (i % 13) as f64 - 1.5])?;
    }
    writer.finish()
}
