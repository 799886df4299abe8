//! The `peg` command line's top level: the commands users and scripts
//! name (docs/cli.md, "Commands") and the exit code of a bad flag. Also
//! makes `cargo test` build the `peg` binary the end-to-end tests start:
//! cargo builds a package's binaries only for its own integration tests.

use std::process::Command;

fn peg() -> Command {
    Command::new(env!("CARGO_BIN_EXE_peg"))
}

#[test]
fn help_names_every_command() {
    let out = peg().arg("--help").output().expect("peg runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for cmd in [
        "run", "learn", "bench", "sweep", "plan", "render", "replay", "ctl", "fis",
    ] {
        assert!(
            text.lines().any(|l| l.trim_start().starts_with(cmd)),
            "`peg --help` does not list `{cmd}`:\n{text}"
        );
    }
}

#[test]
fn ctl_help_names_every_verb() {
    let out = peg().args(["ctl", "--help"]).output().expect("peg runs");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for verb in ["status", "restart", "replace", "watch"] {
        assert!(
            text.lines().any(|l| l.trim_start().starts_with(verb)),
            "`peg ctl --help` does not list `{verb}`:\n{text}"
        );
    }
}

#[test]
fn an_unknown_command_is_refused_with_exit_2() {
    let out = peg().arg("bogus").output().expect("peg runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bogus"));
}
