//! A sweep's rows in the sweep's own order, one per game, from any number
//! of results files: the summary of one file, and `peg sweep --merge`
//! joining the files of its shards (docs/scale-out.md). It reads rows; it
//! does not play games or write files.

use super::{Game, SweepError};
use std::collections::HashMap;

/// The rows of a sweep's games found in some results files.
#[derive(Debug, Default)]
pub struct Merged {
    /// One row per key of the sweep that some file holds, in the sweep's
    /// order (the order of `Sweep::games`, runs within a game in order).
    pub rows: Vec<csv::StringRecord>,
    /// Keys of the sweep that no file holds.
    pub missing: usize,
    /// Rows whose key is no game of this sweep (another grid, a changed
    /// base scenario, another shard's games), left out.
    pub foreign: usize,
    /// Rows of a key seen before with the same trajectory, left out.
    pub duplicates: usize,
}

/// The rows of `games` among `sources` (each row with the name of the file
/// it is from), one per key, in the sweep's order. `hash_column` is the
/// index of `trajectory_hash`: a key whose rows have two different hashes
/// is an error naming both files, for the same game played two ways is a
/// different build of peg on some host (the timing columns may differ, the
/// game may not).
pub fn in_sweep_order<'a>(
    games: &[Game],
    sources: impl IntoIterator<Item = (&'a str, &'a csv::StringRecord)>,
    hash_column: Option<usize>,
) -> Result<Merged, SweepError> {
    let mut order: HashMap<&str, usize> = HashMap::new();
    for k in games.iter().flat_map(|g| &g.keys) {
        let n = order.len();
        order.entry(k.as_str()).or_insert(n);
    }
    let mut slots: Vec<Option<(&str, &csv::StringRecord)>> = vec![None; order.len()];
    let mut merged = Merged::default();
    for (file, row) in sources {
        let key = row.get(0).unwrap_or_default();
        let Some(&i) = order.get(key) else {
            merged.foreign += 1;
            continue;
        };
        match slots[i] {
            None => slots[i] = Some((file, row)),
            Some((first_file, first)) => {
                let hash =
                    |r: &csv::StringRecord| hash_column.and_then(|c| r.get(c)).map(str::to_string);
                if hash(first) != hash(row) {
                    return Err(SweepError::Conflict {
                        key: key.to_string(),
                        first: format!("{first_file} ({})", hash(first).unwrap_or_default()),
                        second: format!("{file} ({})", hash(row).unwrap_or_default()),
                    });
                }
                merged.duplicates += 1;
            }
        }
    }
    merged.missing = slots.iter().filter(|s| s.is_none()).count();
    merged.rows = slots
        .into_iter()
        .flatten()
        .map(|(_, r)| r.clone())
        .collect();
    Ok(merged)
}
