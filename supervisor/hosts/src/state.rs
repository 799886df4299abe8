//! The committed state of a tick as the `state` service carries it
//! ([`GameState`]): written by the host after each tick, read back by a
//! watcher ([`crate::watcher`]). The role order of `cells` and `present`
//! is rover 0, evader 1, pursuer 2.

use peg_game::Outcome;
use peg_game::referee::Tick;
use peg_protocol::shm::{GameState, PROTOCOL, outcome_code};
use peg_world::Cell;
use peg_world::scenario::AgentRole;

const ROLES: [AgentRole; 3] = [AgentRole::Rover, AgentRole::Evader, AgentRole::Pursuer];

/// One tick's committed state, in model types.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Committed {
    pub tick: u32,
    pub outcome: Option<Outcome>,
    /// The agents that play, in role order, at their cells.
    pub cells: Vec<(AgentRole, Cell)>,
}

fn slot(role: AgentRole) -> usize {
    ROLES
        .iter()
        .position(|r| *r == role)
        .expect("every role has a slot")
}

/// The message of the tick the referee applied.
pub fn encode(tick: &Tick) -> GameState {
    let committed = Committed {
        tick: tick.tick,
        outcome: tick.outcome,
        cells: tick.agents().map(|a| (a.role, a.position)).collect(),
    };
    committed.encode()
}

impl Committed {
    /// The message.
    pub fn encode(&self) -> GameState {
        let mut st = GameState {
            protocol: PROTOCOL,
            tick: self.tick,
            outcome: match self.outcome {
                None => outcome_code::RUNNING,
                Some(Outcome::Captured) => outcome_code::CAPTURED,
                Some(Outcome::Reached) => outcome_code::REACHED,
                Some(Outcome::Timeout) => outcome_code::TIMEOUT,
                Some(Outcome::Stuck) => outcome_code::STUCK,
            },
            ..GameState::default()
        };
        for &(role, c) in &self.cells {
            let r = slot(role);
            st.present |= 1 << r;
            st.cells[r] = [c.x, c.y];
        }
        st
    }

    /// Back from the message; `None` for an outcome code it does not know.
    pub fn decode(st: &GameState) -> Option<Committed> {
        let outcome = match st.outcome {
            outcome_code::RUNNING => None,
            outcome_code::CAPTURED => Some(Outcome::Captured),
            outcome_code::REACHED => Some(Outcome::Reached),
            outcome_code::TIMEOUT => Some(Outcome::Timeout),
            outcome_code::STUCK => Some(Outcome::Stuck),
            _ => return None,
        };
        let cells = ROLES
            .iter()
            .enumerate()
            .filter(|(r, _)| st.present & (1 << r) != 0)
            .map(|(r, &role)| (role, Cell::new(st.cells[r][0], st.cells[r][1])))
            .collect();
        Some(Committed {
            tick: st.tick,
            outcome,
            cells,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_committed_state_comes_back_as_it_went() {
        let outcomes = [
            None,
            Some(Outcome::Captured),
            Some(Outcome::Reached),
            Some(Outcome::Timeout),
            Some(Outcome::Stuck),
        ];
        for (i, outcome) in outcomes.into_iter().enumerate() {
            let c = Committed {
                tick: 7 + i as u32,
                outcome,
                cells: vec![
                    (AgentRole::Evader, Cell::new(3, -1)),
                    (AgentRole::Pursuer, Cell::new(250, 30)),
                ],
            };
            assert_eq!(Committed::decode(&c.encode()), Some(c));
        }
        let rover = Committed {
            tick: 1,
            outcome: None,
            cells: vec![(AgentRole::Rover, Cell::new(0, 0))],
        };
        assert_eq!(rover.encode().present, 1);
        let mut bad = rover.encode();
        bad.outcome = 99;
        assert_eq!(Committed::decode(&bad), None);
    }
}
