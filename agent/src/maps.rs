//! Mental maps (`SPEC §6.2`) and their fusion (`SPEC §6.3`): 9 x 9 grids of
//! utility in [0, 1] centred on the agent, higher is better. Index
//! `(dy + 4) * 9 + (dx + 4)`, the order of `Window::cells(4)`.

use crate::fuzzy::systems;
use crate::window::{PERCEPT_RADIUS, PERCEPT_SIDE};
use nalgebra::Vector2;
use peg_world::Cell;
use peg_world::geometry::heading;
use peg_world::terrain::height_class;

/// Cells of a mental map.
pub const CELLS: usize = PERCEPT_SIDE * PERCEPT_SIDE;

/// A 9 x 9 map of utilities.
pub type Map = [f64; CELLS];

/// The offset of map cell `i` from the agent.
pub fn offset(i: usize) -> (i32, i32) {
    (
        (i % PERCEPT_SIDE) as i32 - PERCEPT_RADIUS,
        (i / PERCEPT_SIDE) as i32 - PERCEPT_RADIUS,
    )
}

/// The map index of the cell at offset `(dx, dy)`, if inside the 9 x 9.
pub fn index(dx: i32, dy: i32) -> Option<usize> {
    let r = PERCEPT_RADIUS;
    ((-r..=r).contains(&dx) && (-r..=r).contains(&dy))
        .then(|| ((dy + r) as usize) * PERCEPT_SIDE + (dx + r) as usize)
}

/// Direction map for one steer angle `phi` (`SPEC §6.2`): a cell whose
/// bearing is in the same direction class as `phi` gets 1, any other
/// `0.5 * max(0, cos(bearing - phi))`. Added into `acc` (the caller
/// averages over obstacles).
pub fn add_direction(acc: &mut Map, phi: f64) {
    let class = systems::ring_position(systems::direction_class(phi));
    let steer = heading(phi);
    for (a, cell) in acc.iter_mut().zip(cell_bearings()) {
        let Some((ring, toward)) = *cell else {
            continue;
        };
        // cos(b - phi) as the dot product of the two unit vectors, so that
        // the cells' bearings are computed once.
        *a += if ring == class {
            1.0
        } else {
            0.5 * toward.dot(&steer).max(0.0)
        };
    }
}

/// A map cell's direction class (its ring position) and the unit vector of
/// its bearing; `None` for the agent's own cell.
type CellBearing = Option<(usize, Vector2<f64>)>;

/// For every cell of the 9 x 9 but the agent's own: the ring position of
/// its bearing's direction class (HW and HW1 are one heading, `SPEC §5.2`)
/// and the bearing's unit vector. The same for every decision, so it is
/// computed once (computing it per decision would double a fuzzy
/// decision's time).
fn cell_bearings() -> &'static [CellBearing; CELLS] {
    static TABLE: std::sync::OnceLock<[CellBearing; CELLS]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|i| {
            let (dx, dy) = offset(i);
            if dx == 0 && dy == 0 {
                return None;
            }
            let b = peg_world::geometry::bearing(f64::from(dx), f64::from(dy));
            Some((
                systems::ring_position(systems::direction_class(b)),
                heading(b),
            ))
        })
    })
}

/// The bearing from `pos` to `c`, [`Cell::bearing_to`] bit for bit, from a
/// table when `c` lies in the 9 x 9 around `pos`: the pursuer's ties take
/// one bearing per cell of the 9 x 9 each decision, an `atan2` each.
#[inline]
pub fn bearing_from(pos: Cell, c: Cell) -> f64 {
    static TABLE: std::sync::OnceLock<[f64; CELLS]> = std::sync::OnceLock::new();
    match index_of(pos, c) {
        Some(i) => TABLE.get_or_init(|| {
            std::array::from_fn(|i| {
                let (dx, dy) = offset(i);
                peg_world::geometry::bearing(f64::from(dx), f64::from(dy))
            })
        })[i],
        None => pos.bearing_to(c),
    }
}

/// Separation radius in cells (Chebyshev) from a separation output
/// (`SPEC §6.2`): s <= 2.5 → 1, s <= 4.5 → 2, else 3.
pub fn separation_radius(s: f64) -> i32 {
    if s <= 2.5 {
        1
    } else if s <= 4.5 {
        2
    } else {
        3
    }
}

/// Separation map (`SPEC §6.2`): each obstacle `(offset, radius)` has
/// weight `1/n`; utility = `1 - min(1, sum of weights of the circles that
/// contain the cell)`.
pub fn separation(circles: &[((i32, i32), i32)], any: bool) -> Map {
    let mut m = [1.0; CELLS];
    if circles.is_empty() {
        return m;
    }
    let w = if any { 1.0 } else { 1.0 / circles.len() as f64 };
    // How many circles contain each cell, each circle counting over its
    // own square only (clipped to the 9 x 9), not every cell testing
    // every circle.
    let mut count = [0u16; CELLS];
    let r9 = PERCEPT_RADIUS;
    for &((ox, oy), r) in circles {
        for dy in oy.saturating_sub(r).max(-r9)..=oy.saturating_add(r).min(r9) {
            for dx in ox.saturating_sub(r).max(-r9)..=ox.saturating_add(r).min(r9) {
                let i = ((dy + r9) as usize) * PERCEPT_SIDE + (dx + r9) as usize;
                count[i] = count[i].saturating_add(1);
            }
        }
    }
    for (u, &k) in m.iter_mut().zip(&count) {
        // `w` added once per containing circle, in turn: the same sum, bit
        // for bit, as summing over the circles that contain the cell.
        let covered: f64 = std::iter::repeat_n(w, usize::from(k)).sum();
        *u = 1.0 - covered.min(1.0);
    }
    m
}

/// Climb map for one obstacle (`SPEC §6.2`): desired height
/// `h* = h_obst / (1 - climb/100)`, clamped to [0, 1]; cells in the class
/// of `h*` get 1, an adjacent class 0.5, else 0. Added into `acc`.
/// `heights[i]` is the height of map cell `i` (0 where unknown).
pub fn add_climb(acc: &mut Map, heights: &[f32; CELLS], h_obst: f32, climb: f64) {
    let denom = 1.0 - climb / 100.0;
    let target = if denom <= 0.0 {
        1.0
    } else {
        (f64::from(h_obst) / denom).clamp(0.0, 1.0)
    };
    let want = height_class(target as f32);
    for (a, &h) in acc.iter_mut().zip(heights) {
        *a += match height_class(h).abs_diff(want) {
            0 => 1.0,
            1 => 0.5,
            _ => 0.0,
        };
    }
}

/// Divides every utility by `n` (averaging maps added together).
pub fn scale(m: &mut Map, n: usize) {
    if n > 1 {
        let k = 1.0 / n as f64;
        m.iter_mut().for_each(|v| *v *= k);
    }
}

/// The maps of one pass, each present or not (`SPEC §6.1`: an output no
/// fired system produced leaves its map out).
#[derive(Debug, Clone, Default)]
pub struct Maps {
    pub direction: Option<Map>,
    pub separation: Option<Map>,
    pub climb: Option<Map>,
    /// Evader only, from FIS4 or FIS5.
    pub probability: Option<Map>,
    /// Learning modes only: the 3 x 3 ranks of the learner (`SPEC §6.2`).
    pub learning: Option<Map>,
}

/// How the evader mixes the probability map into the direction map (`SPEC §6.3`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PursuerMix {
    /// No pursuer intel: the direction map alone.
    None,
    /// Pursuer outside the metazone (FIS4): `0.4 direction + 0.6 probability`.
    Outside,
    /// Pursuer inside (FIS5): the probability map replaces the direction map.
    Inside,
}

impl Maps {
    /// Fuses the present maps with the thesis weights (`SPEC §6.3`),
    /// renormalised over the maps present; the learning map, when present,
    /// weighs `learning_weight` (0.2 in the thesis). Without any map every
    /// cell is 0.
    pub fn fuse(&self, mix: PursuerMix, learning_weight: f64) -> Map {
        let direction = match (mix, self.direction, self.probability) {
            (PursuerMix::Inside, _, Some(p)) => Some(p),
            (PursuerMix::Outside, Some(d), Some(p)) => {
                let mut m = [0.0; CELLS];
                for i in 0..CELLS {
                    m[i] = 0.4 * d[i] + 0.6 * p[i];
                }
                Some(m)
            }
            (PursuerMix::Outside, None, Some(p)) => Some(p),
            (_, d, _) => d,
        };
        let weights: [f64; 4] = if self.learning.is_some() {
            [0.4, 0.2, 0.2, learning_weight]
        } else {
            [0.5, 0.3, 0.2, 0.0]
        };
        let parts = [
            direction.as_ref(),
            self.separation.as_ref(),
            self.climb.as_ref(),
            self.learning.as_ref(),
        ];
        let total: f64 = parts
            .iter()
            .zip(weights)
            .filter(|(p, _)| p.is_some())
            .map(|(_, w)| w)
            .sum();
        let mut fused = [0.0; CELLS];
        if total <= 0.0 {
            return fused;
        }
        for (p, w) in parts.iter().zip(weights) {
            if let Some(m) = p {
                for i in 0..CELLS {
                    fused[i] += w / total * m[i];
                }
            }
        }
        fused
    }
}

/// The map cell of an absolute cell, seen from `centre`.
pub fn index_of(centre: Cell, c: Cell) -> Option<usize> {
    index(c.x - centre.x, c.y - centre.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearings_from_the_table_are_the_computed_ones_bit_for_bit() {
        for pos in [Cell::new(0, 0), Cell::new(-7, 13), Cell::new(299, 5)] {
            for dy in -6..=6 {
                for dx in -6..=6 {
                    let c = Cell::new(pos.x + dx, pos.y + dy);
                    assert_eq!(
                        bearing_from(pos, c).to_bits(),
                        pos.bearing_to(c).to_bits(),
                        "{pos} -> {c}"
                    );
                }
            }
        }
    }

    proptest::proptest! {
        /// The map counted circle by circle is the one summed cell by cell
        /// over the circles that contain it, bit for bit.
        #[test]
        fn separation_counts_as_summing_over_the_containing_circles(
            circles in proptest::collection::vec(((-6i32..=6, -6i32..=6), 0i32..=4), 0..12),
            any: bool,
        ) {
            let fast = separation(&circles, any);
            let w = if any { 1.0 } else { 1.0 / circles.len().max(1) as f64 };
            for (i, &u) in fast.iter().enumerate() {
                let (dx, dy) = offset(i);
                let covered: f64 = circles
                    .iter()
                    .filter(|((ox, oy), r)| (dx - ox).abs().max((dy - oy).abs()) <= *r)
                    .map(|_| w)
                    .sum();
                let slow = if circles.is_empty() { 1.0 } else { 1.0 - covered.min(1.0) };
                proptest::prop_assert_eq!(u.to_bits(), slow.to_bits(), "cell {}", i);
            }
        }
    }

    #[test]
    fn index_and_offset_agree() {
        for i in 0..CELLS {
            let (dx, dy) = offset(i);
            assert_eq!(index(dx, dy), Some(i));
        }
        assert_eq!(index(5, 0), None);
        assert_eq!(offset(0), (-4, -4));
        assert_eq!(offset(40), (0, 0));
    }

    #[test]
    fn direction_map_prefers_the_steer_class() {
        let mut m = [0.0; CELLS];
        add_direction(&mut m, 0.0); // east
        assert_eq!(m[index(4, 0).unwrap()], 1.0);
        assert_eq!(m[index(-4, 0).unwrap()], 0.0, "opposite gets nothing");
        assert!(
            m[index(3, 3).unwrap()] > 0.3 && m[index(3, 3).unwrap()] < 0.4,
            "NE: 0.5 cos 45"
        );
        assert_eq!(m[40], 0.0, "own cell");
        // HW and HW1 are the same heading.
        let mut w = [0.0; CELLS];
        add_direction(&mut w, 180.0);
        assert_eq!(w[index(-4, 0).unwrap()], 1.0);
    }

    #[test]
    fn separation_covers_circles() {
        let m = separation(&[((2, 0), 1), ((-2, 0), 3)], false);
        assert_eq!(m[index(1, 0).unwrap()], 0.0, "inside both");
        assert_eq!(m[index(-4, 0).unwrap()], 0.5, "inside one of two");
        assert_eq!(m[index(4, 4).unwrap()], 1.0, "inside none");
        assert_eq!(separation_radius(2.5), 1);
        assert_eq!(separation_radius(4.4), 2);
        assert_eq!(separation_radius(6.0), 3);
    }

    #[test]
    fn climb_map_rewards_the_desired_class() {
        let mut heights = [0.1f32; CELLS];
        heights[0] = 0.5;
        heights[1] = 0.3;
        let mut m = [0.0; CELLS];
        add_climb(&mut m, &heights, 0.5, 0.0); // h* = 0.5, class 3
        assert_eq!(m[0], 1.0);
        assert_eq!(m[1], 0.5);
        assert_eq!(m[2], 0.0);
        let mut m = [0.0; CELLS];
        add_climb(&mut m, &heights, 0.5, 100.0); // h* clamps to 1, class 5
        assert_eq!(m[0], 0.0);
    }

    #[test]
    fn fusion_renormalises_over_present_maps() {
        let ones = [1.0; CELLS];
        let zeros = [0.0; CELLS];
        let maps = Maps {
            direction: Some(ones),
            separation: Some(zeros),
            ..Maps::default()
        };
        let f = maps.fuse(PursuerMix::None, 0.2);
        assert!((f[0] - 0.5 / 0.8).abs() < 1e-12);
        let maps = Maps {
            direction: Some(zeros),
            probability: Some(ones),
            ..Maps::default()
        };
        assert!((maps.fuse(PursuerMix::Outside, 0.2)[0] - 0.6).abs() < 1e-12);
        assert_eq!(maps.fuse(PursuerMix::Inside, 0.2)[0], 1.0);
        assert_eq!(maps.fuse(PursuerMix::None, 0.2)[0], 0.0);
    }
}
