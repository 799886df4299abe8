//! End-to-end over a real network stack: two network namespaces joined by
//! a veth pair, the supervisor in one and the agents in the other (each
//! agent started as `ip netns exec AGENTS peg-agent`), talking zenoh over
//! TCP across the pair (`docs/processes.md`, "zenoh transport"). The game
//! is the in-process one, also when an agent dies over there and is
//! started there again; with `tc netem` delay and loss on the link it
//! still is when the deadlines allow, and counts missed deadlines when they
//! do not; a link cut mid-game is a counted fault that ends the game, never
//! a hung supervisor; a remote seat (`--remote`) is filled from over there
//! by a `--keep-seat` process the test starts, as the far host's process
//! manager would, and again after it crashes. The namespaces are removed
//! whatever happens.
//!
//! Needs root (as CI runs) and iproute2; without root it says so and does
//! not run. The netem case needs the kernel's `sch_netem`: a kernel without
//! it is named and that case alone is skipped.

use peg_tests::{bin, game_id, json, peg, stderr};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Two namespaces and their veth pair, removed on drop.
struct Net {
    sup: String,
    agents: String,
    /// The agents' end of the pair (netem and the link cut act on it).
    agents_dev: String,
    sup_addr: String,
}

fn ip(args: &[&str]) -> Output {
    Command::new("ip").args(args).output().expect("ip runs")
}

fn ok(o: Output, what: &str) {
    assert!(o.status.success(), "{what}: {}", stderr(&o));
}

impl Net {
    /// `tag` keeps the names of parallel tests apart (an interface name
    /// has at most 15 characters).
    fn new(tag: u32) -> Net {
        let id = (std::process::id() % 10_000) * 10 + tag;
        let (sup, agents) = (format!("pegns-{id}-s"), format!("pegns-{id}-a"));
        let (dev_s, dev_a) = (format!("pgv{id}s"), format!("pgv{id}a"));
        let subnet = format!("10.{}.{}", 200 + (id % 50), id % 250);
        let net = Net {
            sup: sup.clone(),
            agents: agents.clone(),
            agents_dev: dev_a.clone(),
            sup_addr: format!("{subnet}.1"),
        };
        for ns in [&sup, &agents] {
            ok(ip(&["netns", "add", ns]), "netns add");
            ok(ip(&["-n", ns, "link", "set", "lo", "up"]), "lo up");
        }
        ok(
            ip(&[
                "link", "add", &dev_s, "type", "veth", "peer", "name", &dev_a,
            ]),
            "veth",
        );
        for (dev, ns, host) in [(&dev_s, &sup, 1), (&dev_a, &agents, 2)] {
            ok(ip(&["link", "set", dev, "netns", ns]), "move veth");
            let addr = format!("{subnet}.{host}/24");
            ok(ip(&["-n", ns, "addr", "add", &addr, "dev", dev]), "addr");
            ok(ip(&["-n", ns, "link", "set", dev, "up"]), "up");
        }
        net
    }

    fn endpoint(&self) -> String {
        format!("tcp/{}:7447", self.sup_addr)
    }

    /// `peg run` inside the supervisor's namespace, the agents in theirs.
    fn run_args(&self, game: &str, extra: &[&str]) -> Vec<String> {
        let agent = format!(
            "ip netns exec {} {}",
            self.agents,
            bin("peg-agent").display()
        );
        let mut a: Vec<String> = ["netns", "exec", &self.sup]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.push(bin("peg").display().to_string());
        for s in [
            "run",
            "--preset",
            "sim10",
            "--seed",
            "2",
            "--json",
            "--transport",
            "zenoh",
            "--listen",
            &self.endpoint(),
            "--game",
            game,
            "--pursuer-cmd",
            &agent,
        ] {
            a.push(s.to_string());
        }
        if !extra.contains(&"--evader-cmd") && !extra.contains(&"--remote") {
            a.extend(["--evader-cmd".to_string(), agent.clone()]);
        }
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    }

    fn run(&self, game: &str, extra: &[&str]) -> Output {
        Command::new("ip")
            .args(self.run_args(game, extra))
            .output()
            .unwrap()
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        // Deleting a namespace deletes the veth end in it, and so the pair.
        for ns in [&self.sup, &self.agents] {
            let _ = ip(&["netns", "del", ns]);
        }
    }
}

/// Why these tests cannot run here, if they cannot.
fn unavailable() -> Option<&'static str> {
    // SAFETY: getuid has no preconditions.
    if unsafe { libc::getuid() } != 0 {
        return Some("needs root to create network namespaces");
    }
    None
}

fn in_process_hash() -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let o = peg(
        &[
            "run",
            "--preset",
            "sim10",
            "--seed",
            "2",
            "--json",
            "--in-process",
        ],
        dir.path(),
    );
    json(&o, "in process")["trajectory_hash"].clone()
}

#[test]
fn agents_in_another_namespace_play_the_in_process_game_with_and_without_netem() {
    if let Some(why) = unavailable() {
        eprintln!("skipped: {why}");
        return;
    }
    let net = Net::new(1);
    let expected = in_process_hash();
    let game = game_id("netns-same");
    let over = json(&net.run(&game, &[]), "across the veth pair");
    assert_eq!(over["trajectory_hash"], expected);
    // An agent that dies over there is started there again and resumes.
    let game = game_id("netns-crash");
    let crashing = format!(
        "ip netns exec {} {} --crash-at-tick 40",
        net.agents,
        bin("peg-agent").display()
    );
    let crashed = json(
        &net.run(&game, &["--evader-cmd", &crashing]),
        "a crash across the pair",
    );
    assert_eq!(crashed["trajectory_hash"], expected);
    assert_eq!(crashed["agents"]["evader"]["restarts"], 1, "{crashed}");

    let netem = Command::new("tc")
        .args(["-n", &net.agents, "qdisc", "add", "dev", &net.agents_dev])
        .args(["root", "netem", "delay", "5ms", "2ms", "loss", "1%"])
        .output()
        .map(|o| (o.status.success(), stderr(&o)))
        .unwrap_or((false, "tc not found".into()));
    if !netem.0 {
        eprintln!(
            "skipped the netem case: this kernel has no netem qdisc (`tc qdisc add ... netem`: {})",
            netem.1.trim()
        );
        return;
    }
    let game = game_id("netns-netem");
    let slow = json(&net.run(&game, &[]), "with netem");
    assert_eq!(
        slow["trajectory_hash"], expected,
        "deadlines of 2 s allow 5 ms"
    );
    let game = game_id("netns-tight");
    let tight = json(
        &net.run(&game, &["--deadline-ms", "3", "--max-missed", "0"]),
        "with netem and 3 ms deadlines",
    );
    let missed: u64 = tight["agents"]
        .as_object()
        .unwrap()
        .values()
        .map(|a| a["missed_deadlines"].as_u64().unwrap())
        .sum();
    assert!(missed > 0, "{tight}");
}

/// The link cut mid-game: the agents stop answering, miss their deadlines,
/// are taken for hung, and their restarts cannot reach the supervisor: the
/// game ends with an error naming an agent, within seconds, and leaves no
/// process behind.
#[test]
fn a_link_cut_mid_game_is_a_counted_fault_not_a_hung_supervisor() {
    if let Some(why) = unavailable() {
        eprintln!("skipped: {why}");
        return;
    }
    let net = Net::new(2);
    let game = game_id("netns-cut");
    let args = net.run_args(
        &game,
        &[
            "--turn-delay-ms",
            "10",
            "--deadline-ms",
            "200",
            "--max-missed",
            "2",
            "--max-restarts",
            "1",
            "--attach-timeout-ms",
            "1500",
        ],
    );
    let started = Instant::now();
    let child = Command::new("ip")
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    ok(
        ip(&["-n", &net.agents, "link", "set", &net.agents_dev, "down"]),
        "link down",
    );
    let out = child.wait_with_output().unwrap();
    let took = started.elapsed();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("evader") || err.contains("pursuer"), "{err}");
    assert!(took < Duration::from_secs(60), "took {took:?}");
    // No agent of this game is left running in the agents' namespace.
    let pids = ip(&["netns", "pids", &net.agents]);
    assert!(
        stdout_of(&pids).trim().is_empty(),
        "left: {}",
        stdout_of(&pids)
    );
}

/// A remote evader seat: the supervisor starts no evader; the test starts
/// `peg-agent --keep-seat` in the agents' namespace and, when it crashes
/// (`--crash-at-tick`), starts it there again: the new process joins
/// across the pair and continues from the state. The game is the
/// in-process one, with one crash restart; SIGTERM then ends the far
/// process.
#[test]
fn a_remote_seat_is_filled_and_refilled_from_the_other_namespace() {
    if let Some(why) = unavailable() {
        eprintln!("skipped: {why}");
        return;
    }
    let net = Net::new(3);
    let game = game_id("netns-remote");
    let args = net.run_args(&game, &["--remote", "evader", "--seat-wait-ms", "20000"]);
    let run = Command::new("ip")
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let far = || {
        Command::new("ip")
            .args(["netns", "exec", &net.agents])
            .arg(bin("peg-agent"))
            .args(["--game", &game, "--role", "evader", "--transport", "zenoh"])
            .args(["--connect", &net.endpoint(), "--keep-seat"])
            .args(["--attach-timeout-ms", "2000", "--crash-at-tick", "25"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    let crashed = far().wait().unwrap();
    assert_eq!(crashed.code(), Some(3), "the first far process crashes");
    let mut again = far();
    let out = run.wait_with_output().unwrap();
    let r = json(&out, "remote seat across the pair");
    assert_eq!(r["trajectory_hash"], in_process_hash());
    let events = r["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(events[0]["event"], "crash_restart");
    // `ip netns exec` execs the agent: the pid is the agent's own.
    peg_tests::signal(again.id(), "-TERM");
    let until = Instant::now() + Duration::from_secs(15);
    while again.try_wait().unwrap().is_none() {
        assert!(
            Instant::now() < until,
            "--keep-seat did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stdout_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
