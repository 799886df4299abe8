//! The base scenario every game starts from (a scenario file, a preset or
//! the default), and a scenario from it with assignments applied.

use super::assign::{Assignment, set_dotted};
use super::scenario_message;
use peg_world::scenario::Origin;
use peg_world::{Mode, Scenario};
use std::path::Path;
/// Where the base scenario comes from.
pub(super) struct Base {
    pub(super) table: toml::Table,
    pub(super) origin: Origin,
}

impl Base {
    pub(super) fn parse_with(
        &self,
        set: &[&Assignment],
        dem: Option<&Path>,
        learn: bool,
    ) -> Result<Scenario, String> {
        let mut t = self.table.clone();
        for a in set {
            set_dotted(&mut t, &a.key, a.value.clone()).map_err(|m| format!("`{}`: {m}", a.key))?;
        }
        let text = toml::to_string(&t).map_err(|e| e.to_string())?;
        let mut s = Scenario::parse(&text, &self.origin).map_err(|e| scenario_message(&e))?;
        let mut again = false;
        if let Some(d) = dem {
            s.terrain.dem = Some(d.to_path_buf());
            again = true;
        }
        if learn {
            // As `peg learn`: runs carry values over, so they learn.
            s.mode = match s.mode {
                Mode::Single | Mode::SingleLearn => Mode::SingleLearn,
                Mode::Pe | Mode::PeLearn => Mode::PeLearn,
            };
            again = true;
        }
        if again {
            s.check(&self.origin.label)
                .map_err(|e| format!("{} (with --dem or runs)", scenario_message(&e)))?;
        }
        Ok(s)
    }
}
