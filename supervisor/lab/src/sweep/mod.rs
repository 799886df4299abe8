//! Parameter sweeps (`peg sweep`, `docs/sweeps.md`): many in-process games
//! over a grid or list of scenario settings and seeds, one CSV row per game
//! (per run in learning sweeps), resumable, and their summary statistics.
//!
//! The sweep file names a base scenario and, per dotted scenario key, the
//! values to try. A value is applied the generic way: set at its dotted key
//! in the base scenario's TOML table, and the table is parsed again by
//! [`Scenario::parse`], so every scenario key can be swept and every refusal
//! is the scenario parser's, reported at the sweep file's line.
//!
//! Each game has a stable key (a hash of the base scenario, the game's
//! parameter values, its seed and run), written in the CSV's `key` column:
//! resuming skips the games whose keys are already there. Every column but
//! the decision times (`*.decision_us.*`, wall-clock) is a function of the
//! key, whatever the number of worker threads.
//!
//! The files follow a sweep's phases: `parse` reads the sweep file (runs,
//! seeds) and expands it into points, from the assignments of `assign`
//! laid over the base scenario of `base`; `terrains` builds the terrains
//! games share before play, and `play` plays the games on worker threads;
//! `columns` lays a game's result out as a CSV row, `store` reads and
//! appends the results file; `summary` summarises its rows per group.

mod assign;
mod base;
mod columns;
mod merge;
mod parse;
mod play;
mod store;
mod summary;
mod terrains;
#[cfg(test)]
mod tests;

pub use crate::stats::{Rate, Stat, rate, stat, t95};
pub use columns::{AGENT_FIELDS, LEGACY_AGENT_FIELDS};
pub use merge::{Merged, in_sweep_order};
pub use peg_hosts::processes::Layout;
pub use play::{run_parallel, run_parallel_with};
pub use store::{CsvOut, Existing, encode_rows, lock_results_file, read_csv};
pub use summary::{GroupSummary, Summary, summarise};
pub use terrains::Terrains;

use peg_world::scenario::AgentRole;
use peg_world::{Scenario, ScenarioError};
use sha2::{Digest, Sha256};

/// At most this many seeds, runs and games in one sweep: a typo such as
/// `to = 1e9` is refused instead of exhausting memory.
const MAX_GAMES: usize = 10_000_000;
const MAX_RUNS: i64 = 100_000;

/// Why a sweep cannot be read, played or summarised. Messages name the
/// file and the line or field.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// Another `peg sweep` holds the results file.
    #[error(
        "{file}: another peg sweep is writing this file; wait for it to end, or give another --out"
    )]
    Busy { file: String },
    /// Syntax, types and unknown keys of the sweep file: toml's message
    /// carries the line and column.
    #[error("{file}: {message}")]
    Toml { file: String, message: String },
    /// A field of the sweep file with a bad value.
    #[error("{file}:{line}: `{field}`: {message}")]
    Invalid {
        file: String,
        line: usize,
        field: String,
        message: String,
    },
    /// A value of a grid or list key that the scenario refuses.
    #[error("{file}:{line}: {place}: {message}")]
    Value {
        file: String,
        line: usize,
        place: String,
        message: String,
    },
    /// The base scenario itself is refused.
    #[error("{file}: base scenario: {source}")]
    Base {
        file: String,
        #[source]
        source: Box<ScenarioError>,
    },
    /// A combination (grid point, seed) that the scenario or its terrain refuses.
    #[error("{file}: {place}: {message}")]
    Game {
        file: String,
        place: String,
        message: String,
    },
    /// A game that could be set up failed while playing (exit 1).
    #[error("{file}: {place}: {source}")]
    Play {
        file: String,
        place: String,
        #[source]
        source: Box<peg_hosts::processes::ProcessError>,
    },
    /// The results file cannot be read as this sweep's.
    #[error("{file}:{line}: {message}")]
    Csv {
        file: String,
        line: u64,
        message: String,
    },
    /// The results file was written by another sweep (other columns).
    #[error("{file}: {message}")]
    Foreign { file: String, message: String },
    /// One game with two different trajectories in the results files.
    #[error(
        "game {key} has two different trajectories: {first} and {second}; were they played by two different builds of peg? Every host must run the same binary (docs/scale-out.md)"
    )]
    Conflict {
        key: String,
        first: String,
        second: String,
    },
    #[error("--by: {0}")]
    By(String),
}

/// One combination of parameter values (a grid point or a list entry).
#[derive(Debug, Clone)]
pub struct Point {
    /// One CSV cell per parameter column (empty: the base scenario's value).
    pub cells: Vec<String>,
    /// The canonical text the game keys hash.
    canon: String,
    /// The resolved scenario (seed still the base's).
    scenario: Scenario,
}

/// One game of the sweep: a point and a seed (and, in learning sweeps,
/// the runs 1..N played in sequence with the learners carried over).
#[derive(Debug, Clone)]
pub struct Game {
    pub point: usize,
    pub seed: u64,
    /// The key of each run's row (one key without `runs`).
    pub keys: Vec<String>,
}

impl Game {
    /// Whether the game belongs to shard `k` of `n` (1-based, `peg sweep
    /// --shard K/N`): its first key, read as a number, modulo `n` is
    /// `k - 1`. Keys are SHA-256 digests, so shards get about as many games
    /// each; a game is in exactly one shard, whatever the host
    /// (`docs/scale-out.md`).
    pub fn in_shard(&self, k: u64, n: u64) -> bool {
        let first = self.keys.first().map_or("", String::as_str);
        let v = u64::from_str_radix(first, 16).unwrap_or(0);
        n > 0 && v % n == k - 1
    }
}

/// A parsed and expanded sweep, every game checked against the scenario parser.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep file, as named in messages.
    pub file: String,
    /// Parameter columns: the dotted keys, grid keys first (file order),
    /// then keys only list entries set.
    pub params: Vec<String>,
    pub seeds: Vec<u64>,
    /// Learning sweeps: runs per game (`runs = N`).
    pub runs: Option<u32>,
    pub points: Vec<Point>,
    /// The roles that play in some game, in role order (their columns).
    pub roles: Vec<AgentRole>,
    base_digest: String,
}

/// The value of a scenario `Toml` error without toml's location, which
/// would point into the generated table rather than any file of the user.
fn scenario_message(e: &ScenarioError) -> String {
    match e {
        ScenarioError::Toml { file, message } => {
            let last = message
                .lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .unwrap_or(message)
                .trim();
            format!("{file}: {last}")
        }
        e => e.to_string(),
    }
}

fn sha_hex(text: &str) -> String {
    peg_world::terrain::hex(&Sha256::digest(text.as_bytes()))
}

fn invalid(file: &str, line: usize, field: &str, message: impl Into<String>) -> SweepError {
    SweepError::Invalid {
        file: file.to_string(),
        line,
        field: field.to_string(),
        message: message.into(),
    }
}

impl Sweep {
    /// Every game, points outermost, then seeds.
    pub fn games(&self) -> Vec<Game> {
        let mut out = Vec::with_capacity(self.points.len() * self.seeds.len());
        for (i, p) in self.points.iter().enumerate() {
            for &seed in &self.seeds {
                let keys = match self.runs {
                    None => vec![self.key(p, seed, None)],
                    Some(n) => (1..=n).map(|r| self.key(p, seed, Some(r))).collect(),
                };
                out.push(Game {
                    point: i,
                    seed,
                    keys,
                });
            }
        }
        out
    }

    fn key(&self, p: &Point, seed: u64, run: Option<u32>) -> String {
        let mut text = format!(
            "peg-sweep-v1\n{}\n{}seed={seed}\n",
            self.base_digest, p.canon
        );
        if let Some(r) = run {
            text.push_str(&format!("run={r}\n"));
        }
        sha_hex(&text)[..16].to_string()
    }

    /// The scenario a game plays (its seed set).
    pub fn scenario(&self, g: &Game) -> Scenario {
        Scenario {
            seed: g.seed,
            ..self.points[g.point].scenario.clone()
        }
    }

    /// The game in words, for messages: its parameter values and seed.
    pub fn describe(&self, g: &Game) -> String {
        let p = &self.points[g.point];
        let mut parts: Vec<String> = self
            .params
            .iter()
            .zip(&p.cells)
            .filter(|(_, c)| !c.is_empty())
            .map(|(k, c)| format!("{k}={c}"))
            .collect();
        parts.push(format!("seed {}", g.seed));
        format!("game ({})", parts.join(", "))
    }
}
