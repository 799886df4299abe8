//! The terrain pictures: sizes, content, orientation, determinism.

use peg_viz::color::{Color, palette};
use peg_viz::demo::{demo_markers, synthetic_terrain};
use peg_viz::map2d::{MapOptions, layout, terrain_legend};
use peg_viz::{Marker, MarkerKind, encode_png, terrain_3d, terrain_map};
use peg_world::{Cell, Terrain};
use std::collections::HashSet;

fn distinct_colors(img: &image::RgbImage) -> usize {
    img.pixels().map(|p| p.0).collect::<HashSet<_>>().len()
}

fn flat(w: u32, h: u32, obstacles: &[(Cell, u8)]) -> Terrain {
    let n = (w * h) as usize;
    let mut o = vec![0u8; n];
    for (c, t) in obstacles {
        o[(c.y as u32 * w + c.x as u32) as usize] = *t;
    }
    Terrain::from_layers(w, h, vec![0.3; n], vec![0; n], o).unwrap()
}

/// Where the map of `t` sits in `terrain_map`'s picture (legend included).
fn frame_of(t: &Terrain, markers: &[Marker]) -> peg_viz::map2d::MapFrame {
    let opts = MapOptions::default();
    let probe = peg_viz::map2d::MapFrame::for_grid(t.width(), t.height(), &opts);
    let legend = terrain_legend(t.view(), markers, &probe);
    layout(t.width(), t.height(), &opts, legend.size()).frame
}

fn px(img: &image::RgbImage, (x, y): (f32, f32)) -> Color {
    *img.get_pixel(x as u32, y as u32)
}

#[test]
fn default_grid_gets_three_pixels_per_cell_and_a_legend() {
    let t = synthetic_terrain(300, 300, 1);
    let img = terrain_map(t.view(), &demo_markers(300, 300));
    let f = frame_of(&t, &demo_markers(300, 300));
    assert_eq!((f.px, f.k), (3, 1));
    assert_eq!((f.width_px(), f.height_px()), (900, 900));
    assert!(img.width() > 1100 && img.width() < 1400, "{}", img.width());
    assert!(
        img.height() > 950 && img.height() < 1100,
        "{}",
        img.height()
    );
    assert!(distinct_colors(&img) > 2000, "{}", distinct_colors(&img));
}

#[test]
fn every_obstacle_shows_in_its_type_colour() {
    let t = synthetic_terrain(300, 300, 2);
    let img = terrain_map(t.view(), &[]);
    let f = frame_of(&t, &[]);
    let v = t.view();
    let mut seen = [0usize; 3];
    for (i, o) in v.obstacles().iter().enumerate() {
        if *o == 0 {
            continue;
        }
        let want = if *o == 1 {
            palette::OBSTACLE_1
        } else {
            palette::OBSTACLE_2
        };
        assert_eq!(
            px(&img, f.cell_center(v.cell_of(i))),
            want,
            "obstacle at {}",
            v.cell_of(i)
        );
        seen[*o as usize] += 1;
    }
    assert!(seen[1] > 500 && seen[2] > 500, "{seen:?}");
}

#[test]
fn north_is_up_and_east_is_right() {
    let (w, h) = (40, 30);
    let t = flat(
        w,
        h,
        &[
            (Cell::new(0, h as i32 - 1), 1),
            (Cell::new(w as i32 - 1, 0), 2),
        ],
    );
    let img = terrain_map(t.view(), &[]);
    let f = frame_of(&t, &[]);
    let find = |c: Color| {
        let pts: Vec<(u32, u32)> = img
            .enumerate_pixels()
            .filter(|p| *p.2 == c)
            .map(|p| (p.0, p.1))
            .collect();
        assert!(!pts.is_empty());
        let n = pts.len() as u32;
        (
            pts.iter().map(|p| p.0).sum::<u32>() / n,
            pts.iter().map(|p| p.1).sum::<u32>() / n,
        )
    };
    let (x1, y1) = find(palette::OBSTACLE_1);
    let (x2, y2) = find(palette::OBSTACLE_2);
    let cell = f.px as i32;
    // Type 1 at (0, H-1): the top-left cell of the map.
    let (tlx, tly) = f.cell_center(Cell::new(0, h as i32 - 1));
    assert!((tlx as i32 - f.x0) < cell && (tly as i32 - f.y0) < cell);
    assert_eq!(px(&img, (tlx, tly)), palette::OBSTACLE_1);
    // Type 2 at (W-1, 0): the bottom-right cell.
    let (brx, bry) = f.cell_center(Cell::new(w as i32 - 1, 0));
    assert!(
        f.x0 + f.width_px() - (brx as i32) <= cell && f.y0 + f.height_px() - (bry as i32) <= cell
    );
    assert_eq!(px(&img, (brx, bry)), palette::OBSTACLE_2);
    // The colours' centres of mass (legend swatches included) agree: type 1 up and left of type 2.
    assert!(x1 < x2 && y1 < y2, "({x1}, {y1}) vs ({x2}, {y2})");
    assert_eq!(
        f.cell_at(tlx as i32, tly as i32),
        Some(Cell::new(0, h as i32 - 1))
    );
}

#[test]
fn pictures_are_deterministic() {
    let t = synthetic_terrain(120, 90, 3);
    let m = demo_markers(120, 90);
    let a = encode_png(&terrain_map(t.view(), &m)).unwrap();
    let b = encode_png(&terrain_map(t.view(), &m)).unwrap();
    assert_eq!(a, b);
    let a = encode_png(&terrain_3d(t.view(), &m)).unwrap();
    let b = encode_png(&terrain_3d(t.view(), &m)).unwrap();
    assert_eq!(a, b);
}

#[test]
fn png_round_trips() {
    let t = synthetic_terrain(60, 40, 4);
    let img = terrain_map(t.view(), &demo_markers(60, 40));
    let bytes = encode_png(&img).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let back = image::load_from_memory(&bytes).unwrap().to_rgb8();
    assert_eq!(back, img);
}

#[test]
fn markers_are_drawn_with_their_role_colours() {
    let t = synthetic_terrain(100, 100, 5);
    let m = vec![
        Marker::new(Cell::new(10, 10), MarkerKind::Start, "pursuer"),
        Marker::new(Cell::new(80, 80), MarkerKind::Destination, "evader"),
    ];
    let map = terrain_map(t.view(), &m);
    let f = frame_of(&t, &m);
    assert_eq!(px(&map, f.cell_center(Cell::new(10, 10))), palette::PURSUER);
    assert_eq!(px(&map, f.cell_center(Cell::new(80, 80))), palette::EVADER);
    let v3 = terrain_3d(t.view(), &m);
    for c in [palette::PURSUER, palette::EVADER] {
        assert!(
            v3.pixels().filter(|p| **p == c).count() > 50,
            "pin head in {c:?}"
        );
    }
}

#[test]
fn the_3d_view_has_relief_and_both_obstacle_types() {
    let t = synthetic_terrain(200, 150, 6);
    let img = terrain_3d(t.view(), &[]);
    assert_eq!((img.width(), img.height()), (1200, 900));
    assert!(distinct_colors(&img) > 3000, "{}", distinct_colors(&img));
    // Draped obstacles keep their hue through the hill shade: blue-dominant and magenta-dominant pixels.
    let blue = img
        .pixels()
        .filter(|p| p[2] > 150 && p[0] < 60 && p[1] < 150)
        .count();
    let magenta = img
        .pixels()
        .filter(|p| p[0] > 120 && p[2] > 110 && p[1] < 50)
        .count();
    assert!(
        blue > 100 && magenta > 100,
        "blue {blue}, magenta {magenta}"
    );
}

#[test]
fn big_grids_are_aggregated_and_clamped() {
    let t = synthetic_terrain(1800, 600, 7);
    let f = frame_of(&t, &[]);
    assert_eq!((f.px, f.k), (1, 2));
    assert_eq!((f.width_px(), f.height_px()), (900, 300));
    let img = terrain_map(t.view(), &[]);
    assert!(img.width() < 1500);
    // Obstacles still show, as a tint mixed into the blocks that hold them.
    let tinted = img
        .pixels()
        .filter(|p| u16::from(p[2]) > u16::from(p[1]) + 40 && p[2] > 120)
        .count();
    assert!(tinted > 1000, "{tinted}");
    let v3 = terrain_3d(t.view(), &[]);
    assert!(distinct_colors(&v3) > 2000);
}

#[test]
fn tiny_grids_and_odd_markers_do_not_panic() {
    for (w, h) in [(1, 1), (2, 1), (1, 5), (3, 3)] {
        let t = flat(w, h, &[(Cell::new(0, 0), 2)]);
        let m = vec![
            Marker::new(Cell::new(0, 0), MarkerKind::Start, "rover"),
            Marker::new(Cell::new(-5, 99), MarkerKind::Destination, "far away"),
            Marker::new(Cell::new(0, 0), MarkerKind::Destination, ""),
        ];
        let a = terrain_map(t.view(), &m);
        let b = terrain_3d(t.view(), &m);
        assert!(a.width() > 100 && b.width() > 100);
    }
}
