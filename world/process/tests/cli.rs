//! The world process's command line: what `peg run` relies on when it
//! starts `peg-world` (docs/processes.md). Also makes `cargo test` build
//! the `peg-world` binary the end-to-end tests start.

use std::process::Command;

fn peg_world() -> Command {
    Command::new(env!("CARGO_BIN_EXE_peg-world"))
}

#[test]
fn an_unknown_flag_is_refused_with_exit_2() {
    let out = peg_world().arg("--bogus").output().expect("peg-world runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--bogus"), "{err}");
}

#[test]
fn a_missing_scenario_file_is_named_with_exit_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let missing = dir.path().join("no-such-scenario.toml");
    let out = peg_world()
        .args(["--game", "peg-world-cli-missing", "--scenario"])
        .arg(&missing)
        .output()
        .expect("peg-world runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no-such-scenario.toml"), "{err}");
}
