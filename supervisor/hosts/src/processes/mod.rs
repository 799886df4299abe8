//! The multi-process host (`docs/processes.md`): one process per role, the
//! same [`peg_game::Referee`] as in process, over either transport: a [`Link`]
//! carries the messages ([`ShmLink`]: iceoryx2 shared memory and a world
//! process; [`UdsLink`]: Unix sockets, the terrain sent by the supervisor).
//! Everything else is the host's, the same over both: attach, turns and
//! deadlines, refused answers, restarts of dead, hung or replaced agents
//! from their state after their last answer, `peg ctl`, the learning
//! agents' values.
//!
//! [`MultiProcess::start`] opens the link (for iceoryx2: claims the game's
//! domain, removing what killed games left, and writes the scenario and
//! the terrain's layers for the world), starts the world (iceoryx2) and one
//! `peg-agent` per role, checks the world's terrain digest against its
//! own and waits for each hello. Per tick, [`Players::decide_all`] sends
//! every observation first, then waits (spin, then block) until all
//! answers are in or the per-turn deadline passes: a late agent stays put,
//! counted in `missed_deadlines`. Every wait has a deadline. Dropping the
//! host stops the processes (stop message, then SIGKILL), reaps them and
//! closes the link (removing its files).
//!
//! Learning modes: each agent process owns its learner during the game, as
//! in process. Its start values go to it after its hello (a value file's
//! bytes: the loaded file's learner, or new values from the agent's own
//! stream, drawn here with the same code); at the end a FINISH observation
//! carries its final cell, the agent makes its last update and sends its
//! learner back, and the supervisor checks and saves it like the
//! in-process learners (`learning::save`).
//!
//! The host is split along its phases: [`start`] (open the link, start the
//! world, attach the agents; stop them), [`turn`] (one turn: every
//! observation out, every answer in; the game's end), [`restart`] (dead,
//! hung or replaced agents, a dead world), [`ctl`] (`peg ctl` requests at
//! tick boundaries) and [`proc`] (a child process); the transports are
//! [`link`] (the trait and the wait over it), [`shm`] and [`uds`];
//! [`play`] plays a whole game over the transport a user chose;
//! [`series`] plays the next game on the same processes.

mod ctl;
mod link;
mod play;
mod proc;
mod restart;
mod series;
mod shm;
mod spare;
mod start;
mod turn;
mod uds;
mod zenoh;

use ctl::CtlServer;
pub use ctl::ctl_request;
pub use link::Link;
use link::{Bytes, Inbound, wait_until};
pub use play::{Transport, play, play_with};
use proc::Exit;
pub(crate) use proc::{Proc, reap_within};
pub use restart::SPARE_TOOK_OVER;
pub use series::{Layout, ProcessSet, Processes};
pub use shm::ShmLink;
pub use uds::UdsLink;
pub use zenoh::ZenohLink;

/// The host over Unix sockets (`--transport uds`).
pub type UdsHost = MultiProcess<UdsLink>;
/// The host over zenoh.
pub type ZenohHost = MultiProcess<ZenohLink>;

use peg_agent::{AgentState, Observation};
use peg_game::game::{GameError, Host, Timing};
use peg_game::learning;
use peg_game::referee::{PlayerFault, Players, Proposal, Rejection, Tick};
use peg_game::result::DecisionUs;
use peg_game::result::{EventKind, EventRecord};
use peg_ipc::{Domain, IpcError, Waited};
use peg_learner::{Coding, Learner, Rates};
use peg_protocol::shm::{GameState, MoveMsg, SchemaError, move_kind};
use peg_protocol::wire;
use peg_world::scenario::AgentRole;
use peg_world::{Cell, Scenario, Terrain};
use start::agent_err;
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
    /// The zenoh transport: a session or port that could not be had.
    #[error("{0}")]
    Net(String),
    #[error(
        "no process took the {role}'s remote seat within {ms} ms; on the agent's host run: {cmd}"
    )]
    SeatNotTaken { role: String, cmd: String, ms: u64 },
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
    /// `--transport zenoh`: the endpoint the supervisor listens on
    /// (`tcp/HOST:PORT`); `None`, a free port on loopback.
    pub listen: Option<String>,
    /// Seats whose process another host starts (`--remote`).
    pub remote: RemoteSeats,
}

/// Seats whose process the supervisor does not start: a process on
/// another host joins them, and that host starts it again after a fault
/// (`peg run --remote ROLE`, zenoh only; docs/processes.md, "Remote
/// seats").
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RemoteSeats {
    pub roles: Vec<AgentRole>,
    /// How long to wait for a process to take a remote seat, at the start
    /// and after each fault (`--seat-wait-ms`).
    pub wait: Duration,
}

/// What the host of a remote seat runs to take it: `peg-agent --game ID
/// --role ROLE`, the link's arguments (`link_args`), `--keep-seat`.
pub fn remote_agent_command(game: &str, role: AgentRole, link_args: &[String]) -> String {
    format!(
        "peg-agent --game {game} --role {} {} --keep-seat",
        role.name(),
        link_args.join(" ")
    )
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
    /// Keep a warm spare process per agent, started ahead, that takes the
    /// seat over when its process dies or hangs (`--warm-spares`,
    /// docs/processes.md, "Warm spares"; iceoryx2 only).
    pub warm_spares: bool,
}

impl Default for RestartPolicy {
    fn default() -> Self {
        RestartPolicy {
            max_restarts: 3,
            backoff: Duration::ZERO,
            max_missed: 3,
            warm_spares: false,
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
    /// A remote seat's: the pid on its own host (0 until one joined).
    pub pid: u32,
    pub state: String,
    /// A remote seat (`--remote`): its process runs on another host.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub remote: bool,
}

/// What `peg ctl status` answers.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Status {
    pub game: String,
    /// `iceoryx2`, `uds` or `zenoh`: a watcher needs iceoryx2 (the world's `state`).
    pub transport: &'static str,
    pub tick: u32,
    pub processes: Vec<ProcessInfo>,
    /// The warm spares waiting (`--warm-spares`), state `spare`; empty without.
    pub spares: Vec<ProcessInfo>,
}

/// An agent's seat: its process and its numbers (its messages go
/// through the link's seat of the same index).
struct Seat {
    role: AgentRole,
    /// Index of its process in `procs`.
    proc: usize,
    timing: Timing,
    answer: Option<MoveMsg>,
    /// Learning modes: the values both ways.
    learn: Option<LearnSeat>,
    /// Its command line (program and own options), for restarts.
    argv: Vec<String>,
    /// What the link appends to its command line after `--role ROLE`.
    link_args: Vec<String>,
    /// The agent's state after its last answer (`AgentState::apply` of
    /// each answer's delta): what a restarted process continues from.
    state: AgentState,
    /// The newest observations sent, `(seq, tick, cell)`, to apply late
    /// answers' deltas.
    sent: std::collections::VecDeque<(u64, u32, Cell)>,
    /// This tick's answer was refused unread (a hostile or broken agent).
    refused: Option<Rejection>,
    /// Why its link was lost (its process is restarted when it is next
    /// waited for).
    lost: Option<String>,
    /// Ticks whose late answers came since [`Host::take_late_answers`].
    late: Vec<u32>,
    /// Deadlines missed in a row (a hang, at `RestartPolicy::max_missed`).
    missed_in_row: u32,
    /// Restarts so far (crashes, hangs, `peg ctl restart` and `replace`),
    /// and faults (crashes and hangs) alone.
    restarts: u32,
    crashes: u32,
    /// When its restarted process was sent its state (until its answer).
    restored_at: Option<Instant>,
    /// Its warm spare, and how many spares failed to start or died waiting.
    spare: Option<Proc>,
    spare_failures: u32,
    /// A remote seat: another host starts its process (`Launch::remote`).
    remote: bool,
}

impl Seat {
    /// Takes every message waiting on seat `i` of `link`: each good MOVE's
    /// delta goes into the state copy, and the answer to `seq` is kept.
    /// Anything else an agent sends refuses this tick's answer (rejected
    /// and counted, never fatal): another kind of message, an answer to no
    /// request, an answer to `seq` for another tick or that cannot be read.
    fn drain(&mut self, link: &mut impl Link, i: usize, seq: u64) {
        if self.lost.is_some() {
            return;
        }
        loop {
            match link.receive(i) {
                Ok(Some(Inbound::Move(m))) => self.take(&m, seq),
                Ok(Some(Inbound::Learned(_))) => {
                    tracing::warn!(
                        role = self.role.name(),
                        "values where a move belongs: refused"
                    );
                    self.refuse(Rejection::Malformed);
                }
                Ok(Some(Inbound::Garbage(e))) => {
                    tracing::warn!(role = self.role.name(), error = %e, "malformed answer refused");
                    self.refuse(Rejection::Malformed);
                }
                Ok(None) => return,
                Err(why) => {
                    tracing::warn!(role = self.role.name(), why, "link lost");
                    self.lost = Some(why);
                    return;
                }
            }
        }
    }

    /// One message [`Seat::drain`] took.
    fn take(&mut self, m: &MoveMsg, seq: u64) {
        let role = self.role.name();
        if m.kind != move_kind::MOVE {
            tracing::warn!(role, kind = m.kind, "not a move: refused");
            self.refuse(Rejection::Malformed);
            return;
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
            return;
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
            return;
        }
        if let Err(e) = wire::answer(m) {
            tracing::warn!(role, error = %e, "unreadable answer: refused");
            if m.seq == seq {
                self.refuse(Rejection::Malformed);
            }
            return;
        }
        match wire::delta(m, at) {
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
    rates: Rates,
    /// The state coding of its start values: its learned values must have it.
    coding: Coding,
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
    /// Where [`TurnStats::recovery`] goes, restart by restart.
    pub restart_phases: RestartPhases,
    /// Turn time minus the slower agent's own decision time.
    pub overhead: Timing,
    /// Each agent's own attach work, as it reports in its hello: node and
    /// ports, plus from the terrain sample found to the view ready (not the
    /// wait for the world to build the terrain; `docs/processes.md`).
    pub attach: Vec<(AgentRole, Duration)>,
    /// Start-up, from [`MultiProcess::start`]: until the world's terrain
    /// was checked, and until every agent's hello (`phases.total()`).
    pub world_ready: Duration,
    pub started: Duration,
    /// The start-up by phase, in order; they add up to `started`.
    pub phases: StartPhases,
    /// [`play_with`]: the game loop (learned values included), and the
    /// stop (stop messages, reaping, removing the domain).
    pub played: Duration,
    pub stopped: Duration,
}

/// Where a game's start-up goes ([`MultiProcess::start`]'s phases, in
/// order; `peg bench --json`: `startup_phases_ms`).
#[derive(Debug, Clone, Copy, Default)]
pub struct StartPhases {
    /// Claiming the domain and opening the link (iceoryx2: the node, the
    /// services, the scenario and terrain files), the control socket.
    pub open: Duration,
    /// Spawning the world process (iceoryx2 only).
    pub spawn_world: Duration,
    /// Each agent's seat and start values, and spawning its process.
    pub spawn_agents: Duration,
    /// Waiting for the world's terrain and checking its digest.
    pub world_ready: Duration,
    /// Waiting for every agent's hello (their attach).
    pub attach: Duration,
}

/// Where the time from an agent's death to its restarted process's
/// answer goes ([`TurnStats::recovery`]), phase by phase, in order; they
/// add up to it within the turn loop's bookkeeping.
#[derive(Debug, Clone, Default)]
pub struct RestartPhases {
    /// From the process's exit (as `waitpid` saw it) to the restart's
    /// start: noticing the death.
    pub notice: Timing,
    /// Killing and reaping the old process, freeing its seat on the link.
    pub reset: Timing,
    /// Spawning the new process (`fork` and `exec` returned).
    pub spawn: Timing,
    /// Waiting for its hello: the process's start, its node and ports,
    /// the terrain, its systems.
    pub hello: Timing,
    /// Of [`RestartPhases::hello`], the attach work the agent reports in
    /// its hello (node and ports, the terrain view).
    pub agent_attach: Timing,
    /// From its state sent to its answer in: decoding the state, the
    /// observation, the first decision.
    pub answer: Timing,
}

impl RestartPhases {
    /// Adds every time recorded in `other` (the games of a benchmark).
    pub fn add(&mut self, other: &RestartPhases) {
        for ((_, a), (_, b)) in self.named_mut().into_iter().zip(other.named()) {
            a.add(b);
        }
    }

    fn named_mut(&mut self) -> [(&'static str, &mut Timing); 6] {
        [
            ("notice", &mut self.notice),
            ("reset", &mut self.reset),
            ("spawn", &mut self.spawn),
            ("hello", &mut self.hello),
            ("agent_attach", &mut self.agent_attach),
            ("answer", &mut self.answer),
        ]
    }

    /// The phases by name, in order (`agent_attach` is inside `hello`).
    pub fn named(&self) -> [(&'static str, &Timing); 6] {
        [
            ("notice", &self.notice),
            ("reset", &self.reset),
            ("spawn", &self.spawn),
            ("hello", &self.hello),
            ("agent_attach", &self.agent_attach),
            ("answer", &self.answer),
        ]
    }
}

impl StartPhases {
    /// The phases by name, in order.
    pub fn named(&self) -> [(&'static str, Duration); 5] {
        [
            ("open", self.open),
            ("spawn_world", self.spawn_world),
            ("spawn_agents", self.spawn_agents),
            ("world_ready", self.world_ready),
            ("attach", self.attach),
        ]
    }

    /// The whole start-up: the phases one after the other.
    pub fn total(&self) -> Duration {
        self.named().iter().map(|(_, d)| *d).sum()
    }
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

/// What a restarted world needs: its command line and arguments, its
/// terrain's digest and the last committed state.
struct World {
    argv: Vec<String>,
    args: Vec<String>,
    digest: String,
    last_commit: Option<GameState>,
    restarts: u32,
}

/// The multi-process host over the link `L`. Field order is drop order:
/// the link goes last (its drop removes the game's files).
pub struct MultiProcess<L: Link = ShmLink> {
    seats: Vec<Seat>,
    /// The world first (links with a world), then the agents.
    procs: Vec<Proc>,
    status: Arc<Mutex<Status>>,
    ctl: Option<CtlServer>,
    seq: u64,
    deadline: Duration,
    spin: Duration,
    stats: TurnStats,
    /// Learning modes: the scenario identity of the value files, and how
    /// long to wait for the agents' learned values (and a restarted
    /// process's hello).
    identity: String,
    finish_timeout: Duration,
    /// How long a remote seat waits for its process (`RemoteSeats::wait`).
    seat_wait: Duration,
    restart: RestartPolicy,
    /// `peg ctl restart ROLE` and `replace ROLE CMD` requests, done at the
    /// next tick boundary.
    requests: Arc<Mutex<Vec<String>>>,
    /// What was done to processes since the last [`Host::take_events`].
    events: Vec<EventRecord>,
    world: Option<World>,
    game: String,
    /// Games these processes played before the current one, and the
    /// digest of the current game's terrain (`series`).
    games: u32,
    terrain_digest: String,
    link: L,
}

impl<L: Link> std::fmt::Debug for MultiProcess<L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MultiProcess")
            .field("game", &self.game)
            .field("transport", &L::NAME)
            .field("procs", &self.procs)
            .finish_non_exhaustive()
    }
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

impl<L: Link> Drop for MultiProcess<L> {
    fn drop(&mut self) {
        self.shutdown(Duration::from_secs(2));
    }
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
