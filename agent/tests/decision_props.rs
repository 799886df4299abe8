//! Property test of the decision: on any observation a valid
//! world can produce, `Agent::decide` (and the other policies' `decide`,
//! `Player`) never panics, never moves onto a cell that is not enterable,
//! and allocates a bounded number of times; and a player restored from
//! the state before each decision (a restart) decides the same.
//!
//! Worlds are small (20..40 cells a side) with random heights, regions and
//! obstacles; the agent starts on a random enterable cell with a random
//! role, destination, opponent intel and settings, and walks along its own
//! moves for up to [`STEPS`] decisions. The opponent, when there is one,
//! stands still and is reported as the referee would (`SPEC §8`): its cell
//! inside the metazone, else an octant, or a stale octant report.
//!
//! More cases: `PROPTEST_CASES=2000 cargo test --release -p peg-agent --test decision_props`.

use peg_agent::perception::octant_of;
use peg_agent::{AgentConfig, Intel, Network, Observation, Player, Policy, StepKind, Window};
use peg_world::scenario::{
    AgentRole, AgentSpec, Agents, DecisionSettings, FisSettings, InputMode, StateCoding,
};
use peg_world::{Cell, Level, Mode, Scenario, Terrain};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{TestCaseError, TestRunner};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell as TCell;
use std::sync::OnceLock;
use std::sync::atomic::AtomicU64;
use std::sync::atomic::Ordering::Relaxed;
use std::time::{Duration, Instant};

/// Decisions per case.
const STEPS: usize = 80;
/// At most this many allocations in one decision. The first fuzzy
/// decisions grow four scratch vectors to at most 81 entries (≤ 6
/// doublings each); wetting inserts up to 81 cells into `own_no_go`;
/// dstar's first decision allocates its planner's arrays (8).
const MAX_ALLOCS_ONE: u64 = 40;

struct Counting;

thread_local! {
    static ON: TCell<bool> = const { TCell::new(false) };
    static COUNT: TCell<u64> = const { TCell::new(0) };
}

// SAFETY: forwards every call to `System` unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.with(TCell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        if ON.with(TCell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        if ON.with(TCell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(p, l, new) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// What the agent is told of its opponent.
#[derive(Debug, Clone, Copy)]
enum Opp {
    /// Single-agent game.
    None,
    /// A still opponent at this cell, reported as the referee does.
    At(Cell),
    /// A stale octant report that never changes (its age grows).
    Stale(u8),
}

#[derive(Debug, Clone)]
struct Case {
    terrain: Terrain,
    role: AgentRole,
    start: Cell,
    destination: Cell,
    opp: Opp,
    armour: Level,
    camouflage: Level,
    inputs: InputMode,
    wetting: bool,
    loop_limit: u32,
    /// Play in the learning mode of the role (`single-learn`, `pe-learn`).
    learn: bool,
    /// The learner's state coding (`learning.state`).
    coding: StateCoding,
    /// Whether pass 2 applies the learned veto (`learning.veto` 0.1).
    veto: bool,
    seed: u64,
    policy: Policy,
}

fn level() -> impl Strategy<Value = Level> {
    prop_oneof![Just(Level::Low), Just(Level::Medium), Just(Level::High)]
}

/// A height in [0, 1], often exactly on a bound or a class edge
/// (0 guards the altitude input; 0.2 .. 0.8 are the height-class edges).
fn height() -> impl Strategy<Value = f32> {
    prop_oneof![
        6 => 0.0f32..=1.0,
        1 => prop::sample::select(vec![0.0f32, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0]),
    ]
}

/// Layers of a `w x h` world: heights in [0, 1], regions 0/4/8, obstacles
/// 0/1/2, with per-world densities so that open and cluttered worlds both
/// come up.
fn layers() -> impl Strategy<Value = (u32, u32, Vec<f32>, Vec<u8>, Vec<u8>)> {
    let sparse = prop::sample::select(vec![24u32, 400, 5000]);
    (20u32..=40, 20u32..=40, 1u32..=8, 1u32..=8, sparse).prop_flat_map(
        |(w, h, no_go, obst, sparse)| {
            let n = (w * h) as usize;
            let region = prop_oneof![
                12 => Just(0u8),
                4 => Just(4u8),
                no_go => Just(8u8),
            ];
            let obstacle = prop_oneof![
                sparse => Just(0u8),
                obst => Just(1u8),
                obst => Just(2u8),
            ];
            (
                Just(w),
                Just(h),
                prop::collection::vec(height(), n),
                prop::collection::vec(region, n),
                prop::collection::vec(obstacle, n),
            )
        },
    )
}

fn case() -> impl Strategy<Value = Case> {
    (
        layers(),
        prop_oneof![
            Just(AgentRole::Rover),
            Just(AgentRole::Evader),
            Just(AgentRole::Pursuer)
        ],
        (any::<Index>(), any::<Index>(), any::<Index>()),
        (0u8..3, 0u8..8),
        (level(), level()),
        (
            prop_oneof![Just(InputMode::Sampled), Just(InputMode::Crisp)],
            any::<bool>(),
            prop_oneof![Just(0u32), Just(12u32)],
            any::<bool>(),
            any::<u64>(),
        ),
        prop::sample::select(Policy::ALL.to_vec()),
        (
            prop_oneof![Just(StateCoding::Thesis), Just(StateCoding::Radii)],
            any::<bool>(),
        ),
    )
        .prop_map(
            |(
                (w, h, heights, mut regions, mut obstacles),
                role,
                (start, dest, opp_cell),
                (opp_kind, octant),
                (armour, camouflage),
                (inputs, wetting, loop_limit, learn, seed),
                policy,
                (coding, veto),
            )| {
                let cell = |i: usize| Cell::new((i % w as usize) as i32, (i / w as usize) as i32);
                let mut open: Vec<usize> = (0..regions.len())
                    .filter(|&i| regions[i] != 8 && obstacles[i] == 0)
                    .collect();
                if open.is_empty() {
                    // A valid world has somewhere to stand.
                    let i = start.index(regions.len());
                    regions[i] = 0;
                    obstacles[i] = 0;
                    open.push(i);
                }
                let start_i = *start.get(&open);
                // A destination on the start is refused by the scenario: the
                // next open cell instead, or a cell opened beside the start.
                let mut dest_i = *dest.get(&open);
                if dest_i == start_i {
                    dest_i = match open.iter().find(|&&i| i != start_i) {
                        Some(&i) => i,
                        None => {
                            let i = (start_i + 1) % regions.len();
                            regions[i] = 0;
                            obstacles[i] = 0;
                            i
                        }
                    };
                }
                let (start, destination) = (cell(start_i), cell(dest_i));
                let opp = match (role, opp_kind) {
                    (AgentRole::Rover, _) | (_, 0) => Opp::None,
                    (_, 1) => Opp::At(cell(*opp_cell.get(&open))),
                    _ => Opp::Stale(octant),
                };
                Case {
                    terrain: Terrain::from_layers(w, h, heights, regions, obstacles)
                        .expect("valid layers"),
                    role,
                    start,
                    destination,
                    opp,
                    armour,
                    camouflage,
                    inputs,
                    wetting,
                    loop_limit,
                    learn,
                    coding,
                    veto,
                    seed,
                    policy,
                }
            },
        )
}

/// Coverage of the walks: decisions by step kind (greedy, fuzzy,
/// backtrack, unwet, planned), decisions without a move, most allocations seen.
static KINDS: [AtomicU64; 5] = [const { AtomicU64::new(0) }; 5];
const KIND_NAMES: [&str; 5] = ["greedy", "fuzzy", "backtrack", "unwet", "planned"];
static NO_MOVE: AtomicU64 = AtomicU64::new(0);
static MOST_ALLOCS: AtomicU64 = AtomicU64::new(0);

/// Time spent loading networks, to report whether sharing one would pay.
static LOAD: OnceLock<Duration> = OnceLock::new();

fn network() -> Network {
    let t = Instant::now();
    let n = Network::load(&FisSettings::default()).expect("shipped systems");
    let took = t.elapsed();
    if LOAD.set(took).is_ok() {
        eprintln!("Network::load takes {took:?}");
    }
    n
}

/// The agent of `c`, configured through a scenario (so that new
/// `AgentConfig` fields take the scenario's defaults).
fn agent(c: &Case) -> Player {
    let spec = AgentSpec {
        armour: c.armour,
        camouflage: c.camouflage,
        start: Some(c.start),
        destination: Some(c.destination),
        policy: c.policy,
    };
    let mut s = Scenario {
        mode: match (c.role, c.learn) {
            (AgentRole::Rover, false) => Mode::Single,
            (AgentRole::Rover, true) => Mode::SingleLearn,
            (_, false) => Mode::Pe,
            (_, true) => Mode::PeLearn,
        },
        seed: c.seed,
        agents: Agents {
            rover: Some(spec),
            evader: Some(spec),
            pursuer: Some(AgentSpec {
                destination: None,
                ..spec
            }),
        },
        ..Scenario::default()
    };
    s.fis.inputs = c.inputs;
    s.learning.state = c.coding;
    s.learning.veto = if c.veto { 0.1 } else { 0.0 };
    s.decision = DecisionSettings {
        wetting: c.wetting,
        loop_limit: c.loop_limit,
        ..s.decision
    };
    let cfg = AgentConfig::from_scenario(&s, c.role).expect("the role plays");
    let policy = Player::scenario_policy(&s, c.role).expect("the role plays");
    Player::new(policy, cfg, network())
}

/// Plays `c`; `Err` names the first broken property.
fn walk(c: &Case) -> Result<(), String> {
    let view = c.terrain.view();
    // Restored from `agent`'s state before every decision.
    let mut restarted = agent(c);
    let mut agent = agent(c);
    let mut pos = c.start;
    let destination = (c.role != AgentRole::Pursuer).then_some(c.destination);
    let mut reports = 0u32;
    for tick in 0..STEPS as u32 {
        if Some(pos) == destination {
            break;
        }
        let opponent = match c.opp {
            Opp::None => Intel::None,
            Opp::At(o) if pos.chebyshev(o) <= 7 => Intel::Sensed(o),
            Opp::At(o) => Intel::Octant {
                octant: octant_of(pos, o),
                age: tick % 3,
            },
            Opp::Stale(octant) => Intel::Octant { octant, age: tick },
        };
        let obs = Observation {
            tick,
            position: pos,
            destination,
            opponent,
        };
        let w = Window::new(view, pos);
        restarted.restore(agent.state());
        COUNT.with(|n| n.set(0));
        ON.with(|on| on.set(true));
        let d = agent.decide(&obs, &w);
        ON.with(|on| on.set(false));
        let allocs = COUNT.with(TCell::get);
        if restarted.decide(&obs, &w) != d || restarted.delta() != agent.delta() {
            return Err(format!(
                "decision {tick} at {pos} ({:?}): a player restored from the state before it decides otherwise",
                d.kind
            ));
        }
        let k = match d.kind {
            StepKind::Greedy => 0,
            StepKind::Fuzzy => 1,
            StepKind::Backtrack => 2,
            StepKind::Unwet => 3,
            StepKind::Planned | StepKind::External => 4,
        };
        KINDS[k].fetch_add(1, Relaxed);
        MOST_ALLOCS.fetch_max(allocs, Relaxed);
        if allocs > MAX_ALLOCS_ONE {
            return Err(format!(
                "decision {tick} at {pos} ({:?}) allocated {allocs} times",
                d.kind
            ));
        }
        let Some(m) = d.step else {
            NO_MOVE.fetch_add(1, Relaxed);
            reports += 1;
            if reports > 3 {
                break;
            }
            continue;
        };
        let next = pos.step(m);
        if !view.is_enterable(next) {
            return Err(format!(
                "decision {tick} at {pos} ({:?}) moved {m:?} onto {next}, not enterable",
                d.kind
            ));
        }
        pos = next;
    }
    Ok(())
}

/// 64 cases (about a second in a debug build) unless `PROPTEST_CASES` says
/// otherwise. No regression file: a failure prints its shrunk case, which
/// belongs in a named test below.
fn config() -> ProptestConfig {
    let mut c = ProptestConfig {
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = 64;
    }
    c
}

#[test]
fn decisions_are_legal_and_never_panic() {
    let mut runner = TestRunner::new(config());
    let result = runner.run(&case(), |c| {
        walk(&c).map_err(|e| {
            TestCaseError::fail(format!(
                "{e}\nrole {:?} start {} destination {} opp {:?} armour {:?} camouflage {:?} \
                 inputs {:?} wetting {} loop_limit {} learn {} ({:?}, veto {}) seed {} policy {}",
                c.role,
                c.start,
                c.destination,
                c.opp,
                c.armour,
                c.camouflage,
                c.inputs,
                c.wetting,
                c.loop_limit,
                c.learn,
                c.coding,
                c.veto,
                c.seed,
                c.policy
            ))
        })
    });
    let kinds: Vec<String> = KIND_NAMES
        .iter()
        .zip(&KINDS)
        .map(|(n, k)| format!("{n} {}", k.load(Relaxed)))
        .collect();
    eprintln!(
        "decisions by kind: {}, no move {}; most allocations in one decision {}",
        kinds.join(", "),
        NO_MOVE.load(Relaxed),
        MOST_ALLOCS.load(Relaxed)
    );
    if let Err(e) = result {
        panic!("{e}");
    }
}

/// The agent stands on a cell with no legal move at all: it must answer
/// `None` (or a backtrack onto an enterable cell), not panic.
#[test]
fn a_walled_in_agent_answers_without_a_move() {
    let (w, h) = (20u32, 20u32);
    let n = (w * h) as usize;
    let mut regions = vec![8u8; n];
    let mut obstacles = vec![0u8; n];
    regions[10 * 20 + 10] = 0;
    obstacles[10 * 20 + 12] = 1;
    let t = Terrain::from_layers(w, h, vec![0.5; n], regions, obstacles).unwrap();
    for (role, policy) in [AgentRole::Rover, AgentRole::Evader, AgentRole::Pursuer]
        .into_iter()
        .flat_map(|r| Policy::ALL.map(|p| (r, p)))
    {
        let c = Case {
            terrain: t.clone(),
            role,
            start: Cell::new(10, 10),
            // Not the start: a destination on the start is refused.
            destination: Cell::new(10, 15),
            opp: Opp::At(Cell::new(12, 10)),
            armour: Level::Medium,
            camouflage: Level::Medium,
            inputs: InputMode::Sampled,
            wetting: true,
            loop_limit: 12,
            learn: false,
            coding: StateCoding::Thesis,
            veto: false,
            seed: 1,
            policy,
        };
        let mut a = agent(&c);
        let obs = Observation {
            tick: 0,
            position: c.start,
            destination: Some(Cell::new(15, 15)),
            opponent: Intel::Sensed(Cell::new(12, 10)),
        };
        let d = a.decide(&obs, &Window::new(t.view(), c.start));
        assert_eq!(d.step, None, "{role:?} {policy}");
    }
}
