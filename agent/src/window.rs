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
}
