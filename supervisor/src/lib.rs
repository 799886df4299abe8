//! # peg-supervisor
//!
//! The library half of the `peg` command: the referee (`SPEC §8`), the
//! in-process game host, and the result and replay records (CONTRACT).
//! The binary (`src/main.rs`) adds the command line.
//!
//! It must not contain model logic that belongs to world or agent.

pub mod bench;
mod child;
pub mod game;
pub mod learning;
pub mod mcap_export;
pub mod processes;
pub mod referee;
pub mod reference;
pub mod replay;
pub mod result;
pub mod snapshot;
pub mod stats;
pub mod sweep;
pub mod transport;

pub use game::{GameError, GameOptions, GameReport, InProcess, Observer, play};
pub use referee::{Outcome, PlayerFault, Players, Proposal, Referee, RefereeError};
pub use result::GameResult;
