//! The default generated terrain (`SPEC §2`): fractal heights, coherent
//! no-go and slow-go blobs, and obstacles of both types scattered on
//! enterable cells.
//!
//! Portability: only IEEE-754 basic operations (+, -, *, /) are used on the
//! generated values, in a fixed order, and every random number comes from a
//! ChaCha [`Stream`], so the same seed gives byte-identical terrain on every
//! machine. (No `sin`, `exp` or `powf`, whose results differ between libms.)

use crate::rng::{Purpose, Role, Stream};
use crate::scenario::GeneratorSettings;
use crate::terrain::Region;

/// Fractional Brownian motion over value noise: octaves of smoothly
/// interpolated random lattices, each half the cell size and `roughness`
/// times the amplitude of the one before. Returns `width * height` values,
/// row-major, min-max normalised to `[0, 1]`.
///
/// Value noise is written here rather than taken from a noise crate because
/// bit-exact output across versions and machines is part of the contract
/// (same seed, same terrain) and the algorithm is a dozen lines.
pub fn fbm(
    width: u32,
    height: u32,
    feature_size: f64,
    roughness: f64,
    octaves: u32,
    stream: &mut Stream,
) -> Vec<f64> {
    let (w, h) = (width as usize, height as usize);
    let mut out = vec![0.0f64; w * h];
    let mut cell = feature_size;
    let mut amp = 1.0;
    for _ in 0..octaves {
        if cell < 1.5 {
            break;
        }
        add_octave(&mut out, w, h, cell, amp, stream);
        cell /= 2.0;
        amp *= roughness;
    }
    normalise(&mut out);
    out
}

/// One octave of value noise added into `out` with amplitude `amp`.
fn add_octave(out: &mut [f64], w: usize, h: usize, cell: f64, amp: f64, stream: &mut Stream) {
    // A random lattice offset per octave keeps lattice lines of different
    // octaves from lining up into visible seams.
    let ox = stream.unit() * cell;
    let oy = stream.unit() * cell;
    let nx = ((w as f64 + ox) / cell) as usize + 2;
    let ny = ((h as f64 + oy) / cell) as usize + 2;
    let lattice: Vec<f64> = (0..nx * ny).map(|_| stream.uniform(-1.0, 1.0)).collect();
    // Per-column lattice index and smoothed weight, computed once.
    let cols: Vec<(usize, f64)> = (0..w)
        .map(|x| {
            let f = (x as f64 + ox) / cell;
            let i = f as usize;
            (i, smooth(f - i as f64))
        })
        .collect();
    for y in 0..h {
        let f = (y as f64 + oy) / cell;
        let j = f as usize;
        let ty = smooth(f - j as f64);
        let row0 = &lattice[j * nx..(j + 1) * nx];
        let row1 = &lattice[(j + 1) * nx..(j + 2) * nx];
        let dst = &mut out[y * w..(y + 1) * w];
        for (d, &(i, tx)) in dst.iter_mut().zip(&cols) {
            let a = row0[i] + (row0[i + 1] - row0[i]) * tx;
            let b = row1[i] + (row1[i + 1] - row1[i]) * tx;
            *d += amp * (a + (b - a) * ty);
        }
    }
}

/// Quintic smoothstep `6t^5 - 15t^4 + 10t^3`: zero first and second
/// derivatives at the lattice points, so the relief has no creases.
fn smooth(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Min-max normalisation to `[0, 1]` in place; a flat field becomes 0.5.
pub fn normalise(v: &mut [f64]) {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    let span = hi - lo;
    for x in v.iter_mut() {
        *x = if span > 0.0 { (*x - lo) / span } else { 0.5 };
    }
}

/// The value above which a `fraction` of `field` lies (exact order statistic).
fn upper_quantile(field: &[f64], fraction: f64) -> f64 {
    if fraction <= 0.0 || field.is_empty() {
        return f64::INFINITY;
    }
    let mut v = field.to_vec();
    let k = ((v.len() as f64 * (1.0 - fraction)) as usize).min(v.len() - 1);
    let (_, kth, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *kth
}

/// Generated heights in `[0, 1]` as `f32`, row-major with `y = 0` the south row.
///
/// Plain fBm piles heights around 0.5, so windows with mostly low ground
/// (the "low peaks" input of `SPEC §4.1`, heights < 0.3) would almost never
/// occur. `(h + h^2) / 2` keeps 0 and 1 fixed and moves the median to about
/// 0.375: broad lowlands and valleys, steeper peaks.
pub fn heights(width: u32, height: u32, g: &GeneratorSettings, seed: u64) -> Vec<f32> {
    let mut s = Stream::new(seed, Role::World, Purpose::Heights);
    fbm(width, height, g.feature_size, g.roughness, 8, &mut s)
        .into_iter()
        .map(|h| (0.5 * (h + h * h)) as f32)
        .collect()
}

/// Region codes (`SPEC §2`): no-go where one smooth field is in its top
/// `no_go_fraction`, slow-go where a second, independent field is in its top
/// `slow_go_fraction` (and the cell is not already no-go). Thresholding
/// smooth noise gives coherent blobs, never salt-and-pepper.
///
/// No-go blobs come from a single octave: rounded lakes and massifs. With
/// the finer octaves of the slow-go field they grew deep bays, and a local
/// agent that walks into a bay needs many wetting episodes to get out
/// (measured on 100 random rover games: mean path 1.70x the shortest with
/// three octaves, 1.19x with one).
pub fn regions(width: u32, height: u32, g: &GeneratorSettings, seed: u64) -> Vec<u8> {
    let mut s = Stream::new(seed, Role::World, Purpose::Regions);
    let no_go = fbm(width, height, g.blob_size, 0.45, 1, &mut s);
    let slow = fbm(width, height, g.blob_size, 0.45, 3, &mut s);
    let t_no_go = upper_quantile(&no_go, g.no_go_fraction);
    // The slow-go share is of the whole grid, and no-go cells cannot be
    // slow-go: take the quantile among the cells that are not no-go.
    let open: Vec<f64> = no_go
        .iter()
        .zip(&slow)
        .filter(|(a, _)| **a <= t_no_go)
        .map(|(_, b)| *b)
        .collect();
    let slow_share = (g.slow_go_fraction * no_go.len() as f64 / open.len().max(1) as f64).min(1.0);
    let t_slow = upper_quantile(&open, slow_share);
    no_go
        .iter()
        .zip(&slow)
        .map(|(&a, &b)| {
            if a > t_no_go {
                Region::NoGo.code()
            } else if b > t_slow {
                Region::SlowGo.code()
            } else {
                Region::Go.code()
            }
        })
        .collect()
}

/// Obstacles scattered on go and slow-go cells (`SPEC §2`): each such cell,
/// in row-major order, holds one with probability `obstacle_density`, of
/// type 1 with probability `type1_fraction`. Returns the obstacle layer
/// (0 none, 1 type 1, 2 type 2).
pub fn obstacles(regions: &[u8], g: &GeneratorSettings, seed: u64) -> Vec<u8> {
    let mut s = Stream::new(seed, Role::World, Purpose::Obstacles);
    regions
        .iter()
        .map(|&r| {
            if r == Region::NoGo.code() {
                return 0;
            }
            if s.unit() >= g.obstacle_density {
                0
            } else if s.unit() < g.type1_fraction {
                1
            } else {
                2
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fbm_is_normalised_and_seeded() {
        let mut a = Stream::new(1, Role::World, Purpose::Heights);
        let mut b = Stream::new(1, Role::World, Purpose::Heights);
        let mut c = Stream::new(2, Role::World, Purpose::Heights);
        let fa = fbm(40, 30, 16.0, 0.5, 6, &mut a);
        assert_eq!(fa, fbm(40, 30, 16.0, 0.5, 6, &mut b));
        assert_ne!(fa, fbm(40, 30, 16.0, 0.5, 6, &mut c));
        let (lo, hi) = fa
            .iter()
            .fold((1.0f64, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        assert_eq!((lo, hi), (0.0, 1.0));
    }

    #[test]
    fn fbm_is_smooth_at_the_largest_scale() {
        // Neighbouring cells differ far less than the full range: relief, not noise.
        let mut s = Stream::new(5, Role::World, Purpose::Heights);
        let f = fbm(100, 100, 50.0, 0.4, 4, &mut s);
        let mean_step: f64 = (0..99).map(|x| (f[x + 1] - f[x]).abs()).sum::<f64>() / 99.0;
        assert!(mean_step < 0.05, "mean neighbour step {mean_step}");
    }

    #[test]
    fn region_fractions_match_the_settings() {
        let g = GeneratorSettings::default();
        let r = regions(200, 200, &g, 3);
        let n = r.len() as f64;
        let no_go = r.iter().filter(|&&c| c == 8).count() as f64 / n;
        let slow = r.iter().filter(|&&c| c == 4).count() as f64 / n;
        assert!((no_go - g.no_go_fraction).abs() < 0.005, "no-go {no_go}");
        assert!((slow - g.slow_go_fraction).abs() < 0.01, "slow-go {slow}");
    }

    #[test]
    fn regions_are_blobs_not_noise() {
        // In a coherent blob most no-go cells have a no-go east neighbour.
        let r = regions(200, 200, &GeneratorSettings::default(), 4);
        let (mut both, mut total) = (0, 0);
        for y in 0..200 {
            for x in 0..199 {
                if r[y * 200 + x] == 8 {
                    total += 1;
                    both += usize::from(r[y * 200 + x + 1] == 8);
                }
            }
        }
        assert!(both as f64 / total as f64 > 0.85, "{both}/{total}");
    }

    #[test]
    fn obstacles_avoid_no_go_and_hit_the_density() {
        let g = GeneratorSettings::default();
        let r = regions(300, 300, &g, 6);
        let o = obstacles(&r, &g, 6);
        assert!(r.iter().zip(&o).all(|(&r, &o)| r != 8 || o == 0));
        let enterable = r.iter().filter(|&&c| c != 8).count() as f64;
        let n = o.iter().filter(|&&v| v != 0).count() as f64;
        assert!(
            (n / enterable - g.obstacle_density).abs() < 0.003,
            "{}",
            n / enterable
        );
        let t1 = o.iter().filter(|&&v| v == 1).count() as f64;
        assert!((t1 / n - 0.5).abs() < 0.05);
    }
}
