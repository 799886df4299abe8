//! End-to-end: agent processes that die or are restarted during a game
//! (`docs/processes.md`, "Restarts"). A restarted agent continues from the
//! state after its last answer, so the game equals its uninterrupted twin
//! bit for bit (trajectory_hash, violations, value files); `restarts`
//! counts it; an agent that keeps dying ends the game with a clear error.
//! Every game leaves nothing in `/dev/shm` (nor a socket folder). The
//! agents' faults are played over both transports (`TRANSPORTS`); the
//! world's, over iceoryx2, the one transport with a world process.

use peg_tests::{
    TRANSPORTS, agent_cmd, alive, assert_clean, bin, comparable, game_id, json, peg, pid_of, signal,
};
use serde_json::Value;

/// `peg ctl --game ID ARGS...` on a running game; it must succeed.
fn ctl(id: &str, args: &[&str]) {
    let mut all = vec!["ctl", "--game", id];
    all.extend_from_slice(args);
    let o = peg(&all, std::path::Path::new("."));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn restarts(v: &Value, role: &str) -> u64 {
    v["agents"][role]["restarts"].as_u64().unwrap()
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
        for t in TRANSPORTS {
            crashed_evader(dir.path(), seed, tick, t);
        }
    }
}

fn crashed_evader(dir: &std::path::Path, seed: u32, tick: u32, transport: &str) {
    {
        let seed = seed.to_string();
        let twin_id = game_id(&format!("pe-twin-{seed}-{transport}"));
        let twin = json(
            &peg(
                &[
                    "run", "--mode", "pe", "--seed", &seed, "--json", "--game", &twin_id,
                ],
                dir,
            ),
            "twin",
        );
        let ticks = twin["ticks"].as_u64().unwrap() as u32;
        let tick = 1 + tick % ticks.saturating_sub(5).max(1);
        let id = game_id(&format!("pe-crash-{seed}-{transport}"));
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
                    "--transport",
                    transport,
                    "--evader-cmd",
                    &cmd,
                ],
                dir,
            ),
            "crashed",
        );
        assert_eq!(
            restarts(&crashed, "evader"),
            1,
            "{transport}: seed {seed} tick {tick}"
        );
        assert_eq!(restarts(&crashed, "pursuer"), 0);
        assert_eq!(
            comparable(crashed),
            comparable(twin),
            "{transport}: seed {seed} tick {tick}"
        );
        assert_clean(&twin_id);
        assert_clean(&id);
    }
}

/// Kills the evader, then the pursuer, at ticks drawn per seed, in
/// `pe-learn` games over several seeds: every game equals its
/// uninterrupted twin, result and saved value files byte for byte.
#[test]
fn crashed_learners_save_the_same_values() {
    let ticks = crash_ticks(12);
    for (k, seed) in ["1", "2", "3", "4", "5", "6"].into_iter().enumerate() {
        // Each seed over one transport, in turn.
        let transport = TRANSPORTS[k % TRANSPORTS.len()];
        let dir = tempfile::tempdir().unwrap();
        let (va, vb) = (dir.path().join("a"), dir.path().join("b"));
        let (twin_id, id) = (
            game_id(&format!("learn-twin-{seed}")),
            game_id(&format!("learn-crash-{seed}")),
        );
        let run = |id: &str, values: &std::path::Path, extra: &[&str]| {
            let mut args = vec![
                "run",
                "--mode",
                "pe-learn",
                "--seed",
                seed,
                "--json",
                "--game",
                id,
                "--values",
                values.to_str().unwrap(),
                "--transport",
                transport,
            ];
            args.extend_from_slice(extra);
            json(&peg(&args, dir.path()), id)
        };
        let twin = run(&twin_id, &va, &[]);
        let last = twin["ticks"].as_u64().unwrap() as u32;
        // The evader first, the pursuer later, both before the end.
        let te = 1 + ticks[2 * k] % (last / 2).max(1);
        let tp = te + 1 + ticks[2 * k + 1] % (last - te).saturating_sub(2).max(1);
        let (e, p) = (
            agent_cmd(&format!("--crash-at-tick {te}")),
            agent_cmd(&format!("--crash-at-tick {tp}")),
        );
        let crashed = run(&id, &vb, &["--evader-cmd", &e, "--pursuer-cmd", &p]);
        let what = format!("{transport}: seed {seed}, evader killed at {te}, pursuer at {tp}");
        assert_eq!(restarts(&crashed, "evader"), 1, "{what}");
        assert_eq!(restarts(&crashed, "pursuer"), 1, "{what}");
        assert_eq!(
            crashed["events"].as_array().map(Vec::len),
            Some(2),
            "{what}"
        );
        assert_eq!(comparable(crashed), comparable(twin), "{what}");
        for f in ["evader.values", "pursuer.values"] {
            assert_eq!(
                std::fs::read(va.join(f)).unwrap(),
                std::fs::read(vb.join(f)).unwrap(),
                "{what}: {f}"
            );
        }
        assert_clean(&twin_id);
        assert_clean(&id);
    }
}

#[test]
fn an_agent_that_keeps_dying_ends_the_game_with_an_error() {
    // The error names the agent that keeps dying, also when it is the
    // second one asked: at tick 7 of this game the evader and the pursuer
    // decide in the same turn, the evader first.
    for (role, tick) in [("evader", 5), ("pursuer", 7)] {
        for t in TRANSPORTS {
            keeps_dying(role, tick, t);
        }
    }
}

fn keeps_dying(role: &str, tick: u32, transport: &str) {
    let dir = tempfile::tempdir().unwrap();
    let id = game_id(&format!("doomed-{role}-{transport}"));
    let flag = format!("--{role}-cmd");
    let cmd = agent_cmd(&format!("--crash-at-tick {tick} --crash-on-resume"));
    let o = peg(
        &[
            "run",
            "--mode",
            "pe",
            "--game",
            &id,
            "--max-restarts",
            "2",
            "--transport",
            transport,
            &flag,
            &cmd,
        ],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "a failed game exits 1: {err}");
    assert!(err.contains(&format!("the {role} is lost")), "{err}");
    assert!(err.contains(&format!("the {role} process")), "{err}");
    assert!(err.contains("giving up"), "{err}");
    assert!(err.contains("allows 2 restarts"), "{err}");
    assert_clean(&id);
}

/// Starts a slowed game over `transport`, waits until it passed tick 10,
/// acts on it with `act(id, status)`, and returns its result; none of its
/// processes is left running.
fn live_game(name: &str, transport: &str, act: impl FnOnce(&str, &Value)) -> Value {
    let id = game_id(&format!("{name}-{transport}"));
    let args = [
        "--mode",
        "pe",
        "--turn-delay-ms",
        "5",
        "--transport",
        transport,
    ];
    let (v, pids, _dir) = peg_tests::live_game(&id, &args, 10, act);
    assert!(pids.iter().all(|&p| !alive(p)), "{name}: a process is left");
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
    let twin = comparable(twin());
    for t in TRANSPORTS {
        let v = live_game("sigkill", t, |_, s| signal(pid_of(s, "evader"), "-KILL"));
        assert_eq!(restarts(&v, "evader"), 1, "{t}");
        assert_eq!(comparable(v), twin, "{t}");
    }
}

#[test]
fn peg_ctl_restart_restarts_at_a_tick_boundary() {
    let twin = comparable(twin());
    for t in TRANSPORTS {
        let v = live_game("ctl-restart", t, |id, _| {
            ctl(id, &["restart", "pursuer"]);
        });
        assert_eq!(restarts(&v, "pursuer"), 1, "{t}");
        assert_eq!(restarts(&v, "evader"), 0, "{t}");
        assert_eq!(comparable(v), twin, "{t}");
    }
}

#[test]
fn a_stopped_agent_misses_its_deadlines_and_is_restarted() {
    for t in TRANSPORTS {
        stopped_agent(t);
    }
}

fn stopped_agent(transport: &str) {
    let id = game_id(&format!("sigstop-{transport}"));
    let (v, pids, _dir) = peg_tests::live_game(
        &id,
        &[
            "--mode",
            "pe",
            "--turn-delay-ms",
            "2",
            "--deadline-ms",
            "100",
            "--max-missed",
            "3",
            "--transport",
            transport,
        ],
        10,
        |_, s| signal(pid_of(s, "evader"), "-STOP"),
    );
    let e = &v["agents"]["evader"];
    assert_eq!(e["missed_deadlines"], 3, "{v}");
    assert_eq!(e["restarts"], 1, "{v}");
    let events = v["events"].as_array().expect("events");
    assert_eq!(events.len(), 1, "{v}");
    assert_eq!(events[0]["event"], "hang_restart");
    assert_eq!(events[0]["role"], "evader");
    assert!(["reached", "captured", "timeout"].contains(&v["outcome"].as_str().unwrap()));
    assert!(pids.iter().all(|&p| !alive(p)), "a process is left");
    assert_clean(&id);
}

#[test]
fn a_killed_world_is_restarted_and_the_game_is_unchanged() {
    let id = game_id("world-kill");
    let (v, pids, _dir) = peg_tests::live_game(
        &id,
        &["--mode", "pe", "--turn-delay-ms", "5"],
        10,
        |_, s| signal(pid_of(s, "world"), "-KILL"),
    );
    assert_eq!(v["world_restarts"], 1, "{v}");
    assert_eq!(v["events"][0]["event"], "world_restart", "{v}");
    let mut c = comparable(v);
    c.as_object_mut().unwrap().remove("world_restarts");
    assert_eq!(c, comparable(twin()));
    assert!(pids.iter().all(|&p| !alive(p)), "a process is left");
    assert_clean(&id);
}

#[test]
fn a_hostile_agent_is_refused_move_by_move_and_the_game_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let id = game_id("hostile");
    let hostile = bin("peg-hostile-agent").display().to_string();
    let o = peg(
        &[
            "run",
            "--mode",
            "pe",
            "--json",
            "--game",
            &id,
            "--out",
            "out",
            "--pursuer-cmd",
            &hostile,
        ],
        dir.path(),
    );
    let v = json(&o, "hostile");
    let p = &v["agents"]["pursuer"];
    assert_eq!(p["path_length"], 0, "{v}");
    assert_eq!(p["missed_deadlines"], 0, "{v}");
    assert_eq!(p["restarts"], 0, "{v}");
    // Every decision of the pursuer was refused: its replay shows each one.
    let replay = std::fs::read_to_string(dir.path().join("out/replay.jsonl")).unwrap();
    let mut decided = 0;
    let mut reasons = std::collections::BTreeSet::new();
    for line in replay.lines() {
        let t: Value = serde_json::from_str(line).unwrap();
        if t["type"] != "tick" || t["kinds"]["pursuer"] == "pause" {
            continue;
        }
        decided += 1;
        let r = &t["rejected"]["pursuer"];
        assert!(r.is_object(), "tick {} not refused: {t}", t["tick"]);
        reasons.insert(r["reason"].as_str().unwrap().to_string());
    }
    assert!(decided > 20, "{decided} decisions");
    assert_eq!(p["rejected_moves"], decided, "{v}");
    for r in [
        "not_adjacent",
        "wrong_tick",
        "malformed",
        "implausible_violations",
    ] {
        assert!(reasons.contains(r), "no {r} among {reasons:?}");
    }
    // The evader played on and the game ended normally.
    assert!(
        ["reached", "timeout"].contains(&v["outcome"].as_str().unwrap()),
        "{v}"
    );
    assert_clean(&id);
}

#[test]
fn peg_ctl_replace_swaps_the_pursuer_for_greedy_and_the_replay_shows_it() {
    for t in TRANSPORTS {
        replace_pursuer(t);
    }
}

fn replace_pursuer(transport: &str) {
    let id = game_id(&format!("replace-{transport}"));
    let (v, pids, dir) = peg_tests::live_game(
        &id,
        &[
            "--mode",
            "pe",
            "--turn-delay-ms",
            "5",
            "--out",
            "out",
            "--transport",
            transport,
        ],
        10,
        |id, _| {
            ctl(
                id,
                &["replace", "pursuer", "--cmd", "peg-agent --policy greedy"],
            );
        },
    );
    let events = v["events"].as_array().expect("events");
    assert_eq!(events.len(), 1, "{v}");
    let e = &events[0];
    assert_eq!(e["event"], "replace");
    assert_eq!(e["role"], "pursuer");
    assert!(
        e["cmd"]
            .as_str()
            .unwrap()
            .ends_with("peg-agent --policy greedy"),
        "{e}"
    );
    let at = e["tick"].as_u64().unwrap();
    assert!(at > 10, "{e}");
    assert_eq!(v["agents"]["pursuer"]["restarts"], 1);
    // The replay has the event line right before the line of its tick, and
    // the pursuer's steps from then on are greedy ones.
    let replay = std::fs::read_to_string(dir.path().join("out/replay.jsonl")).unwrap();
    let lines: Vec<Value> = replay
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let k = lines
        .iter()
        .position(|l| l["type"] == "event")
        .expect("an event line");
    assert_eq!(lines[k]["event"], "replace");
    assert_eq!(lines[k + 1]["type"], "tick");
    assert_eq!(lines[k + 1]["tick"], at);
    let kinds = |from: usize, to: usize| -> Vec<String> {
        lines[from..to]
            .iter()
            .filter(|l| l["type"] == "tick")
            .map(|l| l["kinds"]["pursuer"].as_str().unwrap().to_string())
            .filter(|k| k != "pause")
            .collect()
    };
    assert!(kinds(0, k).iter().any(|k| k == "fuzzy"), "fuzzy before");
    assert!(
        kinds(k + 1, lines.len()).iter().all(|k| k == "greedy"),
        "greedy after"
    );
    // The replay is played again in one process, the pursuer's player
    // swapped for a greedy one at the same tick: the same game.
    let o = peg(&["replay", "out/replay.jsonl", "--check"], dir.path());
    assert!(
        o.status.success(),
        "{}{}",
        peg_tests::stdout(&o),
        peg_tests::stderr(&o)
    );
    // (Without the swap the pursuer's later kinds would be fuzzy, not
    // greedy, and the check would fail.) An edited end line is found.
    let mut lines: Vec<&str> = replay.lines().collect();
    let end = lines.pop().unwrap().to_string();
    let hash = v["trajectory_hash"].as_str().unwrap();
    let bad = end.replace(hash, &"0".repeat(hash.len()));
    assert_ne!(bad, end);
    lines.push(&bad);
    std::fs::write(dir.path().join("edited.jsonl"), lines.join("\n") + "\n").unwrap();
    let o = peg(&["replay", "edited.jsonl", "--check"], dir.path());
    assert_eq!(o.status.code(), Some(1), "{}", peg_tests::stderr(&o));
    assert!(pids.iter().all(|&p| !alive(p)), "a process is left");
    assert_clean(&id);
}

/// An agent that answers and then dies must not cut the other agent's
/// turn short: the pursuer (slow, 30 ms a decision) still answers in time,
/// the evader is restarted when it is next asked, and the game is its
/// uninterrupted twin's.
#[test]
fn an_agent_dying_after_its_answer_leaves_the_others_turn_alone() {
    for t in TRANSPORTS {
        dying_after_answer(t);
    }
}

fn dying_after_answer(transport: &str) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("short.toml"),
        "name = \"short\"\nmax_ticks = 60\n",
    )
    .unwrap();
    let (twin_id, id) = (
        game_id(&format!("after-twin-{transport}")),
        game_id(&format!("after-answer-{transport}")),
    );
    let twin = json(
        &peg(
            &["run", "short.toml", "--json", "--game", &twin_id],
            dir.path(),
        ),
        "twin",
    );
    let evader = agent_cmd("--crash-at-tick 20 --crash-after-answer");
    let pursuer = agent_cmd("--delay-ms 30");
    let v = json(
        &peg(
            &[
                "run",
                "short.toml",
                "--json",
                "--game",
                &id,
                "--transport",
                transport,
                "--evader-cmd",
                &evader,
                "--pursuer-cmd",
                &pursuer,
            ],
            dir.path(),
        ),
        "crashed after answering",
    );
    assert_eq!(restarts(&v, "evader"), 1, "{v}");
    assert_eq!(v["agents"]["pursuer"]["missed_deadlines"], 0, "{v}");
    assert_eq!(comparable(v), comparable(twin));
    assert_clean(&twin_id);
    assert_clean(&id);
}

/// A replacement that cannot start must not end the game: the previous
/// program takes the seat again from the same state, and says why.
#[test]
fn a_replacement_that_fails_leaves_the_previous_agent_playing() {
    let twin = comparable(twin());
    for t in TRANSPORTS {
        let v = live_game("replace-bogus", t, |id, _| {
            ctl(
                id,
                &["replace", "evader", "--cmd", "peg-agent --policy bogus"],
            );
        });
        let events = v["events"].as_array().expect("events");
        assert_eq!(events.len(), 1, "{t}: {v}");
        assert_eq!(events[0]["event"], "ctl_restart");
        assert!(
            events[0]["detail"].as_str().unwrap().contains("failed"),
            "{t}: {v}"
        );
        assert!(!events[0]["cmd"].as_str().unwrap().contains("bogus"), "{v}");
        assert_eq!(comparable(v), twin, "{t}");
    }
}

/// SIGSTOP then SIGCONT (a debugger, a laptop lid) of an agent and of the
/// world, for 3 s, mid-game: nobody dies. SIGCONT ends the wait the process
/// was blocked in with an interrupt, which must mean "wait again". With
/// `--max-missed 0` and a deadline longer than the stop, nothing is
/// restarted and the game is its uninterrupted twin's.
#[test]
fn stopping_and_continuing_an_agent_and_the_world_changes_nothing() {
    let id = game_id("stop-cont");
    let (v, pids, dir) = peg_tests::live_game(
        &id,
        &[
            "--mode",
            "pe",
            "--turn-delay-ms",
            "5",
            "--deadline-ms",
            "20000",
            "--max-missed",
            "0",
        ],
        10,
        |_, s| {
            let (evader, world) = (pid_of(s, "evader"), pid_of(s, "world"));
            signal(evader, "-STOP");
            signal(world, "-STOP");
            std::thread::sleep(std::time::Duration::from_secs(3));
            signal(evader, "-CONT");
            signal(world, "-CONT");
        },
    );
    let err = std::fs::read_to_string(dir.path().join("stderr")).unwrap();
    assert_eq!(restarts(&v, "evader"), 0, "{v}\n{err}");
    assert_eq!(restarts(&v, "pursuer"), 0, "{v}\n{err}");
    assert!(v.get("world_restarts").is_none(), "{v}\n{err}");
    assert!(v.get("events").is_none(), "no event: {v}\n{err}");
    assert_eq!(v["agents"]["evader"]["missed_deadlines"], 0, "{v}");
    assert_eq!(comparable(v), comparable(twin()));
    assert!(pids.iter().all(|&p| !alive(p)), "a process is left");
    assert_clean(&id);
}

/// A restarted agent that dies before its hello (`--die-before-hello`, a
/// SIGKILL with its node and ports open) is one more crash: restarted
/// again, and the game is its uninterrupted twin's. When the crashes pass
/// `--max-restarts`, the game ends naming the policy.
#[test]
fn a_restarted_agent_that_dies_before_it_attaches_is_restarted_again() {
    for t in TRANSPORTS {
        dies_before_attach(t);
    }
}

fn dies_before_attach(transport: &str) {
    let dir = tempfile::tempdir().unwrap();
    let deaths = dir.path().join("deaths");
    let (twin_id, id) = (
        game_id(&format!("attach-twin-{transport}")),
        game_id(&format!("attach-death-{transport}")),
    );
    let twin = json(
        &peg(
            &["run", "--mode", "pe", "--json", "--game", &twin_id],
            dir.path(),
        ),
        "twin",
    );
    std::fs::write(&deaths, "1").unwrap();
    let evader = agent_cmd(&format!(
        "--crash-at-tick 20 --die-before-hello {}",
        deaths.display()
    ));
    let o = peg(
        &[
            "run",
            "--mode",
            "pe",
            "--json",
            "--game",
            &id,
            "--max-restarts",
            "3",
            "--transport",
            transport,
            "--evader-cmd",
            &evader,
        ],
        dir.path(),
    );
    let v = json(&o, "died before its hello");
    assert_eq!(std::fs::read_to_string(&deaths).unwrap(), "0");
    assert_eq!(restarts(&v, "evader"), 2, "{v}");
    let events = v["events"].as_array().expect("events");
    assert_eq!(events.len(), 2, "{v}");
    assert!(events.iter().all(|e| e["event"] == "crash_restart"), "{v}");
    let detail = events[1]["detail"].as_str().unwrap();
    assert!(detail.contains("before it attached"), "{detail}");
    assert_eq!(comparable(v), comparable(twin));
    assert_clean(&twin_id);
    assert_clean(&id);

    // Every restart dies so: the 3rd crash passes --max-restarts 2.
    let id = game_id(&format!("attach-doomed-{transport}"));
    std::fs::write(&deaths, "10").unwrap();
    let o = peg(
        &[
            "run",
            "--mode",
            "pe",
            "--game",
            &id,
            "--max-restarts",
            "2",
            "--transport",
            transport,
            "--evader-cmd",
            &evader,
        ],
        dir.path(),
    );
    let err = peg_tests::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "a failed game exits 1: {err}");
    assert!(err.contains("before it attached"), "{err}");
    assert!(err.contains("giving up"), "{err}");
    assert!(err.contains("allows 2 restarts"), "{err}");
    assert_eq!(std::fs::read_to_string(&deaths).unwrap(), "8", "2 deaths");
    assert_clean(&id);
}

/// A supervisor killed with SIGKILL cannot clean up: its world and agents
/// notice its death at once (parent-death signal), leave, and the last one
/// out removes the game's domain. Within 1 s nothing of the game is left.
#[test]
fn a_sigkilled_supervisor_leaves_nothing_behind() {
    let id = game_id("supervisor-kill");
    let mut game = peg_tests::StartedGame::start(&id, &["--mode", "pe", "--turn-delay-ms", "5"]);
    let s = game.at_tick(10);
    let mut pids = Vec::new();
    peg_tests::collect_pids(&s, &mut pids);
    assert_eq!(pids.len(), 4, "supervisor, world and two agents: {s}");
    let domain = peg_ipc::Domain::new(&id).unwrap();
    assert!(!domain.leftovers().is_empty(), "the game has its domain");
    game.child.kill().unwrap();
    let killed = std::time::Instant::now();
    game.child.wait().unwrap();
    let gone = loop {
        let left = domain.leftovers();
        let live: Vec<u32> = pids
            .iter()
            .copied()
            .filter(|&p| peg_tests::running(p))
            .collect();
        if left.is_empty() && live.is_empty() {
            break killed.elapsed();
        }
        assert!(
            killed.elapsed() < std::time::Duration::from_secs(1),
            "1 s after the SIGKILL: left {left:?}, running {live:?}\n{}",
            game.stderr()
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    eprintln!("nothing left {} ms after the SIGKILL", gone.as_millis());
    assert_clean(&id);
}
