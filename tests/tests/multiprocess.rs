//! End-to-end: `peg run` one process per role (`docs/processes.md`).
//! The same game gives the same `trajectory_hash` in both layouts; every
//! game leaves nothing in `/dev/shm` (nor `/tmp/iceoryx2`), whether it ends,
//! fails, is stopped or is killed; bad agent binaries give clear errors;
//! `peg ctl status` lists the processes of a running game.
//!
//! Every test names its own game ids, so the tests run in parallel.

use peg_tests::{assert_clean, bin, game_id, json, peg, stderr, untimed, value_files};
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The modes whose layouts must agree.
const MODES: &[&str] = &["single", "single-learn", "pe", "pe-learn"];
const SEEDS: &[u64] = &[1, 2, 3];

#[test]
fn both_layouts_give_the_same_game_for_every_mode_and_seed() {
    let dir = tempfile::tempdir().unwrap();
    for mode in MODES {
        let learns = mode.ends_with("-learn");
        for seed in SEEDS {
            // Learning modes play twice per layout, each into its own
            // --values folder: the first from new values, the second from
            // the first's saved ones; both layouts must save the same bytes.
            for round in 0..if learns { 2 } else { 1 } {
                same_game(dir.path(), mode, *seed, round, learns);
            }
        }
    }
}

fn same_game(dir: &Path, mode: &str, seed: u64, round: u32, learns: bool) {
    let s = seed.to_string();
    let game = game_id(&format!("same-{mode}-{seed}-{round}"));
    let (vm, vi) = (format!("multi-{mode}-{seed}"), format!("in-{mode}-{seed}"));
    let mut multi_args = vec![
        "run", "--mode", mode, "--seed", &s, "--json", "--game", &game,
    ];
    let mut in_args = vec![
        "run",
        "--mode",
        mode,
        "--seed",
        &s,
        "--json",
        "--in-process",
    ];
    if learns {
        multi_args.extend(["--values", &vm]);
        in_args.extend(["--values", &vi]);
    }
    let multi = json(&peg(&multi_args, dir), "multi-process");
    assert_clean(&game);
    let inproc = json(&peg(&in_args, dir), "in process");
    let (mode, seed) = (format!("{mode} round {round}"), seed);
    assert_eq!(
        multi["trajectory_hash"], inproc["trajectory_hash"],
        "mode {mode} seed {seed}"
    );
    assert_eq!(
        untimed(multi.clone()),
        untimed(inproc),
        "mode {mode} seed {seed}"
    );
    for (role, a) in multi["agents"].as_object().unwrap() {
        assert!(
            a["decision_us"]["p50"].as_f64().unwrap() > 0.0,
            "{role}: the agent process reports its decision time: {a}"
        );
    }
    if learns {
        let (m, i) = (value_files(&dir.join(&vm)), value_files(&dir.join(&vi)));
        assert_eq!(
            m.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
            i.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
            "mode {mode} seed {seed}: the same value files"
        );
        assert!(m == i, "mode {mode} seed {seed}: value files differ");
    }
}

#[test]
fn a_bad_value_file_is_refused_before_any_process_starts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |game: &str| {
        peg(
            &[
                "run", "--preset", "sim5", "--values", "v", "--json", "--game", game,
            ],
            d,
        )
    };
    let first = game_id("values-ok");
    json(&run(&first), "first learning game");
    assert_clean(&first);
    let file = d.join("v/rover.values");
    let mut bytes = std::fs::read(&file).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 0x40;
    std::fs::write(&file, &bytes).unwrap();
    let game = game_id("values-bad");
    let o = run(&game);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("checksum"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    assert_eq!(std::fs::read(&file).unwrap(), bytes, "the file was kept");
    assert_clean(&game);
}

#[test]
fn two_games_at_once_never_meet() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (game_id("twin-a"), game_id("twin-b"));
    let start = |g: &str, seed: &str| {
        Command::new(bin("peg"))
            .args(["run", "--json", "--seed", seed, "--game", g])
            .current_dir(dir.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (pa, pb) = (start(&a, "1"), start(&b, "2"));
    let (oa, ob) = (
        pa.wait_with_output().unwrap(),
        pb.wait_with_output().unwrap(),
    );
    let (ja, jb) = (json(&oa, "game a"), json(&ob, "game b"));
    let single = |seed: &str| {
        json(
            &peg(
                &["run", "--json", "--in-process", "--seed", seed],
                dir.path(),
            ),
            "in process",
        )["trajectory_hash"]
            .clone()
    };
    assert_eq!(ja["trajectory_hash"], single("1"));
    assert_eq!(jb["trajectory_hash"], single("2"));
    assert_clean(&a);
    assert_clean(&b);
}

#[test]
fn the_same_game_id_cannot_run_twice() {
    let dir = tempfile::tempdir().unwrap();
    let game = game_id("dup");
    let mut first = slow_game(&game, dir.path());
    wait_running(&game);
    let o = peg(&["run", "--game", &game], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("already running"), "{}", stderr(&o));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(first.id() as i32, libc::SIGTERM) };
    first.wait().unwrap();
    assert_clean(&game);
}

/// A game slowed down so that tests can act on it while it runs.
fn slow_game(game: &str, cwd: &Path) -> Child {
    Command::new(bin("peg"))
        .args(["run", "--game", game, "--turn-delay-ms", "20"])
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// `peg ctl status --json` once the game runs with all its processes.
fn wait_running(game: &str) -> Value {
    let until = Instant::now() + Duration::from_secs(30);
    loop {
        let o = peg(&["ctl", "--game", game, "status", "--json"], Path::new("."));
        if o.status.success() {
            let v: Value = serde_json::from_slice(&o.stdout).unwrap();
            let procs = v["processes"].as_array().unwrap();
            if procs.len() == 4 && procs.iter().all(|p| p["state"] == "running") {
                return v;
            }
        }
        assert!(
            Instant::now() < until,
            "game {game} never ran: {}",
            stderr(&o)
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn pid_alive(pid: u64) -> bool {
    // Zombies count as gone: they hold no shared memory.
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| !s.contains(") Z "))
        .unwrap_or(false)
}

fn wait_gone(pids: &[u64]) {
    let until = Instant::now() + Duration::from_secs(10);
    while pids.iter().any(|p| pid_alive(*p)) {
        assert!(
            Instant::now() < until,
            "processes {pids:?} outlived the game"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn child_pids(status: &Value) -> Vec<u64> {
    status["processes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["role"] != "supervisor")
        .map(|p| p["pid"].as_u64().unwrap())
        .collect()
}

#[test]
fn ctl_status_lists_the_processes_and_sigterm_stops_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let game = game_id("term");
    let mut peg_run = slow_game(&game, dir.path());
    let st = wait_running(&game);
    assert_eq!(st["game"], game.as_str());
    assert!(st["tick"].is_u64(), "{st}");
    let roles: Vec<&str> = st["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["role"].as_str().unwrap())
        .collect();
    assert_eq!(roles, ["supervisor", "world", "evader", "pursuer"]);
    assert_eq!(
        st["processes"][0]["pid"].as_u64(),
        Some(u64::from(peg_run.id()))
    );
    let human = peg(&["ctl", "--game", &game, "status"], dir.path());
    assert!(human.status.success(), "{}", stderr(&human));
    assert!(String::from_utf8_lossy(&human.stdout).contains("pursuer"));

    // SAFETY: signalling our own child.
    unsafe { libc::kill(peg_run.id() as i32, libc::SIGTERM) };
    let status = peg_run.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    wait_gone(&child_pids(&st));
    assert_clean(&game);
    let o = peg(&["ctl", "--game", &game, "status"], dir.path());
    assert_eq!(o.status.code(), Some(2), "a finished game has no status");
}

#[test]
fn a_killed_game_is_cleaned_up_by_the_next_start() {
    let dir = tempfile::tempdir().unwrap();
    let game = game_id("killed");
    let mut peg_run = slow_game(&game, dir.path());
    let st = wait_running(&game);
    peg_run.kill().unwrap(); // SIGKILL: no chance to clean up
    peg_run.wait().unwrap();
    // Its children die with it (parent-death signal).
    wait_gone(&child_pids(&st));
    // A SIGKILLed supervisor cannot clean up itself; its leftovers are
    // not asserted here, because any `peg run` of a test running in
    // parallel may already have removed them (that is the point).
    let next = game_id("after-kill");
    let o = peg(&["run", "--game", &next, "--json"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_clean(&game);
    assert_clean(&next);
}

fn run_fails(args: &[&str], game: &str, expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    let mut all = vec!["run", "--game", game];
    all.extend_from_slice(args);
    let o = peg(&all, dir.path());
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert!(stderr(&o).contains(expect), "{args:?}: {}", stderr(&o));
    assert!(o.stdout.is_empty(), "{args:?}: no result on stdout");
    assert_clean(game);
}

#[test]
fn bad_agent_binaries_give_clear_errors() {
    let agent = bin("peg-agent").display().to_string();
    run_fails(
        &["--evader-cmd", "/nonexistent/peg-agent"],
        &game_id("missing"),
        "cannot start the evader process `/nonexistent/peg-agent`",
    );
    run_fails(
        &["--pursuer-cmd", "true"],
        &game_id("exits"),
        "the pursuer process `true` exited",
    );
    run_fails(
        &["--world-cmd", "false"],
        &game_id("world-exits"),
        "the world process `false` exited",
    );
    run_fails(
        &["--evader-cmd", &format!("{agent} --protocol 99")],
        &game_id("version"),
        "protocol version 99",
    );
    // A program that runs but never attaches.
    let dir = tempfile::tempdir().unwrap();
    let hang = dir.path().join("hang.sh");
    std::fs::write(&hang, "#!/bin/sh\nexec sleep 30\n").unwrap();
    std::fs::set_permissions(&hang, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let hang = hang.display().to_string();
    run_fails(
        &["--evader-cmd", &hang, "--attach-timeout-ms", "300"],
        &game_id("hangs"),
        &format!("the evader process `{hang}` did not attach within 300 ms"),
    );
}

#[test]
fn a_late_agent_stays_put_and_is_counted() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("short.toml"),
        "name = \"short\"\nmax_ticks = 12\n",
    )
    .unwrap();
    let agent = bin("peg-agent").display().to_string();
    let game = game_id("late");
    // 500 ms against a 10 ms deadline: even a supervisor descheduled for a
    // long while on a loaded machine never sees one of its answers in time.
    let slow = format!("{agent} --delay-ms 500");
    let o = peg(
        &[
            "run",
            "short.toml",
            "--json",
            "--game",
            &game,
            "--pursuer-cmd",
            &slow,
            "--deadline-ms",
            "10",
            // Late, not hung: never restarted for it.
            "--max-missed",
            "0",
        ],
        dir.path(),
    );
    let v = json(&o, "late pursuer");
    let p = &v["agents"]["pursuer"];
    // Each of its answers takes 500 ms against a 10 ms deadline.
    assert!(p["missed_deadlines"].as_u64().unwrap() > 0, "{p}");
    assert_eq!(p["path_length"], 0, "a late agent never moves: {p}");
    assert_eq!(p["restarts"], 0, "{p}");
    assert_clean(&game);
}

/// `peg-world --terrain FILE` (what `peg run` passes so the terrain is
/// built once) refuses a file of the wrong size, naming it, with exit 2.
#[test]
fn the_world_refuses_a_terrain_file_of_the_wrong_size() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), "name = \"s\"\n").unwrap();
    std::fs::write(dir.path().join("t.bin"), [0u8; 10]).unwrap();
    let game = game_id("world-file");
    let o = Command::new(bin("peg-world"))
        .args([
            "--game",
            &game,
            "--scenario",
            "s.toml",
            "--terrain",
            "t.bin",
            "--digest",
        ])
        .arg("0".repeat(64))
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("t.bin: 10 bytes, a 300 x 300 terrain has 540000"),
        "{err}"
    );
    assert_clean(&game);
}

/// A `peg-agent` started by hand, with no game to join, gives up after
/// its attach timeout (exit 2) and leaves nothing in `/dev/shm`.
#[test]
fn a_lone_agent_leaves_nothing_behind() {
    let game = game_id("lone-agent");
    let o = std::process::Command::new(bin("peg-agent"))
        .args([
            "--game",
            &game,
            "--role",
            "evader",
            "--attach-timeout-ms",
            "200",
        ])
        .output()
        .expect("peg-agent runs");
    assert_eq!(o.status.code(), Some(2), "{}", peg_tests::stderr(&o));
    assert!(
        peg_tests::stderr(&o).contains("no terrain"),
        "{}",
        peg_tests::stderr(&o)
    );
    assert_clean(&game);
}

/// peg's own children are started without a fork (`peg_hosts::child`) and
/// set their parent-death signal themselves, told the supervisor's pid: one
/// whose supervisor is already gone when it starts (the pid it is told is
/// not its parent's) stops at once instead of waiting out its attach
/// timeout, and leaves nothing behind.
#[test]
fn a_child_told_of_a_supervisor_that_is_gone_stops_at_once() {
    let game = game_id("orphan-at-start");
    let started = Instant::now();
    let mut agent = Command::new(bin("peg-agent"))
        .args(["--game", &game, "--role", "evader"])
        .args(["--attach-timeout-ms", "60000"])
        // pid 1 is never this test's process, the agent's parent.
        .env(peg_ipc::SUPERVISOR_PID_ENV, "1")
        .stderr(Stdio::piped())
        .spawn()
        .expect("peg-agent runs");
    let status = loop {
        if let Some(s) = agent.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > Duration::from_secs(30) {
            let _ = agent.kill();
            panic!("the agent waited for a supervisor that is gone");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut agent.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "a stop, not a failure: {status:?} {err}");
    assert_clean(&game);
}
