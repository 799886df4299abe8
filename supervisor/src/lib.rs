//! # peg-supervisor
//!
//! The `peg` command (`src/main.rs`, one file a command in `commands/`) and
//! the little library it has of its own: the mental-map snapshots of a game
//! (`snapshot`) and MCAP export of a replay (`mcap_export`). The game core
//! (`peg-game`), the process hosts (`peg-hosts`) and the lab (`peg-lab`)
//! are re-exported here by module (`peg_supervisor::referee`,
//! `peg_supervisor::processes`, ...), so the end-to-end tests and the
//! bench name everything through this one crate.
//!
//! It must not contain model logic that belongs to world or agent, nor
//! logic of a game, a host or an experiment: those crates own it.

pub mod mcap_export;
pub mod snapshot;

pub use peg_game::{
    GameError, GameOptions, GameReport, GameResult, InProcess, Observer, Outcome, PlayerFault,
    Players, Proposal, Referee, RefereeError, play,
};
pub use peg_game::{game, learning, referee, reference, replay, result};
pub use peg_hosts::{Transport, processes};
pub use peg_lab::{bench, stats, sweep};
