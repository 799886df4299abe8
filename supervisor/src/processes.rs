//! The multi-process host (`docs/processes.md`): one process per role,
//! iceoryx2 shared memory between them, the same [`Referee`] as in process.
//!
//! [`MultiProcess::start`] claims the game's iceoryx2 domain (removing what
//! killed games left), writes the resolved scenario for the world, opens
//! the supervisor's services, spawns `peg-world`, waits for the terrain,
//! checks its digest against its own, spawns one `peg-agent` per role and
//! waits for each hello. Per tick, [`Players::decide_all`] publishes every
//! observation first, then waits (spin, then block on an event) until all
//! answers are in or the per-turn deadline passes: a late agent stays put,
//! counted in `missed_deadlines`. Every wait has a deadline. Dropping the
//! host stops the processes (stop message, then SIGKILL), reaps them and
//! removes the domain's files.
//!
//! Learning modes: each agent process owns its learner during the game, as
//! in process. Its start values go to it after its hello (`values/<role>`,
//! a value file's bytes: the loaded file's learner, or new values from the
//! agent's own stream, drawn here with the same code); at the end a FINISH
//! observation carries its final cell, the agent makes its last update and
//! sends its learner back (`learned/<role>`), and the supervisor checks and
//! saves it like the in-process learners (`learning::save`).

use crate::game::{GameError, Host, Timing};
use crate::learning;
use crate::referee::{PlayerFault, Players, Proposal, Rejection, Tick};
use crate::result::DecisionUs;
use crate::result::{EventKind, EventRecord};
use crate::transport::{self, ProcessHost, agent_err};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use peg_agent::{AgentState, Observation, wire};
use peg_ipc::{Domain, IpcError, OwnerLock, Waited, wait_for};
use peg_learner::{Learner, Rates};
use peg_world::scenario::AgentRole;
use peg_world::shm::{
    self, GameState, MoveMsg, ObsMsg, SchemaError, TerrainHeader, move_kind, outcome_code,
    services, world_event,
};
use peg_world::{Cell, Scenario, Terrain};
use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Why a multi-process game could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("cannot start the {role} process `{cmd}`: {source}")]
    Spawn {
        role: String,
        cmd: String,
        #[source]
        source: std::io::Error,
    },
    #[error("the {role} process `{cmd}` exited ({status}) before it attached")]
    Exited {
        role: String,
        cmd: String,
        status: String,
    },
    #[error("the {role} process `{cmd}` did not attach within {ms} ms")]
    AttachTimeout { role: String, cmd: String, ms: u64 },
    #[error("the {role} process `{cmd}` (peg-agent {version}): {source}")]
    Protocol {
        role: String,
        cmd: String,
        version: String,
        #[source]
        source: SchemaError,
    },
    #[error(
        "the world's terrain (sha256 {world}) differs from the supervisor's ({ours}): peg and peg-world are different builds"
    )]
    TerrainMismatch { world: String, ours: String },
    #[error("{0}")]
    Schema(#[from] SchemaError),
    #[error("interrupted")]
    Interrupted,
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("the command line for the {0} is empty")]
    EmptyCommand(String),
    #[error(transparent)]
    Game(#[from] GameError),
}

/// The programs to start, each a full command line (program and its own
/// options); the supervisor appends `--game ID` and the rest.
#[derive(Debug, Clone)]
pub struct Commands {
    pub world: Vec<String>,
    pub rover: Vec<String>,
    pub evader: Vec<String>,
    pub pursuer: Vec<String>,
}

impl Commands {
    /// `peg-world` and `peg-agent` from `dir` (normally the folder of `peg`).
    pub fn beside(dir: &Path) -> Commands {
        let p = |n: &str| vec![dir.join(n).display().to_string()];
        Commands {
            world: p("peg-world"),
            rover: p("peg-agent"),
            evader: p("peg-agent"),
            pursuer: p("peg-agent"),
        }
    }

    /// Splits a `--*-cmd` value into words (whitespace, no quoting).
    pub fn split(line: &str) -> Vec<String> {
        line.split_whitespace().map(str::to_string).collect()
    }

    /// Splits `line` like [`Commands::split`]; a bare `peg-agent` or
    /// `peg-world` (no folder) means the one beside the running `peg`, as
    /// the default commands do (`peg ctl replace --cmd "peg-agent ..."`).
    pub fn split_beside_peg(line: &str) -> Vec<String> {
        let mut argv = Commands::split(line);
        if let Some(prog) = argv.first_mut()
            && (prog == "peg-agent" || prog == "peg-world")
            && let Some(dir) = std::env::current_exe()
                .ok()
                .and_then(|e| e.parent().map(Path::to_path_buf))
            && dir.join(&*prog).exists()
        {
            *prog = dir.join(&*prog).display().to_string();
        }
        argv
    }

    /// The command line of `role`'s agent.
    pub(crate) fn agent(&self, role: AgentRole) -> &[String] {
        match role {
            AgentRole::Rover => &self.rover,
            AgentRole::Evader => &self.evader,
            AgentRole::Pursuer => &self.pursuer,
        }
    }
}

/// How to launch the processes of a game.
#[derive(Debug, Clone)]
pub struct Launch {
    pub game: String,
    pub commands: Commands,
    /// Longest wait for the world's terrain and for each agent's hello.
    pub attach_timeout: Duration,
    /// The per-turn decision deadline (`--deadline-ms`).
    pub deadline: Duration,
    /// How long the supervisor spins (yielding) before blocking on answers.
    pub spin: Duration,
    /// Base folder of the iceoryx2 domains (`peg_ipc::BASE_DIR`).
    pub base: PathBuf,
    /// What to do when an agent process dies (`docs/processes.md`, "Restarts").
    pub restart: RestartPolicy,
}

/// Restarts of agent processes that die or hang during a game: each is
/// restarted from the state after its last answer, at most `max_restarts`
/// times per agent (a fault beyond that ends the game with an error),
/// after `backoff` doubled per earlier fault of that agent (capped at 5 s).
/// An agent that missed `max_missed` deadlines in a row is taken for hung:
/// killed and restarted the same way (0: never).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RestartPolicy {
    pub max_restarts: u32,
    pub backoff: Duration,
    pub max_missed: u32,
}

impl Default for RestartPolicy {
    fn default() -> Self {
        RestartPolicy {
            max_restarts: 3,
            backoff: Duration::ZERO,
            max_missed: 3,
        }
    }
}

/// Requests remembered per agent, to apply late answers' state deltas:
/// enough for an agent stopped (SIGSTOP, `--max-missed 0`) for a thousand
/// of its turns to come back with a state copy that is still right.
const SENT_KEPT: usize = 1024;

/// How often a wait for answers looks at the agents' processes: a death
/// is noticed within this: a few milliseconds (docs/processes.md, "Restarts").
pub const DEATH_POLL: Duration = Duration::from_millis(2);

/// One process of the game, as `peg ctl status` shows it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ProcessInfo {
    pub role: String,
    pub pid: u32,
    pub state: String,
}

/// What `peg ctl status` answers.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Status {
    pub game: String,
    pub tick: u32,
    pub processes: Vec<ProcessInfo>,
}

/// A child process of the game (either host): its role, command line
/// and exit status once reaped.
#[derive(Debug)]
pub(crate) struct Proc {
    pub(crate) role: String,
    pub(crate) cmd: String,
    pub(crate) child: Child,
    pub(crate) exited: Option<ExitStatus>,
    /// When [`Proc::poll`] first saw it gone.
    pub(crate) exited_at: Option<Instant>,
}

impl Proc {
    /// Starts `argv` with `extra` appended as the process of `role`
    /// ([`crate::child::spawn`]).
    pub(crate) fn spawn(role: &str, argv: &[String], extra: &[&str]) -> Result<Proc, ProcessError> {
        let (child, cmd) = crate::child::spawn(role, argv, extra)?;
        Ok(Proc {
            role: role.to_string(),
            cmd,
            child,
            exited: None,
            exited_at: None,
        })
    }

    pub(crate) fn poll(&mut self) -> Option<ExitStatus> {
        if self.exited.is_none() {
            self.exited = self.child.try_wait().ok().flatten();
            if self.exited.is_some() {
                self.exited_at = Some(Instant::now());
            }
        }
        self.exited
    }

    /// SIGTERM, for a child still attaching (it listens to no stop
    /// message yet): it stops at its next wait slice.
    pub(crate) fn terminate(&mut self) {
        if self.poll().is_none() {
            // SAFETY: signalling our own, not yet reaped, child.
            unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM) };
        }
    }

    /// Kills it unless it is gone already, and reaps it.
    pub(crate) fn kill(&mut self) {
        if self.poll().is_none() {
            let _ = self.child.kill();
            self.exited = self.child.wait().ok();
        }
    }

    /// [`ProcessError::AttachTimeout`] for this process.
    pub(crate) fn attach_timeout(&self, timeout: Duration) -> ProcessError {
        ProcessError::AttachTimeout {
            role: self.role.clone(),
            cmd: self.cmd.clone(),
            ms: timeout.as_millis() as u64,
        }
    }

    /// [`ProcessError::Exited`] (before it attached) for this process.
    pub(crate) fn exited_early(&self, status: ExitStatus) -> ProcessError {
        ProcessError::Exited {
            role: self.role.clone(),
            cmd: self.cmd.clone(),
            status: status.to_string(),
        }
    }

    /// Checks the protocol of its hello `m`.
    pub(crate) fn check_hello(&self, m: &MoveMsg) -> Result<(), ProcessError> {
        shm::check_protocol(m.protocol).map_err(|source| ProcessError::Protocol {
            role: self.role.clone(),
            cmd: self.cmd.clone(),
            version: shm::version_str(&m.version),
            source,
        })
    }
}

/// Waits up to `grace` for `procs` to exit, then kills and reaps the rest.
pub(crate) fn reap_within(mut procs: Vec<&mut Proc>, grace: Duration) {
    let until = Instant::now() + grace;
    while Instant::now() < until && procs.iter_mut().any(|p| p.poll().is_none()) {
        std::thread::sleep(Duration::from_millis(1));
    }
    for p in procs {
        if p.poll().is_none() {
            tracing::warn!(role = %p.role, "did not stop in time: killed");
            p.kill();
        }
    }
}

/// An agent's seat: its services and its numbers.
struct Seat {
    role: AgentRole,
    obs: Publisher<ipc::Service, ObsMsg, ()>,
    obs_ready: Notifier<ipc::Service>,
    moves: Subscriber<ipc::Service, MoveMsg, ()>,
    /// Index of its process in `procs`.
    proc: usize,
    timing: Timing,
    answer: Option<MoveMsg>,
    /// Learning modes: the value services and the values both ways.
    learn: Option<LearnSeat>,
    /// Its command line (program and own options), for restarts.
    argv: Vec<String>,
    /// The agent's state after its last answer (`AgentState::apply` of
    /// each answer's delta): what a restarted process continues from.
    state: AgentState,
    /// The newest observations sent, `(seq, tick, cell)`, to apply late
    /// answers' deltas.
    sent: std::collections::VecDeque<(u64, u32, Cell)>,
    /// This tick's answer was refused unread (a hostile or broken agent).
    refused: Option<Rejection>,
    /// Ticks whose late answers came since [`Host::take_late_answers`].
    late: Vec<u32>,
    /// Deadlines missed in a row (a hang, at `RestartPolicy::max_missed`).
    missed_in_row: u32,
    /// Restarts so far (crashes, hangs, `peg ctl restart` and `replace`),
    /// and faults (crashes and hangs) alone.
    restarts: u32,
    crashes: u32,
    /// The publisher of the last state handed to a restarted process.
    restore: Option<Publisher<ipc::Service, [u8], ()>>,
}

impl Seat {
    /// Takes every message waiting on `move/<role>`: each good MOVE's delta
    /// goes into the state copy, and the answer to `seq` is kept. Anything
    /// else an agent sends refuses this tick's answer (rejected and
    /// counted, never fatal): another kind of message, an answer to no
    /// request, an answer to `seq` for another tick or that cannot be read.
    fn drain(&mut self, seq: u64) {
        while let Ok(Some(m)) = self.moves.receive() {
            let role = self.role.name();
            if m.kind != move_kind::MOVE {
                tracing::warn!(role, kind = m.kind, "not a move: refused");
                self.refuse(Rejection::Malformed);
                continue;
            }
            // Newest first: the answer to this tick is normally the last sent.
            let Some(&(_, tick, at)) = self.sent.iter().rev().find(|(q, _, _)| *q == m.seq) else {
                if m.seq < seq && m.seq > 0 {
                    // Asked so long ago that it is no longer kept: too late
                    // to matter, and no fault of this tick's answer.
                    tracing::warn!(
                        role,
                        seq = m.seq,
                        "answer older than the kept requests: ignored"
                    );
                } else {
                    tracing::warn!(role, seq = m.seq, "answer to no request: refused");
                    self.refuse(Rejection::WrongTick);
                }
                continue;
            };
            if m.tick != tick {
                tracing::warn!(
                    role,
                    seq = m.seq,
                    tick = m.tick,
                    asked = tick,
                    "wrong tick: refused"
                );
                if m.seq == seq {
                    self.refuse(Rejection::WrongTick);
                }
                continue;
            }
            if let Err(e) = wire::answer(&m) {
                tracing::warn!(role, error = %e, "unreadable answer: refused");
                if m.seq == seq {
                    self.refuse(Rejection::Malformed);
                }
                continue;
            }
            match wire::delta(&m, at) {
                Ok(d) => self.state.apply(&d),
                Err(e) => tracing::warn!(role, error = %e, "bad state delta"),
            }
            if m.seq != seq {
                // The agent decided on that tick's observation after all.
                self.late.push(tick + 1);
            }
            if m.seq == seq && self.refused.is_none() {
                self.answer = Some(*m);
            }
        }
    }

    fn refuse(&mut self, why: Rejection) {
        if self.answer.is_none() {
            self.refused.get_or_insert(why);
        }
    }

    /// This tick is answered, one way or the other.
    fn answered(&self) -> bool {
        self.answer.is_some() || self.refused.is_some()
    }
}

/// A learning agent's values: sent at the start, received at the end.
struct LearnSeat {
    values: Publisher<ipc::Service, [u8], ()>,
    learned: Subscriber<ipc::Service, [u8], ()>,
    rates: Rates,
    /// The value file bytes of its start values.
    start: Vec<u8>,
    /// The bytes it sent back, then its checked learner.
    received: Option<Vec<u8>>,
    done: Option<Learner>,
}

/// Turn times of a multi-process game (for the benchmark).
#[derive(Debug, Clone, Default)]
pub struct TurnStats {
    /// From the first observation sent to the last answer in.
    pub turn: Timing,
    /// From an agent's death noticed (within [`DEATH_POLL`]) to its
    /// restarted process's answer in (the recovery benchmark, docs/performance.md).
    pub recovery: Timing,
    /// Turn time minus the slower agent's own decision time.
    pub overhead: Timing,
    /// Each agent's own attach work, as it reports in its hello: node and
    /// ports, plus from the terrain sample found to the view ready (not the
    /// wait for the world to build the terrain; `docs/processes.md`).
    pub attach: Vec<(AgentRole, Duration)>,
    /// Start-up, from [`MultiProcess::start`]: until the world's terrain
    /// was checked, and until every agent's hello.
    pub world_ready: Duration,
    pub started: Duration,
    /// [`crate::transport::play_with`]: the game loop (learned values included), and the
    /// stop (stop messages, reaping, removing the domain).
    pub played: Duration,
    pub stopped: Duration,
}

impl TurnStats {
    /// A turn all of whose answers came in time: its time, and its
    /// overhead over `slowest_ns`, the slowest agent's own decision time.
    pub(crate) fn record_turn(&mut self, turn: Duration, slowest_ns: u64) {
        self.turn.record(turn);
        self.overhead
            .record(turn.saturating_sub(Duration::from_nanos(slowest_ns)));
    }
}

/// The multi-process host. Field order is drop order: ports, then the
/// node, then the domain lock (whose drop removes the domain's files).
pub struct MultiProcess {
    seats: Vec<Seat>,
    wake: Listener<ipc::Service>,
    world: Notifier<ipc::Service>,
    commit: Publisher<ipc::Service, GameState, ()>,
    procs: Vec<Proc>,
    status: Arc<Mutex<Status>>,
    ctl: Option<CtlServer>,
    seq: u64,
    deadline: Duration,
    spin: Duration,
    stats: TurnStats,
    /// Learning modes: the scenario identity of the value files, and how
    /// long to wait for the agents' learned values.
    identity: String,
    finish_timeout: Duration,
    restart: RestartPolicy,
    /// `peg ctl restart ROLE` and `replace ROLE CMD` requests, done at the
    /// next tick boundary.
    requests: Arc<Mutex<Vec<String>>>,
    /// What was done to processes since the last [`Host::take_events`].
    events: Vec<EventRecord>,
    /// The world's command line and arguments, its terrain's digest and
    /// the last committed state: what a restarted world needs.
    world_argv: Vec<String>,
    world_args: Vec<String>,
    digest: String,
    last_commit: Option<GameState>,
    world_restarts: u32,
    node: Option<Node<ipc::Service>>,
    domain: Domain,
    _lock: OwnerLock,
}

impl std::fmt::Debug for MultiProcess {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MultiProcess")
            .field("game", &self.domain.game())
            .field("procs", &self.procs)
            .finish_non_exhaustive()
    }
}

fn iox(what: &'static str) -> impl FnOnce(&dyn std::fmt::Debug) -> IpcError {
    move |e| IpcError::iox(what, e)
}

/// The scenario as the other processes get it: file paths absolute, so
/// that it means the same whatever their working folder.
pub fn portable(s: &Scenario) -> Scenario {
    let mut s = s.clone();
    let cwd = std::env::current_dir().unwrap_or_default();
    for p in [
        &mut s.terrain.dem,
        &mut s.terrain.regions,
        &mut s.terrain.obstacles,
        &mut s.fis.dir,
    ]
    .into_iter()
    .flatten()
    {
        *p = std::fs::canonicalize(&*p).unwrap_or_else(|_| cwd.join(&*p));
    }
    s
}

impl MultiProcess {
    /// Starts the world and the scenario's agents and waits until all are
    /// attached (see the module doc). `terrain` is the supervisor's own
    /// build of the scenario's terrain, for the digest check.
    pub fn start(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
    ) -> Result<MultiProcess, ProcessError> {
        MultiProcess::start_with(scenario, terrain, launch, &[])
    }

    fn spawn(
        &mut self,
        role: &str,
        argv: &[String],
        extra: &[&str],
    ) -> Result<usize, ProcessError> {
        let proc = Proc::spawn(role, argv, extra)?;
        let pid = proc.child.id();
        self.procs.push(proc);
        self.status
            .lock()
            .expect("status lock")
            .processes
            .push(ProcessInfo {
                role: role.to_string(),
                pid,
                state: "starting".into(),
            });
        Ok(self.procs.len() - 1)
    }

    /// Restarts the agent of seat `i` from its last committed state
    /// (`docs/processes.md`, "Restarts"): cleans up the dead process's
    /// iceoryx2 resources, starts the same command line with `--resume`,
    /// waits for its hello and sends it the state on `restore/<role>`.
    /// `argv` replaces the command line (`peg ctl replace`). A fault
    /// (crash or hang) beyond the policy's limit is an error instead.
    ///
    /// A restarted process that dies before it attaches is one more crash:
    /// it is restarted again, against the same limit. Only a
    /// replacement that dies so is an error (the caller puts the previous
    /// program back).
    fn restart(
        &mut self,
        i: usize,
        why: &str,
        kind: EventKind,
        argv: Option<Vec<String>>,
    ) -> Result<(), String> {
        let (mut why, mut kind, mut argv) = (why.to_string(), kind, argv);
        loop {
            let Some(status) = self.restart_once(i, &why, kind, argv.take())? else {
                return Ok(());
            };
            let (role, cmd) = (self.seats[i].role.name(), self.seats[i].argv.join(" "));
            if kind == EventKind::Replace {
                return Err(format!(
                    "the {role} process `{cmd}` (restarted): exited ({status}) before it attached"
                ));
            }
            // That restart happened (the process started), then failed.
            let tick = self.status.lock().expect("status lock").tick + 1;
            self.events
                .push(EventRecord::new(tick, role, kind, &cmd, &why));
            self.seats[i].crashes += 1;
            why = format!("exited ({status}) before it attached");
            kind = EventKind::CrashRestart;
        }
    }

    /// One restart of seat `i` ([`MultiProcess::restart`]): `Some(status)`
    /// when the new process exited before its hello.
    fn restart_once(
        &mut self,
        i: usize,
        why: &str,
        kind: EventKind,
        argv: Option<Vec<String>>,
    ) -> Result<Option<ExitStatus>, String> {
        let crash = matches!(kind, EventKind::CrashRestart | EventKind::HangRestart);
        let role = self.seats[i].role.name();
        let old = self.seats[i].proc;
        let cmd = self.procs[old].cmd.clone();
        let crashes = self.seats[i].crashes;
        if crash && crashes > self.restart.max_restarts {
            return Err(format!(
                "the {role} process `{cmd}` {why}, its crash number {crashes}; giving up \
                 (the restart policy allows {} restarts, --max-restarts)",
                self.restart.max_restarts
            ));
        }
        self.seats[i].restarts += 1;
        tracing::warn!(
            role,
            why,
            restarts = self.seats[i].restarts,
            "restarting the agent"
        );
        if crash && !self.restart.backoff.is_zero() {
            let factor = 1u32 << crashes.saturating_sub(1).min(16);
            std::thread::sleep(
                self.restart
                    .backoff
                    .saturating_mul(factor)
                    .min(Duration::from_secs(5)),
            );
        }
        // Make sure it is gone and reaped, then free its ports.
        self.procs[old].kill();
        if let Some(node) = &self.node {
            let c = node.try_cleanup_dead_nodes();
            tracing::debug!(
                role,
                cleanups = c.cleanups,
                failed = c.failed_cleanups,
                "dead nodes"
            );
        }
        self.seats[i].restore = None;
        let game = self.domain.game().to_string();
        if let Some(argv) = argv {
            self.seats[i].argv = argv;
        }
        let argv = self.seats[i].argv.clone();
        let cmd = argv.join(" ");
        let new = self
            .spawn(role, &argv, &["--game", &game, "--role", role, "--resume"])
            .map_err(|e| e.to_string())?;
        // The new process takes the old one's place.
        self.procs.swap_remove(old);
        self.status
            .lock()
            .expect("status lock")
            .processes
            .swap_remove(old + 1);
        debug_assert_eq!(new, self.procs.len());
        let lost = |what: String| format!("the {role} process `{cmd}` (restarted): {what}");
        let deadline = Instant::now() + self.finish_timeout;
        let mut hello = None;
        {
            let moves = &self.seats[i].moves;
            let p = &mut self.procs[old];
            let got = wait_for(
                &self.wake,
                deadline,
                Duration::ZERO,
                || {
                    while let Ok(Some(m)) = moves.receive() {
                        if m.kind == move_kind::HELLO {
                            hello = Some(*m);
                        }
                    }
                    hello.is_some()
                },
                || p.poll().is_some(),
            )
            .map_err(|e| lost(e.to_string()))?;
            match got {
                Waited::Ready => {}
                Waited::TimedOut => {
                    return Err(lost(format!(
                        "did not attach within {} ms",
                        self.finish_timeout.as_millis()
                    )));
                }
                Waited::Stopped => {
                    return match p.poll() {
                        Some(st) => Ok(Some(st)),
                        None => Err(lost("interrupted".into())),
                    };
                }
            }
        }
        let m = hello.expect("ready means a hello");
        shm::check_protocol(m.protocol).map_err(|e| lost(e.to_string()))?;
        let s = &mut self.seats[i];
        let bytes = s
            .state
            .encode(&self.identity, role)
            .map_err(|e| lost(e.to_string()))?;
        let node = self.node.as_ref().expect("a running game has its node");
        let publisher = services::values(node, &self.domain, &shm::restore_service(role))
            .map_err(|e| lost(e.to_string()))?
            .publisher_builder()
            .initial_max_slice_len(bytes.len())
            .max_loaned_samples(1)
            .create()
            .map_err(|e| lost(format!("restore publisher: {e:?}")))?;
        publisher
            .loan_slice_uninit(bytes.len())
            .map_err(|e| lost(format!("restore loan: {e:?}")))?
            .write_from_slice(&bytes)
            .send()
            .map_err(|e| lost(format!("restore send: {e:?}")))?;
        s.restore = Some(publisher);
        s.missed_in_row = 0;
        let _ = s.obs_ready.notify();
        self.set_state(old, "running");
        tracing::info!(role, bytes = bytes.len(), "agent restarted from its state");
        let tick = self.status.lock().expect("status lock").tick + 1;
        self.events
            .push(EventRecord::new(tick, role, kind, &cmd, why));
        Ok(None)
    }

    /// Restarts the world process after it died: the agents keep
    /// the terrain sample they hold (samples stay readable after their
    /// publisher is gone), the new world publishes the same terrain —
    /// checked against the digest again — and gets the last committed state.
    ///
    /// A restarted world that dies before its terrain is ready is started
    /// again, up to `--max-restarts` times in a row (each one counted and
    /// recorded as a world restart).
    fn restart_world(&mut self, why: &str) -> Result<(), String> {
        let mut why = why.to_string();
        let mut in_a_row = 0;
        loop {
            match self.restart_world_once(&why) {
                Ok(()) => return Ok(()),
                Err(ProcessError::Exited { cmd, status, .. }) => {
                    let tick = self.status.lock().expect("status lock").tick + 1;
                    self.events.push(EventRecord::new(
                        tick,
                        "world",
                        EventKind::WorldRestart,
                        &cmd,
                        &why,
                    ));
                    why = format!("exited ({status}) before its terrain was ready");
                    in_a_row += 1;
                    if in_a_row > self.restart.max_restarts {
                        return Err(format!(
                            "the world process `{cmd}` {why}, {in_a_row} times in a row; \
                             giving up (the restart policy allows {} restarts, --max-restarts)",
                            self.restart.max_restarts
                        ));
                    }
                }
                Err(e) => return Err(format!("the world could not be restarted: {e}")),
            }
        }
    }

    /// One restart of the world ([`MultiProcess::restart_world`]).
    fn restart_world_once(&mut self, why: &str) -> Result<(), ProcessError> {
        self.world_restarts += 1;
        tracing::warn!(why, restarts = self.world_restarts, "restarting the world");
        self.procs[0].kill();
        let node = self.node.as_ref().expect("a running game has its node");
        node.try_cleanup_dead_nodes();
        let terrain_sub = services::terrain(node, &self.domain)?
            .subscriber_builder()
            .create()
            .map_err(|e| iox("terrain subscriber")(&e))?;
        let argv = self.world_argv.clone();
        let args: Vec<String> = self.world_args.clone();
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let new = self.spawn("world", &argv, &args)?;
        self.procs.swap_remove(0);
        self.status
            .lock()
            .expect("status lock")
            .processes
            .swap_remove(1);
        debug_assert_eq!(new, self.procs.len());
        // Only the world is watched: an agent that dies meanwhile is
        // restarted when it is next asked, not taken for the world's fault.
        let header = world_terrain(
            &self.wake,
            &mut self.procs[..1],
            Instant::now() + self.finish_timeout,
            self.finish_timeout,
            &terrain_sub,
        )?;
        same_terrain(header.digest_str(), &self.digest)?;
        if let Some(st) = self.last_commit {
            self.send_commit(st);
        }
        self.set_state(0, "running");
        let tick = self.status.lock().expect("status lock").tick + 1;
        let cmd = argv.join(" ");
        self.events.push(EventRecord::new(
            tick,
            "world",
            EventKind::WorldRestart,
            &cmd,
            why,
        ));
        Ok(())
    }

    /// Hands a committed state to the world. The world is off the turn's
    /// critical path: a failed commit is logged, never fatal to the game.
    fn send_commit(&self, st: GameState) {
        if let Err(e) = self.commit.send_copy(st) {
            tracing::warn!(error = ?e, "commit not sent to the world");
        } else {
            let _ = self
                .world
                .notify_with_custom_event_id(EventId::new(world_event::COMMIT));
        }
    }

    /// At a tick boundary: restarts a dead world, then does the `peg ctl`
    /// requests that came since the last tick.
    fn serve_requests(&mut self) -> Result<(), String> {
        if let Some(st) = self.procs[0].poll() {
            self.restart_world(&format!("exited ({st})"))?;
        }
        let reqs: Vec<String> = std::mem::take(&mut *self.requests.lock().expect("requests"));
        for r in reqs {
            let (verb, rest) = r.split_once(' ').unwrap_or((&r, ""));
            let (role, cmd) = rest.split_once('\t').unwrap_or((rest, ""));
            let Some(i) = self.seats.iter().position(|s| s.role.name() == role) else {
                continue;
            };
            match verb {
                "restart" => {
                    self.restart(
                        i,
                        "restart requested by peg ctl",
                        EventKind::CtlRestart,
                        None,
                    )?;
                }
                "replace" => {
                    let argv = Commands::split_beside_peg(cmd);
                    let previous = self.seats[i].argv.clone();
                    if let Err(e) = self.restart(
                        i,
                        "replacement requested by peg ctl",
                        EventKind::Replace,
                        Some(argv),
                    ) {
                        // A replacement that cannot start or attach must not
                        // end the game: the previous program takes the seat
                        // again, from the same state.
                        tracing::warn!(role, error = %e, "replacement failed: the previous program goes on");
                        self.restart(
                            i,
                            &format!(
                                "replacement `{cmd}` failed ({e}); the previous program goes on"
                            ),
                            EventKind::CtlRestart,
                            Some(previous),
                        )?;
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn set_state(&self, proc: usize, state: &str) {
        if let Some(p) = self
            .status
            .lock()
            .expect("status lock")
            .processes
            .get_mut(proc + 1)
        {
            p.state = state.to_string();
        }
    }

    fn set_state_supervisor(&self, state: &str) {
        self.status.lock().expect("status lock").processes[0].state = state.to_string();
    }

    /// Waits until every learning agent's learned values are in (kept in
    /// its seat), one of them exits first, or `deadline` passes.
    fn wait_learned(&mut self, deadline: Instant) -> Result<Waited, IpcError> {
        let learning: Vec<usize> = self
            .seats
            .iter()
            .filter(|s| s.learn.as_ref().is_some_and(|l| l.received.is_none()))
            .map(|s| s.proc)
            .collect();
        let seats = &mut self.seats;
        let procs = &mut self.procs;
        let ready = || {
            let mut all = true;
            for s in seats.iter_mut() {
                if let Some(l) = &mut s.learn {
                    while let Ok(Some(b)) = l.learned.receive() {
                        l.received = Some(b.payload().to_vec());
                    }
                    all &= l.received.is_some();
                }
            }
            all
        };
        let give_up = || learning.iter().any(|&p| procs[p].poll().is_some());
        wait_for(&self.wake, deadline, self.spin, ready, give_up)
    }

    /// The processes and their states (what `peg ctl status` shows).
    pub fn status(&self) -> Status {
        self.status.lock().expect("status lock").clone()
    }
}

/// `start_with` is [`MultiProcess::start`] for a learning game: each role
/// in `learners` starts from those values, the others from new ones.
impl ProcessHost for MultiProcess {
    fn start_with(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
        learners: &[(AgentRole, Learner)],
    ) -> Result<MultiProcess, ProcessError> {
        let t0 = Instant::now();
        let domain = Domain::under(&launch.game, &launch.base)?;
        for g in peg_ipc::clean_stale_games(&launch.base) {
            tracing::info!(game = %g, "cleaned up after a killed game");
        }
        let lock = domain.claim()?;
        let scenario_path = domain.root().join("scenario.toml");
        std::fs::write(&scenario_path, portable(scenario).to_toml()).map_err(|source| {
            ProcessError::Io {
                path: scenario_path.clone(),
                source,
            }
        })?;
        let node = domain.node("supervisor")?;
        let wake = services::event(&node, &domain, shm::SUPERVISOR_EVENTS)?
            .listener_builder()
            .create()
            .map_err(|e| iox("supervisor listener")(&e))?;
        let world = services::event(&node, &domain, shm::WORLD_EVENTS)?
            .notifier_builder()
            .create()
            .map_err(|e| iox("world notifier")(&e))?;
        let commit = services::commit(&node, &domain)?
            .publisher_builder()
            .create()
            .map_err(|e| iox("commit publisher")(&e))?;
        let terrain_sub = services::terrain(&node, &domain)?
            .subscriber_builder()
            .create()
            .map_err(|e| iox("terrain subscriber")(&e))?;
        let agents = transport::game_agents(scenario)?;
        let status = Arc::new(Mutex::new(Status {
            game: launch.game.clone(),
            tick: 0,
            processes: vec![ProcessInfo {
                role: "supervisor".into(),
                pid: std::process::id(),
                state: "starting".into(),
            }],
        }));
        let requests = Arc::new(Mutex::new(Vec::new()));
        let ctl = CtlServer::start(&domain.ctl_socket(), status.clone(), requests.clone())?;
        let mut host = MultiProcess {
            seats: Vec::new(),
            wake,
            world,
            commit,
            procs: Vec::new(),
            status,
            ctl: Some(ctl),
            seq: 0,
            deadline: launch.deadline,
            spin: launch.spin,
            stats: TurnStats::default(),
            identity: String::new(),
            finish_timeout: launch.attach_timeout,
            restart: launch.restart,
            requests,
            events: Vec::new(),
            world_argv: launch.commands.world.clone(),
            world_args: Vec::new(),
            digest: String::new(),
            last_commit: None,
            world_restarts: 0,
            node: None,
            domain,
            _lock: lock,
        };

        // The terrain is built once per game: the world loads the layers
        // built here (a file beside the scenario, on tmpfs) instead of
        // building them again, which at 3000 x 3000 doubled the start-up
        // (the two builds ran one after the other). A restarted world
        // loads the same file. Then the world, and right after it the
        // agents, which attach while the world publishes.
        let ours = terrain.view().digest();
        host.digest = ours.clone();
        let layers_path = host.domain.root().join("terrain.bin");
        let mut layers = vec![0u8; shm::terrain_len(terrain.view().heights().len(), 0)];
        shm::write_terrain(terrain.view(), "", &mut layers);
        std::fs::write(&layers_path, &layers).map_err(|source| ProcessError::Io {
            path: layers_path.clone(),
            source,
        })?;
        drop(layers);
        let scenario_arg = scenario_path.display().to_string();
        let layers_arg = layers_path.display().to_string();
        host.world_args = [
            "--game",
            &launch.game,
            "--scenario",
            &scenario_arg,
            "--terrain",
            &layers_arg,
            "--digest",
            &ours,
        ]
        .map(String::from)
        .to_vec();
        let world_args = host.world_args.clone();
        let world_args: Vec<&str> = world_args.iter().map(String::as_str).collect();
        host.spawn("world", &launch.commands.world, &world_args)?;
        let attach_deadline = Instant::now() + launch.attach_timeout;
        if scenario.mode.learns() {
            host.identity = learning::identity(scenario, &ours);
        }

        for a in &agents {
            let role = a.role.name();
            let obs = services::obs(&node, &host.domain, role)?
                .publisher_builder()
                .create()
                .map_err(|e| iox("observation publisher")(&e))?;
            let obs_ready = services::event(&node, &host.domain, &shm::obs_service(role))?
                .notifier_builder()
                .create()
                .map_err(|e| iox("observation notifier")(&e))?;
            let moves = services::moves(&node, &host.domain, role)?
                .subscriber_builder()
                .create()
                .map_err(|e| iox("move subscriber")(&e))?;
            let mut start_learner = None;
            let learn = match transport::start_values(scenario, a.role, learners, &host.identity)? {
                Some((rates, learner, start)) => {
                    start_learner = Some(learner);
                    Some(LearnSeat {
                        values: services::values(&node, &host.domain, &shm::values_service(role))?
                            .publisher_builder()
                            .initial_max_slice_len(start.len())
                            .max_loaned_samples(1)
                            .create()
                            .map_err(|e| iox("values publisher")(&e))?,
                        learned: services::values(
                            &node,
                            &host.domain,
                            &shm::learned_service(role),
                        )?
                        .subscriber_builder()
                        .create()
                        .map_err(|e| iox("learned subscriber")(&e))?,
                        rates,
                        start,
                        received: None,
                        done: None,
                    })
                }
                None => None,
            };
            let proc = host.spawn(
                role,
                launch.commands.agent(a.role),
                &["--game", &launch.game, "--role", role],
            )?;
            host.seats.push(Seat {
                role: a.role,
                obs,
                obs_ready,
                moves,
                proc,
                timing: Timing::default(),
                answer: None,
                learn,
                argv: launch.commands.agent(a.role).to_vec(),
                state: AgentState::initial(start_learner),
                sent: std::collections::VecDeque::with_capacity(SENT_KEPT),
                refused: None,
                late: Vec::new(),
                missed_in_row: 0,
                restarts: 0,
                crashes: 0,
                restore: None,
            });
        }
        // The world's terrain, checked; then the agents' hellos.
        let header = world_terrain(
            &host.wake,
            &mut host.procs,
            attach_deadline,
            launch.attach_timeout,
            &terrain_sub,
        )?;
        drop(terrain_sub);
        shm::check_protocol(header.protocol)?;
        same_terrain(header.digest_str(), &ours)?;
        host.set_state(0, "running");
        host.stats.world_ready = t0.elapsed();
        for i in 0..host.seats.len() {
            let proc = host.seats[i].proc;
            let mut hello = None;
            let moves = &host.seats[i].moves;
            let mut bad = None;
            let ready = || {
                while let Ok(Some(m)) = moves.receive() {
                    if m.kind == move_kind::HELLO {
                        hello = Some(*m);
                    } else {
                        bad = Some(*m);
                    }
                }
                hello.is_some() || bad.is_some()
            };
            wait_attach(
                &host.wake,
                &mut host.procs,
                proc,
                attach_deadline,
                launch.attach_timeout,
                ready,
            )?;
            let m = hello.or(bad).expect("ready means a message");
            host.procs[proc].check_hello(&m)?;
            host.stats
                .attach
                .push((host.seats[i].role, Duration::from_nanos(m.decision_ns)));
            let seat = &host.seats[i];
            if let Some(l) = &seat.learn {
                // Its start values, before its first observation.
                l.values
                    .loan_slice_uninit(l.start.len())
                    .map_err(|e| iox("values loan")(&e))?
                    .write_from_slice(&l.start)
                    .send()
                    .map_err(|e| iox("values send")(&e))?;
                seat.obs_ready
                    .notify()
                    .map_err(|e| iox("observation notify")(&e))?;
            }
            host.set_state(proc, "running");
        }
        host.set_state_supervisor("running");
        host.node = Some(node);
        host.stats.started = t0.elapsed();
        tracing::debug!(
            world_ms = host.stats.world_ready.as_secs_f64() * 1e3,
            all_ms = host.stats.started.as_secs_f64() * 1e3,
            "processes started"
        );
        Ok(host)
    }

    /// Turn and overhead times so far.
    fn stats(&self) -> &TurnStats {
        &self.stats
    }

    /// The decision times `role`'s process reported so far (for the benchmark).
    fn timing(&self, role: AgentRole) -> Option<&Timing> {
        self.seats
            .iter()
            .find(|s| s.role == role)
            .map(|s| &s.timing)
    }

    /// Stops every process: a stop message first, SIGKILL after `grace`;
    /// every child is reaped.
    fn shutdown(&mut self, grace: Duration) {
        for s in &self.seats {
            let _ = s.obs.send_copy(wire::stop_msg());
            let _ = s.obs_ready.notify();
        }
        let _ = self
            .world
            .notify_with_custom_event_id(EventId::new(world_event::STOP));
        // A child still attaching listens to no stop message: SIGTERM
        // stops it at its next wait slice.
        let starting: Vec<bool> = {
            let st = self.status.lock().expect("status lock");
            (0..self.procs.len())
                .map(|i| {
                    st.processes
                        .get(i + 1)
                        .is_some_and(|p| p.state == "starting")
                })
                .collect()
        };
        for (p, starting) in self.procs.iter_mut().zip(starting) {
            if starting {
                p.terminate();
            }
        }
        reap_within(self.procs.iter_mut().collect(), grace);
        let statuses: Vec<String> = self
            .procs
            .iter()
            .map(|p| {
                p.exited
                    .map_or("killed".into(), |s| format!("exited ({s})"))
            })
            .collect();
        for (i, s) in statuses.iter().enumerate() {
            self.set_state(i, s);
        }
        if let Some(c) = self.ctl.take() {
            c.stop();
        }
    }
}

/// Waits until `ready`, failing when process `proc` (or any other)
/// exits first, the deadline passes, or a stop signal comes.
fn wait_attach(
    wake: &Listener<ipc::Service>,
    procs: &mut [Proc],
    proc: usize,
    deadline: Instant,
    timeout: Duration,
    ready: impl FnMut() -> bool,
) -> Result<(), ProcessError> {
    let mut dead = None;
    let got = wait_for(wake, deadline, Duration::ZERO, ready, || {
        for (i, p) in procs.iter_mut().enumerate() {
            if let Some(st) = p.poll() {
                dead = Some((i, st));
                return true;
            }
        }
        false
    })?;
    match got {
        Waited::Ready => Ok(()),
        Waited::TimedOut => Err(procs[proc].attach_timeout(timeout)),
        Waited::Stopped => match dead {
            Some((i, st)) => Err(procs[i].exited_early(st)),
            None => Err(ProcessError::Interrupted),
        },
    }
}

/// Waits for the world's terrain sample on `sub` (the world is process 0)
/// and returns its header.
fn world_terrain(
    wake: &Listener<ipc::Service>,
    procs: &mut [Proc],
    deadline: Instant,
    timeout: Duration,
    sub: &Subscriber<ipc::Service, [u8], TerrainHeader>,
) -> Result<TerrainHeader, ProcessError> {
    wait_attach(wake, procs, 0, deadline, timeout, || {
        sub.has_samples().unwrap_or(false)
    })?;
    let sample = sub
        .receive()
        .map_err(|e| iox("terrain receive")(&e))?
        .expect("has_samples said so");
    Ok(*sample.user_header())
}

/// The world's terrain digest `theirs` is the supervisor's own, `ours`.
fn same_terrain(theirs: &str, ours: &str) -> Result<(), ProcessError> {
    if theirs != ours {
        return Err(ProcessError::TerrainMismatch {
            world: theirs.to_string(),
            ours: ours.to_string(),
        });
    }
    Ok(())
}

impl Drop for MultiProcess {
    fn drop(&mut self) {
        self.shutdown(Duration::from_secs(2));
        // Ports, then the node, go before the domain lock removes the files.
        self.seats.clear();
        self.node = None;
    }
}

impl Players for MultiProcess {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        self.decide_all(&[(role, *obs)])
            .pop()
            .unwrap_or_else(|| Err(PlayerFault::Lost("no answer".into())))
    }

    fn decide_all(
        &mut self,
        asks: &[(AgentRole, Observation)],
    ) -> Vec<Result<Proposal, PlayerFault>> {
        let lost = |why: String| -> Vec<Result<Proposal, PlayerFault>> {
            asks.iter()
                .map(|_| Err(PlayerFault::Lost(why.clone())))
                .collect()
        };
        if let Err(e) = self.serve_requests() {
            return lost(e);
        }
        self.seq += 1;
        let seq = self.seq;
        let mut idx = Vec::with_capacity(asks.len());
        let mut sent = Instant::now();
        for (role, obs) in asks {
            let Some(i) = self.seats.iter().position(|s| s.role == *role) else {
                return lost(format!("no {} in this game", role.name()));
            };
            let s = &mut self.seats[i];
            s.answer = None;
            s.refused = None;
            if s.sent.len() == SENT_KEPT {
                s.sent.pop_front();
            }
            s.sent.push_back((seq, obs.tick, obs.position));
            if let Err(e) = s
                .obs
                .send_copy(wire::obs_msg(obs, seq))
                .map(|_| s.obs_ready.notify())
            {
                return lost(format!("observation not sent: {e:?}"));
            }
            idx.push(i);
        }
        let mut restarted = false;
        let mut recovering: Vec<(usize, Instant)> = Vec::new();
        let waited = loop {
            let seats = &mut self.seats;
            let procs = &mut self.procs;
            // The processes of the seats still to answer (bits by index in
            // `procs`): only their deaths end the wait. An agent that
            // answered and then died is restarted when it is next asked;
            // it must not cut the others' turn short.
            let waiting = std::cell::Cell::new(u64::MAX);
            let ready = || {
                let mut all = true;
                let mut mask = 0u64;
                for &i in &idx {
                    // Late answers to earlier ticks only update the state copy.
                    seats[i].drain(seq);
                    if !seats[i].answered() {
                        all = false;
                        mask |= 1u64 << (seats[i].proc % 64);
                    }
                }
                waiting.set(mask);
                all
            };
            let give_up = || {
                let mask = waiting.get();
                procs
                    .iter_mut()
                    .enumerate()
                    .any(|(p, proc)| mask & (1u64 << (p % 64)) != 0 && proc.poll().is_some())
            };
            let waited = peg_ipc::wait_for_sliced(
                &self.wake,
                sent + self.deadline,
                self.spin,
                DEATH_POLL,
                ready,
                give_up,
            );
            if waited.is_err() || peg_ipc::stop_requested() {
                break waited;
            }
            // An agent that died without answering is restarted from its
            // last committed state and asked again (a fresh deadline).
            let mut dead = Vec::new();
            for (k, &i) in idx.iter().enumerate() {
                let s = &mut self.seats[i];
                s.drain(seq);
                if !s.answered()
                    && let Some(st) = self.procs[s.proc].poll()
                {
                    dead.push((k, i, st));
                }
            }
            if dead.is_empty() {
                break waited;
            }
            for (k, i, st) in dead {
                let noticed = self.procs[self.seats[i].proc].exited_at;
                recovering.push((i, noticed.unwrap_or_else(Instant::now)));
                self.seats[i].crashes += 1;
                let why = format!("exited ({st})");
                if let Err(e) = self.restart(i, &why, EventKind::CrashRestart, None) {
                    return lost(e);
                }
                let s = &mut self.seats[i];
                if let Err(e) = s
                    .obs
                    .send_copy(wire::obs_msg(&asks[k].1, seq))
                    .map(|_| s.obs_ready.notify())
                {
                    return lost(format!("observation not sent after the restart: {e:?}"));
                }
            }
            restarted = true;
            sent = Instant::now();
        };
        let all_in_time = !restarted;
        let turn = sent.elapsed();
        for (i, noticed) in recovering {
            if self.seats[i].answer.is_some() {
                self.stats.recovery.record(noticed.elapsed());
            }
        }
        let mut slowest = 0u64;
        let mut all_in = true;
        let mut hung = Vec::new();
        let mut out = Vec::with_capacity(idx.len());
        for &i in &idx {
            let s = &mut self.seats[i];
            let answer = match (s.answer.take(), s.refused.take()) {
                (_, Some(why)) => {
                    all_in = false;
                    s.missed_in_row = 0;
                    Err(PlayerFault::Refused(why))
                }
                (Some(m), None) => match transport::proposal(&m, &mut s.timing, &mut slowest) {
                    Ok(p) => {
                        s.missed_in_row = 0;
                        Ok(p)
                    }
                    // `drain` keeps readable answers only.
                    Err(_) => Err(PlayerFault::Refused(Rejection::Malformed)),
                },
                (None, None) => {
                    all_in = false;
                    let p = &mut self.procs[s.proc];
                    if let Some(st) = p.poll() {
                        // It died after the wait looked: it stays this
                        // tick and is restarted when it is next asked.
                        tracing::warn!(role = s.role.name(), seq, status = %st, "died at the deadline");
                        Err(PlayerFault::Missed)
                    } else if peg_ipc::stop_requested() {
                        Err(PlayerFault::Lost("interrupted".into()))
                    } else if let Err(e) = &waited {
                        Err(PlayerFault::Lost(format!("wait failed: {e}")))
                    } else {
                        s.missed_in_row += 1;
                        tracing::warn!(
                            role = s.role.name(),
                            seq,
                            in_a_row = s.missed_in_row,
                            "missed the deadline"
                        );
                        if self.restart.max_missed > 0 && s.missed_in_row >= self.restart.max_missed
                        {
                            hung.push(i);
                        }
                        Err(PlayerFault::Missed)
                    }
                }
            };
            out.push(answer);
        }
        // A hung agent stays put this tick, as any late one; its process is
        // killed and restarted before the next tick asks it again.
        for i in hung {
            self.seats[i].crashes += 1;
            let why = format!(
                "missed {} deadlines in a row (--max-missed)",
                self.seats[i].missed_in_row
            );
            if let Err(e) = self.restart(i, &why, EventKind::HangRestart, None) {
                return lost(e);
            }
        }
        if all_in && all_in_time {
            self.stats.record_turn(turn, slowest);
        }
        out
    }
}

impl Host for MultiProcess {
    fn restarts(&self, role: AgentRole) -> u32 {
        self.seats
            .iter()
            .find(|s| s.role == role)
            .map_or(0, |s| s.restarts)
    }

    fn decision_us(&self, role: AgentRole) -> DecisionUs {
        self.timing(role).map(Timing::summary).unwrap_or_default()
    }

    fn finish(&mut self, positions: &[(AgentRole, Cell)]) -> Result<(), GameError> {
        if self.seats.iter().all(|s| s.learn.is_none()) {
            return Ok(());
        }
        self.seq += 1;
        let seq = self.seq;
        let tick = self.status.lock().expect("status lock").tick;
        let mut ends = Vec::new();
        for (role, pos) in positions {
            let Some(i) = self
                .seats
                .iter()
                .position(|s| s.role == *role && s.learn.is_some())
            else {
                continue;
            };
            let end = wire::finish_msg(tick, *pos, seq);
            let s = &self.seats[i];
            s.obs
                .send_copy(end)
                .map_err(|e| agent_err(*role, format!("the game's end not sent: {e:?}")))?;
            let _ = s.obs_ready.notify();
            ends.push((i, end));
        }
        let deadline = Instant::now() + self.finish_timeout;
        let waited = loop {
            let waited = self.wait_learned(deadline);
            // A learning agent that died before sending its values is
            // restarted from its state, as during the game, and told the
            // game's end again: it makes the same last update.
            let dead: Vec<(usize, ObsMsg, ExitStatus)> = ends
                .iter()
                .filter(|(i, _)| {
                    self.seats[*i]
                        .learn
                        .as_ref()
                        .is_some_and(|l| l.received.is_none())
                })
                .filter_map(|&(i, end)| Some((i, end, self.procs[self.seats[i].proc].poll()?)))
                .collect();
            if dead.is_empty() || waited.is_err() || peg_ipc::stop_requested() {
                break waited;
            }
            for (i, end, st) in dead {
                let role = self.seats[i].role;
                self.seats[i].crashes += 1;
                self.restart(i, &format!("exited ({st})"), EventKind::CrashRestart, None)
                    .map_err(|e| agent_err(role, e))?;
                let s = &self.seats[i];
                s.obs
                    .send_copy(end)
                    .map_err(|e| agent_err(role, format!("the game's end not sent: {e:?}")))?;
                let _ = s.obs_ready.notify();
            }
        };
        for s in &mut self.seats {
            let Some(l) = &mut s.learn else { continue };
            let Some(bytes) = l.received.take() else {
                let p = &mut self.procs[s.proc];
                let why = match (p.poll(), &waited) {
                    (Some(st), _) => format!("exited ({st}) before it sent its learned values"),
                    (None, Err(e)) => format!("wait for its learned values failed: {e}"),
                    (None, Ok(_)) => format!(
                        "did not send its learned values within {} ms",
                        self.finish_timeout.as_millis()
                    ),
                };
                return Err(agent_err(s.role, why));
            };
            l.done = Some(transport::learned(&bytes, s.role, &self.identity, l.rates)?);
        }
        Ok(())
    }

    fn learners(&self) -> Vec<(AgentRole, Learner)> {
        self.seats
            .iter()
            .filter_map(|s| Some((s.role, s.learn.as_ref()?.done.clone()?)))
            .collect()
    }

    fn take_events(&mut self) -> Vec<EventRecord> {
        std::mem::take(&mut self.events)
    }

    fn world_restarts(&self) -> u32 {
        self.world_restarts
    }

    fn take_late_answers(&mut self) -> Vec<(AgentRole, u32)> {
        let mut out = Vec::new();
        for s in &mut self.seats {
            out.extend(s.late.drain(..).map(|t| (s.role, t)));
        }
        out
    }

    fn committed(&mut self, tick: &Tick) -> Result<(), GameError> {
        let mut st = GameState {
            protocol: shm::PROTOCOL,
            tick: tick.tick,
            outcome: match tick.outcome {
                None => outcome_code::RUNNING,
                Some(crate::Outcome::Captured) => outcome_code::CAPTURED,
                Some(crate::Outcome::Reached) => outcome_code::REACHED,
                Some(crate::Outcome::Timeout) => outcome_code::TIMEOUT,
                Some(crate::Outcome::Stuck) => outcome_code::STUCK,
            },
            ..GameState::default()
        };
        for a in tick.agents() {
            let r = match a.role {
                AgentRole::Rover => 0,
                AgentRole::Evader => 1,
                AgentRole::Pursuer => 2,
            };
            st.present |= 1 << r;
            st.cells[r] = [a.position.x, a.position.y];
        }
        self.send_commit(st);
        self.last_commit = Some(st);
        self.status.lock().expect("status lock").tick = tick.tick;
        Ok(())
    }
}

/// The control channel of a running game: a Unix socket in the game's
/// domain folder answering one-line requests (`status`) with one JSON line.
struct CtlServer {
    path: PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl CtlServer {
    fn start(
        path: &Path,
        status: Arc<Mutex<Status>>,
        requests: Arc<Mutex<Vec<String>>>,
    ) -> Result<CtlServer, ProcessError> {
        let _ = std::fs::remove_file(path);
        let listener = UnixListener::bind(path).map_err(|source| ProcessError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("peg-ctl".into())
            .spawn(move || {
                for conn in listener.incoming() {
                    if flag.load(Ordering::SeqCst) {
                        break;
                    }
                    if let Ok(c) = conn {
                        let _ = serve(c, &status, &requests);
                    }
                }
            })
            .map_err(|source| ProcessError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(CtlServer {
            path: path.to_path_buf(),
            stop,
            thread: Some(thread),
        })
    }

    fn stop(mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the accept.
        let _ = UnixStream::connect(&self.path);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

fn serve(
    c: UnixStream,
    status: &Mutex<Status>,
    requests: &Mutex<Vec<String>>,
) -> std::io::Result<()> {
    c.set_read_timeout(Some(Duration::from_secs(2)))?;
    c.set_write_timeout(Some(Duration::from_secs(2)))?;
    let mut line = String::new();
    BufReader::new(&c).read_line(&mut line)?;
    let reply = match line.trim() {
        "status" => serde_json::to_string(&*status.lock().expect("status lock"))
            .unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}")),
        r if r.starts_with("restart ") || r.starts_with("replace ") => {
            let (verb, rest) = r.split_once(' ').unwrap_or((r, ""));
            let (role, cmd) = rest.split_once('\t').unwrap_or((rest, ""));
            let (role, cmd) = (role.trim(), cmd.trim());
            let known = status
                .lock()
                .expect("status lock")
                .processes
                .iter()
                .any(|p| p.role == role && p.role != "world" && p.role != "supervisor");
            if !known {
                serde_json::json!({"error": format!("no agent `{role}` in this game")}).to_string()
            } else if verb == "replace" && cmd.is_empty() {
                serde_json::json!({"error": "replace needs a command line (--cmd)"}).to_string()
            } else {
                requests
                    .lock()
                    .expect("requests")
                    .push(format!("{verb} {role}\t{cmd}"));
                serde_json::json!({"ok": true, verb: role, "cmd": cmd, "at": "next tick"})
                    .to_string()
            }
        }
        other => serde_json::json!({
            "error": format!("`{other}`: expected `status`, `restart ROLE` or `replace ROLE\tCMD`")
        })
        .to_string(),
    };
    let mut w = &c;
    w.write_all(reply.as_bytes())?;
    w.write_all(b"\n")
}

/// Asks the running game `game` (domains under `base`) one control request.
pub fn ctl_request(game: &str, base: &Path, request: &str) -> Result<String, ProcessError> {
    let domain = Domain::under(game, base)?;
    let path = domain.ctl_socket();
    let io = |source| ProcessError::Io {
        path: path.clone(),
        source,
    };
    let c = UnixStream::connect(&path).map_err(io)?;
    c.set_read_timeout(Some(Duration::from_secs(5)))
        .map_err(io)?;
    let mut w = &c;
    w.write_all(request.as_bytes()).map_err(io)?;
    w.write_all(b"\n").map_err(io)?;
    let mut line = String::new();
    BufReader::new(&c).read_line(&mut line).map_err(io)?;
    Ok(line)
}

/// The final cells by role, for tests of the state service.
pub fn cell_of(st: &GameState, role: AgentRole) -> Option<Cell> {
    let r = match role {
        AgentRole::Rover => 0,
        AgentRole::Evader => 1,
        AgentRole::Pursuer => 2,
    };
    (st.present & (1 << r) != 0).then(|| Cell::new(st.cells[r][0], st.cells[r][1]))
}
