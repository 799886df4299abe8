//! # peg-ipc
//!
//! The iceoryx2 plumbing every peg process shares: one isolated iceoryx2
//! *domain* per game (its own `global.prefix` and root path, derived from
//! the game id), node creation with iceoryx2's signal capture turned off,
//! the bounded spin-then-block wait every process uses, and the removal of
//! what a killed game left in `/dev/shm`. The Unix-socket transport's
//! plumbing (socket folder, framed stream) is [`uds`].
//!
//! What is exchanged (payload types, service names, protocol version) is
//! the world's shared-memory schema (`peg_protocol::shm`); this crate knows
//! nothing of peg's types, so the world binary can use it too.

pub mod orphan;
pub mod process;
pub mod uds;

pub use orphan::{Parent, SUPERVISOR_PID_ENV, stop_with_parent};

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::prelude::*;
use sha2::{Digest, Sha256};
use std::fs::File;
use std::os::fd::AsRawFd;
use std::os::unix::fs::DirBuilderExt;
use std::path::{Path as StdPath, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The folder under which every game's domain folder lives. iceoryx2's
/// default root is `/tmp/iceoryx2`, but it writes and fsyncs a file per
/// node and service there: on a disk-backed `/tmp` that was most of a
/// game's start-up (about 90 fsyncs, each 1 to 4 ms). `/dev/shm` is a
/// tmpfs on Linux (fsync is free) and holds the game's shared memory anyway.
pub const BASE_DIR: &str = "/dev/shm";
/// Where iceoryx2 puts shared memory on Linux.
pub const SHM_DIR: &str = "/dev/shm";
/// Name stem of a game's domain folder under [`BASE_DIR`]: `peg-<hash>`.
const DIR_STEM: &str = "peg-";
/// Longest game id accepted (service names embed it; iceoryx2 caps them at 255).
pub const MAX_GAME_ID: usize = 64;
/// The owner's lock file inside a domain folder: held (flock) by the
/// supervisor for the whole game, released by the kernel when it dies.
const LOCK_FILE: &str = "owner.lock";
/// Upper bound of one blocking slice of a wait, so that stop requests and
/// child exits are seen promptly even when no event comes.
pub const WAIT_SLICE: Duration = Duration::from_millis(50);

/// Why an iceoryx2 operation failed.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error(
        "game id `{0}`: expected 1 to {MAX_GAME_ID} characters, letters, digits, `-`, `_` or `.`"
    )]
    BadGameId(String),
    #[error("{what}: {message}")]
    Iceoryx { what: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("game `{0}` is already running on this machine")]
    GameRunning(String),
}

impl IpcError {
    /// Wraps an iceoryx2 error (they are `Debug` enums) with what was tried.
    pub fn iox(what: impl Into<String>, e: impl std::fmt::Debug) -> IpcError {
        IpcError::Iceoryx {
            what: what.into(),
            message: format!("{e:?}"),
        }
    }
}

fn io_err(path: &StdPath) -> impl FnOnce(std::io::Error) -> IpcError + '_ {
    move |source| IpcError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Checks a game id: 1..=64 of `[A-Za-z0-9._-]`.
pub fn check_game_id(id: &str) -> Result<(), IpcError> {
    let ok = !id.is_empty()
        && id.len() <= MAX_GAME_ID
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'));
    if ok {
        Ok(())
    } else {
        Err(IpcError::BadGameId(id.to_string()))
    }
}

/// One game's isolated iceoryx2 domain: every file of the game carries the
/// prefix `peg<hash>_` (in `/dev/shm`) or lies under `/dev/shm/peg-<hash>/`,
/// where `<hash>` is the first 16 hex digits of SHA-256(game id). Two games
/// with different ids never open each other's services.
#[derive(Debug, Clone)]
pub struct Domain {
    game: String,
    hash: String,
    config: Config,
    root: PathBuf,
}

impl Domain {
    /// The domain of `game` under [`BASE_DIR`].
    pub fn new(game: &str) -> Result<Domain, IpcError> {
        Domain::under(game, StdPath::new(BASE_DIR))
    }

    /// The domain of `game` under another base folder (tests).
    pub fn under(game: &str, base: &StdPath) -> Result<Domain, IpcError> {
        check_game_id(game)?;
        let digest = Sha256::digest(game.as_bytes());
        let hash: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
        Ok(Domain::from_hash(game.to_string(), hash, base))
    }

    fn from_hash(game: String, hash: String, base: &StdPath) -> Domain {
        route_iceoryx2_logs();
        let root = base.join(format!("{DIR_STEM}{hash}"));
        let mut config = Config::default();
        config.global.prefix = FileName::new(format!("peg{hash}_").as_bytes())
            .expect("hex prefix is a valid file name");
        let mut root_str = root.display().to_string();
        root_str.push('/');
        config.global.set_root_path(
            &iceoryx2::prelude::Path::new(root_str.as_bytes())
                .expect("domain root is a valid path"),
        );
        // No scan of every node of the domain at every service open: it was
        // some 40 % of the CPU an agent's ports cost at its start
        // (docs/performance.md, "Start-up without a fork or a scan per
        // open"). The supervisor cleans up the dead nodes itself where a
        // process died (as a restarted process starts, before a restarted
        // world, at the tick after a warm spare's takeover), and node
        // creation still cleans up.
        config.global.service.cleanup_dead_nodes_on_open = false;
        Domain {
            game,
            hash,
            config,
            root,
        }
    }

    pub fn game(&self) -> &str {
        &self.game
    }

    /// The iceoryx2 configuration every process of the game uses.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// `/dev/shm/peg-<hash>`: iceoryx2's node and service files, the
    /// owner lock, the control socket and the scenario file.
    pub fn root(&self) -> &StdPath {
        &self.root
    }

    /// The `/dev/shm` name prefix of the game's files.
    pub fn shm_prefix(&self) -> String {
        format!("peg{}_", self.hash)
    }

    /// The control socket of the running game (`peg ctl`).
    pub fn ctl_socket(&self) -> PathBuf {
        self.root.join("ctl.sock")
    }

    /// `peg/<game>/<what>` as an iceoryx2 service name.
    pub fn service(&self, what: &str) -> Result<ServiceName, IpcError> {
        let name = format!("peg/{}/{what}", self.game);
        ServiceName::new(&name).map_err(|e| IpcError::iox(format!("service {name}"), e))
    }

    /// A node of this domain named `name` (e.g. `evader`), with iceoryx2's
    /// own signal handling off: peg processes handle SIGINT/SIGTERM themselves.
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, IpcError> {
        let node_name =
            NodeName::new(name).map_err(|e| IpcError::iox(format!("node name {name}"), e))?;
        NodeBuilder::new()
            .name(&node_name)
            .config(&self.config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| IpcError::iox(format!("game {}: node {name}", self.game), e))
    }

    /// Creates the domain folder and takes the owner lock; fails when a
    /// live process holds it (the same game id is running). Stale files
    /// of an earlier, killed run of the same id are removed first.
    pub fn claim(&self) -> Result<OwnerLock, IpcError> {
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(&self.root)
            .map_err(io_err(&self.root))?;
        let path = self.root.join(LOCK_FILE);
        let file = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io_err(&path))?;
        if !try_lock(&file) {
            return Err(IpcError::GameRunning(self.game.clone()));
        }
        // We own the domain: whatever is in it is from a dead run.
        self.remove_stale_nodes();
        let _ = std::fs::write(self.root.join("owner.game"), self.game.as_bytes());
        Ok(OwnerLock {
            _file: file,
            domain: self.clone(),
        })
    }

    /// Cleans the resources of dead nodes of this domain (iceoryx2's own
    /// stale-resource removal); returns how many nodes are still alive.
    pub fn remove_stale_nodes(&self) -> usize {
        let mut alive = 0;
        let _ = Node::<ipc::Service>::list(&self.config, |state| {
            match state {
                NodeState::Dead(d) => {
                    let name = d
                        .details()
                        .as_ref()
                        .map(|x| x.name().to_string())
                        .unwrap_or_default();
                    match d.try_remove_stale_resources() {
                        Ok(()) => {
                            tracing::info!(game = %self.game, node = %name, "removed a dead node's resources")
                        }
                        Err(e) => {
                            tracing::warn!(game = %self.game, node = %name, error = ?e, "could not remove a dead node's resources")
                        }
                    }
                }
                NodeState::Alive(_) => alive += 1,
                _ => {}
            }
            CallbackProgression::Continue
        });
        alive
    }

    /// Every file of this domain that still exists: `/dev/shm/peg<hash>_*`
    /// and the domain folder (tests assert this is empty after a game).
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut out = shm_files(&self.shm_prefix());
        if self.root.exists() {
            out.push(self.root.clone());
        }
        out
    }

    /// The shared memory the domain holds now: its files' lengths (what
    /// is mapped) and the memory they occupy (allocated blocks; tmpfs
    /// pages are allocated when first written), in bytes.
    pub fn shm_bytes(&self) -> ShmBytes {
        use std::os::unix::fs::MetadataExt;
        let mut out = ShmBytes::default();
        let mut count = |m: std::fs::Metadata| {
            out.files += 1;
            out.mapped += m.len();
            out.resident += m.blocks() * 512;
        };
        for f in shm_files(&self.shm_prefix()) {
            if let Ok(m) = std::fs::metadata(f) {
                count(m);
            }
        }
        let mut dirs = vec![self.root.clone()];
        while let Some(d) = dirs.pop() {
            for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
                match e.metadata() {
                    Ok(m) if m.is_dir() => dirs.push(e.path()),
                    Ok(m) => count(m),
                    Err(_) => {}
                }
            }
        }
        out
    }

    /// Removes every file of the domain. Only for a domain nobody uses any
    /// more (all nodes gone or dead): iceoryx2's files of a live node must
    /// not be deleted behind its back.
    pub fn remove_all(&self) {
        for f in shm_files(&self.shm_prefix()) {
            let _ = std::fs::remove_file(f);
        }
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

/// iceoryx2's log lines, as `tracing` events of target `iceoryx2`, so that
/// they obey `RUST_LOG` and peg's log format like every other line, instead
/// of iceoryx2's console logger writing them to stderr. The one that
/// reached users was "No config file was loaded": iceoryx2 loads its global
/// config (and warns that there is no `iceoryx2.toml`) the first time it
/// needs it, which in peg is only when it cleans up a node killed while it
/// was being created (its own config unreadable), i.e. sometimes after
/// restarts. peg configures every node in code ([`Domain::config`]) and
/// has no config file to load. Set up on the first [`Domain`], before any
/// iceoryx2 call; iceoryx2's level follows the most verbose level tracing
/// has enabled then.
fn route_iceoryx2_logs() {
    use iceoryx2_log::{Log, LogLevel};
    use tracing::level_filters::LevelFilter;
    struct ToTracing;
    impl Log for ToTracing {
        fn log(&self, level: LogLevel, origin: std::fmt::Arguments, message: std::fmt::Arguments) {
            match level {
                LogLevel::Trace => tracing::trace!(target: "iceoryx2", %origin, "{message}"),
                LogLevel::Debug => tracing::debug!(target: "iceoryx2", %origin, "{message}"),
                LogLevel::Info => tracing::info!(target: "iceoryx2", %origin, "{message}"),
                LogLevel::Warn => tracing::warn!(target: "iceoryx2", %origin, "{message}"),
                LogLevel::Error | LogLevel::Fatal => {
                    tracing::error!(target: "iceoryx2", %origin, "{message}")
                }
            }
        }
    }
    static ROUTED: std::sync::Once = std::sync::Once::new();
    ROUTED.call_once(|| {
        static LOGGER: ToTracing = ToTracing;
        if iceoryx2_log::set_logger(&LOGGER) {
            let max = LevelFilter::current();
            iceoryx2_log::set_log_level(if max >= LevelFilter::TRACE {
                LogLevel::Trace
            } else if max >= LevelFilter::DEBUG {
                LogLevel::Debug
            } else if max >= LevelFilter::INFO {
                LogLevel::Info
            } else if max >= LevelFilter::WARN {
                LogLevel::Warn
            } else {
                LogLevel::Error
            });
        }
    });
}

/// Proof that this process owns a game's domain. Dropping it (at the end of
/// the game, after every node is gone) removes the domain's files.
#[derive(Debug)]
pub struct OwnerLock {
    _file: File,
    domain: Domain,
}

impl Drop for OwnerLock {
    fn drop(&mut self) {
        self.domain.remove_stale_nodes();
        self.domain.remove_all();
    }
}

fn try_lock(file: &File) -> bool {
    // SAFETY: flock on a file descriptor we own; no memory is involved.
    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) == 0 }
}

/// What [`Domain::shm_bytes`] counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ShmBytes {
    pub files: u64,
    pub mapped: u64,
    pub resident: u64,
}

fn shm_files(prefix: &str) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(SHM_DIR) else {
        return Vec::new();
    };
    dir.flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .map(|e| e.path())
        .collect()
}

/// Removes the domains of games whose owner died (killed supervisor): a
/// `peg-*` folder under `base` whose owner lock nobody holds. Folders
/// without a lock file are left alone while young (a game being set up).
/// Returns the game ids (or folder names) cleaned.
pub fn clean_stale_games(base: &StdPath) -> Vec<String> {
    let Ok(dir) = std::fs::read_dir(base) else {
        return Vec::new();
    };
    let mut cleaned = Vec::new();
    for e in dir.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(hash) = name.strip_prefix(DIR_STEM).map(str::to_string) else {
            continue;
        };
        if hash.len() != 16 || !hash.bytes().all(|b| b.is_ascii_hexdigit()) {
            continue;
        }
        let root = e.path();
        let lock = root.join(LOCK_FILE);
        let Ok(file) = File::options().write(true).open(&lock) else {
            let young = e
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_none_or(|age| age < Duration::from_secs(60));
            if !young {
                let game = name.clone();
                Domain::from_hash(game.clone(), hash.clone(), base).remove_all();
                cleaned.push(game);
            }
            continue;
        };
        if !try_lock(&file) {
            continue; // a live owner
        }
        let game =
            std::fs::read_to_string(root.join("owner.game")).unwrap_or_else(|_| name.clone());
        let d = Domain::from_hash(game.clone(), hash, base);
        let alive = d.remove_stale_nodes();
        if alive > 0 {
            tracing::warn!(game = %game, alive, "owner of game is gone but some of its processes live; leaving it");
            continue;
        }
        d.remove_all();
        drop(file);
        tracing::info!(game = %game, "removed the leftovers of a killed game");
        cleaned.push(game);
    }
    cleaned
}

/// Set by SIGINT/SIGTERM once [`install_stop_signals`] ran.
static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_stop_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Routes SIGINT and SIGTERM to a flag ([`stop_requested`]) that every
/// wait of [`wait_for`] checks, so a process stops at its next slice.
pub fn install_stop_signals() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic, which is
        // async-signal-safe; sigaction is given a zeroed, valid struct.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_stop_signal as *const () as usize;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// Sets the stop flag, as SIGTERM would.
pub(crate) fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// How a [`wait_for`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waited {
    Ready,
    TimedOut,
    /// SIGINT/SIGTERM arrived, or `give_up` said so.
    Stopped,
}

/// Waits until `ready()` is true or `deadline` passes: first spins for
/// up to `spin` (yielding the core between checks, so a deciding peer on
/// the same core is not starved), then blocks on `listener` in slices of
/// at most [`WAIT_SLICE`], checking `ready`, the stop flag and `give_up`
/// after each wake. No unbounded wait, no busy loop past `spin`.
pub fn wait_for(
    listener: &Listener<ipc::Service>,
    deadline: Instant,
    spin: Duration,
    ready: impl FnMut() -> bool,
    give_up: impl FnMut() -> bool,
) -> Result<Waited, IpcError> {
    wait_for_sliced(listener, deadline, spin, WAIT_SLICE, ready, give_up)
}

/// [`wait_for`] with blocking slices of at most `slice`: `give_up` is
/// checked at least that often (the supervisor notices a dead agent
/// within a slice of a few milliseconds instead of [`WAIT_SLICE`]).
pub fn wait_for_sliced(
    listener: &Listener<ipc::Service>,
    deadline: Instant,
    spin: Duration,
    slice: Duration,
    mut ready: impl FnMut() -> bool,
    give_up: impl FnMut() -> bool,
) -> Result<Waited, IpcError> {
    let wake = |_: &mut (), block: Option<Duration>| match block {
        // Drain notifications first: they only wake us, the data is in `ready`.
        None => match listener.try_wait(|_| {}) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(IpcError::iox("event wait", e)),
        },
        Some(t) => timed_wait(listener, t, |_| {}),
    };
    wait_on(&mut (), deadline, spin, slice, |_| ready(), give_up, wake)
}

/// The wait every peg wait is, over any source of wake-ups `on`: until
/// `ready(on)`, the stop flag, `give_up()` or `deadline`. It first spins
/// for up to `spin` (yielding the core between checks), then blocks in
/// slices of at most `slice`: `wake(on, None)` takes the pending
/// wake-ups before `ready` looks at the data, `wake(on, Some(t))` blocks
/// for up to `t`.
pub fn wait_on<S, E>(
    on: &mut S,
    deadline: Instant,
    spin: Duration,
    slice: Duration,
    mut ready: impl FnMut(&mut S) -> bool,
    mut give_up: impl FnMut() -> bool,
    mut wake: impl FnMut(&mut S, Option<Duration>) -> Result<(), E>,
) -> Result<Waited, E> {
    let spin_until = Instant::now() + spin;
    loop {
        if ready(on) {
            return Ok(Waited::Ready);
        }
        let now = Instant::now();
        if now >= spin_until || now >= deadline {
            break;
        }
        std::thread::yield_now();
    }
    loop {
        wake(on, None)?;
        if ready(on) {
            return Ok(Waited::Ready);
        }
        if stop_requested() || give_up() {
            return Ok(Waited::Stopped);
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(Waited::TimedOut);
        }
        wake(on, Some((deadline - now).min(slice)))?;
    }
}

/// One blocking wait on `listener` of at most `slice`, calling `on_event`
/// for each event. A wait cut short by a signal is a plain wake-up, not an
/// error: SIGCONT after SIGSTOP (a debugger, a suspended laptop) makes the
/// kernel end the socket wait under it with EINTR even though nobody
/// handles SIGCONT, and a stop signal sets the flag the caller checks.
/// Every peg process waits through here, so stopping and continuing one
/// never kills it.
pub fn timed_wait(
    listener: &Listener<ipc::Service>,
    slice: Duration,
    on_event: impl FnMut(EventActivation),
) -> Result<(), IpcError> {
    match listener.timed_wait(on_event, slice) {
        Ok(_) => Ok(()),
        Err(ListenerWaitError::InterruptSignal) => {
            tracing::debug!("event wait interrupted by a signal: waiting on");
            Ok(())
        }
        Err(e) => Err(IpcError::iox("event wait", e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn game_ids_are_checked() {
        assert!(check_game_id("peg-1_a.b").is_ok());
        assert!(check_game_id("").is_err());
        assert!(check_game_id("a/b").is_err());
        assert!(check_game_id(&"x".repeat(65)).is_err());
    }

    #[test]
    fn domains_differ_by_game() {
        let a = Domain::new("a").unwrap();
        let b = Domain::new("b").unwrap();
        assert_ne!(a.shm_prefix(), b.shm_prefix());
        assert_ne!(a.root(), b.root());
        assert_eq!(a.service("terrain").unwrap().as_str(), "peg/a/terrain");
    }

    /// iceoryx2's "No config file was loaded" warning (and any other of
    /// its lines) goes to tracing, which shows only errors without
    /// RUST_LOG: the process is re-run with nothing but a domain and the
    /// global config load that printed it.
    #[test]
    fn iceoryx2_logs_go_through_tracing() {
        if std::env::var_os("PEG_IPC_LOG_CHILD").is_some() {
            let _ = Domain::new("log-test").unwrap();
            let _ = iceoryx2::config::Config::global_config();
            return;
        }
        let o = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "tests::iceoryx2_logs_go_through_tracing"])
            .env("PEG_IPC_LOG_CHILD", "1")
            .env_remove("RUST_LOG")
            .env_remove("IOX2_LOG_LEVEL")
            .output()
            .unwrap();
        assert!(o.status.success(), "{o:?}");
        let out = String::from_utf8_lossy(&o.stdout) + String::from_utf8_lossy(&o.stderr);
        assert!(!out.contains("No config file"), "{out}");
    }

    #[test]
    fn a_claimed_domain_is_exclusive_and_removed_on_drop() {
        let base = tempfile::tempdir().unwrap();
        let d = Domain::under("claim-test", base.path()).unwrap();
        let lock = d.claim().unwrap();
        assert!(matches!(d.claim(), Err(IpcError::GameRunning(_))));
        assert!(clean_stale_games(base.path()).is_empty(), "owner alive");
        drop(lock);
        assert!(d.leftovers().is_empty(), "{:?}", d.leftovers());
    }
}
