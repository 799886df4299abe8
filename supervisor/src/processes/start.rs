//! Starting a multi-process game (claim the domain, write the scenario, start
//! the world and check its terrain, attach each agent) and stopping it.

use super::*;

impl MultiProcess {
    /// Starts the world and the scenario's agents and waits until all are
    /// attached (see the module doc). `terrain` is the supervisor's own
    /// build of the scenario's terrain, for the digest check.
    pub fn start(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
    ) -> Result<MultiProcess, ProcessError> {
        MultiProcess::start_with(scenario, terrain, launch, &[])
    }

    pub(super) fn spawn(
        &mut self,
        role: &str,
        argv: &[String],
        extra: &[&str],
    ) -> Result<usize, ProcessError> {
        let proc = Proc::spawn(role, argv, extra)?;
        let pid = proc.child.id();
        self.procs.push(proc);
        self.status
            .lock()
            .expect("status lock")
            .processes
            .push(ProcessInfo {
                role: role.to_string(),
                pid,
                state: "starting".into(),
            });
        Ok(self.procs.len() - 1)
    }
}

/// `start_with` is [`MultiProcess::start`] for a learning game: each role
/// in `learners` starts from those values, the others from new ones.
impl ProcessHost for MultiProcess {
    fn start_with(
        scenario: &Scenario,
        terrain: &Terrain,
        launch: &Launch,
        learners: &[(AgentRole, Learner)],
    ) -> Result<MultiProcess, ProcessError> {
        let t0 = Instant::now();
        let domain = Domain::under(&launch.game, &launch.base)?;
        for g in peg_ipc::clean_stale_games(&launch.base) {
            tracing::info!(game = %g, "cleaned up after a killed game");
        }
        let lock = domain.claim()?;
        let scenario_path = domain.root().join("scenario.toml");
        std::fs::write(&scenario_path, portable(scenario).to_toml()).map_err(|source| {
            ProcessError::Io {
                path: scenario_path.clone(),
                source,
            }
        })?;
        let node = domain.node("supervisor")?;
        let wake = services::event(&node, &domain, shm::SUPERVISOR_EVENTS)?
            .listener_builder()
            .create()
            .map_err(|e| iox("supervisor listener")(&e))?;
        let world = services::event(&node, &domain, shm::WORLD_EVENTS)?
            .notifier_builder()
            .create()
            .map_err(|e| iox("world notifier")(&e))?;
        let commit = services::commit(&node, &domain)?
            .publisher_builder()
            .create()
            .map_err(|e| iox("commit publisher")(&e))?;
        let terrain_sub = services::terrain(&node, &domain)?
            .subscriber_builder()
            .create()
            .map_err(|e| iox("terrain subscriber")(&e))?;
        let agents = transport::game_agents(scenario)?;
        let status = Arc::new(Mutex::new(Status {
            game: launch.game.clone(),
            tick: 0,
            processes: vec![ProcessInfo {
                role: "supervisor".into(),
                pid: std::process::id(),
                state: "starting".into(),
            }],
        }));
        let requests = Arc::new(Mutex::new(Vec::new()));
        let ctl = CtlServer::start(&domain.ctl_socket(), status.clone(), requests.clone())?;
        let mut host = MultiProcess {
            seats: Vec::new(),
            wake,
            world,
            commit,
            procs: Vec::new(),
            status,
            ctl: Some(ctl),
            seq: 0,
            deadline: launch.deadline,
            spin: launch.spin,
            stats: TurnStats::default(),
            identity: String::new(),
            finish_timeout: launch.attach_timeout,
            restart: launch.restart,
            requests,
            events: Vec::new(),
            world_argv: launch.commands.world.clone(),
            world_args: Vec::new(),
            digest: String::new(),
            last_commit: None,
            world_restarts: 0,
            node: None,
            domain,
            _lock: lock,
        };

        // The terrain is built once per game: the world loads the layers
        // built here (a file beside the scenario, on tmpfs) instead of
        // building them again, which at 3000 x 3000 doubled the start-up
        // (the two builds ran one after the other). A restarted world
        // loads the same file. Then the world, and right after it the
        // agents, which attach while the world publishes.
        let ours = terrain.view().digest();
        host.digest = ours.clone();
        let layers_path = host.domain.root().join("terrain.bin");
        let mut layers = vec![0u8; shm::terrain_len(terrain.view().heights().len(), 0)];
        shm::write_terrain(terrain.view(), "", &mut layers);
        std::fs::write(&layers_path, &layers).map_err(|source| ProcessError::Io {
            path: layers_path.clone(),
            source,
        })?;
        drop(layers);
        let scenario_arg = scenario_path.display().to_string();
        let layers_arg = layers_path.display().to_string();
        host.world_args = [
            "--game",
            &launch.game,
            "--scenario",
            &scenario_arg,
            "--terrain",
            &layers_arg,
            "--digest",
            &ours,
        ]
        .map(String::from)
        .to_vec();
        let world_args = host.world_args.clone();
        let world_args: Vec<&str> = world_args.iter().map(String::as_str).collect();
        host.spawn("world", &launch.commands.world, &world_args)?;
        let attach_deadline = Instant::now() + launch.attach_timeout;
        if scenario.mode.learns() {
            host.identity = learning::identity(scenario, &ours);
        }

        for a in &agents {
            let role = a.role.name();
            let obs = services::obs(&node, &host.domain, role)?
                .publisher_builder()
                .create()
                .map_err(|e| iox("observation publisher")(&e))?;
            let obs_ready = services::event(&node, &host.domain, &shm::obs_service(role))?
                .notifier_builder()
                .create()
                .map_err(|e| iox("observation notifier")(&e))?;
            let moves = services::moves(&node, &host.domain, role)?
                .subscriber_builder()
                .create()
                .map_err(|e| iox("move subscriber")(&e))?;
            let mut start_learner = None;
            let learn = match transport::start_values(scenario, a.role, learners, &host.identity)? {
                Some((rates, learner, start)) => {
                    start_learner = Some(learner);
                    Some(LearnSeat {
                        values: services::values(&node, &host.domain, &shm::values_service(role))?
                            .publisher_builder()
                            .initial_max_slice_len(start.len())
                            .max_loaned_samples(1)
                            .create()
                            .map_err(|e| iox("values publisher")(&e))?,
                        learned: services::values(
                            &node,
                            &host.domain,
                            &shm::learned_service(role),
                        )?
                        .subscriber_builder()
                        .create()
                        .map_err(|e| iox("learned subscriber")(&e))?,
                        rates,
                        start,
                        received: None,
                        done: None,
                    })
                }
                None => None,
            };
            let proc = host.spawn(
                role,
                launch.commands.agent(a.role),
                &["--game", &launch.game, "--role", role],
            )?;
            host.seats.push(Seat {
                role: a.role,
                obs,
                obs_ready,
                moves,
                proc,
                timing: Timing::default(),
                answer: None,
                learn,
                argv: launch.commands.agent(a.role).to_vec(),
                state: AgentState::initial(start_learner),
                sent: std::collections::VecDeque::with_capacity(SENT_KEPT),
                refused: None,
                late: Vec::new(),
                missed_in_row: 0,
                restarts: 0,
                crashes: 0,
                restore: None,
            });
        }
        // The world's terrain, checked; then the agents' hellos.
        let header = world_terrain(
            &host.wake,
            &mut host.procs,
            attach_deadline,
            launch.attach_timeout,
            &terrain_sub,
        )?;
        drop(terrain_sub);
        shm::check_protocol(header.protocol)?;
        same_terrain(header.digest_str(), &ours)?;
        host.set_state(0, "running");
        host.stats.world_ready = t0.elapsed();
        for i in 0..host.seats.len() {
            let proc = host.seats[i].proc;
            let mut hello = None;
            let moves = &host.seats[i].moves;
            let mut bad = None;
            let ready = || {
                while let Ok(Some(m)) = moves.receive() {
                    if m.kind == move_kind::HELLO {
                        hello = Some(*m);
                    } else {
                        bad = Some(*m);
                    }
                }
                hello.is_some() || bad.is_some()
            };
            wait_attach(
                &host.wake,
                &mut host.procs,
                proc,
                attach_deadline,
                launch.attach_timeout,
                ready,
            )?;
            let m = hello.or(bad).expect("ready means a message");
            host.procs[proc].check_hello(&m)?;
            host.stats
                .attach
                .push((host.seats[i].role, Duration::from_nanos(m.decision_ns)));
            let seat = &host.seats[i];
            if let Some(l) = &seat.learn {
                // Its start values, before its first observation.
                l.values
                    .loan_slice_uninit(l.start.len())
                    .map_err(|e| iox("values loan")(&e))?
                    .write_from_slice(&l.start)
                    .send()
                    .map_err(|e| iox("values send")(&e))?;
                seat.obs_ready
                    .notify()
                    .map_err(|e| iox("observation notify")(&e))?;
            }
            host.set_state(proc, "running");
        }
        host.set_state_supervisor("running");
        host.node = Some(node);
        host.stats.started = t0.elapsed();
        tracing::debug!(
            world_ms = host.stats.world_ready.as_secs_f64() * 1e3,
            all_ms = host.stats.started.as_secs_f64() * 1e3,
            "processes started"
        );
        Ok(host)
    }

    /// Turn and overhead times so far.
    fn stats(&self) -> &TurnStats {
        &self.stats
    }

    /// The decision times `role`'s process reported so far (for the benchmark).
    fn timing(&self, role: AgentRole) -> Option<&Timing> {
        self.seats
            .iter()
            .find(|s| s.role == role)
            .map(|s| &s.timing)
    }

    /// Stops every process: a stop message first, SIGKILL after `grace`;
    /// every child is reaped.
    fn shutdown(&mut self, grace: Duration) {
        for s in &self.seats {
            let _ = s.obs.send_copy(wire::stop_msg());
            let _ = s.obs_ready.notify();
        }
        let _ = self
            .world
            .notify_with_custom_event_id(EventId::new(world_event::STOP));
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

/// Waits until `ready`, failing when process `proc` (or any other)
/// exits first, the deadline passes, or a stop signal comes.
pub(super) fn wait_attach(
    wake: &Listener<ipc::Service>,
    procs: &mut [Proc],
    proc: usize,
    deadline: Instant,
    timeout: Duration,
    ready: impl FnMut() -> bool,
) -> Result<(), ProcessError> {
    let mut dead = None;
    let got = wait_for(wake, deadline, Duration::ZERO, ready, || {
        for (i, p) in procs.iter_mut().enumerate() {
            if let Some(st) = p.poll() {
                dead = Some((i, st));
                return true;
            }
        }
        false
    })?;
    match got {
        Waited::Ready => Ok(()),
        Waited::TimedOut => Err(procs[proc].attach_timeout(timeout)),
        Waited::Stopped => match dead {
            Some((i, st)) => Err(procs[i].exited_early(st)),
            None => Err(ProcessError::Interrupted),
        },
    }
}

/// Waits for the world's terrain sample on `sub` (the world is process 0)
/// and returns its header.
pub(super) fn world_terrain(
    wake: &Listener<ipc::Service>,
    procs: &mut [Proc],
    deadline: Instant,
    timeout: Duration,
    sub: &Subscriber<ipc::Service, [u8], TerrainHeader>,
) -> Result<TerrainHeader, ProcessError> {
    wait_attach(wake, procs, 0, deadline, timeout, || {
        sub.has_samples().unwrap_or(false)
    })?;
    let sample = sub
        .receive()
        .map_err(|e| iox("terrain receive")(&e))?
        .expect("has_samples said so");
    Ok(*sample.user_header())
}

/// The world's terrain digest `theirs` is the supervisor's own, `ours`.
pub(super) fn same_terrain(theirs: &str, ours: &str) -> Result<(), ProcessError> {
    if theirs != ours {
        return Err(ProcessError::TerrainMismatch {
            world: theirs.to_string(),
            ours: ours.to_string(),
        });
    }
    Ok(())
}
