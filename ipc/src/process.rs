//! What peg's processes do alike at their start and at their end: log
//! lines on stderr ([`init_logs`], every binary); for the child processes
//! of a game (`peg-world`, `peg-agent`), the stop signals and the
//! supervisor's death taken for a stop ([`start_child`]), and at the end
//! the domain removed when nobody owns it and an error printed once with
//! its causes, exit 2 ([`exit_child`]); [`message`] is also how `peg`
//! prints its errors.

use crate::{Domain, Parent, install_stop_signals, stop_requested, stop_with_parent};
use std::time::Duration;

/// How long a child stopped by a signal waits to see its parent gone.
const PARENT_WAIT: Duration = Duration::from_millis(200);
use std::process::ExitCode;

/// Starts a child process: `tracing` to stderr (`RUST_LOG` filters it),
/// SIGINT and SIGTERM set the stop flag, and so does the supervisor's
/// death ([`stop_with_parent`]): the process leaves at its next wait.
pub fn start_child() -> Parent {
    init_logs();
    install_stop_signals();
    stop_with_parent()
}

/// `tracing` log lines to stderr, filtered by `RUST_LOG`.
pub fn init_logs() {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
}

/// Ends a child process of the iceoryx2 game `game` (`None`: a game over
/// another transport), started under `parent`: with every node and port
/// dropped, removes the game's domain when nobody owns it any more (a
/// supervisor that died, [`Domain::remove_if_abandoned`]; or none at all,
/// [`Domain::remove_if_unclaimed`]: a process started by hand leaves
/// nothing in `/dev/shm`), then prints `who: error: MESSAGE` for an error
/// and exits 2.
pub fn exit_child(
    who: &str,
    game: Option<&str>,
    parent: Parent,
    ran: Result<(), &(dyn std::error::Error + 'static)>,
) -> ExitCode {
    if let Some(domain) = game.and_then(|g| Domain::new(g).ok()) {
        // A stop by signal may be the supervisor dying: give its threads
        // the moment they take to end (`Parent::gone_within`).
        let gone = parent.gone() || (stop_requested() && parent.gone_within(PARENT_WAIT));
        let _ = (gone && domain.remove_if_abandoned()) || domain.remove_if_unclaimed();
    }
    match ran {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{who}: error: {}", message(e));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes, `: `-separated as `{:#}` prints them, leaving
/// out each cause whose text the message already holds: many errors show
/// their source in their own text, and would print it twice.
pub fn message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("reading x.toml: {0}")]
    struct Shows(#[source] std::io::Error);

    #[test]
    fn a_cause_the_message_shows_is_not_printed_twice() {
        let e = Shows(std::io::Error::other("no such file"));
        assert_eq!(message(&e), "reading x.toml: no such file");
        let plain = std::io::Error::other("plain");
        assert_eq!(message(&plain), "plain");
    }
}
