//! The assignments of a sweep file (`mode`, `[set]`, `[grid]`,
//! `[[list]]`): scenario keys set to values, each with its line, and how
//! one is laid into a scenario table.

use std::collections::BTreeMap;
use toml::Spanned;
/// One scenario key set to one value, and where the sweep file says so.
#[derive(Debug, Clone)]
pub(super) struct Assignment {
    pub(super) key: String,
    pub(super) value: toml::Value,
    pub(super) line: usize,
    /// For messages: `grid key `k`, value 2` or `list entry 3, key `k``.
    pub(super) place: String,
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
pub(super) fn entries(
    text: &str,
    map: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    flatten_tables: bool,
) -> Vec<(String, toml::Value, usize)> {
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
