//! Speed of the multi-process layout against in-process (not a pass/fail
//! test: it prints figures). Run in release:
//!
//! ```text
//! cargo build --release --workspace
//! cargo test --release -p peg-tests --test multiprocess_bench -- --ignored --nocapture
//! ```
//!
//! Prints: wall time of the same games in both layouts, split into
//! start-up (processes spawned and attached; in process: the agents
//! built), the game loop per turn, and the stop; per-turn overhead (turn
//! time minus the slower agent's decision time) p50/p99; an agent's attach
//! time and private memory on a 300 x 300 and a 3000 x 3000 terrain.

use peg_supervisor::game::{self, GameOptions};
use peg_supervisor::processes::play_with;
use peg_supervisor::processes::{Commands, Launch, MultiProcess, ShmLink};
use peg_supervisor::referee::Players;
use peg_tests::bin;
use peg_world::{Scenario, build_terrain};
use std::time::{Duration, Instant};

fn launch(game: &str) -> Launch {
    let agent = bin("peg-agent").display().to_string();
    Launch {
        game: game.to_string(),
        commands: Commands {
            world: vec![bin("peg-world").display().to_string()],
            rover: vec![agent.clone()],
            evader: vec![agent.clone()],
            pursuer: vec![agent],
        },
        attach_timeout: Duration::from_secs(60),
        deadline: Duration::from_secs(2),
        spin: Duration::from_micros(200),
        base: peg_ipc::BASE_DIR.into(),
        restart: Default::default(),
        listen: None,
        remote: Default::default(),
    }
}

/// Private (not shared) resident memory of a process, in KiB.
fn private_kib(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/smaps_rollup")).unwrap_or_default();
    s.lines()
        .filter(|l| l.starts_with("Private_Clean:") || l.starts_with("Private_Dirty:"))
        .filter_map(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        .sum()
}

#[test]
#[ignore = "benchmark: run with --ignored --nocapture, in release"]
fn layouts() {
    let games = 10u64;
    let mut multi_wall = Duration::ZERO;
    let mut in_wall = Duration::ZERO;
    let mut turns = 0u64;
    let (mut in_setup, mut started, mut world_ready, mut played, mut stopped) = (
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
        Duration::ZERO,
    );
    for seed in 1..=games {
        let s = Scenario {
            seed,
            ..Scenario::default()
        };
        let t = build_terrain(&s, "bench").unwrap();
        let opts = GameOptions {
            game: format!("bench-{}-{seed}", std::process::id()),
            deadline: Some(Duration::from_secs(2)),
            ..GameOptions::default()
        };
        let t0 = Instant::now();
        peg_supervisor::InProcess::new(&s, t.view(), "bench").unwrap();
        in_setup += t0.elapsed();
        let t0 = Instant::now();
        let a = game::play(&s, &t, "bench", &opts, &mut ()).unwrap();
        in_wall += t0.elapsed();
        let t0 = Instant::now();
        let (b, stats) = play_with::<ShmLink>(&s, &t, "bench", &opts, &launch(&opts.game)).unwrap();
        multi_wall += t0.elapsed();
        started += stats.started;
        world_ready += stats.world_ready;
        played += stats.played;
        stopped += stats.stopped;
        assert_eq!(a.result.trajectory_hash, b.result.trajectory_hash);
        turns += u64::from(b.result.ticks);
        let o = stats.overhead.summary();
        let tu = stats.turn.summary();
        println!(
            "seed {seed}: {} ticks, turn p50 {:.1} us p99 {:.1} us, overhead p50 {:.1} us p99 {:.1} us",
            b.result.ticks, tu.p50, tu.p99, o.p50, o.p99
        );
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3 / games as f64;
    let us_turn = |d: Duration| d.as_secs_f64() * 1e6 / turns as f64;
    println!(
        "per game: multi-process start-up {:.1} ms (world ready {:.1} ms), game loop {:.1} ms, stop {:.1} ms; \
         in process set-up {:.1} ms, game {:.1} ms",
        ms(started),
        ms(world_ready),
        ms(played),
        ms(stopped),
        ms(in_setup),
        ms(in_wall)
    );
    println!(
        "per turn (game loop / turns): multi-process {:.1} us, in process {:.1} us (set-up included)",
        us_turn(played),
        us_turn(in_wall)
    );
    println!(
        "wall time for {games} games ({turns} turns, process start included): multi-process {:.3} s, in process {:.3} s",
        multi_wall.as_secs_f64(),
        in_wall.as_secs_f64()
    );

    for side in [300u32, 3000] {
        let mut s = Scenario::default();
        s.terrain.width = side;
        s.terrain.height = side;
        s.max_ticks = 50;
        let t = build_terrain(&s, "bench").unwrap();
        let game = format!("bench-attach-{}-{side}", std::process::id());
        let mut host = MultiProcess::start(&s, &t, &launch(&game)).unwrap();
        let status = host.status();
        let mem: Vec<String> = status
            .processes
            .iter()
            .filter(|p| p.role == "evader" || p.role == "pursuer")
            .map(|p| format!("{} {} KiB", p.role, private_kib(p.pid)))
            .collect();
        let attach: Vec<String> = host
            .stats()
            .attach
            .iter()
            .map(|(r, d)| format!("{} {:.2} ms", r.name(), d.as_secs_f64() * 1e3))
            .collect();
        // A few turns so that the agents have read their windows.
        let obs = peg_agent::Observation {
            tick: 0,
            position: s.game_agents().unwrap()[0].start,
            destination: None,
            opponent: peg_agent::Intel::None,
        };
        let _ = host.decide_all(&[(peg_world::scenario::AgentRole::Evader, obs)]);
        let mem_after: Vec<String> = status
            .processes
            .iter()
            .filter(|p| p.role == "evader")
            .map(|p| format!("{} {} KiB", p.role, private_kib(p.pid)))
            .collect();
        println!(
            "{side} x {side}: attach {}; private memory {} (after a decision: {})",
            attach.join(", "),
            mem.join(", "),
            mem_after.join(", ")
        );
        drop(host);
    }
}

/// The restart recovery benchmark: the evader process exits (test hook
/// `--crash-at-tick`) right after deciding, before answering; the time from
/// the supervisor noticing the death (within `processes::DEATH_POLL`) to
/// the restarted process's answer in, over games of several seeds with the
/// crash at several ticks, with a process started afresh and with a warm
/// spare taking the seat over (`peg run --warm-spares`). Goals: death to
/// answer under 50 ms; with spares, under 10 ms.
#[test]
#[ignore = "benchmark: run with --ignored --nocapture, in release"]
fn restart_recovery() {
    for warm_spares in [false, true] {
        recovery_with(warm_spares);
    }
}

/// [`restart_recovery`] with or without warm spares.
fn recovery_with(warm_spares: bool) {
    let agent = bin("peg-agent").display().to_string();
    let mut all = peg_supervisor::game::Timing::default();
    let mut phases = peg_supervisor::processes::RestartPhases::default();
    let mut n = 0;
    for seed in 1..=5u64 {
        for tick in [5u32, 60, 150] {
            let mut s = Scenario::preset("default").unwrap();
            s.seed = seed;
            let terrain = build_terrain(&s, "default").unwrap();
            let game = format!("bench-recovery-{}-{seed}-{tick}", std::process::id());
            let mut l = launch(&game);
            l.restart.warm_spares = warm_spares;
            l.commands.evader = vec![agent.clone(), "--crash-at-tick".into(), tick.to_string()];
            let opts = GameOptions {
                game: game.clone(),
                ..GameOptions::default()
            };
            let (report, stats) = play_with::<ShmLink>(&s, &terrain, "default", &opts, &l).unwrap();
            if report.result.ticks <= tick {
                continue; // the game ended before the crash
            }
            assert_eq!(
                report
                    .result
                    .agents
                    .get(peg_world::scenario::AgentRole::Evader)
                    .unwrap()
                    .restarts,
                1
            );
            all.add(&stats.recovery);
            phases.add(&stats.restart_phases);
            n += 1;
        }
    }
    let r = all.summary();
    let how = match warm_spares {
        true => "a warm spare takes over",
        false => "a process started afresh",
    };
    println!(
        "restart recovery over {n} crashes, {how} (death noticed within {:?}, then to the \
         answer): p50 {:.1} ms, p90 {:.1} ms, max {:.1} ms (goal < 50 ms; with spares < 10 ms)",
        peg_supervisor::processes::DEATH_POLL,
        r.p50 / 1e3,
        r.p90 / 1e3,
        r.max / 1e3
    );
    // Where it goes (agent_attach is part of hello).
    for (name, t) in phases.named() {
        let p = t.summary();
        println!(
            "  {name:>12}: p50 {:.2} ms, max {:.2} ms",
            p.p50 / 1e3,
            p.max / 1e3
        );
    }
}
