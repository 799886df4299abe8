//! End-to-end: `peg run --transport uds` (`docs/processes.md`, "UDS
//! transport"). The same game gives the same result over Unix sockets as
//! in process and over iceoryx2; learning games save the same value files;
//! a malformed answer is refused, a dying agent is restarted (the restart
//! suite, `restarts.rs`, plays over both transports); nothing is left in the socket folder or in `/dev/shm`.
//!
//! Every test names its own game ids, so the tests run in parallel.

use peg_tests::{TRANSPORTS, agent_cmd, assert_no_leftovers, game_id, json, peg, stderr, untimed};
use serde_json::Value;
use std::path::Path;

#[test]
fn the_same_game_over_unix_sockets_in_process_and_iceoryx2() {
    let dir = tempfile::tempdir().unwrap();
    for (mode, seed) in [("pe", 1), ("pe", 2), ("pe", 3), ("single", 1)] {
        let s = seed.to_string();
        let base = ["run", "--mode", mode, "--seed", &s, "--json"];
        let (gu, gi) = (
            game_id(&format!("same-uds-{mode}-{seed}")),
            game_id(&format!("same-iox-{mode}-{seed}")),
        );
        let over = |transport: &str, game: &str| {
            let args = [&base[..], &["--transport", transport, "--game", game]].concat();
            let v = json(&peg(&args, dir.path()), transport);
            assert_no_leftovers(game);
            v
        };
        let (over_uds, over_iox) = (over("uds", &gu), over("iceoryx2", &gi));
        let inproc = json(
            &peg(&[&base[..], &["--in-process"]].concat(), dir.path()),
            "in process",
        );
        let what = format!("mode {mode} seed {seed}");
        assert_eq!(
            over_uds["trajectory_hash"], inproc["trajectory_hash"],
            "{what}"
        );
        assert_eq!(
            over_uds["trajectory_hash"], over_iox["trajectory_hash"],
            "{what}"
        );
        assert_eq!(untimed(over_uds.clone()), untimed(inproc), "{what}");
        for (role, a) in over_uds["agents"].as_object().unwrap() {
            assert!(
                a["decision_us"]["p50"].as_f64().unwrap() > 0.0,
                "{what}: the {role} process reports its decision time: {a}"
            );
        }
    }
}

#[test]
fn learning_over_unix_sockets_saves_the_in_process_values() {
    let dir = tempfile::tempdir().unwrap();
    // Twice: from new values, then from the saved ones.
    for round in 0..2 {
        let game = game_id(&format!("learn-{round}"));
        let u = json(
            &peg(
                &[
                    "run",
                    "--mode",
                    "pe-learn",
                    "--seed",
                    "2",
                    "--json",
                    "--values",
                    "vu",
                    "--transport",
                    "uds",
                    "--game",
                    &game,
                ],
                dir.path(),
            ),
            "uds",
        );
        assert_no_leftovers(&game);
        let i = json(
            &peg(
                &[
                    "run",
                    "--mode",
                    "pe-learn",
                    "--seed",
                    "2",
                    "--json",
                    "--values",
                    "vi",
                    "--in-process",
                ],
                dir.path(),
            ),
            "in process",
        );
        assert_eq!(u["trajectory_hash"], i["trajectory_hash"], "round {round}");
        for f in ["evader.values", "pursuer.values"] {
            let a = std::fs::read(dir.path().join("vu").join(f)).unwrap();
            let b = std::fs::read(dir.path().join("vi").join(f)).unwrap();
            assert!(a == b, "round {round}: {f} differs between the layouts");
        }
    }
}

/// `peg run --json --transport TRANSPORT --game GAME FLAG CMD` in `dir`,
/// `CMD` being `peg-agent EXTRA` (`FLAG`: `--evader-cmd` or `--pursuer-cmd`).
fn game_with(dir: &Path, transport: &str, game: &str, flag: &str, extra: &str) -> Value {
    let cmd = agent_cmd(extra);
    let args = [
        "run",
        "--json",
        "--transport",
        transport,
        "--game",
        game,
        flag,
        &cmd,
    ];
    json(&peg(&args, dir), game)
}

#[test]
fn a_malformed_answer_is_refused_and_the_game_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    for t in TRANSPORTS {
        let game = game_id(&format!("garbage-{t}"));
        let r = game_with(dir.path(), t, &game, "--evader-cmd", "--garbage-at-tick 3");
        assert_no_leftovers(&game);
        assert_eq!(r["agents"]["evader"]["rejected_moves"], 1, "{t}: {r}");
        assert_eq!(r["agents"]["pursuer"]["rejected_moves"], 0, "{t}: {r}");
    }
}

#[test]
fn a_dying_agent_is_restarted_and_bad_input_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    // A crash is restarted over sockets too, from the agent's state.
    let game = game_id("crash");
    let v = game_with(
        dir.path(),
        "uds",
        &game,
        "--pursuer-cmd",
        "--crash-at-tick 4",
    );
    assert_eq!(v["agents"]["pursuer"]["restarts"], 1, "{v}");
    let events = v["events"].as_array().expect("events");
    assert_eq!(events[0]["event"], "crash_restart", "{v}");
    assert!(
        events[0]["detail"]
            .as_str()
            .unwrap()
            .contains("exit status: 3"),
        "{v}"
    );
    assert_no_leftovers(&game);

    // A program that is no agent exits before it attaches (exit 2).
    let game = game_id("false");
    let o = peg(
        &[
            "run",
            "--transport",
            "uds",
            "--game",
            &game,
            "--evader-cmd",
            "/bin/false",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("exited (exit status: 1) before it attached"),
        "{}",
        stderr(&o)
    );
    assert_no_leftovers(&game);

    for (args, says) in [
        (
            &["run", "--transport", "uds", "--in-process"][..],
            "--transport uds",
        ),
        (&["run", "--transport", "tcp"][..], "--transport"),
    ] {
        let o = peg(args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{args:?}");
    }
}

#[test]
fn a_late_agent_stays_put_and_is_counted() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("short.toml"),
        "name = \"short\"\nmax_ticks = 12\n",
    )
    .unwrap();
    let game = game_id("late");
    // 1 s against a 100 ms deadline: never in time, even on a loaded machine;
    // and 100 ms leaves the prompt evader room on a loaded CI machine, where
    // 10 ms once cost it a deadline.
    let slow = agent_cmd("--delay-ms 1000");
    let v = json(
        &peg(
            &[
                "run",
                "short.toml",
                "--json",
                "--transport",
                "uds",
                "--game",
                &game,
                "--pursuer-cmd",
                &slow,
                "--deadline-ms",
                "100",
                // Late, not hung: never restarted for it (as over iceoryx2).
                "--max-missed",
                "0",
            ],
            dir.path(),
        ),
        "late pursuer",
    );
    let p = &v["agents"]["pursuer"];
    assert!(p["missed_deadlines"].as_u64().unwrap() > 0, "{p}");
    assert_eq!(p["path_length"], 0, "a late agent never moves: {p}");
    assert_eq!(p["restarts"], 0, "{p}");
    assert_eq!(v["agents"]["evader"]["missed_deadlines"], 0, "{v}");
    assert_no_leftovers(&game);
}
