//! End-to-end: warm spares (`peg run --warm-spares`, docs/processes.md,
//! "Warm spares"). A spare agent process per seat waits beside the running
//! one; when that dies, is killed or is restarted with `peg ctl restart`,
//! the spare takes the seat over from the supervisor's state and the game
//! equals its uninterrupted twin bit for bit; the next spare takes over
//! the next fault; every spare is gone at the end and nothing is left in
//! `/dev/shm`. Spares are refused where no agent process waits.

use peg_tests::{alive, assert_clean, comparable, game_id, json, peg, pid_of, signal, spares_of};
use serde_json::Value;
use std::path::Path;
use std::time::Duration;

fn events(v: &Value) -> Vec<Value> {
    v["events"].as_array().cloned().unwrap_or_default()
}

#[test]
fn warm_spares_take_over_killed_and_restarted_agents_and_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let twin_id = game_id("spare-twin");
    let twin = json(
        &peg(
            &["run", "--mode", "pe", "--json", "--game", &twin_id],
            dir.path(),
        ),
        "twin",
    );
    assert_clean(&twin_id);
    let id = game_id("spare-live");
    let mut seen_spares = Vec::new();
    let (v, pids, _dir) = peg_tests::live_game(
        &id,
        &["--mode", "pe", "--turn-delay-ms", "5", "--warm-spares"],
        20,
        |id, status| {
            // The spares have had 20 ticks (over 100 ms) to start.
            seen_spares = spares_of(id);
            assert_eq!(seen_spares.len(), 2, "one spare per agent");
            // `peg ctl status` lists them.
            let listed: Vec<u32> = peg_tests::status(id).unwrap()["spares"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| {
                    assert_eq!(p["state"], "spare", "{p}");
                    p["pid"].as_u64().unwrap() as u32
                })
                .collect();
            let (mut a, mut b) = (listed, seen_spares.clone());
            a.sort();
            b.sort();
            assert_eq!(a, b, "peg ctl status lists the spares");
            signal(pid_of(status, "evader"), "-KILL");
            // The next spare starts at the next tick boundary; then a
            // restart asked for hands the seat to it too.
            std::thread::sleep(Duration::from_millis(300));
            let o = peg(&["ctl", "--game", id, "restart", "evader"], Path::new("."));
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        },
    );
    assert_eq!(v["agents"]["evader"]["restarts"], 2, "{v}");
    assert_eq!(v["agents"]["pursuer"]["restarts"], 0, "{v}");
    let ev = events(&v);
    assert_eq!(ev.len(), 2, "{v}");
    for e in &ev {
        let why = e["detail"].as_str().unwrap_or_default();
        assert!(
            why.ends_with(peg_supervisor::processes::SPARE_TOOK_OVER),
            "{e}"
        );
    }
    assert_eq!(comparable(v), comparable(twin));
    assert!(pids.iter().all(|&p| !alive(p)), "a process is left");
    assert!(
        seen_spares.iter().all(|&p| !alive(p)) && spares_of(&id).is_empty(),
        "a spare is left"
    );
    assert_clean(&id);
}

#[test]
fn a_crashed_agent_with_a_warm_spare_gives_the_uninterrupted_game() {
    // The crash at several points of the game (a turn at least 1 ms):
    // early (the spare may not have finished its start: the takeover
    // waits for it) and later.
    let dir = tempfile::tempdir().unwrap();
    let twin_id = game_id("spare-crash-twin");
    let twin = json(
        &peg(
            &["run", "--seed", "3", "--json", "--game", &twin_id],
            dir.path(),
        ),
        "twin",
    );
    assert_clean(&twin_id);
    let mut by_spare = 0;
    for tick in [2u32, 90, 200] {
        let id = game_id(&format!("spare-crash-{tick}"));
        let cmd = peg_tests::agent_cmd(&format!("--crash-at-tick {tick}"));
        let v = json(
            &peg(
                &[
                    "run",
                    "--seed",
                    "3",
                    "--json",
                    "--game",
                    &id,
                    "--warm-spares",
                    "--turn-delay-ms",
                    "1",
                    "--pursuer-cmd",
                    &cmd,
                ],
                dir.path(),
            ),
            "crashed",
        );
        assert_eq!(v["agents"]["pursuer"]["restarts"], 1, "tick {tick}: {v}");
        by_spare += events(&v)
            .iter()
            .filter(|e| {
                e["detail"]
                    .as_str()
                    .is_some_and(|w| w.ends_with(peg_supervisor::processes::SPARE_TOOK_OVER))
            })
            .count();
        assert_eq!(comparable(v), comparable(twin.clone()), "tick {tick}");
        assert!(spares_of(&id).is_empty(), "tick {tick}: a spare is left");
        assert_clean(&id);
    }
    assert!(by_spare >= 2, "spares took over {by_spare} of 3 crashes");
}

/// In a learning mode the spare opens the value services beside the
/// running process's too (`values/<role>`, `learned/<role>`: two ports on
/// the agent's side), takes the seat over and saves the same learner.
#[test]
fn a_warm_spare_takes_over_a_learning_agent_and_saves_the_same_values() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |id: &str, values: &str, extra: &[&str]| {
        let mut args = vec![
            "run",
            "--mode",
            "single-learn",
            "--seed",
            "2",
            "--json",
            "--game",
            id,
            "--values",
            values,
        ];
        args.extend_from_slice(extra);
        let v = json(&peg(&args, d), id);
        assert_clean(id);
        v
    };
    let twin = run(&game_id("spare-learn-twin"), "twin", &[]);
    let cmd = peg_tests::agent_cmd("--crash-at-tick 90");
    let id = game_id("spare-learn");
    let v = run(
        &id,
        "crashed",
        &["--warm-spares", "--turn-delay-ms", "1", "--rover-cmd", &cmd],
    );
    assert_eq!(v["agents"]["rover"]["restarts"], 1, "{v}");
    let ev = events(&v);
    assert_eq!(ev.len(), 1, "{v}");
    assert!(
        ev.iter().all(|e| e["detail"]
            .as_str()
            .is_some_and(|w| w.ends_with(peg_supervisor::processes::SPARE_TOOK_OVER))),
        "{v}"
    );
    assert_eq!(comparable(v), comparable(twin));
    let saved = peg_tests::value_files(&d.join("crashed"));
    assert!(!saved.is_empty(), "no value file saved");
    assert_eq!(
        saved,
        peg_tests::value_files(&d.join("twin")),
        "the value files differ"
    );
    assert!(spares_of(&id).is_empty(), "a spare is left");
}

#[test]
fn warm_spares_are_refused_where_no_agent_process_waits() {
    let dir = tempfile::tempdir().unwrap();
    for extra in [&["--transport", "uds"][..], &["--in-process"][..]] {
        let mut args = vec!["run", "--warm-spares"];
        args.extend_from_slice(extra);
        let o = peg(&args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        let msg = String::from_utf8_lossy(&o.stderr);
        assert!(msg.contains("--warm-spares"), "{msg}");
    }
}
