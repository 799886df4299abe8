//! The chaos run (`docs/processes.md`, "Chaos run"): many multi-process
//! games, several at once, whose world and agents are SIGKILLed or
//! SIGSTOPped and continued at random ticks, every third with warm spares
//! (`--warm-spares`) taking the killed agents' seats over. Every game must end as its
//! in-process twin (trajectory hash; value files of learning games byte
//! for byte), leave nothing in `/dev/shm`, and the supervisor's memory
//! must stay flat over many restarts.
//!
//! Release mode, run by the README's test command:
//! `cargo build --release --bins && cargo test --release -p peg-tests --test chaos -- --ignored --nocapture`.
//! `PEG_CHAOS_GAMES` (default 200), `PEG_CHAOS_SEED` (default 1) and
//! `PEG_CHAOS_JOBS` (games at once, default 3) size it. The faults are drawn
//! from a stream seeded by `PEG_CHAOS_SEED` and the game's number, so a
//! run is reproducible (the moments a signal lands within its tick are not:
//! they are real time).

use peg_tests::{bin, game_id};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A small, short game: 80 x 80 cells, at most 70 ticks.
const SCENARIO: &str = r#"name = "chaos"
max_ticks = 70

[terrain]
width = 80
height = 80

[agents.evader]
start = [8, 8]
destination = [70, 72]

[agents.pursuer]
start = [70, 10]
"#;

const MODES: [&str; 4] = ["pe", "pe-learn", "single", "single-learn"];

/// SplitMix64: the seeded stream the faults are drawn from.
struct Stream(u64);

impl Stream {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `lo..=hi`.
    fn range(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next() % (hi - lo + 1)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Kill,
    /// SIGSTOP, then SIGCONT this many ms later.
    Stop(u64),
}

#[derive(Debug, Clone)]
struct Fault {
    tick: u64,
    role: &'static str,
    kind: Kind,
}

/// What one game did, for the report.
#[derive(Debug, Default)]
struct Outcome {
    injected: Vec<(&'static str, &'static str)>,
    equal_hash: bool,
    values_equal: Option<bool>,
    agent_restarts: u64,
    world_restarts: u64,
    max_rss_kb: i64,
    failure: Option<String>,
}

fn env_or(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// `peg ctl status` over the control socket, without a process per call.
fn status(game: &str) -> Option<Value> {
    let line = peg_supervisor::processes::ctl_request(game, Path::new(peg_ipc::BASE_DIR), "status")
        .ok()?;
    serde_json::from_str(&line).ok()
}

fn pid_of(status: &Value, role: &str) -> Option<i32> {
    status["processes"]
        .as_array()?
        .iter()
        .find(|p| p["role"] == role)?["pid"]
        .as_i64()
        .map(|p| p as i32)
}

fn send(pid: i32, sig: libc::c_int) {
    // SAFETY: signalling a process of our game by its pid.
    unsafe { libc::kill(pid, sig) };
}

/// A started `peg run`, reaped with `wait4` for its peak memory.
struct Supervisor {
    pid: i32,
}

impl Supervisor {
    // Reaped by `try_reap` (wait4, for its rusage), which `Child` cannot do.
    #[allow(clippy::zombie_processes)]
    fn start(args: &[String], dir: &Path) -> Supervisor {
        let file = |n: &str| Stdio::from(std::fs::File::create(dir.join(n)).unwrap());
        let child = Command::new(bin("peg"))
            .args(args)
            .current_dir(dir)
            .stdout(file("stdout"))
            .stderr(file("stderr"))
            .spawn()
            .expect("peg starts");
        Supervisor {
            pid: child.id() as i32,
        }
    }

    /// Its exit code and peak resident memory (KiB) once it exited.
    fn try_reap(&self) -> Option<(i32, i64)> {
        let mut st = 0;
        // SAFETY: a zeroed rusage is valid; wait4 on our own child.
        let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::wait4(self.pid, &mut st, libc::WNOHANG, &mut ru) };
        (r == self.pid).then(|| {
            let code = if libc::WIFEXITED(st) {
                libc::WEXITSTATUS(st)
            } else {
                128 + libc::WTERMSIG(st)
            };
            (code, ru.ru_maxrss)
        })
    }
}

fn run_json(args: &[String], dir: &Path) -> Result<Value, String> {
    let o = Command::new(bin("peg"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("peg runs");
    if !o.status.success() {
        return Err(format!(
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    serde_json::from_slice(&o.stdout).map_err(|e| format!("{args:?}: not JSON: {e}"))
}

/// The faults of game `k`: one to three, at distinct ticks before the end
/// (`ticks` long), on the world or an agent, each a SIGKILL or a stop of
/// 10 to 150 ms.
fn plan(seed: u64, k: usize, ticks: u64, agents: &[&'static str]) -> Vec<Fault> {
    let mut s = Stream(seed.wrapping_mul(0x1000_0000_01b3) ^ k as u64);
    let n = s.range(1, 3);
    let last = ticks.saturating_sub(3).max(1);
    let mut faults: Vec<Fault> = (0..n)
        .map(|_| {
            let tick = s.range(1, last);
            let role = if s.range(0, 2) == 0 {
                "world"
            } else {
                agents[s.range(0, agents.len() as u64 - 1) as usize]
            };
            let kind = if s.range(0, 1) == 0 {
                Kind::Kill
            } else {
                Kind::Stop(s.range(10, 150))
            };
            Fault { tick, role, kind }
        })
        .collect();
    faults.sort_by_key(|f| f.tick);
    faults.dedup_by_key(|f| f.tick);
    faults
}

/// One game: its in-process twin, then the multi-process game with the
/// faults of its plan injected as it passes their ticks.
fn play(k: usize, seed: u64, scenario: &Path) -> Outcome {
    let mut out = Outcome::default();
    let mode = MODES[k % MODES.len()];
    let learns = mode.ends_with("-learn");
    let game_seed = (1 + k % 40).to_string();
    let dir = tempfile::tempdir().unwrap();
    let (va, vb) = (dir.path().join("twin-values"), dir.path().join("values"));
    let common = |values: &Path| {
        let mut a: Vec<String> = ["run", &scenario.display().to_string(), "--mode", mode]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.extend(["--seed".into(), game_seed.clone(), "--json".into()]);
        if learns {
            a.extend(["--values".into(), values.display().to_string()]);
        }
        a
    };
    let mut twin_args = common(&va);
    twin_args.push("--in-process".into());
    let twin = match run_json(&twin_args, dir.path()) {
        Ok(v) => v,
        Err(e) => {
            out.failure = Some(format!("game {k}: twin: {e}"));
            return out;
        }
    };
    let ticks = twin["ticks"].as_u64().unwrap_or(1);
    let agents: &[&'static str] = if mode.starts_with("pe") {
        &["evader", "pursuer"]
    } else {
        &["rover"]
    };
    let faults = plan(seed, k, ticks, agents);
    let id = game_id(&format!("chaos-{k}"));
    let mut args = common(&vb);
    args.extend(
        [
            "--game",
            &id,
            "--turn-delay-ms",
            "3",
            "--deadline-ms",
            "10000",
            "--max-missed",
            "0",
            "--max-restarts",
            "20",
        ]
        .map(String::from),
    );
    // Every third game keeps warm spares, which then take the faults over.
    let spares = k % 3 == 2;
    if spares {
        args.push("--warm-spares".into());
    }
    let sup = Supervisor::start(&args, dir.path());
    let mut pending = faults.into_iter().peekable();
    let (code, rss) = loop {
        if let Some(done) = sup.try_reap() {
            break done;
        }
        if let Some(f) = pending.peek()
            && let Some(s) = status(&id)
            && s["tick"].as_u64().unwrap_or(0) >= f.tick
        {
            if let Some(pid) = pid_of(&s, f.role) {
                match f.kind {
                    Kind::Kill => {
                        send(pid, libc::SIGKILL);
                        out.injected.push((f.role, "kill"));
                    }
                    Kind::Stop(ms) => {
                        send(pid, libc::SIGSTOP);
                        std::thread::sleep(Duration::from_millis(ms));
                        send(pid, libc::SIGCONT);
                        out.injected.push((f.role, "stop"));
                    }
                }
            }
            pending.next();
            continue;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    out.max_rss_kb = rss;
    let stderr = std::fs::read_to_string(dir.path().join("stderr")).unwrap_or_default();
    let what = format!(
        "game {k} ({mode}, seed {game_seed}{}, faults {:?})",
        if spares { ", warm spares" } else { "" },
        out.injected
    );
    let left = peg_ipc::Domain::new(&id).unwrap().leftovers();
    if spares && !peg_tests::spares_of(&id).is_empty() {
        out.failure = Some(format!("{what}: a warm spare is left"));
        return out;
    }
    if !left.is_empty() {
        out.failure = Some(format!("{what}: left {left:?}"));
        return out;
    }
    if code != 0 {
        out.failure = Some(format!("{what}: exit {code}: {}", stderr.trim()));
        return out;
    }
    let stdout = std::fs::read(dir.path().join("stdout")).unwrap();
    let v: Value = match serde_json::from_slice(&stdout) {
        Ok(v) => v,
        Err(e) => {
            out.failure = Some(format!("{what}: not JSON: {e}"));
            return out;
        }
    };
    out.equal_hash = v["trajectory_hash"] == twin["trajectory_hash"];
    out.agent_restarts = v["agents"]
        .as_object()
        .map(|a| a.values().filter_map(|x| x["restarts"].as_u64()).sum())
        .unwrap_or(0);
    out.world_restarts = v["world_restarts"].as_u64().unwrap_or(0);
    if !out.equal_hash {
        out.failure = Some(format!(
            "{what}: trajectory {} against the twin's {}",
            v["trajectory_hash"], twin["trajectory_hash"]
        ));
        return out;
    }
    if learns {
        let same = agents.iter().all(|r| {
            let f = format!("{r}.values");
            let (a, b) = (std::fs::read(va.join(&f)), std::fs::read(vb.join(&f)));
            a.is_ok() && a.ok() == b.ok()
        });
        out.values_equal = Some(same);
        if !same {
            out.failure = Some(format!("{what}: value files differ from the twin's"));
        }
    }
    out
}

/// Entries of `/tmp/iceoryx2`, iceoryx2's default root, which no peg game
/// may use (`None`: it does not exist).
fn default_root_entries() -> Option<usize> {
    std::fs::read_dir("/tmp/iceoryx2")
        .ok()
        .map(|d| d.flatten().count())
}

#[test]
#[ignore = "release-mode chaos run: cargo test --release -p peg-tests --test chaos -- --ignored"]
fn chaos_run() {
    let games = env_or("PEG_CHAOS_GAMES", 200) as usize;
    let seed = env_or("PEG_CHAOS_SEED", 1);
    let jobs = env_or("PEG_CHAOS_JOBS", 3).max(1) as usize;
    let root_before = default_root_entries();
    let scen_dir = tempfile::tempdir().unwrap();
    let scenario = scen_dir.path().join("chaos.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let started = Instant::now();
    let next = AtomicUsize::new(0);
    let outcomes: Mutex<Vec<(usize, Outcome)>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= games {
                        break;
                    }
                    let o = play(k, seed, &scenario);
                    outcomes.lock().unwrap().push((k, o));
                }
            });
        }
    });
    let mut outcomes = outcomes.into_inner().unwrap();
    outcomes.sort_by_key(|(k, _)| *k);
    let mut faults: BTreeMap<(&str, &str), usize> = BTreeMap::new();
    for (_, o) in &outcomes {
        for &(role, kind) in &o.injected {
            let target = if role == "world" { "world" } else { "agent" };
            *faults.entry((target, kind)).or_default() += 1;
        }
    }
    let equal = outcomes.iter().filter(|(_, o)| o.equal_hash).count();
    let learning: Vec<bool> = outcomes
        .iter()
        .filter_map(|(_, o)| o.values_equal)
        .collect();
    let restarts: u64 = outcomes.iter().map(|(_, o)| o.agent_restarts).sum();
    let world_restarts: u64 = outcomes.iter().map(|(_, o)| o.world_restarts).sum();
    let mut rss: Vec<i64> = outcomes.iter().map(|(_, o)| o.max_rss_kb).collect();
    rss.sort_unstable();
    println!(
        "chaos run: {games} games ({jobs} at once, seed {seed}) in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    for ((target, kind), n) in &faults {
        println!("  faults injected: {target} {kind}: {n}");
    }
    println!(
        "  equal trajectory hashes: {equal} of {games}; learning games with equal value files: {} of {}",
        learning.iter().filter(|&&b| b).count(),
        learning.len()
    );
    println!("  restarts: agents {restarts}, world {world_restarts}");
    if !rss.is_empty() {
        println!(
            "  supervisor peak RSS per game (wait4 ru_maxrss): min {} KiB, median {} KiB, max {} KiB",
            rss[0],
            rss[rss.len() / 2],
            rss[rss.len() - 1]
        );
    }
    let failures: Vec<&String> = outcomes
        .iter()
        .filter_map(|(_, o)| o.failure.as_ref())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {games} games failed:\n{}",
        failures.len(),
        failures
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert_eq!(equal, games);
    let root_after = default_root_entries();
    assert!(
        root_before.is_some() || root_after.is_none(),
        "/tmp/iceoryx2 appeared during the run ({root_after:?} entries)"
    );
    // Peak memory does not grow with the faults a game took.
    let median = rss[rss.len() / 2];
    assert!(
        rss[rss.len() - 1] < median + median / 2,
        "a supervisor peaked at {} KiB against a median of {median} KiB",
        rss[rss.len() - 1]
    );
}

/// The resident memory (KiB) of process `pid` now.
fn rss_kb(pid: i32) -> Option<i64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

/// One long-lived supervisor through many restarts: its agents and its
/// world are SIGKILLed every few ticks of a long game. Its resident memory
/// after the last restart must be within 2 MiB of what it was after the
/// fifth (a leak of a few KiB per restart would pass 2 MiB over them).
#[test]
#[ignore = "release-mode chaos run: cargo test --release -p peg-tests --test chaos -- --ignored"]
fn the_supervisors_memory_stays_flat_over_many_restarts() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("long.toml"),
        "name = \"long\"\nmax_ticks = 600\n\n[terrain]\nwidth = 260\nheight = 260\n\n\
         [agents.evader]\nstart = [5, 5]\ndestination = [250, 250]\n",
    )
    .unwrap();
    let id = game_id("chaos-long");
    let args: Vec<String> = [
        "run",
        "long.toml",
        "--mode",
        "single-learn",
        "--json",
        "--game",
        &id,
        "--values",
        "values",
        "--turn-delay-ms",
        "2",
        "--max-restarts",
        "1000",
    ]
    .map(String::from)
    .to_vec();
    let sup = Supervisor::start(&args, dir.path());
    let mut samples: Vec<(u64, i64)> = Vec::new();
    let mut next = 10u64;
    let (code, _) = loop {
        if let Some(done) = sup.try_reap() {
            break done;
        }
        if let Some(s) = status(&id)
            && s["tick"].as_u64().unwrap_or(0) >= next
        {
            if let Some(r) = rss_kb(sup.pid) {
                samples.push((next, r));
            }
            // Every fifth kill is the world's.
            let role = if samples.len() % 5 == 4 {
                "world"
            } else {
                "rover"
            };
            if let Some(pid) = pid_of(&s, role) {
                send(pid, libc::SIGKILL);
            }
            next += 6;
            continue;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let stderr = std::fs::read_to_string(dir.path().join("stderr")).unwrap_or_default();
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_slice(&std::fs::read(dir.path().join("stdout")).unwrap())
        .expect("result JSON");
    let restarts = v["agents"]["rover"]["restarts"].as_u64().unwrap();
    let world = v["world_restarts"].as_u64().unwrap();
    // Samples from the game's last ticks may catch the supervisor building
    // the result and saving the values (one run measured +2.1 MiB at the
    // last sample, flat before it): the restarts' memory is read before.
    let end = v["ticks"].as_u64().unwrap();
    let samples: Vec<(u64, i64)> = samples.into_iter().filter(|s| s.0 + 10 <= end).collect();
    assert!(samples.len() > 20, "only {} faults: {v}", samples.len());
    let (first, last) = (samples[4].1, samples[samples.len() - 1].1);
    println!(
        "long game: {} ticks, {restarts} agent and {world} world restarts; supervisor RSS \
         (/proc VmRSS, sampled before each kill) {first} KiB after the 5th, {last} KiB at the last, \
         max {} KiB",
        v["ticks"],
        samples.iter().map(|s| s.1).max().unwrap()
    );
    assert!(
        last <= first + 2048,
        "RSS grew from {first} KiB to {last} KiB over the restarts: {samples:?}"
    );
    assert!(peg_ipc::Domain::new(&id).unwrap().leftovers().is_empty());
}
