//! End-to-end: `peg replay --check` on multi-process games whose referee
//! did not take an agent's answer as given (`docs/replay.md`, "Missed
//! deadlines and refused answers"): a late agent (a test hook makes one
//! decision 400 ms long against a 100 ms deadline), over both transports,
//! with and without the hang restart; a hostile agent whose every answer
//! is refused. Each honest replay checks (exit 0), each edited one fails
//! (exit 1) naming the tick, and a format-1 replay with a missed deadline
//! is refused (exit 2).

use peg_tests::{agent_cmd, assert_clean, bin, game_id, json, peg, stderr, stdout};
use serde_json::Value;
use std::path::Path;

/// `peg replay FILE --check` in `dir`.
fn check(dir: &Path, file: &str) -> std::process::Output {
    peg(&["replay", file, "--check"], dir)
}

/// The replay's lines as JSON.
fn lines(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("out/replay.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Writes `lines` as `dir/NAME`.
fn write(dir: &Path, name: &str, lines: &[Value]) {
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(dir.join(name), text).unwrap();
}

fn assert_checks(dir: &Path, what: &str) {
    let o = check(dir, "out/replay.jsonl");
    assert!(o.status.success(), "{what}: {}{}", stdout(&o), stderr(&o));
    assert!(
        stdout(&o).contains("plays again the same"),
        "{}",
        stdout(&o)
    );
}

/// A 60-tick pursuit game whose pursuer takes 400 ms over its decision on
/// tick 10 against a 100 ms deadline: it misses that tick and the next
/// ones, its late answer comes, and it plays on. `extra` adds options.
fn late_game(dir: &Path, id: &str, extra: &[&str]) -> Value {
    std::fs::write(dir.join("short.toml"), "name = \"short\"\nmax_ticks = 60\n").unwrap();
    let slow = agent_cmd("--delay-ms 400 --delay-at-tick 10");
    let mut args = vec![
        "run",
        "short.toml",
        "--json",
        "--game",
        id,
        "--out",
        "out",
        "--pursuer-cmd",
        &slow,
        "--deadline-ms",
        "100",
    ];
    args.extend_from_slice(extra);
    let v = json(&peg(&args, dir), id);
    assert_clean(id);
    v
}

#[test]
fn a_late_agent_is_played_again_exactly() {
    let cases = [
        ("iceoryx2", "0"),
        ("uds", "0"),
        ("iceoryx2", "3"),
        ("uds", "3"),
    ];
    for (transport, max_missed) in cases {
        let what = format!("{transport}, --max-missed {max_missed}");
        let dir = tempfile::tempdir().unwrap();
        let dir = dir.path();
        let id = game_id(&format!("late-{transport}-{max_missed}"));
        let v = late_game(
            dir,
            &id,
            &["--transport", transport, "--max-missed", max_missed],
        );
        let p = &v["agents"]["pursuer"];
        let missed = p["missed_deadlines"].as_u64().unwrap();
        assert!(missed >= 3, "{what}: {p}");
        assert!(p["path_length"].as_u64().unwrap() > 10, "{what}: {p}");
        let lines = lines(dir);
        let late: Vec<u64> = lines
            .iter()
            .filter(|l| l["answered_late"]["pursuer"] == true)
            .map(|l| l["tick"].as_u64().unwrap())
            .collect();
        if max_missed == "3" {
            // Killed at its third miss, before its answer came: the
            // restarted process goes on from the state before tick 11.
            assert_eq!(p["restarts"], 1, "{what}: {v}");
            assert_eq!(v["events"][0]["event"], "hang_restart", "{what}: {v}");
            assert!(late.is_empty(), "{what}: {late:?}");
        } else {
            // The answer to its first decision from tick 11 on (the
            // observation of tick 10) came late.
            assert_eq!(p["restarts"], 0, "{what}: {v}");
            assert!(late.first().is_some_and(|&t| t >= 11), "{what}: {late:?}");
        }
        assert!(
            lines
                .iter()
                .all(|l| l["answered_late"].is_null() || l["kinds"]["pursuer"] == "missed"),
            "{what}: answered_late on a tick not missed"
        );
        assert_checks(dir, &what);

        // An edited position of the late agent is found.
        let k = lines
            .iter()
            .position(|l| l["type"] == "tick" && l["tick"] == 40)
            .unwrap();
        let mut edited = lines.clone();
        let x = edited[k]["positions"]["pursuer"][0].as_i64().unwrap();
        edited[k]["positions"]["pursuer"][0] = (x + 1).into();
        write(dir, "edited.jsonl", &edited);
        let o = check(dir, "edited.jsonl");
        assert_eq!(o.status.code(), Some(1), "{what}: {}", stderr(&o));
        assert!(stderr(&o).contains("at tick 40"), "{}", stderr(&o));

        if let Some(&t) = late.first() {
            // Without its late decision the agent's random stream and
            // memory fall out of step with the live game's, and the
            // re-simulation goes elsewhere: the record is what made it
            // play the same.
            let mut edited = lines.clone();
            let k = edited
                .iter()
                .position(|l| l["tick"] == t && l["type"] == "tick");
            edited[k.unwrap()]
                .as_object_mut()
                .unwrap()
                .remove("answered_late");
            write(dir, "no-late.jsonl", &edited);
            let o = check(dir, "no-late.jsonl");
            assert_eq!(o.status.code(), Some(1), "{what}: {}", stderr(&o));

            // A format-1 replay does not say whether a late answer came.
            let mut old = lines.clone();
            old[0]["format"] = 1.into();
            write(dir, "v1.jsonl", &old);
            let o = check(dir, "v1.jsonl");
            assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
            assert!(
                stderr(&o).contains("does not say whether its late answer came"),
                "{}",
                stderr(&o)
            );
        }
    }
}

#[test]
fn a_hostile_agents_refused_answers_are_played_again() {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    std::fs::write(dir.join("short.toml"), "name = \"short\"\nmax_ticks = 80\n").unwrap();
    let id = game_id("hostile-replay");
    let hostile = bin("peg-hostile-agent").display().to_string();
    let v = json(
        &peg(
            &[
                "run",
                "short.toml",
                "--json",
                "--game",
                &id,
                "--out",
                "out",
                "--pursuer-cmd",
                &hostile,
            ],
            dir,
        ),
        "hostile",
    );
    assert_clean(&id);
    assert!(
        v["agents"]["pursuer"]["rejected_moves"].as_u64().unwrap() > 20,
        "{v}"
    );
    assert_checks(dir, "hostile");

    // A refused jump turned into a legal step: the referee of the
    // re-simulation takes it, and the pursuer moves where it stayed.
    let lines = lines(dir);
    let k = lines
        .iter()
        .position(|l| {
            l["type"] == "tick"
                && l["tick"].as_u64().unwrap() > 10
                && l["rejected"]["pursuer"]["reason"] == "not_adjacent"
        })
        .expect("a refused jump");
    let mut edited = lines.clone();
    let at = edited[k]["positions"]["pursuer"].clone();
    let x = at[0].as_i64().unwrap();
    edited[k]["rejected"]["pursuer"]["target"] = serde_json::json!([x + 1, at[1]]);
    write(dir, "edited.jsonl", &edited);
    let o = check(dir, "edited.jsonl");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let tick = lines[k]["tick"].as_u64().unwrap();
    assert!(
        stderr(&o).contains(&format!("at tick {tick} ")) && stderr(&o).contains("positions"),
        "{}",
        stderr(&o)
    );
}
