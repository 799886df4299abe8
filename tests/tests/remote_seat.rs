//! End-to-end: remote seats (`peg run --transport zenoh --remote ROLE`,
//! `docs/processes.md`, "Remote seats"). The supervisor starts no process
//! for a remote seat; the test plays the agent's own host: it starts
//! `peg-agent --connect ... --keep-seat` itself and, as a process manager
//! would, starts it again when it dies. The game is the in-process one
//! across a crash of the far process, a `peg ctl restart` of its seat,
//! games in a row on one far process and a supervisor killed in between.

use peg_tests::{
    StartedGame, assert_no_leftovers, bin, free_endpoint, game_id, json, peg, running, signal,
    status, stderr,
};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The game's trajectory hash when played in process.
fn in_process_hash(base: &[&str], dir: &std::path::Path) -> serde_json::Value {
    let o = peg(
        &[&["run"][..], base, &["--in-process", "--json"]].concat(),
        dir,
    );
    json(&o, "in process")["trajectory_hash"].clone()
}

/// `peg run` arguments: `base`, over zenoh at `endpoint`, `role`'s seat
/// remote.
fn remote_args<'a>(base: &[&'a str], endpoint: &'a str, role: &'a str) -> Vec<&'a str> {
    [
        base,
        &["--transport", "zenoh", "--listen", endpoint],
        &["--remote", role, "--seat-wait-ms", "20000"],
    ]
    .concat()
}

/// `peg-agent` for `role` of `game` at `endpoint`, with `extra` options.
fn far_agent(game: &str, role: &str, endpoint: &str, extra: &[&str]) -> Child {
    Command::new(bin("peg-agent"))
        .args(["--game", game, "--role", role, "--transport", "zenoh"])
        .args(["--connect", endpoint, "--attach-timeout-ms", "2000"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// The finished game's output.
fn finished(mut g: StartedGame) -> Output {
    let status = g.child.wait().unwrap();
    Output {
        status,
        stdout: std::fs::read(g.dir.path().join("stdout")).unwrap(),
        stderr: std::fs::read(g.dir.path().join("stderr")).unwrap(),
    }
}

/// The far host's process crashes mid-game (`--crash-at-tick`: exit 3);
/// the test, as that host's process manager, starts it again; the new
/// process joins the seat and is sent the game's state: one crash restart
/// recorded, and the game is the in-process one.
#[test]
fn a_remote_seat_is_refilled_by_its_own_host_after_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let game = game_id("remote-crash");
    let endpoint = free_endpoint();
    let base = ["--preset", "sim10", "--seed", "2"];
    let args = remote_args(&base, &endpoint, "evader");
    let g = StartedGame::start(&game, &args);
    // The far host's manager: start the agent again whenever it fails,
    // until one ends well (its game over).
    let mut starts = 0;
    loop {
        let mut agent = far_agent(&game, "evader", &endpoint, &["--crash-at-tick", "25"]);
        starts += 1;
        let st = agent.wait().unwrap();
        if st.success() {
            break;
        }
        assert!(starts == 1 && st.code() == Some(3), "start {starts}: {st}");
    }
    assert_eq!(starts, 2, "one crash, one start again");
    let out = finished(g);
    let r = json(&out, "remote seat");
    assert_eq!(r["trajectory_hash"], in_process_hash(&base, dir.path()));
    let events = r["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(events[0]["event"], "crash_restart");
    assert_eq!(events[0]["role"], "evader");
    assert!(
        events[0]["detail"]
            .as_str()
            .unwrap()
            .contains("left the seat"),
        "{events:?}"
    );
    assert!(
        stderr(&out).contains("--keep-seat"),
        "the command to run is printed: {}",
        stderr(&out)
    );
    assert_eq!(r["agents"]["evader"]["restarts"], 1, "{r}");
    assert_no_leftovers(&game);
}

/// One `--keep-seat` process on the far host serves games in a row: a
/// plain one; one whose seat `peg ctl restart` lets go mid-game (the same
/// process joins again and continues), where `peg ctl status` shows the
/// seat remote with the far pid and `peg ctl replace` is refused; and one
/// after a supervisor killed with SIGKILL (the far process sees it go and
/// joins the next). SIGTERM then ends it.
#[test]
fn one_keep_seat_process_serves_games_in_a_row_and_a_ctl_restart() {
    let dir = tempfile::tempdir().unwrap();
    let game = game_id("remote-keep");
    let endpoint = free_endpoint();
    let base = ["--preset", "sim10", "--seed", "3"];
    let zenoh = remote_args(&base, &endpoint, "pursuer");
    let want = in_process_hash(&base, dir.path());
    let mut agent = far_agent(&game, "pursuer", &endpoint, &["--keep-seat"]);

    let plain = finished(StartedGame::start(&game, &zenoh));
    assert_eq!(json(&plain, "first game")["trajectory_hash"], want);

    let slow = [&zenoh[..], &["--turn-delay-ms", "10"]].concat();
    let g = StartedGame::start(&game, &slow);
    let s = g.at_tick(20);
    let seat = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["role"] == "pursuer")
        .unwrap()
        .clone();
    assert_eq!(seat["remote"], true, "{s}");
    assert_eq!(seat["pid"], agent.id(), "the far process's pid: {s}");
    let ctl = |args: &[&str]| {
        Command::new(bin("peg"))
            .args(["ctl", "--game", &game])
            .args(args)
            .output()
            .unwrap()
    };
    let replace = ctl(&["replace", "pursuer", "--cmd", "peg-agent"]);
    assert_eq!(replace.status.code(), Some(2), "{}", stderr(&replace));
    assert!(
        stderr(&replace).contains("seat is remote"),
        "{}",
        stderr(&replace)
    );
    let restart = ctl(&["restart", "pursuer"]);
    assert!(restart.status.success(), "{}", stderr(&restart));
    let restarted = finished(g);
    let r = json(&restarted, "restarted seat");
    assert_eq!(r["trajectory_hash"], want);
    let events = r["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(events[0]["event"], "ctl_restart");
    assert!(
        running(agent.id()),
        "the same far process took the seat again"
    );

    // A supervisor killed mid-game: the far process sees it go.
    let mut killed = StartedGame::start(&game, &slow);
    killed.at_tick(5);
    signal(killed.child.id(), "-KILL");
    killed.child.wait().unwrap();
    let after = finished(StartedGame::start(&game, &zenoh));
    assert_eq!(
        json(&after, "after a killed supervisor")["trajectory_hash"],
        want
    );

    signal(agent.id(), "-TERM");
    let until = Instant::now() + Duration::from_secs(15);
    let st = loop {
        if let Some(st) = agent.try_wait().unwrap() {
            break st;
        }
        assert!(
            Instant::now() < until,
            "--keep-seat did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(st.success(), "{st}");
    assert!(status(&game).is_none());
    assert_no_leftovers(&game);
}

/// Nobody takes a remote seat: the game ends (exit 1) once the seat wait
/// is over, saying what to run on the agent's host; bad combinations are
/// refused before anything starts (exit 2).
#[test]
fn an_untaken_remote_seat_and_bad_remote_flags_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let game = game_id("remote-untaken");
    let o = peg(
        &[
            "run",
            "--game",
            &game,
            "--transport",
            "zenoh",
            "--remote",
            "evader",
            "--seat-wait-ms",
            "300",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("no process took the evader's remote seat within"),
        "{e}"
    );
    assert!(e.contains(&format!("--game {game} --role evader")), "{e}");
    assert!(e.contains("--keep-seat"), "{e}");
    assert_no_leftovers(&game);

    for (args, says) in [
        (&["--remote", "evader"][..], "give --transport zenoh"),
        (
            &["--transport", "zenoh", "--remote", "rover"][..],
            "has no rover",
        ),
        (
            &[
                "--transport",
                "zenoh",
                "--remote",
                "evader",
                "--evader-cmd",
                "x",
            ][..],
            "--evader-cmd",
        ),
        (
            &[
                "--transport",
                "zenoh",
                "--remote",
                "evader",
                "--seat-wait-ms",
                "0",
            ][..],
            "--seat-wait-ms",
        ),
        (
            &["--transport", "zenoh", "--remote", "world"][..],
            "expected rover, evader or pursuer",
        ),
    ] {
        let o = peg(&[&["run"][..], args].concat(), dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
    let o = Command::new(bin("peg-agent"))
        .args(["--game", "g", "--role", "evader", "--keep-seat"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--connect"), "{}", stderr(&o));
}
