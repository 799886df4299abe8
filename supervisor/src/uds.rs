//! The Unix-socket host (`peg run --transport uds`; `docs/processes.md`,
//! "UDS transport"): the same turns as [`crate::processes::MultiProcess`],
//! over one Unix stream socket per agent, with serde messages encoded by
//! bincode (`peg_protocol::uds`) in length-prefixed frames (`peg_ipc::uds`).
//!
//! There is no world process: the supervisor builds the terrain anyway,
//! and sends each agent its bytes (the shared-memory layout) after the
//! agent connects. [`UdsHost::start`] creates the game's socket folder
//! (`/tmp/peg-uds-<h>-<pid>/`, removed on drop, even after an error),
//! binds `<role>.sock` per agent, spawns the agents with `--transport uds
//! --socket PATH`, and attaches them in parallel: accept, terrain, hello,
//! then (learning modes) the start values. Per tick,
//! [`Players::decide_all`] writes every observation, then reads the
//! answers until the per-turn deadline (a late agent stays put, counted
//! in `missed_deadlines`; its late answer is dropped later by its `seq`).
//! An answer that cannot be read is refused (`rejected_moves`); a closed
//! socket, an oversized frame or a broken stream loses the agent, which
//! ends the game with an error: there are no restarts over this transport,
//! and no `peg ctl` channel.

use crate::game::{GameError, Host, Timing};
use crate::learning;
use crate::processes::{Launch, Proc, ProcessError, TurnStats, portable, reap_within};
use crate::referee::{PlayerFault, Players, Proposal, Rejection, Tick};
use crate::result::DecisionUs;
use crate::transport::{self, ProcessHost, agent_err, scenario_err};
use peg_agent::Observation;
use peg_ipc::uds::{self as ipc_uds, FrameError, Framed, SocketDir};
use peg_learner::{Learner, Rates};
use peg_protocol::shm::{self, MoveMsg, TerrainHeader, move_kind};
use peg_protocol::uds::{self, TerrainHello, ToAgent, ToSupervisor};
use peg_protocol::wire;
use peg_world::scenario::AgentRole;
use peg_world::{Cell, Scenario, Terrain};
use std::os::unix::net::UnixListener;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::time::{Duration, Instant};

/// One agent: its process, its socket and its numbers.
struct Seat {
    role: AgentRole,
    proc: Proc,
    socket: PathBuf,
    /// `None` before the attach and once the agent is lost.
    link: Option<Framed>,
    timing: Timing,
    learn: Option<LearnSeat>,
    /// This turn's answer, or why there is none.
    answer: Option<Result<MoveMsg, PlayerFault>>,
}

impl Seat {
    fn poll(&mut self) -> Option<ExitStatus> {
        self.proc.poll()
    }

    /// Why the agent's socket closed: its exit status once it is reaped
    /// (waiting up to 200 ms for it).
    fn closed(&mut self) -> String {
        let until = Instant::now() + Duration::from_millis(200);
        while self.poll().is_none() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(1));
        }
        match self.proc.exited {
            Some(st) => format!("process exited ({st})"),
            None => "closed its socket".into(),
        }
    }

    /// The agent is gone for this game: a [`PlayerFault::Lost`].
    fn lose(&mut self, e: FrameError) -> PlayerFault {
        self.link = None;
        PlayerFault::Lost(match e {
            FrameError::Closed => self.closed(),
            FrameError::Stopped => "interrupted".into(),
            e => format!("its socket failed: {e}"),
        })
    }
}

/// A learning agent's values: sent at the start, received at the end.
struct LearnSeat {
    rates: Rates,
    /// The value file bytes of its start values.
    start: Vec<u8>,
    done: Option<Learner>,
}

/// Why one agent's attach failed (mapped to a [`ProcessError`]).
enum AttachFail {
    Timeout,
    Exited(ExitStatus),
    Frame(FrameError),
    Malformed(String),
}

impl From<FrameError> for AttachFail {
    fn from(e: FrameError) -> Self {
        AttachFail::Frame(e)
    }
}

/// The Unix-socket host. Field order is drop order: the socket folder goes last.
pub struct UdsHost {
    seats: Vec<Seat>,
    seq: u64,
    deadline: Duration,
    spin: Duration,
    stats: TurnStats,
    /// Learning modes: the scenario identity of the value files, and how
    /// long to wait for the agents' learned values.
    identity: String,
    finish_timeout: Duration,
    /// The last committed tick (for FINISH).
    tick: u32,
    stopped: bool,
    dir: SocketDir,
    /// `(role, tick)` of late answers since [`Host::take_late_answers`].
    late: Vec<(AgentRole, u32)>,
}

impl std::fmt::Debug for UdsHost {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UdsHost")
            .field("dir", &self.dir.path())
            .field(
                "agents",
                &self.seats.iter().map(|s| s.role.name()).collect::<Vec<_>>(),
            )
            .finish_non_exhaustive()
    }
}

impl UdsHost {
    /// Starts the scenario's agents and waits until all are attached (see
    /// the module doc). `terrain` is the supervisor's build of the
    /// scenario's terrain, the one the agents get.
    pub fn start(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
    ) -> Result<UdsHost, ProcessError> {
        UdsHost::start_with(scenario, terrain, launch, &[])
    }

    /// The socket folder of this game.
    pub fn socket_dir(&self) -> &Path {
        self.dir.path()
    }
}

/// `start_with` is [`UdsHost::start`] for a learning game: each role in
/// `learners` starts from those values, the others from new ones.
impl ProcessHost for UdsHost {
    fn start_with(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
        learners: &[(AgentRole, Learner)],
    ) -> Result<UdsHost, ProcessError> {
        let t0 = Instant::now();
        let dir = SocketDir::create(&launch.game, Path::new(ipc_uds::SOCKET_BASE))?;
        let agents = transport::game_agents(scenario)?;
        let view = terrain.view();
        let ours = view.digest();
        // The terrain bytes, once for every agent, laid out as in shared memory.
        let text = portable(scenario).to_toml();
        let mut digest = [0u8; 64];
        digest.copy_from_slice(ours.as_bytes());
        let header = TerrainHeader {
            protocol: shm::PROTOCOL,
            width: view.width(),
            height: view.height(),
            scenario_len: u32::try_from(text.len())
                .map_err(|_| scenario_err("the resolved scenario is too long".into()))?,
            digest,
        };
        let mut bytes = vec![0u8; header.len()];
        shm::write_terrain(view, &text, &mut bytes);
        let hello = TerrainHello::new(&header);

        let mut host = UdsHost {
            seats: Vec::new(),
            seq: 0,
            deadline: launch.deadline,
            spin: launch.spin,
            stats: TurnStats {
                world_ready: t0.elapsed(),
                ..TurnStats::default()
            },
            identity: if scenario.mode.learns() {
                learning::identity(scenario, &ours)
            } else {
                String::new()
            },
            finish_timeout: launch.attach_timeout,
            tick: 0,
            stopped: false,
            late: Vec::new(),
            dir,
        };
        let mut listeners: Vec<UnixListener> = Vec::new();
        for a in &agents {
            let role = a.role.name();
            let learn = transport::start_values(scenario, a.role, learners, &host.identity)?.map(
                |(rates, _, start)| LearnSeat {
                    rates,
                    start,
                    done: None,
                },
            );
            let (listener, socket) = host.dir.listen(role)?;
            let path = socket.display().to_string();
            let proc = Proc::spawn(
                role,
                launch.commands.agent(a.role),
                &[
                    "--game",
                    &launch.game,
                    "--role",
                    role,
                    "--transport",
                    "uds",
                    "--socket",
                    &path,
                ],
            )?;
            listeners.push(listener);
            host.seats.push(Seat {
                role: a.role,
                proc,
                socket,
                link: None,
                timing: Timing::default(),
                learn,
                answer: None,
            });
        }

        // Every agent in parallel: accept, terrain, hello.
        let deadline = Instant::now() + launch.attach_timeout;
        let attached: Vec<Result<(Framed, MoveMsg), AttachFail>> = std::thread::scope(|s| {
            let jobs: Vec<_> = host
                .seats
                .iter_mut()
                .zip(&listeners)
                .map(|(seat, l)| {
                    let (hello, bytes) = (&hello, &bytes);
                    s.spawn(move || attach_one(seat, l, hello, bytes, deadline))
                })
                .collect();
            jobs.into_iter()
                .map(|j| {
                    j.join()
                        .unwrap_or_else(|_| Err(AttachFail::Malformed("attach failed".into())))
                })
                .collect()
        });
        drop(listeners);
        for (i, got) in attached.into_iter().enumerate() {
            let seat = &mut host.seats[i];
            let role = seat.role.name().to_string();
            let (link, m) = match got {
                Ok(x) => x,
                Err(AttachFail::Timeout) => {
                    return Err(seat.proc.attach_timeout(launch.attach_timeout));
                }
                Err(AttachFail::Frame(FrameError::Stopped)) => {
                    return Err(ProcessError::Interrupted);
                }
                Err(AttachFail::Exited(st)) => return Err(seat.proc.exited_early(st)),
                Err(AttachFail::Frame(FrameError::Closed)) => {
                    let why = seat.closed();
                    return Err(match seat.proc.exited {
                        Some(st) => seat.proc.exited_early(st),
                        None => ProcessError::Io {
                            path: seat.socket.clone(),
                            source: std::io::Error::other(format!("the {role} {why}")),
                        },
                    });
                }
                Err(AttachFail::Frame(e)) => {
                    return Err(ProcessError::Io {
                        path: seat.socket.clone(),
                        source: std::io::Error::other(e.to_string()),
                    });
                }
                Err(AttachFail::Malformed(why)) => {
                    return Err(ProcessError::Io {
                        path: seat.socket.clone(),
                        source: std::io::Error::other(format!(
                            "the {role} process `{}`: {why}",
                            seat.proc.cmd
                        )),
                    });
                }
            };
            seat.proc.check_hello(&m)?;
            host.stats
                .attach
                .push((seat.role, Duration::from_nanos(m.decision_ns)));
            let mut link = link;
            if let Some(l) = &seat.learn {
                // Its start values, before its first observation.
                let msg = ToAgent::Values(l.start.clone());
                link.send_with(deadline, |o| uds::encode_into(&msg, o))
                    .map_err(|e| ProcessError::Io {
                        path: seat.socket.clone(),
                        source: std::io::Error::other(format!("start values: {e}")),
                    })?;
            }
            seat.link = Some(link);
        }
        host.stats.started = t0.elapsed();
        tracing::debug!(
            all_ms = host.stats.started.as_secs_f64() * 1e3,
            "agents attached over unix sockets"
        );
        Ok(host)
    }

    /// Turn and overhead times so far.
    fn stats(&self) -> &TurnStats {
        &self.stats
    }

    /// The decision times `role`'s process reported so far.
    fn timing(&self, role: AgentRole) -> Option<&Timing> {
        self.seats
            .iter()
            .find(|s| s.role == role)
            .map(|s| &s.timing)
    }

    /// A STOP message first, SIGKILL after `grace`; every child is reaped
    /// and the sockets closed.
    fn shutdown(&mut self, grace: Duration) {
        if self.stopped {
            return;
        }
        self.stopped = true;
        let stop = wire::stop_msg();
        let soon = Instant::now() + Duration::from_millis(100);
        for s in &mut self.seats {
            if let Some(link) = &mut s.link {
                let _ = link.send_with(soon, |o| uds::encode_into(&ToAgent::Obs(stop), o));
            } else {
                // Not attached: it listens to no message yet.
                s.proc.terminate();
            }
        }
        reap_within(self.seats.iter_mut().map(|s| &mut s.proc).collect(), grace);
        for s in &mut self.seats {
            s.link = None;
        }
    }
}

/// Accepts the agent of `seat`, sends it the terrain and waits for its hello.
fn attach_one(
    seat: &mut Seat,
    listener: &UnixListener,
    hello: &TerrainHello,
    bytes: &[u8],
    deadline: Instant,
) -> Result<(Framed, MoveMsg), AttachFail> {
    let stream = ipc_uds::accept(listener, deadline, || seat.poll().is_some())?;
    let Some(stream) = stream else {
        return Err(match seat.poll() {
            Some(st) => AttachFail::Exited(st),
            None => AttachFail::Timeout,
        });
    };
    let mut link = Framed::new(stream, uds::MAX_FRAME);
    let msg = ToAgent::Terrain(hello.clone());
    link.send_with(deadline, |o| uds::encode_into(&msg, o))?;
    link.send_raw(bytes, deadline)?;
    let Some(frame) = link.recv(deadline, Duration::ZERO)? else {
        return Err(AttachFail::Timeout);
    };
    match uds::decode::<ToSupervisor>(frame) {
        Ok(ToSupervisor::Move(m)) if m.kind == move_kind::HELLO => Ok((link, m)),
        Ok(other) => Err(AttachFail::Malformed(format!(
            "expected a hello, got {other:?}"
        ))),
        Err(e) => Err(AttachFail::Malformed(e.to_string())),
    }
}

impl Drop for UdsHost {
    fn drop(&mut self) {
        self.shutdown(Duration::from_secs(2));
        self.seats.clear();
    }
}

impl Players for UdsHost {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        self.decide_all(&[(role, *obs)])
            .pop()
            .unwrap_or_else(|| Err(PlayerFault::Lost("no answer".into())))
    }

    fn decide_all(
        &mut self,
        asks: &[(AgentRole, Observation)],
    ) -> Vec<Result<Proposal, PlayerFault>> {
        self.seq += 1;
        let seq = self.seq;
        let sent = Instant::now();
        let deadline = sent + self.deadline;
        let mut idx = Vec::with_capacity(asks.len());
        for (role, obs) in asks {
            let Some(i) = self.seats.iter().position(|s| s.role == *role) else {
                let why = format!("no {} in this game", role.name());
                return asks
                    .iter()
                    .map(|_| Err(PlayerFault::Lost(why.clone())))
                    .collect();
            };
            let s = &mut self.seats[i];
            s.answer = match &mut s.link {
                None => Some(Err(PlayerFault::Lost("lost earlier in the game".into()))),
                Some(link) => {
                    let msg = ToAgent::Obs(wire::obs_msg(obs, seq));
                    match link.send_with(deadline, |o| uds::encode_into(&msg, o)) {
                        Ok(()) => None,
                        Err(e) => Some(Err(s.lose(e))),
                    }
                }
            };
            idx.push((i, obs.tick));
        }
        // Every observation is out: the agents decide in parallel while
        // their answers are read one socket after the other.
        for &(i, tick) in &idx {
            let s = &mut self.seats[i];
            while s.answer.is_none() {
                let got = {
                    let Some(link) = &mut s.link else { break };
                    match link.recv(deadline, self.spin) {
                        Ok(Some(frame)) => Ok(Some(uds::decode::<ToSupervisor>(frame))),
                        Ok(None) => Ok(None),
                        Err(e) => Err(e),
                    }
                };
                s.answer = match got {
                    Ok(Some(Ok(ToSupervisor::Move(m)))) if m.seq == seq => {
                        if m.kind != move_kind::MOVE {
                            Some(Err(PlayerFault::Refused(Rejection::Malformed)))
                        } else if m.tick != tick {
                            Some(Err(PlayerFault::Refused(Rejection::WrongTick)))
                        } else {
                            Some(Ok(m))
                        }
                    }
                    Ok(Some(Ok(ToSupervisor::Move(m)))) => {
                        // A late answer to an earlier tick. A buffered
                        // frame is returned before the deadline is looked
                        // at, so an agent flooding late frames must not
                        // hold the turn past it (or past a stop request).
                        tracing::debug!(role = s.role.name(), seq = m.seq, "late answer dropped");
                        if m.kind == move_kind::MOVE && m.seq < seq && m.tick < tick {
                            // It decided on that tick's observation after all.
                            self.late.push((s.role, m.tick + 1));
                        }
                        if Instant::now() >= deadline || peg_ipc::stop_requested() {
                            tracing::warn!(role = s.role.name(), seq, "missed the deadline");
                            Some(Err(PlayerFault::Missed))
                        } else {
                            None
                        }
                    }
                    Ok(Some(Ok(ToSupervisor::Learned(_)))) => {
                        Some(Err(PlayerFault::Refused(Rejection::Malformed)))
                    }
                    Ok(Some(Err(e))) => {
                        tracing::warn!(role = s.role.name(), error = %e, "malformed answer refused");
                        Some(Err(PlayerFault::Refused(Rejection::Malformed)))
                    }
                    Ok(None) => {
                        tracing::warn!(role = s.role.name(), seq, "missed the deadline");
                        Some(Err(PlayerFault::Missed))
                    }
                    Err(e) => Some(Err(s.lose(e))),
                };
            }
        }
        let turn = sent.elapsed();
        let mut slowest = 0u64;
        let mut all_in = true;
        let mut out = Vec::with_capacity(idx.len());
        for &(i, _) in &idx {
            let s = &mut self.seats[i];
            let answer = match s.answer.take() {
                Some(Ok(m)) => match transport::proposal(&m, &mut s.timing, &mut slowest) {
                    Ok(p) => Ok(p),
                    Err(e) => {
                        tracing::warn!(role = s.role.name(), error = %e, "bad answer refused");
                        Err(PlayerFault::Refused(Rejection::Malformed))
                    }
                },
                Some(Err(f)) => Err(f),
                None => Err(PlayerFault::Lost("no answer".into())),
            };
            all_in &= answer.is_ok();
            out.push(answer);
        }
        if all_in {
            self.stats.record_turn(turn, slowest);
        }
        out
    }
}

impl Host for UdsHost {
    fn decision_us(&self, role: AgentRole) -> DecisionUs {
        self.timing(role).map(Timing::summary).unwrap_or_default()
    }

    fn take_late_answers(&mut self) -> Vec<(AgentRole, u32)> {
        std::mem::take(&mut self.late)
    }

    fn committed(&mut self, tick: &Tick) -> Result<(), GameError> {
        self.tick = tick.tick;
        Ok(())
    }

    fn finish(&mut self, positions: &[(AgentRole, Cell)]) -> Result<(), GameError> {
        if self.seats.iter().all(|s| s.learn.is_none()) {
            return Ok(());
        }
        self.seq += 1;
        let seq = self.seq;
        let deadline = Instant::now() + self.finish_timeout;
        for (role, pos) in positions {
            let Some(s) = self
                .seats
                .iter_mut()
                .find(|s| s.role == *role && s.learn.is_some())
            else {
                continue;
            };
            let msg = ToAgent::Obs(wire::finish_msg(self.tick, *pos, seq));
            let Some(link) = &mut s.link else {
                return Err(agent_err(*role, "lost before the game's end".into()));
            };
            if let Err(e) = link.send_with(deadline, |o| uds::encode_into(&msg, o)) {
                let why = format!("the game's end not sent: {}", s.lose(e));
                return Err(agent_err(*role, why));
            }
        }
        for s in &mut self.seats {
            if s.learn.is_none() {
                continue;
            }
            let role = s.role;
            let bytes = loop {
                let Some(link) = &mut s.link else {
                    return Err(agent_err(
                        role,
                        "lost before it sent its learned values".into(),
                    ));
                };
                match link.recv(deadline, self.spin) {
                    Ok(Some(frame)) => match uds::decode::<ToSupervisor>(frame) {
                        Ok(ToSupervisor::Learned(b)) => break b,
                        // Late answers to the last turns.
                        Ok(ToSupervisor::Move(_)) => {}
                        Err(e) => return Err(agent_err(role, format!("learned values: {e}"))),
                    },
                    Ok(None) => {
                        return Err(agent_err(
                            role,
                            format!(
                                "did not send its learned values within {} ms",
                                self.finish_timeout.as_millis()
                            ),
                        ));
                    }
                    Err(e) => {
                        let why = s.lose(e);
                        return Err(agent_err(
                            role,
                            format!("{why} before it sent its learned values"),
                        ));
                    }
                }
            };
            let l = s.learn.as_mut().expect("a learning seat");
            l.done = Some(transport::learned(&bytes, role, &self.identity, l.rates)?);
        }
        Ok(())
    }

    fn learners(&self) -> Vec<(AgentRole, Learner)> {
        self.seats
            .iter()
            .filter_map(|s| Some((s.role, s.learn.as_ref()?.done.clone()?)))
            .collect()
    }
}
