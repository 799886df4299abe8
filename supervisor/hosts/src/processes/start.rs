//! Starting a multi-process game (open the link, start the world and check
//! its terrain, attach each agent) and stopping it.

use super::*;
use peg_agent::AgentConfig;
use peg_learner::values;
use peg_world::scenario::GameAgent;

impl MultiProcess<ShmLink> {
    /// Starts the world and the scenario's agents over iceoryx2 and waits
    /// until all are attached (see the module doc). `terrain` is the
    /// supervisor's own build of the scenario's terrain, for the digest
    /// check.
    pub fn start(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
    ) -> Result<MultiProcess, ProcessError> {
        MultiProcess::start_with(scenario, terrain, launch, &[])
    }
}

impl MultiProcess<UdsLink> {
    /// The socket folder of this game.
    pub fn socket_dir(&self) -> &Path {
        self.link.socket_dir()
    }
}

impl<L: Link> MultiProcess<L> {
    pub(super) fn spawn(
        &mut self,
        role: &str,
        argv: &[String],
        extra: &[&str],
    ) -> Result<usize, ProcessError> {
        let proc = Proc::spawn(role, argv, extra)?;
        Ok(self.add_proc(proc))
    }

    /// Adds `proc` to the game's processes (and to `peg ctl status`);
    /// returns its index in `procs`.
    fn add_proc(&mut self, proc: Proc) -> usize {
        let info = ProcessInfo {
            role: proc.role.clone(),
            pid: proc.pid,
            state: "starting".into(),
            remote: proc.is_remote(),
        };
        self.procs.push(proc);
        self.status
            .lock()
            .expect("status lock")
            .processes
            .push(info);
        self.procs.len() - 1
    }

    /// Starts seat `i`'s agent (`--resume`: a restart) and returns its
    /// index in `procs`. A remote seat's process is not started here: the
    /// seat waits for one to join ([`Self::attach`]).
    pub(super) fn spawn_agent(&mut self, i: usize, resume: bool) -> Result<usize, ProcessError> {
        let s = &self.seats[i];
        let (role, argv) = (s.role.name(), s.argv.clone());
        if s.remote {
            let cmd = remote_agent_command(&self.game, s.role, &s.link_args);
            let left = self.link.remote_seat(i)?;
            tracing::info!(
                role,
                wait_ms = self.seat_wait.as_millis() as u64,
                "waiting for a process on another host to take the seat: {cmd}"
            );
            return Ok(self.add_proc(Proc::remote(role, cmd, left)));
        }
        let mut extra = vec!["--game", &self.game, "--role", role];
        extra.extend(s.link_args.iter().map(String::as_str));
        if resume {
            extra.push("--resume");
        }
        let extra: Vec<String> = extra.into_iter().map(String::from).collect();
        let extra: Vec<&str> = extra.iter().map(String::as_str).collect();
        self.spawn(role, &argv, &extra)
    }

    /// Connects seat `i`'s new process and waits for its hello (one
    /// [`MoveMsg`] of kind HELLO; with `strict`, any other message first is
    /// taken for it, so that its protocol check names the version). Fails
    /// when its process (or, at the start, any other: `watch_all`) exits
    /// first, the deadline passes, or a stop signal comes: the process that
    /// exited is named by its index in `procs`.
    pub(super) fn attach(
        &mut self,
        i: usize,
        deadline: Instant,
        watch_all: bool,
    ) -> Result<MoveMsg, AttachFail> {
        let own = self.seats[i].proc;
        let deadline = self.seat_deadline(i, deadline);
        let mut dead = None;
        let procs = &mut self.procs;
        let mut give_up = || exited_first(procs, own, watch_all, &mut dead);
        let waited = self
            .link
            .connect(i, deadline, &mut give_up)
            .map_err(AttachFail::Link)?;
        if waited != Waited::Ready {
            return Err(AttachFail::from_wait(waited, dead));
        }
        if let Some(pid) = self.link.holder_pid(i) {
            self.procs[own].pid = pid;
            if let Some(p) = self
                .status
                .lock()
                .expect("status lock")
                .processes
                .get_mut(own + 1)
            {
                p.pid = pid;
            }
        }
        self.await_hello(i, deadline, watch_all)
    }

    /// The attach deadline of seat `i`: `deadline`, or for a remote seat
    /// the seat wait from now (its process is started by hand or by
    /// another host's process manager).
    pub(super) fn seat_deadline(&self, i: usize, deadline: Instant) -> Instant {
        match self.seats[i].remote {
            true => Instant::now() + self.seat_wait,
            false => deadline,
        }
    }

    /// Waits for seat `i`'s hello on its connected link (see
    /// [`Self::attach`]; without `watch_all` anything else it sends first
    /// is passed over: a next game's hello may follow a late answer).
    pub(super) fn await_hello(
        &mut self,
        i: usize,
        deadline: Instant,
        watch_all: bool,
    ) -> Result<MoveMsg, AttachFail> {
        let own = self.seats[i].proc;
        let mut dead = None;
        let procs = &mut self.procs;
        let give_up = || exited_first(procs, own, watch_all, &mut dead);
        let mut hello = None;
        let mut bad = None;
        let ready = |link: &mut L| {
            loop {
                match link.receive(i) {
                    Ok(Some(Inbound::Move(m))) if m.kind == move_kind::HELLO => hello = Some(m),
                    Ok(Some(other)) => bad = Some(format!("expected a hello, got {other:?}")),
                    Ok(None) => break,
                    Err(e) => {
                        bad = Some(e);
                        break;
                    }
                }
            }
            hello.is_some() || (watch_all && bad.is_some())
        };
        let waited = wait_until(
            &mut self.link,
            &[i],
            deadline,
            Duration::ZERO,
            peg_ipc::WAIT_SLICE,
            ready,
            give_up,
        )
        .map_err(AttachFail::Link)?;
        match (waited, hello, bad) {
            (Waited::Ready, Some(m), _) => Ok(m),
            (Waited::Ready, None, Some(why)) => Err(AttachFail::Link(why)),
            (waited, _, _) => Err(AttachFail::from_wait(waited, dead)),
        }
    }
}

/// Whether process `own` (with `watch_all`, any of `procs`) has exited;
/// the first found goes into `dead` with its status.
fn exited_first(
    procs: &mut [Proc],
    own: usize,
    watch_all: bool,
    dead: &mut Option<(usize, Exit)>,
) -> bool {
    for (p, proc) in procs.iter_mut().enumerate() {
        if (watch_all || p == own)
            && let Some(st) = proc.poll()
        {
            *dead = Some((p, st));
            return true;
        }
    }
    false
}

/// Why an attach failed.
pub(super) enum AttachFail {
    TimedOut,
    /// Process `procs[.0]` exited first.
    Exited(usize, Exit),
    Stopped,
    Link(String),
}

impl AttachFail {
    fn from_wait(w: Waited, dead: Option<(usize, Exit)>) -> AttachFail {
        match (w, dead) {
            (_, Some((p, st))) => AttachFail::Exited(p, st),
            (Waited::TimedOut, None) => AttachFail::TimedOut,
            _ => AttachFail::Stopped,
        }
    }
}

impl<L: Link> MultiProcess<L> {
    /// Starts the scenario's processes over the link `L` and waits until
    /// all are attached (see the module doc). `terrain` is the
    /// supervisor's own build of the scenario's terrain. Each role in
    /// `learners` (learning modes) starts from those values, the others
    /// from new ones.
    pub fn start_with(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
        learners: &[(AgentRole, Learner)],
    ) -> Result<MultiProcess<L>, ProcessError> {
        let mut lap = Instant::now();
        // The time since the last phase ended.
        let mut phase = move || {
            let now = Instant::now();
            std::mem::replace(&mut lap, now).elapsed()
        };
        let ours = terrain.view().digest();
        let (mut host, agents) = MultiProcess::open(scenario, terrain, launch, &ours)?;
        let mut phases = StartPhases {
            open: phase(),
            ..StartPhases::default()
        };
        // The world, and right after it the agents, which attach while
        // the world publishes.
        if L::WORLD {
            host.start_world(launch, &ours)?;
            phases.spawn_world = phase();
        }
        let attach_deadline = Instant::now() + launch.attach_timeout;
        host.start_agents(scenario, launch, &agents, learners)?;
        phases.spawn_agents = phase();
        if L::WORLD {
            host.world_ready(attach_deadline, launch.attach_timeout, true)?;
        }
        phases.world_ready = phase();
        for i in 0..host.seats.len() {
            host.attach_first(i, attach_deadline, launch.attach_timeout)?;
        }
        host.set_state_supervisor("running");
        phases.attach = phase();
        host.stats.phases = phases;
        host.stats.world_ready = phases.total() - phases.attach;
        host.stats.started = phases.total();
        tracing::debug!(
            transport = L::NAME,
            world_ms = host.stats.world_ready.as_secs_f64() * 1e3,
            all_ms = host.stats.started.as_secs_f64() * 1e3,
            "processes started"
        );
        // After the start-up measured: the spares start while the game runs.
        host.replenish_spares();
        Ok(host)
    }

    /// The start's first phase: claims the domain (opens the link), reads
    /// the scenario's agents and starts the control socket; a host with no
    /// process yet. `ours`: the digest of the supervisor's own terrain.
    fn open(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
        ours: &str,
    ) -> Result<(MultiProcess<L>, Vec<GameAgent>), ProcessError> {
        let link = L::open(launch, &portable(scenario).to_toml(), terrain)?;
        let agents = game_agents(scenario)?;
        let status = Arc::new(Mutex::new(Status {
            game: launch.game.clone(),
            transport: L::NAME,
            tick: 0,
            processes: vec![ProcessInfo {
                role: "supervisor".into(),
                pid: std::process::id(),
                state: "starting".into(),
                remote: false,
            }],
            spares: Vec::new(),
        }));
        let requests = Arc::new(Mutex::new(Vec::new()));
        let ctl = CtlServer::start(&link.ctl_socket(), status.clone(), requests.clone())?;
        let host = MultiProcess {
            seats: Vec::new(),
            procs: Vec::new(),
            status,
            ctl: Some(ctl),
            seq: 0,
            deadline: launch.deadline,
            spin: launch.spin,
            stats: TurnStats::default(),
            identity: if scenario.mode.learns() {
                learning::identity(scenario, ours)
            } else {
                String::new()
            },
            finish_timeout: launch.attach_timeout,
            seat_wait: launch.remote.wait,
            restart: launch.restart,
            requests,
            events: Vec::new(),
            world: None,
            game: launch.game.clone(),
            games: 0,
            terrain_digest: ours.to_string(),
            link,
        };
        Ok((host, agents))
    }

    /// The start's second phase (links with a world process): starts the
    /// world; its terrain is waited for and checked against `ours` later
    /// ([`Self::world_ready`]), while the agents attach.
    fn start_world(&mut self, launch: &Launch, ours: &str) -> Result<(), ProcessError> {
        self.link.expect_world()?;
        let args = self.link.world_args();
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        self.spawn("world", &launch.commands.world, &argv)?;
        self.world = Some(World {
            argv: launch.commands.world.clone(),
            args,
            digest: ours.to_string(),
            last_commit: None,
            restarts: 0,
        });
        Ok(())
    }

    /// The start's third phase: opens each agent's seat on the link, with
    /// its start values (learning modes), and starts its process; they are
    /// attached later ([`Self::attach_first`]).
    fn start_agents(
        &mut self,
        scenario: &Scenario,
        launch: &Launch,
        agents: &[GameAgent],
        learners: &[(AgentRole, Learner)],
    ) -> Result<(), ProcessError> {
        for a in agents {
            let role = a.role.name();
            let start = start_values(scenario, a.role, learners, &self.identity)?;
            let link_args = self.link.open_seat(role, start.is_some())?;
            let (learn, start_learner) = LearnSeat::split(start);
            self.seats.push(Seat {
                role: a.role,
                proc: usize::MAX,
                timing: Timing::default(),
                answer: None,
                learn,
                argv: launch.commands.agent(a.role).to_vec(),
                link_args,
                state: AgentState::initial(start_learner),
                sent: std::collections::VecDeque::with_capacity(SENT_KEPT),
                refused: None,
                lost: None,
                late: Vec::new(),
                missed_in_row: 0,
                restarts: 0,
                crashes: 0,
                restored_at: None,
                spare: None,
                spare_failures: 0,
                remote: launch.remote.roles.contains(&a.role),
            });
            let i = self.seats.len() - 1;
            self.seats[i].proc = self.spawn_agent(i, false)?;
        }
        Ok(())
    }

    /// Turn, overhead and attach times so far.
    pub fn stats(&self) -> &TurnStats {
        &self.stats
    }

    /// The decision times `role`'s process reported so far (for the benchmark).
    pub fn timing(&self, role: AgentRole) -> Option<&Timing> {
        self.seats
            .iter()
            .find(|s| s.role == role)
            .map(|s| &s.timing)
    }

    /// Stops every process: a stop message first, SIGKILL after `grace`;
    /// every child is reaped.
    pub fn shutdown(&mut self, grace: Duration) {
        if self.ctl.is_none() {
            return;
        }
        self.stop_spares(grace);
        for i in 0..self.seats.len() {
            if self.seats[i].lost.is_none() {
                let _ = self.link.send(i, &wire::stop_msg());
            }
        }
        self.link.stop_world();
        // A child still attaching listens to no stop message: SIGTERM
        // stops it at its next wait slice.
        let starting: Vec<bool> = {
            let st = self.status.lock().expect("status lock");
            (0..self.procs.len())
                .map(|i| {
                    st.processes
                        .get(i + 1)
                        .is_some_and(|p| p.state == "starting")
                })
                .collect()
        };
        for (p, starting) in self.procs.iter_mut().zip(starting) {
            if starting {
                p.terminate();
            }
        }
        reap_within(self.procs.iter_mut().collect(), grace);
        let statuses: Vec<String> = self
            .procs
            .iter()
            .map(|p| {
                p.exited
                    .map_or("killed".into(), |s| format!("exited ({s})"))
            })
            .collect();
        for (i, s) in statuses.iter().enumerate() {
            self.set_state(i, s);
        }
        if let Some(c) = self.ctl.take() {
            c.stop();
        }
    }
}

impl<L: Link> MultiProcess<L> {
    /// At the start: attaches seat `i`'s first process, checks its hello
    /// and sends it its start values (learning modes).
    fn attach_first(
        &mut self,
        i: usize,
        deadline: Instant,
        timeout: Duration,
    ) -> Result<(), ProcessError> {
        let proc = self.seats[i].proc;
        let m = match self.attach(i, deadline, true) {
            Ok(m) => m,
            Err(AttachFail::TimedOut) => {
                let waited = match self.seats[i].remote {
                    true => self.seat_wait,
                    false => timeout,
                };
                return Err(self.procs[proc].attach_timeout(waited));
            }
            Err(AttachFail::Exited(p, st)) => return Err(self.procs[p].exited_early(st)),
            Err(AttachFail::Stopped) => return Err(ProcessError::Interrupted),
            Err(AttachFail::Link(why)) => {
                // A closed socket is normally a process that exited.
                let until = Instant::now() + Duration::from_millis(200);
                while self.procs[proc].poll().is_none() && Instant::now() < until {
                    std::thread::sleep(Duration::from_millis(1));
                }
                let p = &self.procs[proc];
                if let Some(st) = p.exited {
                    return Err(p.exited_early(st));
                }
                return Err(ProcessError::Io {
                    path: self.link.ctl_socket().with_file_name(""),
                    source: std::io::Error::other(format!(
                        "the {} process `{}`: {why}",
                        p.role, p.cmd
                    )),
                });
            }
        };
        self.procs[proc].check_hello(&m)?;
        self.stats
            .attach
            .push((self.seats[i].role, Duration::from_nanos(m.decision_ns)));
        if let Some(l) = &self.seats[i].learn {
            // Its start values, before its first observation.
            let start = l.start.clone();
            self.link
                .send_bytes(i, Bytes::Values, &start)
                .map_err(|e| ProcessError::Io {
                    path: self.link.ctl_socket().with_file_name(""),
                    source: std::io::Error::other(format!("start values: {e}")),
                })?;
        }
        self.set_state(proc, "running");
        Ok(())
    }

    /// Waits for the world's terrain (the world is process 0) and checks
    /// its digest against the supervisor's own; `watch_all`: any process
    /// that exits first fails the wait, else only the world.
    pub(super) fn world_ready(
        &mut self,
        deadline: Instant,
        timeout: Duration,
        watch_all: bool,
    ) -> Result<(), ProcessError> {
        let mut digest = None;
        let mut failed = None;
        let mut dead = None;
        let procs = &mut self.procs;
        let waited = wait_until(
            &mut self.link,
            &[],
            deadline,
            Duration::ZERO,
            peg_ipc::WAIT_SLICE,
            |link: &mut L| match link.world_digest() {
                Ok(Some(d)) => {
                    digest = Some(d);
                    true
                }
                Ok(None) => false,
                Err(e) => {
                    failed = Some(e);
                    true
                }
            },
            || {
                let n = if watch_all { procs.len() } else { 1 };
                for (p, proc) in procs.iter_mut().enumerate().take(n) {
                    if let Some(st) = proc.poll() {
                        dead = Some((p, st));
                        return true;
                    }
                }
                false
            },
        )
        .map_err(|e| ProcessError::Ipc(IpcError::iox("event wait", e)))?;
        if let Some(e) = failed {
            return Err(e);
        }
        match (waited, digest, dead) {
            (Waited::Ready, Some(theirs), _) => {
                let ours = self
                    .world
                    .as_ref()
                    .map(|w| w.digest.clone())
                    .unwrap_or_default();
                if theirs != ours {
                    return Err(ProcessError::TerrainMismatch {
                        world: theirs,
                        ours,
                    });
                }
                self.set_state(0, "running");
                Ok(())
            }
            (_, _, Some((p, st))) => Err(self.procs[p].exited_early(st)),
            (Waited::TimedOut, _, _) => Err(self.procs[0].attach_timeout(timeout)),
            _ => Err(ProcessError::Interrupted),
        }
    }
}

impl LearnSeat {
    /// A learning seat from [`start_values`], and the learner its agent
    /// starts from (both `None` for an agent that does not learn).
    pub(super) fn split(
        start: Option<(Rates, Learner, Vec<u8>)>,
    ) -> (Option<LearnSeat>, Option<Learner>) {
        match start {
            Some((rates, learner, start)) => (
                Some(LearnSeat {
                    rates,
                    coding: learner.coding(),
                    start,
                    received: None,
                    done: None,
                }),
                Some(learner),
            ),
            None => (None, None),
        }
    }
}

/// The scenario's agents, in the order the hosts seat them.
pub(crate) fn game_agents(scenario: &Scenario) -> Result<Vec<GameAgent>, GameError> {
    scenario
        .game_agents()
        .map_err(|(field, message)| GameError::Scenario {
            label: "scenario".into(),
            field,
            message,
        })
}

/// A problem with the scenario's name field (its learning identity).
pub(crate) fn scenario_err(message: String) -> GameError {
    GameError::Scenario {
        label: "scenario".into(),
        field: "name".into(),
        message,
    }
}

/// A game error of `role`'s agent.
pub(crate) fn agent_err(role: AgentRole, message: String) -> GameError {
    GameError::Agent {
        role: role.name().to_string(),
        message,
    }
}

/// A learning agent's start, or `None` for an agent that does not learn:
/// its rates, the learner the in-process agent would start from (the one
/// in `learners`, else new values from its own stream) and that learner's
/// value file bytes under `identity`.
pub(crate) fn start_values(
    scenario: &Scenario,
    role: AgentRole,
    learners: &[(AgentRole, Learner)],
    identity: &str,
) -> Result<Option<(Rates, Learner, Vec<u8>)>, GameError> {
    let Some((rates, cfg)) =
        AgentConfig::from_scenario(scenario, role).and_then(|cfg| Some((cfg.learning?, cfg)))
    else {
        return Ok(None);
    };
    let name = role.name();
    let learner = learners
        .iter()
        .find(|(r, _)| *r == role)
        .map(|(_, l)| l.clone())
        .or_else(|| cfg.new_learner())
        .ok_or_else(|| scenario_err(format!("the {name} has no learner")))?;
    let start =
        values::encode(&learner, identity, name).map_err(|e| scenario_err(e.to_string()))?;
    Ok(Some((rates, learner, start)))
}
