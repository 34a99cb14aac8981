//! `cdpr export FILE --csv DIR`: one CSV per channel (see `cdpr_record::export`).

use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The MCAP file (a cut-short file is exported up to its last whole chunk).
    pub file: PathBuf,
    /// Directory for the CSV files (`command.csv`, `telemetry.csv`, ...).
    #[arg(long, value_name = "DIR")]
    pub csv: PathBuf,
}

pub fn run(a: ExportArgs) -> Result<()> {
    let rec = cdpr_record::reader::Recording::open(&a.file)
        .with_context(|| format!("reading {}", a.file.display()))?;
    if let Some(n) = rec.note() {
        eprintln!("cdpr export: {n}; exporting up to there");
    }
    let files = cdpr_record::export::export_csv(&rec, &a.csv)?;
    for f in &files {
        println!(
            "{}: {} rows, {} columns -> {}",
            f.topic,
            f.rows,
            f.columns,
            f.path.display()
        );
    }
    Ok(())
}
