//! One game in one process: the agents live here, the [`Referee`] drives
//! them through [`Players`], and the run is summed up as the result object
//! and, on request, the replay records and paths for `map.png`.

use crate::referee::{PlayerFault, Players, Proposal, Referee, RefereeError, Tick};
use crate::result::{
    AgentResult, CaptureRecord, DecisionUs, EndRecord, EventRecord, GameResult, KindRecord,
    REPLAY_FORMAT, ReplayHeader, Roles, TickRecord,
};
use hdrhistogram::Histogram;
use peg_agent::{Agent, AgentConfig, Network, NetworkError, Observation, Player, Window};
use peg_learner::Learner;
use peg_world::scenario::AgentRole;
use peg_world::{Cell, Scenario, Terrain, TerrainView};
use std::time::{Duration, Instant};

/// Why a game could not be set up or played.
#[derive(Debug, thiserror::Error)]
pub enum GameError {
    #[error("{label}: {source}")]
    Network {
        label: String,
        #[source]
        source: NetworkError,
    },
    #[error("{label}: `{field}`: {message}")]
    Scenario {
        label: String,
        field: String,
        message: String,
    },
    #[error(transparent)]
    Referee(#[from] RefereeError),
    /// An agent process failed a step outside the turns (learning modes:
    /// its learned values at the game's end).
    #[error("the {role} process: {message}")]
    Agent { role: String, message: String },
}

/// Decision times of one agent, in nanoseconds.
#[derive(Debug, Clone)]
pub struct Timing {
    hist: Histogram<u64>,
}

impl Default for Timing {
    fn default() -> Self {
        // 1 ns .. 1 hour, 3 significant digits.
        Timing {
            hist: Histogram::new_with_bounds(1, 3_600_000_000_000, 3)
                .expect("valid histogram bounds"),
        }
    }
}

impl Timing {
    pub fn record(&mut self, d: Duration) {
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        self.hist.saturating_record(ns.max(1));
    }

    /// Adds every time recorded in `other` (e.g. the games of a benchmark).
    pub fn add(&mut self, other: &Timing) {
        // Same bounds on both sides, so adding cannot fail.
        let _ = self.hist.add(&other.hist);
    }

    /// The recorded times, in nanoseconds.
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.hist
    }

    /// p50 / p90 / p99 / max in microseconds (zeros before any decision).
    pub fn summary(&self) -> DecisionUs {
        if self.hist.is_empty() {
            return DecisionUs::default();
        }
        let us = |ns: u64| ns as f64 / 1000.0;
        DecisionUs {
            p50: us(self.hist.value_at_quantile(0.50)),
            p90: us(self.hist.value_at_quantile(0.90)),
            p99: us(self.hist.value_at_quantile(0.99)),
            max: us(self.hist.max()),
        }
    }
}

/// A seat of the in-process host.
#[derive(Debug)]
struct Seat {
    role: AgentRole,
    agent: Player,
    timing: Timing,
}

/// The in-process host: owns the agents and answers the referee by
/// calling [`Player::decide`] on a [`Window`] of the shared terrain: each
/// agent plays the policy its scenario names (`policy`, docs/policies.md).
#[derive(Debug)]
pub struct InProcess<'t> {
    view: TerrainView<'t>,
    seats: Vec<Seat>,
    deadline: Option<Duration>,
    slow: u32,
}

impl<'t> InProcess<'t> {
    /// Loads one network per agent and builds the scenario's agents.
    pub fn new(scenario: &Scenario, view: TerrainView<'t>, label: &str) -> Result<Self, GameError> {
        let agents = scenario
            .game_agents()
            .map_err(|(field, message)| GameError::Scenario {
                label: label.to_string(),
                field,
                message,
            })?;
        let mut seats = Vec::with_capacity(agents.len());
        for a in agents {
            let net = Network::load(&scenario.fis).map_err(|source| GameError::Network {
                label: label.to_string(),
                source,
            })?;
            let cfg = AgentConfig::from_scenario(scenario, a.role).ok_or_else(|| {
                GameError::Scenario {
                    label: label.to_string(),
                    field: format!("agents.{}", a.role.name()),
                    message: "does not play in this mode".into(),
                }
            })?;
            seats.push(Seat {
                role: a.role,
                agent: Player::new(a.policy, cfg, net),
                timing: Timing::default(),
            });
        }
        Ok(InProcess {
            view,
            seats,
            deadline: None,
            slow: 0,
        })
    }

    /// In process a decision cannot be pre-empted, so the deadline is not
    /// enforced (the move always counts, keeping in-process games a pure
    /// function of scenario and seed); decisions slower than it are logged
    /// and counted in [`InProcess::slow_decisions`], not in `missed_deadlines`.
    pub fn set_deadline(&mut self, d: Option<Duration>) {
        self.deadline = d;
    }

    pub fn slow_decisions(&self) -> u32 {
        self.slow
    }

    /// The agent of `role`, e.g. to record snapshots of its decisions
    /// (`Agent::set_recording`, then `Agent::snapshot` after a tick).
    /// Only the fuzzy agent has them: `None` for the other policies.
    pub fn agent_mut(&mut self, role: AgentRole) -> Option<&mut Agent> {
        self.player_mut(role).and_then(Player::fuzzy_mut)
    }

    /// The player of `role`, whatever its policy.
    pub fn player_mut(&mut self, role: AgentRole) -> Option<&mut Player> {
        self.seats
            .iter_mut()
            .find(|s| s.role == role)
            .map(|s| &mut s.agent)
    }

    /// Starts `role`'s learner from saved values (`SPEC §7`).
    pub fn set_learner(&mut self, role: AgentRole, learner: Learner) {
        if let Some(a) = self.player_mut(role) {
            a.set_learner(learner);
        }
    }

    /// The game is over: every agent makes its last learning update from
    /// its final cell.
    pub fn finish_learning(&mut self, positions: impl Iterator<Item = (AgentRole, Cell)>) {
        for (role, pos) in positions {
            let view = self.view;
            if let Some(a) = self.player_mut(role) {
                a.finish(pos, &Window::new(view, pos));
            }
        }
    }

    /// The agents' learners (learning modes).
    pub fn learners(&self) -> Vec<(AgentRole, Learner)> {
        self.seats
            .iter()
            .filter_map(|s| s.agent.learner().map(|l| (s.role, l.clone())))
            .collect()
    }

    pub fn timing(&self, role: AgentRole) -> Option<&Timing> {
        self.seats
            .iter()
            .find(|s| s.role == role)
            .map(|s| &s.timing)
    }
}

impl Players for InProcess<'_> {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        let seat = self
            .seats
            .iter_mut()
            .find(|s| s.role == role)
            .ok_or_else(|| PlayerFault::Lost(format!("no {} in this game", role.name())))?;
        let window = Window::new(self.view, obs.position);
        let started = Instant::now();
        let d = seat.agent.decide(obs, &window);
        let took = started.elapsed();
        seat.timing.record(took);
        if let Some(limit) = self.deadline
            && took > limit
        {
            self.slow += 1;
            tracing::warn!(
                role = role.name(),
                tick = obs.tick,
                took_us = took.as_micros() as u64,
                "decision slower than the deadline"
            );
        }
        Ok(Proposal {
            target: d.step.map(|m| obs.position.step(m)),
            kind: d.kind,
            violations: d.violations,
            delay_high: d.delay_high,
        })
    }
}

/// How to play a game.
#[derive(Debug, Clone, Default)]
pub struct GameOptions {
    /// Keep the replay records and paths (for `--out`).
    pub record: bool,
    /// Sleep between ticks (`--turn-delay-ms`).
    pub turn_delay: Duration,
    /// `--deadline-ms` (see [`InProcess::set_deadline`]).
    pub deadline: Option<Duration>,
    /// The game id (`--game`), recorded in the replay header.
    pub game: String,
    /// Learning modes: the values each learner starts from (loaded from
    /// `--values`); a role without one starts from new random values.
    pub learners: Vec<(AgentRole, Learner)>,
}

/// Everything a played game leaves.
#[derive(Debug, Clone)]
pub struct GameReport {
    pub result: GameResult,
    /// Replay header, one record per tick, end record (when recording).
    pub replay: Option<Replay>,
    /// Each agent's cells from its start, in role order (when recording).
    pub paths: Vec<(AgentRole, Vec<Cell>)>,
    /// Learning modes: each learner after the game's last update, to save.
    pub learners: Vec<(AgentRole, Learner)>,
}

#[derive(Debug, Clone)]
pub struct Replay {
    pub header: ReplayHeader,
    pub ticks: Vec<TickRecord>,
    /// Process events, in order (each before its tick's line in the file).
    pub events: Vec<EventRecord>,
    pub end: EndRecord,
}

impl Replay {
    /// `replay.jsonl` bytes: header, ticks (each after the events of its
    /// tick), end, one JSON object a line.
    pub fn to_jsonl(&self) -> Vec<u8> {
        fn line(out: &mut Vec<u8>, v: &impl serde::Serialize) {
            serde_json::to_writer(&mut *out, v).expect("replay records always serialise");
            out.push(b'\n');
        }
        let mut out = Vec::with_capacity(256 * (self.ticks.len() + 2));
        line(&mut out, &self.header);
        let mut events = self.events.iter().peekable();
        for t in &self.ticks {
            while let Some(e) = events.next_if(|e| e.tick <= t.tick) {
                line(&mut out, e);
            }
            line(&mut out, t);
        }
        line(&mut out, &self.end);
        out
    }
}

/// The replay header of a game about to be played.
pub fn replay_header(scenario: &Scenario, view: TerrainView<'_>, game: &str) -> ReplayHeader {
    let agents = scenario.game_agents().unwrap_or_default();
    let mut starts = Roles::default();
    let mut destinations = Roles::default();
    for a in &agents {
        starts.set(a.role, a.start);
        if let Some(d) = a.destination {
            destinations.set(a.role, d);
        }
    }
    ReplayHeader {
        kind: "header".into(),
        format: REPLAY_FORMAT,
        peg_version: env!("CARGO_PKG_VERSION").into(),
        scenario: scenario.to_toml(),
        seed: scenario.seed,
        mode: scenario.mode.name().into(),
        terrain_sha256: view.digest(),
        game: game.to_string(),
        roles: agents.iter().map(|a| a.role).collect(),
        starts,
        destinations,
        max_ticks: scenario.max_ticks,
        learners: None,
    }
}

/// Learning modes: `"loaded"` for each role that starts from `loaded`
/// values, `"new"` for the others (the replay header's `learners`).
pub fn learner_starts(
    scenario: &Scenario,
    loaded: &[(AgentRole, Learner)],
) -> Option<Roles<String>> {
    if !scenario.mode.learns() {
        return None;
    }
    let mut r = Roles::default();
    for a in scenario.game_agents().unwrap_or_default() {
        let from = if loaded.iter().any(|(role, _)| *role == a.role) {
            "loaded"
        } else {
            "new"
        };
        r.set(a.role, from.to_string());
    }
    Some(r)
}

/// Watches an in-process game tick by tick, with access to the agents
/// (e.g. `--snapshot T`: turn recording on in `before_tick` of tick `T`,
/// read `Agent::snapshot` in `after_tick`). `()` watches nothing.
pub trait Observer {
    /// Before tick `tick` (1 for the first) is played.
    fn before_tick(&mut self, _tick: u32, _host: &mut InProcess<'_>) {}
    /// After a tick is applied.
    fn after_tick(&mut self, _tick: &Tick, _host: &mut InProcess<'_>) {}
}

impl Observer for () {}

/// A host of a game's agents, in process or not: it answers the referee
/// ([`Players`]) and tells the decision times it measured.
pub trait Host: Players {
    /// The agent's decision times so far.
    fn decision_us(&self, role: AgentRole) -> DecisionUs;
    /// How often the agent's process was restarted (multi-process).
    fn restarts(&self, _role: AgentRole) -> u32 {
        0
    }
    /// Decisions slower than the deadline that still counted (in process).
    fn slow_decisions(&self) -> u32 {
        0
    }
    /// Called once a tick is committed (multi-process: the world gets the state).
    fn committed(&mut self, _tick: &Tick) -> Result<(), GameError> {
        Ok(())
    }
    /// The game is over: the agents' last learning update from their final
    /// cells (multi-process: the learned values come back from the agents).
    fn finish(&mut self, _positions: &[(AgentRole, Cell)]) -> Result<(), GameError> {
        Ok(())
    }
    /// The learners after the game (learning modes), to save.
    fn learners(&self) -> Vec<(AgentRole, Learner)> {
        Vec::new()
    }
    /// What was done to processes since the last call (multi-process).
    fn take_events(&mut self) -> Vec<EventRecord> {
        Vec::new()
    }
    /// Times the world process was restarted (multi-process).
    fn world_restarts(&self) -> u32 {
        0
    }
    /// Answers that came after their tick's deadline, since the last call:
    /// `(role, tick)` for each, the tick whose observation was answered
    /// (multi-process). The agent decided on that observation although the
    /// referee kept it in place; the replay records it (`answered_late`)
    /// so that `peg replay --check` decides there too.
    fn take_late_answers(&mut self) -> Vec<(AgentRole, u32)> {
        Vec::new()
    }
}

impl Host for InProcess<'_> {
    fn decision_us(&self, role: AgentRole) -> DecisionUs {
        self.timing(role).map(Timing::summary).unwrap_or_default()
    }

    fn slow_decisions(&self) -> u32 {
        self.slow
    }

    fn finish(&mut self, positions: &[(AgentRole, Cell)]) -> Result<(), GameError> {
        self.finish_learning(positions.iter().copied());
        Ok(())
    }

    fn learners(&self) -> Vec<(AgentRole, Learner)> {
        InProcess::learners(self)
    }
}

/// Hooks around each tick of [`play_on`], with the host at hand.
pub trait TickHooks<H> {
    fn before(&mut self, _tick: u32, _host: &mut H) {}
    fn after(&mut self, _tick: &Tick, _host: &mut H) {}
}

impl<H> TickHooks<H> for () {}

struct ObserverHooks<'o, O>(&'o mut O);

impl<'t, O: Observer> TickHooks<InProcess<'t>> for ObserverHooks<'_, O> {
    fn before(&mut self, tick: u32, host: &mut InProcess<'t>) {
        self.0.before_tick(tick, host);
    }
    fn after(&mut self, tick: &Tick, host: &mut InProcess<'t>) {
        self.0.after_tick(tick, host);
    }
}

/// The referee of `scenario` on `view`, with errors named after `label`.
pub fn referee_for<'t>(
    scenario: &Scenario,
    view: TerrainView<'t>,
    label: &str,
) -> Result<Referee<'t>, GameError> {
    Referee::new(scenario, view).map_err(|e| match e {
        RefereeError::Scenario { field, message } => GameError::Scenario {
            label: label.to_string(),
            field,
            message,
        },
        RefereeError::Network(source) => GameError::Network {
            label: label.to_string(),
            source,
        },
        e => GameError::Referee(e),
    })
}

/// Plays a whole game in this process (`SPEC §8`), showing every tick to
/// `observer`.
pub fn play(
    scenario: &Scenario,
    terrain: &Terrain,
    label: &str,
    opts: &GameOptions,
    observer: &mut impl Observer,
) -> Result<GameReport, GameError> {
    let view = terrain.view();
    let referee = referee_for(scenario, view, label)?;
    let mut host = InProcess::new(scenario, view, label)?;
    host.set_deadline(opts.deadline);
    for (role, l) in &opts.learners {
        host.set_learner(*role, l.clone());
    }
    play_on(
        scenario,
        view,
        opts,
        referee,
        &mut host,
        &mut ObserverHooks(observer),
    )
}

/// Marks `answered_late` on the tick lines of late answers. Only a tick
/// the agent missed can have one: anything else an agent claims is not
/// recorded (over UDS an answer's tick is the agent's word).
fn mark_late_answers(ticks: &mut [TickRecord], late: Vec<(AgentRole, u32)>) {
    for (role, tick) in late {
        let Some(r) = (tick as usize)
            .checked_sub(1)
            .and_then(|i| ticks.get_mut(i))
        else {
            continue;
        };
        if r.kinds.get(role) == Some(&KindRecord::Missed) {
            r.answered_late.set(role, true);
        }
    }
}

/// Plays a whole game with `referee` over any [`Host`]: the loop both
/// process layouts share, so they give the same ticks.
pub fn play_on<H: Host>(
    scenario: &Scenario,
    view: TerrainView<'_>,
    opts: &GameOptions,
    mut referee: Referee<'_>,
    host: &mut H,
    hooks: &mut impl TickHooks<H>,
) -> Result<GameReport, GameError> {
    let mut rec = Recorded {
        paths: referee.tallies().map(|t| (t.role, vec![t.start])).collect(),
        ticks: Vec::new(),
        events: Vec::new(),
    };
    if opts.record {
        rec.ticks.reserve(scenario.max_ticks.min(100_000) as usize);
    }
    let started = Instant::now();
    loop {
        hooks.before(referee.tick() + 1, host);
        let tick = referee.step(host)?;
        host.committed(&tick)?;
        rec.events.extend(host.take_events());
        if opts.record {
            rec.record(&tick);
        }
        mark_late_answers(&mut rec.ticks, host.take_late_answers());
        hooks.after(&tick, host);
        if tick.outcome.is_some() {
            break;
        }
        if !opts.turn_delay.is_zero() {
            std::thread::sleep(opts.turn_delay);
        }
    }
    end_game(scenario, view, opts, &referee, host, started, rec)
}

/// What the game loop gathers tick by tick: each agent's path (the cells it
/// moved through), the tick lines and the events.
struct Recorded {
    paths: Vec<(AgentRole, Vec<Cell>)>,
    ticks: Vec<TickRecord>,
    events: Vec<EventRecord>,
}

impl Recorded {
    /// The loop's record phase (with `--record`): the tick's line and each
    /// agent's new position on its path.
    fn record(&mut self, tick: &Tick) {
        for a in tick.agents() {
            if let Some((_, p)) = self.paths.iter_mut().find(|(r, _)| *r == a.role)
                && p.last() != Some(&a.position)
            {
                p.push(a.position);
            }
        }
        self.ticks.push(TickRecord::from_tick(tick));
    }
}

/// The game's end, once a tick has an outcome: the host's finish (final
/// positions out, learned values back), the result and, with `--record`,
/// the replay.
fn end_game<H: Host>(
    scenario: &Scenario,
    view: TerrainView<'_>,
    opts: &GameOptions,
    referee: &Referee<'_>,
    host: &mut H,
    started: Instant,
    rec: Recorded,
) -> Result<GameReport, GameError> {
    let Recorded {
        mut paths,
        ticks,
        mut events,
    } = rec;
    let outcome = referee.outcome().expect("the loop ends on an outcome");
    let finals: Vec<(AgentRole, Cell)> = referee.tallies().map(|t| (t.role, t.position)).collect();
    host.finish(&finals)?;
    events.extend(host.take_events());
    tracing::info!(
        outcome = outcome.name(),
        ticks = referee.tick(),
        elapsed_ms = started.elapsed().as_millis() as u64,
        slow_decisions = host.slow_decisions(),
        "game over"
    );
    let result = game_result(scenario, referee, host, events.clone());
    let replay = opts.record.then(|| Replay {
        header: ReplayHeader {
            learners: learner_starts(scenario, &opts.learners),
            ..replay_header(scenario, view, &opts.game)
        },
        ticks,
        events,
        end: EndRecord {
            kind: "end".into(),
            outcome,
            ticks: referee.tick(),
            trajectory_hash: result.trajectory_hash.clone(),
        },
    });
    if !opts.record {
        paths.clear();
    }
    Ok(GameReport {
        result,
        replay,
        paths,
        learners: host.learners(),
    })
}

/// The end's result: outcome, each agent's tallies and decision times,
/// the capture and the trajectory hash.
fn game_result<H: Host>(
    scenario: &Scenario,
    referee: &Referee<'_>,
    host: &H,
    events: Vec<EventRecord>,
) -> GameResult {
    let outcome = referee.outcome().expect("the loop ends on an outcome");
    let mut agents = Roles::default();
    for t in referee.tallies() {
        let mut r = AgentResult::from_tally(t, host.decision_us(t.role));
        r.restarts = host.restarts(t.role);
        agents.set(t.role, r);
    }
    GameResult {
        scenario: scenario.name.clone(),
        mode: scenario.mode.name().into(),
        seed: scenario.seed,
        outcome,
        ticks: referee.tick(),
        agents,
        capture: referee.capture().map(|c| CaptureRecord {
            tick: c.tick,
            evader: c.evader,
            pursuer: c.pursuer,
        }),
        trajectory_hash: referee.trajectory_hash(),
        events,
        world_restarts: host.world_restarts(),
        reference: None,
    }
}
