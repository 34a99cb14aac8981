//! `cdpr info FILE [--json] [--scan]`: what a recording holds (see `cdpr_record::info`).

use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// The MCAP file.
    pub file: PathBuf,
    /// One JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Scan every message even when the file has a summary (exact gaps and drops from the
    /// file itself rather than from the recorder's statistics).
    #[arg(long)]
    pub scan: bool,
}

pub fn run(a: InfoArgs) -> Result<()> {
    let i = cdpr_record::info(&a.file, a.scan).with_context(|| format!("reading {}", a.file.display()))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&i)?);
    } else {
        print!("{}", cdpr_record::info::render(&i));
    }
    Ok(())
}
