//! The policies an agent can play (`docs/policies.md`): `fuzzy` (the
//! thesis agent, [`Agent`], `SPEC §4-6`), `greedy` ([`Greedy`]) and
//! `dstar` ([`Dstar`], D* Lite over what the agent has seen). They share
//! the observation and the move protocol (`SPEC §8`), the window
//! (`SPEC §3`), the memory, the state that restarts travel in
//! ([`AgentState`]) and the violation count (`SPEC §6.6`), so any of them
//! can replace any running agent. A [`Player`] is one of them behind the
//! surface the hosts use.
//!
//! `greedy` and `dstar` assume no time delay (`delay_high` is always
//! false) and do not learn: in the learning modes they play, and the
//! learner they were given (or drew, as the fuzzy agent would) is kept
//! unchanged and handed back, so that the layouts' learning protocol and
//! value files work as for any agent.

pub mod dstar;
pub mod greedy;

pub use dstar::Dstar;
pub use greedy::Greedy;
pub use peg_world::scenario::Policy;

use crate::agent::{Agent, AgentConfig, Memory};
use crate::network::Network;
use crate::observation::{Decision, Observation};
use crate::state::{AgentState, Delta};
use crate::window::Window;
use peg_learner::Learner;
use peg_world::Cell;
use peg_world::scenario::{AgentRole, Scenario};

/// An agent of any policy.
#[derive(Debug)]
pub enum Player {
    Fuzzy(Agent),
    Greedy(Greedy),
    Dstar(Dstar),
}

impl Player {
    pub fn new(policy: Policy, cfg: AgentConfig, net: Network) -> Player {
        match policy {
            Policy::Fuzzy => Player::Fuzzy(Agent::new(cfg, net)),
            Policy::Greedy => Player::Greedy(Greedy::new(cfg, net)),
            Policy::Dstar => Player::Dstar(Dstar::new(cfg, net)),
        }
    }

    /// The policy `s` names for `role`, if the role plays in its mode.
    pub fn scenario_policy(s: &Scenario, role: AgentRole) -> Option<Policy> {
        s.game_agents()
            .ok()?
            .into_iter()
            .find(|a| a.role == role)
            .map(|a| a.policy)
    }

    pub fn policy(&self) -> Policy {
        match self {
            Player::Fuzzy(_) => Policy::Fuzzy,
            Player::Greedy(_) => Policy::Greedy,
            Player::Dstar(_) => Policy::Dstar,
        }
    }

    /// The agent underneath: the fuzzy agent itself, or the one whose
    /// memory, stream, delta and learner the other policies keep.
    fn agent(&self) -> &Agent {
        match self {
            Player::Fuzzy(a) => a,
            Player::Greedy(g) => g.agent(),
            Player::Dstar(d) => d.agent(),
        }
    }

    fn agent_mut(&mut self) -> &mut Agent {
        match self {
            Player::Fuzzy(a) => a,
            Player::Greedy(g) => g.agent_mut(),
            Player::Dstar(d) => d.agent_mut(),
        }
    }

    /// The fuzzy agent, for what only it has (snapshots of its maps).
    pub fn fuzzy(&self) -> Option<&Agent> {
        match self {
            Player::Fuzzy(a) => Some(a),
            _ => None,
        }
    }

    pub fn fuzzy_mut(&mut self) -> Option<&mut Agent> {
        match self {
            Player::Fuzzy(a) => Some(a),
            _ => None,
        }
    }

    /// One decision of the policy.
    pub fn decide(&mut self, obs: &Observation, w: &Window<'_>) -> Decision {
        match self {
            Player::Fuzzy(a) => a.decide(obs, w),
            Player::Greedy(g) => g.decide(obs, w),
            Player::Dstar(d) => d.decide(obs, w),
        }
    }

    /// The whole state, as a restarted process needs it ([`Agent::state`]).
    pub fn state(&self) -> AgentState {
        self.agent().state()
    }

    /// Continues from `st`: the next decision is the one the player that
    /// had `st` would have made. `dstar` rebuilds its known map from the
    /// memory in `st` at that decision. A player that does not learn drops
    /// the pending learning step of a fuzzy agent it replaces (`peg ctl
    /// replace`), so its learner stays as it was.
    pub fn restore(&mut self, mut st: AgentState) {
        if self.policy() != Policy::Fuzzy {
            st.pending = None;
        }
        self.agent_mut().restore(st);
        if let Player::Dstar(d) = self {
            d.restored();
        }
    }

    /// What the last decision changed in [`Player::state`].
    pub fn delta(&self) -> &Delta {
        self.agent().delta()
    }

    /// Starts from saved values (learning modes); `greedy` and `dstar`
    /// keep them unchanged.
    pub fn set_learner(&mut self, learner: Learner) {
        self.agent_mut().set_learner(learner);
    }

    pub fn learner(&self) -> Option<&Learner> {
        self.agent().learner()
    }

    /// The game is over with the player on `position` (the fuzzy agent's
    /// last learning update, `SPEC §7`; the others have none to make).
    pub fn finish(&mut self, position: Cell, w: &Window<'_>) {
        self.agent_mut().finish(position, w);
    }

    pub fn config(&self) -> &AgentConfig {
        self.agent().config()
    }

    pub fn memory(&self) -> &Memory {
        self.agent().memory()
    }
}

#[cfg(test)]
mod tests;
