//! The iceoryx2 link (`--transport iceoryx2`, the default;
//! `docs/processes.md`, "Services"): the game's own domain (claimed for the
//! whole game, removed when the link drops), the supervisor's node, and per
//! seat `obs/<role>` out, `move/<role>` in, and the value services. The
//! world process serves the terrain in shared memory and gets each
//! committed state.

use super::link::{Bytes, Inbound, Link, replace_file};
use super::{Launch, ProcessError};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use peg_ipc::{Domain, IpcError, OwnerLock};
use peg_protocol::shm::{self, GameState, MoveMsg, ObsMsg, TerrainHeader, services, world_event};
use peg_world::Terrain;
use std::path::PathBuf;
use std::time::{Duration, Instant};

type Slices = Publisher<ipc::Service, [u8], ()>;
type SlicesIn = Subscriber<ipc::Service, [u8], ()>;

/// One seat's ports.
struct ShmSeat {
    role: String,
    obs: Publisher<ipc::Service, ObsMsg, ()>,
    obs_ready: Notifier<ipc::Service>,
    moves: Subscriber<ipc::Service, MoveMsg, ()>,
    /// Learning modes: `values/<role>` out, `learned/<role>` in.
    values: Option<(Slices, SlicesIn)>,
    /// The publisher of the last state handed to a restarted process.
    restore: Option<Slices>,
}

/// The iceoryx2 link. Field order is drop order: ports, then the node,
/// then the domain lock (whose drop removes the domain's files).
pub struct ShmLink {
    seats: Vec<ShmSeat>,
    wake: Listener<ipc::Service>,
    world: Notifier<ipc::Service>,
    commit: Publisher<ipc::Service, GameState, ()>,
    /// Subscribed before a world starts (again for a restarted world);
    /// next games' terrains come on it too.
    terrain: Option<Subscriber<ipc::Service, [shm::TerrainWord], TerrainHeader>>,
    world_args: Vec<String>,
    /// The digest of the terrain the world serves, and while a next
    /// game's terrain is awaited, the last game's.
    current: String,
    stale: Option<String>,
    /// When the world was last woken for commits ([`COMMIT_WAKE_EVERY`]).
    commit_woken: Option<Instant>,
    node: Node<ipc::Service>,
    domain: Domain,
    _lock: OwnerLock,
}

/// The longest the world goes without being woken for the commits of a
/// running game. Waking it every tick cost a fourth process a wake-up
/// per tick on the agents' cores: 20 games took 0.49-0.53 s against
/// 0.35-0.37 s without (docs/performance.md, "The world woken per
/// tick"); a watcher redraws at most this often anyway.
const COMMIT_WAKE_EVERY: Duration = Duration::from_millis(5);

fn iox(what: &'static str) -> impl FnOnce(&dyn std::fmt::Debug) -> IpcError {
    move |e| IpcError::iox(what, e)
}

impl Link for ShmLink {
    const WORLD: bool = true;
    const NAME: &'static str = "iceoryx2";
    const SPARES: bool = true;

    /// Claims the domain (removing what killed games left), writes the
    /// resolved scenario and the terrain's layers for the world (built once
    /// per game: the world loads them instead of building them again, and
    /// a restarted world loads the same file), and opens the supervisor's
    /// services.
    fn open(launch: &Launch, scenario_text: &str, terrain: &Terrain) -> Result<Self, ProcessError> {
        let domain = Domain::under(&launch.game, &launch.base)?;
        for g in peg_ipc::clean_stale_games(&launch.base) {
            tracing::info!(game = %g, "cleaned up after a killed game");
        }
        let lock = domain.claim()?;
        let write = |path: PathBuf, bytes: &[u8]| {
            std::fs::write(&path, bytes)
                .map(|()| path.display().to_string())
                .map_err(|source| ProcessError::Io { path, source })
        };
        let scenario_arg = write(
            domain.root().join("scenario.toml"),
            scenario_text.as_bytes(),
        )?;
        let mut layers = vec![0u8; shm::terrain_len(terrain.view().heights().len(), 0)];
        shm::write_terrain(terrain.view(), "", &mut layers);
        let layers_arg = write(domain.root().join("terrain.bin"), &layers)?;
        drop(layers);
        let node = domain.node("supervisor")?;
        let wake = services::listener(&node, &domain, shm::SUPERVISOR_EVENTS)?;
        let world = services::notifier(&node, &domain, shm::WORLD_EVENTS)?;
        let commit = services::commit(&node, &domain)?
            .publisher_builder()
            .create()
            .map_err(|e| iox("commit publisher")(&e))?;
        let world_args = [
            "--game",
            &launch.game,
            "--scenario",
            &scenario_arg,
            "--terrain",
            &layers_arg,
            "--digest",
            &terrain.view().digest(),
        ]
        .map(String::from)
        .to_vec();
        Ok(ShmLink {
            seats: Vec::new(),
            wake,
            world,
            commit,
            terrain: None,
            world_args,
            current: terrain.view().digest(),
            stale: None,
            commit_woken: None,
            node,
            domain,
            _lock: lock,
        })
    }

    fn ctl_socket(&self) -> PathBuf {
        self.domain.ctl_socket()
    }

    fn world_args(&self) -> Vec<String> {
        self.world_args.clone()
    }

    fn open_seat(&mut self, role: &str, learns: bool) -> Result<Vec<String>, ProcessError> {
        let (node, domain) = (&self.node, &self.domain);
        let obs = services::obs(node, domain, role)?
            .publisher_builder()
            .create()
            .map_err(|e| iox("observation publisher")(&e))?;
        let obs_ready = services::notifier(node, domain, &shm::obs_service(role))?;
        let moves = services::moves(node, domain, role)?
            .subscriber_builder()
            .create()
            .map_err(|e| iox("move subscriber")(&e))?;
        let values = if learns {
            Some((
                services::values(node, domain, &shm::values_service(role))?
                    .publisher_builder()
                    .initial_max_slice_len(peg_learner::values::MAX_FILE_LEN)
                    .max_loaned_samples(1)
                    .create()
                    .map_err(|e| iox("values publisher")(&e))?,
                services::values(node, domain, &shm::learned_service(role))?
                    .subscriber_builder()
                    .create()
                    .map_err(|e| iox("learned subscriber")(&e))?,
            ))
        } else {
            None
        };
        self.seats.push(ShmSeat {
            role: role.to_string(),
            obs,
            obs_ready,
            moves,
            values,
            restore: None,
        });
        Ok(Vec::new())
    }

    /// Drops the last restore publisher. The dead process's ports (its
    /// node) are cleaned up once the new process is started
    /// ([`Link::clean_dead_ports`], called by the restart).
    fn reset_seat(&mut self, seat: usize) {
        if let Some(s) = self.seats.get_mut(seat) {
            s.restore = None;
        }
    }

    fn clean_dead_ports(&mut self) {
        let c = self.node.try_cleanup_dead_nodes();
        tracing::debug!(
            cleanups = c.cleanups,
            failed = c.failed_cleanups,
            "dead nodes"
        );
    }

    fn send(&mut self, seat: usize, msg: &ObsMsg) -> Result<(), String> {
        let s = &self.seats[seat];
        s.obs
            .send_copy(*msg)
            .map_err(|e| format!("observation not sent: {e:?}"))?;
        let _ = s.obs_ready.notify();
        Ok(())
    }

    /// The restore publisher, opened while the restarted process starts:
    /// the service and the port cost a millisecond or more, and a
    /// subscriber that connects later still gets the sample sent after its
    /// hello (iceoryx2 connects new subscribers at the next send).
    fn prepare_restore(&mut self, seat: usize, len: usize) -> Result<(), String> {
        let s = &mut self.seats[seat];
        // The last restart's publisher first (the service has one): its
        // state was read before that restarted process answered.
        s.restore = None;
        s.restore = Some(restore_publisher(&self.node, &self.domain, &s.role, len)?);
        Ok(())
    }

    fn send_bytes(&mut self, seat: usize, what: Bytes, bytes: &[u8]) -> Result<(), String> {
        let s = &mut self.seats[seat];
        let publisher = match what {
            Bytes::Values => &s.values.as_ref().ok_or("a seat that does not learn")?.0,
            Bytes::Restore => {
                if s.restore.is_none() {
                    s.restore = Some(restore_publisher(
                        &self.node,
                        &self.domain,
                        &s.role,
                        bytes.len(),
                    )?);
                }
                s.restore.as_ref().expect("just made")
            }
        };
        publisher
            .loan_slice_uninit(bytes.len())
            .map_err(|e| format!("{what:?} loan: {e:?}"))?
            .write_from_slice(bytes)
            .send()
            .map_err(|e| format!("{what:?} send: {e:?}"))?;
        s.obs_ready
            .notify()
            .map_err(|e| format!("observation notify: {e:?}"))?;
        Ok(())
    }

    fn receive(&mut self, seat: usize) -> Result<Option<Inbound>, String> {
        let s = &self.seats[seat];
        if let Ok(Some(m)) = s.moves.receive() {
            return Ok(Some(Inbound::Move(*m)));
        }
        if let Some((_, learned)) = &s.values
            && let Ok(Some(b)) = learned.receive()
        {
            return Ok(Some(Inbound::Learned(b.payload().to_vec())));
        }
        Ok(None)
    }

    fn drain_wakes(&mut self) -> Result<(), String> {
        match self.wake.try_wait(|_| {}) {
            Ok(_) | Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(format!("event wait: {e:?}")),
        }
    }

    fn block(&mut self, _seats: &[usize], timeout: Duration) -> Result<(), String> {
        peg_ipc::timed_wait(&self.wake, timeout, |_| {}).map_err(|e| e.to_string())
    }

    /// `game.toml`, renamed into place, before the NEXT (an agent reads it
    /// as soon as the NEXT comes).
    fn announce_next(&mut self, scenario_text: &str) -> Result<(), ProcessError> {
        replace_file(
            &self.domain.root().join(shm::GAME_FILE),
            scenario_text.as_bytes(),
        )
    }

    /// Rewrites the world's files in place (renamed into place: a world
    /// restarted now loads the new game's), then tells the world; a
    /// changed terrain's sample is waited for with `world_digest`, which
    /// passes over the last game's.
    fn next_game(
        &mut self,
        scenario_text: &str,
        terrain: &Terrain,
        terrain_changed: bool,
    ) -> Result<(), ProcessError> {
        let root = self.domain.root().to_path_buf();
        let view = terrain.view();
        if terrain_changed {
            let mut layers = vec![0u8; shm::terrain_len(view.heights().len(), 0)];
            shm::write_terrain(view, "", &mut layers);
            replace_file(&root.join("terrain.bin"), &layers)?;
            self.stale = Some(std::mem::replace(&mut self.current, view.digest()));
            // The subscriber the first terrain came on gets the next one:
            // opening the service again would cost milliseconds.
            if self.terrain.is_none() {
                self.expect_world()?;
            }
        }
        replace_file(&root.join("terrain.sha256"), self.current.as_bytes())?;
        replace_file(&root.join("scenario.toml"), scenario_text.as_bytes())?;
        self.world
            .notify_with_custom_event_id(EventId::new(world_event::NEXT))
            .map_err(|e| iox("world next")(&e))?;
        Ok(())
    }

    fn expect_world(&mut self) -> Result<(), ProcessError> {
        self.node.try_cleanup_dead_nodes();
        self.terrain = Some(
            services::terrain(&self.node, &self.domain)?
                .subscriber_builder()
                .create()
                .map_err(|e| iox("terrain subscriber")(&e))?,
        );
        Ok(())
    }

    /// The terrain's protocol is checked here; its digest is the caller's.
    fn world_digest(&mut self) -> Result<Option<String>, ProcessError> {
        let Some(sub) = &self.terrain else {
            return Ok(None);
        };
        let Some(sample) = sub.receive().map_err(|e| iox("terrain receive")(&e))? else {
            return Ok(None);
        };
        let header = *sample.user_header();
        drop(sample);
        shm::check_protocol(header.protocol)?;
        let digest = header.digest_str().to_string();
        if self.stale.as_ref() == Some(&digest) {
            // The last game's terrain, still the history: the next one
            // comes on this subscriber.
            return Ok(None);
        }
        self.stale = None;
        Ok(Some(digest))
    }

    /// The world is off the turn's critical path: a failed commit is
    /// logged, never fatal to the game.
    ///
    /// Every commit is published; the world is woken for them at most
    /// every [`COMMIT_WAKE_EVERY`], and always for a game's last state
    /// (`docs/processes.md`, "Services"): between wake-ups its `commit`
    /// subscriber keeps the newest states (safe overflow), which is all the
    /// world republishes on `state` for watchers.
    fn commit(&mut self, st: GameState) {
        if let Err(e) = self.commit.send_copy(st) {
            tracing::warn!(error = ?e, "commit not sent to the world");
            return;
        }
        let now = Instant::now();
        let due = self
            .commit_woken
            .is_none_or(|t| now.duration_since(t) >= COMMIT_WAKE_EVERY);
        if due || st.outcome != shm::outcome_code::RUNNING {
            self.commit_woken = Some(now);
            let _ = self
                .world
                .notify_with_custom_event_id(EventId::new(world_event::COMMIT));
        }
    }

    fn stop_world(&mut self) {
        let _ = self
            .world
            .notify_with_custom_event_id(EventId::new(world_event::STOP));
    }
}

/// A publisher on `restore/<role>` for one agent state of `len` bytes.
fn restore_publisher(
    node: &services::IpcNode,
    domain: &Domain,
    role: &str,
    len: usize,
) -> Result<Slices, String> {
    services::values(node, domain, &shm::restore_service(role))
        .map_err(|e| e.to_string())?
        .publisher_builder()
        .initial_max_slice_len(len)
        .max_loaned_samples(1)
        .create()
        .map_err(|e| format!("restore publisher: {e:?}"))
}
