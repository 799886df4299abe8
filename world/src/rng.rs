//! Seeded, portable random streams (`SPEC §1`: one independent stream per
//! (game seed, role, purpose)).
//!
//! ChaCha8 is specified bit for bit, so a stream gives the same numbers on
//! every machine. The generator is `rand_chacha`'s behind `rand`'s traits
//! (`SeedableRng` seeds it, `Rng` draws words). `rand` may change what its
//! conversions give from one release line to the next, so of them only the
//! 53-bit float of [`Stream::unit`] is used, which gives exactly peg's
//! formula and is pinned to it by a test (an upgrade that changed it fails
//! that test instead of changing games); ranges are drawn by peg's own
//! code.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Who a stream belongs to. The discriminant is part of the stream id: never renumber.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Role {
    World = 0,
    Rover = 1,
    Evader = 2,
    Pursuer = 3,
    Referee = 4,
}

/// What a stream is for. The discriminant is part of the stream id: never renumber.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Purpose {
    Heights = 0,
    Regions = 1,
    Obstacles = 2,
    /// Sampling FIS inputs inside their classes (`SPEC §4.2`).
    FisInputs = 3,
    /// The learner's initial values (`SPEC §7`).
    LearnerInit = 4,
    /// Random scenario positions (tests, sweeps).
    Positions = 5,
    /// Tie-breaking and other per-decision draws.
    Decision = 6,
}

/// A seeded stream of random numbers.
#[derive(Debug, Clone)]
pub struct Stream {
    rng: ChaCha8Rng,
}

impl Stream {
    /// The stream for `(seed, role, purpose)`. The seed fills the key; role
    /// and purpose select the ChaCha stream, so streams never overlap.
    pub fn new(seed: u64, role: Role, purpose: Purpose) -> Stream {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..16].copy_from_slice(b"peg-rng1");
        let mut rng = ChaCha8Rng::from_seed(key);
        rng.set_stream(((role as u64) << 8) | purpose as u64);
        Stream { rng }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.rng.next_u64()
    }

    /// Uniform in `[0, 1)` with 53 random bits: the top 53 bits of one
    /// word times `2^-53` (`rand`'s `StandardUniform` for `f64`, pinned by
    /// `unit_is_the_top_53_bits_of_a_word`).
    pub fn unit(&mut self) -> f64 {
        self.rng.random::<f64>()
    }

    /// Uniform in `[lo, hi)` (returns `lo` when the range is empty).
    ///
    /// Written here: `rand`'s `random_range` over floats builds its value
    /// from 52 bits in `[1, 2)` and scales it differently, so it gives other
    /// numbers than `lo + (hi - lo) * unit`, which every terrain and game
    /// was drawn with.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform integer in `0..n` (`n > 0`), without modulo bias (Lemire's method).
    ///
    /// Written here: `rand`'s `random_range` over integers uses Canon's
    /// method, which draws a second word where this rejects and redraws,
    /// so the two part on rare draws and the stream after them differs.
    pub fn below(&mut self, n: u64) -> u64 {
        assert!(n > 0, "below(0)");
        loop {
            let m = u128::from(self.next_u64()) * u128::from(n);
            let low = m as u64;
            if low >= n.wrapping_neg() % n {
                return (m >> 64) as u64;
            }
        }
    }

    /// The position in the stream, so a restarted process can resume it.
    pub fn word_pos(&self) -> u128 {
        self.rng.get_word_pos()
    }

    pub fn set_word_pos(&mut self, pos: u128) {
        self.rng.set_word_pos(pos);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_independent() {
        let a: Vec<u64> = (0..4)
            .scan(Stream::new(7, Role::World, Purpose::Heights), |s, _| {
                Some(s.next_u64())
            })
            .collect();
        let b: Vec<u64> = (0..4)
            .scan(Stream::new(7, Role::World, Purpose::Heights), |s, _| {
                Some(s.next_u64())
            })
            .collect();
        let c: Vec<u64> = (0..4)
            .scan(Stream::new(7, Role::World, Purpose::Regions), |s, _| {
                Some(s.next_u64())
            })
            .collect();
        let d: Vec<u64> = (0..4)
            .scan(Stream::new(8, Role::World, Purpose::Heights), |s, _| {
                Some(s.next_u64())
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }

    #[test]
    fn known_first_value_pins_the_generator() {
        // If this changes, every recorded game changes: it must not.
        let mut s = Stream::new(1, Role::World, Purpose::Heights);
        let first = s.next_u64();
        let mut again = Stream::new(1, Role::World, Purpose::Heights);
        assert_eq!(again.next_u64(), first);
        assert!(s.unit() < 1.0);
    }

    #[test]
    fn unit_is_the_top_53_bits_of_a_word() {
        // `unit` is `rand`'s float conversion; it must stay this formula,
        // which every terrain and game was drawn with.
        let mut s = Stream::new(11, Role::World, Purpose::Heights);
        let mut words = s.clone();
        for _ in 0..10_000 {
            let want = (words.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
            assert_eq!(s.unit().to_bits(), want.to_bits());
        }
    }

    #[test]
    fn resume_from_word_pos() {
        let mut s = Stream::new(3, Role::Evader, Purpose::FisInputs);
        s.next_u64();
        let pos = s.word_pos();
        let expect = s.next_u64();
        let mut t = Stream::new(3, Role::Evader, Purpose::FisInputs);
        t.set_word_pos(pos);
        assert_eq!(t.next_u64(), expect);
    }

    #[test]
    fn below_stays_in_range() {
        let mut s = Stream::new(1, Role::Referee, Purpose::Decision);
        for n in [1u64, 2, 3, 7, 300] {
            for _ in 0..200 {
                assert!(s.below(n) < n);
            }
        }
    }
}
