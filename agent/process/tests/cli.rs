//! The agent process's command line: what `peg run` and `peg ctl replace`
//! rely on when they start `peg-agent` (docs/processes.md). Also makes
//! `cargo test` build the `peg-agent` binary the end-to-end tests start.

use std::process::Command;

fn peg_agent() -> Command {
    Command::new(env!("CARGO_BIN_EXE_peg-agent"))
}

#[test]
fn an_unknown_flag_is_refused_with_exit_2() {
    let out = peg_agent().arg("--bogus").output().expect("peg-agent runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--bogus"), "{err}");
}

#[test]
fn an_unknown_policy_is_refused_naming_the_choices() {
    let out = peg_agent()
        .args([
            "--game",
            "peg-agent-cli-policy",
            "--role",
            "evader",
            "--policy",
            "clever",
        ])
        .output()
        .expect("peg-agent runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("clever") && err.contains("fuzzy"), "{err}");
}
