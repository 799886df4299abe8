//! Restarts at a tick boundary: a dead, hung or replaced agent from its
//! state after its last answer; a dead world with the last commit.

use super::start::AttachFail;
use super::*;

impl<L: Link> MultiProcess<L> {
    /// Restarts the agent of seat `i` from its last committed state
    /// (`docs/processes.md`, "Restarts"): frees what the dead process held
    /// on the link, starts the same command line with `--resume`, waits
    /// for its hello and sends it the state to continue from.
    /// `argv` replaces the command line (`peg ctl replace`). A fault
    /// (crash or hang) beyond the policy's limit is an error instead.
    ///
    /// A restarted process that dies before it attaches is one more crash:
    /// it is restarted again, against the same limit. Only a
    /// replacement that dies so is an error (the caller puts the previous
    /// program back).
    pub(super) fn restart(
        &mut self,
        i: usize,
        why: &str,
        kind: EventKind,
        argv: Option<Vec<String>>,
    ) -> Result<(), String> {
        let (mut why, mut kind, mut argv) = (why.to_string(), kind, argv);
        loop {
            let Some(status) = self.restart_once(i, &why, kind, argv.take())? else {
                return Ok(());
            };
            let (role, cmd) = (self.seats[i].role.name(), self.seats[i].argv.join(" "));
            if kind == EventKind::Replace {
                return Err(format!(
                    "the {role} process `{cmd}` (restarted): exited ({status}) before it attached"
                ));
            }
            // That restart happened (the process started), then failed.
            let tick = self.tick() + 1;
            self.events
                .push(EventRecord::new(tick, role, kind, &cmd, &why));
            self.seats[i].crashes += 1;
            why = format!("exited ({status}) before it attached");
            kind = EventKind::CrashRestart;
        }
    }

    /// One restart of seat `i` ([`MultiProcess::restart`]): `Some(status)`
    /// when the new process exited before its hello.
    pub(super) fn restart_once(
        &mut self,
        i: usize,
        why: &str,
        kind: EventKind,
        argv: Option<Vec<String>>,
    ) -> Result<Option<ExitStatus>, String> {
        let crash = matches!(kind, EventKind::CrashRestart | EventKind::HangRestart);
        let role = self.seats[i].role.name();
        let old = self.seats[i].proc;
        let cmd = self.procs[old].cmd.clone();
        let crashes = self.seats[i].crashes;
        if crash && crashes > self.restart.max_restarts {
            return Err(format!(
                "the {role} process `{cmd}` {why}, its crash number {crashes}; giving up \
                 (the restart policy allows {} restarts, --max-restarts)",
                self.restart.max_restarts
            ));
        }
        self.seats[i].restarts += 1;
        tracing::warn!(
            role,
            why,
            restarts = self.seats[i].restarts,
            "restarting the agent"
        );
        if crash && !self.restart.backoff.is_zero() {
            let factor = 1u32 << crashes.saturating_sub(1).min(16);
            std::thread::sleep(
                self.restart
                    .backoff
                    .saturating_mul(factor)
                    .min(Duration::from_secs(5)),
            );
        }
        // Make sure it is gone and reaped, then free what it held.
        self.procs[old].kill();
        self.link.reset_seat(i);
        self.seats[i].lost = None;
        if let Some(argv) = argv {
            self.seats[i].argv = argv;
        }
        let cmd = self.seats[i].argv.join(" ");
        // A new agent attaches to the world's terrain: a world that died
        // too (not yet seen at a tick boundary) is started first, or the
        // agent would wait for a terrain nobody serves.
        if self.world.is_some()
            && let Some(st) = self.procs[0].poll()
        {
            self.restart_world(&format!("exited ({st})"))?;
        }
        let new = self.spawn_agent(i, true).map_err(|e| e.to_string())?;
        // The new process takes the old one's place.
        self.procs.swap_remove(old);
        self.status
            .lock()
            .expect("status lock")
            .processes
            .swap_remove(old + 1);
        debug_assert_eq!(new, self.procs.len());
        let lost = |what: String| format!("the {role} process `{cmd}` (restarted): {what}");
        let deadline = Instant::now() + self.finish_timeout;
        let m = match self.attach(i, deadline, false) {
            Ok(m) => m,
            Err(AttachFail::Exited(_, st)) => return Ok(Some(st)),
            Err(AttachFail::TimedOut) => {
                return Err(lost(format!(
                    "did not attach within {} ms",
                    self.finish_timeout.as_millis()
                )));
            }
            Err(AttachFail::Stopped) => return Err(lost("interrupted".into())),
            Err(AttachFail::Link(e)) => return Err(lost(e)),
        };
        peg_protocol::shm::check_protocol(m.protocol).map_err(|e| lost(e.to_string()))?;
        let bytes = self.seats[i]
            .state
            .encode(&self.identity, role)
            .map_err(|e| lost(e.to_string()))?;
        self.link
            .send_bytes(i, Bytes::Restore, &bytes)
            .map_err(lost)?;
        self.seats[i].missed_in_row = 0;
        self.set_state(old, "running");
        tracing::info!(role, bytes = bytes.len(), "agent restarted from its state");
        let tick = self.tick() + 1;
        self.events
            .push(EventRecord::new(tick, role, kind, &cmd, why));
        Ok(None)
    }

    /// Restarts the world process after it died: the agents keep
    /// the terrain sample they hold (samples stay readable after their
    /// publisher is gone), the new world publishes the same terrain —
    /// checked against the digest again — and gets the last committed state.
    ///
    /// A restarted world that dies before its terrain is ready is started
    /// again, up to `--max-restarts` times in a row (each one counted and
    /// recorded as a world restart).
    pub(super) fn restart_world(&mut self, why: &str) -> Result<(), String> {
        let mut why = why.to_string();
        let mut in_a_row = 0;
        loop {
            match self.restart_world_once(&why) {
                Ok(()) => return Ok(()),
                Err(ProcessError::Exited { cmd, status, .. }) => {
                    let tick = self.tick() + 1;
                    self.events.push(EventRecord::new(
                        tick,
                        "world",
                        EventKind::WorldRestart,
                        &cmd,
                        &why,
                    ));
                    why = format!("exited ({status}) before its terrain was ready");
                    in_a_row += 1;
                    if in_a_row > self.restart.max_restarts {
                        return Err(format!(
                            "the world process `{cmd}` {why}, {in_a_row} times in a row; \
                             giving up (the restart policy allows {} restarts, --max-restarts)",
                            self.restart.max_restarts
                        ));
                    }
                }
                Err(e) => return Err(format!("the world could not be restarted: {e}")),
            }
        }
    }

    /// One restart of the world ([`MultiProcess::restart_world`]).
    pub(super) fn restart_world_once(&mut self, why: &str) -> Result<(), ProcessError> {
        let Some(w) = &mut self.world else {
            return Ok(());
        };
        w.restarts += 1;
        tracing::warn!(why, restarts = w.restarts, "restarting the world");
        let (argv, args) = (w.argv.clone(), w.args.clone());
        self.procs[0].kill();
        self.link.expect_world()?;
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let new = self.spawn("world", &argv, &args)?;
        self.procs.swap_remove(0);
        self.status
            .lock()
            .expect("status lock")
            .processes
            .swap_remove(1);
        debug_assert_eq!(new, self.procs.len());
        // Only the world is watched: an agent that dies meanwhile is
        // restarted when it is next asked, not taken for the world's fault.
        let timeout = self.finish_timeout;
        self.world_ready(Instant::now() + timeout, timeout, false)?;
        if let Some(st) = self.world.as_ref().and_then(|w| w.last_commit) {
            self.link.commit(st);
        }
        let tick = self.tick() + 1;
        let cmd = argv.join(" ");
        self.events.push(EventRecord::new(
            tick,
            "world",
            EventKind::WorldRestart,
            &cmd,
            why,
        ));
        Ok(())
    }
}
