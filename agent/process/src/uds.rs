//! `peg-agent --transport uds --socket PATH`: the same agent over a Unix
//! socket (`docs/processes.md`, "UDS transport"). The supervisor sends the
//! terrain header and its bytes (the shared-memory layout, read into an
//! aligned buffer and viewed with `shm::terrain_view`), then, in learning
//! modes, the start values, or after a restart (`--resume`) the state to
//! continue from; then observations, each answered with a MOVE. Messages
//! are `peg_protocol::uds` frames.

use super::{Args, Bytes, GameText, Link, Preload, Received, serve_games};
use anyhow::{Context, Result, bail};
use peg_ipc::uds::{FrameError, Framed, connect};
use peg_protocol::shm::{self, MoveMsg, ObsMsg, obs_kind};
use peg_protocol::uds::{self, TerrainBuf, ToAgent, ToSupervisor};
use std::path::Path;
use std::time::{Duration, Instant};

pub fn run(args: &Args) -> Result<()> {
    if args.spare {
        anyhow::bail!("--spare needs --transport iceoryx2 (a spare over a socket is not kept)");
    }
    match serve_uds(args) {
        // The supervisor went away (its end of the socket closed) or asked
        // us to stop with a signal: nothing left to do.
        Err(e)
            if matches!(
                e.downcast_ref(),
                Some(FrameError::Closed | FrameError::Stopped)
            ) =>
        {
            tracing::debug!(role = args.role.name(), error = %e, "supervisor gone");
            Ok(())
        }
        r => r,
    }
}

/// The agent's end of the socket once attached.
struct UdsLink {
    link: Framed,
    timeout: Duration,
    spin: Duration,
}

impl UdsLink {
    fn send(&mut self, m: &ToSupervisor) -> Result<()> {
        let deadline = Instant::now() + self.timeout;
        self.link
            .send_with(deadline, |out| uds::encode_into(m, out))?;
        Ok(())
    }

    /// The next message, waiting until `deadline` (`None`: it passed).
    fn recv(&mut self, deadline: Instant, spin: Duration) -> Result<Option<ToAgent>> {
        match self.link.recv(deadline, spin)? {
            Some(frame) => Ok(Some(uds::decode(frame)?)),
            None => Ok(None),
        }
    }
}

impl Link for UdsLink {
    fn say(&mut self, m: &MoveMsg) -> Result<()> {
        self.send(&ToSupervisor::Move(*m))
    }

    /// A frame that does not decode.
    fn say_garbage(&mut self) -> Result<()> {
        let deadline = Instant::now() + self.timeout;
        self.link
            .send_with(deadline, |out| out.extend_from_slice(&[0xee; 40]))?;
        Ok(())
    }

    fn send_learned(&mut self, bytes: &[u8]) -> Result<()> {
        self.send(&ToSupervisor::Learned(bytes.to_vec()))
    }

    fn receive_bytes(&mut self, what: Bytes, deadline: Instant) -> Result<Received<Vec<u8>>> {
        Ok(match (what, self.recv(deadline, self.spin)?) {
            (_, None) => Received::TimedOut,
            (Bytes::Values, Some(ToAgent::Values(b))) => Received::Got(b),
            (Bytes::Restore, Some(ToAgent::Restore(len))) => {
                if len > uds::MAX_STATE {
                    bail!(
                        "a state of {len} bytes, more than the {} allowed",
                        uds::MAX_STATE
                    );
                }
                let mut b = vec![0u8; len as usize];
                if !self.link.recv_raw_into(&mut b, deadline)? {
                    return Ok(Received::TimedOut);
                }
                Received::Got(b)
            }
            (Bytes::Values, Some(_)) => bail!("expected the start values after the hello"),
            (Bytes::Restore, Some(_)) => bail!("expected the state to resume from after the hello"),
        })
    }

    fn next_obs(&mut self, deadline: Instant) -> Result<Received<ObsMsg>> {
        let Some(msg) = self.recv(deadline, self.spin)? else {
            return Ok(Received::TimedOut);
        };
        let mut m = observation(msg)?;
        // Keep only the newest request (as over shared memory), up to a
        // NEXT: the terrain frames may follow it.
        while m.kind != obs_kind::NEXT
            && let Some(msg) = self.recv(Instant::now(), Duration::ZERO)?
        {
            m = observation(msg)?;
        }
        Ok(Received::Got(m))
    }
}

fn serve_uds(args: &Args) -> Result<()> {
    let path = args
        .socket
        .as_deref()
        .context("--transport uds needs --socket PATH")?;
    let timeout = Duration::from_millis(args.attach_timeout_ms);
    let attach_deadline = Instant::now() + timeout;
    let preload = Preload::start();

    // Attach. Its time is the agent's own work: the connect, then from the
    // terrain header's arrival (the supervisor started sending) to the view
    // ready, the bytes' transfer included; not the wait for the supervisor
    // to accept (as over shared memory, the wait for the world is not).
    let attach_started = Instant::now();
    let stream = connect(path).with_context(|| format!("connecting to {}", path.display()))?;
    let mut link = Framed::new(stream, uds::MAX_FRAME);
    let setup = attach_started.elapsed();
    let (header, buf, arrived) = receive_terrain(&mut link, attach_deadline, timeout)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let game = GameText::first(args, &dir, preload)?;
    let mut link = UdsLink {
        link,
        timeout,
        spin: Duration::from_micros(args.spin_us),
    };
    // Next games on this process: the scenario from the socket folder and,
    // when the terrain changed, the terrain frames that follow the NEXT.
    let next_terrain = |l: &mut UdsLink, m: &ObsMsg, game: &mut GameText, _: &_| {
        game.next(&dir)?;
        if m.x == 0 {
            return Ok(None);
        }
        let (h, b, _) = receive_terrain(&mut l.link, Instant::now() + timeout, timeout)?;
        Ok(Some((h, b)))
    };
    serve_games(
        &mut link,
        args,
        game,
        (header, buf),
        (setup, arrived, " (uds)"),
        next_terrain,
    )
}

/// The terrain frames (the header, then the raw bytes into an aligned
/// buffer): the first message of a connection, and after a NEXT whose
/// terrain changed. Also when the header arrived.
fn receive_terrain(
    link: &mut Framed,
    deadline: Instant,
    timeout: Duration,
) -> Result<(shm::TerrainHeader, TerrainBuf, Instant)> {
    let first = link
        .recv(deadline, Duration::ZERO)?
        .with_context(|| format!("no terrain from the supervisor within {timeout:?}"))?;
    let arrived = Instant::now();
    let ToAgent::Terrain(hello_msg) = uds::decode(first)? else {
        bail!("expected the terrain from the supervisor");
    };
    let header = hello_msg.header()?;
    let mut buf = TerrainBuf::zeroed(header.len());
    if !link.recv_raw_into(buf.bytes_mut(), deadline)? {
        bail!("the terrain's bytes did not arrive within {timeout:?}");
    }
    Ok((header, buf, arrived))
}

fn observation(msg: ToAgent) -> Result<shm::ObsMsg> {
    match msg {
        ToAgent::Obs(m) => Ok(m),
        _ => bail!("expected an observation from the supervisor"),
    }
}
