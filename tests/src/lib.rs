//! # peg-tests
//!
//! End-to-end tests that run the real `peg` binaries as a user would. The
//! library part only finds those binaries; the tests live in `tests/`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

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
/// `/tmp/iceoryx2` (its iceoryx2 domain is empty), and no socket folder
/// (`--transport uds`).
pub fn assert_clean(game: &str) {
    let mut left = peg_ipc::Domain::new(game)
        .expect("a valid game id")
        .leftovers();
    left.extend(peg_ipc::uds::socket_dirs(
        game,
        Path::new(peg_ipc::uds::SOCKET_BASE),
    ));
    assert!(left.is_empty(), "game {game} left {left:?}");
}

/// Nothing of `game` is left: no socket folder (UDS and zenoh games keep
/// their control socket there), no iceoryx2 files.
pub fn assert_no_leftovers(game: &str) {
    let dirs = peg_ipc::uds::socket_dirs(game, Path::new(peg_ipc::uds::SOCKET_BASE));
    assert!(dirs.is_empty(), "game {game} left {dirs:?}");
    assert_clean(game);
}

/// A `peg sweep --summary --json` without its wall-clock columns
/// (`*.decision_us.*`): what two runs of the same games must agree on.
pub fn summary_without_timings(summary: &str) -> Value {
    let mut v: Value = serde_json::from_str(summary).expect("a summary as JSON");
    for g in v["groups"].as_array_mut().expect("groups") {
        g["stats"].as_array_mut().expect("stats").retain(|s| {
            !s["column"]
                .as_str()
                .unwrap_or_default()
                .contains(".decision_us.")
        });
    }
    v
}

/// A small, short pursuit game for sweeps (`tiny.toml` of
/// [`TINY_SWEEP`]): 80 x 80 cells, at most 60 ticks.
pub const TINY_SWEEP_GAME: &str = "base = \"blank\"\nmode = \"pe\"\nmax_ticks = 60\n\
[terrain]\nwidth = 80\nheight = 80\nseed = 5\n\
[agents.evader]\nstart = [5, 5]\ndestination = [70, 70]\n\
[agents.pursuer]\nstart = [70, 10]\n";

/// A sweep of [`TINY_SWEEP_GAME`] as `tiny.toml`: 2 x 2 grid points, 3
/// seeds, 12 games.
pub const TINY_SWEEP: &str = "scenario = \"tiny.toml\"\nseeds = { from = 1, to = 3 }\n\
[grid]\n\"agents.evader.camouflage\" = [\"low\", \"high\"]\n\
\"agents.pursuer.start\" = [[70, 10], [30, 30]]\n";

/// The transports a multi-process game can run over (`--transport`).
pub const TRANSPORTS: [&str; 3] = ["iceoryx2", "uds", "zenoh"];

/// The JSON a successful command printed; panics with its stderr otherwise.
/// The files of `dir` by name with their bytes, sorted (value files of a
/// learning game, to compare two layouts' or two runs' learning).
pub fn value_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

pub fn json(o: &Output, what: &str) -> Value {
    assert!(o.status.success(), "{what}: {}", stderr(o));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{what}: not JSON ({e}): {}", stdout(o)))
}

/// A zenoh endpoint on loopback whose port is free now.
pub fn free_endpoint() -> String {
    peg_net::free_loopback_endpoint().expect("a free loopback port")
}

/// A game id unique to this test process and `name`.
pub fn game_id(name: &str) -> String {
    format!("t{}-{name}", std::process::id())
}

/// The `peg-agent` beside the tests with the options `extra`, as a
/// `--*-cmd` value.
pub fn agent_cmd(extra: &str) -> String {
    format!("{} {extra}", bin("peg-agent").display())
}

/// A game result without the fields that measure time.
pub fn untimed(mut v: Value) -> Value {
    for (_, a) in v["agents"].as_object_mut().unwrap().iter_mut() {
        a.as_object_mut().unwrap().remove("decision_us");
    }
    v
}

/// A game result without times, restart counts and events (what must
/// equal an uninterrupted twin's, or another layout's).
pub fn comparable(v: Value) -> Value {
    let mut v = untimed(v);
    for (_, a) in v["agents"].as_object_mut().unwrap().iter_mut() {
        a.as_object_mut().unwrap().remove("restarts");
    }
    v.as_object_mut().unwrap().remove("events");
    v
}

/// `peg ctl --game ID status --json`, or `None` before the game answers.
pub fn status(id: &str) -> Option<Value> {
    let o = Command::new(bin("peg"))
        .args(["ctl", "--game", id, "status", "--json"])
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| serde_json::from_slice(&o.stdout).ok())
        .flatten()
}

/// The pid `peg ctl status` shows for `role` (`world`, `evader`, ...).
pub fn pid_of(status: &Value, role: &str) -> u32 {
    status["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .find(|p| p["role"] == role)
        .unwrap_or_else(|| panic!("no {role} in {status}"))["pid"]
        .as_u64()
        .expect("pid") as u32
}

/// Sends `signal` (e.g. `-KILL`, `-STOP`) to `pid` with kill(1).
pub fn signal(pid: u32, signal: &str) {
    let ok = Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .expect("kill runs");
    assert!(ok.success(), "kill {signal} {pid}");
}

/// Whether process `pid` still exists (zombies included).
pub fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// Whether process `pid` still runs: it exists and is not a zombie (an
/// orphan's zombie waits for whoever reaps orphans here).
pub fn running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|st| {
            // pid (comm) STATE ...: comm may hold spaces and parentheses.
            let state = st.rsplit_once(')')?.1.trim_start().chars().next()?;
            Some(state != 'Z' && state != 'X')
        })
        .unwrap_or(false)
}

/// `peg run --json --game ID ARGS` started in a fresh folder, its stdout
/// and stderr going to files there.
pub struct StartedGame {
    pub id: String,
    pub child: std::process::Child,
    pub dir: tempfile::TempDir,
}

impl StartedGame {
    pub fn start(id: &str, args: &[&str]) -> StartedGame {
        let dir = tempfile::tempdir().expect("temp dir");
        // Files, not pipes: nobody reads a pipe while the game runs, and a
        // chatty stderr would fill it and stall the game.
        let file = |name: &str| {
            Stdio::from(std::fs::File::create(dir.path().join(name)).expect("output file"))
        };
        let child = Command::new(bin("peg"))
            .args(["run", "--json", "--game", id])
            .args(args)
            .current_dir(dir.path())
            .stdout(file("stdout"))
            .stderr(file("stderr"))
            .spawn()
            .expect("peg starts");
        StartedGame {
            id: id.to_string(),
            child,
            dir,
        }
    }

    /// Waits (at most 60 s) until the game passed tick `at`; its status then.
    pub fn at_tick(&self, at: u64) -> Value {
        let until = Instant::now() + Duration::from_secs(60);
        loop {
            assert!(
                Instant::now() < until,
                "game {} never reached tick {at}",
                self.id
            );
            if let Some(s) = status(&self.id)
                && s["tick"].as_u64().unwrap_or(0) >= at
            {
                return s;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// What the game printed so far on stderr.
    pub fn stderr(&self) -> String {
        std::fs::read_to_string(self.dir.path().join("stderr")).unwrap_or_default()
    }
}

/// A game run with `peg run --json --game ID ARGS` in a fresh folder,
/// acted on with `act(id, status)` once it passed tick `at`. Returns the
/// result, every pid the game's status showed (to check none is left)
/// and the folder.
pub fn live_game(
    id: &str,
    args: &[&str],
    at: u64,
    act: impl FnOnce(&str, &Value),
) -> (Value, Vec<u32>, tempfile::TempDir) {
    let mut game = StartedGame::start(id, args);
    let mut pids = Vec::new();
    let s = game.at_tick(at);
    act(id, &s);
    collect_pids(&s, &mut pids);
    // Processes started after the act (restarts) show up in later statuses.
    let status = loop {
        if let Some(s) = status(id) {
            collect_pids(&s, &mut pids);
        }
        if let Some(st) = game.child.try_wait().expect("wait") {
            break st;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let out = Output {
        status,
        stdout: std::fs::read(game.dir.path().join("stdout")).expect("stdout file"),
        stderr: std::fs::read(game.dir.path().join("stderr")).expect("stderr file"),
    };
    (json(&out, id), pids, game.dir)
}

/// Every pid in a `peg ctl status` answer, added to `pids` once each.
pub fn collect_pids(s: &Value, pids: &mut Vec<u32>) {
    for p in s["processes"].as_array().into_iter().flatten() {
        if let Some(pid) = p["pid"].as_u64()
            && !pids.contains(&(pid as u32))
        {
            pids.push(pid as u32);
        }
    }
}

/// The pids of `game`'s processes started as spares (`--spare` and
/// `--game GAME` on their command line).
pub fn spares_of(game: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let words: Vec<&[u8]> = cmd.split(|b| *b == 0).collect();
        let spare = words.contains(&b"--spare".as_slice());
        let ours = words
            .windows(2)
            .any(|w| w[0] == b"--game" && w[1] == game.as_bytes());
        if spare && ours {
            pids.push(pid);
        }
    }
    pids
}
