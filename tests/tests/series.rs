//! End-to-end: processes that stay (`docs/processes.md`, "Processes that
//! stay"). `peg learn`, `peg sweep --layout processes` and `peg bench`
//! play game after game on one set of world and agent processes, and every
//! game is the one new processes (or the in-process layout) play: the same
//! trajectory hashes and value files, over both transports, with an agent
//! restarted in a later game, and nothing left behind.

use peg_tests::{TRANSPORTS, agent_cmd, assert_clean, bin, game_id, json, peg, stderr};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// The runs' trajectory hashes of a `peg learn --json`.
fn hashes(v: &Value) -> Vec<String> {
    v["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| r["trajectory_hash"].as_str().expect("hash").to_string())
        .collect()
}

/// `peg learn ARGS --json` with the agents' next-game log lines on stderr.
fn learn(args: &[&str], dir: &Path) -> (Value, String) {
    let o = Command::new(bin("peg"))
        .args(["learn", "--json"])
        .args(args)
        .env("RUST_LOG", "peg_agent=debug,peg_hosts=info")
        .current_dir(dir)
        .output()
        .expect("peg runs");
    let err = without_colours(&stderr(&o));
    (json(&o, &format!("peg learn {args:?}")), err)
}

/// `text` without its ANSI colour sequences (the logs' field names are
/// coloured).
fn without_colours(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\x1b' {
            for c in chars.by_ref() {
                if c.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[test]
fn learning_on_kept_processes_equals_in_process_over_both_transports() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Runs on one seed keep the terrain; a next seed brings a new one.
    let (inproc, _) = learn(&["--runs", "2", "--seeds", "2", "--in-process"], d);
    for t in TRANSPORTS {
        let game = game_id(&format!("learn-{t}"));
        let (multi, err) = learn(
            &[
                "--runs",
                "2",
                "--seeds",
                "2",
                "--transport",
                t,
                "--game",
                &game,
            ],
            d,
        );
        assert_eq!(hashes(&multi), hashes(&inproc), "over {t}: {err}");
        // Three next games on the first set of processes, one of them on
        // a new terrain (the second seed), each agent told so.
        let next = |changed: &str| {
            err.lines()
                .filter(|l| l.contains("next game") && l.contains(changed))
                .count()
        };
        let (same, new) = (next("terrain=false"), next("terrain=true"));
        assert!(same >= 2 && new >= 2, "over {t}: {err}");
        assert!(!err.contains("starting new ones"), "over {t}: {err}");
        assert_clean(&format!("{game}-1"));
    }
    // The value files, run after run on kept processes, are the in-process
    // ones byte for byte.
    let game = game_id("learn-values");
    learn(&["--runs", "3", "--values", "multi", "--game", &game], d);
    learn(&["--runs", "3", "--values", "inproc", "--in-process"], d);
    for f in ["evader.values", "pursuer.values"] {
        assert_eq!(
            std::fs::read(d.join("multi").join(f)).unwrap(),
            std::fs::read(d.join("inproc").join(f)).unwrap(),
            "{f}"
        );
    }
    assert_clean(&format!("{game}-1"));
}

#[test]
fn an_agent_restarted_in_a_later_game_plays_that_game_on() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // One job plays four games in a row on one terrain: high armour runs
    // 1-2, then low armour runs 1-2, a scenario the terrain's own copy
    // does not hold (and low armour changes every trajectory). The first rover process dies at tick 30 of the third game; the
    // restarted one must build that game's agent (from the game folder).
    std::fs::write(
        d.join("s.toml"),
        "preset = \"sim5\"\nseeds = { from = 1, to = 1 }\nruns = 2\nmode = \"single-learn\"\n\n\
         [grid]\n\"agents.rover.armour\" = [\"high\", \"low\"]\n",
    )
    .unwrap();
    let o = peg(&["sweep", "s.toml", "--out", "in.csv", "--jobs", "1"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let cmd = agent_cmd("--crash-at-tick 30 --crash-at-game 2");
    for t in TRANSPORTS {
        let game = game_id(&format!("restart-{t}"));
        let out = format!("{t}.csv");
        let o = Command::new(bin("peg"))
            .args([
                "sweep",
                "s.toml",
                "--out",
                &out,
                "--jobs",
                "1",
                "--layout",
                "processes",
                "--transport",
                t,
                "--game",
                &game,
                "--rover-cmd",
                &cmd,
            ])
            .env("RUST_LOG", "warn")
            .current_dir(d)
            .output()
            .expect("peg runs");
        let err = stderr(&o);
        assert!(o.status.success(), "over {t}: {err}");
        assert_eq!(
            err.matches("restarting the agent").count(),
            1,
            "over {t}: {err}"
        );
        assert_eq!(rows(d, &out), rows(d, "in.csv"), "over {t}");
        assert_clean(&format!("{game}-0-1"));
    }
}

/// A world that dies mid-game is restarted and publishes that game's
/// terrain again, so a sample of it can wait in the agents' subscribers
/// when the next game, on a new terrain, sends its NEXT before the world
/// has the new one: the agents must take the new terrain, not that copy.
/// The world's command is a script that kills its first `peg-world` 0.3 s
/// in (the rover slowed to 2 ms a tick, so the first game is still on);
/// every game is the in-process one.
#[test]
fn a_world_restarted_mid_game_leaves_no_stale_terrain_for_the_next() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The default scenario's terrain follows the game seed: each seed
    // brings a new one (a preset's terrain seed is fixed).
    std::fs::write(d.join("s.toml"), "mode = \"single-learn\"\n").unwrap();
    let base = ["s.toml", "--runs", "1", "--seeds", "3"];
    let (inproc, _) = learn(&[&base[..], &["--in-process"]].concat(), d);
    let script = d.join("world.sh");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh
if [ -e \"$0.died\" ]; then exec {world} \"$@\"; fi
             touch \"$0.died\"
{world} \"$@\" &
sleep 0.3
kill -9 $!
wait
exit 1
",
            world = bin("peg-world").display()
        ),
    )
    .unwrap();
    let sh = format!("sh {}", script.display());
    let slow = agent_cmd("--delay-ms 2");
    let game = game_id("series-world");
    let args = [
        &base[..],
        &["--game", &game, "--world-cmd", &sh, "--rover-cmd", &slow],
    ]
    .concat();
    let (kept, _) = learn(&args, d);
    assert_eq!(hashes(&kept), hashes(&inproc));
    let world_restarts: u64 = kept["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["world_restarts"].as_u64().unwrap_or(0))
        .sum();
    assert_eq!(world_restarts, 1, "the world died once: {kept}");
    assert_eq!(
        kept["runs"][0]["world_restarts"], 1,
        "in the first game, with two to follow"
    );
    assert_clean(&format!("{game}-1"));
}

/// The `(key, trajectory_hash)` rows of a sweep's CSV, sorted.
fn rows(d: &Path, csv: &str) -> Vec<(String, String)> {
    let mut r = csv::Reader::from_path(d.join(csv)).unwrap();
    let h = r.headers().unwrap().clone();
    let (k, t) = (
        h.iter().position(|c| c == "key").unwrap(),
        h.iter().position(|c| c == "trajectory_hash").unwrap(),
    );
    let mut v: Vec<(String, String)> = r
        .records()
        .map(|x| {
            let x = x.unwrap();
            (x[k].to_string(), x[t].to_string())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn a_sweep_over_kept_processes_gives_the_in_process_rows() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("s.toml"),
        "preset = \"sim5\"\nseeds = { from = 1, to = 3 }\nruns = 2\nmode = \"single-learn\"\n\n\
         [grid]\n\"learning.veto\" = [0.0, 0.1]\n",
    )
    .unwrap();
    let o = peg(&["sweep", "s.toml", "--out", "in.csv", "--jobs", "2"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let game = game_id("sweep");
    let o = peg(
        &[
            "sweep",
            "s.toml",
            "--out",
            "pr.csv",
            "--jobs",
            "2",
            "--layout",
            "processes",
            "--game",
            &game,
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(rows(d, "pr.csv"), rows(d, "in.csv"));
    assert_eq!(rows(d, "in.csv").len(), 12);
    for job in 0..2 {
        assert_clean(&format!("{game}-{job}-1"));
    }
    // --game and --transport name processes: refused without them.
    let o = peg(
        &["sweep", "s.toml", "--out", "x.csv", "--transport", "uds"],
        d,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--layout processes"), "{}", stderr(&o));
    assert!(!d.join("x.csv").exists());
}

#[test]
fn bench_plays_each_transport_on_one_set_of_processes_unless_told() {
    let dir = tempfile::tempdir().unwrap();
    for (flag, sets) in [(None, 1), (Some("--fresh-processes"), 3)] {
        let mut args = vec![
            "bench",
            "--games",
            "3",
            "--transport",
            "all",
            "--json",
            "--attach-sides",
            "300",
        ];
        args.extend(flag);
        // The bench fails when a layout plays another game than in process.
        let b = json(&peg(&args, dir.path()), "peg bench");
        for t in TRANSPORTS {
            let x = &b["transports"][t];
            assert_eq!(x["process_sets"].as_u64(), Some(sets), "{flag:?}: {b}");
            assert_eq!(x["next_game_ms"].is_number(), sets == 1, "{flag:?}: {b}");
            assert!(x["startup_ms"].as_f64().is_some_and(|v| v > 0.0), "{b}");
        }
    }
}
