//! Restarts at a tick boundary: a dead, hung or replaced agent from its
//! state after its last answer; a dead world with the last commit.

use super::start::{same_terrain, world_terrain};
use super::*;

impl MultiProcess {
    /// Restarts the agent of seat `i` from its last committed state
    /// (`docs/processes.md`, "Restarts"): cleans up the dead process's
    /// iceoryx2 resources, starts the same command line with `--resume`,
    /// waits for its hello and sends it the state on `restore/<role>`.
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
            let tick = self.status.lock().expect("status lock").tick + 1;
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
        // Make sure it is gone and reaped, then free its ports.
        self.procs[old].kill();
        if let Some(node) = &self.node {
            let c = node.try_cleanup_dead_nodes();
            tracing::debug!(
                role,
                cleanups = c.cleanups,
                failed = c.failed_cleanups,
                "dead nodes"
            );
        }
        self.seats[i].restore = None;
        let game = self.domain.game().to_string();
        if let Some(argv) = argv {
            self.seats[i].argv = argv;
        }
        let argv = self.seats[i].argv.clone();
        let cmd = argv.join(" ");
        let new = self
            .spawn(role, &argv, &["--game", &game, "--role", role, "--resume"])
            .map_err(|e| e.to_string())?;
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
        let mut hello = None;
        {
            let moves = &self.seats[i].moves;
            let p = &mut self.procs[old];
            let got = wait_for(
                &self.wake,
                deadline,
                Duration::ZERO,
                || {
                    while let Ok(Some(m)) = moves.receive() {
                        if m.kind == move_kind::HELLO {
                            hello = Some(*m);
                        }
                    }
                    hello.is_some()
                },
                || p.poll().is_some(),
            )
            .map_err(|e| lost(e.to_string()))?;
            match got {
                Waited::Ready => {}
                Waited::TimedOut => {
                    return Err(lost(format!(
                        "did not attach within {} ms",
                        self.finish_timeout.as_millis()
                    )));
                }
                Waited::Stopped => {
                    return match p.poll() {
                        Some(st) => Ok(Some(st)),
                        None => Err(lost("interrupted".into())),
                    };
                }
            }
        }
        let m = hello.expect("ready means a hello");
        shm::check_protocol(m.protocol).map_err(|e| lost(e.to_string()))?;
        let s = &mut self.seats[i];
        let bytes = s
            .state
            .encode(&self.identity, role)
            .map_err(|e| lost(e.to_string()))?;
        let node = self.node.as_ref().expect("a running game has its node");
        let publisher = services::values(node, &self.domain, &shm::restore_service(role))
            .map_err(|e| lost(e.to_string()))?
            .publisher_builder()
            .initial_max_slice_len(bytes.len())
            .max_loaned_samples(1)
            .create()
            .map_err(|e| lost(format!("restore publisher: {e:?}")))?;
        publisher
            .loan_slice_uninit(bytes.len())
            .map_err(|e| lost(format!("restore loan: {e:?}")))?
            .write_from_slice(&bytes)
            .send()
            .map_err(|e| lost(format!("restore send: {e:?}")))?;
        s.restore = Some(publisher);
        s.missed_in_row = 0;
        let _ = s.obs_ready.notify();
        self.set_state(old, "running");
        tracing::info!(role, bytes = bytes.len(), "agent restarted from its state");
        let tick = self.status.lock().expect("status lock").tick + 1;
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
                    let tick = self.status.lock().expect("status lock").tick + 1;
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
        self.world_restarts += 1;
        tracing::warn!(why, restarts = self.world_restarts, "restarting the world");
        self.procs[0].kill();
        let node = self.node.as_ref().expect("a running game has its node");
        node.try_cleanup_dead_nodes();
        let terrain_sub = services::terrain(node, &self.domain)?
            .subscriber_builder()
            .create()
            .map_err(|e| iox("terrain subscriber")(&e))?;
        let argv = self.world_argv.clone();
        let args: Vec<String> = self.world_args.clone();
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
        let header = world_terrain(
            &self.wake,
            &mut self.procs[..1],
            Instant::now() + self.finish_timeout,
            self.finish_timeout,
            &terrain_sub,
        )?;
        same_terrain(header.digest_str(), &self.digest)?;
        if let Some(st) = self.last_commit {
            self.send_commit(st);
        }
        self.set_state(0, "running");
        let tick = self.status.lock().expect("status lock").tick + 1;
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
