//! `peg-hostile-agent`: a broken or hostile agent process for the
//! end-to-end tests: an agent binary that sends garbage is rejected move
//! by move, and the game still finishes.
//!
//! It joins a game as `peg-agent` does (same appended `--game ID --role
//! ROLE`, a correct hello, so the supervisor admits it) and then answers
//! every observation with something the referee must refuse, cycling
//! through: a jump of two cells, a cell off the grid, an answer for the
//! next tick, an answer to a request never made, an unknown step code, a
//! wrong protocol, a non-move message, more violations than any cell can
//! have, and raw random bytes. It never sends a legal move, so every one
//! of its decisions must show up in `rejected_moves`.

use clap::Parser;
use iceoryx2::prelude::*;
use peg_ipc::{Domain, Waited, wait_for};
use peg_protocol::shm::{self, MoveMsg, move_kind, obs_kind, services, supervisor_event};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, Parser)]
#[command(
    name = "peg-hostile-agent",
    about = "An agent process that sends garbage"
)]
struct Args {
    #[arg(long)]
    game: String,
    #[arg(long)]
    role: String,
    /// Accepted like peg-agent's, ignored: it has no state to resume.
    #[arg(long)]
    resume: bool,
}

/// Kinds of garbage, in the order they are sent.
const KINDS: u64 = 9;

fn garbage(n: u64, m: &shm::ObsMsg, rng: &mut u64) -> MoveMsg {
    let ok = MoveMsg {
        protocol: shm::PROTOCOL,
        kind: move_kind::MOVE,
        seq: m.seq,
        tick: m.tick,
        pid: std::process::id(),
        has_target: 1,
        target_x: m.x + 1,
        target_y: m.y,
        ..MoveMsg::default()
    };
    match n % KINDS {
        0 => MoveMsg {
            target_x: m.x + 2,
            ..ok
        },
        1 => MoveMsg {
            target_x: -3,
            target_y: -3,
            ..ok
        },
        2 => MoveMsg {
            tick: m.tick.wrapping_add(1),
            ..ok
        },
        3 => MoveMsg {
            seq: m.seq.wrapping_add(1000),
            ..ok
        },
        4 => MoveMsg {
            step_kind: 200,
            ..ok
        },
        5 => MoveMsg {
            protocol: 999,
            ..ok
        },
        6 => MoveMsg { kind: 77, ..ok },
        7 => MoveMsg {
            violations: u32::MAX,
            delta_flags: 0xff,
            pending_state: u16::MAX,
            update_value: f64::NAN,
            ..ok
        },
        _ => {
            // Raw bytes from a fixed xorshift stream, keeping only the
            // protocol, kind and seq so it reaches the answer check.
            let mut bytes = [0u8; std::mem::size_of::<MoveMsg>()];
            for b in bytes.iter_mut() {
                *rng ^= *rng << 13;
                *rng ^= *rng >> 7;
                *rng ^= *rng << 17;
                *b = *rng as u8;
            }
            // SAFETY: MoveMsg is a plain `repr(C)` struct of integers and
            // floats, for which every bit pattern is a value.
            let mut r: MoveMsg = unsafe { std::mem::transmute(bytes) };
            r.protocol = shm::PROTOCOL;
            r.kind = move_kind::MOVE;
            r.seq = m.seq;
            r.tick = m.tick;
            r.has_target = 1;
            r
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("peg-hostile-agent: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    peg_ipc::install_stop_signals();
    let role = args.role.as_str();
    let domain = Domain::new(&args.game)?;
    let node = domain.node(role)?;
    let obs = services::obs(&node, &domain, role)?
        .subscriber_builder()
        .create()?;
    let obs_ready = services::event(&node, &domain, &shm::obs_service(role))?
        .listener_builder()
        .create()?;
    let moves = services::moves(&node, &domain, role)?
        .publisher_builder()
        .create()?;
    let supervisor = services::event(&node, &domain, shm::SUPERVISOR_EVENTS)?
        .notifier_builder()
        .create()?;
    let say = |m: MoveMsg| -> Result<(), Box<dyn std::error::Error>> {
        moves.send_copy(m)?;
        supervisor.notify_with_custom_event_id(EventId::new(supervisor_event::AGENT))?;
        Ok(())
    };
    say(MoveMsg {
        protocol: shm::PROTOCOL,
        kind: move_kind::HELLO,
        pid: std::process::id(),
        version: shm::version_bytes(env!("CARGO_PKG_VERSION")),
        ..MoveMsg::default()
    })?;
    let mut n = 0u64;
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut pending = None;
    loop {
        let waited = wait_for(
            &obs_ready,
            Instant::now() + Duration::from_secs(600),
            Duration::ZERO,
            || {
                while let Ok(Some(s)) = obs.receive() {
                    pending = Some(*s);
                }
                pending.is_some()
            },
            || false,
        )?;
        if waited != Waited::Ready {
            return Ok(());
        }
        let m = pending.take().expect("ready means a request");
        match m.kind {
            obs_kind::STOP => return Ok(()),
            obs_kind::DECIDE => {
                say(garbage(n, &m, &mut rng))?;
                n += 1;
            }
            _ => {}
        }
    }
}
