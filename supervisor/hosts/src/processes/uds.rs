//! The Unix-socket link (`--transport uds`; `docs/processes.md`, "UDS
//! transport"): one stream socket per agent, serde messages encoded by
//! bincode (`peg_protocol::uds`) in length-prefixed frames
//! (`peg_ipc::uds`).
//!
//! There is no world process: the supervisor's own build of the terrain
//! goes to each agent as bytes (the shared-memory layout) when it
//! connects. The game's socket folder (`/tmp/peg-uds-<h>-<pid>/`, removed
//! when the link drops, even after an error) holds `<role>.sock` per seat,
//! listening for the whole game so that a restarted agent connects where
//! the first one did, and `ctl.sock`.

use super::link::{Bytes, Inbound, Link, replace_file};
use super::{Launch, ProcessError};
use peg_ipc::Waited;
use peg_ipc::uds::{self as ipc_uds, FrameError, Framed, SocketDir};
use peg_protocol::shm::{self, ObsMsg, TerrainHeader};
use peg_protocol::uds::{self, TerrainHello, ToAgent, ToSupervisor};
use peg_world::Terrain;
use std::os::unix::net::UnixListener;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Frames read from one seat in one [`Link::receive`] burst at the most
/// before the host looks at its deadline again: an agent flooding frames
/// must not hold a turn past it.
const BURST: usize = 64;

/// One seat: its listening socket and, while its agent is connected, the stream.
struct UdsSeat {
    listener: UnixListener,
    socket: PathBuf,
    link: Option<Framed>,
    /// Frames read since the host last found nothing.
    burst: usize,
}

/// The Unix-socket link. Field order is drop order: the folder goes last.
pub struct UdsLink {
    seats: Vec<UdsSeat>,
    /// The terrain, once for every agent: its header and bytes.
    hello: TerrainHello,
    bytes: Vec<u8>,
    dir: SocketDir,
}

impl UdsLink {
    fn send_msg(&mut self, seat: usize, msg: &ToAgent) -> Result<(), String> {
        let s = &mut self.seats[seat];
        let link = s.link.as_mut().ok_or("not connected")?;
        let deadline = Instant::now() + Duration::from_millis(500);
        link.send_with(deadline, |o| uds::encode_into(msg, o))
            .map_err(|e| {
                s.link = None;
                format!("its socket failed: {e}")
            })
    }

    /// The socket folder of this game.
    pub fn socket_dir(&self) -> &std::path::Path {
        self.dir.path()
    }
}

impl Link for UdsLink {
    const WORLD: bool = false;
    const NAME: &'static str = "uds";

    fn open(launch: &Launch, scenario_text: &str, terrain: &Terrain) -> Result<Self, ProcessError> {
        let dir = SocketDir::create(&launch.game, std::path::Path::new(ipc_uds::SOCKET_BASE))?;
        let (hello, bytes) = terrain_frames(scenario_text, terrain)?;
        Ok(UdsLink {
            seats: Vec::new(),
            hello,
            bytes,
            dir,
        })
    }

    /// The terrain frames a (re)connecting agent gets now carry this
    /// game's terrain and scenario; the scenario also goes to the socket
    /// folder's `GAME_FILE` for the agents already connected.
    fn next_game(
        &mut self,
        scenario_text: &str,
        terrain: &Terrain,
        _terrain_changed: bool,
    ) -> Result<(), ProcessError> {
        let (hello, bytes) = terrain_frames(scenario_text, terrain)?;
        (self.hello, self.bytes) = (hello, bytes);
        replace_file(
            &self.dir.path().join(shm::GAME_FILE),
            scenario_text.as_bytes(),
        )
    }

    fn send_next(&mut self, seat: usize, msg: &ObsMsg) -> Result<(), String> {
        self.send_msg(seat, &ToAgent::Obs(*msg))?;
        if msg.x == 0 {
            return Ok(());
        }
        let frame = ToAgent::Terrain(self.hello.clone());
        self.send_msg(seat, &frame)?;
        let s = &mut self.seats[seat];
        let link = s.link.as_mut().ok_or("not connected")?;
        let deadline = Instant::now() + Duration::from_secs(5);
        link.send_raw(&self.bytes, deadline).map_err(|e| {
            s.link = None;
            format!("its socket failed: {e}")
        })
    }

    fn ctl_socket(&self) -> PathBuf {
        self.dir.path().join("ctl.sock")
    }

    fn open_seat(&mut self, role: &str, _learns: bool) -> Result<Vec<String>, ProcessError> {
        let (listener, socket) = self.dir.listen(role)?;
        let path = socket.display().to_string();
        self.seats.push(UdsSeat {
            listener,
            socket,
            link: None,
            burst: 0,
        });
        Ok(vec![
            "--transport".into(),
            "uds".into(),
            "--socket".into(),
            path,
        ])
    }

    fn reset_seat(&mut self, seat: usize) {
        self.seats[seat].link = None;
    }

    /// Accepts the agent's connection and sends it the terrain.
    fn connect(
        &mut self,
        seat: usize,
        deadline: Instant,
        give_up: &mut dyn FnMut() -> bool,
    ) -> Result<Waited, String> {
        let s = &mut self.seats[seat];
        let what = |e: FrameError| format!("{}: {e}", s.socket.display());
        let stream = match ipc_uds::accept(&s.listener, deadline, give_up) {
            Ok(Some(stream)) => stream,
            Ok(None) if Instant::now() >= deadline => return Ok(Waited::TimedOut),
            Ok(None) | Err(FrameError::Stopped) => return Ok(Waited::Stopped),
            Err(e) => return Err(what(e)),
        };
        let mut link = Framed::new(stream, uds::MAX_FRAME);
        let msg = ToAgent::Terrain(self.hello.clone());
        let sent = link
            .send_with(deadline, |o| uds::encode_into(&msg, o))
            .and_then(|()| link.send_raw(&self.bytes, deadline));
        match sent {
            Ok(()) => {}
            // It died while it was sent (the caller sees its exit).
            Err(FrameError::Closed | FrameError::Stopped) => return Ok(Waited::Stopped),
            Err(e) => return Err(what(e)),
        }
        s.link = Some(link);
        Ok(Waited::Ready)
    }

    fn send(&mut self, seat: usize, msg: &ObsMsg) -> Result<(), String> {
        self.send_msg(seat, &ToAgent::Obs(*msg))
    }

    fn send_bytes(&mut self, seat: usize, what: Bytes, bytes: &[u8]) -> Result<(), String> {
        match what {
            Bytes::Values => self.send_msg(seat, &ToAgent::Values(bytes.to_vec())),
            Bytes::Restore => {
                self.send_msg(seat, &ToAgent::Restore(bytes.len() as u64))?;
                let s = &mut self.seats[seat];
                let link = s.link.as_mut().ok_or("not connected")?;
                let deadline = Instant::now() + Duration::from_secs(5);
                link.send_raw(bytes, deadline).map_err(|e| {
                    s.link = None;
                    format!("its socket failed: {e}")
                })
            }
        }
    }

    fn receive(&mut self, seat: usize) -> Result<Option<Inbound>, String> {
        let s = &mut self.seats[seat];
        if s.burst >= BURST {
            s.burst = 0;
            return Ok(None);
        }
        let Some(link) = &mut s.link else {
            return Err("lost earlier in the game".into());
        };
        let got = match link.recv(Instant::now(), Duration::ZERO) {
            Ok(Some(frame)) => match uds::decode::<ToSupervisor>(frame) {
                Ok(ToSupervisor::Move(m)) => Inbound::Move(m),
                Ok(ToSupervisor::Learned(b)) => Inbound::Learned(b),
                // A zenoh join has no place on a socket.
                Ok(ToSupervisor::Join(_)) => Inbound::Garbage("a join over a socket".into()),
                Err(e) => Inbound::Garbage(e.to_string()),
            },
            Ok(None) | Err(FrameError::Stopped) => {
                s.burst = 0;
                return Ok(None);
            }
            Err(e) => {
                s.link = None;
                return Err(match e {
                    FrameError::Closed => "closed its socket".into(),
                    e => format!("its socket failed: {e}"),
                });
            }
        };
        s.burst += 1;
        Ok(Some(got))
    }

    fn block(&mut self, seats: &[usize], timeout: Duration) -> Result<(), String> {
        let fds: Vec<_> = seats
            .iter()
            .filter_map(|&i| Some(self.seats.get(i)?.link.as_ref()?.fd()))
            .collect();
        ipc_uds::poll_readable(&fds, timeout).map_err(|e| format!("poll: {e}"))
    }
}

/// The terrain as the agents get it: its header and its bytes (the
/// shared-memory layout, the scenario's text at the end).
pub(super) fn terrain_frames(
    scenario_text: &str,
    terrain: &Terrain,
) -> Result<(TerrainHello, Vec<u8>), ProcessError> {
    let view = terrain.view();
    let mut digest = [0u8; 64];
    digest.copy_from_slice(view.digest().as_bytes());
    let header = TerrainHeader {
        protocol: shm::PROTOCOL,
        width: view.width(),
        height: view.height(),
        scenario_len: u32::try_from(scenario_text.len())
            .map_err(|_| super::start::scenario_err("the resolved scenario is too long".into()))?,
        digest,
    };
    let mut bytes = vec![0u8; header.len()];
    shm::write_terrain(view, scenario_text, &mut bytes);
    Ok((TerrainHello::new(&header), bytes))
}
