//! # peg-supervisor
//!
//! The library half of the `peg` command: the referee (`SPEC §8`), the
//! in-process game host, and the result and replay records (CONTRACT).
//! The binary (`src/main.rs`) adds the command line.
//!
//! It must not contain model logic that belongs to world or agent.

pub mod bench;
mod child;
pub mod mcap_export;
pub mod processes;
pub mod snapshot;
pub mod stats;
pub mod sweep;
pub mod transport;

// The game core lives in `peg-game`; its modules are re-exported under
// their old paths so `peg_supervisor::referee::Tick` and the like still name them.
pub use peg_game::{
    GameError, GameOptions, GameReport, GameResult, InProcess, Observer, Outcome, PlayerFault,
    Players, Proposal, Referee, RefereeError, play,
};
pub use peg_game::{game, learning, referee, reference, replay, result};
