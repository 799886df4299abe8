//! The fuzzy agent's route (`docs/model.md`, "Departures"): where the two
//! passes aim, and which pass-2 candidates lie inside the reference radius
//! the agent's attributes give an obstacle (`crate::reference`). Not in the
//! thesis, whose agent aims straight at its final target;
//! `decision.route = "straight"` and `decision.avoid = "none"` keep that
//! behaviour.
//!
//! The route is a least-cost path over the agent's known map
//! (`crate::known`), found afresh at every decision by A* from the agent's
//! cell, so that the aim is a pure function of the known map, the cell and
//! the target (what a restored agent needs, `docs/processes.md`). Two
//! things keep that search short (`docs/model.md`, "Route"):
//! - ties between equal estimates go to the cell farther from the start,
//!   so over open ground the search runs down one least-cost path instead
//!   of flooding every equal one;
//! - the heuristic is exact over plain go cells, so the search stops at
//!   the first unseen cell from which a straight-then-diagonal or
//!   diagonal-then-straight path of plain cells runs to the target: that
//!   cell's estimate is its true cost, and it is the least open one.
//!
//! A search that would take more than [`SEARCH_BUDGET`] expansions (the
//! target walled off in the known map) gives up, and the passes aim
//! straight at the target.

use crate::agent::{Agent, Aim};
use crate::known::{INF, KnownMap, heuristic};
use crate::window::{PERCEPT_RADIUS, Window};
use peg_world::scenario::{Avoid, DecisionSettings, RouteScaling};
use peg_world::{Cell, Move, ObstacleType};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The most cells one route search expands: about 50 ms of search (some
/// 0.7 µs a cell measured on the default terrain), past which the known
/// map has walled the target off, or nearly so.
pub const SEARCH_BUDGET: u32 = 1 << 16;

/// Room reserved for the open list and the path walked back.
const OPEN_CAPACITY: usize = 1 << 12;

/// The known map and an A* search over it, on dense per-cell arrays
/// allocated at the first decision (zeroed memory: pages are touched only
/// where the agent looks and searches). A search's cells are valid while
/// their stamp is its generation, so each search starts in O(1).
#[derive(Debug)]
pub(crate) struct RouteFinder {
    pub(crate) map: KnownMap,
    /// Per cell, the generation of the search that reached it (high 32
    /// bits) and its cost from the start (low 32): one read per neighbour.
    node: Vec<u64>,
    /// The move (index into [`Move::ALL`]) that reached the cell.
    from: Vec<u8>,
    generation: u32,
    /// [`open_key`]s, least first: by `f`, ties to the larger cost from
    /// the start, then to the lower cell index.
    open: BinaryHeap<Reverse<u128>>,
    /// The cells from the start to the search's end, walked back.
    path: Vec<usize>,
    /// Cells the last search expanded (0 when none ran).
    pub(crate) expanded: u32,
    /// The first cell of the last path found; `None` when none was.
    pub(crate) next: Option<Cell>,
    /// `decision.route_penalty`, the penalty in sparse clutter, and how
    /// it follows the clutter seen.
    penalty: Penalty,
}

/// The two shapes of a path of least moves between two cells whose cost
/// the heuristic gives exactly when every cell on it is plain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Shape {
    DiagonalFirst,
    StraightFirst,
}

impl RouteFinder {
    /// A route whose costs give obstacles of type 1 and 2 the separation
    /// radii `radii` and charge `penalty` per radius covering a cell.
    pub(crate) fn with_costs(radii: [i32; 2], penalty: Penalty) -> RouteFinder {
        RouteFinder {
            map: KnownMap::with_costs(radii, penalty.base),
            node: Vec::new(),
            from: Vec::new(),
            generation: 0,
            open: BinaryHeap::new(),
            path: Vec::new(),
            expanded: 0,
            next: None,
            penalty,
        }
    }

    /// Allocates the arrays for the window's grid (once) and adds its
    /// metazone to the known map, or rebuilds the known map from `memory`
    /// (after a restore).
    pub(crate) fn look(&mut self, w: &Window<'_>, rebuild: Option<&crate::agent::Memory>) {
        if self.map.look(w, rebuild) {
            let n = self.map.len();
            self.node = vec![0; n];
            self.from = vec![0; n];
            self.generation = 0;
            self.open = BinaryHeap::with_capacity(OPEN_CAPACITY);
            self.path = Vec::with_capacity(OPEN_CAPACITY);
        }
        // Every search starts afresh: no change needs replaying.
        self.map.clear_changed();
        let p = self.penalty.at(self.map.coverage());
        self.map.set_penalty(p);
    }

    /// Cell `i`'s cost from the start in this search; [`INF`] if unreached.
    #[inline]
    fn g(&self, i: usize) -> u32 {
        let n = self.node[i];
        if (n >> 32) as u32 == self.generation {
            n as u32
        } else {
            INF
        }
    }

    #[inline]
    fn set_g(&mut self, i: usize, g: u32) {
        self.node[i] = (u64::from(self.generation) << 32) | u64::from(g);
    }

    /// Where a least-cost path from `start` to `goal` over the known map
    /// is after `horizon` Chebyshev cells (the goal when nearer). `None`
    /// when the known map has no path within [`SEARCH_BUDGET`], when the
    /// goal is known to be impassable, or on the goal.
    pub(crate) fn waypoint(&mut self, start: Cell, goal: Cell, horizon: i32) -> Option<Cell> {
        self.expanded = 0;
        self.next = None;
        let (s, gi) = (self.map.index(start)?, self.map.index(goal)?);
        // No path ends on a cell that cannot be entered; without this the
        // search would expand its whole budget to find that out.
        if s == gi || self.map.enter_cost(gi) == INF {
            return None;
        }
        let (end, shape) = self.search(s, gi)?;
        self.path.clear();
        let mut at = end;
        while at != s {
            self.path.push(at);
            let (dx, dy) = Move::ALL[usize::from(self.from[at])].delta();
            let c = self.map.cell(at);
            at = self.map.index(Cell::new(c.x - dx, c.y - dy))?;
        }
        self.next = match (self.path.last(), shape) {
            (Some(&i), _) => Some(self.map.cell(i)),
            (None, Some(sh)) => sh
                .moves(start, goal)
                .into_iter()
                .find(|&(_, n)| n > 0)
                .map(|(m, _)| start.step(m)),
            (None, None) => Some(goal),
        };
        for &i in self.path.iter().rev() {
            let c = self.map.cell(i);
            if c.chebyshev(start) >= horizon {
                return Some(c);
            }
        }
        if let Some(shape) = shape {
            let mut at = self.map.cell(end);
            for (m, n) in shape.moves(at, goal) {
                for _ in 0..n {
                    at = at.step(m);
                    if at.chebyshev(start) >= horizon {
                        return Some(at);
                    }
                }
            }
        }
        Some(goal)
    }

    /// A* from cell `s` to cell `gi`: the cell it ends on (the goal, or
    /// one whose plain path of `Shape` runs to the goal at the heuristic's
    /// cost) and that shape.
    fn search(&mut self, s: usize, gi: usize) -> Option<(usize, Option<Shape>)> {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.node.fill(0);
            self.generation = 1;
        }
        self.open.clear();
        let goal = self.map.cell(gi);
        self.set_g(s, 0);
        self.open
            .push(Reverse(open_key(heuristic(self.map.cell(s), goal), 0, s)));
        self.expanded = 0;
        while let Some(Reverse(key)) = self.open.pop() {
            let (gu, u) = (!(key >> 32) as u32, key as u32 as usize);
            if gu != self.g(u) {
                continue; // a stale entry: u was reached more cheaply since
            }
            if u == gi {
                return Some((u, None));
            }
            let cu = self.map.cell(u);
            if let Some(shape) = self.plain_shape(cu, goal) {
                return Some((u, Some(shape)));
            }
            self.expanded += 1;
            if self.expanded > SEARCH_BUDGET {
                return None;
            }
            self.expand(u, cu, gu, goal);
        }
        None
    }

    /// Relaxes the moves out of cell `u` (at `cu`), reached at cost `gu`.
    fn expand(&mut self, u: usize, cu: Cell, gu: u32, goal: Cell) {
        let (w, h) = (self.map.width, self.map.height);
        for (k, m) in Move::ALL.into_iter().enumerate() {
            let c = cu.step(m);
            if c.x < 0 || c.y < 0 || c.x >= w || c.y >= h {
                continue;
            }
            let (dx, dy) = m.delta();
            // The neighbour's index by offset: no multiplication per cell.
            let j = (u as isize + dy as isize * w as isize + dx as isize) as usize;
            let cost = self.map.step_cost(m, j);
            if cost == INF {
                continue;
            }
            let gj = gu.saturating_add(cost);
            if gj < self.g(j) {
                self.set_g(j, gj);
                self.from[j] = k as u8;
                let f = gj.saturating_add(heuristic(c, goal));
                self.open.push(Reverse(open_key(f, gj, j)));
            }
        }
    }

    /// Which path of least moves from `c` to `goal` runs over plain cells
    /// only (diagonal steps first, else straight ones first), if either.
    fn plain_shape(&self, c: Cell, goal: Cell) -> Option<Shape> {
        [Shape::DiagonalFirst, Shape::StraightFirst]
            .into_iter()
            .find(|sh| {
                let [(m1, n1), (m2, n2)] = sh.moves(c, goal);
                let (dx, dy) = m1.delta();
                let turn = Cell::new(c.x + dx * n1 as i32, c.y + dy * n1 as i32);
                self.map.run_is_plain(c, m1, n1) && self.map.run_is_plain(turn, m2, n2)
            })
    }
}

/// The share of known enterable cells inside some radius up to which
/// [`RouteScaling::Coverage`] keeps the full penalty: about what the
/// default terrain's obstacles (density 0.02) cover with the default
/// reference radii.
const SPARSE_COVERAGE: f64 = 0.3;

/// The route's penalty per covering radius (`docs/model.md`, "Dense
/// clutter" and "Route penalty"): `decision.route_penalty`,
/// `route_scaling` and `route_exponent`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Penalty {
    pub(crate) base: u32,
    pub(crate) scaling: RouteScaling,
    pub(crate) exponent: u32,
}

impl Penalty {
    /// The curve `decision` sets.
    pub(crate) fn of(decision: &DecisionSettings) -> Penalty {
        Penalty {
            base: decision.route_penalty,
            scaling: decision.route_scaling,
            exponent: decision.route_exponent,
        }
    }

    /// The penalty for a known map of `enterable` cells, `covered` of
    /// them inside a radius: the full `base` while at most
    /// [`SPARSE_COVERAGE`] are, then `base` times the uncovered share
    /// relative to that to the power `exponent` (a quarter uncovered, as
    /// at obstacle density 0.08, with the default 4: a sixtieth). In
    /// sparse clutter a high penalty keeps the route out of every radius
    /// a way around exists for, through ground not yet seen if need be;
    /// in dense clutter that ground is as covered, and the same penalty
    /// sends the agent exploring instead of crossing. Tuned on
    /// default-scenario seeds 1-40 (density 0.02) and 1-20 (0.04, 0.08).
    pub(crate) fn at(self, (enterable, covered): (u32, u32)) -> u32 {
        if self.scaling == RouteScaling::Fixed || enterable == 0 {
            return self.base;
        }
        let uncovered = 1.0 - f64::from(covered) / f64::from(enterable);
        let exponent = i32::try_from(self.exponent).unwrap_or(i32::MAX);
        let g = (uncovered / (1.0 - SPARSE_COVERAGE))
            .powi(exponent)
            .min(1.0);
        (f64::from(self.base) * g).round() as u32
    }
}

/// An open-list entry as one integer, so that the heap compares one key:
/// `f` first, then the larger `g`, then the lower cell index.
#[inline]
fn open_key(f: u32, g: u32, i: usize) -> u128 {
    (u128::from(f) << 64) | (u128::from(!g) << 32) | i as u128
}

impl Shape {
    /// The runs of moves of this shape from `c` to `goal`: `(move, count)`
    /// twice, diagonal and straight in the shape's order (a run of zero
    /// moves where the path has none of that kind).
    fn moves(self, c: Cell, goal: Cell) -> [(Move, u32); 2] {
        let (dx, dy) = (goal.x - c.x, goal.y - c.y);
        let (ax, ay) = (dx.unsigned_abs(), dy.unsigned_abs());
        let unit = |x: i32, y: i32| {
            Cell::new(0, 0)
                .move_to(Cell::new(x, y))
                .unwrap_or(Move::ALL[0])
        };
        let diagonal = (unit(dx.signum(), dy.signum()), ax.min(ay));
        let straight = if ax >= ay {
            (unit(dx.signum(), 0), ax - ay)
        } else {
            (unit(0, dy.signum()), ay - ax)
        };
        match self {
            Shape::DiagonalFirst => [diagonal, straight],
            Shape::StraightFirst => [straight, diagonal],
        }
    }
}

impl Agent {
    /// What the passes aim at: with `decision.route = "memory"`, the cell
    /// where a least-cost path over the agent's known map (the metazones
    /// it has seen and the cells it marked no-go, freespace elsewhere;
    /// cells inside reference radii cost `decision.route_penalty` more)
    /// towards the final target leaves the 9 x 9; the final target itself
    /// when the known map has no path, or with `route = "straight"`.
    pub(crate) fn route_aim(&mut self, pos: Cell, aim: Aim, w: &Window<'_>) -> Aim {
        let Some(route) = self.route.as_deref_mut() else {
            return aim;
        };
        let rebuild = std::mem::take(&mut self.route_rebuild).then_some(&self.memory);
        route.look(w, rebuild);
        let goal = route.map.clamp(aim.target);
        match route.waypoint(pos, goal, PERCEPT_RADIUS) {
            Some(c) => Aim { target: c, ..aim },
            None => aim,
        }
    }

    /// `decision.avoid`: whether pass 2 drops candidate `c` for lying
    /// inside a separation radius (unless every candidate does).
    pub(crate) fn inside_radius(&self, c: Cell) -> bool {
        match self.cfg.decision.avoid {
            Avoid::None => false,
            Avoid::Own => self.violations(c) > 0,
            Avoid::Reference => self.reference_violations(c) > 0,
            Avoid::Route => {
                self.route.as_ref().and_then(|r| r.next) != Some(c)
                    && self.reference_violations(c) > 0
            }
        }
    }

    /// Whether `c` lies inside the reference radius of an obstacle the
    /// window shows (the whole metazone, not only the 9 x 9).
    pub(crate) fn in_seen_radius(&self, w: &Window<'_>, c: Cell) -> bool {
        let [r1, r2] = self.radii;
        let r = r1.max(r2);
        (-r..=r).any(|dy| {
            (-r..=r).any(|dx| {
                let o = Cell::new(c.x + dx, c.y + dy);
                match w.obstacle(o) {
                    Some(ObstacleType::Type1) => o.chebyshev(c) <= r1,
                    Some(ObstacleType::Type2) => o.chebyshev(c) <= r2,
                    None => false,
                }
            })
        })
    }

    /// Obstacles of the 9 x 9 (collected for this decision) whose
    /// reference radius contains `c`.
    pub(crate) fn reference_violations(&self, c: Cell) -> u32 {
        let [r1, r2] = self.radii;
        self.scratch
            .obstacles
            .iter()
            .filter(|(o, t)| {
                let r = match t {
                    ObstacleType::Type1 => r1,
                    ObstacleType::Type2 => r2,
                };
                o.chebyshev(c) <= r
            })
            .count() as u32
    }
}
