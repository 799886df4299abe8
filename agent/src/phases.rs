//! Where a decision's time goes: an optional clock the decision laps at
//! the boundaries of its phases (`Agent::set_phase_timing`), for the
//! decision bench's breakdown (`docs/performance.md`, "Phases of a
//! decision"). Off by default: a lap is then one branch on a `bool`, so
//! the games and their hashes do not depend on it, and nothing allocates.

use std::cell::Cell;
use std::time::Instant;

/// The phases of one decision, in the order it runs them. A lap charges
/// the time since the previous lap to the phase it names, so each phase
/// includes the bookkeeping just before it (a system's phase includes
/// drawing its inputs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The arrival in memory, the aim and the learning state.
    Observe,
    /// The route over the known map (`decision.route = "memory"`).
    Route,
    /// Wetting's check of the 9 x 9 and the obstacles collected.
    Wetting,
    /// The metazone's and the percept zone's measures (`SPEC §4`).
    Perception,
    /// The five fuzzy systems, each with its inputs drawn.
    Fis1,
    Fis2,
    Fis3,
    Fis4,
    Fis5,
    /// Building the direction, separation, climb and probability maps.
    Maps,
    /// Fusing them (`SPEC §6.3`).
    Fusion,
    /// The forbidden mask, pass 1's temporary destination and pass 2's
    /// choice among the 3 x 3 (and the greedy step's).
    Choice,
    /// Learning's update and the decision's delta, after the move.
    Learning,
}

impl Phase {
    /// Every phase, in [`Phase`]'s order.
    pub const ALL: [Phase; 13] = [
        Phase::Observe,
        Phase::Route,
        Phase::Wetting,
        Phase::Perception,
        Phase::Fis1,
        Phase::Fis2,
        Phase::Fis3,
        Phase::Fis4,
        Phase::Fis5,
        Phase::Maps,
        Phase::Fusion,
        Phase::Choice,
        Phase::Learning,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Observe => "observe",
            Phase::Route => "route",
            Phase::Wetting => "wetting",
            Phase::Perception => "perception",
            Phase::Fis1 => "FIS1",
            Phase::Fis2 => "FIS2",
            Phase::Fis3 => "FIS3",
            Phase::Fis4 => "FIS4",
            Phase::Fis5 => "FIS5",
            Phase::Maps => "maps",
            Phase::Fusion => "fusion",
            Phase::Choice => "choice",
            Phase::Learning => "learning",
        }
    }

    /// The FIS phase of system `n` (1..=5).
    pub(crate) fn fis(n: usize) -> Phase {
        Phase::ALL[Phase::Fis1 as usize + n.clamp(1, 5) - 1]
    }
}

/// Nanoseconds per phase, summed over the decisions timed.
pub type PhaseTimes = [u64; Phase::ALL.len()];

/// The clock: laps through a shared reference (the systems are fired
/// from `&self` methods), hence the cells.
#[derive(Debug, Default)]
pub(crate) struct PhaseClock {
    on: bool,
    last: Cell<Option<Instant>>,
    ns: [Cell<u64>; Phase::ALL.len()],
}

impl PhaseClock {
    pub(crate) fn set(&mut self, on: bool) {
        self.on = on;
        self.last.set(None);
    }

    /// The start of a decision.
    #[inline]
    pub(crate) fn start(&self) {
        if self.on {
            self.last.set(Some(Instant::now()));
        }
    }

    /// Charges the time since the last lap (or the start) to `phase`.
    #[inline]
    pub(crate) fn lap(&self, phase: Phase) {
        if !self.on {
            return;
        }
        let now = Instant::now();
        if let Some(t) = self.last.get() {
            let slot = &self.ns[phase as usize];
            slot.set(slot.get() + (now - t).as_nanos() as u64);
        }
        self.last.set(Some(now));
    }

    pub(crate) fn times(&self) -> PhaseTimes {
        std::array::from_fn(|i| self.ns[i].get())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clock_that_is_off_charges_nothing() {
        let c = PhaseClock::default();
        c.start();
        c.lap(Phase::Route);
        assert_eq!(c.times(), [0; Phase::ALL.len()]);
    }

    #[test]
    fn laps_charge_the_phase_they_name() {
        let mut c = PhaseClock::default();
        c.set(true);
        c.start();
        std::thread::sleep(std::time::Duration::from_millis(2));
        c.lap(Phase::Fis3);
        let t = c.times();
        assert!(t[Phase::Fis3 as usize] >= 2_000_000, "{t:?}");
        assert_eq!(t.iter().sum::<u64>(), t[Phase::Fis3 as usize]);
        assert_eq!(Phase::fis(3), Phase::Fis3);
        assert_eq!(Phase::ALL[Phase::Learning as usize], Phase::Learning);
    }
}
