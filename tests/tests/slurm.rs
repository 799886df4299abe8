//! End-to-end on a real scheduler: a single-node Slurm (Debian's
//! `slurm-wlm` and `munge`, configured here in a temporary folder, daemons
//! started by the test and stopped whatever happens) runs a sweep with
//! `experiments/slurm/submit` as an array of 3 shards and the merge job;
//! the merged CSV's rows and summary are the local sweep's.
//!
//! Needs root (slurmd starts the jobs) and the packages, which
//! `scripts/test-all` installs. Without root the test says so and passes
//! without running, the one test that may: neither the packages nor a
//! scheduler's daemons can be had there. As root a missing package fails it.

use peg_tests::{bin, peg, stderr, stdout};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use peg_tests::{TINY_SWEEP as SWEEP, TINY_SWEEP_GAME as TINY};

const DAEMONS: [&str; 5] = ["munged", "slurmctld", "slurmd", "sbatch", "scontrol"];

/// Why the test cannot run here, if it cannot: only without root, where
/// neither the packages nor slurmd's job start are possible. As root, a
/// missing package fails the test (scripts/test-all installs them).
fn unavailable() -> Option<String> {
    // SAFETY: getuid has no preconditions.
    if unsafe { libc::getuid() } != 0 {
        return Some(
            "needs root (to install slurm-wlm and munge, and for slurmd to start jobs)".into(),
        );
    }
    let missing: Vec<&str> = DAEMONS
        .iter()
        .copied()
        .filter(|d| {
            !["/usr/sbin", "/usr/bin"]
                .iter()
                .any(|dir| Path::new(dir).join(d).exists())
        })
        .collect();
    assert!(
        missing.is_empty(),
        "{} not installed: Debian packages slurm-wlm and munge (scripts/test-all installs them)",
        missing.join(", ")
    );
    None
}

/// A free TCP port on loopback (bound, read, released).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// munged, slurmctld and slurmd of one single-node cluster in `dir`,
/// stopped when dropped.
struct Cluster {
    dir: PathBuf,
    daemons: Vec<Child>,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let d = dir.display();
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        // munged wants a key only its user reads, and a socket folder
        // others can enter.
        let key: Vec<u8> = (0..1024u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        std::fs::write(dir.join("munge.key"), key).unwrap();
        set_mode(&dir.join("munge.key"), 0o400);
        set_mode(dir, 0o711);
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .unwrap()
            .trim()
            .to_string();
        let conf = format!(
            "ClusterName=pegtest\nSlurmctldHost={host}(127.0.0.1)\nSlurmUser=root\nSlurmdUser=root\n\
             SlurmctldPort={}\nSlurmdPort={}\n\
             AuthType=auth/munge\nAuthInfo=socket={d}/munge.sock\nCredType=cred/munge\n\
             StateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
             SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
             ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
             JobCompType=jobcomp/none\nSchedulerType=sched/builtin\nSelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU\nMpiDefault=none\nReturnToService=2\nMinJobAge=600\n\
             NodeName=pegnode NodeHostname={host} NodeAddr=127.0.0.1 CPUs=2 RealMemory=1000 State=UNKNOWN\n\
             PartitionName=debug Nodes=pegnode Default=YES MaxTime=INFINITE State=UP\n",
            free_port(),
            free_port()
        );
        std::fs::write(dir.join("slurm.conf"), conf).unwrap();
        let mut cluster = Cluster {
            dir: dir.to_path_buf(),
            daemons: Vec::new(),
        };
        let sock = format!("--socket={d}/munge.sock");
        cluster.spawn(
            "munged",
            &[
                "-F",
                "-f",
                &sock,
                &format!("--key-file={d}/munge.key"),
                &format!("--log-file={d}/munged.log"),
                &format!("--pid-file={d}/munged.pid"),
                &format!("--seed-file={d}/munged.seed"),
            ],
        );
        wait_for(Duration::from_secs(10), "munged's socket", || {
            dir.join("munge.sock").exists()
        });
        let conf = format!("{d}/slurm.conf");
        cluster.spawn("slurmctld", &["-D", "-i", "-f", &conf]);
        cluster.spawn("slurmd", &["-D", "-N", "pegnode", "-f", &conf]);
        wait_for(Duration::from_secs(60), "the node to be idle", || {
            let o = cluster.command("sinfo").args(["-h", "-o", "%T"]).output();
            o.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        cluster
    }

    fn spawn(&mut self, daemon: &str, args: &[&str]) {
        let log = std::fs::File::create(self.dir.join(format!("{daemon}.out"))).unwrap();
        let child = self
            .command(daemon)
            .args(args)
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("{daemon}: {e}"));
        self.daemons.push(child);
    }

    /// A Slurm command of this cluster (its config in SLURM_CONF).
    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", self.dir.join("slurm.conf"));
        c
    }

    /// The state of a job (COMPLETED, FAILED, ...), `None` while it is not known.
    fn job_state(&self, id: &str) -> Option<String> {
        let o = self
            .command("scontrol")
            .args(["show", "job", id])
            .output()
            .ok()?;
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        text.split_whitespace()
            .find_map(|w| w.strip_prefix("JobState="))
            .map(str::to_string)
    }

    /// The daemons' logs, for a failure's message.
    fn logs(&self) -> String {
        ["slurmctld.log", "slurmd.log", "munged.out"]
            .iter()
            .map(|f| {
                let text = std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
                let tail: Vec<&str> = text.lines().rev().take(15).collect();
                format!(
                    "--- {f}\n{}",
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n")
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // slurmd first (it ends its jobs), munged last (the others use it).
        for child in self.daemons.iter_mut().rev() {
            // SAFETY: a signal to a child this cluster started and has not reaped.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            let until = Instant::now() + Duration::from_secs(10);
            while child.try_wait().ok().flatten().is_none() && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn set_mode(path: &Path, mode: u32) {
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
}

fn wait_for(limit: Duration, what: &str, mut done: impl FnMut() -> bool) {
    let until = Instant::now() + limit;
    while !done() {
        assert!(Instant::now() < until, "waited {limit:?} for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn a_sweep_as_a_slurm_job_array_merges_to_the_local_sweep() {
    if let Some(why) = unavailable() {
        eprintln!("skipped: a real Slurm cannot run here: {why}");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let games = tmp.path().join("games");
    std::fs::create_dir_all(&games).unwrap();
    std::fs::write(games.join("tiny.toml"), TINY).unwrap();
    std::fs::write(games.join("sweep.toml"), SWEEP).unwrap();
    let cluster = Cluster::start(&tmp.path().join("slurm"));

    let submit = Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments/slurm/submit");
    let o = cluster
        .command(submit.to_str().unwrap())
        .args(["sweep.toml", "3", "out"])
        .env("PEG", bin("peg"))
        .env("PEG_CANARY", "check")
        .current_dir(&games)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    let ids = stdout(&o);
    let id = |what: &str| {
        ids.lines()
            .find_map(|l| l.strip_prefix(what))
            .unwrap_or_else(|| panic!("no {what}job id in {ids}"))
            .trim()
            .to_string()
    };
    let (array, merge) = (id("array "), id("merge "));
    let until = Instant::now() + Duration::from_secs(180);
    let state = loop {
        let s = cluster.job_state(&merge).unwrap_or_default();
        if ["COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL"].contains(&s.as_str()) {
            break s;
        }
        assert!(
            Instant::now() < until,
            "the merge job {merge} is still {s} after 180 s\n{}",
            cluster.logs()
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    let out = games.join("out");
    let logs = || {
        let mut text = String::new();
        for e in std::fs::read_dir(&out).unwrap().flatten() {
            if e.file_name().to_string_lossy().starts_with("slurm-") {
                text += &std::fs::read_to_string(e.path()).unwrap_or_default();
            }
        }
        text
    };
    assert_eq!(state, "COMPLETED", "{}\n{}", logs(), cluster.logs());
    let logs = logs();
    for k in 1..=3 {
        assert!(logs.contains(&format!("shard {k}/3 on")), "{logs}");
        assert!(out.join(format!("parts/part-{k}.csv")).exists());
    }
    assert!(logs.contains("12 of 12 rows"), "{logs}");
    assert_eq!(
        cluster.job_state(&format!("{array}_1")).as_deref(),
        Some("COMPLETED")
    );

    // The same sweep, here and at once.
    let local = peg(
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "local.csv",
            "--summary",
            "--json",
            "--jobs",
            "1",
        ],
        &games,
    );
    assert!(local.status.success(), "{}", stderr(&local));
    let merged_summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert_eq!(
        peg_tests::summary_without_timings(&merged_summary),
        peg_tests::summary_without_timings(&stdout(&local))
    );
    // The same games in the same order: each row's key and trajectory.
    let games_of = |text: String| -> Vec<(String, String)> {
        text.lines()
            .map(|l| {
                let first = l.split(',').next().unwrap_or_default();
                let last = l.rsplit(',').next().unwrap_or_default();
                (first.to_string(), last.to_string())
            })
            .collect()
    };
    let merged = std::fs::read_to_string(out.join("merged.csv")).unwrap();
    let here = std::fs::read_to_string(games.join("local.csv")).unwrap();
    assert_eq!(merged.lines().count(), 13);
    assert_eq!(games_of(merged), games_of(here));
}

/// `submit` refuses bad arguments before it queues anything (no Slurm
/// needed: it exits before calling sbatch).
#[test]
fn submit_refuses_bad_arguments_with_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("sweep.toml"), SWEEP).unwrap();
    let submit = Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments/slurm/submit");
    let cases: [(&[&str], &str); 4] = [
        (&["sweep.toml", "3"], "Usage"),
        (&["sweep.toml", "0", "out"], "at least 1"),
        (&["sweep.toml", "two", "out"], "whole number"),
        (
            &["nowhere.toml", "3", "out"],
            "nowhere.toml: no such sweep file",
        ),
    ];
    for (args, needle) in cases {
        let o = Command::new(&submit)
            .args(args)
            .env("PEG", bin("peg"))
            .current_dir(tmp.path())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!tmp.path().join("out").exists(), "{args:?}: nothing made");
    }
}
