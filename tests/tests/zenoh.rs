//! End-to-end: `peg run --transport zenoh` (`docs/processes.md`, "zenoh
//! transport"): the same game over zenoh on loopback as in process, at the
//! endpoint `--listen` names; an agent of another game and a second agent
//! for a taken seat are refused without touching the game; bad endpoints
//! and unreachable supervisors are clear errors. Restarts, `peg ctl` and
//! processes that stay are played over zenoh by the suites that go over
//! every transport (`peg_tests::TRANSPORTS`: restarts.rs, series.rs,
//! uds.rs).

use peg_tests::{assert_no_leftovers, bin, free_endpoint, game_id, json, peg, stderr, untimed};
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn the_same_game_over_zenoh_as_in_process() {
    let dir = tempfile::tempdir().unwrap();
    for (mode, seed) in [("pe", 1), ("pe", 4), ("single", 2)] {
        let s = seed.to_string();
        let base = ["run", "--mode", mode, "--seed", &s, "--json"];
        let game = game_id(&format!("zenoh-same-{mode}-{seed}"));
        let endpoint = free_endpoint();
        let args = [
            &base[..],
            &[
                "--transport",
                "zenoh",
                "--listen",
                &endpoint,
                "--game",
                &game,
            ],
        ]
        .concat();
        let over = json(&peg(&args, dir.path()), "zenoh");
        assert_no_leftovers(&game);
        let inproc = json(
            &peg(&[&base[..], &["--in-process"]].concat(), dir.path()),
            "in process",
        );
        let what = format!("mode {mode} seed {seed}");
        assert_eq!(over["trajectory_hash"], inproc["trajectory_hash"], "{what}");
        assert_eq!(untimed(over.clone()), untimed(inproc), "{what}");
        for (role, a) in over["agents"].as_object().unwrap() {
            assert!(
                a["decision_us"]["p50"].as_f64().unwrap() > 0.0,
                "{what}: the {role} process reports its decision time: {a}"
            );
        }
    }
}

/// While a game runs, a second evader for its taken seat and an agent of
/// another game id knock at its endpoint: both are turned away (each
/// says so and fails after its attach timeout), the supervisor logs the
/// refused seat, and the game is the in-process one.
#[test]
fn a_second_agent_for_a_taken_seat_and_another_games_agent_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let game = game_id("zenoh-taken");
    let endpoint = free_endpoint();
    let base = ["run", "--preset", "sim10", "--seed", "3", "--json"];
    let args = [
        &base[..],
        &[
            "--transport",
            "zenoh",
            "--listen",
            &endpoint,
            "--game",
            &game,
            "--turn-delay-ms",
            "5",
        ],
    ]
    .concat();
    let running = Command::new(bin("peg"))
        .args(&args)
        .current_dir(dir.path())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let knock = |game: &str| {
        Command::new(bin("peg-agent"))
            .args(["--game", game, "--role", "evader", "--transport", "zenoh"])
            .args(["--connect", &endpoint, "--attach-timeout-ms", "800"])
            .output()
            .unwrap()
    };
    let taken = knock(&game);
    let other = knock("some-other-game");
    for (o, what) in [(&taken, "taken seat"), (&other, "other game")] {
        assert!(!o.status.success(), "{what}: {}", stderr(o));
        assert!(
            stderr(o).contains("no terrain from the supervisor"),
            "{what}: {}",
            stderr(o)
        );
        assert!(stderr(o).contains(&endpoint), "{what}: {}", stderr(o));
    }
    let done = running.wait_with_output().unwrap();
    assert!(done.status.success(), "{}", stderr(&done));
    assert!(
        stderr(&done).contains("refused a seat: it is taken"),
        "{}",
        stderr(&done)
    );
    let over = json(&done, "zenoh with knocks");
    let inproc = json(
        &peg(&[&base[..], &["--in-process"]].concat(), dir.path()),
        "in process",
    );
    assert_eq!(over["trajectory_hash"], inproc["trajectory_hash"]);
    assert_no_leftovers(&game);
}

#[test]
fn bad_endpoints_and_an_unreachable_supervisor_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        peg(
            &[&["run", "--preset", "sim5"][..], extra].concat(),
            dir.path(),
        )
    };
    for (extra, needle) in [
        (
            &["--transport", "zenoh", "--listen", "127.0.0.1:7447"][..],
            "expected a zenoh TCP endpoint",
        ),
        (
            &["--transport", "zenoh", "--listen", "tcp/127.0.0.1:99999"][..],
            "tcp/HOST:PORT",
        ),
        (
            &["--transport", "uds", "--listen", "tcp/127.0.0.1:7447"][..],
            "give --transport zenoh",
        ),
        (
            &["--listen", "tcp/127.0.0.1:7447"][..],
            "give --transport zenoh",
        ),
        (
            &["--transport", "zenoh", "--in-process"][..],
            "--transport zenoh",
        ),
        (
            &["--transport", "zenoh", "--warm-spares"][..],
            "--warm-spares",
        ),
    ] {
        let o = run(extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{extra:?}: {}", stderr(&o));
    }
    // Two games cannot listen on one endpoint.
    let endpoint = free_endpoint();
    let _holder = std::net::TcpListener::bind(endpoint.trim_start_matches("tcp/")).unwrap();
    let o = run(&["--transport", "zenoh", "--listen", &endpoint]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("listening on {endpoint}")),
        "{}",
        stderr(&o)
    );

    // An agent whose supervisor is not there says where it looked, in time.
    let nobody = free_endpoint();
    let t = std::time::Instant::now();
    let o = Command::new(bin("peg-agent"))
        .args(["--game", "g", "--role", "evader", "--transport", "zenoh"])
        .args(["--connect", &nobody, "--attach-timeout-ms", "500"])
        .output()
        .unwrap();
    assert!(t.elapsed() < Duration::from_secs(10));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains(&format!("connecting to {nobody}")),
        "{}",
        stderr(&o)
    );
    let o = Command::new(bin("peg-agent"))
        .args(["--game", "g", "--role", "evader", "--transport", "zenoh"])
        .args(["--connect", "localhost"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("tcp/HOST:PORT"), "{}", stderr(&o));
}

/// `--terrain-cache DIR`: the first game's agents keep the layers (the
/// second to join may already find the first's copy), the
/// next game's take them from there (only the scenario crosses); a cached
/// copy that does not match its digest is removed, the whole terrain sent
/// after all and kept again; every game is the in-process one.
#[test]
fn agents_with_a_terrain_cache_take_the_layers_from_it_and_check_them() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let agent = format!(
        "{} --terrain-cache {}",
        bin("peg-agent").display(),
        cache.display()
    );
    let base = ["run", "--preset", "sim10", "--seed", "5", "--json"];
    let inproc = json(
        &peg(&[&base[..], &["--in-process"]].concat(), dir.path()),
        "in process",
    );
    let play = |name: &str| {
        let game = game_id(name);
        let o = Command::new(bin("peg"))
            .args(base)
            .args(["--transport", "zenoh", "--game", &game])
            .args(["--evader-cmd", &agent, "--pursuer-cmd", &agent])
            .env("RUST_LOG", "info")
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert_no_leftovers(&game);
        let v = json(&o, name);
        assert_eq!(v["trajectory_hash"], inproc["trajectory_hash"], "{name}");
        stderr(&o)
    };
    let first = play("cache-1");
    let files: Vec<_> = std::fs::read_dir(&cache)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let kept = std::fs::read(&files[0]).unwrap();
    // The two agents share the folder: the one that joins second may
    // already find what the first kept, but one of them got the layers whole.
    let from_cache = |log: &str| log.matches("terrain layers from the cache").count();
    assert!(from_cache(&first) <= 1, "{first}");
    let second = play("cache-2");
    assert_eq!(from_cache(&second), 2, "{second}");
    // A cached copy gone bad: one byte changed, the length kept.
    let mut bad = kept.clone();
    bad[kept.len() / 2] ^= 0xff;
    std::fs::write(&files[0], &bad).unwrap();
    let third = play("cache-3");
    assert!(
        third.contains("joining again without the cached terrain"),
        "{third}"
    );
    assert_eq!(std::fs::read(&files[0]).unwrap(), kept, "kept again, whole");
}
