//! The 2D terrain map (`terrain.png`): hill-shaded hypsometric tint, region
//! patterns, obstacles, labelled start and destination markers, axes with
//! cell coordinates and a legend panel.
//!
//! The pieces ([`MapFrame`], [`paint_terrain`], [`draw_axes`],
//! [`draw_markers`], [`terrain_legend`]) are public so that game maps can
//! draw paths and events over the same base.

use crate::canvas::{Canvas, GLYPH, text_width};
use crate::color::{self, Color, FRAME, INK, PAPER, Ramp, WHITE, palette, scale};
use crate::legend::{Item, Legend, Swatch, nice_ticks};
use crate::raster::{Light, Raster, obstacle_mix, region_of, region_paint};
use crate::symbol::{Shape, draw_symbol};
use crate::{Marker, MarkerKind};
use peg_world::{Cell, Region, TerrainView};

/// Options of the 2D map.
#[derive(Debug, Clone)]
pub struct MapOptions {
    /// Title line; `None` gives "Terrain W x H".
    pub title: Option<String>,
    /// Wanted map side in pixels for small and medium grids (a whole number
    /// of pixels per cell gets as close as it can).
    pub target_px: u32,
    /// Largest map side in pixels: bigger grids are aggregated, several cells per pixel.
    pub max_px: u32,
    /// Draw the legend panel.
    pub legend: bool,
}

impl Default for MapOptions {
    fn default() -> Self {
        MapOptions {
            title: None,
            target_px: 900,
            max_px: 1500,
            legend: true,
        }
    }
}

/// Where the map sits in the picture and how cells map to pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapFrame {
    /// Top-left pixel of the map area.
    pub x0: i32,
    pub y0: i32,
    /// Pixels per texel side (>= 1).
    pub px: u32,
    /// Cells per texel side (>= 1; > 1 only when `px == 1`).
    pub k: u32,
    /// Texels across and down.
    pub tex_w: u32,
    pub tex_h: u32,
    /// Grid size in cells.
    pub grid_w: u32,
    pub grid_h: u32,
}

impl MapFrame {
    /// Chooses the scale for a `grid_w x grid_h` grid: `target_px / side`
    /// pixels per cell (at least 1, at most 40), or, above `max_px` cells, the
    /// fewest cells per pixel that fit.
    pub fn for_grid(grid_w: u32, grid_h: u32, opts: &MapOptions) -> MapFrame {
        let side = grid_w.max(grid_h).max(1);
        let max_px = opts.max_px.max(16);
        let (px, k) = if side <= max_px {
            let s = ((opts.target_px + side / 2) / side).clamp(1, 40);
            (s.min((max_px / side).max(1)), 1)
        } else {
            (1, side.div_ceil(max_px))
        };
        MapFrame {
            x0: 0,
            y0: 0,
            px,
            k,
            tex_w: grid_w.div_ceil(k),
            tex_h: grid_h.div_ceil(k),
            grid_w,
            grid_h,
        }
    }

    pub fn width_px(&self) -> i32 {
        (self.tex_w * self.px) as i32
    }

    pub fn height_px(&self) -> i32 {
        (self.tex_h * self.px) as i32
    }

    /// Pixels per cell (fractional when several cells share a pixel).
    pub fn px_per_cell(&self) -> f32 {
        self.px as f32 / self.k as f32
    }

    /// Image position of the centre of cell `c` (north up: row 0 is the north edge).
    pub fn cell_center(&self, c: Cell) -> (f32, f32) {
        let s = self.px_per_cell();
        let x = self.x0 as f32 + (c.x as f32 + 0.5) * s;
        let y = self.y0 as f32 + self.height_px() as f32 - (c.y as f32 + 0.5) * s;
        (x, y)
    }

    /// The cell under image pixel `(x, y)`, if on the map.
    pub fn cell_at(&self, x: i32, y: i32) -> Option<Cell> {
        let (mx, my) = (x - self.x0, y - self.y0);
        if mx < 0 || my < 0 || mx >= self.width_px() || my >= self.height_px() {
            return None;
        }
        let s = self.px_per_cell();
        let cx = (mx as f32 / s) as i32;
        let cy = ((self.height_px() - 1 - my) as f32 / s) as i32;
        Some(Cell::new(
            cx.min(self.grid_w as i32 - 1),
            cy.min(self.grid_h as i32 - 1),
        ))
    }

    /// A description of the scale for legends: "3 px per cell" or "2 x 2 cells per px".
    pub fn scale_note(&self) -> String {
        if self.k > 1 {
            format!("{k} x {k} cells per pixel", k = self.k)
        } else {
            format!("{} px per cell", self.px)
        }
    }
}

/// Paints the terrain into the map area of `frame`: hypsometric tint times
/// hill shade, region patterns and outlines, obstacles.
pub fn paint_terrain(cv: &mut Canvas, frame: &MapFrame, raster: &Raster) {
    let ramp = Ramp::terrain();
    let z = raster.adaptive_z_scale(0.8);
    let class = |i: usize| peg_world::terrain::height_class(raster.height[i]);
    let shade = raster.hill_shade(z, Light::NORTH_WEST);
    let s = frame.px as i32;
    let (tw, th) = (raster.w, raster.h);
    let big_cells = raster.k == 1 && s >= 7;
    for ty in 0..th {
        // Image row block of this texel row: north at the top.
        let py0 = frame.y0 + (th - 1 - ty) as i32 * s;
        for tx in 0..tw {
            let i = raster.index(tx, ty);
            let px0 = frame.x0 + tx as i32 * s;
            let base = scale(ramp.at(raster.height[i]), shade[i]);
            let region = region_of(raster.region[i]);
            let west = (tx > 0).then(|| raster.region[i - 1]);
            let north = (ty + 1 < th).then(|| raster.region[raster.index(tx, ty + 1)]);
            let edge_w = west.is_some_and(|r| r != raster.region[i]);
            let edge_n = north.is_some_and(|r| r != raster.region[i]);
            let cls = class(i);
            let contour_w = tx > 0 && class(i - 1) != cls;
            let contour_n = ty + 1 < th && class(raster.index(tx, ty + 1)) != cls;
            let obst = obstacle_mix(raster.obst1[i], raster.obst2[i], raster.cells[i]);
            for j in 0..s {
                for k in 0..s {
                    let (x, y) = (px0 + k, py0 + j);
                    let mut c = region_paint(base, region, x, y);
                    if (contour_w && k == 0) || (contour_n && j == 0) {
                        c = color::mix(c, palette::CONTOUR, palette::CONTOUR_ALPHA);
                    }
                    if (edge_w && k == 0) || (edge_n && j == 0) {
                        c = palette::REGION_EDGE;
                    }
                    if let Some((oc, a)) = obst
                        && !big_cells
                    {
                        c = if s >= 4 && raster.k == 1 {
                            if k == 0 || j == 0 || k == s - 1 || j == s - 1 {
                                palette::OBSTACLE_EDGE
                            } else {
                                oc
                            }
                        } else {
                            color::mix(c, oc, a)
                        };
                    }
                    cv.put(x, y, c);
                }
            }
            if big_cells && let Some((oc, _)) = obst {
                let (cx, cy) = (px0 as f32 + s as f32 / 2.0, py0 as f32 + s as f32 / 2.0);
                let shape = if raster.obst2[i] > 0 {
                    Shape::Square
                } else {
                    Shape::Circle
                };
                let r = s as f32 * 0.36;
                draw_symbol(
                    cv,
                    shape,
                    cx,
                    cy,
                    r,
                    oc,
                    Some((palette::OBSTACLE_EDGE, (s as f32 / 10.0).max(1.0))),
                );
            }
        }
    }
}

/// The obstacle symbols as the map draws them at this frame's scale.
pub fn obstacle_swatches(frame: &MapFrame) -> [(Swatch, Shape); 2] {
    let big = frame.k == 1 && frame.px >= 7;
    let mk = |c: Color, shape: Shape| {
        if big {
            (Swatch::Fill(WHITE), shape)
        } else {
            (
                Swatch::Pattern(Box::new(move |x, y| {
                    // A few small "cells" on a light ground, like the map shows them.
                    let on = (2..=5).contains(&(x % 9)) && (5..=8).contains(&y);
                    if on {
                        c
                    } else {
                        color::mix(WHITE, Ramp::terrain().at(0.3), 0.7)
                    }
                })),
                shape,
            )
        }
    };
    [
        mk(palette::OBSTACLE_1, Shape::Circle),
        mk(palette::OBSTACLE_2, Shape::Square),
    ]
}

/// The standard terrain legend: height ramp, regions, obstacles (with counts),
/// agent markers present in `markers`, and the grid scale. Callers may push
/// more items before drawing it.
pub fn terrain_legend(view: TerrainView<'_>, markers: &[Marker], frame: &MapFrame) -> Legend {
    let census = view.census();
    let n = (view.width() as usize * view.height() as usize).max(1);
    let pct = |c: usize| 100.0 * c as f64 / n as f64;
    let mut l = Legend::new(236);
    l.title("Legend");
    l.heading("Height (normalised, 0..1)");
    l.push(Item::RampBar {
        ramp: Ramp::terrain(),
        lo: 0.0,
        hi: 1.0,
        ticks: vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0],
        decimals: 1,
    });
    l.note("thin lines: contours at 0.2 steps");
    l.note("hill shade: light from the NW");
    l.heading("Regions");
    let go = Ramp::terrain().at(0.3);
    l.swatch(
        Swatch::Fill(go),
        format!("go (0)        {:4.1}%", pct(census.go)),
    );
    l.swatch(
        Swatch::Pattern(Box::new(move |x, y| region_paint(go, Region::SlowGo, x, y))),
        format!("slow-go (4)   {:4.1}%", pct(census.slow_go)),
    );
    l.swatch(
        Swatch::Pattern(Box::new(move |x, y| region_paint(go, Region::NoGo, x, y))),
        format!("no-go (8)     {:4.1}%", pct(census.no_go)),
    );
    l.heading("Obstacles (one cell each)");
    let [s1, s2] = obstacle_swatches(frame);
    let label1 = format!("type 1 (code 9)  {}", census.type1);
    let label2 = format!("type 2 (code 7)  {}", census.type2);
    for ((sw, shape), color, label) in [
        (s1, palette::OBSTACLE_1, label1),
        (s2, palette::OBSTACLE_2, label2),
    ] {
        match sw {
            Swatch::Fill(_) => {
                l.symbol(shape, color, label);
            }
            sw => {
                l.swatch(sw, label);
            }
        }
    }
    if frame.k > 1 {
        l.note("(blocks with obstacles are tinted)");
    }
    if !markers.is_empty() {
        l.heading("Agents");
        l.push(Item::Symbols(vec![
            (Shape::Circle, WHITE, "start".to_string()),
            (Shape::Star, WHITE, "destination".to_string()),
        ]));
        let mut roles: Vec<(Shape, Color, String)> = Vec::new();
        for m in markers {
            let name = role_name(&m.label);
            if !roles.iter().any(|r| r.2 == name) {
                roles.push((Shape::Square, palette::role(&m.label), name));
            }
        }
        for chunk in roles.chunks(3) {
            l.push(Item::Symbols(chunk.to_vec()));
        }
    }
    l.heading("Grid");
    l.note(format!(
        "{} x {} cells, {}",
        view.width(),
        view.height(),
        frame.scale_note()
    ));
    l.note("x grows east, y grows north");
    l
}

/// The role word of a marker label (`rover`, `evader`, `pursuer`), else the label.
fn role_name(label: &str) -> String {
    let l = label.to_ascii_lowercase();
    for r in ["pursuer", "evader", "rover"] {
        if l.contains(r) {
            return r.to_string();
        }
    }
    label.to_string()
}

/// Frame, ticks with cell coordinates on all four sides (labels left and
/// below) and axis titles.
pub fn draw_axes(cv: &mut Canvas, frame: &MapFrame) {
    let (w, h) = (frame.width_px(), frame.height_px());
    let (x0, y0) = (frame.x0, frame.y0);
    cv.stroke_rect(x0 - 1, y0 - 1, w + 2, h + 2, 1, FRAME);
    let max_x = (w / 70).clamp(2, 12) as u32;
    let max_y = (h / 50).clamp(2, 16) as u32;
    for t in nice_ticks(frame.grid_w, max_x) {
        let (px, _) = frame.cell_center(Cell::new(t as i32, 0));
        let px = px.floor() as i32;
        cv.fill_rect(px, y0 + h + 1, 1, 5, INK);
        cv.fill_rect(px, y0 - 6, 1, 5, INK);
        cv.text_centered(px + 1, y0 + h + 8, &t.to_string(), 1, INK);
    }
    for t in nice_ticks(frame.grid_h, max_y) {
        let (_, py) = frame.cell_center(Cell::new(0, t as i32));
        let py = py.floor() as i32;
        cv.fill_rect(x0 - 6, py, 5, 1, INK);
        cv.fill_rect(x0 + w + 1, py, 5, 1, INK);
        cv.text_right(x0 - 9, py - GLYPH / 2, &t.to_string(), 1, INK);
    }
    cv.text_centered(x0 + w / 2, y0 + h + 22, "x (cells, east)", 1, INK);
    let label = "y (cells, north)";
    let lw = text_width(label, 1);
    let digits = text_width(&frame.grid_h.saturating_sub(1).to_string(), 1);
    cv.text_vertical(
        x0 - 9 - digits - 6 - GLYPH,
        y0 + h / 2 - lw / 2,
        label,
        1,
        INK,
    );
}

/// Draws start and destination markers with boxed labels. Labels avoid each
/// other and stay inside the map where they can.
pub fn draw_markers(cv: &mut Canvas, frame: &MapFrame, markers: &[Marker]) {
    let r = (frame.px_per_cell() * 0.6).clamp(7.0, 14.0);
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    // Symbols first so that labels are never hidden under a later symbol.
    let centers: Vec<(f32, f32)> = markers.iter().map(|m| frame.cell_center(m.cell)).collect();
    for (m, &(cx, cy)) in markers.iter().zip(&centers) {
        let shape = marker_shape(m.kind);
        draw_symbol(
            cv,
            shape,
            cx,
            cy,
            r,
            palette::role(&m.label),
            Some((palette::MARKER_EDGE, 2.0)),
        );
        placed.push((
            (cx - r) as i32,
            (cy - r) as i32,
            (2.0 * r) as i32,
            (2.0 * r) as i32,
        ));
    }
    let (mx0, my0, mx1, my1) = (
        frame.x0,
        frame.y0,
        frame.x0 + frame.width_px(),
        frame.y0 + frame.height_px(),
    );
    for (m, &(cx, cy)) in markers.iter().zip(&centers) {
        if m.label.is_empty() {
            continue;
        }
        let (tw, th) = (text_width(&m.label, 1) + 8, GLYPH + 6);
        let (cx, cy, ri) = (cx as i32, cy as i32, r as i32 + 4);
        let candidates = [
            (cx + ri, cy - th / 2),
            (cx - ri - tw, cy - th / 2),
            (cx - tw / 2, cy - ri - th),
            (cx - tw / 2, cy + ri),
            (cx + ri, cy - ri - th),
            (cx - ri - tw, cy + ri),
            (cx + ri, cy + ri),
            (cx - ri - tw, cy - ri - th),
        ];
        let inside = |&(x, y): &(i32, i32)| x >= mx0 && y >= my0 && x + tw <= mx1 && y + th <= my1;
        let free = |&(x, y): &(i32, i32)| {
            !placed
                .iter()
                .any(|&(px, py, pw, ph)| x < px + pw && px < x + tw && y < py + ph && py < y + th)
        };
        let pos = candidates
            .iter()
            .find(|p| inside(p) && free(p))
            .or_else(|| candidates.iter().find(|p| inside(p)))
            .copied()
            .unwrap_or(candidates[0]);
        let (lx, ly) = pos;
        cv.blend_rect(lx, ly, tw, th, WHITE, 0.85);
        cv.stroke_rect(lx, ly, tw, th, 1, INK);
        cv.text(lx + 4, ly + 3, &m.label, 1, INK);
        placed.push((lx, ly, tw, th));
    }
}

/// The symbol of a marker kind.
pub fn marker_shape(kind: MarkerKind) -> Shape {
    match kind {
        MarkerKind::Start => Shape::Circle,
        MarkerKind::Destination => Shape::Star,
    }
}

/// Where everything goes in the 2D picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    pub frame: MapFrame,
    /// Top-left of the legend panel (when there is one).
    pub legend_x: i32,
    pub legend_y: i32,
    /// Picture size.
    pub width: i32,
    pub height: i32,
}

const MARGIN: i32 = 12;
const TITLE_H: i32 = 2 * GLYPH + 8 + GLYPH + 10;

/// Lays out the 2D picture for a terrain and a legend of size `legend` (`(0, 0)` for none).
pub fn layout(grid_w: u32, grid_h: u32, opts: &MapOptions, legend: (i32, i32)) -> Layout {
    let mut frame = MapFrame::for_grid(grid_w, grid_h, opts);
    let ylabel_w = text_width(&grid_h.saturating_sub(1).to_string(), 1) + 9 + 6 + GLYPH + 6;
    let xlabel_h = 8 + GLYPH + 6 + GLYPH + 8;
    frame.x0 = MARGIN + ylabel_w;
    frame.y0 = MARGIN + TITLE_H + 8;
    let (mw, mh) = (frame.width_px(), frame.height_px());
    let legend_x = frame.x0 + mw + 16;
    let (lw, lh) = legend;
    let width = if lw > 0 {
        legend_x + lw + MARGIN
    } else {
        frame.x0 + mw + MARGIN + 8
    };
    let height = frame.y0 + mh.max(lh) + xlabel_h + MARGIN;
    Layout {
        frame,
        legend_x,
        legend_y: frame.y0,
        width,
        height,
    }
}

/// Renders the whole 2D map.
pub fn render(view: TerrainView<'_>, markers: &[Marker], opts: &MapOptions) -> Canvas {
    let probe = MapFrame::for_grid(view.width(), view.height(), opts);
    let legend = opts.legend.then(|| terrain_legend(view, markers, &probe));
    let lay = layout(
        view.width(),
        view.height(),
        opts,
        legend.as_ref().map_or((0, 0), Legend::size),
    );
    let frame = lay.frame;
    let raster = Raster::build(view, frame.k);
    let mut cv = Canvas::new(lay.width as u32, lay.height as u32, PAPER);

    let title = opts
        .title
        .clone()
        .unwrap_or_else(|| format!("Terrain {} x {}", view.width(), view.height()));
    cv.text(MARGIN, MARGIN, &title, 2, INK);
    let sub = format!(
        "2D map, north up  |  {} x {} cells, {}  |  height tint with NW hill shade",
        view.width(),
        view.height(),
        frame.scale_note()
    );
    cv.text(MARGIN, MARGIN + 2 * GLYPH + 6, &sub, 1, color::INK_SOFT);

    paint_terrain(&mut cv, &frame, &raster);
    draw_axes(&mut cv, &frame);
    draw_markers(&mut cv, &frame, markers);
    if let Some(l) = legend {
        l.draw(&mut cv, lay.legend_x, lay.legend_y);
    }
    cv
}
