//! Which transport a multi-process game runs over (`--transport`):
//! iceoryx2 shared memory ([`ShmLink`], the default) or Unix domain
//! sockets ([`UdsLink`]): the one host of [`crate::processes`],
//! [`MultiProcess`], over either link. It plays the turns through
//! [`crate::game::play_on`] ([`play_with`]), so a game gives the same
//! result over either. Here too: the learning agents' start values and
//! learned values, and an answer turned into a proposal.

use crate::game::{GameError, GameOptions, GameReport, Timing, play_on, referee_for};
use crate::processes::{Launch, Link, MultiProcess, ProcessError, ShmLink, TurnStats, UdsLink};
use crate::referee::Proposal;
use peg_agent::AgentConfig;
use peg_learner::{Learner, Rates, values};
use peg_protocol::shm::{self, MoveMsg, SchemaError};
use peg_protocol::wire;
use peg_world::scenario::{AgentRole, GameAgent};
use peg_world::{Scenario, Terrain};
use std::path::Path;
use std::time::{Duration, Instant};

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
    }
}

/// Plays a whole game over the link `L`: the same loop as
/// [`crate::game::play`]. Returns the report and the turn times.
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

/// The scenario's agents, in the order the hosts seat them.
pub(crate) fn game_agents(scenario: &Scenario) -> Result<Vec<GameAgent>, GameError> {
    scenario
        .game_agents()
        .map_err(|(field, message)| GameError::Scenario {
            label: "scenario".into(),
            field,
            message,
        })
}

/// A problem with the scenario's name field (its learning identity).
pub(crate) fn scenario_err(message: String) -> GameError {
    GameError::Scenario {
        label: "scenario".into(),
        field: "name".into(),
        message,
    }
}

/// A game error of `role`'s agent.
pub(crate) fn agent_err(role: AgentRole, message: String) -> GameError {
    GameError::Agent {
        role: role.name().to_string(),
        message,
    }
}

/// A learning agent's start, or `None` for an agent that does not learn:
/// its rates, the learner the in-process agent would start from (the one
/// in `learners`, else new values from its own stream) and that learner's
/// value file bytes under `identity`.
pub(crate) fn start_values(
    scenario: &Scenario,
    role: AgentRole,
    learners: &[(AgentRole, Learner)],
    identity: &str,
) -> Result<Option<(Rates, Learner, Vec<u8>)>, GameError> {
    let Some((rates, cfg)) =
        AgentConfig::from_scenario(scenario, role).and_then(|cfg| Some((cfg.learning?, cfg)))
    else {
        return Ok(None);
    };
    let name = role.name();
    let learner = learners
        .iter()
        .find(|(r, _)| *r == role)
        .map(|(_, l)| l.clone())
        .or_else(|| cfg.new_learner())
        .ok_or_else(|| scenario_err(format!("the {name} has no learner")))?;
    let start =
        values::encode(&learner, identity, name).map_err(|e| scenario_err(e.to_string()))?;
    Ok(Some((rates, learner, start)))
}

/// The learner in the value file bytes `role`'s agent sent back at the
/// game's end, checked against `identity` and `rates`.
pub(crate) fn learned(
    bytes: &[u8],
    role: AgentRole,
    identity: &str,
    rates: Rates,
) -> Result<Learner, GameError> {
    let name = role.name();
    let label = Path::new(&shm::learned_service(name)).to_path_buf();
    values::decode(bytes, &label)
        .and_then(|f| {
            // The agent's own learner of this game: its coding is the scenario's.
            let coding = f.learner.coding();
            values::check(f, &label, identity, name, rates, coding)
        })
        .map_err(|e| agent_err(role, e.to_string()))
}

/// The referee's proposal in the answer `m`; its decision time goes into
/// `timing` and raises `slowest` (ns) to it.
pub(crate) fn proposal(
    m: &MoveMsg,
    timing: &mut Timing,
    slowest: &mut u64,
) -> Result<Proposal, SchemaError> {
    let a = wire::answer(m)?;
    *slowest = (*slowest).max(a.decision_ns);
    timing.record(Duration::from_nanos(a.decision_ns.max(1)));
    Ok(Proposal {
        target: a.target,
        kind: a.kind,
        violations: a.violations,
        delay_high: a.delay_high,
    })
}
