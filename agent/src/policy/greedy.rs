//! The `greedy` policy (`docs/policies.md`): one step straight at the
//! target, or straight away from a sensed pursuer, with the fuzzy agent's
//! perception (`SPEC §3`), target (`SPEC §6.4` pass 1) and violation count
//! (`SPEC §6.6`). No fuzzy maps, no backtracking, no wetting, no learning.

use crate::agent::{Agent, AgentConfig};
use crate::network::Network;
use crate::observation::{Decision, Intel, Observation, StepKind};
use crate::window::Window;
use peg_world::scenario::AgentRole;
use peg_world::{Cell, Move};

/// Where a greedy step heads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Heading {
    /// The nearest neighbour to this cell (Euclidean, `SPEC §1`).
    Toward(Cell),
    /// The farthest neighbour from this cell.
    Away(Cell),
}

impl Heading {
    /// The evader flees a pursuer it senses (inside its metazone, `SPEC
    /// §8`); every other agent, and the evader without one in sight, heads
    /// for `target`.
    pub(crate) fn of(role: AgentRole, opponent: Intel, target: Cell) -> Heading {
        match (role, opponent) {
            (AgentRole::Evader, Intel::Sensed(p)) => Heading::Away(p),
            _ => Heading::Toward(target),
        }
    }
}

/// The greedy step: among the 8 neighbours the agent may enter
/// ([`Agent::may_enter`]: on the grid, in the window, not no-go, not an
/// obstacle, not visited past `decision.loop_limit`), the nearest to the
/// target or the farthest from the pursuer, even when that is no better
/// than staying. Ties go to the first in the move order of `SPEC §1`
/// (E, NE, N, NW, W, SW, S, SE). `None` when no neighbour may be entered.
pub(crate) fn step(agent: &Agent, pos: Cell, heading: Heading, w: &Window<'_>) -> Option<Move> {
    let mut best: Option<(f64, Move)> = None;
    for m in Move::ALL {
        let n = pos.step(m);
        if !agent.may_enter(w, n) {
            continue;
        }
        // Lower is better.
        let score = match heading {
            Heading::Toward(t) => n.distance(t),
            Heading::Away(p) => -n.distance(p),
        };
        if best.is_none_or(|(s, _)| score < s) {
            best = Some((score, m));
        }
    }
    best.map(|(_, m)| m)
}

/// An agent that plays the greedy step every decision.
#[derive(Debug)]
pub struct Greedy {
    agent: Agent,
}

impl Greedy {
    pub fn new(cfg: AgentConfig, net: Network) -> Greedy {
        Greedy {
            agent: Agent::new(cfg, net),
        }
    }

    /// The agent whose memory, stream and violation count this policy uses.
    pub(crate) fn agent(&self) -> &Agent {
        &self.agent
    }

    pub(crate) fn agent_mut(&mut self) -> &mut Agent {
        &mut self.agent
    }

    /// One decision: the greedy step and its violations (`SPEC §6.6`).
    pub fn decide(&mut self, obs: &Observation, w: &Window<'_>) -> Decision {
        let pos = obs.position;
        self.agent.begin_plain(pos);
        let target = self.agent.final_target(obs);
        let heading = Heading::of(self.agent.config().role, obs.opponent, target);
        let step = step(&self.agent, pos, heading, w);
        self.agent.end_plain(obs, target, w, step, StepKind::Greedy)
    }
}
