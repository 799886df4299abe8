//! The game map (`map.png` of `peg run --out`): the 2D terrain map with the
//! agents' paths drawn over it, their starts, destinations and final
//! cells, and the capture point.
//!
//! Built from the pieces of [`crate::map2d`] (frame, terrain paint, axes,
//! markers, legend), so that cells sit on the same pixels as in `terrain.png`.

use crate::Marker;
use crate::canvas::{Canvas, GLYPH};
use crate::color::{self, Color, INK, PAPER, WHITE, palette};
use crate::legend::{Item, Legend, Swatch};
use crate::map2d::{self, MapFrame, MapOptions};
use crate::raster::Raster;
use crate::symbol::{Shape, draw_symbol};
use image::RgbImage;
use peg_world::{Cell, TerrainView};

/// Outer margin and title block height, as the terrain map lays them out.
const MARGIN: i32 = 12;

/// One agent's path: a label (its role word picks the colour, as for
/// markers) and its cells from the start, one per move.
pub type Path<'a> = (&'a str, &'a [Cell]);

/// `map.png` with the default title.
pub fn game_map(
    view: TerrainView<'_>,
    markers: &[Marker],
    paths: &[Path<'_>],
    capture: Option<Cell>,
) -> RgbImage {
    game_map_titled(view, markers, paths, capture, "Game")
}

/// `map.png` with a title line (scenario, outcome, ticks).
pub fn game_map_titled(
    view: TerrainView<'_>,
    markers: &[Marker],
    paths: &[Path<'_>],
    capture: Option<Cell>,
    title: &str,
) -> RgbImage {
    let opts = MapOptions {
        title: Some(title.to_string()),
        ..MapOptions::default()
    };
    render(view, markers, paths, capture, &opts).into_image()
}

/// The square that marks where an agent's path ends, in its role's colour.
pub fn draw_final_cell(cv: &mut Canvas, x: f32, y: f32, r: f32, label: &str) {
    draw_symbol(
        cv,
        Shape::Square,
        x,
        y,
        r,
        palette::role(label),
        Some((palette::MARKER_EDGE, 1.5)),
    );
}

/// The cross that marks a capture.
pub fn draw_capture(cv: &mut Canvas, x: f32, y: f32, r: f32) {
    draw_symbol(cv, Shape::Cross, x, y, r * 1.6, INK, Some((WHITE, 1.5)));
}

/// The whole game map on a canvas.
pub fn render(
    view: TerrainView<'_>,
    markers: &[Marker],
    paths: &[Path<'_>],
    capture: Option<Cell>,
    opts: &MapOptions,
) -> Canvas {
    let probe = MapFrame::for_grid(view.width(), view.height(), opts);
    let legend = opts.legend.then(|| {
        let mut l = map2d::terrain_legend(view, markers, &probe);
        game_legend(&mut l, paths, capture);
        l
    });
    let lay = map2d::layout(
        view.width(),
        view.height(),
        opts,
        legend.as_ref().map_or((0, 0), Legend::size),
    );
    let frame = lay.frame;
    let raster = Raster::build(view, frame.k);
    let mut cv = Canvas::new(lay.width as u32, lay.height as u32, PAPER);

    let title = opts.title.as_deref().unwrap_or("Game");
    cv.text(MARGIN, MARGIN, title, 2, INK);
    let moves: Vec<String> = paths
        .iter()
        .map(|(l, p)| format!("{l} {} moves", p.len().saturating_sub(1)))
        .collect();
    let sub = format!(
        "game map, north up  |  {} x {} cells, {}  |  {}",
        view.width(),
        view.height(),
        frame.scale_note(),
        moves.join(", ")
    );
    cv.text(MARGIN, MARGIN + 2 * GLYPH + 6, &sub, 1, color::INK_SOFT);

    map2d::paint_terrain(&mut cv, &frame, &raster);
    map2d::draw_axes(&mut cv, &frame);
    for (label, cells) in paths {
        draw_path(&mut cv, &frame, cells, palette::role(label));
    }
    map2d::draw_markers(&mut cv, &frame, markers);
    let r = end_radius(&frame);
    for (label, cells) in paths {
        if let Some(&last) = cells.last() {
            let (x, y) = frame.cell_center(last);
            draw_final_cell(&mut cv, x, y, r, label);
        }
    }
    if let Some(c) = capture {
        let (x, y) = frame.cell_center(c);
        draw_capture(&mut cv, x, y, r);
        let rx = (x + r * 1.6 + 4.0) as i32;
        cv.text_halo(rx, (y as i32) - GLYPH / 2, "capture", 1, INK, WHITE);
    }
    if let Some(l) = legend {
        l.draw(&mut cv, lay.legend_x, lay.legend_y);
    }
    cv
}

/// Pixel width of a path: about half a cell, readable at every scale.
fn path_width(frame: &MapFrame) -> f32 {
    (frame.px_per_cell() * 0.6).clamp(1.5, 5.0)
}

fn end_radius(frame: &MapFrame) -> f32 {
    (frame.px_per_cell() * 0.5).clamp(4.0, 9.0)
}

/// A path as a line through cell centres, over a dark casing so it reads
/// on light and dark terrain alike.
fn draw_path(cv: &mut Canvas, frame: &MapFrame, cells: &[Cell], c: Color) {
    let w = path_width(frame);
    let pts: Vec<(f32, f32)> = cells.iter().map(|&cell| frame.cell_center(cell)).collect();
    for (casing, width) in [(true, w + 2.0), (false, w)] {
        let col = if casing { palette::MARKER_EDGE } else { c };
        for s in pts.windows(2) {
            let ((x0, y0), (x1, y1)) = (s[0], s[1]);
            cv.thick_line(x0, y0, x1, y1, width, col);
        }
    }
}

/// The game's legend items, appended to the terrain legend.
fn game_legend(l: &mut Legend, paths: &[Path<'_>], capture: Option<Cell>) {
    if paths.is_empty() && capture.is_none() {
        return;
    }
    l.heading("Game");
    for (label, cells) in paths {
        let c = palette::role(label);
        l.swatch(
            Swatch::Pattern(Box::new(move |_x, y| match y {
                5..=8 => c,
                4 | 9 => palette::MARKER_EDGE,
                _ => WHITE,
            })),
            format!("{label} path, {} moves", cells.len().saturating_sub(1)),
        );
    }
    if !paths.is_empty() {
        l.push(Item::Symbol {
            shape: Shape::Square,
            fill: WHITE,
            label: "final cell".into(),
        });
    }
    if capture.is_some() {
        l.push(Item::Symbol {
            shape: Shape::Cross,
            fill: INK,
            label: "capture (evader's cell)".into(),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MarkerKind;
    use peg_world::Terrain;

    #[test]
    fn paths_are_drawn_in_role_colours() {
        let n = 40 * 30;
        let t = Terrain::from_layers(40, 30, vec![0.3; n], vec![0; n], vec![0; n]).unwrap();
        let path: Vec<Cell> = (5..35).map(|x| Cell::new(x, 10)).collect();
        let markers = [Marker::new(path[0], MarkerKind::Start, "evader")];
        let img = game_map(
            t.view(),
            &markers,
            &[("evader", &path)],
            Some(Cell::new(34, 10)),
        );
        let frame = {
            let opts = MapOptions::default();
            let probe = MapFrame::for_grid(40, 30, &opts);
            let mut l = map2d::terrain_legend(t.view(), &markers, &probe);
            game_legend(&mut l, &[("evader", &path)], Some(Cell::new(34, 10)));
            map2d::layout(40, 30, &opts, l.size()).frame
        };
        let (x, y) = frame.cell_center(Cell::new(20, 10));
        let p = img.get_pixel(x as u32, y as u32).0;
        let e = palette::EVADER;
        assert_eq!(p, e.0, "the path runs through (20, 10)");
    }
}
