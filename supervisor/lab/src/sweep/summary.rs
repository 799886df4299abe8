//! Summary statistics of a results file's rows, per group of the `by`
//! columns (`peg sweep --summary`).

use super::SweepError;
use crate::stats::{Rate, Stat, rate, stat};
use serde::Serialize;
use std::collections::HashMap;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupSummary {
    /// The group's value of each `by` column.
    pub values: Vec<String>,
    pub n: usize,
    pub stats: Vec<Stat>,
    pub rates: Vec<Rate>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub by: Vec<String>,
    pub groups: Vec<GroupSummary>,
}

impl GroupSummary {
    pub fn stat(&self, column: &str) -> Option<&Stat> {
        self.stats.iter().find(|s| s.column == column)
    }
    pub fn rate(&self, column: &str) -> Option<&Rate> {
        self.rates.iter().find(|s| s.column == column)
    }
}

/// The outcomes, in the order their rates are listed.
const OUTCOMES: [&str; 4] = ["captured", "reached", "timeout", "stuck"];

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Numeric,
    Boolean,
    Outcome,
    Skip,
}

/// Summarises `rows` (of a file with `header`) per group of the `by`
/// columns, groups in the order they first appear. Result columns are the
/// ones after `mode`: numbers get mean, sd and CI; `true`/`false` columns
/// and each outcome get a rate.
pub fn summarise(
    header: &[String],
    rows: &[csv::StringRecord],
    by: &[String],
) -> Result<Summary, SweepError> {
    let by_idx = by_columns(header, by)?;
    let kinds = column_kinds(header, rows);
    let outcomes = outcome_names(header, rows);
    let groups = groups(rows, &by_idx)
        .into_iter()
        .map(|(values, rs)| group_summary(header, &kinds, &outcomes, values, &rs))
        .collect();
    Ok(Summary {
        by: by.to_vec(),
        groups,
    })
}

fn column(header: &[String], name: &str) -> Option<usize> {
    header.iter().position(|h| h == name)
}

/// The index of each `by` column.
fn by_columns(header: &[String], by: &[String]) -> Result<Vec<usize>, SweepError> {
    let mut by_idx = Vec::new();
    for b in by {
        match column(header, b) {
            Some(i) => by_idx.push(i),
            None => {
                return Err(SweepError::By(format!(
                    "no column `{b}`; the columns are {}",
                    header.join(", ")
                )));
            }
        }
    }
    Ok(by_idx)
}

/// How each result column (those after `mode`) is summarised, read from
/// its cells.
fn column_kinds(header: &[String], rows: &[csv::StringRecord]) -> Vec<(usize, Kind)> {
    let first_result = column(header, "mode").map_or(header.len(), |m| m + 1);
    (first_result..header.len())
        .map(|i| {
            let name = header[i].as_str();
            let cells = || {
                rows.iter()
                    .filter_map(|r| r.get(i))
                    .filter(|c| !c.is_empty())
            };
            let kind = if name == "outcome" {
                Kind::Outcome
            } else if name == "trajectory_hash" {
                Kind::Skip
            } else if cells().next().is_some() && cells().all(|c| c == "true" || c == "false") {
                Kind::Boolean
            } else if cells().all(|c| c.parse::<f64>().is_ok()) {
                Kind::Numeric
            } else {
                Kind::Skip
            };
            (i, kind)
        })
        .collect()
}

/// The outcomes that get a rate: [`OUTCOMES`], then any other the rows
/// have, sorted.
fn outcome_names(header: &[String], rows: &[csv::StringRecord]) -> Vec<String> {
    let mut outcomes: Vec<String> = OUTCOMES.iter().map(|s| s.to_string()).collect();
    if let Some(o) = column(header, "outcome") {
        let mut extra: Vec<String> = rows
            .iter()
            .filter_map(|r| r.get(o))
            .filter(|c| !c.is_empty() && !OUTCOMES.contains(c))
            .map(str::to_string)
            .collect();
        extra.sort();
        extra.dedup();
        outcomes.extend(extra);
    }
    outcomes
}

/// The rows per group: the values of the `by_idx` columns, and the rows
/// that have them, groups in the order they first appear.
fn groups<'a>(
    rows: &'a [csv::StringRecord],
    by_idx: &[usize],
) -> Vec<(Vec<String>, Vec<&'a csv::StringRecord>)> {
    let mut order: Vec<Vec<String>> = Vec::new();
    let mut members: HashMap<Vec<String>, Vec<&csv::StringRecord>> = HashMap::new();
    for r in rows {
        let vals: Vec<String> = by_idx
            .iter()
            .map(|&i| r.get(i).unwrap_or_default().to_string())
            .collect();
        members
            .entry(vals.clone())
            .or_insert_with(|| {
                order.push(vals);
                Vec::new()
            })
            .push(r);
    }
    order
        .into_iter()
        .map(|values| {
            let rs = members.remove(&values).unwrap_or_default();
            (values, rs)
        })
        .collect()
}

/// The statistics and rates of one group's rows `rs`.
fn group_summary(
    header: &[String],
    kinds: &[(usize, Kind)],
    outcomes: &[String],
    values: Vec<String>,
    rs: &[&csv::StringRecord],
) -> GroupSummary {
    let mut stats = Vec::new();
    let mut rates = Vec::new();
    for &(i, kind) in kinds {
        let cells: Vec<&str> = rs
            .iter()
            .filter_map(|r| r.get(i))
            .filter(|c| !c.is_empty())
            .collect();
        match kind {
            Kind::Numeric => {
                let xs: Vec<f64> = cells.iter().filter_map(|c| c.parse().ok()).collect();
                stats.push(stat(&header[i], &xs));
            }
            Kind::Boolean => {
                let k = cells.iter().filter(|c| **c == "true").count();
                rates.push(rate(&header[i], k, cells.len()));
            }
            Kind::Outcome => {
                for o in outcomes {
                    let k = cells.iter().filter(|c| **c == o).count();
                    rates.push(rate(&format!("outcome={o}"), k, cells.len()));
                }
            }
            Kind::Skip => {}
        }
    }
    GroupSummary {
        values,
        n: rs.len(),
        stats,
        rates,
    }
}
