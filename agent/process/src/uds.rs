//! `peg-agent --transport uds --socket PATH`: the same agent over a Unix
//! socket (`docs/processes.md`, "UDS transport"). The supervisor sends the
//! terrain header and its bytes (the shared-memory layout, read into an
//! aligned buffer and viewed with `shm::terrain_view`), then, in learning
//! modes, the start values; then observations, each answered with a MOVE.
//! Messages are `peg_protocol::uds` frames. Restarts (`--resume`) are not
//! supported over this transport.

use super::{Args, Step, attach_agent, hello, start_values, step};
use anyhow::{Context, Result, bail};
use peg_ipc::uds::{FrameError, Framed, connect};
use peg_protocol::shm;
use peg_protocol::uds::{self, TerrainBuf, ToAgent, ToSupervisor};
use std::time::{Duration, Instant};

pub fn run(args: &Args) -> Result<()> {
    match serve(args) {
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

fn serve(args: &Args) -> Result<()> {
    let role = args.role.name();
    if args.resume {
        bail!("--resume: restarts are not supported with --transport uds");
    }
    let path = args
        .socket
        .as_deref()
        .context("--transport uds needs --socket PATH")?;
    let timeout = Duration::from_millis(args.attach_timeout_ms);
    let attach_deadline = Instant::now() + timeout;

    // Attach. Its time is the agent's own work: the connect, then from the
    // terrain header's arrival (the supervisor started sending) to the view
    // ready, the bytes' transfer included; not the wait for the supervisor
    // to accept (as over shared memory, the wait for the world is not).
    let attach_started = Instant::now();
    let stream = connect(path).with_context(|| format!("connecting to {}", path.display()))?;
    let mut link = Framed::new(stream, uds::MAX_FRAME);
    let setup = attach_started.elapsed();
    let first = link
        .recv(attach_deadline, Duration::ZERO)?
        .with_context(|| format!("no terrain from the supervisor within {timeout:?}"))?;
    let arrived = Instant::now();
    let ToAgent::Terrain(hello_msg) = uds::decode(first)? else {
        bail!("the supervisor's first message is not the terrain");
    };
    let header = hello_msg.header()?;
    let mut buf = TerrainBuf::zeroed(header.len());
    if !link.recv_raw_into(buf.bytes_mut(), attach_deadline)? {
        bail!("the terrain's bytes did not arrive within {timeout:?}");
    }
    let (view, mut agent, rates, attach) =
        attach_agent(&header, buf.bytes(), args, setup, arrived, " (uds)")?;
    let say = |link: &mut Framed, m: &ToSupervisor| -> Result<()> {
        link.send_with(Instant::now() + timeout, |out| uds::encode_into(m, out))?;
        Ok(())
    };
    say(&mut link, &ToSupervisor::Move(hello(args, attach)))?;

    let spin = Duration::from_micros(args.spin_us);
    let mut identity = String::new();
    if let Some(rates) = rates {
        let frame = link
            .recv(Instant::now() + timeout, spin)?
            .with_context(|| format!("no start values from the supervisor within {timeout:?}"))?;
        let ToAgent::Values(bytes) = uds::decode(frame)? else {
            bail!("expected the start values after the hello");
        };
        identity = start_values(&mut agent, &bytes, args.role, rates)?;
    }
    let idle = Duration::from_secs(args.idle_timeout_s);
    let mut garbage_sent = false;
    loop {
        let Some(frame) = link.recv(Instant::now() + idle, spin)? else {
            bail!("no observation for {} s", args.idle_timeout_s);
        };
        let mut m = observation(uds::decode(frame)?)?;
        // Keep only the newest request: an older one was answered too late
        // already (as over shared memory).
        while let Some(frame) = link.recv(Instant::now(), Duration::ZERO)? {
            m = observation(uds::decode(frame)?)?;
        }
        match step(&mut agent, view, &m, args, &identity)? {
            Step::Stop => return Ok(()),
            Step::Learned(Some(bytes)) => {
                say(&mut link, &ToSupervisor::Learned(bytes))?;
                tracing::debug!(role, tick = m.tick, "learned values sent");
            }
            Step::Learned(None) => {}
            Step::Answer(_)
                if !garbage_sent && args.garbage_at_tick.is_some_and(|t| m.tick >= t) =>
            {
                garbage_sent = true;
                tracing::warn!(role, tick = m.tick, "test hook: a malformed answer");
                link.send_with(Instant::now() + timeout, |out| {
                    out.extend_from_slice(&[0xee; 40]);
                })?;
            }
            Step::Answer(msg) => say(&mut link, &ToSupervisor::Move(msg))?,
        }
    }
}

fn observation(msg: ToAgent) -> Result<shm::ObsMsg> {
    match msg {
        ToAgent::Obs(m) => Ok(m),
        _ => bail!("expected an observation from the supervisor"),
    }
}
