//! The assignments of a sweep file (`mode`, `[set]`, `[grid]`,
//! `[[list]]`): scenario keys set to values, each with its line, and how
//! one is laid into a scenario table.

use super::{SweepError, invalid};
use std::collections::{BTreeMap, HashSet};
use toml::Spanned;

/// A table of dotted scenario keys as the sweep file writes it (`[set]`,
/// `[grid]`, a `[[list]]` entry).
pub(super) type KeyTable = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

/// One scenario key set to one value, and where the sweep file says so.
#[derive(Debug, Clone)]
pub(super) struct Assignment {
    pub(super) key: String,
    pub(super) value: toml::Value,
    pub(super) line: usize,
    /// For messages: `grid key `k`, value 2` or `list entry 3, key `k``.
    pub(super) place: String,
}

impl Assignment {
    /// The error of this value refused (on its own) with `message`.
    pub(super) fn refused(&self, file: &str, message: String) -> SweepError {
        SweepError::Value {
            file: file.to_string(),
            line: self.line,
            place: self.place.clone(),
            message,
        }
    }
}

/// What a sweep file sets, before expansion into points.
pub(super) struct Assignments {
    /// Fixed settings: `mode` and `[set]`, applied to every game.
    pub(super) fixed: Vec<Assignment>,
    /// The `[grid]` keys in file order, each with its values.
    pub(super) grid: Vec<(String, Vec<Assignment>)>,
    /// The `[[list]]` entries, each with its settings.
    pub(super) list: Vec<Vec<Assignment>>,
}

impl Assignments {
    /// Reads `mode`, `[set]`, `[grid]` and `[[list]]` of the sweep `text`.
    pub(super) fn read(
        text: &str,
        file: &str,
        mode: Option<&Spanned<toml::Value>>,
        set: KeyTable,
        grid: KeyTable,
        list: Vec<KeyTable>,
    ) -> Result<Assignments, SweepError> {
        let mut fixed: Vec<Assignment> = Vec::new();
        if let Some(m) = mode {
            fixed.push(Assignment {
                key: "mode".into(),
                value: m.get_ref().clone(),
                line: line_of(text, m.span().start),
                place: "`mode`".into(),
            });
        }
        for (key, value, line) in entries(text, set, true) {
            fixed.push(Assignment {
                place: format!("[set] key `{key}`"),
                key,
                value,
                line,
            });
        }
        let mut columns: Vec<(String, Vec<Assignment>)> = Vec::new();
        for (key, value, line) in entries(text, grid, true) {
            columns.push(grid_column(file, key, value, line)?);
        }
        let list = list
            .into_iter()
            .enumerate()
            .map(|(n, entry)| list_entry(text, n, entry))
            .collect();
        Ok(Assignments {
            fixed,
            grid: columns,
            list,
        })
    }

    /// The parameter columns: grid keys first (file order), then keys only
    /// list entries set.
    pub(super) fn params(&self) -> Vec<String> {
        let mut params: Vec<String> = self.grid.iter().map(|(k, _)| k.clone()).collect();
        for e in &self.list {
            for a in e {
                if !params.contains(&a.key) {
                    params.push(a.key.clone());
                }
            }
        }
        params
    }

    /// Refuses a key that sets the seed, a key set more than once (fixed
    /// and swept, twice fixed, twice in one list entry) and a key both in
    /// the grid and in a list entry.
    pub(super) fn check(&self, file: &str, params: &[String]) -> Result<(), SweepError> {
        for a in self
            .fixed
            .iter()
            .chain(self.grid.iter().flat_map(|(_, c)| c.iter()))
            .chain(self.list.iter().flatten())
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
        let mut fixed_keys = HashSet::new();
        for a in &self.fixed {
            if !fixed_keys.insert(a.key.clone()) || params.contains(&a.key) {
                return Err(invalid(
                    file,
                    a.line,
                    &a.key,
                    "set more than once (fixed and swept, or twice)",
                ));
            }
        }
        for (n, e) in self.list.iter().enumerate() {
            let mut keys = HashSet::new();
            for a in e {
                if self.grid.iter().any(|(k, _)| *k == a.key) {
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
        Ok(())
    }
}

/// The values of grid key `key` (at `line`): a list, each value once.
fn grid_column(
    file: &str,
    key: String,
    value: toml::Value,
    line: usize,
) -> Result<(String, Vec<Assignment>), SweepError> {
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
    Ok((key, col))
}

/// The settings of list entry `n` (0-based).
fn list_entry(text: &str, n: usize, entry: KeyTable) -> Vec<Assignment> {
    entries(text, entry, true)
        .into_iter()
        .map(|(key, value, line)| Assignment {
            place: format!("list entry {}, key `{key}` (`{value}`)", n + 1),
            key,
            value,
            line,
        })
        .collect()
}

pub(super) fn line_of(text: &str, offset: usize) -> usize {
    text.get(..offset)
        .map_or(1, |t| t.matches('\n').count() + 1)
}

/// A CSV cell: strings as they are, other values as TOML (`[250, 220]`, `1.0`).
pub(super) fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) if !s.chars().any(char::is_control) => s.clone(),
        v => v.to_string(),
    }
}

/// Flattens nested tables (`agents.evader.camouflage = [...]` written
/// without quotes) into dotted keys; other values are leaves.
fn flatten(prefix: &str, v: toml::Value, out: &mut Vec<(String, toml::Value)>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&format!("{prefix}.{k}"), v, out);
            }
        }
        v => out.push((prefix.to_string(), v)),
    }
}

/// The entries of a key table in file order, nested tables flattened, each
/// with its line.
fn entries(text: &str, map: KeyTable, flatten_tables: bool) -> Vec<(String, toml::Value, usize)> {
    let mut items: Vec<(usize, String, toml::Value)> = map
        .into_iter()
        .map(|(k, v)| {
            let start = k.span().start;
            (start, k.into_inner(), v.into_inner())
        })
        .collect();
    items.sort_by_key(|(s, _, _)| *s);
    let mut out = Vec::new();
    for (start, k, v) in items {
        let line = line_of(text, start);
        let mut flat = Vec::new();
        if flatten_tables {
            flatten(&k, v, &mut flat);
        } else {
            flat.push((k, v));
        }
        out.extend(flat.into_iter().map(|(k, v)| (k, v, line)));
    }
    out
}

/// Sets `value` at the dotted `key` of `table`, creating tables on the way;
/// a table value is laid over what is there, key by key.
pub(super) fn set_dotted(
    table: &mut toml::Table,
    key: &str,
    value: toml::Value,
) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.trim().is_empty()) {
        return Err("not a dotted scenario key (an empty part)".into());
    }
    let (last, path) = parts.split_last().ok_or("an empty key")?;
    let mut t = table;
    for (i, p) in path.iter().enumerate() {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => {
                return Err(format!(
                    "`{}` is not a table in the scenario",
                    parts[..=i].join(".")
                ));
            }
        };
    }
    match (t.get_mut(*last), value) {
        (Some(toml::Value::Table(old)), toml::Value::Table(new)) => {
            for (k, v) in new {
                set_dotted(old, &k, v)?;
            }
        }
        (_, v) => {
            t.insert(last.to_string(), v);
        }
    }
    Ok(())
}

pub(super) fn describe_assignments(a: &[&Assignment]) -> String {
    let parts: Vec<String> = a.iter().map(|a| format!("{}={}", a.key, a.value)).collect();
    format!("({})", parts.join(", "))
}
