//! The terrain as a raster of "texels": one texel is a `k x k` block of cells
//! (`k = 1` for grids that fit the picture, larger for big grids), holding the
//! mean height, the majority region and the obstacle counts of its block.
//! Also the hill shade and the region patterns that the 2D map, the 3D view
//! and the legends share.

use crate::color::{Color, Ramp, mix, palette};
use nalgebra::Vector3;
use peg_world::{Region, TerrainView};

/// A `w x h` raster of texels over a terrain; texel `(tx, ty)` covers cells
/// `tx*k .. (tx+1)*k` by `ty*k .. (ty+1)*k` (the last row and column may be
/// partial). Like cells, `ty` grows north.
#[derive(Debug, Clone)]
pub struct Raster {
    pub k: u32,
    pub w: u32,
    pub h: u32,
    /// Mean height of each texel's cells.
    pub height: Vec<f32>,
    /// Majority region code (0, 4, 8); ties go to the more restrictive region.
    pub region: Vec<u8>,
    /// Type-1 and type-2 obstacle counts.
    pub obst1: Vec<u16>,
    pub obst2: Vec<u16>,
    /// Cells in each texel (`k * k` except at the north and east edges).
    pub cells: Vec<u16>,
}

impl Raster {
    /// Aggregates `view` into texels of `k x k` cells (`k >= 1`, at most 255).
    pub fn build(view: TerrainView<'_>, k: u32) -> Raster {
        let k = k.clamp(1, 255);
        let (gw, gh) = (view.width(), view.height());
        let (w, h) = (gw.div_ceil(k), gh.div_ceil(k));
        let n = w as usize * h as usize;
        let (hs, rs, os) = (view.heights(), view.regions(), view.obstacles());
        if k == 1 {
            return Raster {
                k,
                w,
                h,
                height: hs.to_vec(),
                region: rs.to_vec(),
                obst1: os.iter().map(|&o| u16::from(o == 1)).collect(),
                obst2: os.iter().map(|&o| u16::from(o == 2)).collect(),
                cells: vec![1; n],
            };
        }
        let mut sum = vec![0f32; n];
        let mut counts = vec![[0u16; 3]; n];
        let mut obst1 = vec![0u16; n];
        let mut obst2 = vec![0u16; n];
        let mut cells = vec![0u16; n];
        for y in 0..gh as usize {
            let trow = (y / k as usize) * w as usize;
            let row = y * gw as usize;
            for x in 0..gw as usize {
                let t = trow + x / k as usize;
                let i = row + x;
                sum[t] += hs[i];
                cells[t] += 1;
                let r = match rs[i] {
                    0 => 0,
                    4 => 1,
                    _ => 2,
                };
                counts[t][r] += 1;
                match os[i] {
                    1 => obst1[t] += 1,
                    2 => obst2[t] += 1,
                    _ => {}
                }
            }
        }
        let height = sum
            .iter()
            .zip(&cells)
            .map(|(s, c)| s / f32::from((*c).max(1)))
            .collect();
        let region = counts
            .iter()
            .map(|c| {
                if c[2] >= c[1] && c[2] >= c[0] {
                    8
                } else if c[1] >= c[0] {
                    4
                } else {
                    0
                }
            })
            .collect();
        Raster {
            k,
            w,
            h,
            height,
            region,
            obst1,
            obst2,
            cells,
        }
    }

    #[inline]
    pub fn index(&self, tx: u32, ty: u32) -> usize {
        ty as usize * self.w as usize + tx as usize
    }

    /// Height at a texel, clamped to the raster.
    #[inline]
    pub fn height_clamped(&self, tx: i64, ty: i64) -> f32 {
        let x = tx.clamp(0, i64::from(self.w) - 1) as u32;
        let y = ty.clamp(0, i64::from(self.h) - 1) as u32;
        self.height[self.index(x, y)]
    }

    /// Central-difference height gradient `(dh/dx, dh/dy)` per texel.
    #[inline]
    pub fn gradient(&self, tx: u32, ty: u32) -> (f32, f32) {
        let (x, y) = (i64::from(tx), i64::from(ty));
        let dx = (self.height_clamped(x + 1, y) - self.height_clamped(x - 1, y)) * 0.5;
        let dy = (self.height_clamped(x, y + 1) - self.height_clamped(x, y - 1)) * 0.5;
        (dx, dy)
    }

    /// Root-mean-square gradient magnitude per texel (0 for a flat terrain).
    pub fn rms_gradient(&self) -> f32 {
        let mut s = 0f64;
        // A strided sample is plenty for a scale estimate on big rasters.
        let step = ((self.w as usize * self.h as usize) / 250_000).max(1);
        let mut n = 0u64;
        for i in (0..self.height.len()).step_by(step) {
            let (tx, ty) = ((i % self.w as usize) as u32, (i / self.w as usize) as u32);
            let (dx, dy) = self.gradient(tx, ty);
            s += f64::from(dx * dx + dy * dy);
            n += 1;
        }
        if n == 0 {
            0.0
        } else {
            (s / n as f64).sqrt() as f32
        }
    }

    /// Hill-shade factors, 1.0 on flat ground, with heights multiplied by
    /// `z_scale` texel-widths per height unit.
    pub fn hill_shade(&self, z_scale: f32, light: Light) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.height.len());
        for ty in 0..self.h {
            for tx in 0..self.w {
                let (dx, dy) = self.gradient(tx, ty);
                out.push(light.shade(dx * z_scale, dy * z_scale));
            }
        }
        out
    }

    /// A height exaggeration (texel-widths per height unit) that makes a
    /// typical slope of this terrain about `typical` (rise over run) in the hill
    /// shade, so relief reads whatever the terrain's roughness.
    pub fn adaptive_z_scale(&self, typical: f32) -> f32 {
        let g = self.rms_gradient();
        if g < 1e-7 {
            0.0
        } else {
            (typical / g).min(4.0 * self.w.max(self.h) as f32)
        }
    }
}

/// A directional light for hill shading.
#[derive(Debug, Clone, Copy)]
pub struct Light {
    /// Unit vector toward the light (x east, y north, z up).
    pub dir: Vector3<f32>,
    /// Shade floor and ceiling.
    pub min: f32,
    pub max: f32,
    /// How strongly slope modulates brightness (0 = flat look, 1 = full).
    pub strength: f32,
}

impl Light {
    /// The cartographic convention: light from the north-west, 45° above the horizon.
    pub const NORTH_WEST: Light = Light {
        dir: Vector3::new(-0.5, 0.5, std::f32::consts::FRAC_1_SQRT_2),
        min: 0.55,
        max: 1.2,
        strength: 0.6,
    };

    /// Brightness factor of a surface with slopes `(dz/dx, dz/dy)`: 1.0 when
    /// flat. Lambert's cosine of the surface normal `(-sx, -sy, 1)` and the
    /// light, relative to flat ground's.
    #[inline]
    pub fn shade(&self, sx: f32, sy: f32) -> f32 {
        let normal = Vector3::new(-sx, -sy, 1.0);
        let dot = normal.dot(&self.dir) / normal.norm();
        let rel = dot.max(0.0) / self.dir.z;
        (1.0 + (rel - 1.0) * self.strength).clamp(self.min, self.max)
    }
}

/// Hypsometric tint of a height.
pub fn height_tint(ramp: &Ramp, h: f32) -> Color {
    ramp.at(h)
}

/// Region look at an image pixel: go is untouched, slow-go gets a warm tint
/// and `/` hatch, no-go a dark red wash and a cross-hatch. `(px, py)` are
/// image coordinates, so the pattern is continuous across cells.
#[inline]
pub fn region_paint(base: Color, region: Region, px: i32, py: i32) -> Color {
    match region {
        Region::Go => base,
        Region::SlowGo => {
            if (px + py).rem_euclid(7) == 0 {
                mix(base, palette::SLOW_GO_HATCH, 0.85)
            } else {
                mix(base, palette::SLOW_GO_TINT, palette::SLOW_GO_TINT_AMOUNT)
            }
        }
        Region::NoGo => {
            if (px + py).rem_euclid(6) == 0 || (px - py).rem_euclid(6) == 0 {
                palette::NO_GO_HATCH
            } else {
                mix(base, palette::NO_GO_TINT, palette::NO_GO_TINT_AMOUNT)
            }
        }
    }
}

/// Region of a raw layer code; unknown codes read as no-go.
#[inline]
pub fn region_of(code: u8) -> Region {
    Region::from_code(code).unwrap_or(Region::NoGo)
}

/// Obstacle colour mixed by counts (type 1 and type 2) in a texel, and how
/// opaque it should be: any obstacle in a single-cell texel is opaque; in a
/// block, opacity grows with density so that many obstacles read as a tint.
pub fn obstacle_mix(n1: u16, n2: u16, cells: u16) -> Option<(Color, f32)> {
    let n = n1 + n2;
    if n == 0 {
        return None;
    }
    let c = mix(
        palette::OBSTACLE_1,
        palette::OBSTACLE_2,
        f32::from(n2) / f32::from(n),
    );
    let alpha = (4.0 * f32::from(n) / f32::from(cells.max(1))).min(1.0);
    Some((c, alpha.max(0.35)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use peg_world::Terrain;

    #[test]
    fn aggregation_keeps_obstacles_and_majority() {
        let (w, h) = (5u32, 3u32);
        let n = (w * h) as usize;
        let heights: Vec<f32> = (0..n).map(|i| i as f32 / n as f32).collect();
        let mut regions = vec![0u8; n];
        regions[0] = 8;
        regions[1] = 8;
        regions[5] = 8;
        let mut obstacles = vec![0u8; n];
        obstacles[14] = 2;
        let t = Terrain::from_layers(w, h, heights, regions, obstacles).unwrap();
        let r = Raster::build(t.view(), 2);
        assert_eq!((r.w, r.h), (3, 2));
        assert_eq!(r.region[0], 8);
        assert_eq!(r.cells[r.index(2, 1)], 1);
        assert_eq!(r.obst2[r.index(2, 1)], 1);
        assert_eq!(r.obst1.iter().sum::<u16>(), 0);
        let one = Raster::build(t.view(), 1);
        assert_eq!(one.height, t.view().heights());
    }

    #[test]
    fn flat_ground_has_unit_shade() {
        let l = Light::NORTH_WEST;
        assert!((l.shade(0.0, 0.0) - 1.0).abs() < 1e-6);
        // Ground rising to the south-east faces the north-west light: lit.
        assert!(l.shade(1.0, -1.0) > 1.0);
        // Ground rising to the north-west faces away: dark.
        assert!(l.shade(-1.0, 1.0) < 1.0);
    }
}
