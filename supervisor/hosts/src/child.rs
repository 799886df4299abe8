//! Starting a game's child process the same way for every host: its own
//! process group (a terminal's Ctrl-C goes to `peg` alone), killed when the
//! supervisor dies (parent-death signal), no stdin (a warm spare's is a
//! pipe from the supervisor) or stdout.

use crate::processes::ProcessError;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};

/// Starts `argv` (program and its own options) with `extra` appended, as
/// the process of `role`. Returns the child and its command line (without
/// `extra`, as errors name it).
pub fn spawn(role: &str, argv: &[String], extra: &[&str]) -> Result<(Child, String), ProcessError> {
    spawn_with(role, argv, extra, Stdio::null())
}

/// [`spawn`] with `stdin` as the child's standard input.
pub fn spawn_with(
    role: &str,
    argv: &[String],
    extra: &[&str],
    stdin: Stdio,
) -> Result<(Child, String), ProcessError> {
    let (prog, own) = argv
        .split_first()
        .ok_or_else(|| ProcessError::EmptyCommand(role.to_string()))?;
    let cmd_line = argv.join(" ");
    let mut cmd = Command::new(prog);
    cmd.args(own).args(extra).stdin(stdin).stdout(Stdio::null());
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            libc::setpgid(0, 0);
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    let child = cmd.spawn().map_err(|source| ProcessError::Spawn {
        role: role.to_string(),
        cmd: cmd_line.clone(),
        source,
    })?;
    tracing::info!(role, pid = child.id(), cmd = %cmd_line, "started");
    Ok((child, cmd_line))
}
