//! End-to-end: agent processes that die or are restarted during a game
//! (`docs/processes.md`, "Restarts"). A restarted agent continues from the
//! state after its last answer, so the game equals its uninterrupted twin
//! bit for bit (trajectory_hash, violations, value files); `restarts`
//! counts it; an agent that keeps dying ends the game with a clear error.
//! Every game leaves nothing in `/dev/shm`.

use peg_tests::{assert_clean, bin, peg};
use serde_json::Value;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn game_id(name: &str) -> String {
    format!("r{}-{name}", std::process::id())
}

fn json(o: &Output, what: &str) -> Value {
    assert!(
        o.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("JSON result")
}

/// The result without times and restart counts (what must equal the twin's).
fn comparable(mut v: Value) -> Value {
    for (_, a) in v["agents"].as_object_mut().unwrap().iter_mut() {
        let a = a.as_object_mut().unwrap();
        a.remove("decision_us");
        a.remove("restarts");
    }
    v
}

fn restarts(v: &Value, role: &str) -> u64 {
    v["agents"][role]["restarts"].as_u64().unwrap()
}

fn agent_cmd(extra: &str) -> String {
    format!("{} {extra}", bin("peg-agent").display())
}

/// Ticks spread over a game, from a fixed seed (no clock): the crash
/// lands at different points of the decision's state (fresh, mid-game,
/// after wetting and learning updates).
fn crash_ticks(n: usize) -> Vec<u32> {
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            1 + (x % 300) as u32
        })
        .collect()
}

#[test]
fn a_crashed_evader_is_restarted_and_the_game_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    for (seed, tick) in [1u32, 2].into_iter().zip(crash_ticks(2)) {
        let seed = seed.to_string();
        let twin_id = game_id(&format!("pe-twin-{seed}"));
        let twin = json(
            &peg(
                &[
                    "run", "--mode", "pe", "--seed", &seed, "--json", "--game", &twin_id,
                ],
                dir.path(),
            ),
            "twin",
        );
        let ticks = twin["ticks"].as_u64().unwrap() as u32;
        let tick = 1 + tick % ticks.saturating_sub(5).max(1);
        let id = game_id(&format!("pe-crash-{seed}"));
        let cmd = agent_cmd(&format!("--crash-at-tick {tick}"));
        let crashed = json(
            &peg(
                &[
                    "run",
                    "--mode",
                    "pe",
                    "--seed",
                    &seed,
                    "--json",
                    "--game",
                    &id,
                    "--evader-cmd",
                    &cmd,
                ],
                dir.path(),
            ),
            "crashed",
        );
        assert_eq!(restarts(&crashed, "evader"), 1, "seed {seed} tick {tick}");
        assert_eq!(restarts(&crashed, "pursuer"), 0);
        assert_eq!(
            comparable(crashed),
            comparable(twin),
            "seed {seed} tick {tick}"
        );
        assert_clean(&twin_id);
        assert_clean(&id);
    }
}

#[test]
fn crashed_learners_save_the_same_values() {
    let dir = tempfile::tempdir().unwrap();
    let (va, vb) = (dir.path().join("a"), dir.path().join("b"));
    let (twin_id, id) = (game_id("learn-twin"), game_id("learn-crash"));
    let twin = json(
        &peg(
            &[
                "run",
                "--mode",
                "pe-learn",
                "--json",
                "--game",
                &twin_id,
                "--values",
                va.to_str().unwrap(),
            ],
            dir.path(),
        ),
        "twin",
    );
    let ticks = crash_ticks(3);
    let (e, p) = (
        agent_cmd(&format!("--crash-at-tick {}", ticks[0].min(100))),
        agent_cmd(&format!("--crash-at-tick {}", ticks[2].min(100))),
    );
    let crashed = json(
        &peg(
            &[
                "run",
                "--mode",
                "pe-learn",
                "--json",
                "--game",
                &id,
                "--values",
                vb.to_str().unwrap(),
                "--evader-cmd",
                &e,
                "--pursuer-cmd",
                &p,
            ],
            dir.path(),
        ),
        "crashed",
    );
    assert_eq!(restarts(&crashed, "evader"), 1);
    assert_eq!(restarts(&crashed, "pursuer"), 1);
    assert_eq!(comparable(crashed), comparable(twin));
    for f in ["evader.values", "pursuer.values"] {
        assert_eq!(
            std::fs::read(va.join(f)).unwrap(),
            std::fs::read(vb.join(f)).unwrap(),
            "{f}"
        );
    }
    assert_clean(&twin_id);
    assert_clean(&id);
}

#[test]
fn an_agent_that_keeps_dying_ends_the_game_with_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let id = game_id("doomed");
    let cmd = agent_cmd("--crash-at-tick 5 --crash-on-resume");
    let o = peg(
        &[
            "run",
            "--mode",
            "pe",
            "--game",
            &id,
            "--max-restarts",
            "2",
            "--evader-cmd",
            &cmd,
        ],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "a failed game exits 1: {err}");
    assert!(err.contains("evader") && err.contains("giving up"), "{err}");
    assert!(err.contains("allows 2 restarts"), "{err}");
    assert_clean(&id);
}

/// `peg ctl --game ID status --json`, or `None` before the game answers.
fn status(id: &str) -> Option<Value> {
    let o = Command::new(bin("peg"))
        .args(["ctl", "--game", id, "status", "--json"])
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| serde_json::from_slice(&o.stdout).ok())
        .flatten()
}

/// Starts a slowed game, waits until it passed tick 10, acts on it with
/// `act(id, status)`, and returns its result.
fn live_game(name: &str, act: impl FnOnce(&str, &Value)) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let id = game_id(name);
    let child = Command::new(bin("peg"))
        .args([
            "run",
            "--mode",
            "pe",
            "--json",
            "--turn-delay-ms",
            "5",
            "--game",
            &id,
        ])
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        assert!(Instant::now() < until, "game {id} never reached tick 10");
        if let Some(s) = status(&id)
            && s["tick"].as_u64().unwrap_or(0) >= 10
        {
            act(&id, &s);
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let out = child.wait_with_output().unwrap();
    let v = json(&out, name);
    assert_clean(&id);
    v
}

fn twin() -> Value {
    let dir = tempfile::tempdir().unwrap();
    let id = game_id("live-twin");
    let v = json(
        &peg(
            &["run", "--mode", "pe", "--json", "--game", &id],
            dir.path(),
        ),
        "twin",
    );
    assert_clean(&id);
    v
}

#[test]
fn a_sigkilled_evader_is_restarted_and_the_game_is_unchanged() {
    let v = live_game("sigkill", |_, s| {
        let pid = s["processes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["role"] == "evader")
            .unwrap()["pid"]
            .as_u64()
            .unwrap();
        let ok = Command::new("kill")
            .args(["-KILL", &pid.to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
    });
    assert_eq!(restarts(&v, "evader"), 1);
    assert_eq!(comparable(v), comparable(twin()));
}

#[test]
fn peg_ctl_restart_restarts_at_a_tick_boundary() {
    let v = live_game("ctl-restart", |id, _| {
        let o = Command::new(bin("peg"))
            .args(["ctl", "--game", id, "restart", "pursuer"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    });
    assert_eq!(restarts(&v, "pursuer"), 1);
    assert_eq!(restarts(&v, "evader"), 0);
    assert_eq!(comparable(v), comparable(twin()));
}
