//! Starting a game's child process the same way for every host: its own
//! process group (a terminal's Ctrl-C goes to `peg` alone), killed when the
//! supervisor dies (parent-death signal), no stdin (a warm spare's is a
//! pipe from the supervisor) or stdout.
//!
//! Two ways, by who sets the parent-death signal. Any program gets it from
//! the supervisor between `fork` and `exec` (`pre_exec`), which makes the
//! standard library fork the whole supervisor: its page tables and
//! mappings copied (iceoryx2 maps many segments), 1.3-6 ms a child here.
//! peg's own `peg-agent` and `peg-world` set it themselves as they start
//! (`peg_ipc::stop_with_parent`, told the supervisor's pid so that a death
//! before that is seen too), so they are started without a fork
//! (`posix_spawn`, about 0.2 ms; docs/performance.md, "Start-up without a
//! fork or a scan per open").

use crate::processes::ProcessError;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// Whether `prog` is one of peg's child programs, which set their own
/// parent-death signal: by its file name, the way the supervisor's default
/// commands and the documented `--*-cmd` ones name them.
fn sets_own_death_signal(prog: &str) -> bool {
    matches!(
        Path::new(prog).file_name().and_then(|n| n.to_str()),
        Some("peg-agent" | "peg-world")
    )
}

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
    if sets_own_death_signal(prog) {
        // No `pre_exec`: the standard library then spawns without a fork.
        cmd.process_group(0)
            .env(peg_ipc::SUPERVISOR_PID_ENV, parent.to_string());
    } else {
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
    }
    let child = cmd.spawn().map_err(|source| ProcessError::Spawn {
        role: role.to_string(),
        cmd: cmd_line.clone(),
        source,
    })?;
    tracing::info!(role, pid = child.id(), cmd = %cmd_line, "started");
    Ok((child, cmd_line))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_pegs_own_children_are_started_without_a_fork() {
        assert!(sets_own_death_signal("peg-agent"));
        assert!(sets_own_death_signal("/opt/peg/bin/peg-world"));
        assert!(!sets_own_death_signal("python3"));
        assert!(!sets_own_death_signal("./peg-agent.sh"));
        assert!(!sets_own_death_signal("/usr/bin/peg-agent-wrapper"));
    }
}
