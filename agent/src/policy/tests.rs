//! Unit tests of the policies: the greedy step, D* Lite and the fuzzy
//! agent's route against a plain Dijkstra search, D* Lite around a wall that stops the greedy step, and
//! restarts of a `dstar` agent from its `AgentState`.

use super::dstar::{DIAGONAL_COST, GO_COST, PENALTY, Planner, SEPARATION, SLOW_GO_COST};
use super::*;
use crate::observation::{Intel, StepKind};
use crate::route::{Penalty, RouteFinder};
use crate::window::Window;
use peg_world::rng::{Purpose, Role, Stream};
use peg_world::scenario::{AgentSpec, Agents, FisSettings};
use peg_world::scenario::{DstarCosts, RouteScaling};
use peg_world::{Cell, Mode, Move, Terrain, build_terrain};
use std::sync::OnceLock;

fn network() -> Network {
    Network::load(&FisSettings::default()).expect("shipped systems")
}

/// A scenario whose `role` plays with `policy` (rover: single mode).
fn scenario(role: AgentRole, policy: Policy) -> Scenario {
    let spec = AgentSpec {
        start: Some(Cell::new(1, 1)),
        destination: Some(Cell::new(2, 2)),
        policy,
        ..AgentSpec::default()
    };
    Scenario {
        mode: if role == AgentRole::Rover {
            Mode::Single
        } else {
            Mode::Pe
        },
        agents: Agents {
            rover: Some(spec),
            evader: Some(spec),
            pursuer: Some(AgentSpec {
                destination: None,
                ..spec
            }),
        },
        ..Scenario::default()
    }
}

fn player(role: AgentRole, policy: Policy) -> Player {
    player_with(role, policy, DstarCosts::Near)
}

/// [`player`] with the `dstar` policy's costs set to `costs`.
fn player_with(role: AgentRole, policy: Policy, costs: DstarCosts) -> Player {
    let mut s = scenario(role, policy);
    s.decision.dstar_costs = costs;
    assert_eq!(Player::scenario_policy(&s, role), Some(policy));
    let cfg = AgentConfig::from_scenario(&s, role).expect("the role plays");
    Player::new(policy, cfg, network())
}

/// The players the restart tests run: every policy, and `dstar` over the
/// fuzzy agent's route costs too.
const PLAYERS: [(Policy, DstarCosts); 4] = [
    (Policy::Dstar, DstarCosts::Near),
    (Policy::Dstar, DstarCosts::Route),
    (Policy::Greedy, DstarCosts::Near),
    (Policy::Fuzzy, DstarCosts::Near),
];

/// A `w x h` go terrain, heights 0.5, with the given no-go cells and
/// type-1 obstacles.
fn terrain(w: u32, h: u32, no_go: &[Cell], obstacles: &[Cell]) -> Terrain {
    let n = (w * h) as usize;
    let (mut regions, mut obst) = (vec![0u8; n], vec![0u8; n]);
    for c in no_go {
        regions[(c.y as u32 * w + c.x as u32) as usize] = 8;
    }
    for c in obstacles {
        obst[(c.y as u32 * w + c.x as u32) as usize] = 1;
    }
    Terrain::from_layers(w, h, vec![0.5; n], regions, obst).expect("valid layers")
}

fn rover_obs(tick: u32, pos: Cell, dest: Cell) -> Observation {
    Observation {
        tick,
        position: pos,
        destination: Some(dest),
        opponent: Intel::None,
    }
}

/// Walks a rover from `start` to `dest` for up to `max` decisions, moves
/// applied as the referee applies them; the cells visited, start first.
fn walk(p: &mut Player, t: &Terrain, start: Cell, dest: Cell, max: u32) -> Vec<Cell> {
    let mut pos = start;
    let mut path = vec![pos];
    for tick in 0..max {
        if pos == dest {
            break;
        }
        let d = p.decide(&rover_obs(tick, pos, dest), &Window::new(t.view(), pos));
        let Some(m) = d.step else { break };
        let next = pos.step(m);
        assert!(t.view().is_enterable(next), "{next} not enterable");
        pos = next;
        path.push(pos);
    }
    path
}

/// A penalty the clutter does not scale.
fn fixed(base: u32) -> Penalty {
    Penalty {
        base,
        scaling: RouteScaling::Fixed,
        exponent: 1,
    }
}

/// The fuzzy agent's default penalty curve.
fn default_penalty() -> Penalty {
    Penalty::of(&peg_world::scenario::DecisionSettings::default())
}

#[test]
fn greedy_steps_onto_the_nearest_enterable_neighbour() {
    let t = terrain(20, 20, &[], &[Cell::new(6, 6)]);
    let pos = Cell::new(5, 5);
    let decide = |dest: Cell| {
        let mut p = player(AgentRole::Rover, Policy::Greedy);
        p.decide(&rover_obs(0, pos, dest), &Window::new(t.view(), pos))
    };
    // NE is nearest to (15, 9) but holds the obstacle: E is next best.
    let d = decide(Cell::new(15, 9));
    assert_eq!((d.step, d.kind), (Some(Move::ALL[0]), StepKind::Greedy));
    assert!(!d.delay_high && d.temp_destination.is_none());
    // Due NE: the obstacle; E and N tie, E comes first in the move order.
    assert_eq!(decide(Cell::new(15, 15)).step, Some(Move::ALL[0]));
    // Due west: W.
    assert_eq!(decide(Cell::new(0, 5)).step, Some(Move::ALL[4]));
    assert_eq!(decide(Cell::new(0, 0)).step, Some(Move::ALL[5]));
}

#[test]
fn violations_are_counted_as_the_fuzzy_agent_counts_them() {
    // SPEC §6.6: greedy steps north next to the obstacle, inside its
    // separation radius (at least 1); dstar's plan pays for cells next to
    // known obstacles and steps around instead.
    let t = terrain(20, 20, &[], &[Cell::new(6, 7)]);
    let pos = Cell::new(5, 5);
    let decide = |policy, dest| {
        let mut p = player(AgentRole::Rover, policy);
        p.decide(&rover_obs(0, pos, dest), &Window::new(t.view(), pos))
    };
    let d = decide(Policy::Greedy, Cell::new(5, 15));
    assert_eq!(d.step, Some(Move::ALL[2]), "north");
    assert!(d.violations >= 1, "(5, 6) is next to (6, 7): {d:?}");
    let d = decide(Policy::Dstar, Cell::new(5, 15));
    assert_eq!((d.step, d.kind), (Some(Move::ALL[3]), StepKind::Planned));
    assert_eq!(d.violations, 0);
    let d = decide(Policy::Greedy, Cell::new(0, 5));
    assert_eq!(
        (d.step, d.violations),
        (Some(Move::ALL[4]), 0),
        "west, away"
    );
}

#[test]
fn greedy_evader_flees_a_sensed_pursuer_and_heads_home_otherwise() {
    let t = terrain(30, 30, &[], &[]);
    let pos = Cell::new(10, 10);
    let mut p = player(AgentRole::Evader, Policy::Greedy);
    let obs = |opponent| Observation {
        tick: 0,
        position: pos,
        destination: Some(Cell::new(25, 10)),
        opponent,
    };
    let w = Window::new(t.view(), pos);
    // The pursuer 2 east: NW and SW are farthest, NW first.
    let d = p.decide(&obs(Intel::Sensed(Cell::new(12, 10))), &w);
    assert_eq!(d.step, Some(Move::ALL[3]));
    let d = p.decide(&obs(Intel::Octant { octant: 0, age: 1 }), &w);
    assert_eq!(d.step, Some(Move::ALL[0]), "towards the destination");
}

#[test]
fn walled_in_players_answer_without_a_move() {
    let mut no_go: Vec<Cell> = Vec::new();
    for y in 8..=12 {
        for x in 8..=12 {
            if (x, y) != (10, 10) {
                no_go.push(Cell::new(x, y));
            }
        }
    }
    let t = terrain(20, 20, &no_go, &[]);
    for policy in [Policy::Greedy, Policy::Dstar] {
        let mut p = player(AgentRole::Rover, policy);
        let pos = Cell::new(10, 10);
        let d = p.decide(
            &rover_obs(0, pos, Cell::new(18, 18)),
            &Window::new(t.view(), pos),
        );
        assert_eq!((d.step, d.violations), (None, 0), "{policy}");
    }
}

/// A no-go cup open to the west, between start (west) and destination (east).
fn cup() -> (Terrain, Cell, Cell) {
    let mut wall = Vec::new();
    for y in 5..=35 {
        wall.push(Cell::new(30, y));
    }
    for x in 18..30 {
        wall.push(Cell::new(x, 5));
        wall.push(Cell::new(x, 35));
    }
    (
        terrain(50, 40, &wall, &[]),
        Cell::new(10, 20),
        Cell::new(45, 20),
    )
}

#[test]
fn dstar_goes_around_a_wall_that_stops_the_greedy_step() {
    let (t, start, dest) = cup();
    let shortest = peg_world::reach::shortest_path_len(t.view(), start, dest).unwrap();
    let greedy = walk(
        &mut player(AgentRole::Rover, Policy::Greedy),
        &t,
        start,
        dest,
        400,
    );
    assert_ne!(greedy.last(), Some(&dest), "greedy is caught in the cup");
    let mut d = player(AgentRole::Rover, Policy::Dstar);
    let path = walk(&mut d, &t, start, dest, 400);
    assert_eq!(path.last(), Some(&dest), "dstar reaches the destination");
    let moves = path.len() as u32 - 1;
    // It walks into the cup until it sees the wall, then around it.
    assert!(moves < 2 * shortest, "{moves} moves, shortest {shortest}");
    println!("cup: dstar {moves} moves, shortest {shortest}");
    let Player::Dstar(inner) = &d else {
        unreachable!()
    };
    assert!(inner.planner().map.known_cells() > 300);
}

#[test]
fn dstar_plans_the_cheapest_path_of_its_known_map() {
    // One slow-go band across the way with a go gap: crossing the band
    // costs 20 per cell, the gap is a detour of a few go cells.
    let (w, h) = (30u32, 20u32);
    let n = (w * h) as usize;
    let mut regions = vec![0u8; n];
    for y in 0..h {
        for x in 14..=16 {
            if y != 3 {
                regions[(y * w + x) as usize] = 4;
            }
        }
    }
    let t = Terrain::from_layers(w, h, vec![0.5; n], regions, vec![0; n]).unwrap();
    let (start, dest) = (Cell::new(8, 6), Cell::new(22, 6));
    let path = walk(
        &mut player(AgentRole::Rover, Policy::Dstar),
        &t,
        start,
        dest,
        100,
    );
    assert_eq!(path.last(), Some(&dest));
    assert!(
        path.contains(&Cell::new(15, 3)),
        "through the gap: {path:?}"
    );
    // The cost model the docs name.
    assert_eq!(
        (GO_COST, SLOW_GO_COST, DIAGONAL_COST, PENALTY, SEPARATION),
        (10, 20, 1, 10, 1)
    );
}

/// Dijkstra over a known map's costs (`None`: impassable): from every
/// cell to `goal` (what D* Lite's cost-to-goal must equal), or with
/// `forward` from `goal` to every cell.
fn dijkstra(
    costs: &dyn Fn(Cell) -> Option<u32>,
    w: i32,
    h: i32,
    goal: Cell,
    forward: bool,
) -> Vec<u32> {
    let idx = |c: Cell| (c.y * w + c.x) as usize;
    let mut dist = vec![u32::MAX; (w * h) as usize];
    let mut heap = std::collections::BinaryHeap::new();
    dist[idx(goal)] = 0;
    heap.push(std::cmp::Reverse((0u32, goal.x, goal.y)));
    while let Some(std::cmp::Reverse((d, x, y))) = heap.pop() {
        let v = Cell::new(x, y);
        if d > dist[idx(v)] {
            continue;
        }
        let Some(enter_v) = costs(v) else { continue };
        for m in Move::ALL {
            let u = v.step(m);
            if u.x < 0 || u.y < 0 || u.x >= w || u.y >= h {
                continue;
            }
            let Some(enter_u) = costs(u) else { continue };
            // Backwards u -> v costs entering v; forwards v -> u entering u.
            let enter = if forward { enter_u } else { enter_v };
            let (dx, dy) = m.delta();
            let nd = d + enter + if dx != 0 && dy != 0 { DIAGONAL_COST } else { 0 };
            if nd < dist[idx(u)] {
                dist[idx(u)] = nd;
                heap.push(std::cmp::Reverse((nd, u.x, u.y)));
            }
        }
    }
    dist
}

#[test]
fn dstar_lite_moves_as_a_search_from_scratch_would() {
    // Random worlds revealed as the agent walks: at every decision the
    // incremental planner's move must be the best move of a Dijkstra
    // search over the same known map, ties to the first in move order.
    let mut fallback = 0;
    let mut waypoints = 0;
    let mut penalties = std::collections::BTreeSet::new();
    for seed in 0..12u64 {
        let mut rng = Stream::new(seed, Role::World, Purpose::Positions);
        let (w, h) = (36u32, 28u32);
        let n = (w * h) as usize;
        let mut regions = vec![0u8; n];
        let mut obst = vec![0u8; n];
        for i in 0..n {
            let r = rng.below(100);
            if r < 18 {
                regions[i] = 8;
            } else if r < 30 {
                regions[i] = 4;
            } else if r < 34 {
                obst[i] = 1 + (r % 2) as u8;
            }
        }
        let (start, dest) = (Cell::new(2, 2), Cell::new(33, 25));
        for c in [start, dest] {
            regions[(c.y as u32 * w + c.x as u32) as usize] = 0;
            obst[(c.y as u32 * w + c.x as u32) as usize] = 0;
        }
        let t = Terrain::from_layers(w, h, vec![0.5; n], regions, obst).unwrap();
        let v = t.view();
        let mut planner = Planner::default();
        let mut scaled_planner = Planner::with_costs([SEPARATION; 2], default_penalty());
        let mut route = RouteFinder::with_costs([SEPARATION; 2], fixed(PENALTY));
        // The fuzzy agent's default: a penalty that the coverage scales.
        let mut scaled = RouteFinder::with_costs([SEPARATION; 2], default_penalty());
        let mut pos = start;
        let mut known = vec![false; n];
        for step in 0..200 {
            // Some cells refused, as the loop limit refuses them: the
            // move must then be the best of the others.
            let refused = |c: Cell| seed % 2 == 1 && (c.x * 7 + c.y * 13 + step) % 5 == 0;
            if pos == dest {
                break;
            }
            let win = Window::new(v, pos);
            planner.look(&win, None);
            for c in win.cells(7) {
                if v.contains(c) {
                    known[(c.y as u32 * w + c.x as u32) as usize] = true;
                }
            }
            let got = planner.next(pos, dest, |c| win.is_enterable(c) && !refused(c));
            let known_at = |c: Cell| v.contains(c) && known[(c.y as u32 * w + c.x as u32) as usize];
            // Known obstacles whose radius covers cell c.
            let near = |c: Cell| -> u32 {
                let mut near = 0;
                for dy in -SEPARATION..=SEPARATION {
                    for dx in -SEPARATION..=SEPARATION {
                        let o = Cell::new(c.x + dx, c.y + dy);
                        if known_at(o) && v.obstacle(o).is_some() {
                            near += 1;
                        }
                    }
                }
                near
            };
            // The same cost model, from the known cells, at penalty p.
            let costs_at = |p: u32| {
                move |c: Cell| -> Option<u32> {
                    if known_at(c) && !v.is_enterable(c) {
                        return None;
                    }
                    // Unknown cells: go, but near known obstacles all the same.
                    let base = if known_at(c) && v.region(c) == peg_world::Region::SlowGo {
                        SLOW_GO_COST
                    } else {
                        GO_COST
                    };
                    Some(base + p * near(c))
                }
            };
            let costs = costs_at(PENALTY);
            let dist = dijkstra(&costs, w as i32, h as i32, dest, false);
            // The fuzzy agent's route over the same known map: its
            // waypoint lies on a least-cost path, 4 cells out or the goal.
            route.look(&win, None);
            waypoints += check_route(&mut route, &costs, (w, h), pos, dest, seed, &dist);
            // The scaled route counts the known enterable cells and those
            // inside a radius as a full scan does, and searches at the
            // penalty those counts give.
            let mut counts = (0, 0);
            for c in (0..h as i32).flat_map(|y| (0..w as i32).map(move |x| Cell::new(x, y))) {
                if known_at(c) && v.is_enterable(c) {
                    counts.0 += 1;
                    counts.1 += u32::from(near(c) > 0);
                }
            }
            scaled.look(&win, None);
            assert_eq!(scaled.map.coverage(), counts, "seed {seed} at {pos}");
            let p = default_penalty().at(counts);
            penalties.insert(p);
            let scaled_costs = costs_at(p);
            let scaled_dist = dijkstra(&scaled_costs, w as i32, h as i32, dest, false);
            check_route(
                &mut scaled,
                &scaled_costs,
                (w, h),
                pos,
                dest,
                seed,
                &scaled_dist,
            );
            let open = |c: Cell| win.is_enterable(c) && !refused(c);
            let want = least_cost_move(pos, &open, &costs, &dist, w);
            // D* Lite over the route's costs, its penalty scaled by the
            // coverage: a new search whenever the penalty changes.
            scaled_planner.look(&win, None);
            assert_eq!(
                scaled_planner.next(pos, dest, open),
                least_cost_move(pos, &open, &scaled_costs, &scaled_dist, w).map(|(_, m)| m),
                "seed {seed} at {pos}: D* Lite over the route's costs against Dijkstra"
            );
            assert_eq!(
                got,
                want.map(|(_, m)| m),
                "seed {seed} at {pos}: D* Lite against Dijkstra"
            );
            let here = dist[(pos.y as u32 * w + pos.x as u32) as usize];
            fallback += usize::from(want.is_some_and(|(c, _)| c != here));
            let Some(m) = got else { break };
            pos = pos.step(m);
        }
    }
    assert!(fallback > 0, "no decision without a least-cost neighbour");
    assert!(waypoints > 100, "{waypoints} waypoints checked");
    assert!(
        penalties.len() > 3 && penalties.contains(&default_penalty().base),
        "penalties searched at: {penalties:?}"
    );
}

/// The move from `pos` that `open` allows onto the neighbour of least
/// step cost plus cost-to-goal (`dist`, over `costs` on a grid `w` wide),
/// ties to the first in move order, and that sum.
fn least_cost_move(
    pos: Cell,
    open: &dyn Fn(Cell) -> bool,
    costs: &dyn Fn(Cell) -> Option<u32>,
    dist: &[u32],
    w: u32,
) -> Option<(u32, Move)> {
    let mut want: Option<(u32, Move)> = None;
    for m in Move::ALL {
        let c = pos.step(m);
        if !open(c) {
            continue;
        }
        let (dx, dy) = m.delta();
        let d = dist[(c.y as u32 * w + c.x as u32) as usize];
        if d == u32::MAX {
            continue;
        }
        let cost = costs(c).unwrap() + if dx != 0 && dy != 0 { DIAGONAL_COST } else { 0 } + d;
        if want.is_none_or(|(b, _)| cost < b) {
            want = Some((cost, m));
        }
    }
    want
}

/// The route's waypoint towards `dest` from `pos` lies on a least-cost path
/// of `costs` (whose cost-to-goal is `dist`), 4 cells out or the goal, and
/// its next cell is a neighbour on such a path; no waypoint only when no
/// path exists. Returns the waypoints checked (0 or 1).
fn check_route(
    route: &mut RouteFinder,
    costs: &dyn Fn(Cell) -> Option<u32>,
    (w, h): (u32, u32),
    pos: Cell,
    dest: Cell,
    seed: u64,
    dist: &[u32],
) -> usize {
    let at = |c: Cell| (c.y as u32 * w + c.x as u32) as usize;
    let Some(wp) = route.waypoint(pos, dest, 4) else {
        assert_eq!(dist[at(pos)], u32::MAX, "seed {seed} at {pos}: no waypoint");
        assert_eq!(route.next, None);
        return 0;
    };
    let from = dijkstra(costs, w as i32, h as i32, pos, true);
    let on_path = |c: Cell| from[at(c)].saturating_add(dist[at(c)]) == dist[at(pos)];
    assert!(
        on_path(wp),
        "seed {seed} at {pos}: waypoint {wp} off every least-cost path"
    );
    assert!(wp == dest || pos.chebyshev(wp) == 4, "{pos} -> {wp}");
    let next = route.next.expect("a next cell with a waypoint");
    assert_eq!(
        pos.chebyshev(next),
        1,
        "seed {seed}: next {next} from {pos}"
    );
    assert!(
        on_path(next),
        "seed {seed} at {pos}: next {next} off every least-cost path"
    );
    1
}

/// One rover game's decisions with `policy` on the default terrain of
/// `seed`, restored from its state at decision `k` when `k` is given
/// (through the bytes a supervisor keeps), into a fresh player.
fn game(
    (policy, costs): (Policy, DstarCosts),
    t: &Terrain,
    restore_at: Option<usize>,
) -> Vec<crate::Decision> {
    let (start, dest) = (Cell::new(30, 29), Cell::new(260, 290));
    let mut p = player_with(AgentRole::Rover, policy, costs);
    let mut pos = start;
    let mut out = Vec::new();
    for tick in 0..600u32 {
        if pos == dest {
            break;
        }
        if restore_at == Some(tick as usize) {
            let bytes = p.state().encode("id", "rover").unwrap();
            let (st, _) = AgentState::decode(&bytes, "rover", None).unwrap();
            assert_eq!(st, p.state());
            p = player_with(AgentRole::Rover, policy, costs);
            p.restore(st);
        }
        let d = p.decide(&rover_obs(tick, pos, dest), &Window::new(t.view(), pos));
        out.push(d);
        let Some(m) = d.step else { break };
        pos = pos.step(m);
    }
    out
}

fn default_terrain() -> &'static Terrain {
    static T: OnceLock<Terrain> = OnceLock::new();
    T.get_or_init(|| {
        let s = Scenario {
            mode: Mode::Single,
            ..Scenario::default()
        };
        build_terrain(&s, "default").expect("default terrain")
    })
}

#[test]
fn restored_players_decide_as_the_uninterrupted_ones() {
    let t = default_terrain();
    // The fuzzy agent's route (`decision.route = "memory"`) rebuilds its
    // known map from the restored memory, as the dstar policy does.
    // Over the route's costs D* Lite keeps out of the radii it knows
    // (the own count, whose sampled radii differ from the reference ones).
    let violations = |p| game(p, t, None).iter().map(|d| d.violations).sum::<u32>();
    let (near, route) = (violations(PLAYERS[0]), violations(PLAYERS[1]));
    assert!(route < near / 2, "violations: near {near}, route {route}");
    for (policy, costs) in PLAYERS {
        let whole = game((policy, costs), t, None);
        assert!(whole.len() > 250, "{policy}: {} decisions", whole.len());
        if policy == Policy::Dstar {
            assert!(
                whole
                    .iter()
                    .any(|d| d.violations > 0 || d.kind == StepKind::Planned)
            );
        }
        for k in [1, 37, 180] {
            let restored = game((policy, costs), t, Some(k));
            assert_eq!(
                whole, restored,
                "{policy} ({costs:?}) restored at decision {k}"
            );
        }
    }
}

#[test]
fn dstar_replanning_equals_planning_from_scratch_at_every_decision() {
    // A pursuer (a new goal every decision) and an evader (one goal,
    // incremental replanning, fleeing when it senses the pursuer): a
    // shadow player restored from the other's state before each decision
    // plans from scratch, and must answer the same.
    let t = default_terrain();
    let roles = [AgentRole::Evader, AgentRole::Pursuer];
    for (role, costs) in roles
        .into_iter()
        .flat_map(|r| [(r, DstarCosts::Near), (r, DstarCosts::Route)])
    {
        let mut p = player_with(role, Policy::Dstar, costs);
        let mut shadow = player_with(role, Policy::Dstar, costs);
        let mut pos = Cell::new(30, 29);
        let other = Cell::new(60, 70);
        for tick in 0..150u32 {
            let opponent = if pos.chebyshev(other) <= 7 {
                Intel::Sensed(other)
            } else {
                Intel::Octant {
                    octant: crate::perception::octant_of(pos, other),
                    age: tick % 5,
                }
            };
            let obs = Observation {
                tick,
                position: pos,
                destination: (role == AgentRole::Evader).then_some(Cell::new(260, 290)),
                opponent,
            };
            let w = Window::new(t.view(), pos);
            shadow.restore(p.state());
            let d = p.decide(&obs, &w);
            assert_eq!(
                d,
                shadow.decide(&obs, &w),
                "{role:?} ({costs:?}) decision {tick}"
            );
            assert_eq!(p.delta(), shadow.delta());
            let Some(m) = d.step else { break };
            pos = pos.step(m);
        }
    }
}

#[test]
fn other_policies_keep_the_learner_they_are_given() {
    let mut s = scenario(AgentRole::Rover, Policy::Greedy);
    s.mode = Mode::SingleLearn;
    let cfg = AgentConfig::from_scenario(&s, AgentRole::Rover).unwrap();
    let fresh = cfg.new_learner().unwrap();
    let t = terrain(30, 30, &[], &[Cell::new(12, 12), Cell::new(14, 11)]);
    for policy in [Policy::Greedy, Policy::Dstar] {
        let mut p = Player::new(policy, cfg.clone(), network());
        assert_eq!(p.learner(), Some(&fresh), "the fuzzy agent's new values");
        walk(&mut p, &t, Cell::new(5, 5), Cell::new(25, 20), 40);
        p.finish(Cell::new(25, 20), &Window::new(t.view(), Cell::new(25, 20)));
        assert_eq!(p.learner(), Some(&fresh), "{policy}: unchanged");
        assert!(p.delta().update.is_none() && p.delta().pending.is_none());
        assert_eq!(p.policy(), policy);
        assert!(p.fuzzy().is_none());
    }
}

#[test]
fn a_greedy_or_dstar_player_takes_over_from_a_fuzzy_agent() {
    // `peg ctl replace`: the state of a learning fuzzy agent, pending
    // step included, restored into the other policies.
    let mut s = scenario(AgentRole::Rover, Policy::Fuzzy);
    s.mode = Mode::SingleLearn;
    let cfg = AgentConfig::from_scenario(&s, AgentRole::Rover).unwrap();
    let t = default_terrain();
    let (start, dest) = (Cell::new(30, 29), Cell::new(260, 290));
    let mut fuzzy = Player::new(Policy::Fuzzy, cfg.clone(), network());
    let path = walk(&mut fuzzy, t, start, dest, 60);
    let st = fuzzy.state();
    assert!(st.pending.is_some());
    let learned = st.learner.clone().unwrap();
    for policy in [Policy::Greedy, Policy::Dstar] {
        let mut p = Player::new(policy, cfg.clone(), network());
        p.restore(st.clone());
        let here = *path.last().unwrap();
        let rest = walk(&mut p, t, here, dest, 400);
        assert_eq!(rest.last(), Some(&dest), "{policy} takes it home");
        p.finish(dest, &Window::new(t.view(), dest));
        assert_eq!(
            p.learner(),
            Some(&learned),
            "{policy}: the values it took over"
        );
        assert_eq!(p.state().pending, None);
        assert_eq!(
            p.memory().trail.first(),
            Some(&start),
            "{policy}: the fuzzy agent's path"
        );
    }
}

#[test]
fn the_route_waypoint_follows_a_least_cost_path_out_of_the_percept_zone() {
    // A 40 x 20 open grid with a no-go wall at x = 10 from y = 0 to 15: the
    // waypoint towards (30, 2) from (4, 2) lies 4 cells away (the 9 x 9's
    // edge), up the wall's west side, and the route leads around it.
    let (w, h) = (40u32, 20u32);
    let n = (w * h) as usize;
    let mut regions = vec![0u8; n];
    for y in 0..=15 {
        regions[(y * w + 10) as usize] = 8;
    }
    let t = Terrain::from_layers(w, h, vec![0.5; n], regions, vec![0; n]).unwrap();
    let mut planner = Planner::default();
    let mut route = RouteFinder::with_costs([SEPARATION; 2], fixed(PENALTY));
    let mut pos = Cell::new(4, 2);
    let goal = Cell::new(30, 2);
    let mut steps = 0;
    while pos != goal && steps < 200 {
        let win = Window::new(t.view(), pos);
        planner.look(&win, None);
        route.look(&win, None);
        let wp = route.waypoint(pos, goal, 4).expect("a path");
        assert!(
            pos.chebyshev(wp) == 4 || wp == goal,
            "waypoint {wp} from {pos}"
        );
        assert!(t.view().region(wp) != peg_world::Region::NoGo);
        // Step one cell toward the waypoint along the path.
        let m = planner.next(pos, goal, |_| true).expect("a move");
        pos = pos.step(m);
        steps += 1;
    }
    assert_eq!(pos, goal);
    // Around the wall's end (y = 16): 14 moves up to (10, 16), 20 down to
    // the goal (diagonals cost one move), 34 in all on the shortest path;
    // the wall is discovered on the way, so allow a little more.
    assert!((34..=44).contains(&steps), "{steps} moves");
    assert_eq!(
        route.waypoint(goal, goal, 4),
        None,
        "no waypoint on the goal itself"
    );
    // A goal on known no-go ground (the wall, seen from (8, 5)) has no
    // path: no waypoint, at once rather than after the search's budget.
    let win = Window::new(t.view(), Cell::new(8, 5));
    route.look(&win, None);
    assert_eq!(route.waypoint(Cell::new(8, 5), Cell::new(10, 5), 4), None);
    assert_eq!(route.expanded, 0, "searched for a path onto no-go ground");
    assert!(
        route
            .waypoint(Cell::new(8, 5), Cell::new(12, 5), 4)
            .is_some()
    );
    assert!(route.expanded > 0);
}

#[test]
fn the_route_penalty_falls_only_past_sparse_coverage() {
    let curve = |scaling, exponent| Penalty {
        base: 160,
        scaling,
        exponent,
    };
    let p = |exponent, enterable, covered| {
        curve(RouteScaling::Coverage, exponent).at((enterable, covered))
    };
    assert_eq!(p(2, 0, 0), 160, "nothing known yet");
    assert_eq!(p(2, 100, 30), 160, "sparse: the full penalty");
    assert_eq!(p(4, 100, 30), 160, "sparse: the full penalty");
    assert_eq!(p(2, 100, 0), 160, "never above the full penalty");
    // A quarter uncovered: (0.25 / 0.7)^k of the penalty.
    assert_eq!(p(2, 100, 75), 20);
    assert_eq!(p(4, 100, 75), 3);
    assert_eq!(p(2, 100, 100), 0, "all covered: no detour pays");
    assert_eq!(curve(RouteScaling::Fixed, 4).at((100, 75)), 160);
}
