//! End-to-end: `peg ctl watch` follows a running multi-process game from
//! its world's `state` service, read only (`docs/processes.md`, "Watching
//! a game"). What it prints is what the referee committed, the game it
//! watched is the game it would have been unwatched, a watcher that stops
//! does not hold the game, and it leaves nothing in `/dev/shm`.
//!
//! Every test names its own game ids, so the tests run in parallel.

use peg_tests::{StartedGame, assert_clean, bin, game_id, json, peg, signal, stderr, stdout};
use serde_json::Value;
use std::collections::BTreeMap;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The game's cells per tick from its replay, as `[x, y]` by role.
fn replay_cells(dir: &std::path::Path) -> BTreeMap<u64, BTreeMap<String, Value>> {
    let text = std::fs::read_to_string(dir.join("out/replay.jsonl")).expect("replay.jsonl");
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let v: Value = serde_json::from_str(line).expect("a JSON line");
        if v["type"] != "tick" {
            continue;
        }
        let cells = v["positions"]
            .as_object()
            .expect("positions")
            .iter()
            .filter(|(_, c)| !c.is_null())
            .map(|(r, c)| (r.clone(), c.clone()))
            .collect();
        out.insert(v["tick"].as_u64().expect("tick"), cells);
    }
    out
}

/// `peg ctl --game ID watch --lines` started now.
fn watcher(id: &str) -> std::process::Child {
    Command::new(bin("peg"))
        .args(["ctl", "--game", id, "watch", "--lines"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("peg ctl watch starts")
}

/// Waits for a started game's end (at most 120 s) and reads its output.
fn finished(game: &mut StartedGame) -> Output {
    let until = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(st) = game.child.try_wait().expect("wait") {
            break st;
        }
        assert!(Instant::now() < until, "game {} never ended", game.id);
        std::thread::sleep(Duration::from_millis(20));
    };
    Output {
        status,
        stdout: std::fs::read(game.dir.path().join("stdout")).expect("stdout file"),
        stderr: std::fs::read(game.dir.path().join("stderr")).expect("stderr file"),
    }
}

const GAME: [&str; 6] = ["--seed", "3", "--turn-delay-ms", "3", "--out", "out"];

#[test]
fn a_watcher_prints_what_the_referee_committed_and_changes_nothing() {
    let id = game_id("watch-lines");
    let mut game = StartedGame::start(&id, &GAME);
    game.at_tick(1);
    let seen = watcher(&id).wait_with_output().expect("the watcher ends");
    let result = json(&finished(&mut game), "the watched game");
    assert!(seen.status.success(), "watch: {}", stderr(&seen));
    assert_clean(&id);

    let replay = replay_cells(game.dir.path());
    let lines: Vec<Value> = stdout(&seen)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert!(lines.len() > 10, "only {} states seen", lines.len());
    let mut last = 0;
    for l in &lines {
        let tick = l["tick"].as_u64().expect("tick");
        assert!(tick > last, "ticks go forward: {tick} after {last}");
        last = tick;
        let cells: BTreeMap<String, Value> = l["agents"]
            .as_array()
            .expect("agents")
            .iter()
            .map(|a| (a["role"].as_str().unwrap().to_string(), a["cell"].clone()))
            .collect();
        assert_eq!(cells, replay[&tick], "tick {tick}");
    }
    let end = lines.last().unwrap();
    assert_eq!(end["tick"], result["ticks"]);
    assert_eq!(end["outcome"], result["outcome"]);
    assert!(
        lines[..lines.len() - 1]
            .iter()
            .all(|l| l["outcome"].is_null())
    );

    // Watched or not, the same game.
    let dir = tempfile::tempdir().unwrap();
    let alone = json(
        &peg(
            &["run", "--seed", "3", "--json", "--in-process"],
            dir.path(),
        ),
        "the game alone",
    );
    assert_eq!(result["trajectory_hash"], alone["trajectory_hash"]);
}

#[test]
fn a_stopped_watcher_does_not_hold_the_game() {
    let id = game_id("watch-stopped");
    let mut game = StartedGame::start(&id, &GAME);
    game.at_tick(1);
    let w = watcher(&id);
    // Stopped once it is attached (the game moved on past its first look).
    let at = game.at_tick(5)["tick"].as_u64().unwrap();
    game.at_tick(at + 5);
    signal(w.id(), "-STOP");
    let result = json(&finished(&mut game), "the game with a stopped watcher");
    signal(w.id(), "-CONT");
    let seen = w.wait_with_output().expect("the watcher ends");
    assert!(seen.status.success(), "watch: {}", stderr(&seen));
    // Woken after the end, it still finds the last state and stops there.
    let end: Value = serde_json::from_str(stdout(&seen).lines().last().expect("a line")).unwrap();
    assert_eq!(end["outcome"], result["outcome"]);
    assert_eq!(end["tick"], result["ticks"]);
    assert_clean(&id);
}

#[test]
fn watching_a_game_that_is_not_running_or_not_iceoryx2_is_refused() {
    let id = game_id("watch-none");
    let dir = tempfile::tempdir().unwrap();
    let o = peg(&["ctl", "--game", &id, "watch", "--lines"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("is not running"), "{}", stderr(&o));
    assert_clean(&id);

    for (transport, over) in [("uds", "Unix sockets"), ("zenoh", "over zenoh")] {
        let id = game_id(&format!("watch-{transport}"));
        let mut game = StartedGame::start(&id, &["--transport", transport, "--turn-delay-ms", "5"]);
        game.at_tick(1);
        let o = peg(&["ctl", "--game", &id, "watch", "--lines"], dir.path());
        // Stopped, not killed: a killed supervisor's socket folder would
        // stay in /tmp until the next such game removed it.
        signal(game.child.id(), "-TERM");
        let _ = game.child.wait();
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(over), "{}", stderr(&o));
        peg_tests::assert_no_leftovers(&id);
    }
}
