//! Pictures of a recorded game (`peg replay`): the replay map (`map.png`:
//! paths whose colour fades with time, violations where they happened,
//! capture or arrival), the distance between pursuer and evader over time
//! (`distance.png`, thesis figure 69) and the animation (`game.gif`: one
//! frame every N ticks with the paths so far, each agent's 15 x 15
//! metazone and a tick counter).
//!
//! The input is neutral ([`GameTrack`], [`Event`]), so this crate does not
//! depend on the supervisor's replay records.

use crate::canvas::{Canvas, GLYPH};
use crate::chart::{self, LineChart, RefLine, Series};
use crate::color::{self, Color, INK, INK_SOFT, PAPER, WHITE, palette, rgb};
use crate::legend::{Item, Legend, Swatch};
use crate::map2d::{self, MapFrame, MapOptions};
use crate::raster::Raster;
use crate::symbol::{Shape, draw_symbol};
use crate::{Marker, VizError};
use image::RgbImage;
use peg_world::{Cell, TerrainView};
use std::borrow::Cow;
use std::collections::HashMap;

const MARGIN: i32 = 12;
/// The metazone's half side (SPEC §3: 15 x 15 around the agent).
pub const METAZONE_HALF: i32 = 7;
/// Violation marks: cyan, a colour no terrain or role uses.
pub const VIOLATION: Color = rgb(0, 215, 230);

/// One agent's cells, state by state: `states[0]` is its start, `states[t]`
/// its cell at the end of tick `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct GameTrack {
    /// The role word (`rover`, `evader`, `pursuer`) picks the colour.
    pub label: String,
    pub states: Vec<Cell>,
}

impl GameTrack {
    /// The cell at the end of tick `t` (the last one after the game).
    pub fn at(&self, t: u32) -> Cell {
        let i = (t as usize).min(self.states.len().saturating_sub(1));
        self.states.get(i).copied().unwrap_or(Cell::new(0, 0))
    }
}

/// Something that happened at a cell in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// Violations counted for the move of this tick (`SPEC §6.6`).
    Violations(u32),
    /// The evader was captured (the cell is the evader's).
    Capture,
    /// The agent reached its destination.
    Arrival,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub tick: u32,
    pub cell: Cell,
    /// The role of the agent it happened to.
    pub label: String,
    pub kind: EventKind,
}

/// A recorded game, as the pictures need it.
#[derive(Debug, Clone)]
pub struct ReplayPicture<'a> {
    pub view: TerrainView<'a>,
    /// Starts and destinations.
    pub markers: Vec<Marker>,
    pub tracks: Vec<GameTrack>,
    pub events: Vec<Event>,
    /// Ticks played.
    pub ticks: u32,
    pub title: String,
}

/// The shape of a role's violation marks.
fn violation_shape(label: &str) -> Shape {
    if label.contains("pursuer") {
        Shape::Diamond
    } else {
        Shape::TriangleUp
    }
}

/// A role's path colour at fraction `f` of the game (0 start, 1 end):
/// pale at first, full at the end.
pub fn faded(c: Color, f: f32) -> Color {
    color::mix(c, WHITE, 0.75 * (1.0 - f.clamp(0.0, 1.0)))
}

/// `map.png` of `peg replay`.
pub fn replay_map(pic: &ReplayPicture<'_>) -> RgbImage {
    let opts = MapOptions {
        title: Some(pic.title.clone()),
        ..MapOptions::default()
    };
    let view = pic.view;
    let probe = MapFrame::for_grid(view.width(), view.height(), &opts);
    let mut legend = map2d::terrain_legend(view, &pic.markers, &probe);
    replay_legend(&mut legend, pic);
    let lay = map2d::layout(view.width(), view.height(), &opts, legend.size());
    let frame = lay.frame;
    let raster = Raster::build(view, frame.k);
    let mut cv = Canvas::new(lay.width as u32, lay.height as u32, PAPER);
    cv.text(MARGIN, MARGIN, &pic.title, 2, INK);
    let viol: Vec<String> = pic
        .tracks
        .iter()
        .map(|t| {
            let n: u32 = pic
                .events
                .iter()
                .filter(|e| e.label == t.label)
                .map(|e| match e.kind {
                    EventKind::Violations(n) => n,
                    _ => 0,
                })
                .sum();
            format!("{} {} violations", t.label, n)
        })
        .collect();
    let sub = format!(
        "replay, north up  |  {} x {} cells, {}  |  {} ticks  |  {}",
        view.width(),
        view.height(),
        frame.scale_note(),
        pic.ticks,
        viol.join(", ")
    );
    cv.text(MARGIN, MARGIN + 2 * GLYPH + 6, &sub, 1, INK_SOFT);
    map2d::paint_terrain(&mut cv, &frame, &raster);
    map2d::draw_axes(&mut cv, &frame);
    let w = (frame.px_per_cell() * 0.6).clamp(1.5, 5.0);
    let total = pic.ticks.max(1) as f32;
    for casing in [true, false] {
        for t in &pic.tracks {
            let c = palette::role(&t.label);
            for (i, s) in t.states.windows(2).enumerate() {
                if s[0] == s[1] {
                    continue;
                }
                let (a, b) = (frame.cell_center(s[0]), frame.cell_center(s[1]));
                if casing {
                    cv.thick_line(a.0, a.1, b.0, b.1, w + 2.0, palette::MARKER_EDGE);
                } else {
                    let col = faded(c, (i + 1) as f32 / total);
                    cv.thick_line(a.0, a.1, b.0, b.1, w, col);
                }
            }
        }
    }
    map2d::draw_markers(&mut cv, &frame, &pic.markers);
    let r = (frame.px_per_cell() * 0.5).clamp(4.0, 9.0);
    for e in &pic.events {
        if let EventKind::Violations(_) = e.kind {
            let (x, y) = frame.cell_center(e.cell);
            draw_symbol(
                &mut cv,
                violation_shape(&e.label),
                x,
                y,
                (r * 0.6).max(3.0),
                VIOLATION,
                Some((palette::MARKER_EDGE, 1.0)),
            );
        }
    }
    for t in &pic.tracks {
        let (x, y) = frame.cell_center(t.at(pic.ticks));
        crate::game::draw_final_cell(&mut cv, x, y, r, &t.label);
    }
    for e in &pic.events {
        let (x, y) = frame.cell_center(e.cell);
        let label = match e.kind {
            EventKind::Capture => {
                crate::game::draw_capture(&mut cv, x, y, r);
                format!("capture, tick {}", e.tick)
            }
            EventKind::Arrival => {
                cv.circle(x, y, r * 1.9, 3.0, palette::MARKER_EDGE);
                cv.circle(x, y, r * 1.9 - 1.0, 1.0, WHITE);
                format!("{} arrived, tick {}", e.label, e.tick)
            }
            EventKind::Violations(_) => continue,
        };
        let lw = crate::canvas::text_width(&label, 1);
        let mut rx = (x + r * 1.9 + 4.0) as i32;
        if rx + lw > frame.x0 + frame.width_px() {
            rx = (x - r * 1.9 - 4.0) as i32 - lw;
        }
        let ly = ((y + r * 1.9 + 4.0) as i32).min(frame.y0 + frame.height_px() - GLYPH - 2);
        cv.text_halo(rx, ly, &label, 1, INK, WHITE);
    }
    legend.draw(&mut cv, lay.legend_x, lay.legend_y);
    cv.into_image()
}

fn replay_legend(l: &mut Legend, pic: &ReplayPicture<'_>) {
    l.heading("Game");
    for t in &pic.tracks {
        let c = palette::role(&t.label);
        let moves = t.states.windows(2).filter(|s| s[0] != s[1]).count();
        l.swatch(
            Swatch::Pattern(Box::new(move |x, y| match y {
                5..=8 => faded(c, x as f32 / 25.0),
                4 | 9 => palette::MARKER_EDGE,
                _ => WHITE,
            })),
            format!("{} path, {moves} moves", t.label),
        );
    }
    l.note("paths fade: pale at the start, full at the end");
    l.push(Item::Symbol {
        shape: Shape::Square,
        fill: WHITE,
        label: "final cell".into(),
    });
    let mut shapes: Vec<(Shape, Color, String)> = Vec::new();
    for t in &pic.tracks {
        let s = violation_shape(&t.label);
        if !shapes.iter().any(|x| x.0 == s) {
            shapes.push((s, VIOLATION, format!("{} violation", t.label)));
        }
    }
    for s in shapes {
        l.push(Item::Symbol {
            shape: s.0,
            fill: s.1,
            label: s.2,
        });
    }
    for e in &pic.events {
        match e.kind {
            EventKind::Capture => {
                l.push(Item::Symbol {
                    shape: Shape::Cross,
                    fill: INK,
                    label: "capture (evader's cell)".into(),
                });
            }
            EventKind::Arrival => {
                l.push(Item::Symbol {
                    shape: Shape::Ring,
                    fill: INK,
                    label: "arrival".into(),
                });
            }
            EventKind::Violations(_) => {}
        }
    }
}

/// `distance.png`: Euclidean and Chebyshev distance between evader and
/// pursuer at the end of every tick (thesis figure 69), with the capture
/// radius (Chebyshev 2) and the metazone (Chebyshev 7). `None` for games
/// without both.
pub fn distance_chart(pic: &ReplayPicture<'_>) -> Option<RgbImage> {
    let ev = pic.tracks.iter().find(|t| t.label.contains("evader"))?;
    let pu = pic.tracks.iter().find(|t| t.label.contains("pursuer"))?;
    let mut eu = Vec::new();
    let mut ch = Vec::new();
    for t in 0..=pic.ticks {
        let (a, b) = (ev.at(t), pu.at(t));
        let (dx, dy) = (f64::from(a.x - b.x), f64::from(a.y - b.y));
        eu.push((f64::from(t), (dx * dx + dy * dy).sqrt()));
        ch.push((f64::from(t), dx.abs().max(dy.abs())));
    }
    let c = LineChart {
        title: "Distance between evader and pursuer".into(),
        subtitle: pic.title.clone(),
        x_label: "tick".into(),
        y_label: "distance (cells)".into(),
        series: vec![
            Series {
                label: "euclidean".into(),
                color: rgb(40, 90, 200),
                points: eu,
                markers: false,
            },
            Series {
                label: "chebyshev (max of |dx|, |dy|)".into(),
                color: rgb(150, 150, 150),
                points: ch,
                markers: false,
            },
        ],
        ref_lines: vec![
            RefLine {
                y: 7.0,
                label: "metazone: sensed within 7".into(),
                color: rgb(0, 150, 90),
            },
            RefLine {
                y: 2.0,
                label: "capture within 2".into(),
                color: palette::PURSUER,
            },
        ],
        integer_x: true,
    };
    Some(chart::line_chart(&c, 900, 480))
}

/// How to animate a game.
#[derive(Debug, Clone)]
pub struct AnimOptions {
    /// Ticks per frame; 0 chooses so that the game takes at most `max_frames`.
    pub every: u32,
    pub max_frames: u32,
    /// Delay per frame, in hundredths of a second.
    pub delay_cs: u16,
    /// How long the last frame stays.
    pub end_delay_cs: u16,
    /// Wanted map side in pixels (whole pixels per cell).
    pub target_px: u32,
}

impl Default for AnimOptions {
    fn default() -> Self {
        AnimOptions {
            every: 0,
            max_frames: 200,
            delay_cs: 8,
            end_delay_cs: 300,
            target_px: 600,
        }
    }
}

impl AnimOptions {
    /// The ticks per frame for a game of `ticks` ticks.
    pub fn step(&self, ticks: u32) -> u32 {
        if self.every > 0 {
            self.every
        } else {
            ticks.div_ceil(self.max_frames.max(1)).max(1)
        }
    }

    /// The ticks shown, from 0 (the starts) to the last, every `step`.
    pub fn frame_ticks(&self, ticks: u32) -> Vec<u32> {
        let s = self.step(ticks);
        let mut v: Vec<u32> = (0..=ticks).step_by(s as usize).collect();
        if v.last() != Some(&ticks) {
            v.push(ticks);
        }
        v
    }
}

/// Draws the frames of a game: the background (terrain, axes, starts and
/// destinations, title) is painted once and copied for each frame.
pub struct Animator<'p, 'a> {
    pic: &'p ReplayPicture<'a>,
    frame: MapFrame,
    background: Canvas,
}

impl<'p, 'a> Animator<'p, 'a> {
    pub fn new(pic: &'p ReplayPicture<'a>, opts: &AnimOptions) -> Self {
        let view = pic.view;
        let mopts = MapOptions {
            title: Some(pic.title.clone()),
            target_px: opts.target_px,
            max_px: opts.target_px.max(300),
            legend: false,
        };
        let lay = map2d::layout(view.width(), view.height(), &mopts, (0, 0));
        let frame = lay.frame;
        let raster = Raster::build(view, frame.k);
        // Wide enough for the longest counter line (the last tick's) and the title.
        let counter = counter_line(pic, pic.ticks);
        let text_w = crate::canvas::text_width(&counter, 1) + 2 * MARGIN;
        let title_scale = if crate::canvas::text_width(&pic.title, 2) + 2 * MARGIN <= lay.width {
            2
        } else {
            1
        };
        let width = lay.width.max(text_w);
        let mut cv = Canvas::new(width as u32, lay.height as u32, PAPER);
        cv.text(MARGIN, MARGIN, &pic.title, title_scale, INK);
        map2d::paint_terrain(&mut cv, &frame, &raster);
        map2d::draw_axes(&mut cv, &frame);
        map2d::draw_markers(&mut cv, &frame, &pic.markers);
        Animator {
            pic,
            frame,
            background: cv,
        }
    }

    pub fn size(&self) -> (u32, u32) {
        (
            self.background.width() as u32,
            self.background.height() as u32,
        )
    }

    /// The frame of tick `t` (0: the starts).
    pub fn frame(&self, t: u32) -> Canvas {
        let mut cv = self.background.clone();
        let f = &self.frame;
        let w = (f.px_per_cell() * 0.6).clamp(2.0, 4.0);
        for casing in [true, false] {
            for tr in &self.pic.tracks {
                let c = palette::role(&tr.label);
                let end = (t as usize).min(tr.states.len().saturating_sub(1));
                for s in tr.states[..=end].windows(2) {
                    if s[0] == s[1] {
                        continue;
                    }
                    let (a, b) = (f.cell_center(s[0]), f.cell_center(s[1]));
                    if casing {
                        cv.thick_line(a.0, a.1, b.0, b.1, w + 2.0, palette::MARKER_EDGE);
                    } else {
                        cv.thick_line(a.0, a.1, b.0, b.1, w, c);
                    }
                }
            }
        }
        let pc = f.px_per_cell();
        for tr in &self.pic.tracks {
            let c = palette::role(&tr.label);
            let cell = tr.at(t);
            // The metazone: the 15 x 15 cells around the agent (SPEC §3).
            let (cx, cy) = f.cell_center(cell);
            let half = (METAZONE_HALF as f32 + 0.5) * pc;
            let (x0, y0) = ((cx - half).round() as i32, (cy - half).round() as i32);
            let side = (2.0 * half).round() as i32;
            cv.stroke_rect(x0 - 1, y0 - 1, side + 2, side + 2, 1, palette::MARKER_EDGE);
            cv.stroke_rect(x0, y0, side, side, 1, c);
            cv.stroke_rect(x0 + 1, y0 + 1, side - 2, side - 2, 1, palette::MARKER_EDGE);
            draw_symbol(
                &mut cv,
                Shape::Circle,
                cx,
                cy,
                (pc * 1.2).clamp(3.0, 8.0),
                c,
                Some((palette::MARKER_EDGE, 1.5)),
            );
        }
        let r = (pc * 0.5).clamp(4.0, 9.0);
        for e in &self.pic.events {
            if e.tick > t {
                continue;
            }
            let (x, y) = f.cell_center(e.cell);
            match e.kind {
                EventKind::Capture => {
                    crate::game::draw_capture(&mut cv, x, y, r);
                }
                EventKind::Arrival => {
                    cv.circle(x, y, r * 1.9, 3.0, palette::MARKER_EDGE);
                }
                EventKind::Violations(_) => {}
            }
        }
        // The counter line under the title.
        let y = MARGIN + 2 * GLYPH + 6;
        cv.fill_rect(0, y - 2, cv.width(), GLYPH + 4, PAPER);
        cv.text(MARGIN, y, &counter_line(self.pic, t), 1, INK);
        cv
    }
}

/// The line under a frame's title: tick, each agent's cell and violations so far, the end.
fn counter_line(pic: &ReplayPicture<'_>, t: u32) -> String {
    let mut s = format!("tick {t:>5} / {}", pic.ticks);
    for tr in &pic.tracks {
        let c = tr.at(t);
        let v: u32 = pic
            .events
            .iter()
            .filter(|e| e.tick <= t && e.label == tr.label)
            .map(|e| match e.kind {
                EventKind::Violations(n) => n,
                _ => 0,
            })
            .sum();
        s.push_str(&format!("  |  {} ({}, {}) {v} viol.", tr.label, c.x, c.y));
    }
    let end = pic
        .events
        .iter()
        .find(|e| e.tick <= t && !matches!(e.kind, EventKind::Violations(_)));
    if let Some(e) = end {
        s.push_str(match e.kind {
            EventKind::Capture => "  |  CAPTURED",
            _ => "  |  ARRIVED",
        });
    }
    s
}

/// The colours every frame's overlays use, kept exact in the palette.
const EXACT: [Color; 8] = [
    palette::ROVER,
    palette::EVADER,
    palette::PURSUER,
    palette::OTHER_AGENT,
    palette::MARKER_EDGE,
    INK,
    PAPER,
    WHITE,
];

/// `game.gif`: the animation of a recorded game, one frame every
/// [`AnimOptions::step`] ticks. One global palette (the background
/// quantised, the overlay colours exact); each frame stores only the
/// rectangle that changed, with unchanged pixels transparent, so the file
/// stays small.
pub fn game_gif(pic: &ReplayPicture<'_>, opts: &AnimOptions) -> Result<Vec<u8>, VizError> {
    let anim = Animator::new(pic, opts);
    let (w, h) = anim.size();
    let bg = anim.background.image();
    let rgba: Vec<u8> = bg.pixels().flat_map(|p| [p[0], p[1], p[2], 255]).collect();
    let transparent = 255u8;
    let n_quant = 255 - EXACT.len();
    let nq = color_quant::NeuQuant::new(10, n_quant, &rgba);
    let mut pal = nq.color_map_rgb();
    pal.resize(n_quant * 3, 0);
    for c in EXACT {
        pal.extend_from_slice(&c.0);
    }
    pal.extend_from_slice(&[0, 0, 0]);
    let mut cache: HashMap<[u8; 3], u8> = HashMap::new();
    for (i, c) in EXACT.iter().enumerate() {
        cache.insert(c.0, (n_quant + i) as u8);
    }
    let mut index = |p: [u8; 3]| -> u8 {
        *cache
            .entry(p)
            .or_insert_with(|| nq.index_of(&[p[0], p[1], p[2], 255]) as u8)
    };
    let gif_err = |e: gif::EncodingError| VizError::Gif(e.to_string());
    let mut out = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut out, w as u16, h as u16, &pal).map_err(gif_err)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
        let ticks = opts.frame_ticks(pic.ticks);
        let mut prev: Option<RgbImage> = None;
        for (k, &t) in ticks.iter().enumerate() {
            let img = anim.frame(t).into_image();
            let delay = if k + 1 == ticks.len() {
                opts.end_delay_cs
            } else {
                opts.delay_cs
            };
            let (x0, y0, x1, y1) = match &prev {
                None => (0, 0, w - 1, h - 1),
                Some(p) => changed_box(p, &img).unwrap_or((0, 0, 0, 0)),
            };
            let (fw, fh) = (x1 - x0 + 1, y1 - y0 + 1);
            let mut buf = Vec::with_capacity((fw * fh) as usize);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let p = img.get_pixel(x, y).0;
                    let same = prev.as_ref().is_some_and(|q| q.get_pixel(x, y).0 == p);
                    buf.push(if same { transparent } else { index(p) });
                }
            }
            let frame = gif::Frame {
                delay,
                dispose: gif::DisposalMethod::Keep,
                transparent: prev.is_some().then_some(transparent),
                left: x0 as u16,
                top: y0 as u16,
                width: fw as u16,
                height: fh as u16,
                buffer: Cow::Owned(buf),
                ..gif::Frame::default()
            };
            enc.write_frame(&frame).map_err(gif_err)?;
            prev = Some(img);
        }
    }
    Ok(out)
}

/// The smallest rectangle `(x0, y0, x1, y1)` holding every pixel that differs.
fn changed_box(a: &RgbImage, b: &RgbImage) -> Option<(u32, u32, u32, u32)> {
    let (w, h) = b.dimensions();
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    let (ra, rb) = (a.as_raw(), b.as_raw());
    let row = (w * 3) as usize;
    for y in 0..h {
        let (sa, sb) = (
            &ra[y as usize * row..(y as usize + 1) * row],
            &rb[y as usize * row..(y as usize + 1) * row],
        );
        if sa == sb {
            continue;
        }
        y0 = y0.min(y);
        y1 = y1.max(y);
        let first = sa.iter().zip(sb).position(|(p, q)| p != q).unwrap_or(0) as u32 / 3;
        let last = (row
            - 1
            - sa.iter()
                .rev()
                .zip(sb.iter().rev())
                .position(|(p, q)| p != q)
                .unwrap_or(0)) as u32
            / 3;
        x0 = x0.min(first);
        x1 = x1.max(last);
    }
    (x0 <= x1 && y0 <= y1).then_some((x0, y0, x1, y1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MarkerKind;
    use peg_world::Terrain;

    fn terrain() -> Terrain {
        let (w, h) = (60u32, 50u32);
        let n = (w * h) as usize;
        let heights: Vec<f32> = (0..n).map(|i| (i % 60) as f32 / 60.0).collect();
        let mut regions = vec![0u8; n];
        for r in regions.iter_mut().skip(20 * 60).take(60 * 3) {
            *r = 4;
        }
        Terrain::from_layers(w, h, heights, regions, vec![0; n]).unwrap()
    }

    fn picture(t: &Terrain) -> ReplayPicture<'_> {
        let ev: Vec<Cell> = (0..=40).map(|i| Cell::new(5 + i, 5 + i / 2)).collect();
        let pu: Vec<Cell> = (0..=40)
            .map(|i| Cell::new(55 - i / 2, 40 - i / 2))
            .collect();
        ReplayPicture {
            view: t.view(),
            markers: vec![
                Marker::new(ev[0], MarkerKind::Start, "evader"),
                Marker::new(pu[0], MarkerKind::Start, "pursuer"),
            ],
            events: vec![
                Event {
                    tick: 10,
                    cell: ev[10],
                    label: "evader".into(),
                    kind: EventKind::Violations(2),
                },
                Event {
                    tick: 40,
                    cell: ev[40],
                    label: "evader".into(),
                    kind: EventKind::Capture,
                },
            ],
            tracks: vec![
                GameTrack {
                    label: "evader".into(),
                    states: ev,
                },
                GameTrack {
                    label: "pursuer".into(),
                    states: pu,
                },
            ],
            ticks: 40,
            title: "test game".into(),
        }
    }

    #[test]
    fn replay_map_fades_and_marks() {
        let t = terrain();
        let pic = picture(&t);
        let img = replay_map(&pic);
        assert!(img.width() > 400 && img.height() > 300);
        let count = |c: Color| img.pixels().filter(|p| **p == c).count();
        assert!(count(VIOLATION) > 5, "a violation mark");
        // The evader's path at its end is full colour, at its start pale.
        assert!(count(faded(palette::EVADER, 1.0)) > 5);
        assert!(count(faded(palette::EVADER, 1.0 / 40.0)) > 5);
    }

    #[test]
    fn distance_chart_needs_both_roles() {
        let t = terrain();
        let pic = picture(&t);
        let img = distance_chart(&pic).unwrap();
        assert_eq!((img.width(), img.height()), (900, 480));
        assert!(img.pixels().filter(|p| **p == rgb(40, 90, 200)).count() > 300);
        let single = ReplayPicture {
            tracks: pic.tracks[..1].to_vec(),
            ..pic.clone()
        };
        assert!(distance_chart(&single).is_none());
    }

    #[test]
    fn frames_show_metazone_and_gif_decodes() {
        let t = terrain();
        let pic = picture(&t);
        let opts = AnimOptions {
            every: 5,
            ..AnimOptions::default()
        };
        assert_eq!(opts.frame_ticks(40), vec![0, 5, 10, 15, 20, 25, 30, 35, 40]);
        assert_eq!(AnimOptions::default().frame_ticks(3), vec![0, 1, 2, 3]);
        let anim = Animator::new(&pic, &opts);
        let f0 = anim.frame(0).into_image();
        let f20 = anim.frame(20).into_image();
        assert_ne!(f0, f20);
        // The metazone outline: a row of the pursuer's colour 15 cells wide.
        let red = f20.pixels().filter(|p| **p == palette::PURSUER).count();
        assert!(red > 4 * 15 * anim.frame.px as usize, "{red}");
        let bytes = game_gif(&pic, &opts).unwrap();
        let dec = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(&bytes)).unwrap();
        use image::AnimationDecoder;
        let frames = dec.into_frames().collect_frames().unwrap();
        assert_eq!(frames.len(), 9);
        let last = frames.last().unwrap().buffer();
        assert_eq!(last.dimensions(), anim.size());
        // The composed last frame equals the drawn one where colours are exact.
        let drawn = anim.frame(40).into_image();
        let mut same = 0;
        let mut exact = 0;
        for (x, y, p) in drawn.enumerate_pixels() {
            if EXACT.contains(p) {
                exact += 1;
                let q = last.get_pixel(x, y).0;
                if q[..3] == p.0 {
                    same += 1;
                }
            }
        }
        assert!(same * 100 >= exact * 99, "{same} of {exact}");
    }
}
