//! `peg-agent --transport zenoh --connect tcp/HOST:PORT`: the same agent
//! over zenoh, on this host or another (`docs/processes.md`, "zenoh
//! transport"). It joins its seat (a `Join` repeated until the terrain
//! comes), takes the terrain header and bytes (the shared-memory layout,
//! checked against the header's digest), then as over a socket: the start
//! values or the state to resume from, observations answered with moves,
//! and after each NEXT the next game's terrain frames. Messages are
//! `peg_protocol::uds`, one per zenoh sample.
//!
//! With `--terrain-cache DIR` the layers of every terrain received are
//! kept as `DIR/<digest>.layers` and the join lists the newest digests
//! there: the supervisor then sends only the scenario after the header,
//! and the layers come from the file (checked against the digest; a file
//! that does not match is removed and the agent fails, so that its
//! restart gets the whole terrain).
//!
//! Its presence is a liveliness token on its seat, which the supervisor
//! watches for a remote seat (one it did not start a process for); it
//! watches the supervisor's presence in turn, and takes its going for a
//! STOP. With `--keep-seat` it joins the seat again after each game, each
//! loss and each failure, so that a far host's process manager (or a
//! shell loop) keeps a remote seat filled; a process that joins a game
//! under way is sent the state to continue from after its hello
//! ([`super::Start::Told`]).

use super::{Args, Bytes, First, GameText, Link, Preload, Received, serve_games};
use anyhow::{Context, Result, bail};
use peg_net::{Inbox, Session};
use peg_protocol::shm::{self, MoveMsg, ObsMsg, obs_kind};
use peg_protocol::uds::{self, Join, TerrainBuf, ToAgent, ToSupervisor};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How often a join is repeated until the terrain comes.
const JOIN_EVERY: Duration = Duration::from_millis(50);

/// `--keep-seat`: the longest single try to connect to the supervisor.
const KEEP_SEAT_CONNECT: Duration = Duration::from_secs(1);

/// `--keep-seat`: the pause before joining again after a failure.
const REJOIN_PAUSE: Duration = Duration::from_millis(500);

/// No terrain came for the join within the attach timeout: under
/// `--keep-seat`, a wait for the supervisor, not a failure.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct NoSeat(String);

/// A cached terrain that cannot be used (missing, or not matching its
/// digest: removed): the agent joins again without it.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct CacheProblem(String);

pub fn run(args: &Args) -> Result<()> {
    if args.spare {
        bail!("--spare needs --transport iceoryx2 (a spare over zenoh is not kept)");
    }
    if !args.keep_seat {
        return run_seat(args);
    }
    let role = args.role.name();
    loop {
        match run_seat(args) {
            Ok(()) => tracing::info!(role, "the game is over; joining the seat again"),
            Err(e) if e.downcast_ref::<NoSeat>().is_some() => {
                tracing::debug!(role, "no supervisor yet; joining again");
            }
            Err(e) => {
                tracing::warn!(
                    role,
                    error = format!("{e:#}"),
                    "the seat was lost; joining again"
                );
                std::thread::sleep(REJOIN_PAUSE);
            }
        }
        if peg_ipc::stop_requested() {
            return Ok(());
        }
    }
}

/// One process's hold of the seat: connect, join, the games, until STOP
/// or the supervisor's going.
fn run_seat(args: &Args) -> Result<()> {
    let endpoint = args
        .connect
        .as_deref()
        .context("--transport zenoh needs --connect tcp/HOST:PORT")?;
    let timeout = Duration::from_millis(args.attach_timeout_ms);
    let attach_deadline = Instant::now() + timeout;
    let preload = Preload::start();

    // Attach: the session and ports, then from the terrain header's
    // arrival to the view ready (as over a socket, not the wait for the
    // supervisor to answer the join).
    let attach_started = Instant::now();
    // Under --keep-seat a connect that fails is tried again: in short
    // tries, so that a stop signal (a process manager's SIGTERM) is
    // answered within one, as zenoh's connect cannot be interrupted.
    let connect_for = match args.keep_seat {
        true => timeout.min(KEEP_SEAT_CONNECT),
        false => timeout,
    };
    let session = match peg_net::connect(endpoint, connect_for) {
        Err(e) if args.keep_seat => return Err(NoSeat(e.to_string()).into()),
        s => s?,
    };
    let role = args.role.name();
    let holder = peg_net::session_id(&session);
    let alive = peg_net::declare_alive(&session, peg_net::alive_key(&args.game, role, &holder))?;
    let inbox = Inbox::default();
    let key = |to_agent| peg_net::seat_key(&args.game, role, &holder, to_agent);
    let _sub = inbox.subscribe(&session, key(true), 0)?;
    let publisher = peg_net::publisher(&session, key(false))?;
    let joins = peg_net::publisher(&session, peg_net::join_key(&args.game, role))?;
    let mut link = ZenohLink {
        inbox,
        publisher,
        joins,
        spin: Duration::from_micros(args.spin_us),
        supervisor_gone: Arc::new(AtomicBool::new(false)),
        _watch: None,
        _alive: alive,
        _session: session,
    };
    let setup = attach_started.elapsed();
    let cache = args
        .terrain_cache
        .as_deref()
        .map(TerrainCache::open)
        .transpose()?;
    let mut join = Join {
        protocol: shm::PROTOCOL,
        game: args.game.clone(),
        role: role.to_string(),
        pid: std::process::id(),
        holder: holder.clone(),
        have: cache.as_ref().map(TerrainCache::have).unwrap_or_default(),
    };
    let Some((header, buf, arrived)) =
        link.join(&mut join, attach_deadline, endpoint, cache.as_ref())?
    else {
        return Ok(());
    };
    // The supervisor is there now: its going ends the game for us.
    let gone = link.supervisor_gone.clone();
    link._watch = Some(peg_net::on_gone(
        &link._session,
        peg_net::supervisor_alive_key(&args.game),
        move || gone.store(true, Ordering::Release),
    )?);
    let game = GameText::first(args, std::path::Path::new(""), preload)?;
    // Next games: the terrain frames follow every NEXT, with the scenario.
    let next_terrain = |l: &mut ZenohLink, _: &ObsMsg, game: &mut GameText, last: &_| {
        game.next_from_terrain();
        let (h, b) = last;
        match l.receive_terrain(Instant::now() + timeout, Some((h, b)), cache.as_ref())? {
            Some((h, b, _)) => Ok(Some((h, b))),
            None => bail!("the next game's terrain did not come within {timeout:?}"),
        }
    };
    serve_games(
        &mut link,
        args,
        game,
        (header, buf),
        (setup, arrived, " (zenoh)"),
        next_terrain,
    )
}

/// The agent's end: its seat's two keys, its presence and its watch of
/// the supervisor's. Field order is drop order: the ports before the
/// session.
struct ZenohLink {
    inbox: Inbox,
    publisher: peg_net::Publisher<'static>,
    joins: peg_net::Publisher<'static>,
    spin: Duration,
    /// Raised when the supervisor's presence goes: taken for a STOP.
    supervisor_gone: Arc<AtomicBool>,
    _watch: Option<peg_net::Subscriber<()>>,
    _alive: peg_net::LivelinessToken,
    _session: Session,
}

impl ZenohLink {
    fn send(&mut self, m: &ToSupervisor) -> Result<()> {
        let mut out = Vec::new();
        uds::encode_into(m, &mut out);
        Ok(peg_net::put(&self.publisher, out)?)
    }

    /// A stop was asked for, or the supervisor went.
    fn stopped(&self) -> bool {
        peg_ipc::stop_requested() || self.supervisor_gone.load(Ordering::Acquire)
    }

    /// The next sample until `deadline`: spinning for `spin`, then in
    /// slices that look at the stop flag. `None`: the deadline passed or
    /// a stop was asked for or the supervisor went (the caller tells which).
    fn next_sample(&mut self, deadline: Instant, spin: Duration) -> Option<Vec<u8>> {
        let spin_until = Instant::now() + spin;
        loop {
            if let Some((_, _, b)) = self.inbox.try_next() {
                return Some(b);
            }
            let now = Instant::now();
            if now >= deadline || self.stopped() {
                return None;
            }
            if now < spin_until {
                std::thread::yield_now();
                continue;
            }
            if let Some((_, _, b)) = self.inbox.next((deadline - now).min(peg_ipc::WAIT_SLICE)) {
                return Some(b);
            }
        }
    }

    fn recv(&mut self, deadline: Instant, spin: Duration) -> Result<Option<ToAgent>> {
        match self.next_sample(deadline, spin) {
            Some(b) => Ok(Some(uds::decode(&b)?)),
            None => Ok(None),
        }
    }

    /// Joins the seat: the join again every [`JOIN_EVERY`] until the
    /// terrain comes. `None`: told to stop.
    fn join(
        &mut self,
        join: &mut Join,
        deadline: Instant,
        endpoint: &str,
        cache: Option<&TerrainCache>,
    ) -> Result<Option<(shm::TerrainHeader, TerrainBuf, Instant)>> {
        loop {
            let mut out = Vec::new();
            uds::encode_into(&ToSupervisor::Join(join.clone()), &mut out);
            peg_net::put(&self.joins, out)?;
            let slice = (Instant::now() + JOIN_EVERY).min(deadline);
            match self.receive_terrain(slice, None, cache) {
                Ok(Some(t)) => return Ok(Some(t)),
                Ok(None) => {}
                // The supervisor resends the whole terrain to a join of
                // its holder that no longer lists the digest.
                Err(e) if e.downcast_ref::<CacheProblem>().is_some() => {
                    tracing::warn!(role = %join.role, error = %e, "joining again without the cached terrain");
                    join.have.clear();
                }
                Err(e) => return Err(e),
            }
            if peg_ipc::stop_requested() {
                return Ok(None);
            }
            if Instant::now() >= deadline {
                return Err(NoSeat(format!(
                    "no terrain from the supervisor at {endpoint} for the {} of game {} within the attach timeout: \
                     another game, a seat already taken, or another protocol version (the supervisor's log says which)",
                    join.role, join.game
                ))
                .into());
            }
        }
    }

    /// The terrain frames (the header, then the raw bytes, or only the
    /// scenario when the layers are `last`'s or in `cache`), `None` if
    /// they did not begin by `deadline`; then also when the header arrived.
    fn receive_terrain(
        &mut self,
        deadline: Instant,
        last: Option<(&shm::TerrainHeader, &TerrainBuf)>,
        cache: Option<&TerrainCache>,
    ) -> Result<Option<(shm::TerrainHeader, TerrainBuf, Instant)>> {
        let Some(first) = self.next_sample(deadline, Duration::ZERO) else {
            return Ok(None);
        };
        let arrived = Instant::now();
        let ToAgent::Terrain(hello) = uds::decode(&first)? else {
            bail!("expected the terrain from the supervisor");
        };
        let header = hello.header()?;
        let until = Instant::now() + Duration::from_secs(60);
        let raw = self
            .next_sample(until, Duration::ZERO)
            .context("the terrain's bytes did not follow its header")?;
        let (len, tail) = (header.len(), header.scenario_len as usize);
        let digest = header.digest_str().to_string();
        let mut buf = TerrainBuf::zeroed(len);
        let from_cache = if raw.len() == len {
            buf.bytes_mut().copy_from_slice(&raw);
            false
        } else if raw.len() == tail {
            let layers = len - tail;
            match last {
                // A NEXT on the same terrain: the layers in hand.
                Some((h, b)) if h.digest_str() == digest && h.cells() == header.cells() => {
                    buf.bytes_mut()[..layers].copy_from_slice(&b.bytes()[..layers]);
                    buf.bytes_mut()[layers..].copy_from_slice(&raw);
                    return Ok(Some((header, buf, arrived)));
                }
                _ => {}
            }
            let cached = cache.and_then(|c| c.load(&digest)).ok_or_else(|| {
                CacheProblem(format!(
                    "the supervisor sent only the scenario, but terrain {digest} is in no cache here"
                ))
            })?;
            if cached.len() != layers {
                if let Some(c) = cache {
                    c.forget(&digest);
                }
                return Err(CacheProblem(format!(
                    "the cached terrain {digest} is {} bytes, not {layers}: removed",
                    cached.len()
                ))
                .into());
            }
            buf.bytes_mut()[..layers].copy_from_slice(&cached);
            buf.bytes_mut()[layers..].copy_from_slice(&raw);
            true
        } else {
            bail!(
                "the terrain's bytes are {} long where its header says {len} (or {tail} for the scenario alone)",
                raw.len()
            );
        };
        // Checked against its digest, whichever way the layers came.
        let (view, _) = shm::terrain_view(&header, buf.bytes())?;
        if view.digest() != digest {
            if from_cache {
                if let Some(c) = cache {
                    c.forget(&digest);
                }
                return Err(CacheProblem(format!(
                    "the cached layers of terrain {digest} do not give its digest: removed"
                ))
                .into());
            }
            bail!("the terrain's layers do not give its digest {digest}");
        }
        if from_cache {
            tracing::info!(%digest, "terrain layers from the cache");
        } else if let Some(c) = cache {
            c.store(&digest, &buf.bytes()[..len - tail]);
        }
        Ok(Some((header, buf, arrived)))
    }
}

/// The terrains' layers kept on this host (`--terrain-cache DIR`), one
/// file per digest: `DIR/<digest>.layers`, written whole (a temporary
/// renamed), so that another process reads the old state or the new.
struct TerrainCache {
    dir: std::path::PathBuf,
}

impl TerrainCache {
    fn open(dir: &std::path::Path) -> Result<TerrainCache> {
        std::fs::create_dir_all(dir).with_context(|| {
            format!(
                "--terrain-cache {}: cannot create the folder",
                dir.display()
            )
        })?;
        Ok(TerrainCache {
            dir: dir.to_path_buf(),
        })
    }

    fn path(&self, digest: &str) -> std::path::PathBuf {
        self.dir.join(format!("{digest}.layers"))
    }

    /// The digests held, newest first, at most `uds::MAX_CACHED`.
    fn have(&self) -> Vec<String> {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        let mut found: Vec<(std::time::SystemTime, String)> = entries
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                let digest = name.strip_suffix(".layers")?;
                let hex = digest.len() == 64 && digest.bytes().all(|b| b.is_ascii_hexdigit());
                let modified = e.metadata().and_then(|m| m.modified()).ok()?;
                hex.then(|| (modified, digest.to_string()))
            })
            .collect();
        found.sort_by(|a, b| b.cmp(a));
        found
            .into_iter()
            .take(uds::MAX_CACHED)
            .map(|(_, d)| d)
            .collect()
    }

    fn load(&self, digest: &str) -> Option<Vec<u8>> {
        std::fs::read(self.path(digest)).ok()
    }

    /// Keeps `layers`; a cache that cannot be written is logged, not an error.
    fn store(&self, digest: &str, layers: &[u8]) {
        let path = self.path(digest);
        let tmp = self
            .dir
            .join(format!(".{digest}.{}.tmp", std::process::id()));
        let written = std::fs::write(&tmp, layers).and_then(|()| std::fs::rename(&tmp, &path));
        if let Err(e) = written {
            let _ = std::fs::remove_file(&tmp);
            tracing::warn!(path = %path.display(), error = %e, "could not keep the terrain in the cache");
        }
    }

    fn forget(&self, digest: &str) {
        let _ = std::fs::remove_file(self.path(digest));
    }
}

impl Link for ZenohLink {
    fn say(&mut self, m: &MoveMsg) -> Result<()> {
        self.send(&ToSupervisor::Move(*m))
    }

    fn say_garbage(&mut self) -> Result<()> {
        Ok(peg_net::put(&self.publisher, vec![0xee; 40])?)
    }

    fn send_learned(&mut self, bytes: &[u8]) -> Result<()> {
        self.send(&ToSupervisor::Learned(bytes.to_vec()))
    }

    fn first_message(&mut self, deadline: Instant) -> Result<Received<First>> {
        let Some(msg) = self.recv(deadline, self.spin)? else {
            return Ok(match self.stopped() {
                true => Received::Stopped,
                false => Received::TimedOut,
            });
        };
        Ok(Received::Got(match msg {
            ToAgent::Values(b) => First::Values(b),
            ToAgent::Restore(len) => match self.restore_bytes(len, deadline)? {
                Some(b) => First::Restore(b),
                None => return Ok(Received::TimedOut),
            },
            ToAgent::Obs(m) => First::Obs(self.newest(m)?),
            ToAgent::Terrain(_) => bail!("a terrain where the game's first message belongs"),
        }))
    }

    fn receive_bytes(&mut self, what: Bytes, deadline: Instant) -> Result<Received<Vec<u8>>> {
        let msg = self.recv(deadline, self.spin)?;
        if msg.is_none() && self.stopped() {
            return Ok(Received::Stopped);
        }
        Ok(match (what, msg) {
            (_, None) => Received::TimedOut,
            (Bytes::Values, Some(ToAgent::Values(b))) => Received::Got(b),
            (Bytes::Restore, Some(ToAgent::Restore(len))) => {
                match self.restore_bytes(len, deadline)? {
                    Some(b) => Received::Got(b),
                    None => Received::TimedOut,
                }
            }
            (Bytes::Values, Some(_)) => bail!("expected the start values after the hello"),
            (Bytes::Restore, Some(_)) => bail!("expected the state to resume from after the hello"),
        })
    }

    fn next_obs(&mut self, deadline: Instant) -> Result<Received<ObsMsg>> {
        let Some(msg) = self.recv(deadline, self.spin)? else {
            return Ok(if self.stopped() {
                Received::Stopped
            } else {
                Received::TimedOut
            });
        };
        let m = observation(msg)?;
        Ok(Received::Got(self.newest(m)?))
    }
}

impl ZenohLink {
    /// `m`, or the newest request after it, up to a NEXT (the terrain
    /// follows it): an older one was answered too late already.
    fn newest(&mut self, mut m: ObsMsg) -> Result<ObsMsg> {
        while m.kind != obs_kind::NEXT
            && let Some(msg) = self.recv(Instant::now(), Duration::ZERO)?
        {
            m = observation(msg)?;
        }
        Ok(m)
    }

    /// The state of `len` bytes announced by a Restore, by `deadline`.
    fn restore_bytes(&mut self, len: u64, deadline: Instant) -> Result<Option<Vec<u8>>> {
        if len > uds::MAX_STATE {
            bail!(
                "a state of {len} bytes, more than the {} allowed",
                uds::MAX_STATE
            );
        }
        match self.next_sample(deadline, Duration::ZERO) {
            Some(b) if b.len() as u64 == len => Ok(Some(b)),
            Some(b) => bail!("a state of {} bytes where {len} were announced", b.len()),
            None => Ok(None),
        }
    }
}

fn observation(msg: ToAgent) -> Result<ObsMsg> {
    match msg {
        ToAgent::Obs(m) => Ok(m),
        _ => bail!("expected an observation from the supervisor"),
    }
}
