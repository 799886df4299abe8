//! What the host needs of a transport ([`Link`]), and the one wait every
//! phase of the host uses over it ([`wait_until`]).
//!
//! A link carries messages between the supervisor and each agent's seat:
//! observations out, answers and value-file bytes in and out. It knows
//! nothing of turns, deadlines, restarts or the referee: those are the
//! host's, the same over every transport. Seats are numbered in the order
//! [`Link::open_seat`] opened them.

use super::{Launch, ProcessError};
use peg_ipc::Waited;
use peg_protocol::shm::{GameState, MoveMsg, ObsMsg};
use peg_world::Terrain;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// What one read of a seat brought in.
#[derive(Debug)]
pub enum Inbound {
    /// A hello or an answer (its kind says which; the host checks it).
    Move(MoveMsg),
    /// A value file's bytes: the agent's learned values.
    Learned(Vec<u8>),
    /// A message that cannot be read (refused where an answer belongs).
    Garbage(String),
}

/// Value-file bytes the supervisor hands an agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bytes {
    /// Its start values (learning modes), after its first hello.
    Values,
    /// The state to continue from, after a restarted process's hello.
    Restore,
}

/// A transport between the supervisor and the agent processes.
pub trait Link: Sized {
    /// Whether the game has a world process (it serves the terrain and
    /// gets the committed states).
    const WORLD: bool;
    /// The transport's name, as `--transport` spells it.
    const NAME: &'static str;
    /// Whether an agent's warm spare can wait beside it on this link
    /// (`RestartPolicy::warm_spares`).
    const SPARES: bool = false;

    /// Sets up the game's transport before any process starts.
    /// `scenario_text` is the resolved scenario the agents build from.
    fn open(launch: &Launch, scenario_text: &str, terrain: &Terrain) -> Result<Self, ProcessError>;
    /// Where `peg ctl` reaches this game.
    fn ctl_socket(&self) -> std::path::PathBuf;
    /// The world's arguments after its command line (links with a world).
    fn world_args(&self) -> Vec<String> {
        Vec::new()
    }
    /// Opens the next seat, for `role`'s agent (`learns`: it exchanges
    /// value files); returns what its command line gets appended after
    /// `--game ID --role ROLE`.
    fn open_seat(&mut self, role: &str, learns: bool) -> Result<Vec<String>, ProcessError>;
    /// Frees what the dead process of `seat` held, before a new one starts.
    fn reset_seat(&mut self, seat: usize);
    /// Makes `seat` a remote seat for its next process, one that another
    /// host starts (`Launch::remote`): the flag returned is set once the
    /// process that joins it has left (its session closed or its link was
    /// lost). Links that cannot hold one refuse.
    fn remote_seat(&mut self, _seat: usize) -> Result<Arc<AtomicBool>, ProcessError> {
        Err(ProcessError::Net(format!(
            "remote seats need --transport zenoh, not {}",
            Self::NAME
        )))
    }
    /// The pid the process holding `seat` gave, where the link learns it
    /// (a remote seat's, on its own host).
    fn holder_pid(&self, _seat: usize) -> Option<u32> {
        None
    }
    /// Frees what dead processes held on the link, and nothing else.
    fn clean_dead_ports(&mut self) {}
    /// A new process of `seat` joins: `Ready` once it can be read from
    /// (a link that needs nothing of it is ready at once); `give_up` is
    /// asked in every slice.
    fn connect(
        &mut self,
        _seat: usize,
        _deadline: Instant,
        _give_up: &mut dyn FnMut() -> bool,
    ) -> Result<Waited, String> {
        Ok(Waited::Ready)
    }
    /// Sends `seat` an observation (or a STOP or FINISH).
    fn send(&mut self, seat: usize, msg: &ObsMsg) -> Result<(), String>;
    /// Gets ready to send a restarted process of `seat` its state of
    /// `len` bytes, while the process starts (off the restart's critical
    /// path); the send itself is [`Link::send_bytes`].
    fn prepare_restore(&mut self, _seat: usize, _len: usize) -> Result<(), String> {
        Ok(())
    }
    /// Sends `seat` value-file bytes.
    fn send_bytes(&mut self, seat: usize, what: Bytes, bytes: &[u8]) -> Result<(), String>;
    /// The next message from `seat`, without waiting. An error means the
    /// seat is lost until its process is started again.
    fn receive(&mut self, seat: usize) -> Result<Option<Inbound>, String>;
    /// Takes the pending wake-ups, before the data is looked at.
    fn drain_wakes(&mut self) -> Result<(), String> {
        Ok(())
    }
    /// Blocks up to `timeout` for something from one of `seats`.
    fn block(&mut self, seats: &[usize], timeout: Duration) -> Result<(), String>;

    /// Links with a world, first at a next game: writes its scenario as
    /// the game folder's `GAME_FILE`, so that the agents, sent the NEXT
    /// right after, build their agents while the world loads the terrain
    /// ([`Link::next_game`]).
    fn announce_next(&mut self, _scenario_text: &str) -> Result<(), ProcessError> {
        Ok(())
    }
    /// A next game on the processes of the last (`docs/processes.md`,
    /// "Processes that stay"): where the link keeps them, its scenario
    /// and terrain (`terrain_changed`: not the last game's). A link with
    /// a world hands both to it (the scenario went to the agents in
    /// [`Link::announce_next`]); [`Link::world_digest`] then gives the
    /// new terrain's digest once the world serves it.
    fn next_game(
        &mut self,
        scenario_text: &str,
        terrain: &Terrain,
        terrain_changed: bool,
    ) -> Result<(), ProcessError>;
    /// Sends `seat` the NEXT message `msg` (and, over a link without a
    /// world, the terrain after it when it changed: `msg.x` is 1).
    fn send_next(&mut self, seat: usize, msg: &ObsMsg) -> Result<(), String> {
        self.send(seat, msg)
    }

    /// Links with a world: a new world is about to start (subscribe
    /// before it publishes).
    fn expect_world(&mut self) -> Result<(), ProcessError> {
        Ok(())
    }
    /// Links with a world: the digest of the world's terrain once it is
    /// published.
    fn world_digest(&mut self) -> Result<Option<String>, ProcessError> {
        Ok(None)
    }
    /// Links with a world: hands it a committed state.
    fn commit(&mut self, _st: GameState) {}
    /// Links with a world: asks it to stop.
    fn stop_world(&mut self) {}
}

/// Writes `bytes` to `path` through a temporary renamed into place, so
/// that a process starting now reads the old file or the new one, whole
/// (the game folder's files of a next game, either link).
pub fn replace_file(path: &std::path::Path, bytes: &[u8]) -> Result<(), ProcessError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|source| ProcessError::Io {
            path: path.to_path_buf(),
            source,
        })
}

/// Waits until `ready(link)`, the stop flag, `give_up()` or `deadline`
/// ([`peg_ipc::wait_on`]: spin for up to `spin`, then block on the link
/// for something from `seats`, in slices of at most `slice`).
pub fn wait_until<L: Link>(
    link: &mut L,
    seats: &[usize],
    deadline: Instant,
    spin: Duration,
    slice: Duration,
    ready: impl FnMut(&mut L) -> bool,
    give_up: impl FnMut() -> bool,
) -> Result<Waited, String> {
    let wake = |l: &mut L, block: Option<Duration>| match block {
        None => l.drain_wakes(),
        Some(t) => l.block(seats, t),
    };
    peg_ipc::wait_on(link, deadline, spin, slice, ready, give_up, wake)
}
