//! The agent's *known map*, the grid both least-cost searches run over:
//! every cell of the metazones the agent has seen (`SPEC §3`), with its
//! true region and obstacle, the cells it marked no-go (wetting,
//! `SPEC §6.5`), and every other cell assumed go (the freespace
//! assumption). Off-grid cells, no-go cells and obstacles are impassable
//! (`SPEC §1`, `§2`). Used by the `dstar` policy's D* Lite
//! (`crate::policy::dstar`) and by the fuzzy agent's route
//! (`crate::route`); it owns the map and its costs, never a search.
//!
//! Costs are integers, so that equal paths have equal costs whatever order
//! they were found in: entering a go cell costs 10, slow-go 20 (the ticks
//! of `SPEC §6.6`, times 10), plus a penalty per known obstacle whose
//! radius covers the cell, plus 1 for a diagonal move (among paths of equal
//! ticks, the one with fewer diagonals is shorter, `SPEC §6.6` Euclidean
//! length).
//!
//! Restarts (`docs/processes.md`, "Restarts"): the known map is the union
//! of the metazones around the cells the agent decided on, which are the
//! keys of `Memory::visits`, and of its own no-go marks, so a restored
//! agent rebuilds it from its `AgentState` ([`KnownMap::rebuild`]).

use crate::agent::Memory;
use crate::window::{METAZONE_RADIUS, Window};
use peg_world::{Cell, Move, ObstacleType, Region};

/// Entering a go cell (one tick, `SPEC §6.6`), in cost units.
pub const GO_COST: u32 = 10;
/// Entering a slow-go cell (two ticks).
pub const SLOW_GO_COST: u32 = 20;
/// A diagonal move's extra cost: same ticks, longer path.
pub const DIAGONAL_COST: u32 = 1;
/// Cells within this Chebyshev distance of a known obstacle cost more to
/// enter, for the `dstar` policy: the smallest separation radius of
/// `SPEC §6.2`, and the most common (of the radii a fuzzy rover and evader
/// gave the obstacles they met on the default terrain, 62 % were 1, 34 %
/// 2, 5 % 3).
pub const SEPARATION: i32 = 1;
/// The extra cost of entering a cell per known obstacle within
/// [`SEPARATION`], for the `dstar` policy: one go tick, so the plan takes a
/// detour of up to one step to keep a violation (`SPEC §6.6`) off its path.
pub const PENALTY: u32 = 10;

/// An impassable cell's cost, and an unknown cost-to-goal.
pub(crate) const INF: u32 = u32::MAX;

/// What the known map holds of a cell.
pub(crate) const UNKNOWN: u8 = 0;
const GO: u8 = 1;
const SLOW_GO: u8 = 2;
pub(crate) const BLOCKED: u8 = 3;

/// The empty rectangle of [`KnownMap::rough`].
const NO_ROUGH: (i32, i32, i32, i32) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);

/// The consistent heuristic of both searches between two cells:
/// 9 x Chebyshev + Manhattan, which is 10 per straight and 11 per diagonal
/// step of an open path, the least costs of those steps. A metric, so the
/// key modifier of D* Lite keeps keys lower bounds when the agent moves,
/// and exact along a path of plain go cells.
pub(crate) fn heuristic(a: Cell, b: Cell) -> u32 {
    let (dx, dy) = ((a.x - b.x).unsigned_abs(), (a.y - b.y).unsigned_abs());
    9u32.saturating_mul(dx.max(dy))
        .saturating_add(dx.saturating_add(dy))
}

/// The known map on dense per-cell arrays, allocated at the first decision
/// (zeroed memory: pages are touched only where the agent looks).
pub(crate) struct KnownMap {
    pub(crate) width: i32,
    pub(crate) height: i32,
    pub(crate) known: Vec<u8>,
    /// What entering the cell costs above a go step ([`GO_COST`]): the
    /// slow-go surcharge in the low bits and the number of known radii
    /// covering it above [`RADII_SHIFT`] (each costs the penalty);
    /// [`INF`] when impassable. One array, read once per neighbour on the
    /// searches' hot path; zero (plain) in untouched, zeroed pages.
    extra: Vec<u32>,
    /// Cells whose cost to enter changed since [`KnownMap::take_changed`].
    changed: Vec<usize>,
    /// The least rectangle holding every cell that is not plain
    /// ([`KnownMap::is_plain`]): `(min_x, min_y, max_x, max_y)`, empty
    /// (min above max) while every cell is.
    rough: (i32, i32, i32, i32),
    /// The separation radius the costs give obstacles of type 1 and 2.
    radii: [i32; 2],
    /// The extra cost per obstacle whose radius covers a cell, read when a
    /// cost is: the route may change it between searches
    /// ([`KnownMap::set_penalty`]).
    penalty: u32,
    /// Known enterable cells, and those of them inside some radius
    /// ([`KnownMap::coverage`]).
    enterable: u32,
    covered: u32,
    /// The centre of the last metazone [`KnownMap::observe`] added: every
    /// cell of that metazone is known.
    last_centre: Option<Cell>,
}

/// In [`KnownMap::extra`], the count of covering radii sits above the
/// slow-go surcharge: `count << RADII_SHIFT | surcharge`.
const RADII_SHIFT: u32 = 16;
const SURCHARGE_MASK: u32 = (1 << RADII_SHIFT) - 1;

impl Default for KnownMap {
    /// No grid yet, the `dstar` policy's costs: [`KnownMap::ensure`]
    /// allocates at the first decision.
    fn default() -> KnownMap {
        KnownMap::with_costs([SEPARATION; 2], PENALTY)
    }
}

impl std::fmt::Debug for KnownMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KnownMap")
            .field("grid", &(self.width, self.height))
            .field(
                "known",
                &self.known.iter().filter(|k| **k != UNKNOWN).count(),
            )
            .finish_non_exhaustive()
    }
}

impl KnownMap {
    /// A map whose costs give obstacles of type 1 and 2 the separation
    /// radii `radii` and charge `penalty` per obstacle whose radius covers
    /// a cell.
    pub(crate) fn with_costs(radii: [i32; 2], penalty: u32) -> KnownMap {
        KnownMap {
            width: 0,
            height: 0,
            known: Vec::new(),
            extra: Vec::new(),
            changed: Vec::new(),
            rough: NO_ROUGH,
            radii,
            penalty,
            enterable: 0,
            covered: 0,
            last_centre: None,
        }
    }

    /// Allocates the arrays for the window's grid; `true` when it did (a
    /// new grid: every search over the old one is void).
    pub(crate) fn ensure(&mut self, w: &Window<'_>) -> bool {
        let (gw, gh) = w.grid_size();
        let (gw, gh) = (
            gw.min(i32::MAX as u32) as i32,
            gh.min(i32::MAX as u32) as i32,
        );
        if (gw, gh) == (self.width, self.height) {
            return false;
        }
        let n = gw as usize * gh as usize;
        *self = KnownMap {
            width: gw,
            height: gh,
            known: vec![UNKNOWN; n],
            extra: vec![0; n],
            changed: Vec::with_capacity(1024),
            ..KnownMap::with_costs(self.radii, self.penalty)
        };
        true
    }

    /// One decision's look: [`KnownMap::ensure`] (whose answer it
    /// returns), then the metazone of `w` added, or after a restore the
    /// whole map rebuilt from `rebuild`.
    pub(crate) fn look(&mut self, w: &Window<'_>, rebuild: Option<&Memory>) -> bool {
        let fresh = self.ensure(w);
        match rebuild {
            Some(memory) => self.rebuild(memory, w),
            None => self.observe(w),
        }
        fresh
    }

    /// The number of cells of the grid.
    pub(crate) fn len(&self) -> usize {
        self.known.len()
    }

    pub(crate) fn index(&self, c: Cell) -> Option<usize> {
        (c.x >= 0 && c.y >= 0 && c.x < self.width && c.y < self.height)
            .then(|| c.y as usize * self.width as usize + c.x as usize)
    }

    pub(crate) fn cell(&self, i: usize) -> Cell {
        let w = self.width as usize;
        Cell::new((i % w) as i32, (i / w) as i32)
    }

    /// The nearest cell of the grid (an aim point may lie beyond the edge).
    pub(crate) fn clamp(&self, c: Cell) -> Cell {
        Cell::new(
            c.x.clamp(0, (self.width - 1).max(0)),
            c.y.clamp(0, (self.height - 1).max(0)),
        )
    }

    /// Adds the cells of the metazone `w` to the known map, noting every
    /// cell whose cost to enter changed. Every cell of the metazone around
    /// the centre of the last call is known already, so after a step of
    /// one cell only the new row and column are read (some 29 cells of
    /// 225), in the same row-major order as the whole metazone would be:
    /// the same cells are added in the same order.
    pub(crate) fn observe(&mut self, w: &Window<'_>) {
        let c = w.centre();
        let r = METAZONE_RADIUS;
        let last = self.last_centre.replace(c);
        match last {
            Some(p) if p.chebyshev(c) <= 1 => {
                for y in c.y - r..=c.y + r {
                    if (y - p.y).abs() > r {
                        for x in c.x - r..=c.x + r {
                            self.observe_cell(w, Cell::new(x, y));
                        }
                    } else if c.x != p.x {
                        // The one cell of the row outside the last metazone.
                        self.observe_cell(w, Cell::new(c.x + r * (c.x - p.x), y));
                    }
                }
            }
            _ => {
                for cell in w.cells(METAZONE_RADIUS) {
                    self.observe_cell(w, cell);
                }
            }
        }
    }

    /// Adds cell `c` of the metazone `w`, if on the grid and not known yet.
    fn observe_cell(&mut self, w: &Window<'_>, c: Cell) {
        let Some(i) = self.index(c) else { return };
        if self.known[i] != UNKNOWN {
            return;
        }
        let obstacle = w.obstacle(c);
        let code = if obstacle.is_some() || !w.is_enterable(c) {
            BLOCKED
        } else if w.region(c) == Region::SlowGo {
            SLOW_GO
        } else {
            GO
        };
        self.known[i] = code;
        match code {
            BLOCKED => self.extra[i] = INF,
            SLOW_GO => self.surcharge(i, SLOW_GO_COST - GO_COST),
            _ => {}
        }
        if code != BLOCKED {
            self.enterable += 1;
            self.covered += u32::from(self.covering_radii(i) != 0);
        }
        if code != GO {
            self.changed.push(i);
            self.roughen(c);
        }
        if let Some(t) = obstacle {
            let r = match t {
                ObstacleType::Type1 => self.radii[0],
                ObstacleType::Type2 => self.radii[1],
            };
            for dy in -r..=r {
                for dx in -r..=r {
                    let o = Cell::new(c.x + dx, c.y + dy);
                    if let Some(j) = self.index(o) {
                        self.cover(j);
                        self.changed.push(j);
                        self.roughen(o);
                    }
                }
            }
        }
    }

    /// Rebuilds the known map from an agent's memory (after a restore):
    /// the metazones around every cell it decided on, then the cells it
    /// marked no-go, as the uninterrupted agent saw and marked them.
    pub(crate) fn rebuild(&mut self, memory: &Memory, w: &Window<'_>) {
        self.known.fill(UNKNOWN);
        self.extra.fill(0);
        self.changed.clear();
        self.rough = NO_ROUGH;
        (self.enterable, self.covered) = (0, 0);
        self.last_centre = None;
        let mut cells: Vec<Cell> = memory.visits.keys().copied().collect();
        cells.sort_unstable_by_key(|c| (c.y, c.x));
        for c in cells {
            self.observe(&w.recentred(c));
        }
        let mut marked: Vec<Cell> = memory.own_no_go.iter().copied().collect();
        marked.sort_unstable_by_key(|c| (c.y, c.x));
        for c in marked {
            self.block(c);
        }
    }

    /// Marks the 9 x 9 around `centre` blocked, all but `keep` (the
    /// agent's wetting, `SPEC §6.5`).
    pub(crate) fn block_around(&mut self, centre: Cell, keep: Option<Cell>) {
        for c in crate::agent::wetted_cells(centre, keep) {
            self.block(c);
        }
    }

    pub(crate) fn block(&mut self, c: Cell) {
        if let Some(i) = self.index(c)
            && self.known[i] != BLOCKED
        {
            if self.known[i] != UNKNOWN {
                self.enterable -= 1;
                self.covered -= u32::from(self.covering_radii(i) != 0);
            }
            self.known[i] = BLOCKED;
            self.extra[i] = INF;
            self.changed.push(i);
            self.roughen(c);
        }
    }

    /// Adds the slow-go surcharge `by` to cell `i` (an impassable cell
    /// stays so).
    fn surcharge(&mut self, i: usize, by: u32) {
        let e = &mut self.extra[i];
        if *e != INF {
            *e += by;
        }
    }

    /// One more known radius covers cell `i` (an impassable cell stays so).
    fn cover(&mut self, i: usize) {
        let e = &mut self.extra[i];
        if *e == INF {
            return;
        }
        let count = *e >> RADII_SHIFT;
        if count == 0 && matches!(self.known[i], GO | SLOW_GO) {
            self.covered += 1;
        }
        // A cell can lie in at most (2 x 3 + 1)^2 = 49 radii of 3 cells.
        *e = ((count + 1).min(SURCHARGE_MASK) << RADII_SHIFT) | (*e & SURCHARGE_MASK);
    }

    /// How many known radii cover passable cell `i`.
    fn covering_radii(&self, i: usize) -> u32 {
        self.extra[i] >> RADII_SHIFT
    }

    /// The known enterable cells and how many of them lie inside some
    /// known radius.
    pub(crate) fn coverage(&self) -> (u32, u32) {
        (self.enterable, self.covered)
    }

    /// The penalty per covering radius.
    pub(crate) fn penalty(&self) -> u32 {
        self.penalty
    }

    /// The penalty per covering radius of the searches to come.
    pub(crate) fn set_penalty(&mut self, penalty: u32) {
        self.penalty = penalty;
    }

    /// Takes cell `c`, no longer plain, into [`KnownMap::rough`].
    fn roughen(&mut self, c: Cell) {
        let r = &mut self.rough;
        *r = (r.0.min(c.x), r.1.min(c.y), r.2.max(c.x), r.3.max(c.y));
    }

    /// Whether every cell of the straight run of `n` moves by `m` from `c`
    /// (`c` itself excluded) is plain. Only the part of the run inside
    /// [`KnownMap::rough`] is read: every cell outside it is plain.
    pub(crate) fn run_is_plain(&self, c: Cell, m: Move, n: u32) -> bool {
        let (dx, dy) = m.delta();
        let (x0, y0, x1, y1) = self.rough;
        // The steps t in 1..=n whose cell lies within [lo, hi] on one axis.
        let span = |p: i32, d: i32, lo: i32, hi: i32| -> (i64, i64) {
            let (p, lo, hi) = (i64::from(p), i64::from(lo), i64::from(hi));
            match d {
                0 if (lo..=hi).contains(&p) => (i64::MIN, i64::MAX),
                0 => (1, 0),
                1 => (lo - p, hi - p),
                _ => (p - hi, p - lo),
            }
        };
        let (ax, bx) = span(c.x, dx, x0, x1);
        let (ay, by) = span(c.y, dy, y0, y1);
        let (from, to) = (ax.max(ay).max(1), bx.min(by).min(i64::from(n)));
        (from..=to).all(|t| {
            let t = t as i32;
            self.index(Cell::new(c.x + t * dx, c.y + t * dy))
                .is_some_and(|i| self.is_plain(i))
        })
    }

    /// The cells whose cost changed since the last call, handed over (the
    /// buffer is given back with [`KnownMap::give_back`]).
    pub(crate) fn take_changed(&mut self) -> Vec<usize> {
        std::mem::take(&mut self.changed)
    }

    /// Returns the buffer of [`KnownMap::take_changed`], emptied.
    pub(crate) fn give_back(&mut self, mut changed: Vec<usize>) {
        changed.clear();
        self.changed = changed;
    }

    /// Forgets which cells changed (a new search reads the whole map).
    pub(crate) fn clear_changed(&mut self) {
        self.changed.clear();
    }

    /// The cost of entering cell `i`; [`INF`] when impassable.
    #[inline]
    pub(crate) fn enter_cost(&self, i: usize) -> u32 {
        match self.extra[i] {
            INF => INF,
            e => GO_COST + (e & SURCHARGE_MASK) + (e >> RADII_SHIFT) * self.penalty,
        }
    }

    /// Whether entering cell `i` costs exactly a go step (no slow-go, no
    /// covering radius, not blocked): the heuristic is exact over such
    /// cells.
    #[inline]
    pub(crate) fn is_plain(&self, i: usize) -> bool {
        self.enter_cost(i) == GO_COST
    }

    /// The cost of the move by `m` onto cell `to`.
    #[inline]
    pub(crate) fn step_cost(&self, m: Move, to: usize) -> u32 {
        let c = self.enter_cost(to);
        let (dx, dy) = m.delta();
        if c == INF || dx == 0 || dy == 0 {
            c
        } else {
            c + DIAGONAL_COST
        }
    }

    /// Cells the known map holds.
    #[cfg(test)]
    pub(crate) fn known_cells(&self) -> usize {
        self.known.iter().filter(|k| **k != UNKNOWN).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use peg_world::Terrain;
    use proptest::prelude::*;

    proptest! {
        /// The clipped scan of a run answers as reading every cell of it,
        /// on maps with a few obstacles, slow-go cells and wetting marks.
        #[test]
        fn run_is_plain_reads_as_a_full_scan(
            cells in proptest::collection::vec((0i32..24, 0i32..24, 0u8..3), 0..6),
            eyes in proptest::collection::vec((0i32..24, 0i32..24), 1..4),
            from in (0i32..24, 0i32..24),
            m in 0usize..8,
            n in 0u32..30,
        ) {
            let t = scattered(24, &cells, false);
            let mut map = KnownMap::with_costs([1, 2], 7);
            for &(x, y) in &eyes {
                let win = Window::new(t.view(), Cell::new(x, y));
                map.ensure(&win);
                map.observe(&win);
            }
            map.block(Cell::new(eyes[0].1, eyes[0].0));
            let (c, m) = (Cell::new(from.0, from.1), Move::ALL[m]);
            // The searches scan runs between two cells of the grid only.
            prop_assume!(fits(&map, c, m, n));
            let mut at = c;
            let full = (0..n).all(|_| {
                at = at.step(m);
                map.index(at).is_some_and(|i| map.is_plain(i))
            });
            prop_assert_eq!(map.run_is_plain(c, m, n), full);
        }
    }

    proptest! {
        /// Observing only the new row and column after a step gives the
        /// map, the counts and the changed cells (in order) that reading
        /// every cell of each metazone gives, along walks of steps, stays
        /// and jumps near the grid's edges.
        #[test]
        fn a_step_reads_the_new_strip_as_the_whole_metazone(
            cells in proptest::collection::vec((0i32..30, 0i32..30, 0u8..3), 0..40),
            start in (0i32..30, 0i32..30),
            walk in proptest::collection::vec((0usize..9, proptest::bool::weighted(0.1)), 1..40),
        ) {
            let t = scattered(30, &cells, true);
            let (mut strip, mut whole) = (KnownMap::with_costs([1, 2], 7), KnownMap::with_costs([1, 2], 7));
            let mut at = Cell::new(start.0, start.1);
            for &(m, jump) in &walk {
                at = if jump {
                    Cell::new((at.x + 11) % 30, (at.y + 7) % 30)
                } else if m == 8 {
                    at
                } else {
                    let n = at.step(Move::ALL[m]);
                    Cell::new(n.x.clamp(0, 29), n.y.clamp(0, 29))
                };
                let win = Window::new(t.view(), at);
                strip.ensure(&win);
                whole.ensure(&win);
                strip.observe(&win);
                whole.last_centre = None;
                whole.observe(&win);
                prop_assert_eq!(&strip.known, &whole.known);
                prop_assert_eq!(&strip.extra, &whole.extra);
                prop_assert_eq!(strip.coverage(), whole.coverage());
                prop_assert_eq!(strip.rough, whole.rough);
                prop_assert_eq!(strip.take_changed(), whole.take_changed());
            }
        }
    }

    /// A flat `side` x `side` terrain with an obstacle (kind 0; of type 1,
    /// or of both types by column with `two_types`), a slow-go cell (1) or
    /// a no-go cell (2) at each of `cells`.
    fn scattered(side: u32, cells: &[(i32, i32, u8)], two_types: bool) -> Terrain {
        let size = (side * side) as usize;
        let (mut regions, mut obst) = (vec![0u8; size], vec![0u8; size]);
        for &(x, y, kind) in cells {
            let i = (y as u32 * side + x as u32) as usize;
            match kind {
                0 => obst[i] = 1 + u8::from(two_types && x % 2 == 1),
                1 => regions[i] = 4,
                _ => regions[i] = 8,
            }
        }
        Terrain::from_layers(side, side, vec![0.5; size], regions, obst).unwrap()
    }

    /// Whether every cell of the run lies on the grid.
    fn fits(map: &KnownMap, c: Cell, m: Move, n: u32) -> bool {
        let (dx, dy) = m.delta();
        let end = Cell::new(c.x + dx * n as i32, c.y + dy * n as i32);
        map.index(end).is_some()
    }
}
