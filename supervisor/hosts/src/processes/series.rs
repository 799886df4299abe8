//! Processes that stay (`docs/processes.md`, "Processes that stay"): the
//! world and the agents of one game serve the next. A next game is a reset
//! on the same processes, links and ports: its scenario goes to the game
//! folder, the terrain to the world (or over the sockets) only when its
//! digest changed, a NEXT message to each agent, which builds its agent
//! again and says hello; learning agents then get their start values as
//! at a first start. Nothing of one game reaches the next: each seat's
//! state copy, timings, counters and requests start afresh, and every
//! game gives the trajectory it gives on new processes
//! (`tests/tests/series.rs`).
//!
//! [`ProcessSet`] plays games one after the other on one set of
//! processes, starting a new set where a game does not fit the last one
//! (other agents, learning where it did not) or the last set failed.

use super::*;
use peg_game::game::{GameOptions, GameReport, play_on, referee_for};
use start::{AttachFail, game_agents, start_values};

impl<L: Link> MultiProcess<L> {
    /// Whether `scenario`'s game can be played on these processes: the
    /// same agents in the same seats, each learning as before, none lost.
    pub fn fits(&self, scenario: &Scenario) -> bool {
        let Ok(agents) = game_agents(scenario) else {
            return false;
        };
        agents.len() == self.seats.len()
            && agents.iter().zip(&self.seats).all(|(a, s)| {
                a.role == s.role
                    && peg_agent::AgentConfig::from_scenario(scenario, a.role)
                        .is_some_and(|c| c.learning.is_some() == s.learn.is_some())
                    && s.lost.is_none()
            })
    }

    /// Starts the next game, of `scenario` on `terrain`, on these
    /// processes (see the module doc); `learners` as for
    /// [`MultiProcess::start_with`]. An error leaves the host unusable:
    /// drop it and start anew.
    pub fn next_game(
        &mut self,
        scenario: &Scenario,
        terrain: &Terrain,
        learners: &[(AgentRole, Learner)],
    ) -> Result<(), ProcessError> {
        let started = Instant::now();
        if !self.fits(scenario) {
            return Err(GameError::Scenario {
                label: "scenario".into(),
                field: "agents".into(),
                message: "does not fit the processes of the last game".into(),
            }
            .into());
        }
        for i in 0..self.seats.len() {
            if let Some(why) = self.dead(i) {
                return Err(agent_err(self.seats[i].role, why).into());
            }
        }
        let ours = terrain.view().digest();
        let changed = ours != self.terrain_digest;
        self.games += 1;
        self.identity = if scenario.mode.learns() {
            learning::identity(scenario, &ours)
        } else {
            String::new()
        };
        self.reset_host(&ours);
        let text = portable(scenario).to_toml();
        self.seq += 1;
        let next = wire::next_msg(self.games, changed, self.seq);
        // With a world, the agents get the NEXT first and rebuild while the
        // world loads the terrain (they wait for its new sample); without,
        // the terrain frames follow the NEXT, so they are made first.
        if L::WORLD {
            self.link.announce_next(&text)?;
            self.send_next_all(&next, scenario, learners)?;
        }
        self.link.next_game(&text, terrain, changed)?;
        let deadline = Instant::now() + self.finish_timeout;
        if L::WORLD && changed {
            self.world_ready(deadline, self.finish_timeout, false)?;
        }
        self.terrain_digest = ours;
        let open = started.elapsed();
        if !L::WORLD {
            self.send_next_all(&next, scenario, learners)?;
        }
        for i in 0..self.seats.len() {
            self.attach_next(i, deadline)?;
        }
        self.stats.phases = StartPhases {
            open,
            attach: started.elapsed() - open,
            ..StartPhases::default()
        };
        self.stats.world_ready = open;
        self.stats.started = started.elapsed();
        self.set_state_supervisor("running");
        tracing::debug!(
            game = self.games,
            terrain_changed = changed,
            open_ms = open.as_secs_f64() * 1e3,
            ms = self.stats.started.as_secs_f64() * 1e3,
            "next game"
        );
        Ok(())
    }

    /// Every seat reset for the next game and sent its NEXT `next`.
    fn send_next_all(
        &mut self,
        next: &peg_protocol::shm::ObsMsg,
        scenario: &Scenario,
        learners: &[(AgentRole, Learner)],
    ) -> Result<(), ProcessError> {
        for i in 0..self.seats.len() {
            self.reset_seat(i, scenario, learners)?;
            if let Err(why) = self.link.send_next(i, next) {
                return Err(
                    agent_err(self.seats[i].role, format!("next game not sent: {why}")).into(),
                );
            }
        }
        Ok(())
    }

    /// What the host keeps of a game, set for the next one (whose
    /// terrain's digest is `digest`).
    fn reset_host(&mut self, digest: &str) {
        self.stats = TurnStats::default();
        self.events.clear();
        self.status.lock().expect("status lock").tick = 0;
        if let Some(w) = &mut self.world {
            w.last_commit = None;
            w.restarts = 0;
            w.digest = digest.to_string();
            if let Some(k) = w.args.iter().position(|a| a == "--digest") {
                w.args[k + 1] = digest.to_string();
            }
        }
    }

    /// Seat `i` as at a first start: new state copy and numbers, and the
    /// start values of a learning agent.
    fn reset_seat(
        &mut self,
        i: usize,
        scenario: &Scenario,
        learners: &[(AgentRole, Learner)],
    ) -> Result<(), ProcessError> {
        let role = self.seats[i].role;
        let start = start_values(scenario, role, learners, &self.identity)?;
        let s = &mut self.seats[i];
        let (learn, start_learner) = LearnSeat::split(start);
        s.learn = learn;
        s.state = AgentState::initial(start_learner);
        s.timing = Timing::default();
        s.answer = None;
        s.refused = None;
        s.sent.clear();
        s.late.clear();
        s.missed_in_row = 0;
        s.restarts = 0;
        s.crashes = 0;
        Ok(())
    }

    /// Seat `i`'s hello to the next game, and its start values.
    fn attach_next(&mut self, i: usize, deadline: Instant) -> Result<(), ProcessError> {
        let role = self.seats[i].role;
        let proc = self.seats[i].proc;
        let m = match self.await_hello(i, deadline, false) {
            Ok(m) => m,
            Err(AttachFail::TimedOut) => {
                return Err(self.procs[proc].attach_timeout(self.finish_timeout));
            }
            Err(AttachFail::Exited(p, st)) => return Err(self.procs[p].exited_early(st)),
            Err(AttachFail::Stopped) => return Err(ProcessError::Interrupted),
            Err(AttachFail::Link(why)) => return Err(agent_err(role, why).into()),
        };
        self.procs[proc].check_hello(&m)?;
        self.stats
            .attach
            .push((role, Duration::from_nanos(m.decision_ns)));
        if let Some(l) = &self.seats[i].learn {
            let start = l.start.clone();
            self.link
                .send_bytes(i, Bytes::Values, &start)
                .map_err(|e| agent_err(role, format!("start values: {e}")))?;
        }
        Ok(())
    }

    /// The game id these processes run under (their iceoryx2 domain).
    pub fn game_id(&self) -> &str {
        &self.game
    }

    /// The processes running now, as `peg ctl status` lists them (the
    /// supervisor first).
    pub fn running(&self) -> Vec<ProcessInfo> {
        let st = self.status.lock().expect("status lock");
        st.processes
            .iter()
            .filter(|p| p.state == "running")
            .cloned()
            .collect()
    }
}

/// Games one after the other on one set of processes over the link `L`
/// (see the module doc).
pub struct ProcessSet<L: Link = ShmLink> {
    launch: Launch,
    host: Option<MultiProcess<L>>,
    /// Process sets started so far (1 while every game fitted).
    pub sets: u32,
}

impl<L: Link> ProcessSet<L> {
    /// No processes yet: the first game starts them, under `launch.game`.
    pub fn new(mut launch: Launch) -> ProcessSet<L> {
        // A spare waits for one game's seat; it does not follow a set's
        // next games (docs/processes.md, "Warm spares").
        launch.restart.warm_spares = false;
        ProcessSet {
            launch,
            host: None,
            sets: 0,
        }
    }

    /// Plays one game: on the last game's processes when it fits them,
    /// else on a new set. Returns the report and the turn times (their
    /// start-up is the next game's reset on kept processes).
    pub fn play(
        &mut self,
        scenario: &Scenario,
        terrain: &Terrain,
        label: &str,
        opts: &GameOptions,
    ) -> Result<(GameReport, TurnStats), ProcessError> {
        let view = terrain.view();
        let referee = referee_for(scenario, view, label)?;
        let kept = match self.host.take() {
            Some(mut h) if h.fits(scenario) => match h.next_game(scenario, terrain, &opts.learners)
            {
                Ok(()) => Some(h),
                Err(ProcessError::Interrupted) => return Err(ProcessError::Interrupted),
                Err(e) => {
                    tracing::warn!(error = %e, "the kept processes failed to start the next game: starting new ones");
                    None
                }
            },
            _ => None,
        };
        let host = match kept {
            Some(h) => self.host.insert(h),
            None => {
                self.sets += 1;
                let launch = Launch {
                    game: format!("{}-{}", self.launch.game, self.sets),
                    ..self.launch.clone()
                };
                let h = MultiProcess::<L>::start_with(scenario, terrain, &launch, &opts.learners)?;
                self.host.insert(h)
            }
        };
        let t = Instant::now();
        let report = play_on(scenario, view, opts, referee, host, &mut ());
        let mut stats = host.stats().clone();
        stats.played = t.elapsed();
        match report {
            Ok(r) => Ok((r, stats)),
            Err(e) => {
                // A failed game's processes are not kept.
                self.host = None;
                if peg_ipc::stop_requested() {
                    return Err(ProcessError::Interrupted);
                }
                Err(e.into())
            }
        }
    }

    /// The processes of the last game, while kept.
    pub fn host(&self) -> Option<&MultiProcess<L>> {
        self.host.as_ref()
    }

    /// Stops the processes (as dropping the set does).
    pub fn shutdown(&mut self) -> Duration {
        let t = Instant::now();
        if let Some(mut h) = self.host.take() {
            h.shutdown(Duration::from_secs(2));
        }
        t.elapsed()
    }
}

/// A [`ProcessSet`] over the transport a user chose (`--transport`).
/// Boxed: the iceoryx2 set holds its ports inline (some 14 KB).
pub enum Processes {
    Iceoryx2(Box<ProcessSet<ShmLink>>),
    Uds(Box<ProcessSet<UdsLink>>),
    Zenoh(Box<ProcessSet<ZenohLink>>),
}

impl Processes {
    /// No processes yet (see [`ProcessSet::new`]).
    pub fn new(transport: Transport, launch: Launch) -> Processes {
        match transport {
            Transport::Iceoryx2 => Processes::Iceoryx2(Box::new(ProcessSet::new(launch))),
            Transport::Uds => Processes::Uds(Box::new(ProcessSet::new(launch))),
            Transport::Zenoh => Processes::Zenoh(Box::new(ProcessSet::new(launch))),
        }
    }

    /// [`ProcessSet::play`].
    pub fn play(
        &mut self,
        scenario: &Scenario,
        terrain: &Terrain,
        label: &str,
        opts: &GameOptions,
    ) -> Result<(GameReport, TurnStats), ProcessError> {
        match self {
            Processes::Iceoryx2(set) => set.play(scenario, terrain, label, opts),
            Processes::Uds(set) => set.play(scenario, terrain, label, opts),
            Processes::Zenoh(set) => set.play(scenario, terrain, label, opts),
        }
    }

    /// The decision times `role`'s process reported in the last game.
    pub fn timing(&self, role: AgentRole) -> Option<Timing> {
        match self {
            Processes::Iceoryx2(set) => set.host()?.timing(role).cloned(),
            Processes::Uds(set) => set.host()?.timing(role).cloned(),
            Processes::Zenoh(set) => set.host()?.timing(role).cloned(),
        }
    }

    /// The game id and the running processes of the last game's set,
    /// while kept.
    pub fn running(&self) -> Option<(String, Vec<ProcessInfo>)> {
        let (game, procs) = match self {
            Processes::Iceoryx2(set) => set.host().map(|h| (h.game_id(), h.running()))?,
            Processes::Uds(set) => set.host().map(|h| (h.game_id(), h.running()))?,
            Processes::Zenoh(set) => set.host().map(|h| (h.game_id(), h.running()))?,
        };
        Some((game.to_string(), procs))
    }

    /// Sets of processes started so far.
    pub fn sets(&self) -> u32 {
        match self {
            Processes::Iceoryx2(set) => set.sets,
            Processes::Uds(set) => set.sets,
            Processes::Zenoh(set) => set.sets,
        }
    }

    /// [`ProcessSet::shutdown`].
    pub fn shutdown(&mut self) -> Duration {
        match self {
            Processes::Iceoryx2(set) => set.shutdown(),
            Processes::Uds(set) => set.shutdown(),
            Processes::Zenoh(set) => set.shutdown(),
        }
    }
}

/// Where a command plays its games: in its own process, or on one set of
/// agent processes kept from game to game ([`Processes`]); the same
/// results either way (`peg learn`, each job of `peg sweep --layout`).
pub enum Layout {
    InProcess,
    Processes(Processes),
}

impl Layout {
    /// One game (its turn times are the processes' business).
    pub fn play(
        &mut self,
        scenario: &Scenario,
        terrain: &Terrain,
        label: &str,
        opts: &GameOptions,
    ) -> Result<GameReport, ProcessError> {
        match self {
            Layout::InProcess => Ok(peg_game::game::play(
                scenario,
                terrain,
                label,
                opts,
                &mut (),
            )?),
            Layout::Processes(p) => p.play(scenario, terrain, label, opts).map(|(r, _)| r),
        }
    }

    /// Stops the processes, if any (also done when it is dropped).
    pub fn shutdown(&mut self) {
        if let Layout::Processes(p) = self {
            p.shutdown();
        }
    }
}
