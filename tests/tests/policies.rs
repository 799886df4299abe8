//! The three policies (`docs/policies.md`): `fuzzy`, `greedy` and `dstar`.
//! Rovers of every policy cross the default terrain (path lengths against
//! the shortest path are printed, `--nocapture`); a game with a `dstar` or
//! `greedy` agent is the same game in process and one process per role,
//! whether the scenario names the policy or `peg-agent --policy` does, in
//! the learning modes too; and a crashed `dstar` agent resumes from its
//! state as if nothing had happened, over either of its costs.

use peg_supervisor::{GameOptions, Outcome, play};
use peg_tests::{agent_cmd, assert_clean, comparable, game_id, json, peg};
use peg_world::scenario::{AgentRole, Policy};
use peg_world::{Mode, Scenario, build_terrain, reach};
use serde_json::Value;
use std::path::Path;

#[test]
fn rovers_of_every_policy_cross_the_default_terrain() {
    let mut rows = Vec::new();
    for seed in 1..=4u64 {
        let base = Scenario {
            mode: Mode::Single,
            seed,
            ..Scenario::default()
        };
        let terrain = build_terrain(&base, "default").unwrap();
        let spec = base.agents.evader.unwrap();
        let (start, dest) = (spec.start.unwrap(), spec.destination.unwrap());
        let shortest = reach::shortest_path_len(terrain.view(), start, dest).unwrap();
        for policy in Policy::ALL {
            let mut s = base.clone();
            s.agents.evader = Some(peg_world::scenario::AgentSpec { policy, ..spec });
            let r = play(&s, &terrain, "policies", &GameOptions::default(), &mut ())
                .unwrap()
                .result;
            let rover = r.agents.get(AgentRole::Rover).unwrap();
            assert_eq!(rover.rejected_moves, 0, "{policy} seed {seed}");
            rows.push((policy, seed, r.outcome, rover.path_length, shortest));
            println!(
                "seed {seed} {:<6} {:<8} ticks {:>4} path {:>4} = {:.2} x shortest {shortest}, \
                 euclidean {:.0}, violations {}",
                policy.name(),
                r.outcome.name(),
                r.ticks,
                rover.path_length,
                f64::from(rover.path_length) / f64::from(shortest),
                rover.euclidean_length,
                rover.violations
            );
        }
    }
    for (policy, seed, outcome, path, shortest) in rows {
        match policy {
            // The baseline makes no promise: it stops at the first wall
            // across its way (the printout says how far it got).
            Policy::Greedy => {}
            _ => {
                assert_eq!(outcome, Outcome::Reached, "{policy} seed {seed}");
                assert!(
                    path < 2 * shortest,
                    "{policy} seed {seed}: {path} / {shortest}"
                );
            }
        }
    }
}

/// `peg run` in both layouts; their results must be equal.
fn both_layouts(dir: &Path, name: &str, args: &[&str], multi_extra: &[&str]) -> Value {
    let id = game_id(name);
    let mut m = vec!["run", "--json", "--game", &id];
    m.extend_from_slice(args);
    m.extend_from_slice(multi_extra);
    let multi = json(&peg(&m, dir), "multi-process");
    assert_clean(&id);
    let mut i = vec!["run", "--json", "--in-process"];
    i.extend_from_slice(args);
    let inproc = json(&peg(&i, dir), "in process");
    assert_eq!(
        multi["trajectory_hash"], inproc["trajectory_hash"],
        "{name}: trajectory"
    );
    assert_eq!(comparable(multi.clone()), comparable(inproc), "{name}");
    multi
}

#[test]
fn other_policies_play_the_same_game_in_both_layouts() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("dstar.toml"),
        "[agents.pursuer]\npolicy = \"dstar\"\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("both.toml"),
        "[agents.evader]\npolicy = \"greedy\"\n[agents.pursuer]\npolicy = \"dstar\"\n",
    )
    .unwrap();
    for seed in ["1", "2"] {
        let r = both_layouts(
            dir.path(),
            &format!("dstar-{seed}"),
            &["dstar.toml", "--seed", seed],
            &[],
        );
        println!(
            "dstar pursuer, seed {seed}: {} after {} ticks",
            r["outcome"], r["ticks"]
        );
    }
    // Learning modes: the learning protocol runs for every policy; the
    // values of a greedy or dstar agent come back unchanged, and both
    // layouts save the same files.
    let (a, b) = (dir.path().join("va"), dir.path().join("vb"));
    let id = game_id("learn");
    let run = |extra: &[&str], values: &Path| {
        let v = values.to_str().unwrap();
        let mut args = vec![
            "run",
            "both.toml",
            "--mode",
            "pe-learn",
            "--seed",
            "3",
            "--json",
            "--values",
            v,
        ];
        args.extend_from_slice(extra);
        json(&peg(&args, dir.path()), "pe-learn")
    };
    let multi = run(&["--game", &id], &a);
    assert_clean(&id);
    let inproc = run(&["--in-process"], &b);
    assert_eq!(comparable(multi), comparable(inproc));
    for role in ["evader", "pursuer"] {
        let file = format!("{role}.values");
        assert_eq!(
            std::fs::read(a.join(&file)).unwrap(),
            std::fs::read(b.join(&file)).unwrap(),
            "{file}"
        );
    }
}

#[test]
fn peg_agent_policy_overrides_the_scenario() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("named.toml"),
        "[agents.evader]\npolicy = \"greedy\"\n[agents.pursuer]\npolicy = \"dstar\"\n",
    )
    .unwrap();
    let id = game_id("override");
    let (evader, pursuer) = (agent_cmd("--policy greedy"), agent_cmd("--policy dstar"));
    let multi = json(
        &peg(
            &[
                "run",
                "--json",
                "--seed",
                "4",
                "--game",
                &id,
                "--evader-cmd",
                &evader,
                "--pursuer-cmd",
                &pursuer,
            ],
            dir.path(),
        ),
        "overridden",
    );
    assert_clean(&id);
    let named = json(
        &peg(
            &["run", "named.toml", "--json", "--seed", "4", "--in-process"],
            dir.path(),
        ),
        "named",
    );
    assert_eq!(comparable(multi.clone()), comparable(named));
    let fuzzy = json(
        &peg(
            &["run", "--json", "--seed", "4", "--in-process"],
            dir.path(),
        ),
        "fuzzy",
    );
    assert_ne!(multi["trajectory_hash"], fuzzy["trajectory_hash"]);
    std::fs::write(
        dir.path().join("bad.toml"),
        "[agents.pursuer]\npolicy = \"astar\"\n",
    )
    .unwrap();
    let bad = peg(&["run", "bad.toml", "--in-process"], dir.path());
    assert_eq!(bad.status.code(), Some(2));
    let msg = peg_tests::stderr(&bad);
    assert!(
        msg.contains("bad.toml") && msg.contains("astar") && msg.contains("dstar"),
        "{msg}"
    );
}

#[test]
fn a_crashed_dstar_agent_resumes_the_same_game() {
    // With the stand-in costs and with the fuzzy agent's route costs,
    // whose penalty changes with the coverage of the known map.
    let dstar = "[agents.evader]\npolicy = \"dstar\"\n[agents.pursuer]\npolicy = \"dstar\"\n";
    let hashes: Vec<Value> = [
        ("near", ""),
        ("route", "[decision]\ndstar_costs = \"route\"\n"),
    ]
    .into_iter()
    .map(|(name, costs)| crashed_dstar_agents_resume(&format!("{dstar}{costs}"), name))
    .collect();
    assert_ne!(hashes[0], hashes[1], "the costs change the game");
}

/// A game of `scenario` with a crash of each agent in turn, against the
/// uncrashed game, whose trajectory hash it returns.
fn crashed_dstar_agents_resume(scenario: &str, name: &str) -> Value {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("dstar.toml"), scenario).unwrap();
    let twin = json(
        &peg(
            &["run", "dstar.toml", "--json", "--seed", "2", "--in-process"],
            dir.path(),
        ),
        "twin",
    );
    let ticks = twin["ticks"].as_u64().unwrap();
    for (role, tick) in [("pursuer", ticks / 3), ("evader", 2 * ticks / 3)] {
        let id = game_id(&format!("crash-{name}-{role}"));
        let cmd = agent_cmd(&format!("--crash-at-tick {}", tick.max(1)));
        let flag = format!("--{role}-cmd");
        let crashed = json(
            &peg(
                &[
                    "run",
                    "dstar.toml",
                    "--json",
                    "--seed",
                    "2",
                    "--game",
                    &id,
                    &flag,
                    &cmd,
                ],
                dir.path(),
            ),
            "crashed",
        );
        assert_clean(&id);
        assert_eq!(
            crashed["agents"][role]["restarts"].as_u64(),
            Some(1),
            "{role} at tick {tick}"
        );
        assert_eq!(
            comparable(crashed),
            comparable(twin.clone()),
            "{name}: {role} crashed at tick {tick}"
        );
    }
    twin["trajectory_hash"].clone()
}
