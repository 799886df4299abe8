//! # peg-lab
//!
//! Experiments over many games: parameter sweeps ([`sweep`], `peg sweep`),
//! the decision-latency bench over both process layouts ([`bench`](mod@bench),
//! `peg bench`), and the one statistics module ([`stats`]) that every
//! report of peg quotes its means, intervals and rates from (`peg sweep
//! --summary`, `peg learn`, `peg bench`).
//!
//! It must not decide anything a game computes: it plays games through
//! `peg-game` (in process) and `peg-hosts` (one process per agent) and
//! reads their results. Nor does it parse a command line: the `peg`
//! command does that.

pub mod bench;
pub mod stats;
pub mod sweep;
