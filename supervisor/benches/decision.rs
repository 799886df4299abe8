//! Decision latency per role on the default scenario (docs/performance.md).
//!
//! `cargo bench -p peg-supervisor --bench decision`
//!
//! 1. Records real games: the default scenario in modes `pe` and `single`,
//!    seeds 1..5, played by the [`Referee`] with a host
//!    that keeps every observation each agent was given.
//! 2. Replays each agent's observations into a fresh agent (same config,
//!    fresh network), which rebuilds the agent's memory exactly as in the
//!    game (a decision is a pure function of observation, window, memory
//!    and stream; the replay checks that every decision comes out the
//!    same). Every decision is timed on its own into hdrhistograms, and
//!    tables of p50 / p90 / p99 / max (µs) are printed: per role over every
//!    timed decision; per role over the fastest replay of each decision
//!    (the machine's noise removed); and that by step kind and by obstacles
//!    in the 9 x 9. Then the cost of the decision's parts (maps, zone
//!    observation, each fuzzy system).
//! 3. The same observations replayed into each policy (`fuzzy`, `greedy`,
//!    `dstar`, docs/policies.md): a table of their decision times per role.
//!    The other policies see the fuzzy agent's cells, one Moore step apart,
//!    as if they had made its moves. The row `first-spec` is the fuzzy
//!    agent with peg's first specification's `[decision]` settings (no
//!    route, no avoidance): what the route's cost is measured against.
//!    Then the fuzzy agent's decisions split into their phases (observe,
//!    route, perception, each system, maps, fusion, choice, learning:
//!    `peg_agent::phases`), with the agent's phase clock on.
//! 4. Criterion then measures the mean decision time per role on the same
//!    replays (one criterion iteration = one decision; the fresh agent
//!    built at the start of each replay is not timed), and per policy and
//!    role in the group `policy`.
//!
//! `PEG_BENCH_REPS` (default 5) sets how many timed replays of each game go
//! into the table; `PEG_BENCH_TABLE_ONLY=1` skips criterion.

use criterion::Criterion;
use hdrhistogram::Histogram;
use peg_agent::maps;
use peg_agent::perception::{Metazone, Percept};
use peg_agent::phases::Phase;
use peg_agent::window::PERCEPT_RADIUS;
use peg_agent::{
    Agent, AgentConfig, Decision, Network, Observation, Player, Policy, StepKind, Window,
};
use peg_supervisor::{PlayerFault, Players, Proposal, Referee};
use peg_world::scenario::{
    AgentRole, Avoid, DecisionSettings, FisSettings, Route, SeparationWeights,
};
use peg_world::{Mode, Scenario, Terrain, TerrainView, build_terrain};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Seeds of the recorded games, each played in mode `pe` and in mode
/// `single` (the default terrain follows the game seed).
const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];
const ROLES: [AgentRole; 3] = [AgentRole::Rover, AgentRole::Evader, AgentRole::Pursuer];

/// One agent's part of a recorded game.
struct Run {
    cfg: AgentConfig,
    fis: FisSettings,
    obs: Vec<Observation>,
    decisions: Vec<Decision>,
}

/// A recorded game: its terrain and one run per agent.
struct Game {
    label: String,
    terrain: Terrain,
    runs: Vec<Run>,
}

/// The recording host: plays the agents and keeps what they saw and said.
struct Recorder<'t> {
    view: TerrainView<'t>,
    seats: Vec<(AgentRole, Agent, Run)>,
}

impl Players for Recorder<'_> {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        let (_, agent, run) = self
            .seats
            .iter_mut()
            .find(|(r, _, _)| *r == role)
            .ok_or_else(|| PlayerFault::Lost(format!("no {}", role.name())))?;
        let d = agent.decide(obs, &Window::new(self.view, obs.position));
        run.obs.push(*obs);
        run.decisions.push(d);
        Ok(Proposal {
            target: d.step.map(|m| obs.position.step(m)),
            kind: d.kind,
            violations: d.violations,
            delay_high: d.delay_high,
        })
    }
}

fn record(scenario: &Scenario) -> Game {
    let label = format!("{} seed {}", scenario.mode.name(), scenario.seed);
    let terrain = build_terrain(scenario, &label).expect("default scenario builds");
    let view = terrain.view();
    let mut referee = Referee::new(scenario, view).expect("default scenario referees");
    let seats = scenario
        .game_agents()
        .expect("default scenario has its agents")
        .into_iter()
        .map(|a| {
            let cfg = AgentConfig::from_scenario(scenario, a.role).expect("agent plays");
            let net = Network::load(&scenario.fis).expect("shipped systems load");
            let run = Run {
                cfg: cfg.clone(),
                fis: scenario.fis.clone(),
                obs: Vec::new(),
                decisions: Vec::new(),
            };
            (a.role, Agent::new(cfg, net), run)
        })
        .collect();
    let mut host = Recorder { view, seats };
    while referee
        .step(&mut host)
        .expect("game plays")
        .outcome
        .is_none()
    {}
    let outcome = referee.outcome().expect("game over").name();
    let runs = host.seats.into_iter().map(|(_, _, r)| r).collect();
    Game {
        label: format!("{label}: {outcome} after {} ticks", referee.tick()),
        terrain,
        runs,
    }
}

fn games(quick: bool) -> Vec<Game> {
    let seeds = if quick { &SEEDS[..1] } else { &SEEDS[..] };
    let mut scenarios = Vec::new();
    for mode in [Mode::Pe, Mode::Single] {
        for &seed in seeds {
            scenarios.push(Scenario {
                mode,
                seed,
                ..Scenario::default()
            });
        }
    }
    if quick {
        for s in &mut scenarios {
            s.max_ticks = 60;
        }
    }
    scenarios.iter().map(record).collect()
}

/// Replays `run` into a fresh agent, passing each decision and its time to `time`.
fn replay(run: &Run, view: TerrainView<'_>, mut time: impl FnMut(&Decision, Duration)) {
    let net = Network::load(&run.fis).expect("shipped systems load");
    let mut agent = Agent::new(run.cfg.clone(), net);
    for (obs, want) in run.obs.iter().zip(&run.decisions) {
        let w = Window::new(view, obs.position);
        let t = Instant::now();
        let d = agent.decide(black_box(obs), &w);
        let took = t.elapsed();
        assert_eq!(&d, want, "replay diverged at tick {}", obs.tick);
        time(&d, took);
    }
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds")
}

const KINDS: [StepKind; 6] = [
    StepKind::Greedy,
    StepKind::Fuzzy,
    StepKind::Backtrack,
    StepKind::Unwet,
    StepKind::Planned,
    StepKind::External,
];

fn print_row(name: &str, h: &Histogram<u64>) {
    if h.is_empty() {
        return;
    }
    let us = |ns: u64| ns as f64 / 1000.0;
    let (p50, p99) = (h.value_at_quantile(0.50), h.value_at_quantile(0.99));
    println!(
        "{:<18} {:>9} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>8.2}",
        name,
        h.len(),
        us(p50),
        us(h.value_at_quantile(0.90)),
        us(p99),
        us(h.max()),
        p99 as f64 / p50 as f64
    );
}

/// Obstacles in the 9 x 9 percept zone of an observation: what a fuzzy
/// decision's cost grows with (systems fired per obstacle, two passes).
fn obstacles(view: TerrainView<'_>, obs: &Observation) -> usize {
    let w = Window::new(view, obs.position);
    w.cells(PERCEPT_RADIUS)
        .filter(|c| w.obstacle(*c).is_some())
        .count()
}

const OBSTACLE_BUCKETS: [(usize, usize); 5] = [(0, 0), (1, 2), (3, 4), (5, 8), (9, 81)];

fn table(games: &[Game], reps: usize) {
    let role_index = |role| ROLES.iter().position(|r| *r == role).expect("known role");
    let hists = |n: usize| -> Vec<Histogram<u64>> { (0..n).map(|_| histogram()).collect() };
    // Every timed decision; the fastest replay of each decision; the same
    // by step kind and by obstacles in the 9 x 9.
    let (mut observed, mut intrinsic) = (hists(ROLES.len()), hists(ROLES.len()));
    let mut by_kind = hists(ROLES.len() * KINDS.len());
    let mut by_obstacles = hists(ROLES.len() * OBSTACLE_BUCKETS.len());
    for g in games {
        let view = g.terrain.view();
        for run in &g.runs {
            let ri = role_index(run.cfg.role);
            // One untimed replay first: code and thread-local buffers warm.
            replay(run, view, |_, _| {});
            // The fastest of the replays of each decision: its cost without
            // the machine's noise (preemption, other processes' caches).
            let mut best = vec![u64::MAX; run.obs.len()];
            let h = &mut observed[ri];
            for _ in 0..reps {
                let mut i = 0;
                replay(run, view, |_, took| {
                    let ns = u64::try_from(took.as_nanos()).unwrap_or(u64::MAX).max(1);
                    h.saturating_record(ns);
                    best[i] = best[i].min(ns);
                    i += 1;
                });
            }
            for ((obs, d), &ns) in run.obs.iter().zip(&run.decisions).zip(&best) {
                intrinsic[ri].saturating_record(ns);
                let k = KINDS.iter().position(|k| *k == d.kind).expect("known kind");
                by_kind[ri * KINDS.len() + k].saturating_record(ns);
                let n = obstacles(view, obs);
                let b = OBSTACLE_BUCKETS
                    .iter()
                    .position(|(lo, hi)| (*lo..=*hi).contains(&n))
                    .expect("bucket");
                by_obstacles[ri * OBSTACLE_BUCKETS.len() + b].saturating_record(ns);
            }
        }
    }
    println!();
    println!("decision latency, default scenario ({reps} timed replays of each game):");
    for g in games {
        let n: Vec<String> = g
            .runs
            .iter()
            .map(|r| format!("{} {}", r.cfg.role.name(), r.obs.len()))
            .collect();
        println!("  {}; decisions: {}", g.label, n.join(", "));
    }
    let header = |title: &str| {
        println!();
        println!("{title}");
        println!(
            "{:<18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}",
            "role", "decisions", "p50 µs", "p90 µs", "p99 µs", "max µs", "p99/p50"
        );
    };
    header("every timed decision:");
    for (role, h) in ROLES.iter().zip(&observed) {
        print_row(role.name(), h);
    }
    header("fastest replay of each decision (the machine's noise removed):");
    for (role, h) in ROLES.iter().zip(&intrinsic) {
        print_row(role.name(), h);
    }
    header("fastest replay, by step kind:");
    for (i, h) in by_kind.iter().enumerate() {
        let (role, kind) = (ROLES[i / KINDS.len()], KINDS[i % KINDS.len()]);
        print_row(&format!("{} {}", role.name(), kind.name()), h);
    }
    header("fastest replay, by obstacles in the 9 x 9:");
    for (i, h) in by_obstacles.iter().enumerate() {
        let role = ROLES[i / OBSTACLE_BUCKETS.len()];
        let (lo, hi) = OBSTACLE_BUCKETS[i % OBSTACLE_BUCKETS.len()];
        let what = match (lo, hi) {
            (0, 0) => "0".to_string(),
            (lo, 81) => format!("{lo}+"),
            (lo, hi) => format!("{lo}-{hi}"),
        };
        print_row(&format!("{} {what}", role.name()), h);
    }
    println!();
}

/// Replays `run`'s observations into a fresh player of `policy`, passing
/// each decision's time to `time`.
fn replay_policy(run: &Run, view: TerrainView<'_>, seat: Seat, mut time: impl FnMut(Duration)) {
    let net = Network::load(&run.fis).expect("shipped systems load");
    let mut cfg = run.cfg.clone();
    if seat.first_spec {
        first_specification(&mut cfg.decision);
    }
    let mut p = Player::new(seat.policy, cfg, net);
    for obs in &run.obs {
        let w = Window::new(view, obs.position);
        let t = Instant::now();
        black_box(p.decide(black_box(obs), &w));
        time(t.elapsed());
    }
}

/// A policy, and for the fuzzy one whether it runs as the first
/// specification (no route, no avoidance, shared separation weights): the
/// figure a route's cost is measured against in the same run.
#[derive(Clone, Copy)]
struct Seat {
    policy: Policy,
    first_spec: bool,
}

/// The `[decision]` settings of peg's first specification
/// (docs/model.md, "Departures").
fn first_specification(d: &mut DecisionSettings) {
    d.route = Route::Straight;
    d.avoid = Avoid::None;
    d.separation = SeparationWeights::Share;
}

/// Decision times of every policy on the recorded observations: the
/// fastest of `reps` replays of each decision, per role.
fn policies(games: &[Game], reps: usize) {
    println!("policies on the same observations (fastest of {reps} replays of each decision):");
    println!(
        "{:<18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "policy role", "decisions", "p50 µs", "p90 µs", "p99 µs", "max µs", "p99/p50"
    );
    let first = Seat {
        policy: Policy::Fuzzy,
        first_spec: true,
    };
    let seats = Policy::ALL.map(|policy| Seat {
        policy,
        first_spec: false,
    });
    for seat in std::iter::once(first).chain(seats) {
        let name = if seat.first_spec {
            "first-spec"
        } else {
            seat.policy.name()
        };
        for role in ROLES {
            let mut h = histogram();
            for g in games {
                let view = g.terrain.view();
                for run in g.runs.iter().filter(|r| r.cfg.role == role) {
                    replay_policy(run, view, seat, |_| {});
                    let mut best = vec![u64::MAX; run.obs.len()];
                    for _ in 0..reps {
                        let mut i = 0;
                        replay_policy(run, view, seat, |took| {
                            let ns = u64::try_from(took.as_nanos()).unwrap_or(u64::MAX).max(1);
                            best[i] = best[i].min(ns);
                            i += 1;
                        });
                    }
                    for ns in best {
                        h.saturating_record(ns);
                    }
                }
            }
            print_row(&format!("{name} {}", role.name()), &h);
        }
    }
    println!();
}

/// Mean time of `f` over `n` calls, in ns (the fastest of 5 rounds).
fn per_call(n: u32, mut f: impl FnMut(u32)) -> f64 {
    (0..5)
        .map(|_| {
            let t = Instant::now();
            for i in 0..n {
                f(i);
            }
            t.elapsed().as_nanos() as f64 / f64::from(n)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Where the fuzzy agent's decisions spend their time, per role: each
/// run replayed `reps` times with the agent's phase clock on
/// (`peg_agent::phases`), the mean per decision of each phase and its
/// share. The clock's own laps (some 15 `Instant::now` a decision) are in
/// the figures; the tables above are timed with it off.
fn phases(games: &[Game], reps: usize) {
    println!("phases of a fuzzy decision (mean per decision over {reps} replays, clock on):");
    print!("{:<9}", "role");
    for p in Phase::ALL {
        print!("{:>9}", p.name());
    }
    println!("{:>9}", "sum µs");
    for role in ROLES {
        let (mut sum, mut decisions) = ([0u64; Phase::ALL.len()], 0u64);
        for g in games {
            let view = g.terrain.view();
            for run in g.runs.iter().filter(|r| r.cfg.role == role) {
                for _ in 0..reps {
                    let net = Network::load(&run.fis).expect("shipped systems load");
                    let mut agent = Agent::new(run.cfg.clone(), net);
                    agent.set_phase_timing(true);
                    for obs in &run.obs {
                        black_box(agent.decide(obs, &Window::new(view, obs.position)));
                    }
                    for (s, t) in sum.iter_mut().zip(agent.phase_times()) {
                        *s += t;
                    }
                    decisions += run.obs.len() as u64;
                }
            }
        }
        if decisions == 0 {
            continue;
        }
        let per = |ns: u64| ns as f64 / decisions as f64 / 1000.0;
        print!("{:<9}", role.name());
        for ns in sum {
            print!("{:>9.2}", per(ns));
        }
        println!("{:>9.2}", per(sum.iter().sum()));
    }
    println!();
}

/// What the parts of a decision cost, to see where a fuzzy decision's
/// time goes (per obstacle and pass: up to three systems and the maps).
fn parts(games: &[Game]) {
    let g = &games[0];
    let view = g.terrain.view();
    let net = Network::load(&FisSettings::default()).expect("shipped systems load");
    let obs = g.runs[0].obs[g.runs[0].obs.len() / 2];
    let w = Window::new(view, obs.position);
    let mut heights = [0f32; maps::CELLS];
    for (i, c) in w.cells(PERCEPT_RADIUS).enumerate() {
        heights[i] = w.height(c);
    }
    let mut rows: Vec<(String, f64)> = Vec::new();
    let mut m = [0.0; maps::CELLS];
    rows.push((
        "maps::add_direction".into(),
        per_call(20_000, |i| {
            maps::add_direction(black_box(&mut m), f64::from(i % 360) - 179.0)
        }),
    ));
    rows.push((
        "maps::add_climb".into(),
        per_call(20_000, |i| {
            maps::add_climb(black_box(&mut m), &heights, 0.5, f64::from(i % 200) - 100.0)
        }),
    ));
    let circles = [((1, 2), 1), ((-2, 0), 2), ((3, -3), 3)];
    rows.push((
        "maps::separation (3 circles)".into(),
        per_call(20_000, |_| {
            black_box(maps::separation(black_box(&circles), false));
        }),
    ));
    rows.push((
        "Metazone::observe".into(),
        per_call(20_000, |_| {
            black_box(Metazone::observe(black_box(&w), 8));
        }),
    ));
    rows.push((
        "Percept::observe".into(),
        per_call(20_000, |_| {
            black_box(Percept::observe(black_box(&w)));
        }),
    ));
    let inputs: [&[f64]; 5] = [
        &[5.0, 10.0, 5.0, 30.0],
        &[5.0, 2.5, 5.0, 5.0],
        &[60.0, 2.5, 0.2, 30.0],
        &[60.0, 30.0, 5.0],
        &[60.0],
    ];
    for (n, x) in (1..=5).zip(inputs) {
        let mut y = [0.0; 3];
        let out = net.system(n).fis().outputs.len();
        rows.push((
            format!("FIS{n} evaluate"),
            per_call(20_000, |_| {
                black_box(net.system(n).evaluate(black_box(x), &mut y[..out]));
            }),
        ));
    }
    println!("parts of a decision (mean of 20000 calls, fastest of 5 rounds):");
    for (name, ns) in rows {
        println!("  {name:<30} {:>8.2} µs", ns / 1000.0);
    }
    println!();
}

/// The runs of one role, decision after decision, for criterion: the
/// fuzzy agent in group `decision`, the other policies in group `policy`.
fn bench_role(c: &mut Criterion, games: &[Game], role: AgentRole, policy: Policy) {
    let runs: Vec<(&Run, TerrainView<'_>)> = games
        .iter()
        .flat_map(|g| g.runs.iter().map(move |r| (r, g.terrain.view())))
        .filter(|(r, _)| r.cfg.role == role && !r.obs.is_empty())
        .collect();
    if runs.is_empty() {
        return;
    }
    let (group, name) = match policy {
        Policy::Fuzzy => ("decision", role.name().to_string()),
        p => ("policy", format!("{}-{}", p.name(), role.name())),
    };
    let mut g = c.benchmark_group(group);
    g.sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut left = iters;
            let mut k = 0;
            while left > 0 {
                let (run, view) = runs[k % runs.len()];
                k += 1;
                let net = Network::load(&run.fis).expect("shipped systems load");
                let mut agent = Player::new(policy, run.cfg.clone(), net);
                for obs in run.obs.iter().take(left as usize) {
                    let w = Window::new(view, obs.position);
                    let t = Instant::now();
                    black_box(agent.decide(black_box(obs), &w));
                    total += t.elapsed();
                    left -= 1;
                }
            }
            total
        })
    });
    g.finish();
}

fn main() {
    // `cargo test --benches` / `--test`: one short game of each mode, once.
    let quick = std::env::args().any(|a| a == "--test");
    let reps = if quick {
        1
    } else {
        std::env::var("PEG_BENCH_REPS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(5)
    };
    let started = Instant::now();
    let games = games(quick);
    eprintln!("recorded {} games in {:?}", games.len(), started.elapsed());
    table(&games, reps);
    policies(&games, reps);
    phases(&games, reps);
    parts(&games);
    if std::env::var_os("PEG_BENCH_TABLE_ONLY").is_some() {
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    for policy in Policy::ALL {
        for role in ROLES {
            bench_role(&mut c, &games, role, policy);
        }
    }
    c.final_summary();
}
