//! `eots paper-profile`: the paper profile (Tables 1-2) as YAML; the shipped
//! `launch_configs/profiles/paper.yaml` is exactly this output.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::standardize_cmd::write_profile;

#[derive(Args)]
pub struct PaperArgs {
    /// Write here instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: &PaperArgs) -> Result<()> {
    let profile = eots_core::paper::paper_profile();
    match &args.out {
        Some(path) => write_profile(&profile, path),
        None => {
            print!("{}", profile.to_yaml());
            Ok(())
        }
    }
}
