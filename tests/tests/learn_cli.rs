//! End-to-end: learning across runs: `peg learn` equals the same
//! runs made one `peg run --values` at a time (the saved values are the
//! whole state), equal games write equal value files, and damaged or
//! mismatched value files are refused (exit 2) without being overwritten.

use peg_tests::{peg, stderr, stdout};
use serde_json::Value;
use std::path::Path;

fn json(o: &std::process::Output) -> Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn hash(v: &Value) -> String {
    v["trajectory_hash"].as_str().unwrap().to_string()
}

#[test]
fn learn_equals_runs_that_load_the_saved_values() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let learned = json(&peg(
        &["learn", "--preset", "sim5", "--runs", "3", "--json"],
        d,
    ));
    let runs = learned["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    let mut hashes = Vec::new();
    for _ in 0..3 {
        let one = json(&peg(
            &[
                "run",
                "--preset",
                "sim5",
                "--in-process",
                "--values",
                "v",
                "--json",
            ],
            d,
        ));
        hashes.push(hash(&one));
    }
    let learned_hashes: Vec<String> = runs.iter().map(hash).collect();
    assert_eq!(
        learned_hashes, hashes,
        "run by run, across process restarts"
    );
    assert_ne!(hashes[0], hashes[1], "the learner changed the second game");
    // The same learning again writes the same bytes.
    let again = json(&peg(
        &[
            "learn", "--preset", "sim5", "--runs", "3", "--values", "w", "--json",
        ],
        d,
    ));
    assert_eq!(again["runs"].as_array().unwrap().len(), 3);
    assert_eq!(
        std::fs::read(d.join("v/rover.values")).unwrap(),
        std::fs::read(d.join("w/rover.values")).unwrap()
    );
}

/// `peg learn FILE --runs 2` against two `peg run FILE --values v` in the
/// default layout, where the learner lives in the agent process: the same
/// games run by run. Returns their hashes.
fn learned_equals_agent_processes(d: &Path, file: &str) -> Vec<String> {
    let learned = json(&peg(&["learn", file, "--runs", "2", "--json"], d));
    let learned_hashes: Vec<String> = learned["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(hash)
        .collect();
    let hashes: Vec<String> = (0..2)
        .map(|_| hash(&json(&peg(&["run", file, "--values", "v", "--json"], d))))
        .collect();
    assert_eq!(learned_hashes, hashes, "run by run, across processes");
    hashes
}

#[test]
fn radii_learning_equals_runs_in_agent_processes_that_load_the_saved_values() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("radii.toml"),
        "base = \"sim5\"\n[learning]\nstate = \"radii\"\n",
    )
    .unwrap();
    let hashes = learned_equals_agent_processes(d, "radii.toml");
    assert_ne!(hashes[0], hashes[1], "the learner changed the second game");
    let thesis = json(&peg(
        &["learn", "--preset", "sim5", "--runs", "1", "--json"],
        d,
    ));
    assert_ne!(
        hash(&thesis["runs"][0]),
        hashes[0],
        "the coding changes the game"
    );
    let file = std::fs::read(d.join("v/rover.values")).unwrap();
    assert_eq!(u32::from_le_bytes(file[12..16].try_into().unwrap()), 256);
}

fn refused(dir: &Path, args: &[&str], needle: &str) {
    let before = std::fs::read(dir.join("v/rover.values")).unwrap();
    let o = peg(args, dir);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert!(
        stderr(&o).contains(needle),
        "{args:?}: expected {needle:?} in {}",
        stderr(&o)
    );
    // The message once: not again as its own cause.
    assert_eq!(
        stderr(&o).matches("rover.values").count(),
        1,
        "{args:?}: {}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(dir.join("v/rover.values")).unwrap(),
        before,
        "the file was overwritten"
    );
}

#[test]
fn bad_value_files_are_refused_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = ["run", "--preset", "sim5", "--in-process", "--values", "v"];
    assert!(peg(&run, d).status.success());
    let file = d.join("v/rover.values");
    let good = std::fs::read(&file).unwrap();
    // Another scenario: the same values for sim6.
    refused(
        d,
        &["run", "--preset", "sim6", "--in-process", "--values", "v"],
        "another scenario",
    );
    // Other rates.
    std::fs::write(
        d.join("rates.toml"),
        "base = \"sim5\"\n[learning]\nalpha = 0.5\n",
    )
    .unwrap();
    refused(
        d,
        &["run", "rates.toml", "--in-process", "--values", "v"],
        "alpha",
    );
    // Another state coding.
    std::fs::write(
        d.join("radii.toml"),
        "base = \"sim5\"\n[learning]\nstate = \"radii\"\n",
    )
    .unwrap();
    refused(
        d,
        &["run", "radii.toml", "--in-process", "--values", "v"],
        "value file was learned with the `thesis` state coding (301 states), \
         but this game uses `learning.state = \"radii\"` (256 states)",
    );
    // Damaged: one byte flipped in the middle.
    let mut bad = good.clone();
    bad[good.len() / 2] ^= 0x40;
    std::fs::write(&file, &bad).unwrap();
    refused(d, &run, "checksum");
    // Truncated.
    std::fs::write(&file, &good[..good.len() - 10]).unwrap();
    refused(d, &run, "truncated");
    // Not a value file at all.
    std::fs::write(&file, b"hello").unwrap();
    refused(d, &run, "not a peg value file");
    // --fresh starts over on purpose and replaces it.
    let o = peg(
        &[
            "run",
            "--preset",
            "sim5",
            "--in-process",
            "--values",
            "v",
            "--fresh",
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&file).unwrap().len(), good.len());
    let _ = stdout(&o);
}

/// The learned veto with the `radii` coding and violation weight 3
/// (docs/model.md Departures, "Learned veto"): the rover's own
/// violations over seeds 1001-1003 fall to at most half from run 1 to
/// run 3, and the games are the same when the learner lives in the agent
/// process (`peg run --values`, the default layout).
#[test]
fn learned_veto_halves_violations_and_equals_runs_in_agent_processes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("veto.toml"),
        "base = \"sim5\"\n[learning]\nstate = \"radii\"\nveto = 0.1\nviolation_weight = 3.0\n",
    )
    .unwrap();
    let mut per_run = [0u64; 3];
    for seed in ["1001", "1002", "1003"] {
        let learned = json(&peg(
            &[
                "learn",
                "veto.toml",
                "--seed",
                seed,
                "--runs",
                "3",
                "--json",
            ],
            d,
        ));
        for (i, run) in learned["runs"].as_array().unwrap().iter().enumerate() {
            per_run[i] += run["agents"]["rover"]["violations"].as_u64().unwrap();
        }
    }
    assert!(
        per_run[0] > 0 && 2 * per_run[2] <= per_run[0],
        "own violations per run: {per_run:?}"
    );
    let hashes = learned_equals_agent_processes(d, "veto.toml");
    let plain = json(&peg(
        &["learn", "--preset", "sim5", "--runs", "2", "--json"],
        d,
    ));
    assert_ne!(
        hash(&plain["runs"][1]),
        hashes[1],
        "the veto changes the game"
    );
}
