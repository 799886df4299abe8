//! The world model: heights, regions and obstacles on a grid (`SPEC §2`).
//!
//! Memory layout: three flat row-major layers (`index = y * width + x`), no
//! pointers and no per-cell heap objects, so that the same bytes can later be
//! placed in shared memory and read in place through a [`TerrainView`].

use crate::geometry::Cell;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::sync::OnceLock;

/// A three-valued attribute class: armour, camouflage, lethality, penetrability (`SPEC §2`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    Low,
    Medium,
    High,
}

impl Level {
    /// 0, 1, 2 for low, medium, high: the index the rule generators use (`SPEC §5.3`).
    pub const fn index(self) -> usize {
        match self {
            Level::Low => 0,
            Level::Medium => 1,
            Level::High => 2,
        }
    }

    pub const fn name(self) -> &'static str {
        match self {
            Level::Low => "low",
            Level::Medium => "medium",
            Level::High => "high",
        }
    }
}

/// Region of a cell with the thesis's codes (`SPEC §2`): go = 0, slow-go = 4, no-go = 8.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Region {
    Go = 0,
    SlowGo = 4,
    NoGo = 8,
}

impl Region {
    pub const fn code(self) -> u8 {
        self as u8
    }

    #[inline]
    pub const fn from_code(c: u8) -> Option<Region> {
        match c {
            0 => Some(Region::Go),
            4 => Some(Region::SlowGo),
            8 => Some(Region::NoGo),
            _ => None,
        }
    }
}

/// The two obstacle types (`SPEC §2`). Type 1 is the less lethal, more
/// penetrable kind (thesis code 9); type 2 has code 7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum ObstacleType {
    Type1 = 1,
    Type2 = 2,
}

impl ObstacleType {
    /// The value stored in the obstacle layer.
    pub const fn layer_value(self) -> u8 {
        self as u8
    }

    /// The thesis's cell code: 9 for type 1, 7 for type 2.
    pub const fn code(self) -> u8 {
        match self {
            ObstacleType::Type1 => 9,
            ObstacleType::Type2 => 7,
        }
    }

    #[inline]
    pub const fn from_layer_value(v: u8) -> Option<ObstacleType> {
        match v {
            1 => Some(ObstacleType::Type1),
            2 => Some(ObstacleType::Type2),
            _ => None,
        }
    }
}

/// The thesis's cell code of an agent (`SPEC §2`).
pub const AGENT_CODE: u8 = 15;

/// Height class 1..=5 of a normalised height: bins of width 0.2, `[0.8, 1]` is class 5 (`SPEC §2`).
pub fn height_class(h: f32) -> u8 {
    if h.is_nan() || h < 0.2 {
        1
    } else if h >= 0.8 {
        5
    } else {
        // 0.2 <= h < 0.8: classes 2..=4. Compare against the bin edges rather
        // than dividing, so that 0.4 and 0.6 fall where a reader expects.
        if h < 0.4 {
            2
        } else if h < 0.6 {
            3
        } else {
            4
        }
    }
}

/// A terrain that owns its layers. All queries go through [`Terrain::view`].
#[derive(Debug, Clone)]
pub struct Terrain {
    width: u32,
    height: u32,
    heights: Vec<f32>,
    regions: Vec<u8>,
    obstacles: Vec<u8>,
    /// [`TerrainView::digest`] of these layers, computed on first use: a
    /// game asks for it several times (value files, the world's check,
    /// the replay header), and at 3000 x 3000 each costs ~55 ms.
    digest: OnceLock<String>,
}

/// Equal layers are equal terrains, whether their digest was asked yet or not.
impl PartialEq for Terrain {
    fn eq(&self, o: &Terrain) -> bool {
        (self.width, self.height) == (o.width, o.height)
            && self.heights == o.heights
            && self.regions == o.regions
            && self.obstacles == o.obstacles
    }
}

/// Why a set of layers does not form a terrain.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayerError {
    #[error("grid must be at least 1 x 1 and at most {max} cells per side, got {width} x {height}")]
    BadSize { width: u32, height: u32, max: u32 },
    #[error("layer `{layer}` has {got} values, expected {expected} ({width} x {height})")]
    WrongLength {
        layer: &'static str,
        got: usize,
        expected: usize,
        width: u32,
        height: u32,
    },
    #[error("height at cell {cell} is {value}, expected a number in [0, 1]")]
    BadHeight { cell: Cell, value: f32 },
    #[error("region code at cell {cell} is {value}, expected 0 (go), 4 (slow-go) or 8 (no-go)")]
    BadRegion { cell: Cell, value: u8 },
    #[error(
        "obstacle value at cell {cell} is {value}, expected 0 (none), 1 (type 1) or 2 (type 2)"
    )]
    BadObstacle { cell: Cell, value: u8 },
}

/// Largest side length accepted: 3000 x 3000 must fit with room to spare.
pub const MAX_SIDE: u32 = 16_384;

impl Terrain {
    /// Builds a terrain from its three layers, checking every value.
    pub fn from_layers(
        width: u32,
        height: u32,
        heights: Vec<f32>,
        regions: Vec<u8>,
        obstacles: Vec<u8>,
    ) -> Result<Terrain, LayerError> {
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(LayerError::BadSize {
                width,
                height,
                max: MAX_SIDE,
            });
        }
        let n = width as usize * height as usize;
        for (layer, got) in [
            ("heights", heights.len()),
            ("regions", regions.len()),
            ("obstacles", obstacles.len()),
        ] {
            if got != n {
                return Err(LayerError::WrongLength {
                    layer,
                    got,
                    expected: n,
                    width,
                    height,
                });
            }
        }
        let cell = |i: usize| Cell::new((i % width as usize) as i32, (i / width as usize) as i32);
        if let Some(i) = heights.iter().position(|h| !(0.0..=1.0).contains(h)) {
            return Err(LayerError::BadHeight {
                cell: cell(i),
                value: heights[i],
            });
        }
        if let Some(i) = regions.iter().position(|r| Region::from_code(*r).is_none()) {
            return Err(LayerError::BadRegion {
                cell: cell(i),
                value: regions[i],
            });
        }
        if let Some(i) = obstacles.iter().position(|o| *o > 2) {
            return Err(LayerError::BadObstacle {
                cell: cell(i),
                value: obstacles[i],
            });
        }
        Ok(Terrain {
            width,
            height,
            heights,
            regions,
            obstacles,
            digest: OnceLock::new(),
        })
    }

    /// A borrowed view: the one type every reader of a terrain uses.
    pub fn view(&self) -> TerrainView<'_> {
        TerrainView {
            width: self.width,
            height: self.height,
            heights: &self.heights,
            regions: &self.regions,
            obstacles: &self.obstacles,
            digest: Some(&self.digest),
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// Mutable layers, for tests that alter one cell.
    #[cfg(test)]
    pub(crate) fn layers_mut(&mut self) -> (&mut [f32], &mut [u8], &mut [u8]) {
        self.digest.take();
        (&mut self.heights, &mut self.regions, &mut self.obstacles)
    }
}

/// A read-only view of terrain layers, owned elsewhere (a [`Terrain`] or,
/// later, shared memory). Cheap to copy.
#[derive(Debug, Clone, Copy)]
pub struct TerrainView<'a> {
    width: u32,
    height: u32,
    heights: &'a [f32],
    regions: &'a [u8],
    obstacles: &'a [u8],
    /// The owning [`Terrain`]'s digest cache; `None` for layers owned
    /// elsewhere (shared memory), whose digest is computed each time.
    digest: Option<&'a OnceLock<String>>,
}

impl<'a> TerrainView<'a> {
    /// A view over layers that someone else validated (e.g. the world process
    /// that wrote them to shared memory). Lengths are still checked.
    pub fn new(
        width: u32,
        height: u32,
        heights: &'a [f32],
        regions: &'a [u8],
        obstacles: &'a [u8],
    ) -> Option<TerrainView<'a>> {
        let n = width as usize * height as usize;
        (heights.len() == n && regions.len() == n && obstacles.len() == n).then_some(TerrainView {
            width,
            height,
            heights,
            regions,
            obstacles,
            digest: None,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    pub fn heights(&self) -> &'a [f32] {
        self.heights
    }

    /// The heights' memory as bytes, native-endian: what the shared-memory
    /// layout holds, and on a little-endian machine what the digest hashes,
    /// in one piece instead of a call per cell.
    pub fn heights_bytes(&self) -> &'a [u8] {
        // SAFETY: f32 has no padding and u8 no alignment or validity
        // requirements; the slice covers exactly the heights' memory.
        unsafe {
            std::slice::from_raw_parts(
                self.heights.as_ptr().cast::<u8>(),
                std::mem::size_of_val(self.heights),
            )
        }
    }

    /// The heights' little-endian bytes, in one piece for the digest: on
    /// a little-endian machine their own memory ([`Self::heights_bytes`];
    /// hashing 4 bytes a call was 100 million calls at 10000 x 10000),
    /// else copied byte-swapped. Either way what `f32::to_le_bytes` gives.
    fn le_height_bytes(&self) -> std::borrow::Cow<'a, [u8]> {
        if cfg!(target_endian = "little") {
            std::borrow::Cow::Borrowed(self.heights_bytes())
        } else {
            std::borrow::Cow::Owned(self.heights.iter().flat_map(|v| v.to_le_bytes()).collect())
        }
    }

    pub fn regions(&self) -> &'a [u8] {
        self.regions
    }

    pub fn obstacles(&self) -> &'a [u8] {
        self.obstacles
    }

    pub fn contains(&self, c: Cell) -> bool {
        c.x >= 0 && c.y >= 0 && (c.x as u32) < self.width && (c.y as u32) < self.height
    }

    /// Row-major index of an on-grid cell.
    #[inline]
    pub fn index(&self, c: Cell) -> Option<usize> {
        self.contains(c)
            .then(|| c.y as usize * self.width as usize + c.x as usize)
    }

    pub fn cell_of(&self, i: usize) -> Cell {
        Cell::new(
            (i % self.width as usize) as i32,
            (i / self.width as usize) as i32,
        )
    }

    /// Height in `[0, 1]`; off-grid cells read as 0.
    #[inline]
    pub fn height_at(&self, c: Cell) -> f32 {
        self.index(c).map_or(0.0, |i| self.heights[i])
    }

    /// Region; off-grid cells behave as no-go (`SPEC §1`).
    #[inline]
    pub fn region(&self, c: Cell) -> Region {
        self.index(c)
            .and_then(|i| Region::from_code(self.regions[i]))
            .unwrap_or(Region::NoGo)
    }

    #[inline]
    pub fn obstacle(&self, c: Cell) -> Option<ObstacleType> {
        self.index(c)
            .and_then(|i| ObstacleType::from_layer_value(self.obstacles[i]))
    }

    /// On the grid, not no-go, no obstacle (`SPEC §2`: an obstacle cell is never enterable).
    #[inline]
    pub fn is_enterable(&self, c: Cell) -> bool {
        match self.index(c) {
            Some(i) => self.obstacles[i] == 0 && self.regions[i] != Region::NoGo.code(),
            None => false,
        }
    }

    /// The thesis's single-matrix cell code: obstacle code if any, else the region code.
    pub fn cell_code(&self, c: Cell) -> u8 {
        match self.obstacle(c) {
            Some(t) => t.code(),
            None => self.region(c).code(),
        }
    }

    /// SHA-256 over the size and every layer's bytes (little-endian heights):
    /// equal terrains have equal digests on every machine.
    pub fn digest(&self) -> String {
        match self.digest {
            Some(cache) => cache.get_or_init(|| self.compute_digest()).clone(),
            None => self.compute_digest(),
        }
    }

    fn compute_digest(&self) -> String {
        let mut h = Sha256::new();
        h.update(b"peg-terrain-v1");
        h.update(self.width.to_le_bytes());
        h.update(self.height.to_le_bytes());
        h.update(self.le_height_bytes());
        h.update(self.regions);
        h.update(self.obstacles);
        hex(&h.finalize())
    }

    /// Counts of (go, slow-go, no-go, type-1, type-2) cells, for summaries.
    pub fn census(&self) -> Census {
        let mut c = Census::default();
        for (r, o) in self.regions.iter().zip(self.obstacles) {
            match Region::from_code(*r) {
                Some(Region::Go) => c.go += 1,
                Some(Region::SlowGo) => c.slow_go += 1,
                _ => c.no_go += 1,
            }
            match o {
                1 => c.type1 += 1,
                2 => c.type2 += 1,
                _ => {}
            }
        }
        c
    }
}

/// How many cells of each kind a terrain holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Census {
    pub go: usize,
    pub slow_go: usize,
    pub no_go: usize,
    pub type1: usize,
    pub type2: usize,
}

/// Lower-case hex of a byte string.
pub fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    bytes
        .iter()
        .fold(String::with_capacity(bytes.len() * 2), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Terrain {
        Terrain::from_layers(
            3,
            2,
            vec![0.0, 0.5, 1.0, 0.2, 0.79, 0.8],
            vec![0, 4, 8, 0, 0, 0],
            vec![0, 0, 0, 1, 2, 0],
        )
        .unwrap()
    }

    #[test]
    fn off_grid_is_no_go_and_obstacles_block() {
        let t = tiny();
        let v = t.view();
        assert_eq!(v.region(Cell::new(-1, 0)), Region::NoGo);
        assert!(!v.is_enterable(Cell::new(3, 0)));
        assert!(v.is_enterable(Cell::new(0, 0)));
        assert!(v.is_enterable(Cell::new(1, 0)), "slow-go is enterable");
        assert!(!v.is_enterable(Cell::new(2, 0)), "no-go is not");
        assert!(!v.is_enterable(Cell::new(0, 1)), "obstacle is not");
        assert_eq!(v.cell_code(Cell::new(0, 1)), 9);
        assert_eq!(v.cell_code(Cell::new(1, 1)), 7);
        assert_eq!(v.cell_code(Cell::new(1, 0)), 4);
    }

    #[test]
    fn height_classes_have_width_point_two() {
        assert_eq!(height_class(0.0), 1);
        assert_eq!(height_class(0.19999), 1);
        assert_eq!(height_class(0.2), 2);
        assert_eq!(height_class(0.4), 3);
        assert_eq!(height_class(0.6), 4);
        assert_eq!(height_class(0.79), 4);
        assert_eq!(height_class(0.8), 5);
        assert_eq!(height_class(1.0), 5);
    }

    #[test]
    fn bad_layers_are_named() {
        let e =
            Terrain::from_layers(2, 1, vec![0.0, f32::NAN], vec![0, 0], vec![0, 0]).unwrap_err();
        assert!(
            matches!(
                e,
                LayerError::BadHeight {
                    cell: Cell { x: 1, y: 0 },
                    ..
                }
            ),
            "{e}"
        );
        let e = Terrain::from_layers(2, 1, vec![0.0; 2], vec![0, 3], vec![0, 0]).unwrap_err();
        assert!(
            e.to_string().contains("region code at cell (1, 0) is 3"),
            "{e}"
        );
        let e = Terrain::from_layers(2, 1, vec![0.0; 3], vec![0, 0], vec![0, 0]).unwrap_err();
        assert!(e.to_string().contains("`heights` has 3 values"), "{e}");
    }

    #[test]
    fn digest_changes_with_any_layer() {
        let a = tiny();
        let mut b = tiny();
        assert_eq!(a.view().digest(), b.view().digest());
        b.layers_mut().2[0] = 1;
        assert_ne!(a.view().digest(), b.view().digest());
    }

    #[test]
    fn the_cached_digest_is_the_digest_of_the_layers() {
        let t = tiny();
        let v = t.view();
        let cached = (v.digest(), v.digest());
        let bare = TerrainView::new(
            v.width(),
            v.height(),
            v.heights(),
            v.regions(),
            v.obstacles(),
        )
        .unwrap()
        .digest();
        assert_eq!(cached, (bare.clone(), bare));
        assert_eq!(t.clone(), tiny(), "the cache is not part of equality");
    }
}
