//! The agent's side of R-learning's state codings (`SPEC §7`,
//! `docs/learning.md`): the thesis's 301 states of the 5 x 5, or the
//! `radii` coding of the moves that step inside a separation radius of
//! the agent's own pass, seen from the target's octant; and the probe,
//! counters that say where the agent's own violations happen (a
//! diagnostic: it never changes a decision).

use crate::agent::Agent;
use crate::window::Window;
use peg_learner::state::{Coding, relative_action};
use peg_learner::{ACTIONS, State};
use peg_world::scenario::StateCoding;
use peg_world::{Cell, Move};

/// The learner's coding for a scenario's `learning.state`.
pub fn coding_of(s: StateCoding) -> Coding {
    match s {
        StateCoding::Thesis => Coding::Thesis,
        StateCoding::Radii => Coding::Radii,
    }
}

/// The action (0..8) whose bearing is nearest the bearing from `pos` to
/// `target`: the frame of the `radii` coding (0, east, when they are one
/// cell). Half-way bearings go counter-clockwise (`round` away from 0).
pub fn frame(pos: Cell, target: Cell) -> usize {
    let octant = (pos.bearing_to(target) / 45.0).round() as i64;
    octant.rem_euclid(ACTIONS as i64) as usize
}

/// Where the agent's own violating moves happen, summed over decisions
/// since the probe was switched on (`Agent::set_probe`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Probe {
    /// Decisions that moved.
    pub moves: u32,
    /// Moves that violated a radius of the agent's own pass (`SPEC §6.6`).
    pub violating: u32,
    /// ... of which the thesis's coding put in state 0 (no obstacle in the
    /// 5 x 5, or 3 or more).
    pub violating_state0: u32,
    /// ... of which every violated obstacle lies outside the 5 x 5.
    pub violating_outside: u32,
    /// ... of which another open move violated nothing.
    pub violating_avoidable: u32,
    /// Moves of any kind in thesis state 0.
    pub moves_state0: u32,
    /// Fuzzy decisions whose pass 2 fused a learning map.
    pub pass2: u32,
    /// ... whose choice differs from pass 2's without the learning map
    /// (the weights of a game without learning).
    pub pass2_changed: u32,
    /// ... where, without the learning map, another open move had the
    /// chosen move's utility (within `TIE`): the role's tie rule decided.
    pub pass2_tied: u32,
    /// ... of those, where the learning map changed the choice.
    pub pass2_tied_changed: u32,
}

impl Agent {
    /// Counts where own violations happen from now on (`None` to stop).
    pub fn set_probe(&mut self, on: bool) {
        self.probe = on.then(Box::default);
    }

    /// The counters since [`Agent::set_probe`].
    pub fn probe(&self) -> Option<Probe> {
        self.probe.as_deref().copied()
    }

    /// The coding of this agent's learner.
    pub(crate) fn coding(&self) -> Coding {
        coding_of(self.cfg.learning_tuning.state)
    }

    /// Whether this agent learns with the `radii` coding.
    pub(crate) fn radii_coding(&self) -> bool {
        self.learner.is_some() && self.coding() == Coding::Radii
    }

    /// The `radii` state on `pos`: the moves whose cell lies inside a
    /// radius of the last pass of this decision (none without a pass),
    /// counted from `self.frame`.
    pub(crate) fn radii_state(&self, pos: Cell) -> State {
        let unsafe_moves = Move::ALL.map(|m| self.violations(pos.step(m)) > 0);
        State::from_unsafe_moves(unsafe_moves, self.frame)
    }

    /// The learning map's utility of each move (`Move::index` order):
    /// the learner's ranks of `state`, each move at its action seen from
    /// `self.frame` (the thesis's coding has frame 0: absolute actions).
    pub(crate) fn learning_ranks(&self, state: State) -> Option<[f64; ACTIONS]> {
        let ranks = self.learner.as_ref()?.ranks(state);
        Some(std::array::from_fn(|a| {
            ranks[relative_action(a, self.frame)]
        }))
    }

    /// The learner's values of `state` for each move (`Move::index`
    /// order), each move at its action seen from `self.frame`.
    pub(crate) fn learned_values(&self, state: State) -> Option<[f64; ACTIONS]> {
        let l = self.learner.as_ref()?;
        Some(std::array::from_fn(|a| {
            l.value(state, relative_action(a, self.frame))
        }))
    }

    /// Probe: one decision that moved by `m` from `pos` with `violations`.
    pub(crate) fn probe_move(&mut self, pos: Cell, m: Move, violations: u32, w: &Window<'_>) {
        if self.probe.is_none() {
            return;
        }
        let state0 = Self::thesis_state(pos, w) == State::CLEAR;
        let next = pos.step(m);
        let (outside, avoidable) = if violations > 0 {
            let outside = self
                .scratch
                .radii
                .iter()
                .filter(|(o, r)| o.chebyshev(next) <= *r)
                .all(|(o, _)| o.chebyshev(pos) > 2);
            let avoidable = Move::ALL
                .iter()
                .map(|&n| pos.step(n))
                .any(|c| c != next && !self.forbidden(w, c) && self.violations(c) == 0);
            (outside, avoidable)
        } else {
            (false, false)
        };
        let p = self.probe.as_deref_mut().expect("probe on");
        p.moves += 1;
        p.moves_state0 += u32::from(state0);
        if violations > 0 {
            p.violating += 1;
            p.violating_state0 += u32::from(state0);
            p.violating_outside += u32::from(outside);
            p.violating_avoidable += u32::from(avoidable);
        }
    }

    /// Probe: pass 2 chose `with`; without the learning map it chooses
    /// `without`, by the role's tie rule if `tied`.
    pub(crate) fn probe_pass2(&mut self, with: Option<Move>, without: Option<Move>, tied: bool) {
        if let Some(p) = self.probe.as_deref_mut() {
            p.pass2 += 1;
            p.pass2_changed += u32::from(with != without);
            p.pass2_tied += u32::from(tied);
            p.pass2_tied_changed += u32::from(tied && with != without);
        }
    }
}
