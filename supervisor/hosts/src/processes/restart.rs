//! Restarts at a tick boundary: a dead, hung or replaced agent from its
//! state after its last answer; a dead world with the last commit.

use super::start::AttachFail;
use super::*;

/// What a restart's event adds to its reason when a warm spare took the
/// seat over (`result.json` `events`, docs/processes.md, "Warm spares").
pub const SPARE_TOOK_OVER: &str = "a warm spare took the seat over";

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
    ) -> Result<Option<Exit>, String> {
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
        let began = Instant::now();
        if crash && let Some(at) = self.procs[old].exited_at {
            self.stats.restart_phases.notice.record(began - at);
        }
        self.procs[old].kill();
        // A warm spare takes the seat over while its command line stays (a
        // replacement runs another): its ports are open beside the dead
        // process's, which are cleaned up at the next tick boundary.
        let spare = match argv.is_none() {
            true => self.take_spare(i),
            false => {
                self.drop_spare(i);
                None
            }
        };
        if spare.is_none() {
            self.link.reset_seat(i);
        }
        let reset = Instant::now();
        self.stats.restart_phases.reset.record(reset - began);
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
        // Its state, encoded before it starts so that the link can get
        // ready to send it while the process starts.
        let bytes = self.seats[i]
            .state
            .encode(&self.identity, role)
            .map_err(|e| format!("the {role} process `{cmd}`: {e}"))?;
        let by_spare = spare.is_some();
        match spare {
            Some(p) => self.seat_spare(old, p),
            None => self.spawn_in_place(i, old)?,
        }
        let spawned = Instant::now();
        self.stats.restart_phases.spawn.record(spawned - reset);
        if !by_spare {
            // The dead process's ports, cleaned up while the new process
            // starts: 4-6 ms of the supervisor's that were on the restart's
            // critical path (docs/performance.md, "Restarts with warm
            // spares"). The new ports fit beside the dead ones meanwhile
            // (each seat's services take two), and the new process's node
            // creation may clean them up first. A spare's predecessor is
            // cleaned up at the next tick boundary instead.
            self.link.clean_dead_ports();
        }
        self.link
            .prepare_restore(i, bytes.len())
            .map_err(|e| format!("the {role} process `{cmd}` (restarted): {e}"))?;
        let lost = |what: String| format!("the {role} process `{cmd}` (restarted): {what}");
        let deadline = Instant::now() + self.finish_timeout;
        let m = match self.attach(i, deadline, false) {
            Ok(m) => m,
            Err(AttachFail::Exited(_, st)) => return Ok(Some(st)),
            Err(AttachFail::TimedOut) if self.seats[i].remote => {
                return Err(lost(format!(
                    "no process took the remote seat again within {} ms",
                    self.seat_wait.as_millis()
                )));
            }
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
        let phases = &mut self.stats.restart_phases;
        phases.hello.record(spawned.elapsed());
        phases
            .agent_attach
            .record(Duration::from_nanos(m.decision_ns));
        self.link
            .send_bytes(i, Bytes::Restore, &bytes)
            .map_err(lost)?;
        self.seats[i].missed_in_row = 0;
        self.seats[i].restored_at = Some(Instant::now());
        self.set_state(old, "running");
        tracing::info!(
            role,
            bytes = bytes.len(),
            by_spare,
            "agent restarted from its state"
        );
        let tick = self.tick() + 1;
        let why = match by_spare {
            true => format!("{why}; {SPARE_TOOK_OVER}"),
            false => why.to_string(),
        };
        self.events
            .push(EventRecord::new(tick, role, kind, &cmd, &why));
        Ok(None)
    }

    /// Starts seat `i`'s agent afresh (`--resume`) in the place of its
    /// process `old` in `procs`.
    fn spawn_in_place(&mut self, i: usize, old: usize) -> Result<(), String> {
        let new = self.spawn_agent(i, true).map_err(|e| e.to_string())?;
        // The new process takes the old one's place.
        self.procs.swap_remove(old);
        self.status
            .lock()
            .expect("status lock")
            .processes
            .swap_remove(old + 1);
        debug_assert_eq!(new, self.procs.len());
        Ok(())
    }

    /// Seat `i`'s warm spare `spare` takes the place of its process `old`.
    fn seat_spare(&mut self, old: usize, spare: Proc) {
        let info = ProcessInfo {
            role: spare.role.clone(),
            pid: spare.pid,
            state: "starting".into(),
            remote: false,
        };
        self.procs[old] = spare;
        self.status.lock().expect("status lock").processes[old + 1] = info;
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
