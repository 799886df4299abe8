//! Cells, bearings, distances and the eight moves (`SPEC §1`).
//!
//! Directions are `nalgebra` vectors over `(x east, y north)`: [`heading`]
//! turns a bearing into its unit vector and [`bearing_of`] a vector back
//! into a bearing, so sums of directions (the circular mean, the fuzzy
//! engine's circular centroid) and projections onto them (the direction
//! map) are vector sums and dot products.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// A cell of the grid. `x` grows east, `y` grows north (`SPEC §1`).
///
/// Coordinates are signed so that cells just off the grid can be named (they
/// behave as no-go); a valid cell has `0 <= x < W` and `0 <= y < H`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(from = "[i32; 2]", into = "[i32; 2]")]
pub struct Cell {
    pub x: i32,
    pub y: i32,
}

impl From<[i32; 2]> for Cell {
    fn from([x, y]: [i32; 2]) -> Self {
        Cell { x, y }
    }
}

impl From<Cell> for [i32; 2] {
    fn from(c: Cell) -> Self {
        [c.x, c.y]
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

impl Cell {
    #[inline]
    pub const fn new(x: i32, y: i32) -> Self {
        Cell { x, y }
    }

    /// The neighbour reached by `m`.
    #[inline]
    pub const fn step(self, m: Move) -> Cell {
        let (dx, dy) = m.delta();
        Cell {
            x: self.x + dx,
            y: self.y + dy,
        }
    }

    /// Chebyshev distance: "inside an `n x n` zone" is `chebyshev <= (n-1)/2` (`SPEC §1`).
    #[inline]
    pub fn chebyshev(self, o: Cell) -> i32 {
        (self.x - o.x).abs().max((self.y - o.y).abs())
    }

    /// The cell as a vector `(x, y)` (exact: coordinates are `i32`).
    #[inline]
    pub fn vector(self) -> Vector2<f64> {
        Vector2::new(f64::from(self.x), f64::from(self.y))
    }

    /// The cell nearest to `self + v`: each coordinate of `v` rounded half
    /// away from zero.
    #[inline]
    pub fn offset(self, v: Vector2<f64>) -> Cell {
        Cell {
            x: self.x + v.x.round() as i32,
            y: self.y + v.y.round() as i32,
        }
    }

    /// Euclidean distance in cells (`SPEC §1`).
    pub fn distance(self, o: Cell) -> f64 {
        (o.vector() - self.vector()).norm()
    }

    /// Bearing from `self` to `o` in degrees, in `(-180, 180]`; 0 = east,
    /// 90 = north (`SPEC §1`). The bearing of a cell to itself is 0.
    pub fn bearing_to(self, o: Cell) -> f64 {
        bearing_of(&(o.vector() - self.vector()))
    }

    /// The move that takes `self` to the Moore neighbour `o`, if it is one.
    pub fn move_to(self, o: Cell) -> Option<Move> {
        Move::ALL.into_iter().find(|m| self.step(*m) == o)
    }
}

/// `atan2(dy, dx)` in degrees, folded into `(-180, 180]` (`SPEC §1`).
///
/// `atan2` of the raw components, not nalgebra's `UnitComplex::angle`,
/// which normalises the vector first and can move the last bit of the
/// angle: bearings decide direction classes and octants.
pub fn bearing(dx: f64, dy: f64) -> f64 {
    let d = dy.atan2(dx).to_degrees();
    if d <= -180.0 { d + 360.0 } else { d }
}

/// The bearing of the direction `v`, as [`bearing`]; 0 for the zero vector.
#[inline]
pub fn bearing_of(v: &Vector2<f64>) -> f64 {
    bearing(v.x, v.y)
}

/// The unit vector of the bearing `deg` (`SPEC §1`): `(cos, sin)`, east is
/// `(1, 0)` and north `(0, 1)`.
#[inline]
pub fn heading(deg: f64) -> Vector2<f64> {
    let (sin, cos) = deg.to_radians().sin_cos();
    Vector2::new(cos, sin)
}

/// Wraps any angle in degrees into `(-180, 180]`.
pub fn wrap_degrees(a: f64) -> f64 {
    let mut r = a % 360.0;
    if r > 180.0 {
        r -= 360.0;
    } else if r <= -180.0 {
        r += 360.0;
    }
    r
}

/// One of the 8 Moore moves, in the fixed action order of `SPEC §1`
/// (`E, NE, N, NW, W, SW, S, SE` = indices 0..7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Move {
    E = 0,
    NE = 1,
    N = 2,
    NW = 3,
    W = 4,
    SW = 5,
    S = 6,
    SE = 7,
}

impl Move {
    /// All moves in action order.
    pub const ALL: [Move; 8] = [
        Move::E,
        Move::NE,
        Move::N,
        Move::NW,
        Move::W,
        Move::SW,
        Move::S,
        Move::SE,
    ];

    /// The action index (0..7) the learner sees.
    pub const fn index(self) -> usize {
        self as usize
    }

    pub fn from_index(i: usize) -> Option<Move> {
        Move::ALL.get(i).copied()
    }

    /// `(dx, dy)` with `y` growing north.
    #[inline]
    pub const fn delta(self) -> (i32, i32) {
        match self {
            Move::E => (1, 0),
            Move::NE => (1, 1),
            Move::N => (0, 1),
            Move::NW => (-1, 1),
            Move::W => (-1, 0),
            Move::SW => (-1, -1),
            Move::S => (0, -1),
            Move::SE => (1, -1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearings_follow_the_spec_conventions() {
        let o = Cell::new(5, 5);
        assert_eq!(o.bearing_to(Cell::new(6, 5)), 0.0);
        assert_eq!(o.bearing_to(Cell::new(5, 6)), 90.0);
        assert_eq!(o.bearing_to(Cell::new(5, 4)), -90.0);
        assert_eq!(o.bearing_to(Cell::new(4, 5)), 180.0);
        assert_eq!(o.bearing_to(Cell::new(6, 6)), 45.0);
    }

    #[test]
    fn moves_are_in_action_order_and_distinct() {
        let o = Cell::new(0, 0);
        for (i, m) in Move::ALL.iter().enumerate() {
            assert_eq!(m.index(), i);
            let n = o.step(*m);
            assert_eq!(o.chebyshev(n), 1);
            assert_eq!(o.move_to(n), Some(*m));
            // Action i points at bearing 45 * i (wrapped).
            assert!((o.bearing_to(n) - wrap_degrees(45.0 * i as f64)).abs() < 1e-12);
        }
    }

    #[test]
    fn headings_and_bearings_invert_each_other() {
        for i in 0..8 {
            let b = wrap_degrees(45.0 * f64::from(i));
            let v = heading(b);
            assert!((v.norm() - 1.0).abs() < 1e-15);
            assert!((bearing_of(&v) - b).abs() < 1e-12, "{b}");
        }
        assert_eq!(heading(0.0), Vector2::new(1.0, 0.0));
        assert_eq!(bearing_of(&Vector2::zeros()), 0.0);
        assert_eq!(bearing_of(&Vector2::new(-1.0, -0.0)), 180.0);
        assert_eq!(Cell::new(5, 5).offset(heading(90.0) * 3.0), Cell::new(5, 8));
        assert_eq!(Cell::new(0, 0).distance(Cell::new(3, -4)), 5.0);
    }

    #[test]
    fn wrap_degrees_lands_in_half_open_range() {
        assert_eq!(wrap_degrees(-180.0), 180.0);
        assert_eq!(wrap_degrees(540.0), 180.0);
        assert_eq!(wrap_degrees(-190.0), 170.0);
        assert_eq!(wrap_degrees(0.0), 0.0);
    }
}
