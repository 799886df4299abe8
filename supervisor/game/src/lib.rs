//! # peg-game
//!
//! The game core: the referee (`SPEC §8`), the game loop and its
//! [`Players`] trait, the in-process host ([`InProcess`]), the result and
//! replay records (`docs/cli.md`, `docs/replay.md`), the full-knowledge
//! reference paths of a game, and where a game's value files live.
//!
//! It must not start processes, open sockets or shared memory, or parse a
//! command line: the process hosts (`peg-hosts`) and the `peg` command
//! (`peg-supervisor`) build on it. Nor may it hold model logic that belongs
//! to the world or the agent. `tests/tests/tidy.rs` holds it to the first
//! rule through its manifest.

pub mod game;
pub mod learning;
pub mod referee;
pub mod reference;
pub mod replay;
pub mod result;

pub use game::{GameError, GameOptions, GameReport, InProcess, Observer, play};
pub use referee::{Outcome, PlayerFault, Players, Proposal, Referee, RefereeError};
pub use result::GameResult;
