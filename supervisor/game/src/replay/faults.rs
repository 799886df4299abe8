//! The referee's verdicts on process answers, played again in process.
//!
//! A multi-process game can have ticks where an agent's answer did not
//! count: it missed the deadline, or it was refused (unreadable, for
//! another tick, implausible) or rejected (not one legal step). Those are
//! part of the game, recorded in the tick lines (`kinds`, `rejected`,
//! `answered_late`), and [`Replayed`] gives the referee the same answers
//! when `peg replay --check` plays the game again: the agent still decides
//! wherever its process did (its memory and random streams move on as
//! they did live), and the referee gets the recorded answer instead.

use crate::game::{GameError, Host, InProcess, Observer, TickHooks};
use crate::referee::{PlayerFault, Players, Proposal, Rejection};
use crate::result::{DecisionUs, KindRecord, TickRecord};
use peg_agent::{Observation, StepKind};
use peg_learner::Learner;
use peg_world::Cell;
use peg_world::scenario::AgentRole;
use std::collections::BTreeMap;

/// What the referee got from one agent at one tick of the recording.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Recorded {
    /// No answer in time; `decided`: it came later (`answered_late`), so the
    /// agent did decide on this observation.
    Missed { decided: bool },
    /// An answer refused before it named a move. The agent decided (a
    /// broken or hostile program's state is not the scenario's anyway).
    Refused(Rejection),
    /// A proposal the referee judged: it gets the same target again and
    /// judges it again, so an edited target or reason shows.
    Rejected { target: Cell, kind: StepKind },
}

/// The recorded answers of a game, by tick and role.
#[derive(Debug, Default)]
pub(super) struct Plan(BTreeMap<(u32, AgentRole), Recorded>);

impl Plan {
    /// The ticks of `ticks` where an answer did not count as the agent gave it.
    pub(super) fn of(ticks: &[TickRecord]) -> Plan {
        let mut plan = BTreeMap::new();
        for t in ticks {
            for (role, kind) in t.kinds.iter() {
                let rejected = t.rejected.get(role).copied().flatten();
                let recorded = match (kind, rejected) {
                    (KindRecord::Missed, _) => Recorded::Missed {
                        decided: t.answered_late.get(role) == Some(&true),
                    },
                    (KindRecord::Refused, r) => {
                        Recorded::Refused(r.map_or(Rejection::Malformed, |r| r.reason))
                    }
                    (_, Some(r)) => match r.target {
                        None => Recorded::Refused(r.reason),
                        Some(target) => Recorded::Rejected {
                            target,
                            // A kind that is not a step (an edited line):
                            // any step, the comparison names the kinds.
                            kind: step_kind(*kind).unwrap_or(StepKind::Greedy),
                        },
                    },
                    (_, None) => continue,
                };
                plan.insert((t.tick, role), recorded);
            }
        }
        Plan(plan)
    }

    /// Ticks with a missed deadline.
    pub(super) fn missed(&self) -> impl Iterator<Item = u32> + '_ {
        self.0
            .iter()
            .filter(|(_, r)| matches!(r, Recorded::Missed { .. }))
            .map(|((tick, _), _)| *tick)
    }
}

fn step_kind(k: KindRecord) -> Option<StepKind> {
    Some(match k {
        KindRecord::Greedy => StepKind::Greedy,
        KindRecord::Fuzzy => StepKind::Fuzzy,
        KindRecord::Backtrack => StepKind::Backtrack,
        KindRecord::Unwet => StepKind::Unwet,
        KindRecord::Planned => StepKind::Planned,
        KindRecord::External => StepKind::External,
        KindRecord::Pause | KindRecord::Missed | KindRecord::Refused => return None,
    })
}

/// The in-process host of a re-simulation, answering the referee as the
/// recording says it was answered.
pub(super) struct Replayed<'t> {
    pub(super) host: InProcess<'t>,
    plan: Plan,
    /// Late answers replayed since [`Host::take_late_answers`].
    late: Vec<(AgentRole, u32)>,
}

impl<'t> Replayed<'t> {
    pub(super) fn new(host: InProcess<'t>, plan: Plan) -> Replayed<'t> {
        Replayed {
            host,
            plan,
            late: Vec::new(),
        }
    }
}

impl Players for Replayed<'_> {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        // The observations of tick `n` carry tick `n - 1`.
        let tick = obs.tick + 1;
        let Some(&recorded) = self.plan.0.get(&(tick, role)) else {
            return self.host.decide(role, obs);
        };
        match recorded {
            Recorded::Missed { decided } => {
                if decided {
                    self.host.decide(role, obs)?;
                    self.late.push((role, tick));
                }
                Err(PlayerFault::Missed)
            }
            Recorded::Refused(reason) => {
                self.host.decide(role, obs)?;
                Err(PlayerFault::Refused(reason))
            }
            Recorded::Rejected { target, kind } => {
                self.host.decide(role, obs)?;
                Ok(Proposal {
                    target: Some(target),
                    kind,
                    violations: 0,
                    delay_high: false,
                })
            }
        }
    }
}

impl Host for Replayed<'_> {
    fn decision_us(&self, role: AgentRole) -> DecisionUs {
        Host::decision_us(&self.host, role)
    }

    fn finish(&mut self, positions: &[(AgentRole, Cell)]) -> Result<(), GameError> {
        Host::finish(&mut self.host, positions)
    }

    fn learners(&self) -> Vec<(AgentRole, Learner)> {
        InProcess::learners(&self.host)
    }

    fn take_late_answers(&mut self) -> Vec<(AgentRole, u32)> {
        std::mem::take(&mut self.late)
    }
}

/// An [`Observer`] of the in-process host watching a [`Replayed`] game.
pub(super) struct Watching<'o, O>(pub(super) &'o mut O);

impl<'t, O: Observer> TickHooks<Replayed<'t>> for Watching<'_, O> {
    fn before(&mut self, tick: u32, host: &mut Replayed<'t>) {
        self.0.before_tick(tick, &mut host.host);
    }
    fn after(&mut self, tick: &crate::referee::Tick, host: &mut Replayed<'t>) {
        self.0.after_tick(tick, &mut host.host);
    }
}
