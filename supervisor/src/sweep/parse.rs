//! Reading a sweep file: its TOML, runs and seeds, the checks of its keys,
//! and the expansion into points, each checked by the scenario parser
//! before any CSV is touched.

use super::assign::{Assignment, cell, describe_assignments, entries, line_of};
use super::base::Base;
use super::{MAX_GAMES, MAX_RUNS, Point, Sweep, SweepError, invalid, sha_hex};
use peg_world::Scenario;
use peg_world::scenario::{AgentRole, Origin};
use serde::Deserialize;
use std::collections::{BTreeMap, HashSet};
use std::path::Path;
use toml::Spanned;
/// The sweep file as written (`docs/sweeps.md`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    scenario: Option<Spanned<String>>,
    preset: Option<Spanned<String>>,
    mode: Option<Spanned<toml::Value>>,
    seeds: Option<Spanned<toml::Value>>,
    runs: Option<Spanned<toml::Value>>,
    #[serde(default)]
    set: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    #[serde(default)]
    grid: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    #[serde(default)]
    list: Vec<BTreeMap<Spanned<String>, Spanned<toml::Value>>>,
}

fn seeds_of(file: &str, line: usize, v: &toml::Value) -> Result<Vec<u64>, SweepError> {
    let one = |v: &toml::Value| -> Result<u64, SweepError> {
        match v {
            toml::Value::Integer(i) if *i >= 0 => Ok(*i as u64),
            _ => Err(invalid(
                file,
                line,
                "seeds",
                format!("`{v}` is not a seed (a whole number, 0 or more)"),
            )),
        }
    };
    let seeds = match v {
        toml::Value::Integer(_) => vec![one(v)?],
        toml::Value::Array(a) => {
            let mut seen = HashSet::new();
            let mut out = Vec::with_capacity(a.len());
            for x in a {
                let s = one(x)?;
                if !seen.insert(s) {
                    return Err(invalid(
                        file,
                        line,
                        "seeds",
                        format!("seed {s} is listed twice"),
                    ));
                }
                out.push(s);
            }
            out
        }
        toml::Value::Table(t) => {
            if let Some(k) = t.keys().find(|k| *k != "from" && *k != "to") {
                return Err(invalid(
                    file,
                    line,
                    "seeds",
                    format!("unknown key `{k}`, expected `from` and `to`"),
                ));
            }
            let get = |k: &str| -> Result<u64, SweepError> {
                t.get(k)
                    .ok_or_else(|| invalid(file, line, "seeds", format!("`{k}` is missing")))
                    .and_then(one)
            };
            let (from, to) = (get("from")?, get("to")?);
            if from > to {
                return Err(invalid(
                    file,
                    line,
                    "seeds",
                    format!("`from = {from}` is above `to = {to}`"),
                ));
            }
            if to - from >= MAX_GAMES as u64 {
                return Err(invalid(
                    file,
                    line,
                    "seeds",
                    format!("more than {MAX_GAMES} seeds"),
                ));
            }
            (from..=to).collect()
        }
        _ => {
            return Err(invalid(
                file,
                line,
                "seeds",
                "expected a seed, a list of seeds or `{ from = A, to = B }`",
            ));
        }
    };
    if seeds.is_empty() {
        return Err(invalid(file, line, "seeds", "no seeds"));
    }
    Ok(seeds)
}

impl Sweep {
    /// Reads and expands a sweep file. `dem` is `--dem FILE`, applied to
    /// every game as on the other commands.
    pub fn load(path: &Path, dem: Option<&Path>) -> Result<Sweep, SweepError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Io {
            file: file.clone(),
            source,
        })?;
        // Absolute, so that the scenario's paths and so the game keys do
        // not depend on the folder peg runs in.
        let dir = path
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    p
                }
            })
            .unwrap_or(Path::new("."));
        let dir = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        let dem = dem.map(|d| std::fs::canonicalize(d).unwrap_or_else(|_| d.to_path_buf()));
        Sweep::parse(&text, &file, &dir, dem.as_deref())
    }

    /// Parses sweep text; `file` names it in messages and `dir` is the
    /// folder its relative paths are resolved against.
    pub fn parse(
        text: &str,
        file: &str,
        dir: &Path,
        dem: Option<&Path>,
    ) -> Result<Sweep, SweepError> {
        let raw: RawSweep = toml::from_str(text).map_err(|e| SweepError::Toml {
            file: file.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let span_line = |s: std::ops::Range<usize>| line_of(text, s.start);

        let base = match (&raw.scenario, &raw.preset) {
            (Some(_), Some(p)) => {
                return Err(invalid(
                    file,
                    span_line(p.span()),
                    "preset",
                    "give `scenario` or `preset`, not both",
                ));
            }
            (Some(s), None) => {
                let path = dir.join(s.get_ref());
                let label = path.display().to_string();
                let body =
                    std::fs::read_to_string(&path).map_err(|source| SweepError::Invalid {
                        file: file.to_string(),
                        line: span_line(s.span()),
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
                Base { table, origin }
            }
            (None, Some(p)) => {
                Scenario::preset(p.get_ref())
                    .map_err(|e| invalid(file, span_line(p.span()), "preset", e.to_string()))?;
                let mut table = toml::Table::new();
                table.insert("base".into(), toml::Value::String(p.get_ref().clone()));
                Base {
                    table,
                    origin: Origin {
                        label: format!("preset `{}`", p.get_ref()),
                        dir: dir.to_path_buf(),
                    },
                }
            }
            (None, None) => Base {
                table: toml::Table::new(),
                origin: Origin {
                    label: "preset `default`".into(),
                    dir: dir.to_path_buf(),
                },
            },
        };

        let runs = match &raw.runs {
            None => None,
            Some(r) => match r.get_ref() {
                toml::Value::Integer(n) if (1..=MAX_RUNS).contains(n) => Some(*n as u32),
                v => {
                    return Err(invalid(
                        file,
                        span_line(r.span()),
                        "runs",
                        format!("`{v}`: expected a number of runs from 1 to {MAX_RUNS}"),
                    ));
                }
            },
        };

        // Fixed settings: `mode` and `[set]`, applied to every game.
        let mut fixed: Vec<Assignment> = Vec::new();
        if let Some(m) = &raw.mode {
            fixed.push(Assignment {
                key: "mode".into(),
                value: m.get_ref().clone(),
                line: span_line(m.span()),
                place: "`mode`".into(),
            });
        }
        for (key, value, line) in entries(text, raw.set, true) {
            fixed.push(Assignment {
                place: format!("[set] key `{key}`"),
                key,
                value,
                line,
            });
        }
        let mut grid: Vec<(String, Vec<Assignment>)> = Vec::new();
        for (key, value, line) in entries(text, raw.grid, true) {
            let toml::Value::Array(values) = value else {
                return Err(invalid(
                    file,
                    line,
                    &format!("grid.{key}"),
                    "expected a list of values, e.g. `[\"low\", \"high\"]`",
                ));
            };
            if values.is_empty() {
                return Err(invalid(file, line, &format!("grid.{key}"), "an empty list"));
            }
            let mut seen = HashSet::new();
            let mut col = Vec::with_capacity(values.len());
            for (i, v) in values.into_iter().enumerate() {
                if !seen.insert(v.to_string()) {
                    return Err(invalid(
                        file,
                        line,
                        &format!("grid.{key}"),
                        format!("value `{v}` is listed twice"),
                    ));
                }
                col.push(Assignment {
                    key: key.clone(),
                    place: format!("grid key `{key}`, value {} (`{v}`)", i + 1),
                    value: v,
                    line,
                });
            }
            grid.push((key, col));
        }
        let mut list: Vec<Vec<Assignment>> = Vec::new();
        for (n, entry) in raw.list.into_iter().enumerate() {
            let mut e = Vec::new();
            for (key, value, line) in entries(text, entry, true) {
                e.push(Assignment {
                    place: format!("list entry {}, key `{key}` (`{value}`)", n + 1),
                    key,
                    value,
                    line,
                });
            }
            list.push(e);
        }

        // Parameter columns and their checks.
        let mut params: Vec<String> = grid.iter().map(|(k, _)| k.clone()).collect();
        for e in &list {
            for a in e {
                if !params.contains(&a.key) {
                    params.push(a.key.clone());
                }
            }
        }
        let mut fixed_keys = HashSet::new();
        for a in fixed
            .iter()
            .chain(grid.iter().flat_map(|(_, c)| c.iter()))
            .chain(list.iter().flatten())
        {
            if a.key == "seed" || a.key == "seeds" {
                return Err(invalid(
                    file,
                    a.line,
                    &a.key,
                    "seeds are swept with the top-level `seeds`",
                ));
            }
        }
        for a in &fixed {
            if !fixed_keys.insert(a.key.clone()) || params.contains(&a.key) {
                return Err(invalid(
                    file,
                    a.line,
                    &a.key,
                    "set more than once (fixed and swept, or twice)",
                ));
            }
        }
        for (n, e) in list.iter().enumerate() {
            let mut keys = HashSet::new();
            for a in e {
                if grid.iter().any(|(k, _)| *k == a.key) {
                    return Err(invalid(
                        file,
                        a.line,
                        &a.key,
                        format!("in both [grid] and list entry {}", n + 1),
                    ));
                }
                if !keys.insert(a.key.clone()) {
                    return Err(invalid(file, a.line, &a.key, "set twice in one list entry"));
                }
            }
        }

        let fixed_refs: Vec<&Assignment> = fixed.iter().collect();
        let base_scenario = base
            .parse_with(&fixed_refs, dem, runs.is_some())
            .map_err(|m| {
                // Find the fixed setting that is refused, if one alone is.
                let culprit = fixed
                    .iter()
                    .find(|a| base.parse_with(&[a], None, false).is_err());
                match culprit {
                    Some(a) => SweepError::Value {
                        file: file.to_string(),
                        line: a.line,
                        place: a.place.clone(),
                        message: m.clone(),
                    },
                    None => SweepError::Game {
                        file: file.to_string(),
                        place: "the base scenario with the fixed settings".into(),
                        message: m,
                    },
                }
            })?;
        let seeds = match &raw.seeds {
            None => vec![base_scenario.seed],
            Some(s) => seeds_of(file, span_line(s.span()), s.get_ref())?,
        };
        let base_digest = sha_hex(
            &Scenario {
                seed: 0,
                ..base_scenario.clone()
            }
            .to_toml(),
        );

        // Expand: list entries (or one empty entry) times the grid, the
        // first grid key outermost.
        let entries_or_one: Vec<Vec<Assignment>> = if list.is_empty() {
            vec![Vec::new()]
        } else {
            list
        };
        let grid_points = grid.iter().try_fold(1usize, |n, (_, c)| {
            n.checked_mul(c.len()).filter(|n| *n <= MAX_GAMES)
        });
        let grid_points = grid_points
            .filter(|g| {
                g.checked_mul(entries_or_one.len())
                    .and_then(|p| p.checked_mul(seeds.len()))
                    .is_some_and(|n| n <= MAX_GAMES)
            })
            .ok_or_else(|| SweepError::Game {
                file: file.to_string(),
                place: "the sweep".into(),
                message: format!("more than {MAX_GAMES} games"),
            })?;
        let mut points: Vec<Point> = Vec::new();
        let mut canons = HashSet::new();
        for entry in &entries_or_one {
            for g in 0..grid_points {
                let mut chosen: Vec<&Assignment> = fixed.iter().collect();
                chosen.extend(entry.iter());
                let mut rest = g;
                let mut picks = vec![0usize; grid.len()];
                for (i, (_, col)) in grid.iter().enumerate().rev() {
                    picks[i] = rest % col.len();
                    rest /= col.len();
                }
                for (i, (_, col)) in grid.iter().enumerate() {
                    chosen.push(&col[picks[i]]);
                }
                let swept = &chosen[fixed.len()..];
                let scenario = base.parse_with(&chosen, dem, runs.is_some()).map_err(|m| {
                    // Blame one value when it is refused on its own.
                    let culprit = swept.iter().find(|a| {
                        let mut one = fixed_refs.clone();
                        one.push(a);
                        base.parse_with(&one, dem, runs.is_some()).is_err()
                    });
                    match culprit {
                        Some(a) => SweepError::Value {
                            file: file.to_string(),
                            line: a.line,
                            place: a.place.clone(),
                            message: m,
                        },
                        None => SweepError::Game {
                            file: file.to_string(),
                            place: format!("the combination {}", describe_assignments(swept)),
                            message: m,
                        },
                    }
                })?;
                let mut cells = vec![String::new(); params.len()];
                let mut canon = String::new();
                for p in &params {
                    if let Some(a) = swept.iter().find(|a| a.key == *p) {
                        canon.push_str(&format!("{p}={}\n", a.value));
                    }
                }
                for a in swept {
                    if let Some(i) = params.iter().position(|p| *p == a.key) {
                        cells[i] = cell(&a.value);
                    }
                }
                if !canons.insert(canon.clone()) {
                    let line = entry.first().map_or(1, |a| a.line);
                    return Err(invalid(
                        file,
                        line,
                        "list",
                        format!(
                            "the combination {} comes twice",
                            describe_assignments(swept)
                        ),
                    ));
                }
                points.push(Point {
                    cells,
                    canon,
                    scenario,
                });
            }
        }
        let mut roles: Vec<AgentRole> = Vec::new();
        for p in &points {
            for a in p.scenario.game_agents().unwrap_or_default() {
                if !roles.contains(&a.role) {
                    roles.push(a.role);
                }
            }
        }
        roles.sort();
        Ok(Sweep {
            file: file.to_string(),
            params,
            seeds,
            runs,
            points,
            roles,
            base_digest,
        })
    }
}
