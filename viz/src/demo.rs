//! A synthetic terrain for tests, examples and benchmarks of the pictures:
//! smooth bumps and ridges, a no-go blob, a slow-go band and about 2 %
//! obstacles from a small LCG. It is *not* the world generator (that is
//! `peg_world`'s job); it only gives the pictures something realistic to draw.

use peg_world::{Cell, Terrain};

use crate::{Marker, MarkerKind};

/// A deterministic `w x h` test terrain.
pub fn synthetic_terrain(w: u32, h: u32, seed: u64) -> Terrain {
    let n = w as usize * h as usize;
    let (fw, fh) = (w.max(1) as f32, h.max(1) as f32);
    // Bumps in unit coordinates: (cx, cy, radius, amplitude).
    let bumps = [
        (0.30, 0.70, 0.18, 1.00),
        (0.72, 0.62, 0.22, 0.75),
        (0.55, 0.25, 0.12, 0.55),
        (0.15, 0.20, 0.10, -0.35),
        (0.85, 0.15, 0.16, 0.40),
    ];
    let mut heights = Vec::with_capacity(n);
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (x as f32 / fw, y as f32 / fh);
            let mut z = 0.15 * u + 0.1 * v;
            for (cx, cy, r, a) in bumps {
                let d2 = ((u - cx) * (u - cx) + (v - cy) * (v - cy)) / (r * r);
                z += a * (-d2).exp();
            }
            // Gentle ridges for texture.
            z += 0.04 * (u * 37.0 + v * 11.0).sin() * (v * 23.0 - u * 7.0).cos();
            heights.push(z);
        }
    }
    let (lo, hi) = heights
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &z| (a.min(z), b.max(z)));
    for z in &mut heights {
        *z = ((*z - lo) / (hi - lo).max(1e-6)).clamp(0.0, 1.0);
    }
    let mut regions = vec![0u8; n];
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (x as f32 / fw, y as f32 / fh);
            let i = y as usize * w as usize + x as usize;
            // No-go blob in the east, a wobbly ellipse.
            let (du, dv) = ((u - 0.68) / 0.12, (v - 0.35) / 0.08);
            let wob = 0.15 * (u * 40.0).sin() * (v * 31.0).cos();
            if du * du + dv * dv < 1.0 + wob {
                regions[i] = 8;
            } else if (v - 0.9 * u - 0.05).abs() < 0.05 + 0.015 * (u * 25.0).sin() {
                // A slow-go band running south-west to north-east.
                regions[i] = 4;
            } else if ((u - 0.2) / 0.1).powi(2) + ((v - 0.8) / 0.07).powi(2) < 1.0 {
                regions[i] = 4;
            }
        }
    }
    let mut obstacles = vec![0u8; n];
    let mut s = seed
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    for i in 0..n {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let r = (s >> 33) % 1000;
        if regions[i] != 8 && r < 20 {
            obstacles[i] = if r < 10 { 1 } else { 2 };
        }
    }
    Terrain::from_layers(w, h, heights, regions, obstacles).expect("synthetic layers are valid")
}

/// Typical markers for a `w x h` pursuit-evasion scenario.
pub fn demo_markers(w: u32, h: u32) -> Vec<Marker> {
    let at = |fx: f32, fy: f32| Cell::new((fx * w as f32) as i32, (fy * h as f32) as i32);
    vec![
        Marker::new(at(0.1, 0.1), MarkerKind::Start, "evader"),
        Marker::new(at(0.9, 0.9), MarkerKind::Destination, "evader"),
        Marker::new(at(0.85, 0.12), MarkerKind::Start, "pursuer"),
    ]
}
