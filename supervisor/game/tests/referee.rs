//! The referee's rules (`SPEC §8`, `§6.6`) with scripted players on small
//! hand-made terrains.

use peg_agent::{Intel, Observation, StepKind};
use peg_game::referee::{
    Action, HASH_PREFIX, PlayerFault, Players, Proposal, Referee, ReferenceCount, ReferenceTally,
    Rejection, obstacles_near, reference_count, validate,
};
use peg_game::{GameOptions, Outcome};
use peg_world::scenario::{AgentRole, GameAgent, Intel as IntelPeriods, Mode};
use peg_world::{Cell, Level, Move, Terrain};
use sha2::{Digest, Sha256};

/// A `w x h` flat go terrain; `slow` cells slow-go, `blocked` cells type-1 obstacles.
fn terrain(w: u32, h: u32, slow: &[Cell], blocked: &[Cell]) -> Terrain {
    let n = (w * h) as usize;
    let mut regions = vec![0u8; n];
    let mut obstacles = vec![0u8; n];
    for c in slow {
        regions[(c.y as u32 * w + c.x as u32) as usize] = 4;
    }
    for c in blocked {
        obstacles[(c.y as u32 * w + c.x as u32) as usize] = 1;
    }
    Terrain::from_layers(w, h, vec![0.5; n], regions, obstacles).unwrap()
}

fn agent(role: AgentRole, start: Cell, destination: Option<Cell>) -> GameAgent {
    GameAgent {
        role,
        armour: Level::High,
        camouflage: Level::High,
        start,
        destination,
        policy: Default::default(),
    }
}

/// Players that follow a script: a function of role and observation.
struct Script<F> {
    f: F,
    seen: Vec<(AgentRole, Observation)>,
}

impl<F: FnMut(AgentRole, &Observation) -> Option<Cell>> Players for Script<F> {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        self.seen.push((role, *obs));
        Ok(Proposal {
            target: (self.f)(role, obs),
            kind: StepKind::Greedy,
            violations: 0,
            delay_high: false,
        })
    }
}

fn script<F: FnMut(AgentRole, &Observation) -> Option<Cell>>(f: F) -> Script<F> {
    Script {
        f,
        seen: Vec::new(),
    }
}

const PERIODS: IntelPeriods = IntelPeriods {
    evader_period: 5,
    pursuer_period: 10,
};

#[test]
fn validation_takes_one_moore_step_onto_enterable_cells_only() {
    let t = terrain(10, 10, &[], &[Cell::new(5, 6)]);
    let v = t.view();
    let at = Cell::new(5, 5);
    assert_eq!(validate(v, at, Cell::new(6, 6)), Ok(Move::NE));
    assert_eq!(validate(v, at, at), Err(Rejection::NotAdjacent));
    assert_eq!(
        validate(v, at, Cell::new(7, 5)),
        Err(Rejection::NotAdjacent)
    );
    assert_eq!(
        validate(v, at, Cell::new(5, 6)),
        Err(Rejection::NotEnterable)
    );
    let corner = Cell::new(0, 0);
    assert_eq!(
        validate(v, corner, Cell::new(-1, 0)),
        Err(Rejection::NotEnterable)
    );
    assert_eq!(
        validate(v, at, Cell::new(i32::MAX, i32::MIN)),
        Err(Rejection::NotAdjacent)
    );
}

#[test]
fn rejected_moves_are_counted_and_the_agent_stays() {
    let t = terrain(10, 10, &[], &[Cell::new(3, 4)]);
    let rover = agent(AgentRole::Rover, Cell::new(2, 3), Some(Cell::new(9, 9)));
    let mut r = Referee::with_agents(Mode::Single, 100, PERIODS, &[rover], t.view());
    let garbage = [Cell::new(3, 4), Cell::new(4, 3), Cell::new(2, 3)];
    let mut i = 0;
    let mut p = script(|_, _| {
        i += 1;
        Some(garbage[(i - 1) % 3])
    });
    for _ in 0..3 {
        let tick = r.step(&mut p).unwrap();
        let a = tick.agent(AgentRole::Rover).unwrap();
        assert!(matches!(a.action, Action::Rejected { .. }), "{a:?}");
        assert_eq!(a.position, Cell::new(2, 3));
    }
    let t = r.tallies().next().unwrap();
    assert_eq!(t.rejected_moves, 3);
    assert_eq!(t.path_length, 0);
    assert_eq!(t.violations, 0, "violations only count with the move");
}

#[test]
fn slow_go_and_high_delay_make_the_agent_pause() {
    // The rover walks east: (1,1) -> (2,1) slow-go -> (3,1) go.
    let t = terrain(10, 5, &[Cell::new(2, 1)], &[]);
    let rover = agent(AgentRole::Rover, Cell::new(1, 1), Some(Cell::new(9, 1)));
    let mut r = Referee::with_agents(Mode::Single, 100, PERIODS, &[rover], t.view());
    let mut high = false;
    struct East<'a>(&'a mut bool);
    impl Players for East<'_> {
        fn decide(&mut self, _: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
            Ok(Proposal {
                target: Some(obs.position.step(Move::E)),
                kind: StepKind::Greedy,
                violations: 0,
                delay_high: *self.0,
            })
        }
    }
    let kinds: Vec<Action> = (0..3)
        .map(|i| {
            high = i == 2;
            r.step(&mut East(&mut high))
                .unwrap()
                .agent(AgentRole::Rover)
                .unwrap()
                .action
        })
        .collect();
    assert!(
        matches!(kinds[0], Action::Moved { pause: 1, .. }),
        "{kinds:?}"
    );
    assert_eq!(kinds[1], Action::Pause, "slow-go: one tick more");
    assert!(
        matches!(kinds[2], Action::Moved { pause: 1, .. }),
        "go with a high delay: one tick more"
    );
    high = false;
    let a = r.step(&mut East(&mut high)).unwrap();
    assert_eq!(a.agent(AgentRole::Rover).unwrap().action, Action::Pause);
    assert_eq!(r.position(AgentRole::Rover), Some(Cell::new(3, 1)));
    let t = r.tallies().next().unwrap();
    assert_eq!(t.path_length, 2);
    assert_eq!(t.decisions, 2);
}

#[test]
fn moves_are_simultaneous_and_observations_use_the_committed_state() {
    let t = terrain(40, 20, &[], &[]);
    let e = agent(
        AgentRole::Evader,
        Cell::new(10, 10),
        Some(Cell::new(39, 10)),
    );
    let p = agent(AgentRole::Pursuer, Cell::new(14, 10), None);
    let mut r = Referee::with_agents(Mode::Pe, 100, PERIODS, &[e, p], t.view());
    let mut s = script(|role, obs| match role {
        AgentRole::Evader => Some(obs.position.step(Move::W)),
        _ => Some(obs.position.step(Move::E)),
    });
    r.step(&mut s).unwrap();
    // Both saw the other where it stood before the tick.
    assert_eq!(s.seen[0].1.opponent, Intel::Sensed(Cell::new(14, 10)));
    assert_eq!(s.seen[1].1.opponent, Intel::Sensed(Cell::new(10, 10)));
    r.step(&mut s).unwrap();
    assert_eq!(s.seen[2].1.opponent, Intel::Sensed(Cell::new(15, 10)));
    assert_eq!(s.seen[3].1.opponent, Intel::Sensed(Cell::new(9, 10)));
    assert_eq!(s.seen[3].1.tick, 1);
    // Now 8 apart: outside the metazone, the octant of the schedule.
    r.step(&mut s).unwrap();
    assert_eq!(
        s.seen[4].1.opponent,
        Intel::Octant { octant: 0, age: 2 },
        "evader: the octant of decision 0, two decisions old"
    );
    assert_eq!(s.seen[5].1.opponent, Intel::Octant { octant: 4, age: 2 });
}

#[test]
fn octant_intel_follows_each_agents_own_period() {
    let t = terrain(100, 100, &[], &[]);
    let e = agent(
        AgentRole::Evader,
        Cell::new(10, 10),
        Some(Cell::new(99, 99)),
    );
    let p = agent(AgentRole::Pursuer, Cell::new(80, 80), None);
    let mut r = Referee::with_agents(Mode::Pe, 100, PERIODS, &[e, p], t.view());
    // The evader circles (E, N, W, S) far from the pursuer, which stays put
    // by proposing garbage (rejected, but it still decides).
    let ring = [Move::E, Move::N, Move::W, Move::S];
    let mut k = 0;
    let mut s = script(|role, obs| match role {
        AgentRole::Evader => {
            k += 1;
            Some(obs.position.step(ring[(k - 1) % 4]))
        }
        _ => Some(obs.position),
    });
    for _ in 0..21 {
        r.step(&mut s).unwrap();
    }
    let ages = |role| -> Vec<u32> {
        s.seen
            .iter()
            .filter(|(r, _)| *r == role)
            .map(|(_, o)| match o.opponent {
                Intel::Octant { age, octant } => {
                    assert_eq!(octant, if role == AgentRole::Evader { 1 } else { 5 });
                    age
                }
                other => panic!("{other:?}"),
            })
            .collect()
    };
    let want_e: Vec<u32> = (0..21).map(|d| d % 5).collect();
    let want_p: Vec<u32> = (0..21).map(|d| d % 10).collect();
    assert_eq!(ages(AgentRole::Evader), want_e);
    assert_eq!(ages(AgentRole::Pursuer), want_p);
    let tally = r.tallies().nth(1).unwrap();
    assert_eq!(tally.rejected_moves, 21, "staying put is not a move");
}

#[test]
fn single_games_see_no_opponent() {
    let t = terrain(10, 10, &[], &[]);
    let rover = agent(AgentRole::Rover, Cell::new(1, 1), Some(Cell::new(8, 8)));
    let mut r = Referee::with_agents(Mode::Single, 100, PERIODS, &[rover], t.view());
    let mut s = script(|_, o| Some(o.position.step(Move::NE)));
    while r.outcome().is_none() {
        r.step(&mut s).unwrap();
    }
    assert!(s.seen.iter().all(|(_, o)| o.opponent == Intel::None));
    assert_eq!(r.outcome(), Some(Outcome::Reached));
    assert_eq!(r.tick(), 7);
    let t = r.tallies().next().unwrap();
    assert!(t.reached);
    assert_eq!(t.path_length, 7);
    assert!((t.euclidean_length - 7.0 * std::f64::consts::SQRT_2).abs() < 1e-12);
    assert_eq!(t.violations, 0);
    assert!(r.step(&mut s).is_err(), "no tick after the end");
}

/// Claimed violations count with an accepted move, and a claim above the
/// obstacles of the 9 x 9 around the agent (`SPEC §6.6`) is refused.
#[test]
fn violations_count_with_the_move_and_cannot_exceed_the_obstacles_near() {
    // Three obstacles within 4 cells of (5, 5), one far away.
    let blocked = [
        Cell::new(2, 2),
        Cell::new(8, 8),
        Cell::new(5, 9),
        Cell::new(0, 0),
    ];
    let t = terrain(12, 12, &[], &blocked);
    assert_eq!(obstacles_near(t.view(), Cell::new(5, 5)), 3);
    let rover = agent(AgentRole::Rover, Cell::new(5, 5), Some(Cell::new(11, 5)));
    let mut r = Referee::with_agents(Mode::Single, 100, PERIODS, &[rover], t.view());
    struct Claim(u32);
    impl Players for Claim {
        fn decide(&mut self, _: AgentRole, o: &Observation) -> Result<Proposal, PlayerFault> {
            Ok(Proposal {
                target: Some(o.position.step(Move::E)),
                kind: StepKind::Greedy,
                violations: self.0,
                delay_high: false,
            })
        }
    }
    let tick = r.step(&mut Claim(3)).unwrap();
    assert!(matches!(
        tick.agent(AgentRole::Rover).unwrap().action,
        Action::Moved { violations: 3, .. }
    ));
    let near = obstacles_near(t.view(), Cell::new(6, 5));
    let tick = r.step(&mut Claim(near + 1)).unwrap();
    let a = tick.agent(AgentRole::Rover).unwrap();
    assert_eq!(
        a.action,
        Action::Refused {
            reason: Rejection::ImplausibleViolations
        }
    );
    assert_eq!(a.position, Cell::new(6, 5), "a refused answer stays put");
    let t = r.tallies().next().unwrap();
    assert_eq!((t.violations, t.rejected_moves, t.path_length), (3, 1, 1));
}

#[test]
fn capture_is_checked_before_arrival() {
    let t = terrain(20, 20, &[], &[]);
    // The evader steps onto its destination next to the pursuer.
    let e = agent(AgentRole::Evader, Cell::new(5, 5), Some(Cell::new(6, 5)));
    let p = agent(AgentRole::Pursuer, Cell::new(9, 5), None);
    let mut r = Referee::with_agents(Mode::Pe, 100, PERIODS, &[e, p], t.view());
    let mut s = script(|role, o| match role {
        AgentRole::Evader => Some(o.position.step(Move::E)),
        _ => Some(o.position.step(Move::W)),
    });
    let tick = r.step(&mut s).unwrap();
    assert_eq!(tick.outcome, Some(Outcome::Captured));
    let c = r.capture().unwrap();
    assert_eq!(
        (c.tick, c.evader, c.pursuer),
        (1, Cell::new(6, 5), Cell::new(8, 5))
    );
}

#[test]
fn three_cells_apart_is_not_a_capture_and_max_ticks_ends_in_timeout() {
    let t = terrain(20, 20, &[], &[]);
    let e = agent(AgentRole::Evader, Cell::new(5, 5), Some(Cell::new(19, 19)));
    let p = agent(AgentRole::Pursuer, Cell::new(8, 8), None);
    let mut r = Referee::with_agents(Mode::Pe, 4, PERIODS, &[e, p], t.view());
    // Both shuffle N and S in step: always 3 apart.
    let mut s = script(|_, o| {
        let m = if o.tick % 2 == 0 { Move::N } else { Move::S };
        Some(o.position.step(m))
    });
    let mut last = None;
    for _ in 0..4 {
        last = r.step(&mut s).unwrap().outcome;
    }
    assert_eq!(last, Some(Outcome::Timeout));
    assert_eq!(r.tick(), 4);
    assert!(r.capture().is_none());
}

#[test]
fn no_move_ends_a_single_game_stuck_but_not_a_pursuit() {
    let t = terrain(10, 10, &[], &[]);
    let rover = agent(AgentRole::Rover, Cell::new(1, 1), Some(Cell::new(8, 8)));
    let mut r = Referee::with_agents(Mode::Single, 100, PERIODS, &[rover], t.view());
    let mut s = script(|_, _| None);
    let tick = r.step(&mut s).unwrap();
    assert_eq!(tick.outcome, Some(Outcome::Stuck));
    assert!(matches!(
        tick.agent(AgentRole::Rover).unwrap().action,
        Action::NoMove { .. }
    ));

    let e = agent(AgentRole::Evader, Cell::new(1, 1), Some(Cell::new(9, 9)));
    let p = agent(AgentRole::Pursuer, Cell::new(8, 1), None);
    let mut r = Referee::with_agents(Mode::Pe, 100, PERIODS, &[e, p], t.view());
    let mut s = script(|role, o| match role {
        AgentRole::Evader => None,
        _ => Some(o.position.step(Move::W)),
    });
    let tick = r.step(&mut s).unwrap();
    assert_eq!(tick.outcome, None, "the evader stays, the game goes on");
    let mut n = 1;
    while r.outcome().is_none() {
        r.step(&mut s).unwrap();
        n += 1;
    }
    assert_eq!(r.outcome(), Some(Outcome::Captured));
    assert_eq!(n, 5, "pursuer from x=8 to x=3, within 2 of x=1");
}

#[test]
fn trajectory_hash_is_the_documented_digest() {
    let t = terrain(10, 10, &[], &[]);
    let rover = agent(AgentRole::Rover, Cell::new(1, 1), Some(Cell::new(3, 3)));
    let mut r = Referee::with_agents(Mode::Single, 100, PERIODS, &[rover], t.view());
    let mut s = script(|_, o| Some(o.position.step(Move::NE)));
    while r.outcome().is_none() {
        r.step(&mut s).unwrap();
    }
    let mut h = Sha256::new();
    h.update(HASH_PREFIX);
    for (tick, xy) in [(0u32, 1i32), (1, 2), (2, 3)] {
        h.update(tick.to_le_bytes());
        h.update(xy.to_le_bytes());
        h.update(xy.to_le_bytes());
    }
    let want: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(r.trajectory_hash(), want);
}

#[test]
fn in_process_games_are_deterministic() {
    let s = peg_world::Scenario {
        max_ticks: 300,
        ..peg_world::Scenario::default()
    };
    let terrain = peg_world::build_terrain(&s, "test").unwrap();
    let play = |s: &peg_world::Scenario| {
        peg_game::play(s, &terrain, "test", &GameOptions::default(), &mut ()).unwrap()
    };
    let a = play(&s);
    let b = play(&s);
    assert_eq!(a.result.trajectory_hash, b.result.trajectory_hash);
    assert_eq!(a.result.ticks, b.result.ticks);
    let single = peg_world::Scenario {
        mode: Mode::Single,
        ..s.clone()
    };
    let c = play(&single);
    assert_ne!(a.result.trajectory_hash, c.result.trajectory_hash);
    assert!(c.result.agents.rover.is_some());
}

#[test]
fn the_referee_counts_reference_violations_chosen_or_forced() {
    // A type-1 obstacle at (5, 2) on a 10 x 5 go strip. With radius 1 its
    // square is x 4..=6, y 1..=3.
    let t = terrain(10, 5, &[], &[Cell::new(5, 2)]);
    let v = t.view();
    let radii = [1, 1];
    // From (3, 2) east into (4, 2): inside; (2, *) was free: chosen.
    assert_eq!(
        reference_count(v, radii, Cell::new(3, 2), Cell::new(4, 2)),
        ReferenceCount {
            total: 1,
            forced: false
        }
    );
    // From (4, 1), south (4, 0) or west (3, *) are free: chosen too. With
    // radius 2 every neighbour of (4, 2) is inside: forced.
    assert!(!reference_count(v, radii, Cell::new(4, 1), Cell::new(5, 1)).forced);
    assert!(reference_count(v, [2, 2], Cell::new(4, 2), Cell::new(4, 3)).forced);
    assert_eq!(
        reference_count(v, radii, Cell::new(1, 1), Cell::new(2, 2)).total,
        0
    );

    // A rover walking (2, 2) -> (3, 2) -> (4, 2) -> (4, 1) -> (3, 1) -> (2, 1)
    // under radius 2 (x 3..=7 covered): the first two moves are chosen (the
    // cells at x 2 and less were free), the next two forced (every
    // neighbour of (4, 2) and of (4, 1) has x >= 3), the last violates nothing.
    let rover = agent(AgentRole::Rover, Cell::new(2, 2), Some(Cell::new(9, 4)));
    let mut r = Referee::with_agents(Mode::Single, 100, PERIODS, &[rover], v);
    r.set_reference_radii(AgentRole::Rover, [2, 2]);
    let path = [
        Cell::new(3, 2),
        Cell::new(4, 2),
        Cell::new(4, 1),
        Cell::new(3, 1),
        Cell::new(2, 1),
    ];
    let mut i = 0;
    let mut p = script(|_, _| {
        i += 1;
        path.get(i - 1).copied()
    });
    let mut per_tick = Vec::new();
    for _ in 0..path.len() {
        let tick = r.step(&mut p).unwrap();
        match tick.agent(AgentRole::Rover).unwrap().action {
            Action::Moved { reference, .. } => per_tick.push(reference),
            a => panic!("{a:?}"),
        }
    }
    let count = |total, forced| ReferenceCount { total, forced };
    assert_eq!(
        per_tick,
        [
            count(1, false),
            count(1, false),
            count(1, true),
            count(1, true),
            count(0, false)
        ]
    );
    let tally = r.tallies().next().unwrap();
    assert_eq!(
        tally.reference,
        ReferenceTally {
            total: 4,
            chosen: 2,
            forced: 2
        }
    );
    assert_eq!(tally.violations, 0, "the agent's own count is its own");
}
