//! `peg run`: one game (CONTRACT).

use crate::scenario_args::ScenarioArgs;
use anyhow::{Result, bail};
use peg_world::Mode;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Game mode: single, single-learn, pe or pe-learn (overrides the scenario's).
    #[arg(long, value_name = "MODE")]
    pub mode: Option<Mode>,
}

pub fn run(args: RunArgs) -> Result<ExitCode> {
    let r = args.scenario.resolve(args.mode)?;
    if args.scenario.print_scenario {
        print!("{}", r.scenario.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    // Check the terrain too, so that `peg run` already rejects a scenario
    // that could never be played.
    peg_world::build_terrain(&r.scenario, &r.label)?;
    bail!(
        "{}: the scenario is valid, but playing games is not built yet (the agent comes next); \
         use `peg render` to see the terrain or --print-scenario to see the scenario",
        r.label
    )
}
