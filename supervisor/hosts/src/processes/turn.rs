//! One turn of a multi-process game (every observation out, then every
//! answer in before the deadline), the commit to the world, and the game's
//! end (final observations, learned values back).

use super::*;
use peg_learner::values;
use peg_protocol::shm;

/// One turn's answers, as `decide_all` returns them.
type Answers = Vec<Result<Proposal, PlayerFault>>;

impl<L: Link> MultiProcess<L> {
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

    /// The tick of the last commit.
    pub(super) fn tick(&self) -> u32 {
        self.status.lock().expect("status lock").tick
    }

    /// Why seat `i` (not answering) is dead, if it is: its process
    /// exited, or its link was lost (then its exit status once it is
    /// reaped, waiting up to 200 ms for it).
    pub(super) fn dead(&mut self, i: usize) -> Option<String> {
        let s = &self.seats[i];
        let p = &mut self.procs[s.proc];
        if let Some(st) = p.poll() {
            return Some(format!("exited ({st})"));
        }
        let why = s.lost.clone()?;
        let until = Instant::now() + Duration::from_millis(200);
        while p.poll().is_none() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(1));
        }
        Some(match p.exited {
            Some(st) => format!("exited ({st})"),
            None => why,
        })
    }

    /// Waits until the seats `idx` have all answered `seq`, one of them
    /// dies or `deadline` passes; late answers to earlier ticks only
    /// update the state copies.
    fn wait_answers(
        &mut self,
        idx: &[usize],
        seq: u64,
        deadline: Instant,
    ) -> Result<Waited, String> {
        let seats = &mut self.seats;
        let procs = &mut self.procs;
        // The processes of the seats still to answer (bits by index in
        // `procs`): only their deaths end the wait. An agent that
        // answered and then died is restarted when it is next asked; it
        // must not cut the others' turn short.
        let waiting = std::cell::Cell::new(u64::MAX);
        let lost = std::cell::Cell::new(false);
        let ready = |link: &mut L| {
            let mut all = true;
            let mut mask = 0u64;
            for &i in idx {
                seats[i].drain(link, i, seq);
                if !seats[i].answered() {
                    all = false;
                    mask |= 1u64 << (seats[i].proc % 64);
                    lost.set(lost.get() || seats[i].lost.is_some());
                }
            }
            waiting.set(mask);
            all
        };
        let give_up = || {
            let mask = waiting.get();
            lost.get()
                || procs
                    .iter_mut()
                    .enumerate()
                    .any(|(p, proc)| mask & (1u64 << (p % 64)) != 0 && proc.poll().is_some())
        };
        wait_until(
            &mut self.link,
            idx,
            deadline,
            self.spin,
            DEATH_POLL,
            ready,
            give_up,
        )
    }

    /// Restarts the seats `idx` that died without answering (from their
    /// last committed state) and asks them `asks` again; `Some` of them
    /// with the time each death was noticed, `None` when none died. A
    /// restart that gives up is `Err((k, why))`: `asks[k]`'s agent is lost.
    fn restart_dead(
        &mut self,
        idx: &[usize],
        asks: &[(AgentRole, Observation)],
        seq: u64,
    ) -> Result<Option<Vec<(usize, Instant)>>, GaveUp> {
        let mut dead = Vec::new();
        for (k, &i) in idx.iter().enumerate() {
            self.seats[i].drain(&mut self.link, i, seq);
            if !self.seats[i].answered()
                && let Some(why) = self.dead(i)
            {
                dead.push((k, i, why));
            }
        }
        if dead.is_empty() {
            return Ok(None);
        }
        let mut noticed = Vec::new();
        for (k, i, why) in dead {
            let at = self.procs[self.seats[i].proc].exited_at;
            noticed.push((i, at.unwrap_or_else(Instant::now)));
            self.seats[i].crashes += 1;
            self.restart(i, &why, EventKind::CrashRestart, None)
                .map_err(|e| (k, e))?;
            self.link
                .send(i, &wire::obs_msg(&asks[k].1, seq))
                .map_err(|e| (k, format!("observation not sent after the restart: {e}")))?;
        }
        Ok(Some(noticed))
    }

    /// The answer of seat `i` to this turn once the wait is over; `hung`
    /// gets it if it missed its `--max-missed`-th deadline in a row.
    fn collect(
        &mut self,
        i: usize,
        seq: u64,
        waited: &Result<Waited, String>,
        slowest: &mut u64,
        hung: &mut Vec<usize>,
    ) -> Result<Proposal, PlayerFault> {
        let s = &mut self.seats[i];
        match (s.answer.take(), s.refused.take()) {
            (_, Some(why)) => {
                s.missed_in_row = 0;
                Err(PlayerFault::Refused(why))
            }
            (Some(m), None) => match proposal(&m, &mut s.timing, slowest) {
                Ok(p) => {
                    s.missed_in_row = 0;
                    Ok(p)
                }
                // `drain` keeps readable answers only.
                Err(_) => Err(PlayerFault::Refused(Rejection::Malformed)),
            },
            (None, None) => {
                let p = &mut self.procs[s.proc];
                if let Some(st) = p.poll() {
                    // It died after the wait looked: it stays this tick
                    // and is restarted when it is next asked.
                    tracing::warn!(role = s.role.name(), seq, status = %st, "died at the deadline");
                    Err(PlayerFault::Missed)
                } else if s.lost.is_some() {
                    tracing::warn!(role = s.role.name(), seq, "lost at the deadline");
                    Err(PlayerFault::Missed)
                } else if peg_ipc::stop_requested() {
                    Err(PlayerFault::Lost("interrupted".into()))
                } else if let Err(e) = waited {
                    Err(PlayerFault::Lost(format!("wait failed: {e}")))
                } else {
                    s.missed_in_row += 1;
                    tracing::warn!(
                        role = s.role.name(),
                        seq,
                        in_a_row = s.missed_in_row,
                        "missed the deadline"
                    );
                    if self.restart.max_missed > 0 && s.missed_in_row >= self.restart.max_missed {
                        hung.push(i);
                    }
                    Err(PlayerFault::Missed)
                }
            }
        }
    }

    /// Waits until every learning agent's learned values are in (kept in
    /// its seat), one of them dies first, or `deadline` passes.
    fn wait_learned(&mut self, deadline: Instant) -> Result<Waited, String> {
        let learning: Vec<usize> = (0..self.seats.len())
            .filter(|&i| {
                self.seats[i]
                    .learn
                    .as_ref()
                    .is_some_and(|l| l.received.is_none())
            })
            .collect();
        let their: Vec<usize> = learning.iter().map(|&i| self.seats[i].proc).collect();
        let seats = &mut self.seats;
        let procs = &mut self.procs;
        let lost = std::cell::Cell::new(false);
        let ready = |link: &mut L| {
            let mut all = true;
            for &i in &learning {
                let s = &mut seats[i];
                while s.lost.is_none() {
                    match link.receive(i) {
                        Ok(Some(Inbound::Learned(b))) => {
                            if let Some(l) = &mut s.learn {
                                l.received = Some(b);
                            }
                        }
                        // Late answers to the last turns.
                        Ok(Some(_)) => {}
                        Ok(None) => break,
                        Err(why) => s.lost = Some(why),
                    }
                }
                let got = s.learn.as_ref().is_some_and(|l| l.received.is_some());
                lost.set(lost.get() || (!got && s.lost.is_some()));
                all &= got;
            }
            all
        };
        let give_up = || lost.get() || their.iter().any(|&p| procs[p].poll().is_some());
        let slice = peg_ipc::WAIT_SLICE;
        wait_until(
            &mut self.link,
            &learning,
            deadline,
            self.spin,
            slice,
            ready,
            give_up,
        )
    }
}

/// A restart that gave up: the index in the turn's asks of the agent that
/// is lost, and why.
type GaveUp = (usize, String);

impl<L: Link> Players for MultiProcess<L> {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        self.decide_all(&[(role, *obs)])
            .pop()
            .unwrap_or_else(|| Err(PlayerFault::Lost("no answer".into())))
    }

    fn decide_all(&mut self, asks: &[(AgentRole, Observation)]) -> Answers {
        if let Err(e) = self.serve_requests() {
            return lost_all(asks.len(), e);
        }
        // A seat whose spare took it over (or was ended) gets the next one
        // here, at a tick boundary: off the restart's critical path and
        // outside the turn's times.
        self.replenish_spares();
        self.seq += 1;
        let seq = self.seq;
        let sent = Instant::now();
        let idx = match self.send_observations(asks, seq) {
            Ok(idx) => idx,
            Err(e) => return lost_all(asks.len(), e),
        };
        let (waited, turn, restarted) = match self.await_answers(&idx, asks, seq, sent) {
            Ok(w) => w,
            Err((k, e)) => return lost_one(asks.len(), k, e),
        };
        self.answers(&idx, seq, &waited, turn, restarted)
    }
}

impl<L: Link> MultiProcess<L> {
    /// A turn's first phase: every observation out. Returns each ask's seat
    /// index, or why the turn is lost (an asked role not in this game).
    fn send_observations(
        &mut self,
        asks: &[(AgentRole, Observation)],
        seq: u64,
    ) -> Result<Vec<usize>, String> {
        let mut idx = Vec::with_capacity(asks.len());
        for (role, obs) in asks {
            let Some(i) = self.seats.iter().position(|s| s.role == *role) else {
                return Err(format!("no {} in this game", role.name()));
            };
            let s = &mut self.seats[i];
            s.answer = None;
            s.refused = None;
            if s.sent.len() == SENT_KEPT {
                s.sent.pop_front();
            }
            s.sent.push_back((seq, obs.tick, obs.position));
            if s.lost.is_none()
                && let Err(e) = self.link.send(i, &wire::obs_msg(obs, seq))
            {
                // Lost: restarted below, as a dead agent is.
                self.seats[i].lost = Some(e);
            }
            idx.push(i);
        }
        Ok(idx)
    }

    /// A turn's second phase: every answer in, by the deadline after `sent`,
    /// restarting an agent that died without answering. Returns the wait's
    /// outcome, the turn's time and whether an agent was restarted.
    fn await_answers(
        &mut self,
        idx: &[usize],
        asks: &[(AgentRole, Observation)],
        seq: u64,
        mut sent: Instant,
    ) -> Result<(Result<Waited, String>, Duration, bool), GaveUp> {
        let mut restarted = false;
        let mut recovering: Vec<(usize, Instant)> = Vec::new();
        let waited = loop {
            let waited = self.wait_answers(idx, seq, sent + self.deadline);
            if waited.is_err() || peg_ipc::stop_requested() {
                break waited;
            }
            // An agent that died without answering is restarted from its
            // last committed state and asked again (a fresh deadline).
            match self.restart_dead(idx, asks, seq)? {
                None => break waited,
                Some(noticed) => recovering.extend(noticed),
            }
            restarted = true;
            sent = Instant::now();
        };
        let turn = sent.elapsed();
        for (i, noticed) in recovering {
            if self.seats[i].answer.is_some() {
                self.stats.recovery.record(noticed.elapsed());
                if let Some(at) = self.seats[i].restored_at.take() {
                    self.stats.restart_phases.answer.record(at.elapsed());
                }
            }
        }

        Ok((waited, turn, restarted))
    }

    /// A turn's last phase: the answers to the proposals, one per ask; a
    /// hung agent is restarted, and a clean turn's times are recorded.
    fn answers(
        &mut self,
        idx: &[usize],
        seq: u64,
        waited: &Result<Waited, String>,
        turn: Duration,
        restarted: bool,
    ) -> Answers {
        let mut slowest = 0u64;
        let mut hung = Vec::new();
        let mut out: Answers = idx
            .iter()
            .map(|&i| self.collect(i, seq, waited, &mut slowest, &mut hung))
            .collect();
        // A hung agent stays put this tick, as any late one; its process is
        // killed and restarted before the next tick asks it again.
        for i in hung {
            self.seats[i].crashes += 1;
            let why = format!(
                "missed {} deadlines in a row (--max-missed)",
                self.seats[i].missed_in_row
            );
            if let Err(e) = self.restart(i, &why, EventKind::HangRestart, None) {
                if let Some(k) = idx.iter().position(|&j| j == i) {
                    out[k] = Err(PlayerFault::Lost(e));
                }
                return out;
            }
        }
        if out.iter().all(Result::is_ok) && !restarted {
            self.stats.record_turn(turn, slowest);
        }
        out
    }
}

/// Every one of `n` asks lost, for `why`.
fn lost_all(n: usize, why: String) -> Answers {
    (0..n)
        .map(|_| Err(PlayerFault::Lost(why.clone())))
        .collect()
}

/// Ask `k`'s agent is lost (its restart gave up); the game ends on it, so
/// the other `n - 1` answers no longer matter.
fn lost_one(n: usize, k: usize, why: String) -> Answers {
    (0..n)
        .map(|j| {
            Err(if j == k {
                PlayerFault::Lost(why.clone())
            } else {
                PlayerFault::Missed
            })
        })
        .collect()
}

impl<L: Link> Host for MultiProcess<L> {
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
        let tick = self.tick();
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
            if let Err(e) = self.link.send(i, &end) {
                self.seats[i].lost = Some(e);
            }
            ends.push((i, end));
        }
        let deadline = Instant::now() + self.finish_timeout;
        let waited = loop {
            let waited = self.wait_learned(deadline);
            if waited.is_err() || peg_ipc::stop_requested() {
                break waited;
            }
            // A learning agent that died before sending its values is
            // restarted from its state, as during the game, and told the
            // game's end again: it makes the same last update.
            let mut dead = Vec::new();
            for &(i, end) in &ends {
                if self.seats[i]
                    .learn
                    .as_ref()
                    .is_some_and(|l| l.received.is_none())
                    && let Some(why) = self.dead(i)
                {
                    dead.push((i, end, why));
                }
            }
            if dead.is_empty() {
                break waited;
            }
            for (i, end, why) in dead {
                let role = self.seats[i].role;
                self.seats[i].crashes += 1;
                self.restart(i, &why, EventKind::CrashRestart, None)
                    .map_err(|e| agent_err(role, e))?;
                self.link
                    .send(i, &end)
                    .map_err(|e| agent_err(role, format!("the game's end not sent: {e}")))?;
            }
        };
        for i in 0..self.seats.len() {
            let Some(bytes) = self.seats[i].learn.as_mut().map(|l| l.received.take()) else {
                continue;
            };
            let role = self.seats[i].role;
            let Some(bytes) = bytes else {
                let why = match (self.dead(i), &waited) {
                    (Some(why), _) => format!("{why} before it sent its learned values"),
                    (None, Err(e)) => format!("wait for its learned values failed: {e}"),
                    (None, Ok(_)) => format!(
                        "did not send its learned values within {} ms",
                        self.finish_timeout.as_millis()
                    ),
                };
                return Err(agent_err(role, why));
            };
            let l = self.seats[i].learn.as_mut().expect("a learning seat");
            l.done = Some(learned(&bytes, role, &self.identity, l.rates, l.coding)?);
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
        self.world.as_ref().map_or(0, |w| w.restarts)
    }

    fn take_late_answers(&mut self) -> Vec<(AgentRole, u32)> {
        let mut out = Vec::new();
        for s in &mut self.seats {
            out.extend(s.late.drain(..).map(|t| (s.role, t)));
        }
        out
    }

    fn committed(&mut self, tick: &Tick) -> Result<(), GameError> {
        let st = crate::state::encode(tick);
        if let Some(w) = &mut self.world {
            self.link.commit(st);
            w.last_commit = Some(st);
        }
        self.status.lock().expect("status lock").tick = tick.tick;
        Ok(())
    }
}

/// The learner in the value file bytes `role`'s agent sent back at the
/// game's end, checked against `identity`, `rates` and the state `coding`
/// of the values it started from.
pub(crate) fn learned(
    bytes: &[u8],
    role: AgentRole,
    identity: &str,
    rates: Rates,
    coding: Coding,
) -> Result<Learner, GameError> {
    let name = role.name();
    let label = Path::new(&shm::learned_service(name)).to_path_buf();
    values::decode(bytes, &label)
        .and_then(|f| values::check(f, &label, identity, name, rates, coding))
        .map_err(|e| agent_err(role, e.to_string()))
}

/// The referee's proposal in the answer `m`; its decision time goes into
/// `timing` and raises `slowest` (ns) to it.
pub(crate) fn proposal(
    m: &MoveMsg,
    timing: &mut Timing,
    slowest: &mut u64,
) -> Result<Proposal, SchemaError> {
    let a = wire::answer(m)?;
    *slowest = (*slowest).max(a.decision_ns);
    timing.record(Duration::from_nanos(a.decision_ns.max(1)));
    Ok(Proposal {
        target: a.target,
        kind: a.kind,
        violations: a.violations,
        delay_high: a.delay_high,
    })
}
