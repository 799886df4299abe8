//! Warm spares (`RestartPolicy::warm_spares`, docs/processes.md, "Warm
//! spares"): per seat, an agent process of the seat's command line started
//! ahead with `--resume --spare`. It attaches, builds its agent and opens
//! the seat's ports beside the running process's (the seat services allow
//! two ports a side), then waits for one byte on its standard input. When
//! the seat's process dies or hangs, the restart hands the seat to the
//! spare with that byte instead of starting a process, and it continues
//! from the supervisor's copy of the state as any restarted process does;
//! the next spare starts once the turn's answers are in, off the
//! restart's critical path. A spare that is gone by then is replaced by a
//! fresh start, as without spares.

use super::*;
use std::io::Write;

/// Spares of one seat that may fail to start or die waiting before the
/// seat is left without one (its restarts start processes, as without).
const SPARE_FAILURES: u32 = 3;

impl<L: Link> MultiProcess<L> {
    /// Starts a spare for every seat that has none, where spares are kept:
    /// at the start, and after a turn in which one took its seat over.
    /// The dead predecessors' ports are cleaned up first, so that the new
    /// spare's ports fit beside the running process's.
    pub(super) fn replenish_spares(&mut self) {
        if !(self.restart.warm_spares && L::SPARES) {
            return;
        }
        for i in 0..self.seats.len() {
            let seat = &self.seats[i];
            if seat.spare.is_some() || seat.spare_failures >= SPARE_FAILURES {
                continue;
            }
            // Not `reset_seat`: the restore publisher stays, for a state
            // sent this very tick may not have been read yet (a publisher
            // dropped right after its send can lose the sample).
            self.link.clean_dead_ports();
            match self.spawn_spare(i) {
                Ok(p) => self.seats[i].spare = Some(p),
                Err(e) => {
                    self.seats[i].spare_failures += 1;
                    tracing::warn!(role = seat_role(&self.seats[i]), error = %e, "no warm spare");
                }
            }
        }
        self.show_spares();
    }

    /// `peg ctl status`'s list of spares: the seats' spares now.
    fn show_spares(&self) {
        let spares = self
            .seats
            .iter()
            .filter_map(|s| s.spare.as_ref())
            .map(|p| ProcessInfo {
                role: p.role.clone(),
                pid: p.pid,
                remote: false,
                state: "spare".into(),
            })
            .collect();
        self.status.lock().expect("status lock").spares = spares;
    }

    fn spawn_spare(&self, i: usize) -> Result<Proc, ProcessError> {
        let s = &self.seats[i];
        let role = s.role.name();
        let mut extra = vec!["--game", &self.game, "--role", role];
        extra.extend(s.link_args.iter().map(String::as_str));
        extra.extend(["--resume", "--spare"]);
        Proc::spawn_spare(role, &s.argv, &extra)
    }

    /// Seat `i`'s spare, told to take the seat over; `None` when it has
    /// none or the one it had is gone (reaped and counted).
    pub(super) fn take_spare(&mut self, i: usize) -> Option<Proc> {
        let mut spare = self.seats[i].spare.take()?;
        self.show_spares();
        let told = spare.poll().is_none()
            && spare
                .stdin
                .as_mut()
                .is_some_and(|s| s.write_all(&[1]).and_then(|()| s.flush()).is_ok());
        if told {
            return Some(spare);
        }
        tracing::warn!(role = seat_role(&self.seats[i]), "the warm spare was gone");
        spare.kill();
        self.seats[i].spare_failures += 1;
        None
    }

    /// Ends seat `i`'s spare (its seat's command line changed).
    pub(super) fn drop_spare(&mut self, i: usize) {
        if let Some(mut spare) = self.seats[i].spare.take() {
            spare.kill();
        }
        self.show_spares();
    }

    /// Ends every spare: their input closed, they leave cleanly (nodes and
    /// ports removed); killed after `grace`.
    pub(super) fn stop_spares(&mut self, grace: Duration) {
        let mut spares: Vec<Proc> = self
            .seats
            .iter_mut()
            .filter_map(|s| s.spare.take())
            .collect();
        self.show_spares();
        for s in &mut spares {
            drop(s.stdin.take());
        }
        reap_within(spares.iter_mut().collect(), grace);
    }
}

fn seat_role(s: &Seat) -> &'static str {
    s.role.name()
}
