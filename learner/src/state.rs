//! The state coding of `SPEC §7`: the 5 x 5 window around the agent,
//! reduced to the positions of at most two obstacles.
//!
//! The 24 non-centre cells of the window are numbered `k = 0..24` in peg's
//! row-major layer order (`ARCHITECTURE.md`, Orientation): window index
//! `i = (dy + 2) * 5 + (dx + 2)`, so row 0 is the **south** row
//! (`dy = -2`) and each row runs west to east; the centre (`i = 12`) is
//! skipped, so `k = i` for `i < 12` and `k = i - 1` for `i > 12`.
//! `k = 0` is `(-2, -2)` (south-west corner), `k = 23` is `(2, 2)`
//! (north-east corner).
//!
//! - no obstacle, or more than two → state 0;
//! - one obstacle at `k` → state `1 + k` (1..=24);
//! - two obstacles at `k1 < k2` → state `25 + p`, `p` the index of the
//!   pair `(k1, k2)` in lexicographic order: `(0,1), (0,2), .., (0,23),
//!   (1,2), ..` (276 pairs, states 25..=300).
//!
//! A second coding, [`Coding::Radii`], is not the thesis's: one bit per
//! move, set when the move's cell lies inside the separation radius of an
//! obstacle the agent's own pass sees, the moves counted from the target's
//! octant ([`State::from_unsafe_moves`]; `docs/learning.md`).

use crate::{ACTIONS, RADII_STATES, STATES};

/// Radius of the state window (5 x 5).
pub const WINDOW_RADIUS: i32 = 2;
/// Side of the state window.
pub const WINDOW_SIDE: i32 = 2 * WINDOW_RADIUS + 1;
/// Non-centre cells of the window.
pub const NEIGHBOURS: usize = 24;
/// Index of the centre in the window's row-major order.
const CENTRE: usize = 12;
/// First two-obstacle state.
const PAIR_BASE: usize = 1 + NEIGHBOURS;

/// How a learner codes its state: which table rows exist.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Coding {
    /// The thesis's 301 states of the 5 x 5 window (`SPEC §7`).
    #[default]
    Thesis,
    /// 256 states: which of the 8 moves, counted counter-clockwise from
    /// the target's octant, step inside a separation radius of the agent's
    /// own pass ([`State::from_radii`]).
    Radii,
}

impl Coding {
    /// Every coding, in the order of their names.
    pub const ALL: [Coding; 2] = [Coding::Thesis, Coding::Radii];

    /// Rows of the value table.
    pub const fn states(self) -> usize {
        match self {
            Coding::Thesis => STATES,
            Coding::Radii => RADII_STATES,
        }
    }

    /// The coding's name, as the scenario key `learning.state` spells it.
    pub const fn name(self) -> &'static str {
        match self {
            Coding::Thesis => "thesis",
            Coding::Radii => "radii",
        }
    }

    /// The coding with this many states, if any.
    pub fn of_states(states: usize) -> Option<Coding> {
        Coding::ALL.into_iter().find(|c| c.states() == states)
    }
}

/// A row of a value table: one of the 301 designed states of `SPEC §7`
/// ([`State::from_obstacles`]), or one of the 256 of the `radii` coding
/// ([`State::from_radii`]). Always below 301.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct State(u16);

impl State {
    /// Number of states of the thesis's coding.
    pub const COUNT: usize = STATES;

    /// The `radii` coding's state: bit `j` of `unsafe_moves` is set when
    /// the move `j` steps counter-clockwise from the target's octant steps
    /// inside a separation radius (so bit 0 is the move towards the
    /// target). The state's index is the mask itself, `0..256`.
    pub fn from_radii(unsafe_moves: u8) -> State {
        State(u16::from(unsafe_moves))
    }

    /// The `radii` state of a decision: `unsafe_moves[a]` tells whether
    /// action `a` (absolute, `ACTION_DELTAS` order) steps inside a
    /// separation radius; `frame` is the action pointing at the target's
    /// octant. Bit `j` is action `(frame + j) mod 8`.
    ///
    /// # Panics
    /// If `frame >= 8`.
    pub fn from_unsafe_moves(unsafe_moves: [bool; ACTIONS], frame: usize) -> State {
        assert!(frame < ACTIONS, "frame {frame} out of 0..8");
        let mask = (0..ACTIONS)
            .filter(|&j| unsafe_moves[(frame + j) % ACTIONS])
            .fold(0u8, |m, j| m | (1 << j));
        State::from_radii(mask)
    }

    /// State 0: no obstacle in the window, or more than two.
    pub const CLEAR: State = State(0);

    /// The state with this index, if `index < 301`.
    pub fn from_index(index: usize) -> Option<State> {
        (index < STATES).then_some(State(index as u16))
    }

    /// The index, `0..301`: the row of the value table.
    pub fn index(self) -> usize {
        usize::from(self.0)
    }

    /// All states in index order.
    pub fn all() -> impl Iterator<Item = State> {
        (0..STATES as u16).map(State)
    }

    /// The state of a window whose obstacle cells are at `offsets` from the
    /// agent (`SPEC §7`). Offsets outside the 5 x 5 and the centre are
    /// ignored; a cell named twice counts once.
    pub fn from_obstacles(offsets: impl IntoIterator<Item = (i32, i32)>) -> State {
        let mut mask: u32 = 0;
        for (dx, dy) in offsets {
            if let Some(k) = neighbour_index(dx, dy) {
                mask |= 1 << k;
            }
        }
        match mask.count_ones() {
            1 => State(1 + mask.trailing_zeros() as u16),
            2 => {
                let k1 = mask.trailing_zeros() as usize;
                let k2 = 31 - mask.leading_zeros() as usize;
                State((PAIR_BASE + pair_index(k1, k2)) as u16)
            }
            _ => State::CLEAR,
        }
    }

    /// The designed window of this state: the obstacle offsets, sorted by
    /// `k` (empty for state 0). The inverse of [`State::from_obstacles`] on
    /// windows with one or two obstacles.
    pub fn obstacles(self) -> Vec<(i32, i32)> {
        let i = self.index();
        if i == 0 {
            Vec::new()
        } else if i < PAIR_BASE {
            vec![neighbour_offset(i - 1)]
        } else {
            let (k1, k2) = pair_of_index(i - PAIR_BASE);
            vec![neighbour_offset(k1), neighbour_offset(k2)]
        }
    }
}

/// Action `a` (absolute) seen from `frame`: `(a - frame) mod 8`.
pub fn relative_action(a: usize, frame: usize) -> usize {
    (a % ACTIONS + ACTIONS - frame % ACTIONS) % ACTIONS
}

/// The absolute action of relative move `j` in `frame`: `(frame + j) mod 8`.
pub fn absolute_action(j: usize, frame: usize) -> usize {
    (frame + j) % ACTIONS
}

/// The number `k` (0..24) of the non-centre window cell at `(dx, dy)`, or
/// `None` for the centre and cells outside the 5 x 5.
pub fn neighbour_index(dx: i32, dy: i32) -> Option<usize> {
    let r = WINDOW_RADIUS;
    if !(-r..=r).contains(&dx) || !(-r..=r).contains(&dy) {
        return None;
    }
    let i = ((dy + r) * WINDOW_SIDE + (dx + r)) as usize;
    match i.cmp(&CENTRE) {
        std::cmp::Ordering::Less => Some(i),
        std::cmp::Ordering::Equal => None,
        std::cmp::Ordering::Greater => Some(i - 1),
    }
}

/// The offset `(dx, dy)` of non-centre cell `k`.
///
/// # Panics
/// If `k >= 24`.
pub fn neighbour_offset(k: usize) -> (i32, i32) {
    assert!(k < NEIGHBOURS, "window cell {k} out of 0..24");
    let i = if k < CENTRE { k } else { k + 1 } as i32;
    (
        i % WINDOW_SIDE - WINDOW_RADIUS,
        i / WINDOW_SIDE - WINDOW_RADIUS,
    )
}

/// Index of the pair `k1 < k2` in lexicographic order: the pairs starting
/// with `j < k1` number `23 + 22 + .. = k1 * (47 - k1) / 2`.
fn pair_index(k1: usize, k2: usize) -> usize {
    debug_assert!(k1 < k2 && k2 < NEIGHBOURS);
    k1 * (2 * NEIGHBOURS - 1 - k1) / 2 + (k2 - k1 - 1)
}

fn pair_of_index(mut p: usize) -> (usize, usize) {
    for k1 in 0..NEIGHBOURS {
        let n = NEIGHBOURS - 1 - k1;
        if p < n {
            return (k1, k1 + 1 + p);
        }
        p -= n;
    }
    unreachable!("pair index out of range")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_numbering_is_row_major_from_the_south() {
        assert_eq!(neighbour_index(-2, -2), Some(0));
        assert_eq!(neighbour_index(2, -2), Some(4));
        assert_eq!(neighbour_index(-2, -1), Some(5));
        assert_eq!(neighbour_index(-1, 0), Some(11));
        assert_eq!(neighbour_index(0, 0), None);
        assert_eq!(neighbour_index(1, 0), Some(12));
        assert_eq!(neighbour_index(2, 2), Some(23));
        assert_eq!(neighbour_index(3, 0), None);
        assert_eq!(neighbour_index(0, -3), None);
        for k in 0..NEIGHBOURS {
            let (dx, dy) = neighbour_offset(k);
            assert_eq!(neighbour_index(dx, dy), Some(k));
        }
    }

    #[test]
    fn examples() {
        assert_eq!(State::from_obstacles([]), State::CLEAR);
        assert_eq!(State::from_obstacles([(-2, -2)]).index(), 1);
        assert_eq!(State::from_obstacles([(2, 2)]).index(), 24);
        assert_eq!(State::from_obstacles([(-2, -2), (-1, -2)]).index(), 25);
        assert_eq!(State::from_obstacles([(-1, -2), (-2, -2)]).index(), 25);
        assert_eq!(State::from_obstacles([(1, 2), (2, 2)]).index(), 300);
        // Centre, outside cells and duplicates are ignored.
        assert_eq!(
            State::from_obstacles([(0, 0), (5, 5), (1, 0), (1, 0)]).index(),
            13
        );
        assert_eq!(
            State::from_obstacles([(1, 0), (0, 1), (-1, 0)]),
            State::CLEAR
        );
    }

    #[test]
    fn pair_index_counts_all_pairs() {
        let mut p = 0;
        for k1 in 0..NEIGHBOURS {
            for k2 in k1 + 1..NEIGHBOURS {
                assert_eq!(pair_index(k1, k2), p);
                assert_eq!(pair_of_index(p), (k1, k2));
                p += 1;
            }
        }
        assert_eq!(p, 276);
        assert_eq!(PAIR_BASE + p, STATES);
    }

    #[test]
    fn from_index_bounds() {
        assert_eq!(State::from_index(300).map(State::index), Some(300));
        assert_eq!(State::from_index(301), None);
        assert_eq!(State::all().count(), 301);
    }
}
