//! Legends (colour keys) and axis ticks, shared by every picture.
//!
//! A [`Legend`] is a column of items — headings, swatches, symbols, colour
//! ramp bars and notes — that measures itself and draws into a framed panel.

use crate::canvas::{Canvas, GLYPH, text_width};
use crate::color::{Color, FRAME, INK, INK_SOFT, Ramp, WHITE};
use crate::symbol::{Shape, draw_symbol};

/// How a swatch is painted: a flat colour or a pattern over swatch-local pixel coordinates.
pub enum Swatch {
    Fill(Color),
    Pattern(Box<dyn Fn(i32, i32) -> Color>),
}

impl std::fmt::Debug for Swatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Swatch::Fill(c) => write!(f, "Fill({c:?})"),
            Swatch::Pattern(_) => write!(f, "Pattern(..)"),
        }
    }
}

/// One row of a legend.
#[derive(Debug)]
pub enum Item {
    /// A bold (2x) heading.
    Title(String),
    /// A section heading.
    Heading(String),
    /// A line of small text.
    Note(String),
    /// A rectangle painted with `swatch`, then `label`.
    Swatch { swatch: Swatch, label: String },
    /// A point symbol, then `label`.
    Symbol {
        shape: Shape,
        fill: Color,
        label: String,
    },
    /// Several symbols in a row, each with its label.
    Symbols(Vec<(Shape, Color, String)>),
    /// A horizontal colour bar over `[lo, hi]` with labelled ticks.
    RampBar {
        ramp: Ramp,
        lo: f32,
        hi: f32,
        ticks: Vec<f32>,
        decimals: usize,
    },
    /// Vertical space in pixels.
    Gap(i32),
}

/// A column of legend items.
#[derive(Debug, Default)]
pub struct Legend {
    items: Vec<Item>,
    /// Inner width of the panel (the ramp bar spans it).
    pub width: i32,
}

const PAD: i32 = 8;
const SW_W: i32 = 26;
const SW_H: i32 = 14;
const ROW: i32 = 18;
const BAR_H: i32 = 14;

impl Legend {
    pub fn new(width: i32) -> Legend {
        Legend {
            items: Vec::new(),
            width,
        }
    }

    pub fn push(&mut self, item: Item) -> &mut Legend {
        self.items.push(item);
        self
    }

    pub fn title(&mut self, s: impl Into<String>) -> &mut Legend {
        self.push(Item::Title(s.into()))
    }

    pub fn heading(&mut self, s: impl Into<String>) -> &mut Legend {
        self.push(Item::Heading(s.into()))
    }

    pub fn note(&mut self, s: impl Into<String>) -> &mut Legend {
        self.push(Item::Note(s.into()))
    }

    pub fn swatch(&mut self, swatch: Swatch, label: impl Into<String>) -> &mut Legend {
        self.push(Item::Swatch {
            swatch,
            label: label.into(),
        })
    }

    pub fn symbol(&mut self, shape: Shape, fill: Color, label: impl Into<String>) -> &mut Legend {
        self.push(Item::Symbol {
            shape,
            fill,
            label: label.into(),
        })
    }

    pub fn gap(&mut self, px: i32) -> &mut Legend {
        self.push(Item::Gap(px))
    }

    fn item_height(item: &Item) -> i32 {
        match item {
            Item::Title(_) => 2 * GLYPH + 8,
            Item::Heading(_) => GLYPH + 10,
            Item::Note(_) => GLYPH + 5,
            Item::Swatch { .. } | Item::Symbol { .. } | Item::Symbols(_) => ROW,
            Item::RampBar { .. } => BAR_H + 4 + GLYPH + 6,
            Item::Gap(g) => *g,
        }
    }

    /// Width of the widest row, for sizing panels.
    pub fn content_width(&self) -> i32 {
        let w = self
            .items
            .iter()
            .map(|it| match it {
                Item::Title(s) => text_width(s, 2),
                Item::Heading(s) | Item::Note(s) => text_width(s, 1),
                Item::Swatch { label, .. } | Item::Symbol { label, .. } => {
                    SW_W + 6 + text_width(label, 1)
                }
                Item::Symbols(v) => v.iter().map(|(_, _, l)| 22 + text_width(l, 1) + 12).sum(),
                Item::RampBar { .. } | Item::Gap(_) => 0,
            })
            .max()
            .unwrap_or(0);
        w.max(self.width)
    }

    /// Outer size of the framed panel.
    pub fn size(&self) -> (i32, i32) {
        let h: i32 = self.items.iter().map(Legend::item_height).sum();
        (self.content_width() + 2 * PAD, h + 2 * PAD)
    }

    /// Draws the framed panel with its top-left at `(x, y)`; returns its size.
    pub fn draw(&self, cv: &mut Canvas, x: i32, y: i32) -> (i32, i32) {
        let (w, h) = self.size();
        cv.fill_rect(x, y, w, h, WHITE);
        cv.stroke_rect(x, y, w, h, 1, FRAME);
        self.draw_bare(cv, x, y)
    }

    /// Draws the items only (no background, no frame), as inside [`Legend::draw`].
    pub fn draw_bare(&self, cv: &mut Canvas, x: i32, y: i32) -> (i32, i32) {
        let (w, h) = self.size();
        let inner = self.content_width();
        let (x0, mut yy) = (x + PAD, y + PAD);
        for it in &self.items {
            let ih = Legend::item_height(it);
            match it {
                Item::Title(s) => {
                    cv.text(x0, yy, s, 2, INK);
                }
                Item::Heading(s) => {
                    cv.text(x0, yy + 4, s, 1, INK);
                    cv.fill_rect(x0, yy + 4 + GLYPH + 1, text_width(s, 1), 1, INK);
                }
                Item::Note(s) => {
                    cv.text(x0, yy, s, 1, INK_SOFT);
                }
                Item::Swatch { swatch, label } => {
                    let (sx, sy) = (x0, yy + (ROW - SW_H) / 2);
                    paint_swatch(cv, sx, sy, SW_W, SW_H, swatch);
                    cv.text(x0 + SW_W + 6, yy + (ROW - GLYPH) / 2, label, 1, INK);
                }
                Item::Symbol { shape, fill, label } => {
                    draw_symbol(
                        cv,
                        *shape,
                        (x0 + SW_W / 2) as f32,
                        yy as f32 + ROW as f32 / 2.0,
                        5.5,
                        *fill,
                        Some((INK, 1.5)),
                    );
                    cv.text(x0 + SW_W + 6, yy + (ROW - GLYPH) / 2, label, 1, INK);
                }
                Item::Symbols(v) => {
                    let mut cx = x0;
                    for (shape, fill, label) in v {
                        draw_symbol(
                            cv,
                            *shape,
                            (cx + 8) as f32,
                            yy as f32 + ROW as f32 / 2.0,
                            5.5,
                            *fill,
                            Some((INK, 1.5)),
                        );
                        cx += 22;
                        cx += cv.text(cx, yy + (ROW - GLYPH) / 2, label, 1, INK) + 12;
                    }
                }
                Item::RampBar {
                    ramp,
                    lo,
                    hi,
                    ticks,
                    decimals,
                } => {
                    draw_ramp_bar(cv, x0, yy, inner, BAR_H, ramp, *lo, *hi, ticks, *decimals);
                }
                Item::Gap(_) => {}
            }
            yy += ih;
        }
        (w, h)
    }
}

/// Paints a framed swatch rectangle.
pub fn paint_swatch(cv: &mut Canvas, x: i32, y: i32, w: i32, h: i32, swatch: &Swatch) {
    match swatch {
        Swatch::Fill(c) => cv.fill_rect(x, y, w, h, *c),
        Swatch::Pattern(f) => {
            for j in 0..h {
                for i in 0..w {
                    cv.put(x + i, y + j, f(i, j));
                }
            }
        }
    }
    cv.stroke_rect(x, y, w, h, 1, FRAME);
}

/// A horizontal ramp bar `w x h` at `(x, y)` with ticks and labels below it.
#[allow(clippy::too_many_arguments)]
pub fn draw_ramp_bar(
    cv: &mut Canvas,
    x: i32,
    y: i32,
    w: i32,
    h: i32,
    ramp: &Ramp,
    lo: f32,
    hi: f32,
    ticks: &[f32],
    decimals: usize,
) {
    let span = if hi > lo { hi - lo } else { 1.0 };
    for i in 0..w {
        let t = i as f32 / (w - 1).max(1) as f32;
        cv.fill_rect(x + i, y, 1, h, ramp.at(t));
    }
    cv.stroke_rect(x, y, w, h, 1, FRAME);
    for &v in ticks {
        let tx = x + (((v - lo) / span) * (w - 1) as f32).round() as i32;
        cv.fill_rect(tx, y + h - 4, 1, 8, INK);
        let s = format!("{v:.decimals$}");
        let tw = text_width(&s, 1);
        let lx = (tx - tw / 2).clamp(x - 4, x + w + 4 - tw);
        cv.text(lx, y + h + 5, &s, 1, INK);
    }
}

/// Tick values for an axis over `[0, extent)`: multiples of a step of the
/// form 1, 2 or 5 x 10^n giving at most `max_ticks` ticks.
pub fn nice_ticks(extent: u32, max_ticks: u32) -> Vec<u32> {
    if extent == 0 {
        return Vec::new();
    }
    let max_ticks = max_ticks.max(2);
    let mut step;
    let mut mags = [1u32, 2, 5].into_iter().cycle();
    let mut base = 1u32;
    loop {
        let m = mags.next().unwrap_or(1);
        step = base.saturating_mul(m);
        if extent.div_ceil(step) <= max_ticks || step >= extent {
            break;
        }
        if m == 5 {
            base = base.saturating_mul(10);
        }
    }
    (0..extent).step_by(step.max(1) as usize).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ticks_pick_round_steps() {
        assert_eq!(nice_ticks(300, 7), vec![0, 50, 100, 150, 200, 250]);
        assert_eq!(nice_ticks(10, 11), (0..10).collect::<Vec<_>>());
        assert_eq!(nice_ticks(3000, 8), vec![0, 500, 1000, 1500, 2000, 2500]);
        assert_eq!(nice_ticks(1, 5), vec![0]);
        assert!(nice_ticks(0, 5).is_empty());
    }

    #[test]
    fn legend_measures_and_draws() {
        let mut l = Legend::new(150);
        l.title("Legend")
            .heading("Regions")
            .swatch(Swatch::Fill(INK), "go")
            .symbol(Shape::Star, WHITE, "goal");
        l.push(Item::RampBar {
            ramp: Ramp::terrain(),
            lo: 0.0,
            hi: 1.0,
            ticks: vec![0.0, 0.5, 1.0],
            decimals: 1,
        });
        let (w, h) = l.size();
        let mut cv = Canvas::new(w as u32 + 4, h as u32 + 4, INK);
        assert_eq!(l.draw(&mut cv, 2, 2), (w, h));
        assert_eq!(cv.get(3, 3), Some(WHITE));
    }
}
