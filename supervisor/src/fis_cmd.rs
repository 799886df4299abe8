//! `peg fis export|eval` (CONTRACT). Being written.

use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct FisArgs {}

pub fn run(_args: FisArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("peg fis is being written")
}
