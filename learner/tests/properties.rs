//! Property tests: every update keeps the table finite (SPEC §7), ranks
//! stay in [0, 1], and no bytes make the value-file reader panic.

use peg_learner::reward::{Better, Candidate, rank_reward};
use peg_learner::values::{self, decode};
use peg_learner::{ACTIONS, Learner, Rates, State};
use proptest::prelude::*;
use std::path::Path;

fn state() -> impl Strategy<Value = State> {
    (0usize..301).prop_map(|i| State::from_index(i).unwrap())
}

fn step() -> impl Strategy<Value = (State, usize, f64, State)> {
    (state(), 0usize..ACTIONS, -10.0f64..=10.0, state())
}

/// A learner from a seed, with the draws of a simple portable generator.
fn learner(rates: Rates, seed: u64) -> Learner {
    let mut x = seed | 1;
    Learner::new_random(rates, move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn updates_keep_the_table_finite(
        seed in any::<u64>(),
        alpha in 0.0f64..=1.0,
        beta in 0.0f64..=1.0,
        steps in prop::collection::vec(step(), 1..2000),
    ) {
        let mut l = learner(Rates::new(alpha, beta).unwrap(), seed);
        for (s, a, r, s2) in steps {
            l.update(s, a, r, s2).unwrap();
        }
        prop_assert!(l.rho().is_finite());
        for row in l.values() {
            for v in row {
                prop_assert!(v.is_finite());
            }
        }
    }

    #[test]
    fn thesis_rates_stay_bounded_over_long_games(
        seed in any::<u64>(),
        steps in prop::collection::vec(step(), 5000..10000),
    ) {
        let mut l = learner(Rates::THESIS, seed);
        for (s, a, r, s2) in steps {
            l.update(s, a, r, s2).unwrap();
        }
        for row in l.values() {
            for v in row {
                prop_assert!(v.is_finite() && v.abs() < 1e6, "{v}");
            }
        }
    }

    #[test]
    fn ranks_are_in_unit_interval_and_order_preserving(
        row in prop::array::uniform8(-5.0f64..5.0),
        s in state(),
    ) {
        let mut table = vec![[0.0; ACTIONS]; 301];
        table[s.index()] = row;
        let l = Learner::from_parts(Rates::THESIS, table, 0.0).unwrap();
        let r = l.ranks(s);
        let sum: f64 = r.iter().sum();
        prop_assert!((sum - 4.0).abs() < 1e-9, "ranks sum to 8 * 0.5: {sum}");
        for a in 0..ACTIONS {
            prop_assert!((0.0..=1.0).contains(&r[a]));
            for b in 0..ACTIONS {
                if row[a] > row[b] { prop_assert!(r[a] > r[b]); }
                if row[a] == row[b] { prop_assert_eq!(r[a], r[b]); }
            }
        }
    }

    #[test]
    fn rank_reward_is_in_range(
        scores in prop::collection::vec((-100.0f64..100.0, any::<bool>()), 8),
        chosen in 0usize..ACTIONS,
        higher in any::<bool>(),
    ) {
        let c: Vec<Candidate> = scores.iter().enumerate()
            .map(|(action, &(score, enterable))| Candidate { action, score, enterable })
            .collect();
        let better = if higher { Better::Higher } else { Better::Lower };
        match rank_reward(&c, chosen, better) {
            Some(v) => {
                prop_assert!(c[chosen].enterable);
                prop_assert!((-1.0..=1.0).contains(&v));
            }
            None => prop_assert!(!c[chosen].enterable),
        }
    }

}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = decode(&bytes, Path::new("x.values"));
        let mut with_magic = values::MAGIC.to_vec();
        with_magic.extend_from_slice(&bytes);
        let _ = decode(&with_magic, Path::new("x.values"));
    }

    #[test]
    fn mutated_files_are_rejected_without_panic(
        seed in any::<u64>(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in prop::option::of(any::<prop::sample::Index>()),
    ) {
        let l = learner(Rates::THESIS, seed);
        let good = values::encode(&l, "scenario-1", "evader").unwrap();
        let mut bytes = good.clone();
        // One change per distinct position, so edits never cancel out.
        let mut changed = std::collections::BTreeMap::new();
        for (i, b) in &edits {
            changed.entry(i.index(bytes.len())).or_insert(b | 1);
        }
        for (i, x) in changed {
            bytes[i] ^= x;
        }
        if let Some(c) = cut {
            bytes.truncate(c.index(bytes.len()));
        }
        prop_assert!(decode(&bytes, Path::new("x.values")).is_err());
    }
}
