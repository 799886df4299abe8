//! One turn of a multi-process game (every observation out, then every
//! answer in before the deadline), the commit to the world, and the game's
//! end (final observations, learned values back).

use super::*;

impl MultiProcess {
    /// Hands a committed state to the world. The world is off the turn's
    /// critical path: a failed commit is logged, never fatal to the game.
    pub(super) fn send_commit(&self, st: GameState) {
        if let Err(e) = self.commit.send_copy(st) {
            tracing::warn!(error = ?e, "commit not sent to the world");
        } else {
            let _ = self
                .world
                .notify_with_custom_event_id(EventId::new(world_event::COMMIT));
        }
    }

    pub(super) fn set_state(&self, proc: usize, state: &str) {
        if let Some(p) = self
            .status
            .lock()
            .expect("status lock")
            .processes
            .get_mut(proc + 1)
        {
            p.state = state.to_string();
        }
    }

    pub(super) fn set_state_supervisor(&self, state: &str) {
        self.status.lock().expect("status lock").processes[0].state = state.to_string();
    }

    /// Waits until every learning agent's learned values are in (kept in
    /// its seat), one of them exits first, or `deadline` passes.
    pub(super) fn wait_learned(&mut self, deadline: Instant) -> Result<Waited, IpcError> {
        let learning: Vec<usize> = self
            .seats
            .iter()
            .filter(|s| s.learn.as_ref().is_some_and(|l| l.received.is_none()))
            .map(|s| s.proc)
            .collect();
        let seats = &mut self.seats;
        let procs = &mut self.procs;
        let ready = || {
            let mut all = true;
            for s in seats.iter_mut() {
                if let Some(l) = &mut s.learn {
                    while let Ok(Some(b)) = l.learned.receive() {
                        l.received = Some(b.payload().to_vec());
                    }
                    all &= l.received.is_some();
                }
            }
            all
        };
        let give_up = || learning.iter().any(|&p| procs[p].poll().is_some());
        wait_for(&self.wake, deadline, self.spin, ready, give_up)
    }
}

impl Players for MultiProcess {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        self.decide_all(&[(role, *obs)])
            .pop()
            .unwrap_or_else(|| Err(PlayerFault::Lost("no answer".into())))
    }

    fn decide_all(
        &mut self,
        asks: &[(AgentRole, Observation)],
    ) -> Vec<Result<Proposal, PlayerFault>> {
        let lost = |why: String| -> Vec<Result<Proposal, PlayerFault>> {
            asks.iter()
                .map(|_| Err(PlayerFault::Lost(why.clone())))
                .collect()
        };
        if let Err(e) = self.serve_requests() {
            return lost(e);
        }
        self.seq += 1;
        let seq = self.seq;
        let mut idx = Vec::with_capacity(asks.len());
        let mut sent = Instant::now();
        for (role, obs) in asks {
            let Some(i) = self.seats.iter().position(|s| s.role == *role) else {
                return lost(format!("no {} in this game", role.name()));
            };
            let s = &mut self.seats[i];
            s.answer = None;
            s.refused = None;
            if s.sent.len() == SENT_KEPT {
                s.sent.pop_front();
            }
            s.sent.push_back((seq, obs.tick, obs.position));
            if let Err(e) = s
                .obs
                .send_copy(wire::obs_msg(obs, seq))
                .map(|_| s.obs_ready.notify())
            {
                return lost(format!("observation not sent: {e:?}"));
            }
            idx.push(i);
        }
        let mut restarted = false;
        let mut recovering: Vec<(usize, Instant)> = Vec::new();
        let waited = loop {
            let seats = &mut self.seats;
            let procs = &mut self.procs;
            // The processes of the seats still to answer (bits by index in
            // `procs`): only their deaths end the wait. An agent that
            // answered and then died is restarted when it is next asked;
            // it must not cut the others' turn short.
            let waiting = std::cell::Cell::new(u64::MAX);
            let ready = || {
                let mut all = true;
                let mut mask = 0u64;
                for &i in &idx {
                    // Late answers to earlier ticks only update the state copy.
                    seats[i].drain(seq);
                    if !seats[i].answered() {
                        all = false;
                        mask |= 1u64 << (seats[i].proc % 64);
                    }
                }
                waiting.set(mask);
                all
            };
            let give_up = || {
                let mask = waiting.get();
                procs
                    .iter_mut()
                    .enumerate()
                    .any(|(p, proc)| mask & (1u64 << (p % 64)) != 0 && proc.poll().is_some())
            };
            let waited = peg_ipc::wait_for_sliced(
                &self.wake,
                sent + self.deadline,
                self.spin,
                DEATH_POLL,
                ready,
                give_up,
            );
            if waited.is_err() || peg_ipc::stop_requested() {
                break waited;
            }
            // An agent that died without answering is restarted from its
            // last committed state and asked again (a fresh deadline).
            let mut dead = Vec::new();
            for (k, &i) in idx.iter().enumerate() {
                let s = &mut self.seats[i];
                s.drain(seq);
                if !s.answered()
                    && let Some(st) = self.procs[s.proc].poll()
                {
                    dead.push((k, i, st));
                }
            }
            if dead.is_empty() {
                break waited;
            }
            for (k, i, st) in dead {
                let noticed = self.procs[self.seats[i].proc].exited_at;
                recovering.push((i, noticed.unwrap_or_else(Instant::now)));
                self.seats[i].crashes += 1;
                let why = format!("exited ({st})");
                if let Err(e) = self.restart(i, &why, EventKind::CrashRestart, None) {
                    return lost(e);
                }
                let s = &mut self.seats[i];
                if let Err(e) = s
                    .obs
                    .send_copy(wire::obs_msg(&asks[k].1, seq))
                    .map(|_| s.obs_ready.notify())
                {
                    return lost(format!("observation not sent after the restart: {e:?}"));
                }
            }
            restarted = true;
            sent = Instant::now();
        };
        let all_in_time = !restarted;
        let turn = sent.elapsed();
        for (i, noticed) in recovering {
            if self.seats[i].answer.is_some() {
                self.stats.recovery.record(noticed.elapsed());
            }
        }
        let mut slowest = 0u64;
        let mut all_in = true;
        let mut hung = Vec::new();
        let mut out = Vec::with_capacity(idx.len());
        for &i in &idx {
            let s = &mut self.seats[i];
            let answer = match (s.answer.take(), s.refused.take()) {
                (_, Some(why)) => {
                    all_in = false;
                    s.missed_in_row = 0;
                    Err(PlayerFault::Refused(why))
                }
                (Some(m), None) => match transport::proposal(&m, &mut s.timing, &mut slowest) {
                    Ok(p) => {
                        s.missed_in_row = 0;
                        Ok(p)
                    }
                    // `drain` keeps readable answers only.
                    Err(_) => Err(PlayerFault::Refused(Rejection::Malformed)),
                },
                (None, None) => {
                    all_in = false;
                    let p = &mut self.procs[s.proc];
                    if let Some(st) = p.poll() {
                        // It died after the wait looked: it stays this
                        // tick and is restarted when it is next asked.
                        tracing::warn!(role = s.role.name(), seq, status = %st, "died at the deadline");
                        Err(PlayerFault::Missed)
                    } else if peg_ipc::stop_requested() {
                        Err(PlayerFault::Lost("interrupted".into()))
                    } else if let Err(e) = &waited {
                        Err(PlayerFault::Lost(format!("wait failed: {e}")))
                    } else {
                        s.missed_in_row += 1;
                        tracing::warn!(
                            role = s.role.name(),
                            seq,
                            in_a_row = s.missed_in_row,
                            "missed the deadline"
                        );
                        if self.restart.max_missed > 0 && s.missed_in_row >= self.restart.max_missed
                        {
                            hung.push(i);
                        }
                        Err(PlayerFault::Missed)
                    }
                }
            };
            out.push(answer);
        }
        // A hung agent stays put this tick, as any late one; its process is
        // killed and restarted before the next tick asks it again.
        for i in hung {
            self.seats[i].crashes += 1;
            let why = format!(
                "missed {} deadlines in a row (--max-missed)",
                self.seats[i].missed_in_row
            );
            if let Err(e) = self.restart(i, &why, EventKind::HangRestart, None) {
                return lost(e);
            }
        }
        if all_in && all_in_time {
            self.stats.record_turn(turn, slowest);
        }
        out
    }
}

impl Host for MultiProcess {
    fn restarts(&self, role: AgentRole) -> u32 {
        self.seats
            .iter()
            .find(|s| s.role == role)
            .map_or(0, |s| s.restarts)
    }

    fn decision_us(&self, role: AgentRole) -> DecisionUs {
        self.timing(role).map(Timing::summary).unwrap_or_default()
    }

    fn finish(&mut self, positions: &[(AgentRole, Cell)]) -> Result<(), GameError> {
        if self.seats.iter().all(|s| s.learn.is_none()) {
            return Ok(());
        }
        self.seq += 1;
        let seq = self.seq;
        let tick = self.status.lock().expect("status lock").tick;
        let mut ends = Vec::new();
        for (role, pos) in positions {
            let Some(i) = self
                .seats
                .iter()
                .position(|s| s.role == *role && s.learn.is_some())
            else {
                continue;
            };
            let end = wire::finish_msg(tick, *pos, seq);
            let s = &self.seats[i];
            s.obs
                .send_copy(end)
                .map_err(|e| agent_err(*role, format!("the game's end not sent: {e:?}")))?;
            let _ = s.obs_ready.notify();
            ends.push((i, end));
        }
        let deadline = Instant::now() + self.finish_timeout;
        let waited = loop {
            let waited = self.wait_learned(deadline);
            // A learning agent that died before sending its values is
            // restarted from its state, as during the game, and told the
            // game's end again: it makes the same last update.
            let dead: Vec<(usize, ObsMsg, ExitStatus)> = ends
                .iter()
                .filter(|(i, _)| {
                    self.seats[*i]
                        .learn
                        .as_ref()
                        .is_some_and(|l| l.received.is_none())
                })
                .filter_map(|&(i, end)| Some((i, end, self.procs[self.seats[i].proc].poll()?)))
                .collect();
            if dead.is_empty() || waited.is_err() || peg_ipc::stop_requested() {
                break waited;
            }
            for (i, end, st) in dead {
                let role = self.seats[i].role;
                self.seats[i].crashes += 1;
                self.restart(i, &format!("exited ({st})"), EventKind::CrashRestart, None)
                    .map_err(|e| agent_err(role, e))?;
                let s = &self.seats[i];
                s.obs
                    .send_copy(end)
                    .map_err(|e| agent_err(role, format!("the game's end not sent: {e:?}")))?;
                let _ = s.obs_ready.notify();
            }
        };
        for s in &mut self.seats {
            let Some(l) = &mut s.learn else { continue };
            let Some(bytes) = l.received.take() else {
                let p = &mut self.procs[s.proc];
                let why = match (p.poll(), &waited) {
                    (Some(st), _) => format!("exited ({st}) before it sent its learned values"),
                    (None, Err(e)) => format!("wait for its learned values failed: {e}"),
                    (None, Ok(_)) => format!(
                        "did not send its learned values within {} ms",
                        self.finish_timeout.as_millis()
                    ),
                };
                return Err(agent_err(s.role, why));
            };
            l.done = Some(transport::learned(&bytes, s.role, &self.identity, l.rates)?);
        }
        Ok(())
    }

    fn learners(&self) -> Vec<(AgentRole, Learner)> {
        self.seats
            .iter()
            .filter_map(|s| Some((s.role, s.learn.as_ref()?.done.clone()?)))
            .collect()
    }

    fn take_events(&mut self) -> Vec<EventRecord> {
        std::mem::take(&mut self.events)
    }

    fn world_restarts(&self) -> u32 {
        self.world_restarts
    }

    fn take_late_answers(&mut self) -> Vec<(AgentRole, u32)> {
        let mut out = Vec::new();
        for s in &mut self.seats {
            out.extend(s.late.drain(..).map(|t| (s.role, t)));
        }
        out
    }

    fn committed(&mut self, tick: &Tick) -> Result<(), GameError> {
        let mut st = GameState {
            protocol: shm::PROTOCOL,
            tick: tick.tick,
            outcome: match tick.outcome {
                None => outcome_code::RUNNING,
                Some(crate::Outcome::Captured) => outcome_code::CAPTURED,
                Some(crate::Outcome::Reached) => outcome_code::REACHED,
                Some(crate::Outcome::Timeout) => outcome_code::TIMEOUT,
                Some(crate::Outcome::Stuck) => outcome_code::STUCK,
            },
            ..GameState::default()
        };
        for a in tick.agents() {
            let r = match a.role {
                AgentRole::Rover => 0,
                AgentRole::Evader => 1,
                AgentRole::Pursuer => 2,
            };
            st.present |= 1 << r;
            st.cells[r] = [a.position.x, a.position.y];
        }
        self.send_commit(st);
        self.last_commit = Some(st);
        self.status.lock().expect("status lock").tick = tick.tick;
        Ok(())
    }
}
