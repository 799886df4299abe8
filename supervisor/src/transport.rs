//! Which transport a multi-process game runs over (`--transport`):
//! iceoryx2 shared memory ([`MultiProcess`], the default) or Unix domain
//! sockets ([`UdsHost`]). Both hosts play the same turns through
//! [`crate::game::play_on`], so a game gives the same result over either.

use crate::game::{GameOptions, GameReport, Host, Timing};
use crate::processes::{self, Launch, MultiProcess, ProcessError, TurnStats};
use crate::uds::{self, UdsHost};
use peg_learner::Learner;
use peg_world::scenario::AgentRole;
use peg_world::{Scenario, Terrain};
use std::time::Duration;

/// A transport between the supervisor and the agent processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Transport {
    Iceoryx2,
    Uds,
}

impl Transport {
    /// The name on the command line and in the Bench object.
    pub const fn name(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Uds => "uds",
        }
    }
}

/// What the benchmark needs of a multi-process host besides [`Host`].
pub trait ProcessHost: Host + Sized {
    fn start_with(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
        learners: &[(AgentRole, Learner)],
    ) -> Result<Self, ProcessError>;
    /// Turn, overhead and attach times so far.
    fn stats(&self) -> &TurnStats;
    /// The decision times `role`'s process reported.
    fn timing(&self, role: AgentRole) -> Option<&Timing>;
    /// Stops and reaps every process.
    fn shutdown(&mut self, grace: Duration);
}

impl ProcessHost for MultiProcess {
    fn start_with(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
        learners: &[(AgentRole, Learner)],
    ) -> Result<Self, ProcessError> {
        MultiProcess::start_with(scenario, terrain, launch, learners)
    }
    fn stats(&self) -> &TurnStats {
        MultiProcess::stats(self)
    }
    fn timing(&self, role: AgentRole) -> Option<&Timing> {
        MultiProcess::timing(self, role)
    }
    fn shutdown(&mut self, grace: Duration) {
        MultiProcess::shutdown(self, grace)
    }
}

impl ProcessHost for UdsHost {
    fn start_with(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
        learners: &[(AgentRole, Learner)],
    ) -> Result<Self, ProcessError> {
        UdsHost::start_with(scenario, terrain, launch, learners)
    }
    fn stats(&self) -> &TurnStats {
        UdsHost::stats(self)
    }
    fn timing(&self, role: AgentRole) -> Option<&Timing> {
        UdsHost::timing(self, role)
    }
    fn shutdown(&mut self, grace: Duration) {
        UdsHost::shutdown(self, grace)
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
        Transport::Iceoryx2 => processes::play_multi(scenario, terrain, label, opts, launch),
        Transport::Uds => uds::play_uds(scenario, terrain, label, opts, launch),
    }
}
