//! The result object (CONTRACT, "Result object": `--json`, `result.json`)
//! and the records of `replay.jsonl` (`docs/replay.md`). Field names are a
//! contract: add freely, never rename.

use crate::referee::{Action, AgentTally, Outcome, ReferenceTally, Rejection, Tick};
use peg_agent::{Intel, StepKind};
use peg_world::Cell;
use peg_world::scenario::AgentRole;
use serde::{Deserialize, Serialize};

/// One value per role, serialised as an object keyed by role name in
/// role order (`rover`, `evader`, `pursuer`), absent roles left out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Roles<T> {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rover: Option<T>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evader: Option<T>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pursuer: Option<T>,
}

impl<T> Default for Roles<T> {
    fn default() -> Self {
        Roles {
            rover: None,
            evader: None,
            pursuer: None,
        }
    }
}

impl<T> Roles<T> {
    pub fn get(&self, role: AgentRole) -> Option<&T> {
        match role {
            AgentRole::Rover => self.rover.as_ref(),
            AgentRole::Evader => self.evader.as_ref(),
            AgentRole::Pursuer => self.pursuer.as_ref(),
        }
    }

    pub fn set(&mut self, role: AgentRole, v: T) {
        *match role {
            AgentRole::Rover => &mut self.rover,
            AgentRole::Evader => &mut self.evader,
            AgentRole::Pursuer => &mut self.pursuer,
        } = Some(v);
    }

    /// No role has a value (fields of this type that are usually empty
    /// are left out of the JSON).
    pub fn is_empty(&self) -> bool {
        self.rover.is_none() && self.evader.is_none() && self.pursuer.is_none()
    }

    /// The present values in role order.
    pub fn iter(&self) -> impl Iterator<Item = (AgentRole, &T)> {
        [
            (AgentRole::Rover, &self.rover),
            (AgentRole::Evader, &self.evader),
            (AgentRole::Pursuer, &self.pursuer),
        ]
        .into_iter()
        .filter_map(|(r, v)| v.as_ref().map(|v| (r, v)))
    }
}

/// Decision wall time in microseconds, around the agent's decision only.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct DecisionUs {
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

/// One agent's part of the result object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentResult {
    pub path_length: u32,
    pub euclidean_length: f64,
    /// Violations as the agent counts them (`SPEC §6.6`, its own radii).
    pub violations: u32,
    /// Violations as the referee counts them with the agent's reference
    /// radii, chosen or forced (`docs/plan.md`); zeros in results written
    /// before they existed.
    #[serde(default)]
    pub reference_violations: ReferenceTally,
    pub reached: bool,
    pub restarts: u32,
    pub missed_deadlines: u32,
    pub rejected_moves: u32,
    pub decision_us: DecisionUs,
}

impl AgentResult {
    pub fn from_tally(t: &AgentTally, decision_us: DecisionUs) -> AgentResult {
        AgentResult {
            path_length: t.path_length,
            // Rounded to micro-cells so the JSON is short and stable.
            euclidean_length: (t.euclidean_length * 1e6).round() / 1e6,
            violations: t.violations,
            reference_violations: t.reference,
            reached: t.reached,
            restarts: 0,
            missed_deadlines: t.missed_deadlines,
            rejected_moves: t.rejected_moves,
            decision_us,
        }
    }
}

/// The capture event of the result object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CaptureRecord {
    pub tick: u32,
    pub evader: Cell,
    pub pursuer: Cell,
}

/// The result object (CONTRACT).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GameResult {
    /// The scenario's `name`.
    pub scenario: String,
    pub mode: String,
    pub seed: u64,
    pub outcome: Outcome,
    /// Ticks played.
    pub ticks: u32,
    pub agents: Roles<AgentResult>,
    /// `null` unless the outcome is `captured`.
    pub capture: Option<CaptureRecord>,
    /// See [`crate::referee::Referee::trajectory_hash`].
    pub trajectory_hash: String,
    /// Restarts and replacements of processes, in order (multi-process
    /// only; absent when there were none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<EventRecord>,
    /// Times the world process was restarted (absent when none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub world_restarts: u32,
    /// The full-knowledge reference paths of the agents with a destination
    /// (`peg run --reference`, `docs/plan.md`); absent unless asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<Roles<PlanRecord>>,
}

/// The shortest path of a [`PlanRecord`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShortestRecord {
    /// Fewest moves from the start to the destination.
    pub moves: u32,
    /// Fewest ticks any path takes at the referee's pace (1 into go, 2 into
    /// slow-go, no time-delay pauses): the fastest path's, which may have
    /// more moves than the shortest.
    pub ticks: u32,
    /// Ticks of the shortest path itself (the fewest among the shortest).
    pub path_ticks: u32,
    /// Reference violations of the shortest path.
    pub violations: u32,
}

/// The safest path of a [`PlanRecord`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SafestRecord {
    /// Moves of the safest path (the fewest among the safest).
    pub moves: u32,
    /// Fewest reference violations of any path.
    pub violations: u32,
    /// Its ticks at the referee's pace.
    pub ticks: u32,
}

/// One agent's full-knowledge reference (`peg plan`, `docs/plan.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlanRecord {
    pub reachable: bool,
    /// `null` when unreachable.
    pub shortest: Option<ShortestRecord>,
    /// `null` when unreachable.
    pub safest: Option<SafestRecord>,
    /// The reference radii of type-1 and type-2 obstacles, in cells.
    pub radii: [i32; 2],
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

/// What the supervisor did to a process during a game (docs/processes.md, "Restarts").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The agent process died and was restarted from its state.
    CrashRestart,
    /// The agent missed `--max-missed` deadlines in a row: killed and restarted.
    HangRestart,
    /// `peg ctl restart ROLE`.
    CtlRestart,
    /// `peg ctl replace ROLE --cmd ...`: another program took the seat,
    /// continuing from the replaced agent's state.
    Replace,
    /// The world process died and was restarted.
    WorldRestart,
}

/// One process event: in the result's `events` and as an `event` line of
/// the replay, before the line of the tick it happened in.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EventRecord {
    /// Always `"event"`.
    #[serde(rename = "type")]
    pub kind: String,
    /// The tick being played when it happened (its moves came from the
    /// new process).
    pub tick: u32,
    /// The agent's role, or `"world"`.
    pub role: String,
    pub event: EventKind,
    /// The command line of the process that runs now.
    pub cmd: String,
    /// Why, in words.
    pub detail: String,
}

impl EventRecord {
    pub fn new(tick: u32, role: &str, event: EventKind, cmd: &str, detail: &str) -> EventRecord {
        EventRecord {
            kind: "event".into(),
            tick,
            role: role.into(),
            event,
            cmd: cmd.into(),
            detail: detail.into(),
        }
    }
}

/// Version of the replay format written (`docs/replay.md`). Format 2 added
/// `answered_late` to the tick lines; format 1 files are still read.
pub const REPLAY_FORMAT: u32 = 2;

/// The oldest replay format read.
pub const OLDEST_REPLAY_FORMAT: u32 = 1;

/// Line 1 of `replay.jsonl`: everything needed to play the game again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayHeader {
    /// Always `"header"`.
    #[serde(rename = "type")]
    pub kind: String,
    pub format: u32,
    pub peg_version: String,
    /// The resolved scenario as TOML (`Scenario::to_toml`): it parses back
    /// to the same scenario, seed and mode included.
    pub scenario: String,
    pub seed: u64,
    pub mode: String,
    /// `TerrainView::digest` of the terrain played on.
    pub terrain_sha256: String,
    /// The game id (`--game`).
    pub game: String,
    /// The agents in role order (the order of the trajectory hash).
    pub roles: Vec<AgentRole>,
    pub starts: Roles<Cell>,
    pub destinations: Roles<Cell>,
    pub max_ticks: u32,
    /// Learning modes only: where each learner's values came from, `"new"`
    /// (drawn from the seed, so the game can be played again from this
    /// header) or `"loaded"` (a `--values` file this replay does not hold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learners: Option<Roles<String>>,
}

/// A proposal the referee refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RejectedRecord {
    /// The cell proposed; `null` when the answer was refused before it
    /// named one (malformed, wrong tick, implausible violations).
    pub target: Option<Cell>,
    pub reason: Rejection,
}

/// What an agent's observation said of its opponent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntelRecord {
    /// No opponent (single games).
    None,
    /// Inside the metazone: the opponent's cell.
    Sensed(Cell),
    /// The last octant report (0 = east, counter-clockwise) and its age in
    /// the agent's own decisions.
    Octant { octant: u8, age: u32 },
}

impl From<Intel> for IntelRecord {
    fn from(i: Intel) -> Self {
        match i {
            Intel::None => IntelRecord::None,
            Intel::Sensed(c) => IntelRecord::Sensed(c),
            Intel::Octant { octant, age } => IntelRecord::Octant { octant, age },
        }
    }
}

/// How an agent's tick went: its decision's [`StepKind`], or why it did not decide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KindRecord {
    Greedy,
    Fuzzy,
    Backtrack,
    Unwet,
    /// A step along a planned path (`--policy dstar`).
    Planned,
    /// A move chosen outside peg's agents (a Python policy, docs/python.md).
    External,
    /// No decision: paying the ticks of the last move (`SPEC §6.6`).
    Pause,
    /// No decision: the player missed its deadline.
    Missed,
    /// The answer was refused unread (see `rejected.reason`).
    Refused,
}

impl From<StepKind> for KindRecord {
    fn from(k: StepKind) -> Self {
        match k {
            StepKind::Greedy => KindRecord::Greedy,
            StepKind::Fuzzy => KindRecord::Fuzzy,
            StepKind::Backtrack => KindRecord::Backtrack,
            StepKind::Unwet => KindRecord::Unwet,
            StepKind::Planned => KindRecord::Planned,
            StepKind::External => KindRecord::External,
        }
    }
}

/// One line per tick of `replay.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickRecord {
    /// Always `"tick"`.
    #[serde(rename = "type")]
    pub kind: String,
    /// 1 for the first tick; the observations of tick `n` were built
    /// from the state at the end of tick `n - 1` (the starts for tick 1).
    pub tick: u32,
    /// Cells at the end of the tick.
    pub positions: Roles<Cell>,
    /// The move made, `null` when the agent stayed.
    pub moves: Roles<Option<peg_world::Move>>,
    pub kinds: Roles<KindRecord>,
    /// What each deciding agent was told; `null` when it did not decide.
    pub intel: Roles<Option<IntelRecord>>,
    /// Violations counted this tick (`SPEC §6.6`).
    pub violations: Roles<u32>,
    /// A refused proposal, else `null`.
    pub rejected: Roles<Option<RejectedRecord>>,
    /// The agent decided and had no legal move (`stuck` in single games).
    pub no_move: Roles<bool>,
    /// Ticks the agent will now pause for the move's pace (`SPEC §6.6`).
    pub pause: Roles<u32>,
    /// Multi-process games (format 2): `true` for a role that missed this
    /// tick's deadline and whose answer came later, so that its agent did
    /// decide on this tick's observation (its memory and streams moved on)
    /// while the referee kept it in place. Absent roles, and the whole
    /// field when empty: no such answer.
    #[serde(default, skip_serializing_if = "Roles::is_empty")]
    pub answered_late: Roles<bool>,
    /// Violations the referee counted this tick with the reference radii,
    /// chosen or forced (`docs/plan.md`); absent in replays recorded
    /// before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_violations: Option<Roles<ReferenceTally>>,
}

impl TickRecord {
    pub fn from_tick(t: &Tick) -> TickRecord {
        let mut r = TickRecord {
            kind: "tick".into(),
            tick: t.tick,
            positions: Roles::default(),
            moves: Roles::default(),
            kinds: Roles::default(),
            intel: Roles::default(),
            violations: Roles::default(),
            rejected: Roles::default(),
            no_move: Roles::default(),
            pause: Roles::default(),
            answered_late: Roles::default(),
            reference_violations: None,
        };
        let mut reference = Roles::default();
        for a in t.agents() {
            let role = a.role;
            r.positions.set(role, a.position);
            r.intel.set(role, a.intel.map(IntelRecord::from));
            let (mv, kind, viol, rej, none, pause) = match a.action {
                Action::Pause => (None, KindRecord::Pause, 0, None, false, 0),
                Action::Missed => (None, KindRecord::Missed, 0, None, false, 0),
                Action::Refused { reason } => (
                    None,
                    KindRecord::Refused,
                    0,
                    Some(RejectedRecord {
                        target: None,
                        reason,
                    }),
                    false,
                    0,
                ),
                Action::NoMove { kind } => (None, kind.into(), 0, None, true, 0),
                Action::Rejected {
                    kind,
                    target,
                    reason,
                } => (
                    None,
                    kind.into(),
                    0,
                    Some(RejectedRecord {
                        target: Some(target),
                        reason,
                    }),
                    false,
                    0,
                ),
                Action::Moved {
                    kind,
                    step,
                    violations,
                    pause,
                    ..
                } => (Some(step), kind.into(), violations, None, false, pause),
            };
            let counted = match a.action {
                Action::Moved { reference, .. } => ReferenceTally::of(reference),
                _ => ReferenceTally::default(),
            };
            reference.set(role, counted);
            r.moves.set(role, mv);
            r.kinds.set(role, kind);
            r.violations.set(role, viol);
            r.rejected.set(role, rej);
            r.no_move.set(role, none);
            r.pause.set(role, pause);
        }
        r.reference_violations = Some(reference);
        r
    }
}

/// The last line of `replay.jsonl`: how the game ended, to check a replay against.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EndRecord {
    /// Always `"end"`.
    #[serde(rename = "type")]
    pub kind: String,
    pub outcome: Outcome,
    pub ticks: u32,
    pub trajectory_hash: String,
}
