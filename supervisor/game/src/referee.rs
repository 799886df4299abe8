//! The referee (`SPEC §8`): one game's committed state and the rules that
//! move it on, tick by tick, whatever the process layout.
//!
//! The referee owns no agent. It asks for moves through [`Players`], which
//! every host implements (in process, [`crate::game::InProcess`]; agent
//! processes over iceoryx2 or Unix sockets), and treats every answer as
//! untrusted: a proposal is a raw target cell, checked here (one Moore step
//! onto an enterable cell) before it is applied.
//!
//! Nothing here reads a clock or iterates a hash map, so the same scenario
//! and seed give the same ticks, bit for bit (`SPEC §1`).

use peg_agent::perception::octant_of;
use peg_agent::{Intel, Observation, StepKind};
use peg_world::plan::{self, Radii};
use peg_world::scenario::{AgentRole, GameAgent, Mode, ObstacleTypes, Scenario};
use peg_world::{Cell, Move, Region, TerrainView};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Chebyshev radius of the metazone, inside which the opponent is sensed (`SPEC §3`, `§8`).
pub const SENSE_RADIUS: i32 = 7;
/// Chebyshev radius of the pursuer's 5 x 5 capture zone (`SPEC §8`).
pub const CAPTURE_RADIUS: i32 = 2;
/// Most agents in one game (evader and pursuer).
pub const MAX_AGENTS: usize = 2;
/// First bytes hashed into `trajectory_hash`; bump when what is hashed changes.
pub const HASH_PREFIX: &[u8] = b"peg-trajectory-v1";

/// What a player answers for one tick: a raw target cell, as an agent or
/// an agent process proposes it, plus the decision's bookkeeping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proposal {
    /// The cell the agent wants to enter, `None` when it has no legal move
    /// and nothing to backtrack to. Not trusted: the referee checks it.
    pub target: Option<Cell>,
    pub kind: StepKind,
    /// Violations the move makes (`SPEC §6.6`), counted when it is accepted.
    pub violations: u32,
    /// The step's larger time delay is high: one more tick of pace (`SPEC §6.6`).
    pub delay_high: bool,
}

/// Why a player gave no proposal this tick.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlayerFault {
    /// The answer did not come in time; the agent stays this tick and the
    /// miss is counted (`missed_deadlines`).
    #[error("missed its decision deadline")]
    Missed,
    /// The answer came but cannot stand (unreadable, for another tick, or
    /// implausible): the agent stays, the answer is counted in
    /// `rejected_moves` (a hostile agent cannot hurt the game).
    #[error("sent an answer that was refused ({0:?})")]
    Refused(Rejection),
    /// The player is gone and cannot be asked again; the game cannot go on.
    #[error("is lost: {0}")]
    Lost(String),
}

/// The agents' side of the referee: whoever hosts the agents answers here.
///
/// `decide` is called once per deciding agent per tick, in role order,
/// with the observation built from the committed state; the referee
/// applies no move before every agent of the tick has answered, so no
/// agent sees the other's choice (`SPEC §8`, simultaneous game).
pub trait Players {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault>;

    /// Asks every deciding agent of a tick (in role order) and returns the
    /// answers in the same order. The default calls [`Players::decide`]
    /// one by one; a host whose agents run in parallel sends every
    /// observation first and then collects the answers (multi-process).
    fn decide_all(
        &mut self,
        asks: &[(AgentRole, Observation)],
    ) -> Vec<Result<Proposal, PlayerFault>> {
        asks.iter()
            .map(|(role, obs)| self.decide(*role, obs))
            .collect()
    }
}

/// How a game ended (`SPEC §8`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    Captured,
    Reached,
    Timeout,
    Stuck,
}

impl Outcome {
    pub const fn name(self) -> &'static str {
        match self {
            Outcome::Captured => "captured",
            Outcome::Reached => "reached",
            Outcome::Timeout => "timeout",
            Outcome::Stuck => "stuck",
        }
    }
}

/// Why a proposed target was refused (move validation, `SPEC §8`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rejection {
    /// Not one of the 8 Moore neighbours of the agent's cell (staying put
    /// is not a move either).
    NotAdjacent,
    /// Off the grid, no-go, or an obstacle.
    NotEnterable,
    /// The answer could not be read (bad kind, step code or protocol).
    Malformed,
    /// The answer was for another tick than the one asked.
    WrongTick,
    /// More violations claimed than obstacles in the 9 x 9 around the
    /// agent (`SPEC §6.6`: only those can be violated).
    ImplausibleViolations,
}

impl Rejection {
    /// In words, for pictures and messages.
    pub const fn describe(self) -> &'static str {
        match self {
            Rejection::NotAdjacent => "not adjacent",
            Rejection::NotEnterable => "not enterable",
            Rejection::Malformed => "malformed answer",
            Rejection::WrongTick => "answer for another tick",
            Rejection::ImplausibleViolations => "more violations than obstacles near",
        }
    }
}

/// Checks a raw proposed target: exactly one Moore step from `from` onto
/// an enterable cell (`SPEC §1`, `§2`, `§8`). Returns the move.
pub fn validate(view: TerrainView<'_>, from: Cell, target: Cell) -> Result<Move, Rejection> {
    let m = from.move_to(target).ok_or(Rejection::NotAdjacent)?;
    if view.is_enterable(target) {
        Ok(m)
    } else {
        Err(Rejection::NotEnterable)
    }
}

/// Obstacles in the 9 x 9 around `c` (`SPEC §6.6`): the most violations
/// one move can make.
pub fn obstacles_near(view: TerrainView<'_>, c: Cell) -> u32 {
    let r = peg_agent::window::PERCEPT_RADIUS;
    let mut n = 0;
    for dy in -r..=r {
        for dx in -r..=r {
            n += u32::from(view.obstacle(Cell::new(c.x + dx, c.y + dy)).is_some());
        }
    }
    n
}

/// Ticks a step onto `target` takes (`SPEC §6.6`): 2 into slow-go, 1 into
/// go, one more when the step's time delay is high.
pub fn step_cost(view: TerrainView<'_>, target: Cell, delay_high: bool) -> u32 {
    let base = if view.region(target) == Region::SlowGo {
        2
    } else {
        1
    };
    base + u32::from(delay_high)
}

/// The referee's own count of one move (`docs/plan.md`): the obstacles
/// whose reference radius contains the cell entered, and whether the move
/// had no way out (every enterable Moore neighbour of the cell left was
/// inside some reference radius: the violations were *forced*, else
/// *chosen*). Positions only, the same for every policy.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReferenceCount {
    pub total: u32,
    pub forced: bool,
}

/// [`ReferenceCount`] of a move from `from` into `to` for an agent whose
/// reference radii are `radii` (`peg_agent::reference`).
pub fn reference_count(
    view: TerrainView<'_>,
    radii: Radii,
    from: Cell,
    to: Cell,
) -> ReferenceCount {
    let total = plan::covering(view, radii, to);
    ReferenceCount {
        total,
        forced: total > 0 && plan::boxed_in(view, radii, from),
    }
}

/// Running totals of [`ReferenceCount`]s: `total = chosen + forced`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReferenceTally {
    pub total: u32,
    pub chosen: u32,
    pub forced: u32,
}

impl ReferenceTally {
    pub fn of(c: ReferenceCount) -> ReferenceTally {
        let mut t = ReferenceTally::default();
        t.add(c);
        t
    }

    pub fn add(&mut self, c: ReferenceCount) {
        self.total += c.total;
        if c.forced {
            self.forced += c.total;
        } else {
            self.chosen += c.total;
        }
    }
}

/// What one agent did in one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Still paying the ticks of its last move (`SPEC §6.6` pace): no decision.
    Pause,
    /// Its player gave no proposal ([`PlayerFault::Missed`]): it stays.
    Missed,
    /// It decided and had no legal move: it stays (single games end `stuck`).
    NoMove { kind: StepKind },
    /// Its answer was refused before it named a move
    /// ([`PlayerFault::Refused`]): it stays.
    Refused { reason: Rejection },
    /// Its proposal was refused: it stays.
    Rejected {
        kind: StepKind,
        target: Cell,
        reason: Rejection,
    },
    /// It moved; `violations` were counted (its own), `reference` by the
    /// referee, and it pauses `pause` ticks.
    Moved {
        kind: StepKind,
        step: Move,
        violations: u32,
        reference: ReferenceCount,
        pause: u32,
    },
}

/// One agent's part of a [`Tick`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentTick {
    pub role: AgentRole,
    /// The intel its observation carried; `None` when it did not decide.
    pub intel: Option<Intel>,
    pub action: Action,
    /// Its cell at the end of the tick.
    pub position: Cell,
}

/// Everything one tick did, for replays and progress (no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// 1 for the first tick: the number of ticks played once it is applied.
    pub tick: u32,
    agents: [Option<AgentTick>; MAX_AGENTS],
    /// Set when this tick ended the game.
    pub outcome: Option<Outcome>,
}

impl Tick {
    /// The agents' parts, in role order.
    pub fn agents(&self) -> impl Iterator<Item = &AgentTick> {
        self.agents.iter().flatten()
    }

    pub fn agent(&self, role: AgentRole) -> Option<&AgentTick> {
        self.agents().find(|a| a.role == role)
    }
}

/// One agent's running totals (the per-agent part of the result object).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentTally {
    pub role: AgentRole,
    pub start: Cell,
    pub destination: Option<Cell>,
    pub position: Cell,
    /// Moves made, backtracking included (`SPEC §6.6`).
    pub path_length: u32,
    /// Sum of step lengths, 1 or √2 (`SPEC §6.6`).
    pub euclidean_length: f64,
    /// Violations as the agent counts them (`SPEC §6.6`).
    pub violations: u32,
    /// Violations as the referee counts them with the reference radii.
    pub reference: ReferenceTally,
    /// The agent's reference radii of type-1 and type-2 obstacles.
    pub radii: Radii,
    pub rejected_moves: u32,
    pub missed_deadlines: u32,
    /// Decisions this agent has made (the clock of its intel periods).
    pub decisions: u32,
    pub reached: bool,
}

/// The capture event (`SPEC §8`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capture {
    pub tick: u32,
    pub evader: Cell,
    pub pursuer: Cell,
}

/// Why the referee could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RefereeError {
    /// The fault is in the message, not a source: error chains would
    /// print it twice.
    #[error("the {role} {fault}")]
    Player {
        role: &'static str,
        fault: PlayerFault,
    },
    #[error("the game is over ({0}); no more ticks")]
    Over(&'static str),
    #[error("{field}: {message}")]
    Scenario { field: String, message: String },
    /// The scenario's FIS2, which fixes the reference radii, cannot be loaded.
    #[error(transparent)]
    Network(#[from] peg_agent::NetworkError),
}

/// Per-agent state the rules need besides the tally.
#[derive(Debug, Clone, Copy)]
struct Seat {
    tally: AgentTally,
    /// Ticks left before it decides again (`SPEC §6.6` pace).
    pause: u32,
    /// The opponent's octant as last reported, and the decision count then.
    octant: Option<(u8, u32)>,
    period: u32,
}

/// The referee of one game (`SPEC §8`).
#[derive(Debug, Clone)]
pub struct Referee<'t> {
    view: TerrainView<'t>,
    mode: Mode,
    max_ticks: u32,
    seats: [Option<Seat>; MAX_AGENTS],
    /// Ticks played.
    tick: u32,
    hasher: Sha256,
    outcome: Option<Outcome>,
    capture: Option<Capture>,
    /// The next tick's observe phase, when [`Referee::prepare`] ran it
    /// ahead of [`Referee::step`].
    prepared: Option<Round>,
}

impl<'t> Referee<'t> {
    /// A referee for the scenario's agents (in role order: rover, or evader
    /// then pursuer) on `view`, with every agent at its start.
    pub fn new(scenario: &Scenario, view: TerrainView<'t>) -> Result<Referee<'t>, RefereeError> {
        let agents = scenario
            .game_agents()
            .map_err(|(field, message)| RefereeError::Scenario { field, message })?;
        let mut r = Referee::with_agents(
            scenario.mode,
            scenario.max_ticks,
            scenario.intel,
            &agents,
            view,
        );
        for (role, radii) in peg_agent::reference::scenario_radii(scenario)? {
            r.set_reference_radii(role, radii);
        }
        Ok(r)
    }

    /// Sets the reference radii `role`'s moves are counted with (before
    /// the first tick). [`Referee::with_agents`] starts from the built-in
    /// FIS2 and the default obstacle types; [`Referee::new`] sets the
    /// scenario's.
    pub fn set_reference_radii(&mut self, role: AgentRole, radii: Radii) {
        for s in self.seats.iter_mut().flatten() {
            if s.tally.role == role {
                s.tally.radii = radii;
            }
        }
    }

    /// As [`Referee::new`] from the parts (for tests and hosts that resolve
    /// agents themselves). At most [`MAX_AGENTS`] agents are used.
    pub fn with_agents(
        mode: Mode,
        max_ticks: u32,
        intel: peg_world::scenario::Intel,
        agents: &[GameAgent],
        view: TerrainView<'t>,
    ) -> Referee<'t> {
        let mut seats = [None; MAX_AGENTS];
        let fis2 = peg_agent::network::load_system(&Default::default(), 2)
            .expect("the built-in FIS2 loads");
        for (seat, a) in seats.iter_mut().zip(agents) {
            let period = match a.role {
                AgentRole::Evader => intel.evader_period,
                AgentRole::Pursuer => intel.pursuer_period,
                AgentRole::Rover => 1,
            };
            *seat = Some(Seat {
                tally: AgentTally {
                    role: a.role,
                    start: a.start,
                    destination: a.destination,
                    position: a.start,
                    path_length: 0,
                    euclidean_length: 0.0,
                    violations: 0,
                    reference: ReferenceTally::default(),
                    radii: peg_agent::reference::radii(&fis2, a.armour, &ObstacleTypes::default()),
                    rejected_moves: 0,
                    missed_deadlines: 0,
                    decisions: 0,
                    reached: false,
                },
                pause: 0,
                octant: None,
                period: period.max(1),
            });
        }
        let mut hasher = Sha256::new();
        hasher.update(HASH_PREFIX);
        let mut r = Referee {
            view,
            mode,
            max_ticks,
            seats,
            tick: 0,
            hasher,
            outcome: None,
            capture: None,
            prepared: None,
        };
        // The start positions are state 0 of the trajectory.
        r.hash_state();
        r
    }

    /// Ticks played so far.
    pub fn tick(&self) -> u32 {
        self.tick
    }

    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    pub fn capture(&self) -> Option<Capture> {
        self.capture
    }

    /// The agents' totals, in role order.
    pub fn tallies(&self) -> impl Iterator<Item = &AgentTally> {
        self.seats.iter().flatten().map(|s| &s.tally)
    }

    /// The committed cell of `role`.
    pub fn position(&self, role: AgentRole) -> Option<Cell> {
        self.tallies().find(|t| t.role == role).map(|t| t.position)
    }

    /// `trajectory_hash` of the ticks so far: SHA-256, hex, over
    /// [`HASH_PREFIX`], then for every state from the starts (state 0) to
    /// the end of the last tick: the state number as `u32` LE, then `x`
    /// and `y` of each agent's cell in role order as `i32` LE.
    pub fn trajectory_hash(&self) -> String {
        peg_world::terrain::hex(&self.hasher.clone().finalize())
    }

    fn hash_state(&mut self) {
        self.hasher.update(self.tick.to_le_bytes());
        for s in self.seats.iter().flatten() {
            self.hasher.update(s.tally.position.x.to_le_bytes());
            self.hasher.update(s.tally.position.y.to_le_bytes());
        }
    }

    /// The intel `me` gets this tick about the other seat (`SPEC §8`):
    /// the exact cell inside the metazone, otherwise the last octant
    /// report with its age. Octant reports follow their own schedule,
    /// every `period` of the agent's decisions from its first, whether or
    /// not the opponent is sensed then, so a report always exists once the
    /// opponent leaves the metazone.
    fn intel_for(seat: &mut Seat, opponent: Option<Cell>) -> Intel {
        let Some(opp) = opponent else {
            return Intel::None;
        };
        let me = seat.tally.position;
        let n = seat.tally.decisions;
        if n % seat.period == 0 {
            seat.octant = Some((octant_of(me, opp), n));
        }
        if me.chebyshev(opp) <= SENSE_RADIUS {
            return Intel::Sensed(opp);
        }
        match seat.octant {
            Some((octant, at)) => Intel::Octant {
                octant,
                age: n - at,
            },
            // Unreachable by the schedule (decision 0 reports), kept total.
            None => Intel::Octant {
                octant: octant_of(me, opp),
                age: 0,
            },
        }
    }

    /// Plays one tick (`SPEC §8`) in four phases: `Referee::observe`
    /// builds the observations from the committed state for every agent
    /// not pausing, `Referee::collect` gets their proposals,
    /// `Referee::apply` validates them and applies every move together,
    /// and `Referee::judge` decides capture, arrival, `stuck` and
    /// `max_ticks`.
    pub fn step(&mut self, players: &mut impl Players) -> Result<Tick, RefereeError> {
        if let Some(o) = self.outcome {
            return Err(RefereeError::Over(o.name()));
        }
        let mut round = match self.prepared.take() {
            Some(r) => r,
            None => self.observe(),
        };
        // Every observation is built before any agent answers.
        let answers = Referee::collect(players, &round)?;
        let stuck = self.apply(answers, &mut round.parts);
        self.tick += 1;
        self.hash_state();
        let outcome = self.judge(stuck);
        self.outcome = outcome;
        Ok(Tick {
            tick: self.tick,
            agents: round.parts,
            outcome,
        })
    }

    /// Runs the next tick's observe phase now and returns its observations
    /// (the deciding agents, in role order): what [`Referee::step`] will
    /// ask the players, for a host that must show an observation before it
    /// has the answer (an agent driven from Python). Calling it again
    /// before the step returns the same observations; the step then uses
    /// them, so the game is the one without this call. Empty when the
    /// game is over or every agent pauses this tick.
    pub fn prepare(&mut self) -> &[(AgentRole, Observation)] {
        if self.outcome.is_some() {
            return &[];
        }
        if self.prepared.is_none() {
            self.prepared = Some(self.observe());
        }
        &self.prepared.as_ref().expect("prepared above").asks
    }

    /// The observations [`Referee::prepare`] made for the coming tick
    /// (empty when it has not run since the last step).
    pub fn pending(&self) -> &[(AgentRole, Observation)] {
        self.prepared.as_ref().map_or(&[], |r| &r.asks)
    }

    /// The observe phase: a pausing seat pays one tick of its pace; every
    /// other seat gets an observation of the committed state (the same
    /// state for all) and counts a decision.
    fn observe(&mut self) -> Round {
        let obs_tick = self.tick;
        // Committed positions, so that every observation of the tick is
        // built from the same state.
        let positions: [Option<Cell>; MAX_AGENTS] = self.seats.map(|s| s.map(|s| s.tally.position));
        let mut round = Round {
            parts: [None; MAX_AGENTS],
            asks: Vec::with_capacity(MAX_AGENTS),
            asked: Vec::with_capacity(MAX_AGENTS),
        };
        for i in 0..MAX_AGENTS {
            let Some(seat) = self.seats[i].as_mut() else {
                continue;
            };
            let role = seat.tally.role;
            if seat.pause > 0 {
                seat.pause -= 1;
                round.parts[i] = Some(AgentTick {
                    role,
                    intel: None,
                    action: Action::Pause,
                    position: seat.tally.position,
                });
                continue;
            }
            let opponent = positions[1 - i];
            let intel = if self.mode.is_pursuit() {
                Referee::intel_for(seat, opponent)
            } else {
                Intel::None
            };
            let obs = Observation {
                tick: obs_tick,
                position: seat.tally.position,
                destination: seat.tally.destination,
                opponent: intel,
            };
            seat.tally.decisions += 1;
            round.parts[i] = Some(AgentTick {
                role,
                intel: Some(intel),
                action: Action::Pause, // replaced by the apply phase
                position: seat.tally.position,
            });
            round.asks.push((role, obs));
            round.asked.push(i);
        }
        round
    }

    /// The collect phase: every deciding agent's answer, by seat. A lost
    /// player ends the game here, before any move is applied.
    fn collect(players: &mut impl Players, round: &Round) -> Result<Answers, RefereeError> {
        let mut answers: Answers = [const { None }; MAX_AGENTS];
        if round.asks.is_empty() {
            return Ok(answers);
        }
        let got = players.decide_all(&round.asks);
        for ((i, (role, _)), answer) in round.asked.iter().zip(&round.asks).zip(got) {
            if let Err(PlayerFault::Lost(why)) = &answer {
                return Err(RefereeError::Player {
                    role: role.name(),
                    fault: PlayerFault::Lost(why.clone()),
                });
            }
            answers[*i] = Some(answer);
        }
        Ok(answers)
    }

    /// The apply phase: validates every answer and applies the accepted
    /// moves together, filling in each seat's part of the tick. Returns
    /// whether some agent had no move at all.
    fn apply(&mut self, mut answers: Answers, parts: &mut [Option<AgentTick>; MAX_AGENTS]) -> bool {
        let mut stuck = false;
        for i in 0..MAX_AGENTS {
            let (Some(seat), Some(answer)) = (self.seats[i].as_mut(), answers[i].take()) else {
                continue;
            };
            let action = Referee::settle(self.view, seat, answer);
            stuck |= matches!(action, Action::NoMove { .. });
            if let Some(part) = parts[i].as_mut() {
                part.action = action;
                part.position = seat.tally.position;
            }
        }
        stuck
    }

    /// One seat's answer, checked (`SPEC §6.6`, `§8`) and, when it stands,
    /// applied to the seat: position, pace, lengths and violations.
    fn settle(
        view: TerrainView<'_>,
        seat: &mut Seat,
        answer: Result<Proposal, PlayerFault>,
    ) -> Action {
        let t = &mut seat.tally;
        let from = t.position;
        let answer = answer.and_then(|p| {
            if p.violations > obstacles_near(view, from) {
                Err(PlayerFault::Refused(Rejection::ImplausibleViolations))
            } else {
                Ok(p)
            }
        });
        let p = match answer {
            Err(PlayerFault::Refused(reason)) => {
                t.rejected_moves += 1;
                tracing::debug!(role = t.role.name(), %from, ?reason, "answer refused");
                return Action::Refused { reason };
            }
            Err(_) => {
                t.missed_deadlines += 1;
                return Action::Missed;
            }
            Ok(p) => p,
        };
        let Some(target) = p.target else {
            return Action::NoMove { kind: p.kind };
        };
        let step = match validate(view, from, target) {
            Ok(step) => step,
            Err(reason) => {
                t.rejected_moves += 1;
                tracing::debug!(role = t.role.name(), %from, %target, ?reason, "move rejected");
                return Action::Rejected {
                    kind: p.kind,
                    target,
                    reason,
                };
            }
        };
        let cost = step_cost(view, target, p.delay_high);
        seat.pause = cost - 1;
        t.position = target;
        t.path_length += 1;
        t.euclidean_length += if from.x != target.x && from.y != target.y {
            std::f64::consts::SQRT_2
        } else {
            1.0
        };
        t.violations += p.violations;
        let reference = reference_count(view, t.radii, from, target);
        t.reference.add(reference);
        Action::Moved {
            kind: p.kind,
            step,
            violations: p.violations,
            reference,
            pause: cost - 1,
        }
    }

    /// The judge phase, on the state after the tick's moves (`SPEC §8`):
    /// capture before arrival, then `stuck` (single games only), then
    /// `max_ticks`. Records the capture and each seat's arrival.
    fn judge(&mut self, stuck: bool) -> Option<Outcome> {
        let mut outcome = None;
        if let (Some(e), Some(p)) = (
            self.position(AgentRole::Evader),
            self.position(AgentRole::Pursuer),
        ) && e.chebyshev(p) <= CAPTURE_RADIUS
        {
            outcome = Some(Outcome::Captured);
            self.capture = Some(Capture {
                tick: self.tick,
                evader: e,
                pursuer: p,
            });
        }
        for s in self.seats.iter_mut().flatten() {
            let t = &mut s.tally;
            // The pursuer's goal is the evader, never a cell.
            t.reached = t.role != AgentRole::Pursuer && t.destination == Some(t.position);
        }
        if outcome.is_none() && self.tallies().any(|t| t.reached) {
            outcome = Some(Outcome::Reached);
        }
        // Single games: nature cannot wait for a rover that has no move
        // left. In pursuit the agent simply stays; the other plays on.
        if outcome.is_none() && stuck && !self.mode.is_pursuit() {
            outcome = Some(Outcome::Stuck);
        }
        if outcome.is_none() && self.tick >= self.max_ticks {
            outcome = Some(Outcome::Timeout);
        }
        outcome
    }
}

/// The answers of one tick, by seat: `None` for a seat that did not decide.
type Answers = [Option<Result<Proposal, PlayerFault>>; MAX_AGENTS];

/// One tick's observe phase, for the phases after it.
#[derive(Debug, Clone)]
struct Round {
    /// Each seat's part of the tick; the apply phase fills in the actions
    /// of the seats that decide.
    parts: [Option<AgentTick>; MAX_AGENTS],
    /// The observations, in role order, for [`Players::decide_all`].
    asks: Vec<(AgentRole, Observation)>,
    /// The seat of each ask.
    asked: Vec<usize>,
}
