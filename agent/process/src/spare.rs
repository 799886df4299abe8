//! A warm spare's wait (`peg-agent --spare`, docs/processes.md, "Warm
//! spares"): the process has attached, built its agent and opened its
//! role's ports, and waits for the supervisor's word to take the seat over
//! — one byte on standard input, a pipe only the supervisor holds. Its end
//! (the supervisor stopped or died) and a stop signal end the wait.

use anyhow::{Context, Result};

/// How long one `poll` of standard input lasts before the stop flag is
/// looked at again.
const SLICE_MS: libc::c_int = 50;

/// Waits for the takeover: `true` when the byte came, `false` when the
/// input ended or a stop was asked for.
pub(crate) fn wait_for_takeover() -> Result<bool> {
    let mut fd = libc::pollfd {
        fd: libc::STDIN_FILENO,
        events: libc::POLLIN,
        revents: 0,
    };
    loop {
        if peg_ipc::stop_requested() {
            return Ok(false);
        }
        // SAFETY: one valid pollfd, for the duration of the call.
        let n = unsafe { libc::poll(&mut fd, 1, SLICE_MS) };
        if n < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return Err(e).context("waiting on standard input for the takeover");
        }
        if n == 0 {
            continue;
        }
        let mut byte = [0u8; 1];
        // SAFETY: reading one byte into a one-byte buffer.
        let got = unsafe { libc::read(libc::STDIN_FILENO, byte.as_mut_ptr().cast(), 1) };
        match got {
            1 => {
                tracing::info!("warm spare: taking the seat over");
                return Ok(true);
            }
            0 => return Ok(false),
            _ => {
                let e = std::io::Error::last_os_error();
                if e.kind() != std::io::ErrorKind::Interrupted {
                    return Err(e).context("reading the takeover from standard input");
                }
            }
        }
    }
}
