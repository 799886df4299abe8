//! The scenario options shared by `run`, `learn`, `render`, `bench` and
//! `sweep` (CONTRACT: `[SCENARIO.toml] [--preset NAME] [--seed N] [--dem FILE]
//! [--print-scenario]`).

use anyhow::{Context, Result};
use peg_world::{Mode, Scenario};
use std::path::PathBuf;

#[derive(Debug, Clone, clap::Args)]
pub struct ScenarioArgs {
    /// A scenario file (TOML); the built-in `default` scenario when absent.
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: Option<PathBuf>,
    /// A built-in scenario: `default`, the thesis simulations `sim1`..`sim10`, or `sim1-v1`..`sim10-v1` (before their calibration).
    #[arg(long, value_name = "NAME", conflicts_with = "scenario")]
    pub preset: Option<String>,
    /// The game seed (overrides the scenario's `seed`).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub seed: Option<u64>,
    /// Take the heights from a DEM file (.asc, .tif/.tiff, .png), fitted to the grid.
    #[arg(long, value_name = "FILE")]
    pub dem: Option<PathBuf>,
    /// Print the fully resolved scenario as TOML and exit.
    #[arg(long)]
    pub print_scenario: bool,
}

/// The value of a numeric flag (a seed, a count, milliseconds): a
/// non-negative integer. The flags using it take negative numbers as
/// values (`allow_negative_numbers`), so `--seed -1` is refused naming
/// `--seed` rather than as an unexpected argument `-1`.
pub fn non_negative<T: std::str::FromStr>(s: &str) -> Result<T, String> {
    s.parse()
        .map_err(|_| format!("`{s}` is not a non-negative integer"))
}

/// A scenario resolved from the command line, with the name used in messages.
pub struct Resolved {
    pub scenario: Scenario,
    pub label: String,
}

impl ScenarioArgs {
    /// Loads the scenario and lays the command-line overrides over it.
    pub fn resolve(&self, mode: Option<Mode>) -> Result<Resolved> {
        let (mut scenario, label) = match (&self.scenario, &self.preset) {
            (Some(path), _) => (Scenario::load(path)?, path.display().to_string()),
            (None, Some(name)) => (Scenario::preset(name)?, format!("preset `{name}`")),
            (None, None) => (Scenario::default(), "preset `default`".to_string()),
        };
        if let Some(seed) = self.seed {
            scenario.seed = seed;
        }
        if let Some(mode) = mode {
            scenario.mode = mode;
        }
        if let Some(dem) = &self.dem {
            scenario.terrain.dem = Some(dem.clone());
        }
        // The overrides may have made the scenario invalid (a mode without
        // its agents, say): check again, naming the flags' effect.
        scenario
            .check(&label)
            .with_context(|| "after applying the command-line options")?;
        Ok(Resolved { scenario, label })
    }
}
