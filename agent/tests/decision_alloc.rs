//! Allocation in the decision's hot path: a counting global
//! allocator (this test binary only) counts the allocations each
//! `Agent::decide` makes while agents walk the default scenario along
//! their own moves.
//!
//! After a warm-up (the scratch buffers and the fuzzy engine's buffers have
//! grown) a decision may only allocate when the agent's memory grows: the
//! `visits` map and the `trail` on a new cell (amortised doubling), and
//! `own_no_go` when a window is wetted. The tests assert a small steady-state
//! average and a small per-decision maximum.
//!
//! `PEG_ALLOC_TRACE=1 cargo test -p peg-agent --test decision_alloc -- --nocapture`
//! prints a backtrace of every allocation after the warm-up.

use peg_agent::perception::octant_of;
use peg_agent::policy::Player;
use peg_agent::{
    Agent, AgentConfig, Decision, Intel, Memory, Network, Observation, StepKind, Window,
};
use peg_world::scenario::AgentRole;
use peg_world::scenario::Policy;
use peg_world::{Cell, Mode, Scenario, Terrain, build_terrain};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell as TCell;

struct Counting;

thread_local! {
    /// Count this thread's allocations (only around `decide`).
    static ON: TCell<bool> = const { TCell::new(false) };
    static COUNT: TCell<u64> = const { TCell::new(0) };
    static BYTES: TCell<u64> = const { TCell::new(0) };
    /// Print a backtrace of each counted allocation.
    static TRACE: TCell<bool> = const { TCell::new(false) };
    /// Inside the tracing hook (its own allocations are not counted).
    static BUSY: TCell<bool> = const { TCell::new(false) };
}

fn note(size: usize) {
    if ON.with(TCell::get) && !BUSY.with(TCell::get) {
        COUNT.with(|c| c.set(c.get() + 1));
        BYTES.with(|b| b.set(b.get() + size as u64));
        if TRACE.with(TCell::get) {
            BUSY.with(|b| b.set(true));
            eprintln!(
                "allocation of {size} bytes:\n{}",
                std::backtrace::Backtrace::force_capture()
            );
            BUSY.with(|b| b.set(false));
        }
    }
}

// SAFETY: forwards every call to `System` unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        note(new);
        unsafe { System.realloc(p, l, new) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// `decide` with its allocations counted: (decision, allocations, bytes).
fn counted(agent: &mut Agent, obs: &Observation, w: &Window<'_>) -> (Decision, u64, u64) {
    counted_with(|| agent.decide(obs, w))
}

fn counted_with(decide: impl FnOnce() -> Decision) -> (Decision, u64, u64) {
    COUNT.with(|c| c.set(0));
    BYTES.with(|b| b.set(0));
    ON.with(|o| o.set(true));
    let d = decide();
    ON.with(|o| o.set(false));
    (d, COUNT.with(TCell::get), BYTES.with(TCell::get))
}

/// Decisions not judged: every buffer grows on first use.
const WARM_UP: usize = 30;
/// Steady state: the agent reserves its memory and scratch buffers up
/// front, so after the warm-up a decision allocates nothing at all.
const MAX_MEAN: f64 = 0.0;

#[derive(Debug, Default)]
struct Tally {
    decisions: usize,
    allocs: u64,
    bytes: u64,
    worst: (u64, usize, Option<StepKind>),
    /// Decisions (after warm-up) that allocated, with their kind and count.
    allocating: Vec<(usize, StepKind, u64, u64, usize, usize)>,
}

impl Tally {
    fn add(&mut self, i: usize, d: &Decision, n: u64, bytes: u64, m: &Memory) {
        if i < WARM_UP {
            return;
        }
        self.decisions += 1;
        self.allocs += n;
        self.bytes += bytes;
        if n > self.worst.0 {
            self.worst = (n, i, Some(d.kind));
        }
        if n > 0 {
            self.allocating
                .push((i, d.kind, n, bytes, m.visits.len(), m.own_no_go.len()));
        }
    }

    fn check(&self, what: &str) {
        let mean = self.allocs as f64 / self.decisions.max(1) as f64;
        eprintln!(
            "{what}: {} decisions after warm-up, {} allocations ({} bytes), {mean:.3} per decision, worst {:?}",
            self.decisions, self.allocs, self.bytes, self.worst
        );
        eprintln!("  allocating decisions (index, kind, allocations, bytes, visits, own_no_go):");
        for a in &self.allocating {
            eprintln!("    {a:?}");
        }
        assert!(self.decisions >= 100, "{what}: too short a walk");
        assert!(
            mean <= MAX_MEAN,
            "{what}: {mean:.3} allocations per decision"
        );
        assert!(
            self.worst.0 == 0,
            "{what}: decision {} ({:?}) allocated {} times",
            self.worst.1,
            self.worst.2,
            self.worst.0
        );
    }
}

fn setup(mode: Mode) -> (Scenario, Terrain) {
    TRACE.with(|t| t.set(std::env::var_os("PEG_ALLOC_TRACE").is_some()));
    let s = Scenario {
        mode,
        ..Scenario::default()
    };
    let t = build_terrain(&s, "default").expect("default terrain");
    (s, t)
}

fn agent(s: &Scenario, role: AgentRole) -> Agent {
    let cfg = AgentConfig::from_scenario(s, role).expect("agent plays");
    Agent::new(cfg, Network::load(&s.fis).expect("shipped systems"))
}

#[test]
fn a_rover_allocates_only_when_its_memory_grows() {
    rover_walk(Mode::Single, "rover", Policy::Fuzzy);
}

/// The same with R-learning on (`single-learn`): the learner's update
/// and the reward's ranking run inside the decision.
#[test]
fn a_learning_rover_allocates_only_when_its_memory_grows() {
    rover_walk(Mode::SingleLearn, "learning rover", Policy::Fuzzy);
}

/// A rover of `policy` walks the default scenario along its own moves.
fn rover_walk(mode: Mode, what: &str, policy: Policy) {
    let (s, t) = setup(mode);
    let cfg = AgentConfig::from_scenario(&s, AgentRole::Rover).expect("agent plays");
    let mut rover = Player::new(policy, cfg, Network::load(&s.fis).expect("shipped systems"));
    let mut tally = Tally::default();
    walk(&s, &t, |i, obs, w| {
        let (d, n, bytes) = counted_with(|| rover.decide(obs, w));
        tally.add(i, &d, n, bytes, rover.memory());
        d
    });
    tally.check(what);
}

/// The rover's walk of the default scenario along the moves `decide`
/// gives (at most 600), each checked enterable.
fn walk(
    s: &Scenario,
    t: &Terrain,
    mut decide: impl FnMut(usize, &Observation, &Window) -> Decision,
) {
    let view = t.view();
    let a = s.game_agents().unwrap()[0];
    let mut pos = a.start;
    for i in 0..600 {
        if Some(pos) == a.destination {
            break;
        }
        let obs = Observation {
            tick: i as u32,
            position: pos,
            destination: a.destination,
            opponent: Intel::None,
        };
        let d = decide(i, &obs, &Window::new(view, pos));
        let Some(m) = d.step else { break };
        pos = pos.step(m);
        assert!(view.is_enterable(pos), "decision {i} moved onto {pos}");
    }
}

/// Evader and pursuer step together, each told of the other as the
/// referee would (sensed inside the metazone, else the octant).
#[test]
fn evader_and_pursuer_allocate_only_when_their_memory_grows() {
    let (s, t) = setup(Mode::Pe);
    let view = t.view();
    let agents = s.game_agents().unwrap();
    let mut seats: Vec<(Agent, Cell, Option<Cell>, Tally)> = agents
        .iter()
        .map(|a| (agent(&s, a.role), a.start, a.destination, Tally::default()))
        .collect();
    for i in 0..600 {
        let positions: Vec<Cell> = seats.iter().map(|s| s.1).collect();
        if Some(positions[0]) == seats[0].2 || positions[0].chebyshev(positions[1]) <= 2 {
            break;
        }
        for (k, (agent, pos, dest, tally)) in seats.iter_mut().enumerate() {
            let opp = positions[1 - k];
            let opponent = if pos.chebyshev(opp) <= 7 {
                Intel::Sensed(opp)
            } else {
                Intel::Octant {
                    octant: octant_of(*pos, opp),
                    age: (i % 3) as u32,
                }
            };
            let obs = Observation {
                tick: i as u32,
                position: *pos,
                destination: *dest,
                opponent,
            };
            let w = Window::new(view, *pos);
            let (d, n, bytes) = counted(agent, &obs, &w);
            tally.add(i, &d, n, bytes, agent.memory());
            if let Some(m) = d.step {
                *pos = pos.step(m);
                assert!(view.is_enterable(*pos), "decision {i} moved onto {pos}");
            }
        }
    }
    for (a, (_, _, _, tally)) in agents.iter().zip(&seats) {
        tally.check(a.role.name());
    }
}

/// The baselines (`greedy`, `dstar`) keep allocation out of their
/// decisions too: the planner's queue, costs and known map are reserved
/// up front.
#[test]
fn the_baseline_policies_allocate_only_when_their_memory_grows() {
    for policy in [Policy::Greedy, Policy::Dstar] {
        rover_walk(Mode::Single, policy.name(), policy);
    }
}

/// The phase clock (`peg_agent::phases`) times the decisions without
/// changing one or allocating: a timed rover walks as the untimed one.
#[test]
fn timing_the_phases_changes_no_decision_and_allocates_nothing() {
    let (s, t) = setup(Mode::Single);
    let (mut plain, mut timed) = (agent(&s, AgentRole::Rover), agent(&s, AgentRole::Rover));
    timed.set_phase_timing(true);
    let mut tally = Tally::default();
    walk(&s, &t, |i, obs, w| {
        let want = plain.decide(obs, w);
        let (d, n, bytes) = counted(&mut timed, obs, w);
        assert_eq!(d, want, "decision {i}");
        tally.add(i, &d, n, bytes, timed.memory());
        d
    });
    tally.check("timed rover");
    let times = timed.phase_times();
    assert!(times.iter().all(|&ns| ns < u64::MAX / 2), "{times:?}");
    assert!(
        times[peg_agent::phases::Phase::Route as usize] > 0,
        "{times:?}"
    );
    assert_eq!(
        plain.phase_times(),
        [0; peg_agent::phases::Phase::ALL.len()]
    );
}
