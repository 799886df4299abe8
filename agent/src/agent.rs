//! One decision, the OODA step (`SPEC §6`): observe the metazone, orient
//! with the percept inputs and the fuzzy network, decide on the mental maps
//! in two passes (or the greedy step; both in `crate::passes`), act with
//! one Moore move. This module owns the agent's memory and state, the order
//! of a decision, backtracking, wetting and the learner's rewards.
//!
//! [`Agent::decide`] is a pure function of the observation, the window,
//! the agent's own memory and its random stream: the same inputs give the
//! same move in any process.

use crate::maps::{CELLS, Map, Maps};
use crate::network::Network;
use crate::observation::{Decision, Intel, Observation, StepKind};
use crate::passes::PassInputs;
use crate::perception::{Metazone, Percept, octant_bearing};
use crate::phases::Phase;
use crate::route::RouteFinder;
use crate::state::{AgentState, Delta};
use crate::window::{PERCEPT_RADIUS, Window};
use peg_learner::reward::{self, Better, Candidate};
use peg_learner::{Learner, Rates, State};
use peg_world::rng::{Purpose, Role, Stream};
use peg_world::scenario::{
    AgentRole, DecisionSettings, InputMode, LearningSettings, ObstacleTypes, Route, Scenario,
};
use peg_world::{Cell, Level, Move, ObstacleType};
use rustc_hash::{FxHashMap, FxHashSet};

/// Ties in utility closer than this are broken by the role's rule (`SPEC §6.4`).
pub(crate) const TIE: f64 = 1e-9;
/// Scores of the greedy step (`SPEC §6.5`).
pub(crate) const FORBIDDEN_SCORE: f64 = 500.0;
pub(crate) const BAD_SCORE: f64 = 495.0;
/// How far along its octant the pursuer aims when it does not sense the
/// evader: beyond its metazone, so the aim is a direction, not a place.
const OCTANT_AIM: f64 = 30.0;

/// What an agent is: role, attributes and the settings it decides with.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    pub role: AgentRole,
    pub armour: Level,
    pub camouflage: Level,
    pub obstacles: ObstacleTypes,
    pub inputs: InputMode,
    pub decision: DecisionSettings,
    /// The game seed, for the agent's own random streams.
    pub seed: u64,
    /// Learning modes: the R-learning rates (`SPEC §7`); `None` without learning.
    pub learning: Option<Rates>,
    /// The reward's violation weight and the learning map's fusion weight.
    pub learning_tuning: LearningSettings,
}

impl AgentConfig {
    /// The agent of `role` in a scenario's mode, if it plays.
    pub fn from_scenario(s: &Scenario, role: AgentRole) -> Option<AgentConfig> {
        let a = s.game_agents().ok()?.into_iter().find(|a| a.role == role)?;
        Some(AgentConfig {
            role,
            armour: a.armour,
            camouflage: a.camouflage,
            obstacles: s.obstacles,
            inputs: s.fis.inputs,
            decision: s.decision,
            seed: s.seed,
            learning_tuning: s.learning,
            learning: s
                .mode
                .learns()
                .then(|| Rates::new(s.learning.alpha, s.learning.beta).ok())
                .flatten(),
        })
    }

    /// A new learner for this agent, drawn from its own stream (`SPEC §7`:
    /// values and ρ uniform in [0, 0.1)); `None` without learning.
    pub fn new_learner(&self) -> Option<Learner> {
        let rates = self.learning?;
        let mut rng = Stream::new(self.seed, self.stream_role(), Purpose::LearnerInit);
        let coding = crate::learning::coding_of(self.learning_tuning.state);
        Some(Learner::new_random_coded(coding, rates, || rng.unit()))
    }

    fn stream_role(&self) -> Role {
        match self.role {
            AgentRole::Rover => Role::Rover,
            AgentRole::Evader => Role::Evader,
            AgentRole::Pursuer => Role::Pursuer,
        }
    }
}

/// What the agent remembers of its own past (`SPEC §3`: its own memory).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Memory {
    /// Arrivals per cell (`SPEC §6.5`, infinite loop). Fx-hashed: every
    /// decision looks up each cell of its 9 x 9 (wetting, the forbidden
    /// mask), where SipHash cost about 2 µs a decision; nothing iterates
    /// it in hash order (the state and the known map sort it).
    pub visits: FxHashMap<Cell, u32>,
    /// The path from the start to here, for backtracking; a step back to
    /// the previous cell shortens it.
    pub trail: Vec<Cell>,
    /// Cells the agent marked no-go after wetting (`SPEC §6.5`).
    pub own_no_go: FxHashSet<Cell>,
    /// Backtracking out of the wetted window centred here.
    pub unwet: Option<Cell>,
    /// Where the agent was at its last decision.
    pub last: Option<Cell>,
}

impl Memory {
    /// Room for a long game, reserved up front so that growing memory does
    /// not allocate (and copy) inside decisions.
    fn with_capacity() -> Memory {
        Memory {
            visits: FxHashMap::with_capacity_and_hasher(4096, Default::default()),
            trail: Vec::with_capacity(4096),
            own_no_go: FxHashSet::with_capacity_and_hasher(1024, Default::default()),
            ..Memory::default()
        }
    }

    /// Records the agent's arrival at `pos` (as the referee reports it).
    pub(crate) fn arrive(&mut self, pos: Cell) {
        if self.last == Some(pos) {
            return;
        }
        *self.visits.entry(pos).or_insert(0) += 1;
        let n = self.trail.len();
        if n >= 2 && self.trail[n - 2] == pos {
            self.trail.pop();
        } else {
            self.trail.push(pos);
        }
        self.last = Some(pos);
    }

    fn visits(&self, c: Cell) -> u32 {
        self.visits.get(&c).copied().unwrap_or(0)
    }

    /// Marks the window centred on `centre` no-go, all but `destination`,
    /// and ends the escape (`SPEC §6.5` wetting).
    pub(crate) fn mark_no_go(&mut self, centre: Cell, destination: Option<Cell>) {
        for c in wetted_cells(centre, destination) {
            self.own_no_go.insert(c);
        }
        self.unwet = None;
    }

    /// The cell one step back along the trail, if there is one.
    fn back(&self) -> Option<Cell> {
        let n = self.trail.len();
        (n >= 2).then(|| self.trail[n - 2])
    }
}

/// The cells wetting marks no-go (`SPEC §6.5`): the 9 x 9 centred on
/// `centre`, all but `keep` (the destination). Checked: the supervisor
/// applies this to its copy of the state from whatever an agent process
/// sends (a hostile centre near i32::MAX must not overflow).
pub(crate) fn wetted_cells(centre: Cell, keep: Option<Cell>) -> impl Iterator<Item = Cell> {
    let r = PERCEPT_RADIUS;
    (-r..=r)
        .flat_map(move |dy| (-r..=r).map(move |dx| (dx, dy)))
        .filter_map(move |(dx, dy)| {
            Some(Cell::new(
                centre.x.checked_add(dx)?,
                centre.y.checked_add(dy)?,
            ))
        })
        .filter(move |c| Some(*c) != keep)
}

/// One pass's maps, for pictures (`--snapshot`).
#[derive(Debug, Clone)]
pub struct PassSnapshot {
    pub maps: Maps,
    pub fused: Map,
    pub forbidden: [bool; CELLS],
    pub target: Cell,
}

/// Everything one decision looked at, for debugging pictures.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub position: Cell,
    pub metarule: Option<usize>,
    pub pass1: Option<PassSnapshot>,
    pub pass2: Option<PassSnapshot>,
    pub temp_destination: Option<Cell>,
    pub chosen: Option<Cell>,
    pub kind: StepKind,
}

/// Per-obstacle outputs of the fired systems.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ObstacleOut {
    pub(crate) cell: Cell,
    pub(crate) steer: Option<f64>,
    pub(crate) separation: Option<f64>,
    pub(crate) climb: Option<f64>,
    pub(crate) delay: f64,
}

/// Reused buffers: the decision allocates nothing once they have grown.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    pub(crate) obstacles: Vec<(Cell, ObstacleType)>,
    pub(crate) outs: Vec<ObstacleOut>,
    pub(crate) circles: Vec<((i32, i32), i32)>,
    /// Absolute obstacle cells and radii of the last pass, for violations.
    pub(crate) radii: Vec<(Cell, i32)>,
}

impl Scratch {
    /// The percept zone holds at most 81 obstacles.
    fn with_capacity() -> Scratch {
        let n = crate::maps::CELLS;
        Scratch {
            obstacles: Vec::with_capacity(n),
            outs: Vec::with_capacity(n),
            circles: Vec::with_capacity(n),
            radii: Vec::with_capacity(n),
        }
    }
}

/// A cognitive agent: configuration, fuzzy network, memory and stream.
#[derive(Debug)]
pub struct Agent {
    pub(crate) cfg: AgentConfig,
    pub(crate) net: Network,
    pub(crate) memory: Memory,
    pub(crate) rng: Stream,
    pub(crate) scratch: Scratch,
    record: bool,
    snapshot: Option<Snapshot>,
    /// Learning modes: the learner and the step waiting for its next state.
    pub(crate) learner: Option<Learner>,
    pending: Option<(State, usize, f64)>,
    /// Learning modes: the state of the cell this decision stands on. One
    /// state serves the last step's update (as its `s'`), the learning map
    /// and this step's `s`, so it is coded once per decision.
    pub(crate) here: Option<State>,
    /// The `radii` coding's frame this decision: the action towards the
    /// target's octant (0 with the thesis's coding, whose actions are
    /// absolute).
    pub(crate) frame: usize,
    /// Diagnostic counters (`crate::learning::Probe`), off by default.
    pub(crate) probe: Option<Box<crate::learning::Probe>>,
    /// What the last decision changed (sent with the move, for restarts).
    delta: Delta,
    /// `decision.route = "memory"`: the least-cost route over the cells the
    /// agent has seen (`docs/model.md`, "Route"); grids allocated at the
    /// first fuzzy decision.
    pub(crate) route: Option<Box<RouteFinder>>,
    /// Restored: rebuild the route's known map from memory next decision.
    pub(crate) route_rebuild: bool,
    /// The reference radius of obstacle types 1 and 2 for this agent.
    pub(crate) radii: [i32; 2],
    /// Where the decisions' time goes, when asked (`crate::phases`).
    pub(crate) clock: crate::phases::PhaseClock,
}

/// The target of one decision and how ties are broken (`SPEC §6.4`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Aim {
    pub(crate) target: Cell,
    /// The opponent's cell when sensed.
    pub(crate) sensed: Option<Cell>,
    pub(crate) opponent: Intel,
}

impl Agent {
    pub fn new(cfg: AgentConfig, net: Network) -> Agent {
        let rng = Stream::new(cfg.seed, cfg.stream_role(), Purpose::FisInputs);
        let learner = cfg.new_learner();
        let radii = crate::reference::radii_for(&cfg, &net);
        let route = (cfg.decision.route == Route::Memory).then(|| {
            Box::new(RouteFinder::with_costs(
                radii,
                crate::route::Penalty::of(&cfg.decision),
            ))
        });
        Agent {
            cfg,
            net,
            memory: Memory::with_capacity(),
            rng,
            scratch: Scratch::with_capacity(),
            record: false,
            snapshot: None,
            learner,
            pending: None,
            here: None,
            frame: 0,
            probe: None,
            delta: Delta::default(),
            route,
            route_rebuild: false,
            radii,
            clock: crate::phases::PhaseClock::default(),
        }
    }

    /// The agent's whole state (memory, stream position, pending step,
    /// learner), as a restarted process would need it.
    pub fn state(&self) -> AgentState {
        AgentState {
            memory: self.memory.clone(),
            rng_pos: self.rng.word_pos(),
            pending: self.pending,
            learner: self.learner.clone(),
        }
    }

    /// Continues from `st` (a restarted process): the next decision is
    /// the one the agent that had `st` would have made. A learner in `st`
    /// replaces the current one (learning modes only).
    pub fn restore(&mut self, st: AgentState) {
        let AgentState {
            memory,
            rng_pos,
            pending,
            learner,
        } = st;
        self.memory = Memory::with_capacity();
        self.memory.visits.extend(memory.visits);
        self.memory.trail.extend(memory.trail);
        self.memory.own_no_go.extend(memory.own_no_go);
        self.memory.unwet = memory.unwet;
        self.memory.last = memory.last;
        self.rng.set_word_pos(rng_pos);
        self.pending = pending;
        self.route_rebuild = true;
        if let Some(l) = learner {
            self.set_learner(l);
        }
    }

    /// What the last [`Agent::decide`] changed in [`Agent::state`].
    pub fn delta(&self) -> &Delta {
        &self.delta
    }

    /// Starts from saved values instead of new ones (`SPEC §7`: values
    /// persist between runs). Ignored without learning.
    pub fn set_learner(&mut self, learner: Learner) {
        if self.cfg.learning.is_some() {
            self.learner = Some(learner);
        }
    }

    /// The learner, to save its values after the game.
    pub fn learner(&self) -> Option<&Learner> {
        self.learner.as_ref()
    }

    /// The game is over with the agent on `position`: apply the last
    /// step's update, whose next state no decision will see (`SPEC §7`).
    pub fn finish(&mut self, position: Cell, w: &Window<'_>) {
        self.memory.arrive(position);
        // The `radii` coding needs a pass, which the end runs no more: the
        // last update lands in the state with no move unsafe.
        self.here = match self.learner {
            None => None,
            Some(_) if self.radii_coding() => Some(State::from_radii(0)),
            Some(_) => Some(Self::thesis_state(position, w)),
        };
        self.learn_arrival();
    }

    /// The R-learning state of the 5 x 5 around `pos` in the thesis's
    /// coding (`SPEC §7`).
    pub(crate) fn thesis_state(pos: Cell, w: &Window<'_>) -> State {
        State::from_obstacles(
            w.cells(2)
                .filter(|c| w.obstacle(*c).is_some())
                .map(|c| (c.x - pos.x, c.y - pos.y)),
        )
    }

    /// Completes the pending update now that the move's next state
    /// (`self.here`) is known.
    pub(crate) fn learn_arrival(&mut self) {
        let (Some(learner), Some((s, a, r)), Some(next)) =
            (self.learner.as_mut(), self.pending.take(), self.here)
        else {
            return;
        };
        // Rewards lie in [-3, 3] and values stay bounded, so the update
        // cannot be refused (a refusal would leave the table unchanged).
        let updated = learner.update(s, a, r, next);
        debug_assert!(updated.is_ok(), "learner update refused: {updated:?}");
        self.delta.update = Some((s, a, learner.value(s, a), learner.rho()));
    }

    /// The immediate reward of moving by `m` (`SPEC §7`): the neighbours
    /// ranked by distance to the final target (pursuer: angular closeness to
    /// the evader's direction), the violation term, and the evader's
    /// pursuer term when it has intel.
    fn reward(&self, pos: Cell, m: Move, aim: Aim, violated: bool, w: &Window<'_>) -> f64 {
        let mut target = [Candidate {
            action: 0,
            score: 0.0,
            enterable: false,
        }; 8];
        let mut away = target;
        let evader_dir = pos.bearing_to(aim.target);
        let pursuer_dir = match (self.cfg.role, aim.opponent) {
            (AgentRole::Evader, Intel::Sensed(p)) => Some(pos.bearing_to(p)),
            (AgentRole::Evader, Intel::Octant { octant, .. }) => Some(octant_bearing(octant)),
            _ => None,
        };
        for mv in Move::ALL {
            let n = pos.step(mv);
            let enterable = w.is_enterable(n);
            let score = match self.cfg.role {
                AgentRole::Pursuer => reward::angular_distance(pos.bearing_to(n), evader_dir),
                _ => n.distance(aim.target),
            };
            target[mv.index()] = Candidate {
                action: mv.index(),
                score,
                enterable,
            };
            if let Some(p) = pursuer_dir {
                let score = reward::angular_distance(pos.bearing_to(n), p);
                away[mv.index()] = Candidate {
                    action: mv.index(),
                    score,
                    enterable,
                };
            }
        }
        let a = m.index();
        let mut r = reward::rank_reward(&target, a, Better::Lower).unwrap_or(0.0)
            + self.cfg.learning_tuning.violation_weight * reward::violation_term(violated);
        if pursuer_dir.is_some() {
            r += reward::rank_reward(&away, a, Better::Higher).unwrap_or(0.0);
        }
        r
    }

    pub fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    pub fn memory(&self) -> &Memory {
        &self.memory
    }

    /// Keep a [`Snapshot`] of the next decisions (off by default: it copies maps).
    pub fn set_recording(&mut self, on: bool) {
        self.record = on;
    }

    /// Times the phases of every decision from now on (`crate::phases`);
    /// the decisions themselves do not change.
    pub fn set_phase_timing(&mut self, on: bool) {
        self.clock.set(on);
    }

    /// Nanoseconds per phase over the decisions timed so far.
    pub fn phase_times(&self) -> crate::phases::PhaseTimes {
        self.clock.times()
    }

    /// The snapshot of the last decision, when recording.
    pub fn snapshot(&self) -> Option<&Snapshot> {
        self.snapshot.as_ref()
    }

    /// One OODA step (`SPEC §6`).
    pub fn decide(&mut self, obs: &Observation, w: &Window<'_>) -> Decision {
        let pos = obs.position;
        self.clock.start();
        self.delta = Delta {
            arrived: pos,
            ..Delta::default()
        };
        self.memory.arrive(pos);
        self.snapshot = None;
        let aim = self.aim(obs);
        let radii = self.radii_coding();
        if radii {
            // The state is coded after this decision's pass (in pass 2 of
            // a fuzzy step, before its learning map; else below), and the
            // last step's update waits for it.
            self.here = None;
            self.frame = crate::learning::frame(pos, aim.target);
            self.scratch.radii.clear();
        } else {
            self.here = self.learner.is_some().then(|| Self::thesis_state(pos, w));
            self.learn_arrival();
        }
        self.clock.lap(Phase::Observe);
        let steer = self.route_aim(pos, aim, w);
        self.clock.lap(Phase::Route);
        let decision = self.decide_step(pos, steer, obs, w);
        if radii && self.here.is_none() {
            self.here = Some(self.radii_state(pos));
            self.learn_arrival();
        }
        if let Some(m) = decision.step {
            self.probe_move(pos, m, decision.violations, w);
        }
        if let (Some(s), Some(m)) = (self.here, decision.step) {
            let r = self.reward(pos, m, aim, decision.violations > 0, w);
            let a = peg_learner::state::relative_action(m.index(), self.frame);
            self.pending = Some((s, a, r));
        }
        self.delta.unwet = self.memory.unwet;
        self.delta.rng_pos = self.rng.word_pos();
        self.delta.pending = self.pending;
        self.clock.lap(Phase::Learning);
        decision
    }

    /// The step itself, without learning's bookkeeping.
    fn decide_step(&mut self, pos: Cell, aim: Aim, obs: &Observation, w: &Window<'_>) -> Decision {
        // SPEC §6.5 wetting: leave a window that holds too much of our own path.
        if let Some(d) = self.unwet(pos, obs.destination, w) {
            return d;
        }

        let mut snap = self.record.then_some(Snapshot {
            position: pos,
            metarule: None,
            pass1: None,
            pass2: None,
            temp_destination: None,
            chosen: None,
            kind: StepKind::Greedy,
        });

        self.collect_obstacles(w);
        self.clock.lap(Phase::Wetting);

        let decision = if self.scratch.obstacles.is_empty() {
            self.greedy(pos, aim, w, snap.as_mut())
        } else {
            self.fuzzy(pos, aim, obs, w, snap.as_mut())
        };
        if let Some(s) = snap.as_mut() {
            s.kind = decision.kind;
            s.temp_destination = decision.temp_destination;
            s.chosen = decision.step.map(|m| pos.step(m));
        }
        self.snapshot = snap;
        decision
    }

    /// The obstacles of the 9 x 9 into the scratch buffer, in the window's
    /// cell order; no separation radii yet.
    fn collect_obstacles(&mut self, w: &Window<'_>) {
        self.scratch.obstacles.clear();
        for c in w.cells(PERCEPT_RADIUS) {
            if let Some(t) = w.obstacle(c) {
                self.scratch.obstacles.push((c, t));
            }
        }
        self.scratch.radii.clear();
    }

    /// What every pass reads besides its target: the metarule and the
    /// systems it fires (`SPEC §4.1`, `§6.1`), the percept inputs (`§4.2`)
    /// and the heights of the 9 x 9.
    pub(crate) fn pass_inputs(&self, w: &Window<'_>) -> PassInputs {
        let meta = Metazone::observe(w, self.cfg.decision.clutter_threshold);
        let (rule, fire) = meta.metarule();
        let mut heights = [0f32; CELLS];
        for (i, c) in w.cells(PERCEPT_RADIUS).enumerate() {
            heights[i] = w.height(c);
        }
        PassInputs {
            rule,
            fire,
            percept: Percept::observe(w),
            heights,
        }
    }

    // The parts of a decision the other policies share (`crate::policy`):
    // the same memory, delta and stream, the same target, the same
    // candidate rule and the same violation count as this agent.

    /// Starts a decision on `pos` without learning: the delta is reset and
    /// the arrival recorded (`Memory::arrive`).
    pub(crate) fn begin_plain(&mut self, pos: Cell) {
        self.delta = Delta {
            arrived: pos,
            ..Delta::default()
        };
        self.memory.arrive(pos);
        self.snapshot = None;
    }

    /// Ends a decision begun with [`Agent::begin_plain`] that chose `step`
    /// (of `kind`) toward `target`: its violations as the fuzzy agent counts
    /// them (`SPEC §6.6`), the rest of the delta, and the answer (no time
    /// delay: the baselines have no FIS delay output).
    pub(crate) fn end_plain(
        &mut self,
        obs: &Observation,
        target: Cell,
        w: &Window<'_>,
        step: Option<Move>,
        kind: StepKind,
    ) -> Decision {
        let pos = obs.position;
        let violations = step.map_or(0, |m| {
            self.violations_toward(pos, target, obs.opponent, w, pos.step(m))
        });
        self.delta.unwet = self.memory.unwet;
        self.delta.rng_pos = self.rng.word_pos();
        self.delta.pending = self.pending;
        Decision {
            step,
            kind,
            temp_destination: None,
            violations,
            delay_high: false,
        }
    }

    /// The final target of `obs` (`SPEC §6.4` pass 1): the destination, or
    /// for the pursuer the sensed evader, else a point 30 cells along the
    /// last octant (`ARCHITECTURE.md`, decisions where SPEC is silent).
    pub(crate) fn final_target(&self, obs: &Observation) -> Cell {
        self.aim(obs).target
    }

    /// A cell the agent may step onto (`SPEC §6.2`): enterable in the
    /// window, not marked no-go by the agent, not visited past
    /// `decision.loop_limit`.
    pub(crate) fn may_enter(&self, w: &Window<'_>, c: Cell) -> bool {
        !self.forbidden(w, c)
    }

    /// `SPEC §6.6` for a move from `pos` onto `next` chosen by another
    /// policy, counted as this agent counts its own: one pass of the
    /// metarule's systems over the obstacles of the 9 x 9 towards `target`
    /// gives their separation radii (`SPEC §6.1-6.2`), and each obstacle
    /// whose radius contains `next` is a violation. No obstacle, no pass
    /// (and no draw from the stream), as in the greedy step of `SPEC §6.5`.
    pub(crate) fn violations_toward(
        &mut self,
        pos: Cell,
        target: Cell,
        opponent: Intel,
        w: &Window<'_>,
        next: Cell,
    ) -> u32 {
        self.collect_obstacles(w);
        if self.scratch.obstacles.is_empty() {
            return 0;
        }
        let view = self.pass_inputs(w);
        self.pass((pos, target), opponent, &view, w, false);
        self.violations(next)
    }

    /// The final target and the sensed opponent (`SPEC §6.4` pass 1).
    fn aim(&self, obs: &Observation) -> Aim {
        let pos = obs.position;
        let sensed = match obs.opponent {
            Intel::Sensed(c) => Some(c),
            _ => None,
        };
        let target = match (self.cfg.role, obs.destination, obs.opponent) {
            (AgentRole::Pursuer, _, Intel::Sensed(e)) => e,
            (AgentRole::Pursuer, _, Intel::Octant { octant, .. }) => {
                pos.offset(peg_world::geometry::heading(octant_bearing(octant)) * OCTANT_AIM)
            }
            (_, Some(d), _) => d,
            (_, None, _) => pos,
        };
        Aim {
            target,
            sensed,
            opponent: obs.opponent,
        }
    }

    /// Never chosen (`SPEC §6.2`): obstacle, no-go, off-grid, marked no-go
    /// by the agent itself, or visited past the loop limit.
    pub(crate) fn forbidden(&self, w: &Window<'_>, c: Cell) -> bool {
        let limit = self.cfg.decision.loop_limit;
        !w.is_enterable(c)
            || self.memory.own_no_go.contains(&c)
            || (limit > 0 && self.memory.visits(c) > limit)
    }

    pub(crate) fn bad(&self, c: Cell) -> bool {
        self.memory.visits(c) > self.cfg.decision.bad_visits
    }

    /// `SPEC §6.5` wetting. Returns the step back while escaping.
    fn unwet(&mut self, pos: Cell, destination: Option<Cell>, w: &Window<'_>) -> Option<Decision> {
        let d = self.cfg.decision;
        if !d.wetting {
            return None;
        }
        if self.memory.unwet.is_none() {
            let visited = w
                .cells(PERCEPT_RADIUS)
                .filter(|c| self.memory.visits(*c) > 0)
                .count();
            if visited as u32 > d.wetting_cells {
                self.memory.unwet = Some(pos);
            }
        }
        let centre = self.memory.unwet?;
        if pos.chebyshev(centre) > PERCEPT_RADIUS {
            self.mark_no_go(centre, destination);
            return None;
        }
        match self.memory.back().and_then(|b| pos.move_to(b)) {
            Some(m) if w.is_enterable(pos.step(m)) => Some(Decision {
                step: Some(m),
                kind: StepKind::Unwet,
                temp_destination: None,
                violations: 0,
                delay_high: false,
            }),
            _ => {
                self.mark_no_go(centre, destination);
                None
            }
        }
    }

    fn mark_no_go(&mut self, centre: Cell, destination: Option<Cell>) {
        self.memory.mark_no_go(centre, destination);
        if let Some(r) = self.route.as_deref_mut() {
            r.map.block_around(centre, destination);
        }
        self.delta.mark = Some((centre, destination));
    }

    /// A step back along the trail (`SPEC §6.4` 3), or no move at all.
    pub(crate) fn backtrack(&self, pos: Cell, w: &Window<'_>, temp: Option<Cell>) -> Decision {
        let step = self
            .memory
            .back()
            .and_then(|b| pos.move_to(b))
            .filter(|m| w.is_enterable(pos.step(*m)));
        Decision {
            step,
            kind: StepKind::Backtrack,
            temp_destination: temp,
            violations: step.map_or(0, |m| self.violations(pos.step(m))),
            delay_high: false,
        }
    }

    /// `SPEC §6.6`: obstacles of the last pass whose radius contains `c`.
    pub(crate) fn violations(&self, c: Cell) -> u32 {
        self.scratch
            .radii
            .iter()
            .filter(|(o, r)| o.chebyshev(c) <= *r)
            .count() as u32
    }
}

/// Mean of two angles on the circle, in degrees (`SPEC §6.1`): the
/// bearing of the sum of their unit vectors.
pub fn circular_mean(a: f64, b: f64) -> f64 {
    use peg_world::geometry::{bearing_of, heading};
    bearing_of(&(heading(a) + heading(b)))
}
