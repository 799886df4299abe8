//! # peg-hosts
//!
//! The process hosts (`docs/processes.md`): a game with one process per
//! agent (and a world process over iceoryx2), driven by the referee of
//! `peg-game` through its `Players` trait. One host, [`MultiProcess`],
//! over a [`Link`]: iceoryx2 shared memory ([`ShmLink`]) or Unix sockets
//! ([`UdsLink`]). It owns starting and stopping the children, deadlines
//! and refused answers, restarts of dead, hung or replaced agents and of a
//! dead world, `peg ctl` requests, and processes that stay for the next
//! game ([`ProcessSet`]).
//!
//! It must not decide anything a game computes (that is the referee's and
//! the agents'), nor parse a command line: the `peg` command does that and
//! hands it a [`Launch`].

mod child;
pub mod processes;
pub mod state;
pub mod watcher;

pub use processes::{
    Launch, Link, MultiProcess, ProcessError, ProcessSet, Processes, ShmLink, Transport, TurnStats,
    UdsHost, UdsLink, ZenohHost, ZenohLink, play, play_with,
};
