//! The state coding of SPEC §7 is a bijection on the 301 designed states:
//! the empty window, the 24 one-obstacle windows and the 276 two-obstacle
//! windows (exhaustive).

use peg_learner::State;
use peg_learner::state::{NEIGHBOURS, neighbour_offset};
use std::collections::BTreeSet;

/// Every designed window: no obstacle, one, or two, as sorted offsets.
fn designed_windows() -> Vec<Vec<(i32, i32)>> {
    let mut w = vec![Vec::new()];
    for k in 0..NEIGHBOURS {
        w.push(vec![neighbour_offset(k)]);
    }
    for k1 in 0..NEIGHBOURS {
        for k2 in k1 + 1..NEIGHBOURS {
            w.push(vec![neighbour_offset(k1), neighbour_offset(k2)]);
        }
    }
    w
}

#[test]
fn coding_is_a_bijection_on_the_designed_states() {
    let windows = designed_windows();
    assert_eq!(windows.len(), 301);
    let mut seen = BTreeSet::new();
    for w in &windows {
        let s = State::from_obstacles(w.iter().copied());
        assert!(seen.insert(s.index()), "{w:?} shares state {}", s.index());
        assert_eq!(&s.obstacles(), w, "inverse of state {}", s.index());
        // Order of the offsets does not matter.
        assert_eq!(State::from_obstacles(w.iter().rev().copied()), s);
    }
    assert_eq!(seen, (0..301).collect());
    for s in State::all() {
        assert_eq!(State::from_obstacles(s.obstacles()), s);
    }
}

#[test]
fn states_follow_the_documented_order() {
    // One obstacle: 1 + k; two: 25 + lexicographic pair index.
    for (i, w) in designed_windows().iter().enumerate() {
        assert_eq!(State::from_obstacles(w.iter().copied()).index(), i);
    }
}

#[test]
fn more_than_two_obstacles_is_state_zero() {
    // Every triple of window cells (2024 of them).
    for a in 0..NEIGHBOURS {
        for b in a + 1..NEIGHBOURS {
            for c in b + 1..NEIGHBOURS {
                let s = State::from_obstacles([a, b, c].map(neighbour_offset));
                assert_eq!(s, State::CLEAR);
            }
        }
    }
    let all: Vec<_> = (0..NEIGHBOURS).map(neighbour_offset).collect();
    assert_eq!(State::from_obstacles(all), State::CLEAR);
}

#[test]
fn centre_and_far_cells_are_ignored() {
    for w in designed_windows() {
        let s = State::from_obstacles(w.iter().copied());
        let noisy = w
            .iter()
            .copied()
            .chain([(0, 0), (3, 0), (-3, 2), (0, 7), (-9, -9)])
            .chain(w.iter().copied());
        assert_eq!(State::from_obstacles(noisy), s);
    }
}

#[test]
fn radii_coding_is_total_in_range_and_a_bijection_per_frame() {
    use peg_learner::state::{absolute_action, relative_action};
    use peg_learner::{ACTIONS, Coding, RADII_STATES};
    assert_eq!(Coding::Radii.states(), RADII_STATES);
    for frame in 0..ACTIONS {
        let mut seen = BTreeSet::new();
        for bits in 0..256u32 {
            let unsafe_moves: [bool; ACTIONS] = std::array::from_fn(|a| bits & (1 << a) != 0);
            let s = State::from_unsafe_moves(unsafe_moves, frame);
            assert!(s.index() < RADII_STATES);
            assert!(seen.insert(s.index()), "frame {frame}: {bits:08b} collides");
            // Bit j of the state is the absolute action frame + j.
            for j in 0..ACTIONS {
                let a = absolute_action(j, frame);
                assert_eq!(s.index() & (1 << j) != 0, unsafe_moves[a]);
                assert_eq!(relative_action(a, frame), j);
            }
        }
        assert_eq!(seen.len(), RADII_STATES);
    }
    // The move towards the target is bit 0 whatever the frame.
    let mut east = [false; ACTIONS];
    east[0] = true;
    assert_eq!(State::from_unsafe_moves(east, 0).index(), 1);
    assert_eq!(State::from_unsafe_moves(east, 2).index(), 1 << 6);
    assert_eq!(
        State::from_radii(0),
        State::from_unsafe_moves([false; ACTIONS], 5)
    );
    assert_eq!(Coding::of_states(301), Some(Coding::Thesis));
    assert_eq!(Coding::of_states(256), Some(Coding::Radii));
    assert_eq!(Coding::of_states(300), None);
}
