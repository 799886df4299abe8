//! Which transport a multi-process game runs over (`--transport`):
//! iceoryx2 shared memory ([`ShmLink`], the default) or Unix domain
//! sockets ([`UdsLink`]): the one host, [`MultiProcess`], over either
//! link. It plays the turns through [`peg_game::game::play_on`]
//! ([`play_with`]), so a game gives the same result over either.

use super::{Launch, Link, MultiProcess, ProcessError, ShmLink, TurnStats, UdsLink, ZenohLink};
use peg_game::game::{GameOptions, GameReport, play_on, referee_for};
use peg_world::{Scenario, Terrain};
use std::time::{Duration, Instant};

/// A transport between the supervisor and the agent processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Transport {
    Iceoryx2,
    Uds,
    /// zenoh over TCP: agents on this host or others (`Launch::listen`).
    Zenoh,
}

impl Transport {
    /// The name on the command line and in the Bench object.
    pub const fn name(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Uds => "uds",
            Transport::Zenoh => "zenoh",
        }
    }
}

/// Plays a whole game one process per agent over `transport`.
pub fn play(
    transport: Transport,
    scenario: &Scenario,
    terrain: &Terrain,
    label: &str,
    opts: &GameOptions,
    launch: &Launch,
) -> Result<(GameReport, TurnStats), ProcessError> {
    match transport {
        Transport::Iceoryx2 => play_with::<ShmLink>(scenario, terrain, label, opts, launch),
        Transport::Uds => play_with::<UdsLink>(scenario, terrain, label, opts, launch),
        Transport::Zenoh => play_with::<ZenohLink>(scenario, terrain, label, opts, launch),
    }
}

/// Plays a whole game over the link `L`: the same loop as
/// [`peg_game::play`]. Returns the report and the turn times.
pub fn play_with<L: Link>(
    scenario: &Scenario,
    terrain: &Terrain,
    label: &str,
    opts: &GameOptions,
    launch: &Launch,
) -> Result<(GameReport, TurnStats), ProcessError> {
    let view = terrain.view();
    let referee = referee_for(scenario, view, label)?;
    let mut host = MultiProcess::<L>::start_with(scenario, terrain, launch, &opts.learners)?;
    let t = Instant::now();
    let report = play_on(scenario, view, opts, referee, &mut host, &mut ());
    let mut stats = host.stats().clone();
    stats.played = t.elapsed();
    let t = Instant::now();
    host.shutdown(Duration::from_secs(2));
    drop(host);
    stats.stopped = t.elapsed();
    match report {
        Ok(r) => Ok((r, stats)),
        Err(_) if peg_ipc::stop_requested() => Err(ProcessError::Interrupted),
        Err(e) => Err(e.into()),
    }
}
