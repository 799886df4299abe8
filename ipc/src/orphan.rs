//! A game's child processes when their supervisor dies without cleaning up
//! (SIGKILL, a crash): they stop at once, and the last one out removes the
//! game's domain, so nothing of the game stays in `/dev/shm`
//! (`docs/processes.md`, "Start, stop, faults").
//!
//! The supervisor starts other programs with `PR_SET_PDEATHSIG = SIGKILL`
//! (any program dies with it). peg's own child processes set the signal
//! themselves, to SIGTERM ([`stop_with_parent`]), which only sets the stop
//! flag every wait checks; they then drop their node and ports and call
//! [`Domain::remove_if_abandoned`]. They are told their supervisor's pid
//! ([`SUPERVISOR_PID_ENV`]), so that one which died before the signal
//! was set is seen too; that is what lets the supervisor start them
//! without a fork of itself (`peg_hosts::child`).

use crate::{Domain, LOCK_FILE, request_stop, try_lock};
use std::fs::File;
use std::os::unix::fs::MetadataExt;
use std::time::{Duration, Instant};

/// How long the last one out waits for the owner lock: siblings hold it a
/// few milliseconds each, a live owner (a new game with the same id) for
/// its whole game.
const LOCK_WAIT: Duration = Duration::from_millis(300);

/// The environment variable in which the supervisor gives the pid of the
/// process a peg child must die with (its parent, the supervisor).
pub const SUPERVISOR_PID_ENV: &str = "PEG_SUPERVISOR_PID";

/// The process that started this one, as it was at [`stop_with_parent`].
#[derive(Debug, Clone, Copy)]
pub struct Parent {
    pid: libc::pid_t,
}

impl Parent {
    /// Whether the parent has died since (this process was re-parented).
    pub fn gone(&self) -> bool {
        // SAFETY: getppid has no preconditions.
        unsafe { libc::getppid() != self.pid }
    }

    /// Whether the parent is gone within `wait`. The death signal comes
    /// when the parent *thread* that forked this process ends: a SIGKILLed
    /// supervisor's threads end one by one, so a child forked from one of
    /// its threads gets the signal while it is re-parented to another
    /// thread of the same dying process, and `getppid` still names it for
    /// a moment. Without this wait such a child took its supervisor for
    /// alive and left the game's domain behind.
    pub fn gone_within(&self, wait: Duration) -> bool {
        let until = Instant::now() + wait;
        loop {
            if self.gone() {
                return true;
            }
            if Instant::now() >= until {
                return false;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// Makes the death of the parent (the supervisor) a stop request: the
/// kernel sends SIGTERM, which [`crate::install_stop_signals`] (call it
/// first) turns into the stop flag, so the process leaves at its next wait
/// slice and can clean up. The parent is the pid in
/// [`SUPERVISOR_PID_ENV`] when the supervisor gave one (it started this
/// process without setting a signal), else whoever started it (by hand, a
/// script, or a supervisor that set SIGKILL before `exec`, replaced
/// here). The signal is set before the parent is looked at, so a parent
/// that dies in between is seen by one or the other.
///
/// The kernel sends the signal when the *thread* that started this
/// process ends; the supervisor spawns its children from the thread that
/// plays the game, which lives as long as they do.
pub fn stop_with_parent() -> Parent {
    let told = std::env::var(SUPERVISOR_PID_ENV)
        .ok()
        .and_then(|v| v.parse::<libc::pid_t>().ok());
    // SAFETY: getppid and prctl(PR_SET_PDEATHSIG) have no memory effects.
    let pid = told.unwrap_or_else(|| unsafe { libc::getppid() });
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) };
    let parent = Parent { pid };
    // SAFETY: as above.
    if unsafe { libc::getppid() } != pid {
        // The parent died before the signal was set.
        request_stop();
    }
    parent
}

impl Domain {
    /// Removes the whole domain when its owner is gone and no process of
    /// the game is left (this one's nodes must be dropped already): what a
    /// child process calls after its supervisor died, so the last one out
    /// leaves nothing behind. Every caller drops its node before it takes
    /// the owner lock, so the last one to drop its node sees none alive.
    /// Returns whether it removed the domain.
    pub fn remove_if_abandoned(&self) -> bool {
        let path = self.root().join(LOCK_FILE);
        let Ok(file) = File::options().write(true).open(&path) else {
            tracing::debug!(game = %self.game(), "no owner lock: removed already, or never claimed");
            return false;
        };
        let until = Instant::now() + LOCK_WAIT;
        while !try_lock(&file) {
            if Instant::now() >= until {
                tracing::debug!(game = %self.game(), "the owner lock is held: an owner is alive");
                return false;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        // The lock must be the domain's current one: a sibling may have
        // removed the domain, and a new game with this id claimed it anew,
        // since the file was opened.
        let same = match (file.metadata(), std::fs::metadata(&path)) {
            (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
            _ => false,
        };
        if !same {
            tracing::debug!(game = %self.game(), "the owner lock was replaced: a new game owns the id");
            return false;
        }
        let alive = self.remove_stale_nodes();
        if alive > 0 {
            tracing::debug!(game = %self.game(), alive, "owner gone, others still in: leaving the domain to them");
            return false;
        }
        self.remove_all();
        tracing::info!(game = %self.game(), "supervisor gone: removed the game's domain");
        true
    }

    /// Removes the whole domain when no supervisor ever claimed it (it has
    /// no owner lock) and no process of it is alive: what a child process
    /// started by hand, outside any game, made. Returns whether it did.
    pub fn remove_if_unclaimed(&self) -> bool {
        if !self.root().exists() || self.root().join(LOCK_FILE).exists() {
            return false;
        }
        if self.remove_stale_nodes() > 0 {
            return false;
        }
        self.remove_all();
        tracing::debug!(game = %self.game(), "no supervisor: removed the domain");
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_abandoned_domain_is_removed_and_an_owned_one_is_not() {
        let base = tempfile::tempdir().unwrap();
        let d = Domain::under("orphan-test", base.path()).unwrap();
        let lock = d.claim().unwrap();
        let node = d.node("agent").unwrap();
        drop(node);
        assert!(!d.remove_if_abandoned(), "the owner holds the lock");
        assert!(d.root().exists());
        // The owner dies without cleaning up: its lock is released, its
        // drop never runs.
        // SAFETY: unlocking a descriptor the lock owns.
        unsafe { libc::flock(std::os::fd::AsRawFd::as_raw_fd(&lock._file), libc::LOCK_UN) };
        std::mem::forget(lock);
        let node = d.node("agent").unwrap();
        assert!(!d.remove_if_abandoned(), "a node of the game is alive");
        drop(node);
        assert!(d.remove_if_abandoned());
        assert!(d.leftovers().is_empty(), "{:?}", d.leftovers());
        assert!(!d.remove_if_abandoned(), "nothing left to remove");
    }
}
