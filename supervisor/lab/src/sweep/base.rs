//! The base scenario every game starts from (a scenario file, a preset or
//! the default), and a scenario from it with assignments applied.

use super::assign::{Assignment, describe_assignments, line_of, set_dotted};
use super::{SweepError, invalid, scenario_message};
use peg_world::scenario::Origin;
use peg_world::{Mode, Scenario};
use std::path::Path;
use toml::Spanned;

/// Where the base scenario comes from.
pub(super) struct Base {
    pub(super) table: toml::Table,
    pub(super) origin: Origin,
}

impl Base {
    /// The base the sweep `text` names: `scenario = FILE` (relative to
    /// `dir`), `preset = NAME`, or with neither the default preset.
    pub(super) fn resolve(
        text: &str,
        file: &str,
        dir: &Path,
        scenario: Option<&Spanned<String>>,
        preset: Option<&Spanned<String>>,
    ) -> Result<Base, SweepError> {
        let span_line = |s: std::ops::Range<usize>| line_of(text, s.start);
        match (scenario, preset) {
            (Some(_), Some(p)) => Err(invalid(
                file,
                span_line(p.span()),
                "preset",
                "give `scenario` or `preset`, not both",
            )),
            (Some(s), None) => Base::from_file(file, dir, s.get_ref(), span_line(s.span())),
            (None, Some(p)) => {
                Scenario::preset(p.get_ref())
                    .map_err(|e| invalid(file, span_line(p.span()), "preset", e.to_string()))?;
                let mut table = toml::Table::new();
                table.insert("base".into(), toml::Value::String(p.get_ref().clone()));
                Ok(Base {
                    table,
                    origin: Origin {
                        label: format!("preset `{}`", p.get_ref()),
                        dir: dir.to_path_buf(),
                    },
                })
            }
            (None, None) => Ok(Base {
                table: toml::Table::new(),
                origin: Origin {
                    label: "preset `default`".into(),
                    dir: dir.to_path_buf(),
                },
            }),
        }
    }

    /// The base of `scenario = name` at `line` of the sweep file.
    fn from_file(file: &str, dir: &Path, name: &str, line: usize) -> Result<Base, SweepError> {
        let path = dir.join(name);
        let label = path.display().to_string();
        let body = std::fs::read_to_string(&path).map_err(|source| SweepError::Invalid {
            file: file.to_string(),
            line,
            field: "scenario".into(),
            message: format!("{label}: {source}"),
        })?;
        let origin = Origin {
            label: label.clone(),
            dir: path
                .parent()
                .map_or_else(|| dir.to_path_buf(), Path::to_path_buf),
        };
        // The file alone first, so its own errors carry its own lines.
        Scenario::parse(&body, &origin).map_err(|source| SweepError::Base {
            file: file.to_string(),
            source: Box::new(source),
        })?;
        let table: toml::Table = toml::from_str(&body).map_err(|e| SweepError::Toml {
            file: label,
            message: e.to_string(),
        })?;
        Ok(Base { table, origin })
    }

    /// The base scenario with the fixed settings (`mode`, `[set]`), as
    /// every game starts from it.
    pub(super) fn with_fixed(
        &self,
        file: &str,
        fixed: &[Assignment],
        dem: Option<&Path>,
        learn: bool,
    ) -> Result<Scenario, SweepError> {
        let fixed_refs: Vec<&Assignment> = fixed.iter().collect();
        self.parse_with(&fixed_refs, dem, learn).map_err(|m| {
            // Find the fixed setting that is refused, if one alone is.
            let culprit = fixed
                .iter()
                .find(|a| self.parse_with(&[a], None, false).is_err());
            match culprit {
                Some(a) => a.refused(file, m),
                None => SweepError::Game {
                    file: file.to_string(),
                    place: "the base scenario with the fixed settings".into(),
                    message: m,
                },
            }
        })
    }

    /// The scenario of one point: the fixed settings, then the `swept`
    /// values.
    pub(super) fn with_swept(
        &self,
        file: &str,
        fixed: &[&Assignment],
        swept: &[&Assignment],
        dem: Option<&Path>,
        learn: bool,
    ) -> Result<Scenario, SweepError> {
        let chosen: Vec<&Assignment> = fixed.iter().chain(swept).copied().collect();
        self.parse_with(&chosen, dem, learn).map_err(|m| {
            // Blame one value when it is refused on its own.
            let culprit = swept.iter().find(|a| {
                let mut one = fixed.to_vec();
                one.push(a);
                self.parse_with(&one, dem, learn).is_err()
            });
            match culprit {
                Some(a) => a.refused(file, m),
                None => SweepError::Game {
                    file: file.to_string(),
                    place: format!("the combination {}", describe_assignments(swept)),
                    message: m,
                },
            }
        })
    }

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
