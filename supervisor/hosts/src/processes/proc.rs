//! A process of the game, for both hosts: a child spawned, polled,
//! stopped and reaped, or the process on another host that holds a remote
//! seat (`docs/processes.md`, "Remote seats"), which the supervisor only
//! sees come and go.

use super::*;

/// How a process of the game ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Exit {
    /// A child: its exit status.
    Status(ExitStatus),
    /// A remote seat's process: its session closed or its link was lost
    /// (its presence went), or the supervisor let it go.
    Left,
}

impl std::fmt::Display for Exit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Exit::Status(st) => st.fmt(f),
            Exit::Left => f.write_str("left the seat: its session closed or its link was lost"),
        }
    }
}

/// A process of the game (either host): its role, command line and exit
/// once reaped.
#[derive(Debug)]
pub(crate) struct Proc {
    pub(crate) role: String,
    pub(crate) cmd: String,
    /// The child; `None` for a remote seat's process.
    child: Option<Child>,
    /// Its pid (a remote process's on its own host, 0 until it joined).
    pub(crate) pid: u32,
    /// A remote seat's process: set (by the link) when it left.
    left: Option<Arc<AtomicBool>>,
    pub(crate) exited: Option<Exit>,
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

    /// The process of a remote seat, which another host starts (`cmd`
    /// says how); the link sets `left` when its presence goes.
    pub(crate) fn remote(role: &str, cmd: String, left: Arc<AtomicBool>) -> Proc {
        Proc {
            role: role.to_string(),
            cmd,
            child: None,
            pid: 0,
            left: Some(left),
            exited: None,
            exited_at: None,
            stdin: None,
        }
    }

    fn of(role: &str, cmd: String, child: Child) -> Proc {
        Proc {
            role: role.to_string(),
            cmd,
            pid: child.id(),
            child: Some(child),
            left: None,
            exited: None,
            exited_at: None,
            stdin: None,
        }
    }

    /// Whether it is a remote seat's process.
    pub(crate) fn is_remote(&self) -> bool {
        self.child.is_none()
    }

    pub(crate) fn poll(&mut self) -> Option<Exit> {
        if self.exited.is_none() {
            self.exited = match (&mut self.child, &self.left) {
                (Some(c), _) => c.try_wait().ok().flatten().map(Exit::Status),
                (None, Some(left)) => left.load(Ordering::Acquire).then_some(Exit::Left),
                (None, None) => Some(Exit::Left),
            };
            if self.exited.is_some() {
                self.exited_at = Some(Instant::now());
            }
        }
        self.exited
    }

    /// SIGTERM, for a child still attaching (it listens to no stop
    /// message yet): it stops at its next wait slice. A remote seat's
    /// process that never joined is let go.
    pub(crate) fn terminate(&mut self) {
        if self.poll().is_none() {
            match &self.child {
                Some(c) => {
                    // SAFETY: signalling our own, not yet reaped, child.
                    unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGTERM) };
                }
                None => self.exited = Some(Exit::Left),
            }
        }
    }

    /// Kills it unless it is gone already, and reaps it; a remote seat's
    /// process is let go (the link tells it to leave the seat).
    pub(crate) fn kill(&mut self) {
        if self.poll().is_none() {
            self.exited = match &mut self.child {
                Some(c) => {
                    let _ = c.kill();
                    c.wait().ok().map(Exit::Status)
                }
                None => Some(Exit::Left),
            };
        }
    }

    /// [`ProcessError::AttachTimeout`] for this process; for a remote
    /// seat's, [`ProcessError::SeatNotTaken`] (no process took it within
    /// `timeout`).
    pub(crate) fn attach_timeout(&self, timeout: Duration) -> ProcessError {
        if self.is_remote() {
            return ProcessError::SeatNotTaken {
                role: self.role.clone(),
                cmd: self.cmd.clone(),
                ms: timeout.as_millis() as u64,
            };
        }
        ProcessError::AttachTimeout {
            role: self.role.clone(),
            cmd: self.cmd.clone(),
            ms: timeout.as_millis() as u64,
        }
    }

    /// [`ProcessError::Exited`] (before it attached) for this process.
    pub(crate) fn exited_early(&self, status: Exit) -> ProcessError {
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
