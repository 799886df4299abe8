//! # peg-tests
//!
//! End-to-end tests that run the real `peg` binaries as a user would. The
//! library part only finds those binaries; the tests live in `tests/`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The path of a workspace binary (`peg`, later `peg-world`, `peg-agent`),
/// built beside this test executable by `cargo test --workspace` or
/// `cargo nextest run --workspace`.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test-exe> -> target/<profile>/<name>
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target profile directory");
    let path = dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.exists(),
        "{} not built: run the tests with --workspace so that cargo builds every binary",
        path.display()
    );
    path
}

/// Runs `peg` with `args` in `cwd` and waits for it.
pub fn peg(args: &[&str], cwd: &Path) -> Output {
    Command::new(bin("peg"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("peg runs")
}

/// A finished command's standard output, as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A finished command's standard error, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts that the game `game` left nothing in `/dev/shm` or
/// `/tmp/iceoryx2` (its iceoryx2 domain is empty).
pub fn assert_clean(game: &str) {
    let left = peg_ipc::Domain::new(game)
        .expect("a valid game id")
        .leftovers();
    assert!(left.is_empty(), "game {game} left {left:?}");
}
