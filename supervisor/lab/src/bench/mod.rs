//! `peg bench`: the same games in both process layouts, timed
//! (CONTRACT: the Bench object), over one transport or both.
//!
//! For each seed the game is played in process, then one process per role
//! over each transport asked for (iceoryx2 shared memory, Unix sockets);
//! their trajectory hashes must be equal, or the bench measured different
//! games and fails ([`BenchError::Differs`]). Collected into
//! hdrhistograms over all games, per transport:
//!
//! - each agent's decision time, measured inside the agent around
//!   `Agent::decide` only (multi-process: the agent process's own clock, as
//!   it reports in its answer; in process: [`InProcess`]'s);
//! - the turn time the supervisor sees: multi-process from the first
//!   observation sent to the last answer in, in process around the tick's
//!   `decide_all` (the agents decide one after the other);
//! - the multi-process overhead per turn: turn time minus the slower
//!   agent's decision (what the transport and the wake-ups cost);
//! - each layout's wall time per game (multi-process: processes started,
//!   game played, processes stopped; in process: agents built, game played);
//! - an agent's attach time on a 300 x 300 and a 3000 x 3000 terrain: the
//!   agent's own work to get the terrain, measured in the agent from the
//!   start of its attach to its `TerrainView` ready, without the waits for
//!   the producer. iceoryx2: creating its node and ports, plus from the
//!   sample's arrival (the check that found it) to the view over it;
//!   not the wait for the world to build and publish. UDS: the `connect`,
//!   plus from the terrain header's arrival to the view over the received
//!   bytes (the bytes copied through the socket, checks); not the wait for
//!   the supervisor to accept, which prepared the bytes before it started
//!   the agent.
//!
//! The top-level figures describe the first transport (iceoryx2 unless
//! only uds is asked for); with two, `transports` has each one's.

pub mod sizes;

use peg_agent::Observation;
use peg_game::game::{GameError, GameOptions, Host, InProcess, Timing, play_on, referee_for};
use peg_game::referee::{PlayerFault, Players, Proposal, Tick};
use peg_game::result::DecisionUs;
use peg_hosts::Transport;
use peg_hosts::processes::{
    Launch, Link, MultiProcess, ProcessError, Processes, ShmLink, StartPhases, TurnStats, UdsLink,
    ZenohLink,
};
use peg_learner::Learner;
use peg_world::scenario::AgentRole;
use peg_world::{Cell, Scenario, Terrain, build_terrain};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Why a bench could not run to its end.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Game(#[from] GameError),
    #[error(transparent)]
    Process(#[from] ProcessError),
    #[error(transparent)]
    Terrain(#[from] peg_world::ScenarioError),
    /// The two layouts played different games: the figures would compare
    /// different work.
    #[error(
        "seed {seed}: the layouts played different games (trajectory hash in process {in_process}, multi-process over {transport} {multi_process})"
    )]
    Differs {
        seed: u64,
        transport: &'static str,
        in_process: String,
        multi_process: String,
    },
}

/// p50 and p99 in microseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct P50P99 {
    pub p50: f64,
    pub p99: f64,
}

impl From<DecisionUs> for P50P99 {
    fn from(d: DecisionUs) -> Self {
        P50P99 {
            p50: d.p50,
            p99: d.p99,
        }
    }
}

/// One figure per process layout.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Layouts<T> {
    pub multi_process: T,
    pub in_process: T,
}

/// One agent's figures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct AgentBench {
    /// Measured inside the agent process (the multi-process games).
    pub decision_us: DecisionUs,
    /// The same games' decisions in process (not in CONTRACT; added).
    pub decision_us_in_process: DecisionUs,
    /// Decisions timed (multi-process).
    pub decisions: u64,
}

/// The Bench object of CONTRACT (`peg bench --json`), for one transport.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BenchReport {
    pub games: u64,
    /// Turns (ticks) of all games (equal in both layouts).
    pub turns: u64,
    /// By role name (`evader`, `pursuer`; `rover` in single modes).
    pub agents: BTreeMap<String, AgentBench>,
    pub turn_us: Layouts<P50P99>,
    pub ipc_overhead_us: P50P99,
    pub wall_s: Layouts<f64>,
    /// An agent's attach time by terrain side ("300", "3000"): the slower
    /// agent of the game, in milliseconds.
    pub attach_ms: BTreeMap<String, f64>,
    /// The transport the top-level figures describe (not in CONTRACT; added).
    pub transport: String,
    /// The first seed; game `i` plays seed `seed + i`.
    pub seed: u64,
    /// With both transports: each one's figures, by name (`iceoryx2`, `uds`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transports: Option<BTreeMap<String, TransportBench>>,
    /// With `--terrain-size`: by side, then transport, a short game's
    /// start-up, attach, decisions and memory ([`sizes`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sizes: Option<BTreeMap<String, BTreeMap<String, sizes::SizeBench>>>,
}

/// One transport's figures (CONTRACT: `transports.<name>`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct TransportBench {
    /// Turn time minus the slower agent's decision.
    pub ipc_overhead_us: P50P99,
    /// The slower agent's attach by terrain side, in milliseconds.
    pub attach_ms: BTreeMap<String, f64>,
    /// Added: the turn time, the games' wall time (the processes' start
    /// and stop included), and the mean start-up of a new set of
    /// processes (from starting the host to every agent attached: what
    /// `peg run` pays per game).
    pub turn_us: P50P99,
    pub wall_s: f64,
    pub startup_ms: f64,
    /// `startup_ms` by phase, in milliseconds (mean per start): `open`,
    /// `spawn_world`, `spawn_agents`, `world_ready`, `attach`
    /// (`peg_hosts::processes::StartPhases`); they add up to `startup_ms`.
    pub startup_phases_ms: BTreeMap<String, f64>,
    /// The mean start of a next game on kept processes (processes that
    /// stay, `docs/processes.md`), in milliseconds; absent with
    /// `--fresh-processes` or one game.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_game_ms: Option<f64>,
    /// Sets of processes started (1 when every game fitted the first set;
    /// the number of games with `--fresh-processes`).
    pub process_sets: u32,
}

/// The raw histograms behind a [`BenchReport`] (for the pictures).
#[derive(Debug, Clone, Default)]
pub struct BenchTimings {
    /// Multi-process decision times per role (the first transport).
    pub decisions: Vec<(AgentRole, Timing)>,
    pub turn: Layouts<Timing>,
    pub overhead: Timing,
    /// Every transport's turn and overhead times, in the order asked.
    pub transports: Vec<(Transport, Timing, Timing)>,
}

/// What one transport gathered over the games.
#[derive(Debug, Clone, Default)]
struct Gathered {
    decisions: Vec<(AgentRole, Timing)>,
    turn: Timing,
    overhead: Timing,
    wall: Duration,
    /// Start-ups of new process sets, and their number.
    startup: Duration,
    starts: u32,
    /// Their phases, summed.
    phases: [Duration; 5],
    /// Next games on kept processes: their resets summed, and their number.
    next: Duration,
    nexts: u32,
}

impl Gathered {
    /// One game's start: a new process set's, or a next game's on kept
    /// processes (`next`).
    fn add_start(&mut self, stats: &TurnStats, next: bool) {
        if next {
            self.next += stats.started;
            self.nexts += 1;
            return;
        }
        self.startup += stats.started;
        self.starts += 1;
        for (sum, (_, d)) in self.phases.iter_mut().zip(stats.phases.named()) {
            *sum += d;
        }
    }
}

/// The processes a transport's games are played on: kept from game to
/// game ([`Processes`]), or new ones per game (`--fresh-processes`).
enum Sets {
    Kept(Processes),
    Fresh(Transport),
}

impl Sets {
    fn new(transport: Transport, launch: &Launch, fresh: bool) -> Sets {
        match fresh {
            true => Sets::Fresh(transport),
            false => Sets::Kept(Processes::new(transport, launch.clone())),
        }
    }

    /// Plays one game; also whether it was a next game on kept processes.
    fn play(
        &mut self,
        s: &Scenario,
        terrain: &Terrain,
        label: &str,
        opts: &GameOptions,
        launch: &Launch,
        roles: &[AgentRole],
    ) -> Result<(PlayedMulti, bool), BenchError> {
        let set = match self {
            Sets::Kept(set) => set,
            Sets::Fresh(Transport::Iceoryx2) => {
                let played = play_processes::<ShmLink>(s, terrain, label, opts, launch, roles)?;
                return Ok((played, false));
            }
            Sets::Fresh(Transport::Uds) => {
                let played = play_processes::<UdsLink>(s, terrain, label, opts, launch, roles)?;
                return Ok((played, false));
            }
            Sets::Fresh(Transport::Zenoh) => {
                let played = play_processes::<ZenohLink>(s, terrain, label, opts, launch, roles)?;
                return Ok((played, false));
            }
        };
        let sets = set.sets();
        let (report, stats) = set.play(s, terrain, label, opts)?;
        let dec = roles
            .iter()
            .map(|&r| (r, set.timing(r).unwrap_or_default()))
            .collect();
        Ok(((report, stats, dec), set.sets() == sets))
    }

    /// Stops kept processes; how long it took.
    fn shutdown(&mut self) -> Duration {
        match self {
            Sets::Kept(set) => set.shutdown(),
            Sets::Fresh(_) => Duration::ZERO,
        }
    }
}

/// What each transport gathered, in the order of the bench's transports.
type Over = Vec<(Transport, Gathered)>;

/// What to bench.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    pub games: u64,
    /// Terrain sides for the attach times (CONTRACT: 300 and 3000).
    pub attach_sides: Vec<u32>,
    /// The transports to measure, at least one; the first one's figures
    /// are the top-level ones.
    pub transports: Vec<Transport>,
    /// How to start the processes; its `game` is the prefix of the game ids.
    pub launch: Launch,
    /// Every game on new processes, as `peg run` plays one (default: the
    /// games of a transport on one set of processes that stay).
    pub fresh_processes: bool,
    /// Terrain sides of the size measurement (`--terrain-size`; none: skipped).
    pub terrain_sides: Vec<u32>,
}

/// Something happened (for a progress bar): one step of [`steps`].
pub type Progress<'a> = &'a mut dyn FnMut(&str);

/// The number of progress steps of a bench.
pub fn steps(opts: &BenchOptions) -> u64 {
    let n = opts.transports.len() as u64;
    (1 + n) * opts.games + n * (opts.attach_sides.len() + opts.terrain_sides.len()) as u64
}

/// Runs the bench of `scenario` (its seed is the first game's).
pub fn run(
    scenario: &Scenario,
    label: &str,
    opts: &BenchOptions,
    progress: Progress<'_>,
) -> Result<(BenchReport, BenchTimings), BenchError> {
    let roles: Vec<AgentRole> = scenario
        .game_agents()
        .map_err(|(field, message)| GameError::Scenario {
            label: label.to_string(),
            field,
            message,
        })?
        .iter()
        .map(|a| a.role)
        .collect();
    let (inproc, over, turns) = play_games(scenario, label, opts, &mut *progress, &roles)?;
    let attach_ms = attach_times(scenario, label, opts, &mut *progress, &over)?;
    let mut report = report(scenario, opts, &inproc, &over, &attach_ms, turns);
    if !opts.terrain_sides.is_empty() {
        report.sizes = Some(sizes::sizes(scenario, label, opts, progress)?);
    }
    let (_, g) = &over[0];
    let timings = BenchTimings {
        decisions: g.decisions.clone(),
        turn: Layouts {
            multi_process: g.turn.clone(),
            in_process: inproc.turn.clone(),
        },
        overhead: g.overhead.clone(),
        transports: over
            .iter()
            .map(|(t, g)| (*t, g.turn.clone(), g.overhead.clone()))
            .collect(),
    };
    Ok((report, timings))
}

/// The bench's first phase: plays each seed in process and over each
/// transport, checking that both give the same trajectory; what each
/// layout gathered, and the turns played.
fn play_games(
    scenario: &Scenario,
    label: &str,
    opts: &BenchOptions,
    progress: Progress<'_>,
    roles: &[AgentRole],
) -> Result<(Gathered, Over, u64), BenchError> {
    let fresh = || Gathered {
        decisions: roles.iter().map(|&r| (r, Timing::default())).collect(),
        ..Gathered::default()
    };
    let mut inproc = fresh();
    let mut over: Vec<(Transport, Gathered)> =
        opts.transports.iter().map(|&t| (t, fresh())).collect();
    let mut turns = 0u64;
    let mut sets: Vec<Sets> = opts
        .transports
        .iter()
        .map(|&t| {
            let launch = Launch {
                game: format!("{}-{}", opts.launch.game, t.name()),
                ..opts.launch.clone()
            };
            Sets::new(t, &launch, opts.fresh_processes)
        })
        .collect();
    for i in 0..opts.games {
        let s = Scenario {
            seed: scenario.seed.wrapping_add(i),
            ..scenario.clone()
        };
        let terrain = build_terrain(&s, label)?;
        let game_opts = GameOptions {
            game: format!("{}-{i}", opts.launch.game),
            deadline: Some(opts.launch.deadline),
            ..GameOptions::default()
        };

        progress(&format!("seed {} in process", s.seed));
        let t0 = Instant::now();
        let (a, turn, dec) = play_in_process(&s, &terrain, label, &game_opts, roles)?;
        inproc.wall += t0.elapsed();
        inproc.turn.add(&turn);
        add_decisions(&mut inproc.decisions, &dec);

        for ((transport, g), procs) in over.iter_mut().zip(&mut sets) {
            progress(&format!("seed {} over {}", s.seed, transport.name()));
            let launch = Launch {
                game: format!("{}-{}", game_opts.game, transport.name()),
                ..opts.launch.clone()
            };
            let t0 = Instant::now();
            let ((b, stats, dec), next) =
                procs.play(&s, &terrain, label, &game_opts, &launch, roles)?;
            g.wall += t0.elapsed();
            g.add_start(&stats, next);
            g.turn.add(&stats.turn);
            g.overhead.add(&stats.overhead);
            add_decisions(&mut g.decisions, &dec);
            if a.result.trajectory_hash != b.result.trajectory_hash {
                return Err(BenchError::Differs {
                    seed: s.seed,
                    transport: transport.name(),
                    in_process: a.result.trajectory_hash,
                    multi_process: b.result.trajectory_hash,
                });
            }
        }
        turns += u64::from(a.result.ticks);
    }
    for ((_, g), procs) in over.iter_mut().zip(&mut sets) {
        g.wall += procs.shutdown();
    }

    Ok((inproc, over, turns))
}

/// The bench's second phase: the attach time over each transport on each
/// terrain side, in ms by side.
fn attach_times(
    scenario: &Scenario,
    label: &str,
    opts: &BenchOptions,
    progress: Progress<'_>,
    over: &[(Transport, Gathered)],
) -> Result<Vec<BTreeMap<String, f64>>, BenchError> {
    let mut attach_ms: Vec<BTreeMap<String, f64>> = vec![BTreeMap::new(); over.len()];
    for &side in &opts.attach_sides {
        let (s, terrain) = attach_terrain(scenario, side, label)?;
        for (k, (transport, _)) in over.iter().enumerate() {
            progress(&format!(
                "attach on {side} x {side} over {}",
                transport.name()
            ));
            let launch = Launch {
                game: format!("{}-attach-{side}-{}", opts.launch.game, transport.name()),
                ..opts.launch.clone()
            };
            let ms = match transport {
                Transport::Iceoryx2 => attach::<ShmLink>(&s, &terrain, &launch)?,
                Transport::Uds => attach::<UdsLink>(&s, &terrain, &launch)?,
                Transport::Zenoh => attach::<ZenohLink>(&s, &terrain, &launch)?,
            };
            attach_ms[k].insert(side.to_string(), ms);
        }
    }

    Ok(attach_ms)
}

/// The bench's report: the first transport's numbers against the in-process
/// ones, and each transport's when there are several.
fn report(
    scenario: &Scenario,
    opts: &BenchOptions,
    inproc: &Gathered,
    over: &[(Transport, Gathered)],
    attach_ms: &[BTreeMap<String, f64>],
    turns: u64,
) -> BenchReport {
    let (first, g) = &over[0];
    let agents = g
        .decisions
        .iter()
        .zip(&inproc.decisions)
        .map(|((role, m), (_, p))| {
            (
                role.name().to_string(),
                AgentBench {
                    decision_us: m.summary(),
                    decision_us_in_process: p.summary(),
                    decisions: m.histogram().len(),
                },
            )
        })
        .collect();
    let transports = (over.len() > 1).then(|| {
        over.iter()
            .zip(attach_ms)
            .map(|((t, g), attach)| {
                (
                    t.name().to_string(),
                    TransportBench {
                        ipc_overhead_us: g.overhead.summary().into(),
                        attach_ms: attach.clone(),
                        turn_us: g.turn.summary().into(),
                        wall_s: g.wall.as_secs_f64(),
                        startup_ms: mean_ms(g.startup, g.starts),
                        startup_phases_ms: StartPhases::default()
                            .named()
                            .iter()
                            .zip(g.phases)
                            .map(|((name, _), d)| (name.to_string(), mean_ms(d, g.starts)))
                            .collect(),
                        next_game_ms: (g.nexts > 0).then(|| mean_ms(g.next, g.nexts)),
                        process_sets: g.starts,
                    },
                )
            })
            .collect()
    });
    BenchReport {
        games: opts.games,
        turns,
        agents,
        turn_us: Layouts {
            multi_process: g.turn.summary().into(),
            in_process: inproc.turn.summary().into(),
        },
        ipc_overhead_us: g.overhead.summary().into(),
        wall_s: Layouts {
            multi_process: g.wall.as_secs_f64(),
            in_process: inproc.wall.as_secs_f64(),
        },
        attach_ms: attach_ms[0].clone(),
        transport: first.name().into(),
        seed: scenario.seed,
        transports,
        sizes: None,
    }
}

/// `total` over `n`, in milliseconds (0 when `n` is 0).
fn mean_ms(total: Duration, n: u32) -> f64 {
    total.as_secs_f64() * 1e3 / f64::from(n.max(1))
}

fn add_decisions(acc: &mut [(AgentRole, Timing)], dec: &[(AgentRole, Timing)]) {
    for ((_, a), (_, d)) in acc.iter_mut().zip(dec) {
        a.add(d);
    }
}

type Played = (peg_game::GameReport, Timing, Vec<(AgentRole, Timing)>);
type PlayedMulti = (peg_game::GameReport, TurnStats, Vec<(AgentRole, Timing)>);

fn play_in_process(
    s: &Scenario,
    terrain: &Terrain,
    label: &str,
    opts: &GameOptions,
    roles: &[AgentRole],
) -> Result<Played, BenchError> {
    let view = terrain.view();
    let referee = referee_for(s, view, label)?;
    let mut inner = InProcess::new(s, view, label)?;
    inner.set_deadline(opts.deadline);
    let mut host = TimedTurns {
        inner: &mut inner,
        turn: Timing::default(),
    };
    let report = play_on(s, view, opts, referee, &mut host, &mut ())?;
    let turn = host.turn;
    let dec = roles
        .iter()
        .map(|&r| (r, inner.timing(r).cloned().unwrap_or_default()))
        .collect();
    Ok((report, turn, dec))
}

/// One game one process per agent over the link `L`.
fn play_processes<L: Link>(
    s: &Scenario,
    terrain: &Terrain,
    label: &str,
    opts: &GameOptions,
    launch: &Launch,
    roles: &[AgentRole],
) -> Result<PlayedMulti, BenchError> {
    let view = terrain.view();
    let referee = referee_for(s, view, label)?;
    let mut host = MultiProcess::<L>::start_with(s, terrain, launch, &[])?;
    let report = play_on(s, view, opts, referee, &mut host, &mut ());
    let stats = host.stats().clone();
    let dec = roles
        .iter()
        .map(|&r| (r, host.timing(r).cloned().unwrap_or_default()))
        .collect();
    host.shutdown(Duration::from_secs(2));
    drop(host);
    if report.is_err() && peg_ipc::stop_requested() {
        return Err(ProcessError::Interrupted.into());
    }
    Ok((report?, stats, dec))
}

/// The scenario and terrain of the attach measurement on `side` x `side`.
fn attach_terrain(
    scenario: &Scenario,
    side: u32,
    label: &str,
) -> Result<(Scenario, Terrain), BenchError> {
    let mut s = Scenario {
        seed: scenario.seed,
        mode: scenario.mode,
        ..Scenario::default()
    };
    s.terrain.width = side;
    s.terrain.height = side;
    s.max_ticks = 50;
    let label = format!("{label} (attach, {side} x {side})");
    let terrain = build_terrain(&s, &label)?;
    Ok((s, terrain))
}

/// The slower agent's attach time (as the agents report it) over the link
/// `L`, in ms.
fn attach<L: Link>(s: &Scenario, terrain: &Terrain, launch: &Launch) -> Result<f64, BenchError> {
    let mut host = MultiProcess::<L>::start_with(s, terrain, launch, &[])?;
    let ms = host
        .stats()
        .attach
        .iter()
        .map(|(_, d)| d.as_secs_f64() * 1e3)
        .fold(0.0, f64::max);
    host.shutdown(Duration::from_secs(2));
    Ok(ms)
}

/// A host whose turns (`decide_all`) are timed; everything else is the inner host's.
struct TimedTurns<'h, H> {
    inner: &'h mut H,
    turn: Timing,
}

impl<H: Host> Players for TimedTurns<'_, H> {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        self.inner.decide(role, obs)
    }

    fn decide_all(
        &mut self,
        asks: &[(AgentRole, Observation)],
    ) -> Vec<Result<Proposal, PlayerFault>> {
        let t0 = Instant::now();
        let out = self.inner.decide_all(asks);
        if !asks.is_empty() {
            self.turn.record(t0.elapsed());
        }
        out
    }
}

impl<H: Host> Host for TimedTurns<'_, H> {
    fn decision_us(&self, role: AgentRole) -> DecisionUs {
        self.inner.decision_us(role)
    }
    fn slow_decisions(&self) -> u32 {
        self.inner.slow_decisions()
    }
    fn committed(&mut self, tick: &Tick) -> Result<(), GameError> {
        self.inner.committed(tick)
    }
    fn finish(&mut self, positions: &[(AgentRole, Cell)]) -> Result<(), GameError> {
        self.inner.finish(positions)
    }
    fn learners(&self) -> Vec<(AgentRole, Learner)> {
        self.inner.learners()
    }
}

/// Every recorded time of `t` in microseconds, once per count (for
/// `peg_viz::chart::latency_histogram`), at the histogram's resolution.
pub fn samples_us(t: &Timing) -> Vec<f64> {
    let h = t.histogram();
    let mut v = Vec::with_capacity(h.len() as usize);
    for x in h.iter_recorded() {
        let us = h.median_equivalent(x.value_iterated_to()) as f64 / 1000.0;
        v.extend(std::iter::repeat_n(us, x.count_at_value() as usize));
    }
    v
}
