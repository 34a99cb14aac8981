//! `cdpr sim`: the plant simulator as a drive process on the drive services.

use super::core::ProcessArgs;
use anyhow::Result;
use cdpr_rt::SimDrive;

#[derive(clap::Args, Debug)]
pub struct SimArgs {
    #[command(flatten)]
    pub process: ProcessArgs,
}

pub fn run(a: SimArgs) -> Result<()> {
    let p = a.process.resolve()?;
    let mut drive = match p.support {
        Some(s) => SimDrive::clamped(&p.robot, &p.plant, s, a.process.controller)?,
        None => SimDrive::new(&p.robot, &p.plant, p.home, a.process.controller)?,
    };
    let cycles = cdpr_rt::run::run_drive(&mut drive, a.process.rate, &p.names, &p.config)?;
    eprintln!("cdpr sim: stopped after {cycles} cycles");
    Ok(())
}
