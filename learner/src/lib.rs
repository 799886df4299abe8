//! # peg-learner
//!
//! R-learning for peg agents (`SPEC §7`): the 301-state coding of the
//! 5 x 5 window ([`State`]), the value table and average reward
//! ([`Learner`]), the immediate reward ([`reward`]), the learning map of
//! pass 2 ([`Learner::ranks`], weights in [`LEARNING_WEIGHTS`], `SPEC §6.2`,
//! `SPEC §6.3`) and the versioned, checksummed value files ([`values`]).
//!
//! The crate depends on no other peg crate, so it can be tested on its own.
//! It speaks plain types:
//!
//! - offsets are `(dx, dy)` as `i32` with `y` growing north (`SPEC §1`);
//! - actions are `0..8` in the order `E, NE, N, NW, W, SW, S, SE`
//!   ([`ACTION_DELTAS`], the same order as `peg_world::geometry::Move`);
//! - random numbers come from the caller as a closure returning `f64` in
//!   `[0, 1)` ([`Learner::new_random`]); peg passes
//!   `peg_world::rng::Stream::new(seed, role, Purpose::LearnerInit).unit()`.
//!
//! One learner per agent, fed only what that agent knows: the agent builds
//! the state from its own window, ranks its own candidate moves for the
//! reward, and calls [`Learner::update`] after each move. The crate never
//! decides moves (the agent fuses the learning map) and never runs games.
//!
//! ```
//! use peg_learner::reward::{Better, Candidate, RewardTerms, rank_reward, violation_term};
//! use peg_learner::values::{init_or_load, save, values_path};
//! use peg_learner::{Coding, Rates, State, action_of_delta};
//!
//! # let dir = tempfile::tempdir().unwrap();
//! let path = values_path(dir.path(), "evader");
//! let mut u = 0.0;
//! let draw = || { u = (u + 0.37) % 1.0; u }; // peg: Stream(.., LearnerInit).unit()
//! let (mut learner, _origin) =
//!     init_or_load(&path, "sim3:terrain-digest", "evader", Rates::THESIS, Coding::Thesis, false, draw)?;
//!
//! // Pass 2: the learning map for the current window.
//! let s = State::from_obstacles([(1, 2), (-2, 0)]);
//! let map = learner.ranks(s); // map[a] at offset ACTION_DELTAS[a]
//! assert!(map.iter().all(|v| (0.0..=1.0).contains(v)));
//!
//! // After the move: reward from what the agent knows, then the update.
//! let a = action_of_delta(1, 1).unwrap();
//! let candidates: Vec<Candidate> = (0..8)
//!     .map(|action| Candidate { action, score: action as f64, enterable: true })
//!     .collect(); // score = distance of the neighbour to the final target
//! let r = RewardTerms {
//!     target: rank_reward(&candidates, a, Better::Lower).unwrap(),
//!     violation: violation_term(false),
//!     pursuer: None,
//! }
//! .total();
//! let s_next = State::from_obstacles([(0, 1)]);
//! learner.update(s, a, r, s_next)?;
//!
//! // End of the game.
//! save(&path, &learner, "sim3:terrain-digest", "evader")?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod learner;
pub mod reward;
pub mod state;
pub mod values;

pub use learner::{Learner, PartsError, Rates, RatesError, UpdateError};
pub use state::{Coding, State};
pub use values::{Origin, ValueFileError};

/// Number of actions: the 8 Moore neighbours (`SPEC §1`).
pub const ACTIONS: usize = 8;

/// Number of designed states of the thesis's coding (`SPEC §7`): 1 + 24 + 276.
pub const STATES: usize = 301;

/// Number of states of the `radii` coding ([`Coding::Radii`]): one bit per move.
pub const RADII_STATES: usize = 256;

/// `(dx, dy)` of each action, `y` north, in the action order of `SPEC §1`:
/// `E, NE, N, NW, W, SW, S, SE`.
pub const ACTION_DELTAS: [(i32, i32); ACTIONS] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// The action (0..7) that moves by `(dx, dy)`, if it is a Moore neighbour.
pub fn action_of_delta(dx: i32, dy: i32) -> Option<usize> {
    ACTION_DELTAS.iter().position(|&d| d == (dx, dy))
}

/// Weights of the fused map in pass 2 of a learning mode (`SPEC §6.3`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusionWeights {
    pub direction: f64,
    pub separation: f64,
    pub climb: f64,
    pub learning: f64,
}

/// `SPEC §6.3`, with learning (pass 2): direction 0.4, separation 0.2,
/// climb 0.2, learning 0.2. The learning map is [`Learner::ranks`] laid on
/// the 3 x 3 (action `a` at offset `ACTION_DELTAS[a]`).
pub const LEARNING_WEIGHTS: FusionWeights = FusionWeights {
    direction: 0.4,
    separation: 0.2,
    climb: 0.2,
    learning: 0.2,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_deltas_are_the_eight_neighbours_counter_clockwise_from_east() {
        for (a, &(dx, dy)) in ACTION_DELTAS.iter().enumerate() {
            assert_eq!(action_of_delta(dx, dy), Some(a));
            // Bearing of action a is 45 * a degrees (mod 360).
            let b = f64::from(dy)
                .atan2(f64::from(dx))
                .to_degrees()
                .rem_euclid(360.0);
            assert!((b - 45.0 * a as f64).abs() < 1e-9);
        }
        assert_eq!(action_of_delta(0, 0), None);
        assert_eq!(action_of_delta(2, 0), None);
    }

    #[test]
    fn learning_weights_sum_to_one() {
        let w = LEARNING_WEIGHTS;
        assert!((w.direction + w.separation + w.climb + w.learning - 1.0).abs() < 1e-12);
    }
}
