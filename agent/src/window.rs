//! What an agent may see (`SPEC §3`): its 15 x 15 metazone and nothing
//! else. The decision code gets a [`Window`], never the grid, so partial
//! information is enforced by the type system rather than by discipline.

use peg_world::{Cell, ObstacleType, Region, TerrainView};

/// Half-widths of the three zones of `SPEC §3`.
pub const METAZONE_RADIUS: i32 = 7;
pub const PERCEPT_RADIUS: i32 = 4;
pub const MOVE_RADIUS: i32 = 1;
/// Side of the percept zone and of the mental maps.
pub const PERCEPT_SIDE: usize = 9;

/// What a zone of the window holds, counted cell by cell (`SPEC §4`):
/// regions (off-grid cells count as no-go, as [`Window::region`] reads
/// them), on-grid cells, on-grid cells lower than 0.3, and obstacles by
/// type.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ZoneCounts {
    pub go: u32,
    pub slow_go: u32,
    pub no_go: u32,
    pub on_grid: u32,
    pub low: u32,
    pub type1: u32,
    pub type2: u32,
}

/// The terrain inside an agent's metazone. Cells outside it read as
/// unknown: no-go, height 0, no obstacle (and so are never chosen).
#[derive(Debug, Clone, Copy)]
pub struct Window<'a> {
    view: TerrainView<'a>,
    centre: Cell,
}

impl<'a> Window<'a> {
    /// The metazone of an agent standing on `centre`. Built by the host
    /// (in-process game or agent process), which owns the terrain.
    pub fn new(view: TerrainView<'a>, centre: Cell) -> Window<'a> {
        Window { view, centre }
    }

    pub fn centre(&self) -> Cell {
        self.centre
    }

    /// The grid's width and height. Not a view of the terrain: the
    /// scenario every agent reads names the grid.
    pub fn grid_size(&self) -> (u32, u32) {
        (self.view.width(), self.view.height())
    }

    /// The metazone the agent saw when it stood on `centre`: for a policy
    /// that rebuilds what it remembers of cells it has already seen (the
    /// `dstar` policy after a restart, `crate::policy`), never for cells
    /// it has not.
    pub(crate) fn recentred(&self, centre: Cell) -> Window<'a> {
        Window {
            view: self.view,
            centre,
        }
    }

    /// Inside the metazone (whether on the grid or not).
    pub fn sees(&self, c: Cell) -> bool {
        self.centre.chebyshev(c) <= METAZONE_RADIUS
    }

    /// On the grid and inside the metazone.
    pub fn on_grid(&self, c: Cell) -> bool {
        self.sees(c) && self.view.contains(c)
    }

    pub fn region(&self, c: Cell) -> Region {
        if self.sees(c) {
            self.view.region(c)
        } else {
            Region::NoGo
        }
    }

    pub fn obstacle(&self, c: Cell) -> Option<ObstacleType> {
        if self.sees(c) {
            self.view.obstacle(c)
        } else {
            None
        }
    }

    pub fn height(&self, c: Cell) -> f32 {
        if self.sees(c) {
            self.view.height_at(c)
        } else {
            0.0
        }
    }

    /// Enterable as far as the terrain goes (`SPEC §2`); the agent's own
    /// no-go marks are applied by the agent.
    pub fn is_enterable(&self, c: Cell) -> bool {
        self.sees(c) && self.view.is_enterable(c)
    }

    /// The counts of the cells within Chebyshev `radius` (at most the
    /// metazone's) of the centre: what reading each cell through
    /// [`Window::region`], [`Window::height`] and [`Window::obstacle`]
    /// gives, read row by row from the layers instead (the metazone's
    /// census is on every fuzzy decision's path).
    pub fn counts(&self, radius: i32) -> ZoneCounts {
        let r = radius.min(METAZONE_RADIUS);
        let (w, h) = (self.view.width() as i32, self.view.height() as i32);
        let (regions, heights, obstacles) = (
            self.view.regions(),
            self.view.heights(),
            self.view.obstacles(),
        );
        let (x0, x1) = ((self.centre.x - r).max(0), (self.centre.x + r).min(w - 1));
        let (y0, y1) = ((self.centre.y - r).max(0), (self.centre.y + r).min(h - 1));
        let mut n = ZoneCounts::default();
        if x0 <= x1 {
            for y in y0..=y1 {
                let start = y as usize * w as usize + x0 as usize;
                let row = start..start + (x1 - x0 + 1) as usize;
                // Comparisons added, not branched on: the codes vary from
                // cell to cell, and the loop vectorises.
                for ((&region, &height), &obstacle) in regions[row.clone()]
                    .iter()
                    .zip(&heights[row.clone()])
                    .zip(&obstacles[row])
                {
                    n.go += u32::from(region == Region::Go.code());
                    n.slow_go += u32::from(region == Region::SlowGo.code());
                    n.low += u32::from(height < 0.3);
                    n.type1 += u32::from(obstacle == ObstacleType::Type1.layer_value());
                    n.type2 += u32::from(obstacle == ObstacleType::Type2.layer_value());
                }
                n.on_grid += (x1 - x0 + 1) as u32;
            }
        }
        // Every other cell is no-go: off the grid, no-go, or a code that is
        // no region (read as no-go, as `Region::from_code` gives none).
        let side = (2 * r + 1) as u32;
        n.no_go = side * side - n.go - n.slow_go;
        n
    }

    /// Cells within Chebyshev `radius` (at most the metazone's) of the
    /// centre, row by row from the south-west, x fastest: the fixed order
    /// every per-cell loop of the decision uses.
    pub fn cells(&self, radius: i32) -> impl Iterator<Item = Cell> + use<> {
        let r = radius.min(METAZONE_RADIUS);
        let c = self.centre;
        (-r..=r).flat_map(move |dy| (-r..=r).map(move |dx| Cell::new(c.x + dx, c.y + dy)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use peg_world::Terrain;

    #[test]
    fn nothing_outside_the_metazone_is_visible() {
        let t =
            Terrain::from_layers(40, 40, vec![0.7; 1600], vec![0; 1600], vec![1; 1600]).unwrap();
        let w = Window::new(t.view(), Cell::new(20, 20));
        assert_eq!(w.obstacle(Cell::new(27, 27)), Some(ObstacleType::Type1));
        assert_eq!(w.obstacle(Cell::new(28, 20)), None);
        assert_eq!(w.region(Cell::new(20, 12)), Region::NoGo);
        assert_eq!(w.height(Cell::new(20, 28)), 0.0);
        assert_eq!(w.cells(7).count(), 225);
        assert_eq!(w.cells(4).count(), 81);
        assert_eq!(w.cells(4).next(), Some(Cell::new(16, 16)));
    }

    /// [`Window::counts`] reads the layers row by row; it must count what
    /// reading each cell through the window gives, at the grid's edges
    /// and corners too.
    #[test]
    fn zone_counts_are_the_cells_read_one_by_one() {
        let (w, h) = (23u32, 17u32);
        let n = (w * h) as usize;
        let heights: Vec<f32> = (0..n).map(|i| ((i * 37) % 100) as f32 / 100.0).collect();
        let regions: Vec<u8> = (0..n).map(|i| [0, 4, 8, 0, 0][(i * 7) % 5]).collect();
        let obstacles: Vec<u8> = (0..n).map(|i| [0, 1, 0, 2, 0, 0][(i * 11) % 6]).collect();
        let t = Terrain::from_layers(w, h, heights, regions, obstacles).unwrap();
        for y in -3..h as i32 + 3 {
            for x in -3..w as i32 + 3 {
                let win = Window::new(t.view(), Cell::new(x, y));
                for radius in [PERCEPT_RADIUS, METAZONE_RADIUS] {
                    let mut want = ZoneCounts::default();
                    for c in win.cells(radius) {
                        match win.region(c) {
                            Region::Go => want.go += 1,
                            Region::SlowGo => want.slow_go += 1,
                            Region::NoGo => want.no_go += 1,
                        }
                        if win.on_grid(c) {
                            want.on_grid += 1;
                            want.low += u32::from(win.height(c) < 0.3);
                        }
                        match win.obstacle(c) {
                            Some(ObstacleType::Type1) => want.type1 += 1,
                            Some(ObstacleType::Type2) => want.type2 += 1,
                            None => {}
                        }
                    }
                    assert_eq!(
                        win.counts(radius),
                        want,
                        "centre ({x}, {y}), radius {radius}"
                    );
                }
            }
        }
    }
}
