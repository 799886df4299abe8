//! A child process of the game, for both hosts: spawned, polled, stopped
//! and reaped.

use super::*;

/// A child process of the game (either host): its role, command line
/// and exit status once reaped.
#[derive(Debug)]
pub(crate) struct Proc {
    pub(crate) role: String,
    pub(crate) cmd: String,
    pub(crate) child: Child,
    pub(crate) exited: Option<ExitStatus>,
    /// When [`Proc::poll`] first saw it gone.
    pub(crate) exited_at: Option<Instant>,
    /// A warm spare's standard input: one byte on it hands the spare its
    /// seat; closing it ends the spare.
    pub(crate) stdin: Option<std::process::ChildStdin>,
}

impl Proc {
    /// Starts `argv` with `extra` appended as the process of `role`
    /// ([`crate::child::spawn`]).
    pub(crate) fn spawn(role: &str, argv: &[String], extra: &[&str]) -> Result<Proc, ProcessError> {
        let (child, cmd) = crate::child::spawn(role, argv, extra)?;
        Ok(Proc::of(role, cmd, child))
    }

    /// [`Proc::spawn`] of a warm spare: its standard input a pipe.
    pub(crate) fn spawn_spare(
        role: &str,
        argv: &[String],
        extra: &[&str],
    ) -> Result<Proc, ProcessError> {
        let (mut child, cmd) =
            crate::child::spawn_with(role, argv, extra, std::process::Stdio::piped())?;
        let stdin = child.stdin.take();
        Ok(Proc {
            stdin,
            ..Proc::of(role, cmd, child)
        })
    }

    fn of(role: &str, cmd: String, child: Child) -> Proc {
        Proc {
            role: role.to_string(),
            cmd,
            child,
            exited: None,
            exited_at: None,
            stdin: None,
        }
    }

    pub(crate) fn poll(&mut self) -> Option<ExitStatus> {
        if self.exited.is_none() {
            self.exited = self.child.try_wait().ok().flatten();
            if self.exited.is_some() {
                self.exited_at = Some(Instant::now());
            }
        }
        self.exited
    }

    /// SIGTERM, for a child still attaching (it listens to no stop
    /// message yet): it stops at its next wait slice.
    pub(crate) fn terminate(&mut self) {
        if self.poll().is_none() {
            // SAFETY: signalling our own, not yet reaped, child.
            unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM) };
        }
    }

    /// Kills it unless it is gone already, and reaps it.
    pub(crate) fn kill(&mut self) {
        if self.poll().is_none() {
            let _ = self.child.kill();
            self.exited = self.child.wait().ok();
        }
    }

    /// [`ProcessError::AttachTimeout`] for this process.
    pub(crate) fn attach_timeout(&self, timeout: Duration) -> ProcessError {
        ProcessError::AttachTimeout {
            role: self.role.clone(),
            cmd: self.cmd.clone(),
            ms: timeout.as_millis() as u64,
        }
    }

    /// [`ProcessError::Exited`] (before it attached) for this process.
    pub(crate) fn exited_early(&self, status: ExitStatus) -> ProcessError {
        ProcessError::Exited {
            role: self.role.clone(),
            cmd: self.cmd.clone(),
            status: status.to_string(),
        }
    }

    /// Checks the protocol of its hello `m`.
    pub(crate) fn check_hello(&self, m: &MoveMsg) -> Result<(), ProcessError> {
        peg_protocol::shm::check_protocol(m.protocol).map_err(|source| ProcessError::Protocol {
            role: self.role.clone(),
            cmd: self.cmd.clone(),
            version: peg_protocol::shm::version_str(&m.version),
            source,
        })
    }
}

/// Waits up to `grace` for `procs` to exit, then kills and reaps the rest.
pub(crate) fn reap_within(mut procs: Vec<&mut Proc>, grace: Duration) {
    let until = Instant::now() + grace;
    while Instant::now() < until && procs.iter_mut().any(|p| p.poll().is_none()) {
        std::thread::sleep(Duration::from_millis(1));
    }
    for p in procs {
        if p.poll().is_none() {
            tracing::warn!(role = %p.role, "did not stop in time: killed");
            p.kill();
        }
    }
}
