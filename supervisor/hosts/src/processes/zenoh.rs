//! The zenoh link (`--transport zenoh`; `docs/processes.md`, "zenoh
//! transport"): agents on this host or on others reach the supervisor's
//! zenoh session at its `--listen` endpoint. An agent asks for its seat
//! with a `Join` on `peg/<game>/<role>/join`, repeated until the terrain
//! comes (a sample sent before the other side's subscription is known is
//! lost); the join names the agent's own key chunk (its session id), and
//! from then on the seat is spoken on `peg/<game>/<role>/<holder>/agent`
//! (supervisor → agent) and `.../supervisor` (agent → supervisor) only, so
//! that a second process for the seat neither hears the game nor mixes
//! its moves in. The messages are the Unix sockets' bincode messages
//! (`peg_protocol::uds`), one per sample; the raw frames (terrain, a
//! restarted agent's state) are one sample each.
//!
//! As over sockets there is no world process: the supervisor's own build
//! of the terrain goes to each agent when it joins. A join of another
//! protocol version, another game or a taken seat is refused and logged
//! with the endpoint. At a NEXT the terrain frames always follow: they
//! carry the next game's scenario, and a far agent has no game folder to
//! read it from. The game's local folder (`/tmp/peg-uds-<h>-<pid>/`) holds
//! `ctl.sock`.
//!
//! A remote seat (`--remote ROLE`) is one whose process the supervisor
//! does not start: the link watches the presence (liveliness token) of
//! the process that joined it and raises the seat's flag when it goes, so
//! that the host takes it for a dead process; letting a holder go sends it
//! a STOP first (a far process that is alive leaves, and joins again under
//! `--keep-seat`). The supervisor's own presence is declared too, so that
//! far agents see it go.

use super::link::{Bytes, Inbound, Link};
use super::uds::terrain_frames;
use super::{Launch, ProcessError};
use peg_ipc::Waited;
use peg_ipc::uds::{self as ipc_uds, SocketDir};
use peg_net::{Inbox, NetError, Session};
use peg_protocol::shm::{self, ObsMsg};
use peg_protocol::uds::{self, Join, TerrainHello, ToAgent, ToSupervisor};
use peg_world::Terrain;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// One seat: its subscription, and the process that holds it.
struct ZenohSeat {
    role: String,
    _keys: peg_net::Subscriber<()>,
    /// The holder's key chunk, its pid, and the publisher to it.
    holder: Option<(String, u32, peg_net::Publisher<'static>)>,
    /// The holder's messages, in order.
    queue: VecDeque<Vec<u8>>,
    /// Joins not looked at yet.
    joins: VecDeque<Join>,
    /// The holder was sent only the scenario: it said it had the layers.
    tail_only: bool,
    /// A remote seat: raised when the process that joins it leaves.
    remote: Option<Arc<AtomicBool>>,
    /// A remote seat's watch of its holder's presence.
    watch: Option<peg_net::Subscriber<()>>,
    /// Processes refused the taken seat, logged once each (a standby
    /// under `--keep-seat` asks every 50 ms).
    refused: Vec<u32>,
}

/// The zenoh link. Field order is drop order: the ports, the session, then
/// the folder.
pub struct ZenohLink {
    seats: Vec<ZenohSeat>,
    inbox: Inbox,
    hello: TerrainHello,
    /// The terrain bytes, shared by every send (a clone copies nothing).
    bytes: peg_net::ZBytes,
    game: String,
    endpoint: String,
    /// The supervisor's presence, for far agents to watch.
    _alive: peg_net::LivelinessToken,
    session: Session,
    dir: SocketDir,
}

fn net_err(e: NetError) -> ProcessError {
    ProcessError::Net(e.to_string())
}

impl ZenohLink {
    /// What an agent's command line gets after `--game ID --role ROLE` to
    /// take a seat of the supervisor listening on `endpoint`.
    pub fn seat_args(endpoint: &str) -> Vec<String> {
        ["--transport", "zenoh", "--connect", endpoint]
            .map(String::from)
            .to_vec()
    }

    fn put(&mut self, seat: usize, bytes: impl Into<peg_net::ZBytes>) -> Result<(), String> {
        let (_, _, to) = self.seats[seat].holder.as_ref().ok_or("not joined")?;
        peg_net::put(to, bytes).map_err(|e| e.to_string())
    }

    fn send_msg(&mut self, seat: usize, msg: &ToAgent) -> Result<(), String> {
        let mut out = Vec::new();
        uds::encode_into(msg, &mut out);
        self.put(seat, out)
    }

    /// The terrain header, then its bytes, or only the scenario at their
    /// end when the agent has the layers (`layers_there`: in its cache, or
    /// from the last game).
    fn send_terrain(&mut self, seat: usize, layers_there: bool) -> Result<(), String> {
        self.send_msg(seat, &ToAgent::Terrain(self.hello.clone()))?;
        let raw = match layers_there {
            true => {
                let all = self.bytes.to_bytes();
                peg_net::ZBytes::from(all[all.len() - self.hello.scenario_len as usize..].to_vec())
            }
            false => self.bytes.clone(),
        };
        self.put(seat, raw)
    }

    /// Files one sample: a join, a message of the seat's holder, or
    /// neither (another process's messages, our own to the agent).
    fn file(&mut self, (seat, key, bytes): peg_net::Sample) {
        let Some(s) = self.seats.get_mut(seat) else {
            return;
        };
        if key == peg_net::join_key(&self.game, &s.role) {
            match uds::decode::<ToSupervisor>(&bytes) {
                Ok(ToSupervisor::Join(j)) => s.joins.push_back(j),
                _ => tracing::warn!(role = %s.role, "a join that cannot be read, ignored"),
            }
        } else if let Some((holder, _, _)) = &s.holder
            && key == peg_net::seat_key(&self.game, &s.role, holder, false)
        {
            s.queue.push_back(bytes);
        } else if key.ends_with("/supervisor") {
            tracing::debug!(role = %s.role, %key, "a message from a process that does not hold the seat, ignored");
        }
    }

    /// Files what arrived.
    fn pump(&mut self) {
        while let Some(sample) = self.inbox.try_next() {
            self.file(sample);
        }
    }

    /// Whether a join can take `seat`: logged and `false` when it is refused.
    fn accept_join(&self, seat: usize, j: &Join) -> bool {
        let s = &self.seats[seat];
        let refuse = |why: String| {
            tracing::warn!(role = %s.role, pid = j.pid, endpoint = %self.endpoint, "refused a seat: {why}");
            false
        };
        if j.protocol != shm::PROTOCOL {
            return refuse(format!(
                "protocol {} where this supervisor speaks {}",
                j.protocol,
                shm::PROTOCOL
            ));
        }
        if j.game != self.game || j.role != s.role {
            return refuse(format!("it asked for {} of game {}", j.role, j.game));
        }
        if j.holder.is_empty() || j.holder.contains(['/', '*', '$', '#', '?']) {
            return refuse(format!("`{}` is not a key chunk", j.holder));
        }
        true
    }

    /// Joins for a held seat: the holder's own still in flight (or, when
    /// its cached copy failed, asking for the whole terrain after all), or
    /// another process's, refused.
    fn refuse_joins(&mut self, seat: usize) -> Result<(), String> {
        let digest = self.hello.digest.clone();
        let s = &mut self.seats[seat];
        let held = s.holder.as_ref().map(|(h, pid, _)| (h.clone(), *pid));
        let mut resend = false;
        while let Some(j) = s.joins.pop_front() {
            match &held {
                Some((h, _)) if *h == j.holder => {
                    resend |= s.tail_only && !j.have.contains(&digest);
                }
                _ if s.refused.contains(&j.pid) => {}
                _ => {
                    s.refused.push(j.pid);
                    tracing::warn!(
                        role = %s.role, pid = j.pid, holder = ?held.as_ref().map(|(_, p)| p),
                        endpoint = %self.endpoint, "refused a seat: it is taken"
                    )
                }
            }
        }
        if resend {
            s.tail_only = false;
            self.send_terrain(seat, false)?;
        }
        Ok(())
    }
}

impl Link for ZenohLink {
    const WORLD: bool = false;
    const NAME: &'static str = "zenoh";

    fn open(launch: &Launch, scenario_text: &str, terrain: &Terrain) -> Result<Self, ProcessError> {
        let dir = SocketDir::create(&launch.game, std::path::Path::new(ipc_uds::SOCKET_BASE))?;
        let endpoint = match &launch.listen {
            Some(e) => e.clone(),
            None => peg_net::free_loopback_endpoint().map_err(net_err)?,
        };
        let session = peg_net::listen(&endpoint).map_err(net_err)?;
        let alive = peg_net::declare_alive(&session, peg_net::supervisor_alive_key(&launch.game))
            .map_err(net_err)?;
        let (hello, bytes) = terrain_frames(scenario_text, terrain)?;
        Ok(ZenohLink {
            seats: Vec::new(),
            inbox: Inbox::default(),
            hello,
            bytes: bytes.into(),
            game: launch.game.clone(),
            endpoint,
            _alive: alive,
            session,
            dir,
        })
    }

    fn next_game(
        &mut self,
        scenario_text: &str,
        terrain: &Terrain,
        _terrain_changed: bool,
    ) -> Result<(), ProcessError> {
        let (hello, bytes) = terrain_frames(scenario_text, terrain)?;
        (self.hello, self.bytes) = (hello, bytes.into());
        Ok(())
    }

    /// The terrain frames follow every NEXT: they carry the scenario, and
    /// the layers only when the terrain changed (`msg.x` is 1).
    fn send_next(&mut self, seat: usize, msg: &ObsMsg) -> Result<(), String> {
        self.send_msg(seat, &ToAgent::Obs(*msg))?;
        self.send_terrain(seat, msg.x == 0)
    }

    fn ctl_socket(&self) -> PathBuf {
        self.dir.path().join("ctl.sock")
    }

    fn open_seat(&mut self, role: &str, _learns: bool) -> Result<Vec<String>, ProcessError> {
        let seat = self.seats.len();
        let keys = self
            .inbox
            .subscribe(&self.session, peg_net::seat_keys(&self.game, role), seat)
            .map_err(net_err)?;
        self.seats.push(ZenohSeat {
            role: role.to_string(),
            _keys: keys,
            holder: None,
            queue: VecDeque::new(),
            joins: VecDeque::new(),
            tail_only: false,
            remote: None,
            watch: None,
            refused: Vec::new(),
        });
        Ok(ZenohLink::seat_args(&self.endpoint))
    }

    /// A remote seat's holder is told to leave first: it may be alive (a
    /// hang, `peg ctl restart`).
    fn reset_seat(&mut self, seat: usize) {
        self.pump();
        if self.seats[seat].remote.is_some() && self.seats[seat].holder.is_some() {
            let _ = self.send_msg(seat, &ToAgent::Obs(peg_protocol::wire::stop_msg()));
        }
        let s = &mut self.seats[seat];
        s.watch = None;
        s.holder = None;
        s.queue.clear();
        s.joins.clear();
        s.tail_only = false;
    }

    /// Waits for a join of the seat, then sends the joined process the terrain.
    fn connect(
        &mut self,
        seat: usize,
        deadline: Instant,
        give_up: &mut dyn FnMut() -> bool,
    ) -> Result<Waited, String> {
        loop {
            self.pump();
            while let Some(j) = self.seats[seat].joins.pop_front() {
                if !self.accept_join(seat, &j) {
                    continue;
                }
                let key = peg_net::seat_key(&self.game, &j.role, &j.holder, true);
                let to = peg_net::publisher(&self.session, key).map_err(|e| e.to_string())?;
                let s = &mut self.seats[seat];
                tracing::debug!(role = %s.role, pid = j.pid, holder = %j.holder, "seat joined");
                let cached = j.have.contains(&self.hello.digest);
                if let Some(left) = &s.remote {
                    let left = left.clone();
                    let key = peg_net::alive_key(&self.game, &j.role, &j.holder);
                    let gone = move || left.store(true, Ordering::Release);
                    s.watch = Some(
                        peg_net::on_gone(&self.session, key, gone).map_err(|e| e.to_string())?,
                    );
                }
                s.holder = Some((j.holder, j.pid, to));
                s.queue.clear();
                s.tail_only = cached;
                self.send_terrain(seat, cached)?;
                return Ok(Waited::Ready);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(Waited::TimedOut);
            }
            if give_up() {
                return Ok(Waited::Stopped);
            }
            if let Some(sample) = self.inbox.next((deadline - now).min(peg_ipc::WAIT_SLICE)) {
                self.file(sample);
            }
        }
    }

    fn remote_seat(&mut self, seat: usize) -> Result<Arc<AtomicBool>, ProcessError> {
        let left = Arc::new(AtomicBool::new(false));
        self.seats[seat].remote = Some(left.clone());
        Ok(left)
    }

    fn holder_pid(&self, seat: usize) -> Option<u32> {
        self.seats[seat].holder.as_ref().map(|(_, pid, _)| *pid)
    }

    fn send(&mut self, seat: usize, msg: &ObsMsg) -> Result<(), String> {
        self.send_msg(seat, &ToAgent::Obs(*msg))
    }

    fn send_bytes(&mut self, seat: usize, what: Bytes, bytes: &[u8]) -> Result<(), String> {
        match what {
            Bytes::Values => self.send_msg(seat, &ToAgent::Values(bytes.to_vec())),
            Bytes::Restore => {
                self.send_msg(seat, &ToAgent::Restore(bytes.len() as u64))?;
                self.put(seat, bytes.to_vec())
            }
        }
    }

    fn receive(&mut self, seat: usize) -> Result<Option<Inbound>, String> {
        self.pump();
        self.refuse_joins(seat)?;
        let Some(bytes) = self.seats[seat].queue.pop_front() else {
            return Ok(None);
        };
        Ok(Some(match uds::decode::<ToSupervisor>(&bytes) {
            Ok(ToSupervisor::Move(m)) => Inbound::Move(m),
            Ok(ToSupervisor::Learned(b)) => Inbound::Learned(b),
            Ok(ToSupervisor::Join(_)) => Inbound::Garbage("a join where an answer belongs".into()),
            Err(e) => Inbound::Garbage(e.to_string()),
        }))
    }

    fn block(&mut self, seats: &[usize], timeout: Duration) -> Result<(), String> {
        self.pump();
        if seats
            .iter()
            .any(|&i| self.seats.get(i).is_some_and(|s| !s.queue.is_empty()))
        {
            return Ok(());
        }
        if let Some(sample) = self.inbox.next(timeout) {
            self.file(sample);
        }
        Ok(())
    }
}
