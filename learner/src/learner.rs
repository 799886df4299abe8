//! The R-learner of `SPEC §7`: a 301 x 8 value table `R(s, a)`, the
//! average ("medium") reward `ρ`, the rates `α` and `β`, the update rule,
//! and the ranks that make the learning map of `SPEC §6.2`.

use crate::{ACTIONS, Coding, State};

/// The learning rates of `SPEC §7`: `α` for the values, `β` for `ρ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    alpha: f64,
    beta: f64,
}

/// Rates outside `[0, 1]` (or not finite).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("learning rate {name} = {value} is outside [0, 1]")]
pub struct RatesError {
    pub name: &'static str,
    pub value: f64,
}

impl Rates {
    /// The thesis's settings (`SPEC §7`): α = 0.3, β = 0.01.
    pub const THESIS: Rates = Rates {
        alpha: 0.3,
        beta: 0.01,
    };

    /// Rates `alpha` and `beta`, each finite and in `[0, 1]`.
    pub fn new(alpha: f64, beta: f64) -> Result<Rates, RatesError> {
        for (name, value) in [("alpha", alpha), ("beta", beta)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(RatesError { name, value });
            }
        }
        // `+ 0.0` turns -0 into 0, so equal rates have equal bits.
        Ok(Rates {
            alpha: alpha + 0.0,
            beta: beta + 0.0,
        })
    }

    pub fn alpha(self) -> f64 {
        self.alpha
    }

    pub fn beta(self) -> f64 {
        self.beta
    }
}

impl Default for Rates {
    fn default() -> Rates {
        Rates::THESIS
    }
}

/// Why an update was refused. The table is unchanged after an error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UpdateError {
    #[error("action {0} is not one of the 8 actions (0..7)")]
    BadAction(usize),
    #[error("immediate reward {0} is not finite")]
    NonFiniteReward(f64),
    #[error("update would make the value table non-finite (state {state}, action {action})")]
    Overflow { state: usize, action: usize },
    #[error("state {state} is not a row of this learner's table ({rows} states)")]
    UnknownState { state: usize, rows: usize },
}

/// Why a table given by parts was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PartsError {
    #[error("value table has {0} states, expected 301 (thesis coding) or 256 (radii coding)")]
    WrongLength(usize),
    #[error("value R({state}, {action}) is not finite")]
    NonFiniteValue { state: usize, action: usize },
    #[error("average reward rho is not finite")]
    NonFiniteRho,
}

/// One agent's R-learner (`SPEC §7`). The table and `ρ` are always finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Learner {
    /// `values[s][a] = R(s, a)`; exactly one row per state of `coding`.
    values: Vec<[f64; ACTIONS]>,
    rho: f64,
    rates: Rates,
    coding: Coding,
}

impl Learner {
    /// A new learner with every `R(s, a)` and `ρ` uniform in `[0, 0.1)`
    /// (`SPEC §7`): `0.1 * draw()` for each value in state-major order
    /// (`R(0,0), R(0,1), .., R(0,7), R(1,0), .., R(300,7)`, 2408 draws),
    /// then one more draw for `ρ`. `draw` returns uniform numbers in
    /// `[0, 1)`; peg passes the agent's `Purpose::LearnerInit` stream
    /// (`Stream::unit`), so the same seed gives the same learner.
    ///
    /// # Panics
    /// If `draw` returns a number outside `[0, 1)`.
    pub fn new_random(rates: Rates, draw: impl FnMut() -> f64) -> Learner {
        Learner::new_random_coded(Coding::Thesis, rates, draw)
    }

    /// [`Learner::new_random`] for a table of `coding`'s states: the same
    /// draws, state-major over its rows, then `ρ`.
    ///
    /// # Panics
    /// If `draw` returns a number outside `[0, 1)`.
    pub fn new_random_coded(
        coding: Coding,
        rates: Rates,
        mut draw: impl FnMut() -> f64,
    ) -> Learner {
        let mut next = || {
            let u = draw();
            assert!((0.0..1.0).contains(&u), "draw() gave {u}, outside [0, 1)");
            0.1 * u
        };
        let mut values = vec![[0.0; ACTIONS]; coding.states()];
        for row in &mut values {
            for v in row.iter_mut() {
                *v = next();
            }
        }
        let rho = next();
        Learner {
            values,
            rho,
            rates,
            coding,
        }
    }

    /// A learner from its parts (as read from a value file); the number
    /// of rows names the coding ([`Coding::of_states`]).
    pub fn from_parts(
        rates: Rates,
        values: Vec<[f64; ACTIONS]>,
        rho: f64,
    ) -> Result<Learner, PartsError> {
        let Some(coding) = Coding::of_states(values.len()) else {
            return Err(PartsError::WrongLength(values.len()));
        };
        for (state, row) in values.iter().enumerate() {
            if let Some(action) = row.iter().position(|v| !v.is_finite()) {
                return Err(PartsError::NonFiniteValue { state, action });
            }
        }
        if !rho.is_finite() {
            return Err(PartsError::NonFiniteRho);
        }
        Ok(Learner {
            values,
            rho,
            rates,
            coding,
        })
    }

    /// Sets `R(s, a)` and `ρ` to the values an [`Learner::update`] left
    /// (a restarted agent's copy, kept by the supervisor, follows the
    /// agent's updates this way). Non-finite values are ignored.
    pub fn set_entry(&mut self, s: State, a: usize, value: f64, rho: f64) {
        if a < ACTIONS && s.index() < self.values.len() && value.is_finite() && rho.is_finite() {
            self.values[s.index()][a] = value;
            self.rho = rho;
        }
    }

    pub fn rates(&self) -> Rates {
        self.rates
    }

    /// The state coding the table's rows follow.
    pub fn coding(&self) -> Coding {
        self.coding
    }

    /// The average reward `ρ`.
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// The table, one row of 8 action values per state.
    pub fn values(&self) -> &[[f64; ACTIONS]] {
        &self.values
    }

    /// `R(s, a)`.
    ///
    /// # Panics
    /// If `a >= 8` or `s` is not a row of the table (a `thesis` state
    /// above 255 given to a `radii` learner); so do the other readers.
    pub fn value(&self, s: State, a: usize) -> f64 {
        self.values[s.index()][a]
    }

    /// `maxR(s) = max_a R(s, a)`.
    pub fn max_value(&self, s: State) -> f64 {
        self.values[s.index()]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The actions whose value equals `maxR(s)`, in action order.
    pub fn greedy_actions(&self, s: State) -> Vec<usize> {
        let max = self.max_value(s);
        (0..ACTIONS)
            .filter(|&a| self.values[s.index()][a] == max)
            .collect()
    }

    /// The learning map of `SPEC §6.2` for state `s`: utility of each of the
    /// 8 moves, in action order. The moves are ranked by `R(s, a)`, best
    /// first; position `p` (0..7) gets `1 - p/7`, so the best gets 1 and the
    /// worst 0. **Ties** (equal values) share the average of their
    /// positions, so the map never depends on the action order: all 8
    /// equal → every move 0.5.
    pub fn ranks(&self, s: State) -> [f64; ACTIONS] {
        let row = &self.values[s.index()];
        let mut out = [0.0; ACTIONS];
        for (a, o) in out.iter_mut().enumerate() {
            let better = row.iter().filter(|&&v| v > row[a]).count();
            let equal = row.iter().filter(|&&v| v == row[a]).count();
            // Positions better..better+equal-1, averaged.
            let mean_pos = better as f64 + (equal as f64 - 1.0) / 2.0;
            *o = 1.0 - mean_pos / (ACTIONS as f64 - 1.0);
        }
        out
    }

    /// The update of `SPEC §7` after taking action `a` in state `s`, with
    /// immediate reward `r`, landing in state `s_next`. With `maxR(s)` and
    /// `maxR(s')` taken before the update:
    ///
    /// - `R(s,a) += α (r − ρ + maxR(s') − R(s,a))`;
    /// - if `a` was greedy (`R(s,a) == maxR(s)` before the update):
    ///   `ρ += β (r − ρ + maxR(s') − maxR(s))`, with the old `ρ`.
    ///
    /// (The thesis tests greediness after updating `R(s,a)`; SPEC §7 tests
    /// it before, as R-learning does: `ρ` learns from non-exploratory steps.)
    ///
    /// Returns whether `ρ` was updated. On error nothing changes.
    pub fn update(
        &mut self,
        s: State,
        a: usize,
        r: f64,
        s_next: State,
    ) -> Result<bool, UpdateError> {
        if a >= ACTIONS {
            return Err(UpdateError::BadAction(a));
        }
        if !r.is_finite() {
            return Err(UpdateError::NonFiniteReward(r));
        }
        let rows = self.values.len();
        if let Some(state) = [s, s_next].iter().map(|s| s.index()).find(|&i| i >= rows) {
            return Err(UpdateError::UnknownState { state, rows });
        }
        let max_s = self.max_value(s);
        let max_next = self.max_value(s_next);
        let old = self.values[s.index()][a];
        let greedy = old == max_s;
        let Rates { alpha, beta } = self.rates;
        let value = old + alpha * (r - self.rho + max_next - old);
        let rho = if greedy {
            self.rho + beta * (r - self.rho + max_next - max_s)
        } else {
            self.rho
        };
        if !value.is_finite() || !rho.is_finite() {
            return Err(UpdateError::Overflow {
                state: s.index(),
                action: a,
            });
        }
        self.values[s.index()][a] = value;
        self.rho = rho;
        Ok(greedy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RADII_STATES, STATES};

    fn constant(v: f64) -> Learner {
        Learner::from_parts(Rates::THESIS, vec![[v; ACTIONS]; STATES], 0.05).unwrap()
    }

    fn st(i: usize) -> State {
        State::from_index(i).unwrap()
    }

    #[test]
    fn rates_are_checked() {
        assert!(Rates::new(0.3, 0.01).is_ok());
        assert!(Rates::new(0.0, 1.0).is_ok());
        let e = Rates::new(1.5, 0.01).unwrap_err();
        assert_eq!(e.to_string(), "learning rate alpha = 1.5 is outside [0, 1]");
        assert!(Rates::new(0.3, f64::NAN).is_err());
        assert_eq!(Rates::new(-0.0, 0.0).unwrap().alpha().to_bits(), 0);
        assert_eq!(Rates::default(), Rates::THESIS);
    }

    #[test]
    fn new_random_draws_values_state_major_then_rho() {
        let mut n = 0u32;
        let l = Learner::new_random(Rates::THESIS, || {
            n += 1;
            f64::from(n % 1000) / 1000.0
        });
        assert_eq!(n as usize, STATES * ACTIONS + 1);
        assert!((l.value(st(0), 0) - 0.1 * 0.001).abs() < 1e-15);
        assert!((l.value(st(0), 7) - 0.1 * 0.008).abs() < 1e-15);
        assert!((l.value(st(1), 0) - 0.1 * 0.009).abs() < 1e-15);
        let last = (STATES * ACTIONS + 1) % 1000;
        assert!((l.rho() - 0.1 * last as f64 / 1000.0).abs() < 1e-15);
        for row in l.values() {
            for &v in row {
                assert!((0.0..0.1).contains(&v));
            }
        }
    }

    #[test]
    #[should_panic(expected = "outside [0, 1)")]
    fn new_random_rejects_bad_draws() {
        let _ = Learner::new_random(Rates::THESIS, || 1.0);
    }

    #[test]
    fn greedy_update_matches_a_hand_computation() {
        let mut l = constant(0.02);
        let s = st(5);
        let s2 = st(40);
        // Make action 3 of s the unique best and s2's best 0.08.
        l.values[5][3] = 0.09;
        l.values[40][6] = 0.08;
        let greedy = l.update(s, 3, 1.5, s2).unwrap();
        assert!(greedy);
        // R = 0.09 + 0.3 (1.5 - 0.05 + 0.08 - 0.09) = 0.09 + 0.3 * 1.44 = 0.522
        assert!((l.value(s, 3) - 0.522).abs() < 1e-12);
        // rho = 0.05 + 0.01 (1.5 - 0.05 + 0.08 - 0.09) = 0.05 + 0.0144
        assert!((l.rho() - 0.0644).abs() < 1e-12);
        // Nothing else moved.
        assert_eq!(l.value(s, 2), 0.02);
        assert_eq!(l.value(s2, 6), 0.08);
    }

    #[test]
    fn non_greedy_update_leaves_rho() {
        let mut l = constant(0.02);
        l.values[5][3] = 0.09;
        let greedy = l.update(st(5), 0, -2.0, st(5)).unwrap();
        assert!(!greedy);
        // maxR(s') is taken before the update: s' = s, max 0.09.
        // R = 0.02 + 0.3 (-2 - 0.05 + 0.09 - 0.02) = 0.02 + 0.3 * -1.98
        assert!((l.value(st(5), 0) - (0.02 - 0.594)).abs() < 1e-12);
        assert_eq!(l.rho(), 0.05);
    }

    #[test]
    fn tied_best_counts_as_greedy() {
        let mut l = constant(0.04);
        assert!(l.update(st(0), 7, 0.0, st(0)).unwrap());
        // rho = 0.05 + 0.01 (0 - 0.05 + 0.04 - 0.04)
        assert!((l.rho() - (0.05 - 0.0005)).abs() < 1e-15);
    }

    #[test]
    fn bad_updates_change_nothing() {
        let mut l = constant(0.04);
        let before = l.clone();
        assert_eq!(
            l.update(st(0), 8, 1.0, st(0)),
            Err(UpdateError::BadAction(8))
        );
        assert!(matches!(
            l.update(st(0), 1, f64::INFINITY, st(0)),
            Err(UpdateError::NonFiniteReward(_))
        ));
        l.values[1][0] = -f64::MAX;
        l.values[2][0] = f64::MAX;
        let before_overflow = l.clone();
        assert_eq!(
            l.update(st(1), 0, 1.0, st(2)),
            Err(UpdateError::Overflow {
                state: 1,
                action: 0
            })
        );
        assert_eq!(l, before_overflow);
        assert_ne!(l, before);
    }

    #[test]
    fn ranks_best_one_worst_zero_linear() {
        let mut l = constant(0.0);
        l.values[3] = [0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.0];
        let r = l.ranks(st(3));
        for (a, v) in r.iter().enumerate() {
            assert!((v - (1.0 - a as f64 / 7.0)).abs() < 1e-12, "{a}: {v}");
        }
        l.values[4] = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
        let r = l.ranks(st(4));
        assert_eq!(r[7], 1.0);
        assert_eq!(r[0], 0.0);
    }

    #[test]
    fn tied_ranks_share_the_average_position() {
        let l = constant(0.3);
        assert_eq!(l.ranks(st(0)), [0.5; ACTIONS]);
        let mut l = constant(0.0);
        // Two tied best (positions 0, 1 → 0.5), rest tied (positions 2..7 → 4.5).
        l.values[9] = [0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let r = l.ranks(st(9));
        let top = 1.0 - 0.5 / 7.0;
        let rest = 1.0 - 4.5 / 7.0;
        for (a, v) in r.iter().enumerate() {
            let want = if a == 1 || a == 4 { top } else { rest };
            assert!((v - want).abs() < 1e-12);
        }
    }

    #[test]
    fn greedy_actions_lists_all_ties() {
        let mut l = constant(0.0);
        l.values[2] = [0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        assert_eq!(l.greedy_actions(st(2)), vec![1, 4]);
        assert_eq!(l.max_value(st(2)), 1.0);
    }

    #[test]
    fn from_parts_checks() {
        assert_eq!(
            Learner::from_parts(Rates::THESIS, vec![[0.0; ACTIONS]; 3], 0.0),
            Err(PartsError::WrongLength(3))
        );
        let mut v = vec![[0.0; ACTIONS]; STATES];
        v[7][2] = f64::NAN;
        assert_eq!(
            Learner::from_parts(Rates::THESIS, v, 0.0),
            Err(PartsError::NonFiniteValue {
                state: 7,
                action: 2
            })
        );
        assert_eq!(
            Learner::from_parts(Rates::THESIS, vec![[0.0; ACTIONS]; STATES], f64::NAN),
            Err(PartsError::NonFiniteRho)
        );
        let radii = Learner::from_parts(Rates::THESIS, vec![[0.0; ACTIONS]; RADII_STATES], 0.0);
        assert_eq!(radii.map(|l| l.coding()), Ok(Coding::Radii));
    }

    #[test]
    fn a_radii_learner_has_256_rows_and_refuses_other_states() {
        let mut n = 0;
        let mut l = Learner::new_random_coded(Coding::Radii, Rates::THESIS, || {
            n += 1;
            0.5
        });
        assert_eq!(n, RADII_STATES * ACTIONS + 1);
        assert_eq!(l.values().len(), 256);
        assert_eq!(l.coding(), Coding::Radii);
        let before = l.clone();
        assert_eq!(
            l.update(State::from_radii(255), 0, 1.0, st(256)),
            Err(UpdateError::UnknownState {
                state: 256,
                rows: 256
            })
        );
        assert_eq!(l, before);
        assert!(l.update(State::from_radii(255), 0, 1.0, st(0)).is_ok());
        assert_eq!(
            Learner::new_random(Rates::THESIS, || 0.5).coding(),
            Coding::Thesis
        );
    }
}
