//! Observe and orient: the metazone inputs that choose the metarule
//! (`SPEC §4.1`, `§6.1`) and the percept inputs fed to the fuzzy systems
//! (`SPEC §4.2`), in the thesis's `sampled` mode or in `crisp` mode.

use crate::fuzzy::systems;
use crate::window::{METAZONE_RADIUS, PERCEPT_RADIUS, Window};
use peg_world::rng::Stream;
use peg_world::scenario::InputMode;
use peg_world::{Cell, Level};

/// Region trafficability (`SPEC §4.1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Traffic {
    VerySlow,
    Slow,
    Fast,
}

impl Traffic {
    /// `fast` if go cells are more than half; else `slow` if slow-go >= no-go;
    /// else `very slow`. Off-grid cells count as no-go (`SPEC §1`).
    pub fn classify(go: u32, slow_go: u32, no_go: u32) -> Traffic {
        let total = go + slow_go + no_go;
        if 2 * go > total {
            Traffic::Fast
        } else if slow_go >= no_go {
            Traffic::Slow
        } else {
            Traffic::VerySlow
        }
    }

    fn index(self) -> usize {
        match self {
            Traffic::VerySlow => 0,
            Traffic::Slow => 1,
            Traffic::Fast => 2,
        }
    }
}

/// The metazone inputs (`SPEC §4.1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metazone {
    pub clutter_high: bool,
    pub traffic: Traffic,
    /// More than half the (on-grid) cells are below 0.3.
    pub low_peaks_high: bool,
    pub type1: u32,
    pub type2: u32,
}

impl Metazone {
    pub fn observe(w: &Window<'_>, clutter_threshold: u32) -> Metazone {
        let n = w.counts(METAZONE_RADIUS);
        Metazone {
            clutter_high: n.type1 + n.type2 > clutter_threshold,
            traffic: Traffic::classify(n.go, n.slow_go, n.no_go),
            low_peaks_high: 2 * n.low > n.on_grid,
            type1: n.type1,
            type2: n.type2,
        }
    }

    /// The metarule of `SPEC §6.1`: which of FIS1, FIS2, FIS3 fire, as
    /// `[fis1, fis2, fis3]`, and the rule's number (1..=9).
    pub fn metarule(&self) -> (usize, [bool; 3]) {
        let more_type1 = self.type1 > self.type2;
        match (
            self.traffic,
            self.low_peaks_high,
            self.clutter_high,
            more_type1,
        ) {
            (Traffic::Slow | Traffic::VerySlow, _, true, true) => (1, [true, false, true]),
            (Traffic::Slow | Traffic::VerySlow, _, true, false) => (2, [true, true, true]),
            (Traffic::Slow | Traffic::VerySlow, _, false, _) => (3, [true, true, false]),
            (Traffic::Fast, true, true, true) => (4, [false, false, true]),
            (Traffic::Fast, true, true, false) => (5, [false, true, true]),
            (Traffic::Fast, true, false, _) => (6, [false, true, true]),
            (Traffic::Fast, false, true, true) => (7, [true, false, true]),
            (Traffic::Fast, false, true, false) => (8, [true, true, true]),
            (Traffic::Fast, false, false, _) => (9, [true, true, false]),
        }
    }
}

/// The percept-zone measurements shared by every obstacle (`SPEC §4.2`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percept {
    /// 0, 1, 2 = low, medium, high: >= 5 obstacles high, 3..4 medium.
    pub clutter: usize,
    pub traffic: Traffic,
}

impl Percept {
    pub fn observe(w: &Window<'_>) -> Percept {
        let counts = w.counts(PERCEPT_RADIUS);
        let n = counts.type1 + counts.type2;
        let clutter = if n >= 5 {
            2
        } else if n >= 3 {
            1
        } else {
            0
        };
        Percept {
            clutter,
            traffic: Traffic::classify(counts.go, counts.slow_go, counts.no_go),
        }
    }
}

/// Class ranges of `SPEC §4.2` and their centres (the `crisp` value).
const ATTRIBUTE: [(f64, f64); 3] = [(0.0, 4.0), (3.0, 7.0), (6.0, 10.0)];
const CLUTTER: [(f64, f64); 3] = [(0.0, 0.15), (0.075, 0.4375), (0.375, 1.0)];
const TRAFFIC: [(f64, f64); 3] = [(0.0, 5.0), (3.0, 7.0), (5.0, 10.0)];
const ALTITUDE: [(f64, f64); 3] = [(-100.0, 0.0), (-40.0, 40.0), (0.0, 100.0)];

/// The `crisp` value of an attribute class (armour, camouflage,
/// lethality, penetrability): its range's centre, 2, 5 or 8 (`SPEC §4.2`).
pub fn crisp_attribute(l: Level) -> f64 {
    let (lo, hi) = ATTRIBUTE[l.index()];
    0.5 * (lo + hi)
}

/// Turns classes into FIS inputs, drawing from the agent's stream in
/// `sampled` mode (`SPEC §4.2`).
pub struct Inputs<'r> {
    pub mode: InputMode,
    pub rng: &'r mut Stream,
}

impl Inputs<'_> {
    fn class_value(&mut self, (lo, hi): (f64, f64)) -> f64 {
        match self.mode {
            InputMode::Sampled => self.rng.uniform(lo, hi),
            InputMode::Crisp => 0.5 * (lo + hi),
        }
    }

    /// Armour, camouflage, lethality, penetrability.
    pub fn attribute(&mut self, l: Level) -> f64 {
        self.class_value(ATTRIBUTE[l.index()])
    }

    pub fn clutter(&mut self, class: usize) -> f64 {
        self.class_value(CLUTTER[class])
    }

    pub fn trafficability(&mut self, t: Traffic) -> f64 {
        self.class_value(TRAFFIC[t.index()])
    }

    /// Obstacle altitude `(h_agent - h_obst) / h_agent * 100`, clamped to
    /// [-100, 100]. With `h_agent = 0` the obstacle is level (0) or higher
    /// (-100). Its class is the term of highest membership (lower below -20,
    /// higher above 20, same between; `SPEC §5.2`), sampled in its range.
    pub fn altitude(&mut self, h_agent: f32, h_obst: f32) -> f64 {
        let (ha, ho) = (f64::from(h_agent), f64::from(h_obst));
        let crisp = if ha > 0.0 {
            ((ha - ho) / ha * 100.0).clamp(-100.0, 100.0)
        } else if ho > 0.0 {
            -100.0
        } else {
            0.0
        };
        match self.mode {
            InputMode::Crisp => crisp,
            InputMode::Sampled => {
                let class = if crisp <= -20.0 {
                    0
                } else if crisp < 20.0 {
                    1
                } else {
                    2
                };
                self.rng.uniform(ALTITUDE[class].0, ALTITUDE[class].1)
            }
        }
    }

    /// A direction input (target, pursuer): the class of the bearing, then
    /// a value in its term's support (`SPEC §4.2`, `§5.2`).
    pub fn direction(&mut self, bearing: f64) -> f64 {
        match self.mode {
            InputMode::Crisp => bearing,
            InputMode::Sampled => {
                let t = systems::direction_class(bearing);
                systems::sample_in_direction(t, self.rng.unit())
            }
        }
    }

    /// An octant of intel (0 = east, counter-clockwise) as a direction input.
    pub fn octant(&mut self, octant: u8) -> f64 {
        self.direction(octant_bearing(octant))
    }
}

/// The bearing at the centre of an octant (0 = east, counter-clockwise).
pub fn octant_bearing(octant: u8) -> f64 {
    peg_world::geometry::wrap_degrees(45.0 * f64::from(octant % 8))
}

/// The octant of the bearing from `from` to `to` (`SPEC §5.2`, §8 intel).
pub fn octant_of(from: Cell, to: Cell) -> u8 {
    systems::octant(from.bearing_to(to)) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use peg_world::Terrain;
    use peg_world::rng::{Purpose, Role};

    #[test]
    fn trafficability_follows_the_half_rule() {
        assert_eq!(Traffic::classify(113, 112, 0), Traffic::Fast);
        assert_eq!(Traffic::classify(112, 113, 0), Traffic::Slow);
        assert_eq!(Traffic::classify(41, 40, 0), Traffic::Fast);
        assert_eq!(Traffic::classify(40, 20, 21), Traffic::VerySlow);
        assert_eq!(Traffic::classify(40, 21, 20), Traffic::Slow);
    }

    #[test]
    fn metarules_cover_the_table() {
        let m = |traffic, low_peaks_high, clutter_high, type1, type2| Metazone {
            clutter_high,
            traffic,
            low_peaks_high,
            type1,
            type2,
        };
        assert_eq!(
            m(Traffic::Slow, false, true, 5, 4).metarule(),
            (1, [true, false, true])
        );
        assert_eq!(
            m(Traffic::VerySlow, true, true, 4, 5).metarule(),
            (2, [true, true, true])
        );
        assert_eq!(
            m(Traffic::Slow, true, false, 0, 1).metarule(),
            (3, [true, true, false])
        );
        assert_eq!(
            m(Traffic::Fast, true, true, 9, 1).metarule(),
            (4, [false, false, true])
        );
        assert_eq!(
            m(Traffic::Fast, true, true, 1, 9).metarule(),
            (5, [false, true, true])
        );
        assert_eq!(
            m(Traffic::Fast, true, false, 1, 0).metarule(),
            (6, [false, true, true])
        );
        assert_eq!(
            m(Traffic::Fast, false, true, 9, 0).metarule(),
            (7, [true, false, true])
        );
        assert_eq!(
            m(Traffic::Fast, false, true, 4, 5).metarule(),
            (8, [true, true, true])
        );
        assert_eq!(
            m(Traffic::Fast, false, false, 1, 0).metarule(),
            (9, [true, true, false])
        );
    }

    #[test]
    fn metazone_counts_off_grid_as_no_go() {
        // A 10 x 10 all-go terrain seen from its corner: most of the 15 x 15 is off the grid.
        let t = Terrain::from_layers(10, 10, vec![0.1; 100], vec![0; 100], vec![0; 100]).unwrap();
        let m = Metazone::observe(&Window::new(t.view(), Cell::new(0, 0)), 8);
        assert_eq!(m.traffic, Traffic::VerySlow);
        assert!(m.low_peaks_high, "heights are judged on the grid only");
    }

    #[test]
    fn sampled_inputs_stay_in_their_class() {
        let mut rng = Stream::new(1, Role::Rover, Purpose::FisInputs);
        let mut i = Inputs {
            mode: InputMode::Sampled,
            rng: &mut rng,
        };
        for _ in 0..200 {
            let a = i.attribute(Level::High);
            assert!((6.0..10.0).contains(&a));
            let c = i.clutter(1);
            assert!((0.075..0.4375).contains(&c));
            let h = i.altitude(0.5, 0.1); // agent far above: +80, "higher"
            assert!((0.0..100.0).contains(&h));
            let d = i.direction(3.0); // HE
            assert!((-22.5..=22.5).contains(&d), "{d}");
        }
        let mut i = Inputs {
            mode: InputMode::Crisp,
            rng: &mut rng,
        };
        assert_eq!(i.attribute(Level::Low), 2.0);
        assert_eq!(i.altitude(0.5, 0.25), 50.0);
        assert_eq!(i.altitude(0.0, 0.3), -100.0);
        assert_eq!(i.direction(33.0), 33.0);
    }
}
