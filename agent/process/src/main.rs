//! `peg-agent`: one agent of a multi-process game (`docs/processes.md`).
//! Started by `peg run`, which appends `--game ID --role ROLE`.
//!
//! It attaches to the world's terrain sample (read in place, read-only:
//! the decision's window points into shared memory), builds the same agent
//! the in-process host builds from the scenario the world published, says
//! hello, and then answers each observation of its own `obs/<role>`
//! service with a move on `move/<role>`, timing its own decision.
//!
//! The services it opens (`shm_link.rs`): `terrain` (subscriber),
//! `obs/<role>` (subscriber), `move/<role>` (publisher), the value
//! services of its role and the wake-up events. None of them carries the
//! opponent's position beyond the intel the referee puts in this agent's
//! observation.
//!
//! With `--transport uds --socket PATH` the same turns go over a Unix
//! socket instead (`uds.rs`): the supervisor sends the terrain as bytes.
//! Each transport attaches its own way and then implements [`Link`]; the
//! agent's set-up ([`build`]), its life once attached ([`serve`]: hello,
//! resume or start values, one answer per request) and the
//! per-observation step ([`step`]) are the same over both.

use anyhow::{Context, Result, bail};
use clap::Parser;
use peg_agent::{AgentConfig, Network, Player, Policy, Window};
use peg_learner::{Rates, values};
use peg_protocol::shm::{self, MoveMsg, ObsMsg, TerrainHeader, move_kind, obs_kind};
use peg_protocol::wire;
use peg_world::scenario::{AgentRole, Origin};
use peg_world::{Cell, Scenario, TerrainView};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

mod shm_link;
mod spare;
mod uds;
mod zenoh_link;

/// `--transport`: how the agent talks to the supervisor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Transport {
    Iceoryx2,
    Uds,
    /// zenoh over TCP, to a supervisor on this host or another (`--connect`).
    Zenoh,
}

#[derive(Debug, Parser)]
#[command(name = "peg-agent", version, about = "One agent process of a peg game")]
struct Args {
    /// The game to join (names the shared-memory domain).
    #[arg(long, value_name = "ID")]
    game: String,
    /// rover, evader or pursuer.
    #[arg(long, value_name = "ROLE")]
    role: AgentRole,
    /// Give up attaching to the terrain after this long.
    #[arg(long, value_name = "MS", default_value_t = 10_000)]
    attach_timeout_ms: u64,
    /// Exit when no observation came for this long.
    #[arg(long, value_name = "S", default_value_t = 3600)]
    idle_timeout_s: u64,
    /// Spin this long (yielding) before blocking on the next observation.
    #[arg(long, value_name = "US", default_value_t = 200)]
    spin_us: u64,
    /// Test hook: sleep this long before answering each observation.
    #[arg(long, value_name = "MS", hide = true)]
    delay_ms: Option<u64>,
    /// Test hook: --delay-ms only once, at the first decision on tick N or
    /// later, in a first process (not a restarted one).
    #[arg(long, value_name = "N", hide = true, requires = "delay_ms")]
    delay_at_tick: Option<u32>,
    /// Test hook: announce this protocol version instead of ours.
    #[arg(long, value_name = "N", hide = true)]
    protocol: Option<u32>,
    /// A restart (appended by the supervisor): continue from the state
    /// the supervisor sends on `restore/<role>` after the hello.
    #[arg(long)]
    resume: bool,
    /// A warm spare (appended by `peg run --warm-spares` with --resume):
    /// attach and open the role's ports, then wait for one byte on
    /// standard input before the hello (end of input: exit); the
    /// supervisor writes it when the seat's process died.
    #[arg(long, requires = "resume")]
    spare: bool,
    /// Test hook: exit with status 3 after its first decision on tick N or
    /// later, before answering (a first process only, unless --crash-on-resume).
    #[arg(long, value_name = "N", hide = true)]
    crash_at_tick: Option<u32>,
    /// Test hook: --crash-at-tick only from the N-th game this process
    /// serves on (0: its first; processes that stay).
    #[arg(long, value_name = "N", hide = true, requires = "crash_at_tick")]
    crash_at_game: Option<u32>,
    /// Test hook: --crash-at-tick applies to restarted processes too.
    #[arg(long, hide = true)]
    crash_on_resume: bool,
    /// Test hook: --crash-at-tick exits right after answering instead of
    /// before (the answer counts; the process is gone for the next tick).
    #[arg(long, hide = true)]
    crash_after_answer: bool,
    /// Test hook: a restarted process (--resume) that reads a number N > 0
    /// in FILE writes N - 1 there and SIGKILLs itself right before its
    /// hello (a death during start-up, with its node and ports open).
    #[arg(long, value_name = "FILE", hide = true)]
    die_before_hello: Option<PathBuf>,
    /// How to talk to the supervisor: iceoryx2 shared memory, or a Unix
    /// socket (`--socket`; appended by `peg run --transport uds`).
    #[arg(long, value_enum, default_value = "iceoryx2")]
    transport: Transport,
    /// With --transport uds: the supervisor's socket to connect to.
    #[arg(long, value_name = "PATH", required_if_eq("transport", "uds"))]
    socket: Option<PathBuf>,
    /// With --transport zenoh: the supervisor's endpoint, tcp/HOST:PORT
    /// (its `peg run --transport zenoh --listen`).
    #[arg(
        long,
        value_name = "tcp/HOST:PORT",
        required_if_eq("transport", "zenoh")
    )]
    connect: Option<String>,
    /// With --transport zenoh: keep the terrains' layers in DIR, by digest,
    /// so that the next process on this host (a restart, the other role, a
    /// later game) gets only the scenario over the network.
    #[arg(long, value_name = "DIR", requires = "connect")]
    terrain_cache: Option<PathBuf>,
    /// With --transport zenoh: keep this seat filled. Wait for the
    /// supervisor however long it takes, and after each game, a lost
    /// supervisor or a failure join the seat again (the next `peg run
    /// --remote ROLE` of this game id), until SIGINT or SIGTERM. A seat
    /// joined while its game runs continues from the supervisor's copy of
    /// the state (docs/processes.md, "Remote seats").
    #[arg(long, requires = "connect", conflicts_with = "resume")]
    keep_seat: bool,
    /// Test hook: at the first decision on tick N or later, answer with a
    /// message that cannot be read instead of the move.
    #[arg(long, value_name = "N", hide = true)]
    garbage_at_tick: Option<u32>,
    /// How to decide: fuzzy (the thesis agent), greedy or dstar
    /// (docs/policies.md). Overrides the scenario's `policy` of this role.
    #[arg(long, value_name = "NAME")]
    policy: Option<Policy>,
}

fn main() -> ExitCode {
    // SIGINT/SIGTERM, and the supervisor's death, stop the agent at its
    // next wait; it then leaves cleanly.
    let parent = peg_ipc::process::start_child();
    let args = Args::parse();
    let ran = match args.transport {
        Transport::Iceoryx2 => shm_link::run(&args),
        Transport::Uds => uds::run(&args),
        Transport::Zenoh => zenoh_link::run(&args),
    };
    // Every node and port is dropped by now.
    let game = (args.transport == Transport::Iceoryx2).then_some(args.game.as_str());
    let who = format!("peg-agent ({})", args.role.name());
    let ran = ran
        .as_ref()
        .map_err(|e| e.as_ref() as &(dyn std::error::Error + 'static));
    peg_ipc::process::exit_child(&who, game, parent, ran.copied())
}

/// Value-file bytes the supervisor hands the agent after its hello.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bytes {
    /// Learning modes: its start values.
    Values,
    /// A restart (`--resume`): the state to continue from.
    Restore,
}

/// How a process's game begins after its hello.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Start {
    /// A first process: its start values (learning modes), then requests.
    Fresh,
    /// A restart (`--resume`): the state to continue from.
    Resume,
    /// As the supervisor's first message says: a state to continue from,
    /// start values or the first request (zenoh: a process that joined a
    /// seat by itself cannot know whether its game is under way).
    Told,
}

/// The supervisor's first message after the hello ([`Start::Told`]).
enum First {
    Restore(Vec<u8>),
    Values(Vec<u8>),
    Obs(ObsMsg),
}

/// This process continues a game from the supervisor's state (`--resume`,
/// or a [`First::Restore`]); the test hooks of a first process are off.
static RESUMED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn resumed(args: &Args) -> bool {
    args.resume || RESUMED.load(std::sync::atomic::Ordering::Relaxed)
}

/// What one wait for the supervisor brought.
enum Received<T> {
    Got(T),
    TimedOut,
    /// A stop signal, or the supervisor went away.
    Stopped,
}

/// What the agent's loop needs of its transport once the terrain is in
/// hand (`shm.rs`: iceoryx2, `uds.rs`: a Unix socket).
trait Link {
    /// Sends the hello or an answer.
    fn say(&mut self, m: &MoveMsg) -> Result<()>;
    /// Sends an answer that does not decode (the `--garbage-at-tick` hook).
    fn say_garbage(&mut self) -> Result<()>;
    /// Sends the learned values (a value file's bytes).
    fn send_learned(&mut self, bytes: &[u8]) -> Result<()>;
    /// Waits until `deadline` for the bytes `what`.
    fn receive_bytes(&mut self, what: Bytes, deadline: Instant) -> Result<Received<Vec<u8>>>;
    /// Waits until `deadline` for the next request, keeping only the
    /// newest: an older one was answered too late already.
    fn next_obs(&mut self, deadline: Instant) -> Result<Received<ObsMsg>>;
    /// [`Start::Told`]: waits until `deadline` for the supervisor's first
    /// message after the hello.
    fn first_message(&mut self, _deadline: Instant) -> Result<Received<First>> {
        bail!("only a zenoh agent is told how its game begins")
    }
}

/// The one wait for bytes after the hello (the start values or the state
/// to resume from); `None` when the agent is told to stop.
fn receive_once(link: &mut impl Link, what: Bytes, args: &Args) -> Result<Option<Vec<u8>>> {
    let deadline = Instant::now() + Duration::from_millis(args.attach_timeout_ms);
    match link.receive_bytes(what, deadline)? {
        Received::Got(b) => Ok(Some(b)),
        Received::Stopped => Ok(None),
        Received::TimedOut => bail!(
            "no {} from the supervisor within {} ms",
            match what {
                Bytes::Values => "start values",
                Bytes::Restore => "state to resume from",
            },
            args.attach_timeout_ms
        ),
    }
}

/// What ended [`serve`]: a STOP (or the supervisor gone), or the NEXT
/// message of a process set's next game.
enum Served {
    Stop,
    Next(ObsMsg),
}

/// The agent's life once attached, over either transport: the hello,
/// then (as `start` says) the state to resume from or the start values,
/// then one answer per request until STOP or NEXT.
fn serve(
    link: &mut impl Link,
    view: TerrainView<'_>,
    mut agent: Player,
    rates: Option<Rates>,
    attach: Duration,
    args: &Args,
    start: Start,
) -> Result<Served> {
    let role = args.role.name();
    if start == Start::Resume
        && let Some(file) = &args.die_before_hello
    {
        die_before_hello(file);
    }
    link.say(&hello(args, attach))?;
    // The scenario identity the start values were saved under, echoed in
    // the learned values; a first request that came with the news.
    let Some((identity, mut pending)) = begin(link, &mut agent, rates, args, start)? else {
        return Ok(Served::Stop);
    };
    let idle = Duration::from_secs(args.idle_timeout_s);
    let mut garbage_sent = false;
    loop {
        let m = match pending.take() {
            Some(m) => m,
            None => match link.next_obs(Instant::now() + idle)? {
                Received::Got(m) => m,
                Received::Stopped => return Ok(Served::Stop),
                Received::TimedOut => bail!("no observation for {} s", args.idle_timeout_s),
            },
        };
        match step(&mut agent, view, &m, args, &identity)? {
            Step::Stop => return Ok(Served::Stop),
            Step::Next => return Ok(Served::Next(m)),
            Step::Learned(Some(bytes)) => {
                link.send_learned(&bytes)?;
                tracing::debug!(role, tick = m.tick, "learned values sent");
            }
            Step::Learned(None) => {}
            Step::Answer(_)
                if !garbage_sent && args.garbage_at_tick.is_some_and(|t| m.tick >= t) =>
            {
                garbage_sent = true;
                tracing::warn!(role, tick = m.tick, "test hook: a malformed answer");
                link.say_garbage()?;
            }
            Step::Answer(msg) => {
                link.say(&msg)?;
                if crash_now(args, m.tick) && args.crash_after_answer {
                    tracing::warn!(role, tick = m.tick, "test hook: crashing after the answer");
                    std::process::exit(3);
                }
            }
        }
    }
}

/// How the game begins after the hello (`start`): the state restored, the
/// start values set, or neither; the scenario identity of the values and
/// a first request already in hand. `None`: told to stop.
fn begin(
    link: &mut impl Link,
    agent: &mut Player,
    rates: Option<Rates>,
    args: &Args,
    start: Start,
) -> Result<Option<(String, Option<ObsMsg>)>> {
    let role = args.role.name();
    let first = match (start, rates) {
        (Start::Resume, _) => receive_once(link, Bytes::Restore, args)?.map(First::Restore),
        (Start::Fresh, Some(_)) => receive_once(link, Bytes::Values, args)?.map(First::Values),
        (Start::Fresh, None) => return Ok(Some((String::new(), None))),
        (Start::Told, _) => {
            let idle = Duration::from_secs(args.idle_timeout_s);
            match link.first_message(Instant::now() + idle)? {
                Received::Got(f) => Some(f),
                Received::Stopped => None,
                Received::TimedOut => {
                    bail!("nothing from the supervisor for {idle:?} after the hello")
                }
            }
        }
    };
    let Some(first) = first else {
        return Ok(None);
    };
    Ok(Some(match (first, rates) {
        (First::Restore(bytes), _) => {
            let (state, identity) = peg_agent::AgentState::decode(&bytes, role, rates)?;
            agent.restore(state);
            RESUMED.store(true, std::sync::atomic::Ordering::Relaxed);
            tracing::info!(role, "resumed from the supervisor's state");
            (identity, None)
        }
        (First::Values(bytes), Some(rates)) => {
            (start_values(agent, &bytes, args.role, rates)?, None)
        }
        (First::Values(_), None) => bail!("start values for an agent that does not learn"),
        (First::Obs(_), Some(_)) => bail!("a request before the start values of a learning agent"),
        (First::Obs(m), None) => (String::new(), Some(m)),
    }))
}

/// A terrain as a stream link (UDS, zenoh) received it: its header and
/// its bytes in an aligned buffer.
type StreamTerrain = (TerrainHeader, peg_protocol::uds::TerrainBuf);

/// The games of a stream link (UDS, zenoh): the first on the terrain it
/// attached with (`arrived`: when its header came), then after each NEXT
/// the next one, on what `next_terrain` takes for it (`None`: the last
/// game's terrain; it also readies `game`'s scenario).
fn serve_games<L: Link>(
    link: &mut L,
    args: &Args,
    mut game: GameText,
    (mut header, mut buf): StreamTerrain,
    (setup, arrived, over): (Duration, Instant, &str),
    mut next_terrain: impl FnMut(
        &mut L,
        &ObsMsg,
        &mut GameText,
        &StreamTerrain,
    ) -> Result<Option<StreamTerrain>>,
) -> Result<()> {
    let (view, agent, rates, attach) =
        attach_agent(&header, buf.bytes(), args, setup, arrived, over, &mut game)?;
    let learns = rates.is_some();
    let mut served = serve(link, view, agent, rates, attach, args, first_start(args))?;
    while let Served::Next(m) = served {
        let started = Instant::now();
        let last = (header, buf);
        (header, buf) = next_terrain(link, &m, &mut game, &last)?.unwrap_or(last);
        served = serve_next(
            link,
            &m,
            &mut game,
            (&header, buf.bytes()),
            learns,
            started,
            args,
        )?;
    }
    Ok(())
}

/// A next game on this process, either transport: the agent of the
/// game folder's scenario on the terrain (its header and bytes), its
/// hello saying how long the reset took since `started`, then [`serve`].
/// A game that learns where the last did not (or the other way) is
/// refused: the supervisor starts new processes for it.
fn serve_next(
    link: &mut impl Link,
    next: &ObsMsg,
    game: &mut GameText,
    (header, bytes): (&TerrainHeader, &[u8]),
    learns: bool,
    started: Instant,
    args: &Args,
) -> Result<Served> {
    let (view, text) = shm::terrain_view(header, bytes)?;
    let built = game.build(text, args)?;
    serve_built(link, next, view, built, learns, started, args)
}

/// [`serve_next`] with the next game's agent and rates `built` already.
fn serve_built(
    link: &mut impl Link,
    next: &ObsMsg,
    view: TerrainView<'_>,
    (agent, rates): (Player, Option<Rates>),
    learns: bool,
    started: Instant,
    args: &Args,
) -> Result<Served> {
    if rates.is_some() != learns {
        bail!("a next game that learns where the last did not, or the other way");
    }
    tracing::debug!(
        role = args.role.name(),
        game = next.tick,
        terrain = next.x != 0,
        "next game"
    );
    serve(
        link,
        view,
        agent,
        rates,
        started.elapsed(),
        args,
        Start::Fresh,
    )
}

/// How this process's first game begins: a restart resumes; over zenoh a
/// first process is told by the supervisor (it may have joined a seat
/// whose game is under way: `--keep-seat`, a remote seat).
fn first_start(args: &Args) -> Start {
    match (args.resume, args.transport) {
        (true, _) => Start::Resume,
        (false, Transport::Zenoh) => Start::Told,
        (false, _) => Start::Fresh,
    }
}

/// The `--delay-ms` test hook is due at `tick`: always, or with
/// `--delay-at-tick` once.
fn delay_now(args: &Args, tick: u32) -> bool {
    static DONE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    match args.delay_at_tick {
        None => true,
        Some(t) => {
            tick >= t && !resumed(args) && !DONE.swap(true, std::sync::atomic::Ordering::Relaxed)
        }
    }
}

/// The `--die-before-hello FILE` test hook: one death fewer left in FILE,
/// and this one now, while any are left.
fn die_before_hello(file: &Path) {
    let left: u32 = std::fs::read_to_string(file)
        .ok()
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or(0);
    if left > 0 {
        let _ = std::fs::write(file, (left - 1).to_string());
        tracing::warn!(role = "agent", left, "test hook: dying before the hello");
        // SAFETY: signalling ourselves.
        unsafe { libc::kill(libc::getpid(), libc::SIGKILL) };
    }
}

/// Next games this process has served (processes that stay), for the
/// `--crash-at-game` test hook.
static NEXT_GAMES: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);

/// The `--crash-at-tick` test hook is due at `tick`.
fn crash_now(args: &Args, tick: u32) -> bool {
    let game = NEXT_GAMES.load(std::sync::atomic::Ordering::Relaxed);
    args.crash_at_tick.is_some_and(|t| tick >= t)
        && args.crash_at_game.is_none_or(|g| game >= g)
        && (!resumed(args) || args.crash_on_resume)
}

/// The terrain a supervisor sent (either transport; `header` and its
/// `bytes`) viewed in place, and the agent of `args.role` for the scenario
/// in it, with its learning rates (learning modes) and its attach time:
/// `setup` plus the time since the terrain `arrived`. `over` ends the log
/// line (the transport, where it is not shared memory).
fn attach_agent<'a>(
    header: &TerrainHeader,
    bytes: &'a [u8],
    args: &Args,
    setup: Duration,
    arrived: Instant,
    over: &str,
    game: &mut GameText,
) -> Result<(TerrainView<'a>, Player, Option<Rates>, Duration)> {
    let (view, scenario_text) = shm::terrain_view(header, bytes)?;
    let attach = setup + arrived.elapsed();
    let (agent, rates) = game.build(scenario_text, args)?;
    tracing::info!(
        role = args.role.name(),
        width = view.width(),
        height = view.height(),
        attach_us = attach.as_micros() as u64,
        "attached to the terrain{over}"
    );
    Ok((view, agent, rates, attach))
}

/// Where the scenario of a process set's games comes from: the terrain's
/// own copy for its first game, then the game folder's
/// [`shm::GAME_FILE`] (`docs/processes.md`, "Processes that stay"); and
/// the five systems loaded for the last game, kept while the scenario's
/// `[fis]` stays the same.
struct GameText {
    /// The game folder's file, read at a NEXT (or by a restarted process
    /// of a later game); `None`: the terrain's copy.
    file: Option<String>,
    networks: Option<(peg_world::scenario::FisSettings, Network)>,
    preload: Preload,
}

/// The five systems of the default `[fis]`, loaded on a thread while the
/// process creates its node and waits for the terrain: the load (some
/// 2.5 ms of parsing and compiling the `.fis` files) needs nothing from
/// the game, and most games use the default systems. A game with other
/// `[fis]` settings loads its own; either way the systems are the same
/// as loaded in line, so no game changes.
pub(crate) struct Preload(Option<std::thread::JoinHandle<Option<Network>>>);

impl Preload {
    pub(crate) fn start() -> Preload {
        let load = || Network::load(&peg_world::scenario::FisSettings::default()).ok();
        Preload(
            std::thread::Builder::new()
                .name("peg-agent-fis".into())
                .spawn(load)
                .ok(),
        )
    }

    /// The preloaded systems and their settings, once; `None` when the
    /// load failed (the game's own load then says why).
    fn take(&mut self) -> Option<(peg_world::scenario::FisSettings, Network)> {
        let net = self.0.take()?.join().ok().flatten()?;
        Some((peg_world::scenario::FisSettings::default(), net))
    }
}

impl GameText {
    /// The first game's: a restarted process of a later game reads the
    /// folder's file, which the supervisor wrote before that game.
    fn first(args: &Args, dir: &Path, preload: Preload) -> Result<GameText> {
        let file = dir.join(shm::GAME_FILE);
        let file = match args.resume && file.exists() {
            true => Some(read_game_file(&file)?),
            false => None,
        };
        Ok(GameText {
            file,
            networks: None,
            preload,
        })
    }

    /// At a NEXT over zenoh: the next game's scenario is the copy in its
    /// terrain frames, which follow every NEXT there.
    fn next_from_terrain(&mut self) {
        self.file = None;
    }

    /// At a NEXT: the next game's scenario from the folder's file.
    fn next(&mut self, dir: &Path) -> Result<()> {
        self.file = Some(read_game_file(&dir.join(shm::GAME_FILE))?);
        Ok(())
    }

    /// The agent of this game ([`build`] of its scenario text).
    fn build(&mut self, terrain_copy: &str, args: &Args) -> Result<(Player, Option<Rates>)> {
        let text = self.file.as_deref().unwrap_or(terrain_copy);
        if self.networks.is_none() {
            self.networks = self.preload.take();
        }
        build(text, args, &mut self.networks)
    }
}

fn read_game_file(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))
}

/// The agent of `args.role` for the resolved scenario a supervisor sent
/// (either transport), and its learning rates (learning modes). The
/// systems come from `networks` when its `[fis]` is this scenario's.
fn build(
    scenario_text: &str,
    args: &Args,
    networks: &mut Option<(peg_world::scenario::FisSettings, Network)>,
) -> Result<(Player, Option<Rates>)> {
    let role = args.role.name();
    let scenario = Scenario::parse(
        scenario_text,
        &Origin {
            label: format!("scenario of game `{}`", args.game),
            dir: "/".into(),
        },
    )?;
    let cfg = AgentConfig::from_scenario(&scenario, args.role).with_context(|| {
        format!(
            "the {role} does not play in mode `{}`",
            scenario.mode.name()
        )
    })?;
    let net = match networks {
        Some((fis, net)) if *fis == scenario.fis => net.clone(),
        _ => {
            let net = Network::load(&scenario.fis)?;
            *networks = Some((scenario.fis.clone(), net.clone()));
            net
        }
    };
    let rates = cfg.learning;
    let policy = args
        .policy
        .or_else(|| Player::scenario_policy(&scenario, args.role))
        .unwrap_or_default();
    tracing::info!(role, policy = policy.name(), "policy");
    Ok((Player::new(policy, cfg, net), rates))
}

/// The hello: protocol, version, pid and, in `decision_ns`, the attach time.
fn hello(args: &Args, attach: Duration) -> MoveMsg {
    MoveMsg {
        protocol: args.protocol.unwrap_or(shm::PROTOCOL),
        kind: move_kind::HELLO,
        pid: std::process::id(),
        decision_ns: attach.as_nanos() as u64,
        version: shm::version_bytes(env!("CARGO_PKG_VERSION")),
        ..MoveMsg::default()
    }
}

/// Learning modes: the start values the supervisor sent (a value file's
/// bytes), checked and given to the agent; returns the scenario identity
/// they were saved under, which the learned values echo.
fn start_values(agent: &mut Player, bytes: &[u8], role: AgentRole, rates: Rates) -> Result<String> {
    let role = role.name();
    let label = shm::values_service(role);
    let file = values::decode(bytes, Path::new(&label))?;
    let identity = file.identity.clone();
    // The supervisor checked the file's coding against the scenario when
    // it loaded it (or drew the values in the scenario's coding).
    let coding = file.learner.coding();
    let learner = values::check(file, Path::new(&label), &identity, role, rates, coding)?;
    agent.set_learner(learner);
    tracing::debug!(role, "start values in hand");
    Ok(identity)
}

/// What one request asks of the agent, whatever carried it.
enum Step {
    /// STOP: exit.
    Stop,
    /// NEXT: this game is over, another begins on this process.
    Next,
    /// FINISH: the last learning update was made; the learner's value file
    /// (learning agents) goes back to the supervisor.
    Learned(Option<Vec<u8>>),
    /// DECIDE: the MOVE answering it (decision timed, state delta set).
    Answer(MoveMsg),
}

/// One request: checks it, then stops, finishes or decides on a window of
/// `view` and builds the answer. The test hooks (`--crash-at-tick`,
/// `--delay-ms`) act here, so they work over both transports.
fn step(
    agent: &mut Player,
    view: TerrainView<'_>,
    m: &ObsMsg,
    args: &Args,
    identity: &str,
) -> Result<Step> {
    let role = args.role.name();
    shm::check_protocol(m.protocol)?;
    if m.kind == obs_kind::STOP {
        tracing::debug!(role, "stop");
        return Ok(Step::Stop);
    }
    if m.kind == obs_kind::NEXT {
        NEXT_GAMES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        return Ok(Step::Next);
    }
    if m.kind == obs_kind::FINISH {
        // The game is over: the last update, then the values go back.
        let pos = Cell::new(m.x, m.y);
        agent.finish(pos, &Window::new(view, pos));
        let bytes = match agent.learner() {
            Some(l) => Some(values::encode(l, identity, role)?),
            None => None,
        };
        return Ok(Step::Learned(bytes));
    }
    let o = wire::observation(m)?;
    let window = Window::new(view, o.position);
    let started = Instant::now();
    let d = agent.decide(&o, &window);
    let took = started.elapsed();
    if crash_now(args, m.tick) && !args.crash_after_answer {
        tracing::warn!(role, tick = m.tick, "test hook: crashing");
        std::process::exit(3);
    }
    if let Some(ms) = args.delay_ms
        && delay_now(args, m.tick)
    {
        std::thread::sleep(Duration::from_millis(ms));
    }
    Ok(Step::Answer(wire::move_msg(
        m.seq,
        m.tick,
        o.position,
        d.step,
        d.kind,
        d.violations,
        d.delay_high,
        took.as_nanos() as u64,
        agent.delta(),
    )))
}
