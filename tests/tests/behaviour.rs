//! The agent's behaviour over many seeds, played by the real referee in process. Heavier than the unit
//! tests; each test prints the figures it measured (`--nocapture`).

use peg_supervisor::{GameOptions, Observer, Outcome, play};
use peg_world::rng::{Purpose, Role, Stream};
use peg_world::scenario::{AgentRole, AgentSpec, Agents, Approach, DecisionSettings, Route};
use peg_world::{Cell, Level, Mode, Scenario, Terrain, build_terrain, reach};

fn single(start: Cell, destination: Cell) -> Scenario {
    Scenario {
        mode: Mode::Single,
        agents: Agents {
            rover: Some(AgentSpec {
                start: Some(start),
                destination: Some(destination),
                ..AgentSpec::default()
            }),
            ..Agents::default()
        },
        ..Scenario::default()
    }
}

#[test]
fn rover_reaches_random_destinations_on_short_paths() {
    let terrain = build_terrain(
        &Scenario {
            mode: Mode::Single,
            ..Scenario::default()
        },
        "default",
    )
    .unwrap();
    let v = terrain.view();
    let mut rng = Stream::new(2026, Role::World, Purpose::Positions);
    let (mut games, mut reached, mut ratios) = (0, 0, Vec::new());
    while games < 100 {
        let a = Cell::new(rng.below(300) as i32, rng.below(300) as i32);
        let b = Cell::new(rng.below(300) as i32, rng.below(300) as i32);
        if a.chebyshev(b) < 30 {
            continue;
        }
        let Some(shortest) = reach::shortest_path_len(v, a, b) else {
            continue;
        };
        games += 1;
        let s = Scenario {
            seed: games as u64,
            ..single(a, b)
        };
        let r = play(&s, &terrain, "pair", &GameOptions::default(), &mut ())
            .unwrap()
            .result;
        let rover = r.agents.get(AgentRole::Rover).unwrap();
        assert_eq!(
            rover.rejected_moves, 0,
            "{a} -> {b}: the agent proposed a cell it may not enter"
        );
        if r.outcome == Outcome::Reached {
            reached += 1;
            ratios.push(f64::from(rover.path_length) / f64::from(shortest));
        }
    }
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    println!("rover: reached {reached}/100, mean path {mean:.3} x the shortest");
    assert!(reached >= 95, "reached {reached}/100");
    assert!(mean <= 1.6, "mean path {mean:.3} x the shortest");
}

/// 60 x 40 flat go ground with a no-go pocket open to the west, between
/// the rover's start (west) and destination (east): the thesis's wetting
/// case in miniature.
fn pocket() -> Terrain {
    let (w, h) = (60u32, 40u32);
    let mut regions = vec![0u8; (w * h) as usize];
    let mut wall = |x: u32, y: u32| regions[(y * w + x) as usize] = 8;
    for y in 8..=32 {
        wall(40, y);
        wall(41, y);
    }
    for x in 22..=41 {
        wall(x, 8);
        wall(x, 32);
    }
    let n = (w * h) as usize;
    Terrain::from_layers(w, h, vec![0.5; n], regions, vec![0; n]).unwrap()
}

#[test]
fn handling_wetting_shortens_paths_out_of_a_pocket() {
    let t = pocket();
    let (mut with, mut without) = (0u32, 0u32);
    for seed in 1..=5 {
        let mut s = single(Cell::new(4, 20), Cell::new(55, 20));
        s.terrain.width = 60;
        s.terrain.height = 40;
        s.seed = seed;
        // The thesis's mechanism alone: aiming straight at the destination,
        // as the first specification did (the route would walk around).
        s.decision.route = Route::Straight;
        s.decision.wetting = true;
        let a = play(&s, &t, "pocket", &GameOptions::default(), &mut ())
            .unwrap()
            .result;
        s.decision.wetting = false;
        let b = play(&s, &t, "pocket", &GameOptions::default(), &mut ())
            .unwrap()
            .result;
        assert_eq!(
            a.outcome,
            Outcome::Reached,
            "seed {seed} with wetting: {:?}",
            a.outcome
        );
        with += a.agents.get(AgentRole::Rover).unwrap().path_length;
        without += b.agents.get(AgentRole::Rover).unwrap().path_length;
    }
    println!(
        "pocket: mean path {} with wetting handled, {} without",
        with / 5,
        without / 5
    );
    assert!(with < without, "wetting handled {with} vs not {without}");
}

/// The route over the agent's memory (`decision.route = "memory"`, the
/// default) leaves the pocket on a path far shorter than the thesis's
/// straight aim with wetting handled, and never needs wetting.
#[test]
fn the_route_leaves_a_pocket_sooner_than_wetting() {
    let t = pocket();
    for seed in 1..=3 {
        let mut s = single(Cell::new(4, 20), Cell::new(55, 20));
        s.terrain.width = 60;
        s.terrain.height = 40;
        s.seed = seed;
        let routed = play(&s, &t, "pocket", &GameOptions::default(), &mut ())
            .unwrap()
            .result;
        s.decision.route = Route::Straight;
        let straight = play(&s, &t, "pocket", &GameOptions::default(), &mut ())
            .unwrap()
            .result;
        assert_eq!(routed.outcome, Outcome::Reached, "seed {seed}");
        let (r, w) = (
            routed.agents.get(AgentRole::Rover).unwrap().path_length,
            straight.agents.get(AgentRole::Rover).unwrap().path_length,
        );
        println!("pocket seed {seed}: route {r} moves, straight with wetting {w}");
        // The shortest path around the pocket is about 75 moves; the
        // route walks in until it sees the far wall (129 moves measured).
        assert!(r < w && r <= 160, "route {r} vs straight {w}");
    }
}

/// Records the pursuer-evader distance every tick.
#[derive(Default)]
struct Distances(Vec<f64>);

impl Observer for Distances {
    fn after_tick(
        &mut self,
        tick: &peg_supervisor::referee::Tick,
        _: &mut peg_supervisor::InProcess<'_>,
    ) {
        if let (Some(e), Some(p)) = (
            tick.agent(AgentRole::Evader),
            tick.agent(AgentRole::Pursuer),
        ) {
            self.0.push(e.position.distance(p.position));
        }
    }
}

#[test]
fn the_pursuer_closes_in_over_a_game() {
    let (mut shrank, mut games, mut total_change) = (0, 0, 0.0);
    for seed in 1..=10 {
        let s = Scenario {
            seed,
            ..Scenario::default()
        };
        let t = build_terrain(&s, "default").unwrap();
        let mut d = Distances::default();
        play(&s, &t, "default", &GameOptions::default(), &mut d).unwrap();
        let start = s
            .agents
            .evader
            .unwrap()
            .start
            .unwrap()
            .distance(s.agents.pursuer.unwrap().start.unwrap());
        let mean = d.0.iter().sum::<f64>() / d.0.len() as f64;
        games += 1;
        shrank += usize::from(mean < start);
        total_change += mean - start;
    }
    println!(
        "pursuit: mean distance below the starting distance in {shrank}/{games} games, by {:.1} cells on average",
        -total_change / games as f64
    );
    assert!(
        total_change < 0.0 && shrank * 2 > games,
        "{shrank}/{games}, change {total_change}"
    );
}

#[test]
fn evader_camouflage_changes_its_path() {
    let mut differ = 0;
    for seed in 1..=3 {
        let mut s = Scenario {
            seed,
            ..Scenario::preset("sim9").unwrap()
        };
        let t = build_terrain(&s, "sim9").unwrap();
        let low = play(&s, &t, "sim9", &GameOptions::default(), &mut ())
            .unwrap()
            .result;
        s.agents.evader.as_mut().unwrap().camouflage = Level::High;
        let high = play(&s, &t, "sim9", &GameOptions::default(), &mut ())
            .unwrap()
            .result;
        differ += usize::from(low.trajectory_hash != high.trajectory_hash);
    }
    assert_eq!(
        differ, 3,
        "camouflage changed the game in {differ} of 3 seeds"
    );
}

/// `decision.approach` (docs/model.md, "Route penalty and approach"): on
/// default-scenario seed 7 (a tuning seed) the agent that drops nothing
/// near its destination steps into radii there, where the safest path has
/// none; the default agent, which keeps dropping them unless the
/// destination lies inside one, reaches it without.
#[test]
fn near_a_clear_destination_the_agent_keeps_out_of_radii() {
    let play_with = |approach| {
        let s = Scenario {
            mode: Mode::Single,
            seed: 7,
            decision: DecisionSettings {
                approach,
                ..DecisionSettings::default()
            },
            ..Scenario::default()
        };
        let terrain = build_terrain(&s, "default").unwrap();
        let r = play(&s, &terrain, "approach", &GameOptions::default(), &mut ())
            .unwrap()
            .result;
        assert_eq!(r.outcome, Outcome::Reached, "{approach:?}");
        r.agents.get(AgentRole::Rover).unwrap().reference_violations
    };
    let open = play_with(Approach::Open);
    let radius = play_with(Approach::Radius);
    println!("approach open: {open:?}, radius: {radius:?}");
    assert!(open.chosen >= 1, "open: {open:?}");
    assert_eq!(radius.total, 0, "radius: {radius:?}");
}
