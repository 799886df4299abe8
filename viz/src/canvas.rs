//! A small raster canvas: pixels, lines, rectangles, circles, polygons and
//! bitmap text (font8x8 glyphs, scaled by whole numbers).
//!
//! All coordinates are image pixels, `x` right and `y` down; everything is
//! clipped to the canvas, so callers can draw partly outside it.

use crate::color::{Color, mix};
use image::RgbImage;

/// Width and height in pixels of one glyph at scale 1.
pub const GLYPH: i32 = 8;

/// An RGB image with drawing primitives.
#[derive(Debug, Clone)]
pub struct Canvas {
    img: RgbImage,
}

impl Canvas {
    /// A `width x height` canvas filled with `bg`.
    pub fn new(width: u32, height: u32, bg: Color) -> Canvas {
        Canvas {
            img: RgbImage::from_pixel(width.max(1), height.max(1), bg),
        }
    }

    /// Wraps an existing image.
    pub fn from_image(img: RgbImage) -> Canvas {
        Canvas { img }
    }

    pub fn width(&self) -> i32 {
        self.img.width() as i32
    }

    pub fn height(&self) -> i32 {
        self.img.height() as i32
    }

    pub fn image(&self) -> &RgbImage {
        &self.img
    }

    pub fn into_image(self) -> RgbImage {
        self.img
    }

    /// Whether `(x, y)` is on the canvas.
    pub fn contains(&self, x: i32, y: i32) -> bool {
        x >= 0 && y >= 0 && x < self.width() && y < self.height()
    }

    /// The pixel at `(x, y)`, if on the canvas.
    pub fn get(&self, x: i32, y: i32) -> Option<Color> {
        self.contains(x, y)
            .then(|| *self.img.get_pixel(x as u32, y as u32))
    }

    /// Sets one pixel (clipped).
    #[inline]
    pub fn put(&mut self, x: i32, y: i32, c: Color) {
        if self.contains(x, y) {
            self.img.put_pixel(x as u32, y as u32, c);
        }
    }

    /// Mixes `c` into one pixel with opacity `alpha` in `[0, 1]` (clipped).
    #[inline]
    pub fn blend(&mut self, x: i32, y: i32, c: Color, alpha: f32) {
        if self.contains(x, y) {
            let p = self.img.get_pixel_mut(x as u32, y as u32);
            *p = mix(*p, c, alpha);
        }
    }

    /// Fills the whole canvas.
    pub fn clear(&mut self, c: Color) {
        for p in self.img.pixels_mut() {
            *p = c;
        }
    }

    /// Fills the rectangle with top-left `(x, y)` and size `w x h`.
    pub fn fill_rect(&mut self, x: i32, y: i32, w: i32, h: i32, c: Color) {
        let (x0, x1) = (x.max(0), (x + w).min(self.width()));
        let (y0, y1) = (y.max(0), (y + h).min(self.height()));
        for yy in y0..y1 {
            for xx in x0..x1 {
                self.img.put_pixel(xx as u32, yy as u32, c);
            }
        }
    }

    /// Mixes `c` over a rectangle with opacity `alpha`.
    pub fn blend_rect(&mut self, x: i32, y: i32, w: i32, h: i32, c: Color, alpha: f32) {
        for yy in y.max(0)..(y + h).min(self.height()) {
            for xx in x.max(0)..(x + w).min(self.width()) {
                self.blend(xx, yy, c, alpha);
            }
        }
    }

    /// Outlines a rectangle with lines `t` pixels thick, drawn inside it.
    pub fn stroke_rect(&mut self, x: i32, y: i32, w: i32, h: i32, t: i32, c: Color) {
        let t = t.max(1);
        self.fill_rect(x, y, w, t, c);
        self.fill_rect(x, y + h - t, w, t, c);
        self.fill_rect(x, y, t, h, c);
        self.fill_rect(x + w - t, y, t, h, c);
    }

    /// A one-pixel line from `(x0, y0)` to `(x1, y1)`, both ends included (Bresenham).
    pub fn line(&mut self, x0: i32, y0: i32, x1: i32, y1: i32, c: Color) {
        self.line_with(x0, y0, x1, y1, |cv, x, y| cv.put(x, y, c));
    }

    /// A line `width` pixels thick with round ends.
    pub fn thick_line(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, width: f32, c: Color) {
        let r = (width / 2.0).max(0.5);
        if width <= 1.0 {
            self.line(
                x0.round() as i32,
                y0.round() as i32,
                x1.round() as i32,
                y1.round() as i32,
                c,
            );
            return;
        }
        // Distance-to-segment test over the bounding box.
        let (dx, dy) = (x1 - x0, y1 - y0);
        let len2 = dx * dx + dy * dy;
        let bx0 = (x0.min(x1) - r).floor() as i32;
        let bx1 = (x0.max(x1) + r).ceil() as i32;
        let by0 = (y0.min(y1) - r).floor() as i32;
        let by1 = (y0.max(y1) + r).ceil() as i32;
        for y in by0.max(0)..=by1.min(self.height() - 1) {
            for x in bx0.max(0)..=bx1.min(self.width() - 1) {
                let (px, py) = (x as f32 + 0.5 - x0, y as f32 + 0.5 - y0);
                let t = if len2 > 0.0 {
                    ((px * dx + py * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (ex, ey) = (px - t * dx, py - t * dy);
                if ex * ex + ey * ey <= r * r {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// A dashed one-pixel line: `on` pixels drawn, then `off` skipped, repeating.
    pub fn dashed_line(
        &mut self,
        x0: i32,
        y0: i32,
        x1: i32,
        y1: i32,
        (on, off): (u32, u32),
        c: Color,
    ) {
        let period = (on + off).max(1);
        let mut k = 0u32;
        self.line_with(x0, y0, x1, y1, |cv, x, y| {
            if k % period < on {
                cv.put(x, y, c);
            }
            k += 1;
        });
    }

    fn line_with(
        &mut self,
        x0: i32,
        y0: i32,
        x1: i32,
        y1: i32,
        mut f: impl FnMut(&mut Canvas, i32, i32),
    ) {
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        loop {
            f(self, x, y);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// A filled disc of radius `r` centred on `(cx, cy)` (pixel-centre test).
    pub fn fill_circle(&mut self, cx: f32, cy: f32, r: f32, c: Color) {
        let (x0, x1) = ((cx - r).floor() as i32, (cx + r).ceil() as i32);
        let (y0, y1) = ((cy - r).floor() as i32, (cy + r).ceil() as i32);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// A ring of outer radius `r` and thickness `t`.
    pub fn circle(&mut self, cx: f32, cy: f32, r: f32, t: f32, c: Color) {
        let ri = (r - t).max(0.0);
        let (x0, x1) = ((cx - r).floor() as i32, (cx + r).ceil() as i32);
        let (y0, y1) = ((cy - r).floor() as i32, (cy + r).ceil() as i32);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
                let d2 = dx * dx + dy * dy;
                if d2 <= r * r && d2 >= ri * ri {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// Fills a simple polygon (even-odd rule, pixel centres inside are drawn).
    pub fn fill_polygon(&mut self, pts: &[(f32, f32)], c: Color) {
        if pts.len() < 3 {
            return;
        }
        let ymin = pts.iter().map(|p| p.1).fold(f32::INFINITY, f32::min);
        let ymax = pts.iter().map(|p| p.1).fold(f32::NEG_INFINITY, f32::max);
        let (y0, y1) = (
            (ymin.floor() as i32).max(0),
            (ymax.ceil() as i32).min(self.height() - 1),
        );
        let mut xs: Vec<f32> = Vec::with_capacity(pts.len());
        for y in y0..=y1 {
            let sy = y as f32 + 0.5;
            xs.clear();
            for i in 0..pts.len() {
                let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                if (a.1 <= sy && b.1 > sy) || (b.1 <= sy && a.1 > sy) {
                    xs.push(a.0 + (sy - a.1) / (b.1 - a.1) * (b.0 - a.0));
                }
            }
            xs.sort_by(f32::total_cmp);
            for pair in xs.chunks_exact(2) {
                let xa = (pair[0] - 0.5).ceil() as i32;
                let xb = (pair[1] - 0.5).floor() as i32;
                for x in xa..=xb {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// Draws `text` with its top-left corner at `(x, y)`, each font pixel
    /// `scale x scale` image pixels. Returns the width drawn.
    pub fn text(&mut self, x: i32, y: i32, text: &str, scale: i32, c: Color) -> i32 {
        let s = scale.max(1);
        let mut cx = x;
        for ch in text.chars() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        self.fill_rect(cx + col * s, y + row as i32 * s, s, s, c);
                    }
                }
            }
            cx += GLYPH * s;
        }
        cx - x
    }

    /// Text with a one-pixel (times scale) halo in `halo`, readable on any background.
    pub fn text_halo(
        &mut self,
        x: i32,
        y: i32,
        text: &str,
        scale: i32,
        c: Color,
        halo: Color,
    ) -> i32 {
        let s = scale.max(1);
        for (dx, dy) in [
            (-1, -1),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ] {
            self.text(x + dx * s, y + dy * s, text, s, halo);
        }
        self.text(x, y, text, s, c)
    }

    /// Text centred horizontally on `cx`.
    pub fn text_centered(&mut self, cx: i32, y: i32, text: &str, scale: i32, c: Color) -> i32 {
        let w = text_width(text, scale);
        self.text(cx - w / 2, y, text, scale, c)
    }

    /// Text ending at `right` (right-aligned).
    pub fn text_right(&mut self, right: i32, y: i32, text: &str, scale: i32, c: Color) -> i32 {
        let w = text_width(text, scale);
        self.text(right - w, y, text, scale, c)
    }

    /// Text rotated a quarter turn counter-clockwise (reads bottom to top),
    /// its bounding box's top-left at `(x, y)`. Returns the height drawn.
    pub fn text_vertical(&mut self, x: i32, y: i32, text: &str, scale: i32, c: Color) -> i32 {
        let s = scale.max(1);
        let n = text.chars().count() as i32;
        let total = n * GLYPH * s;
        for (i, ch) in text.chars().enumerate() {
            let g = glyph(ch);
            // Glyph i occupies rows [y + total - (i+1)*8s, y + total - i*8s).
            let base_y = y + total - (i as i32 + 1) * GLYPH * s;
            for (row, bits) in g.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        // (col, row) -> (row, 7 - col) rotated CCW.
                        self.fill_rect(x + row as i32 * s, base_y + (7 - col) * s, s, s, c);
                    }
                }
            }
        }
        total
    }
}

/// Width in pixels of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: i32) -> i32 {
    text.chars().count() as i32 * GLYPH * scale.max(1)
}

/// The 8x8 bitmap of `ch` (bit 0 of each row byte is the leftmost pixel);
/// characters outside Basic Latin and Latin-1 are drawn as `?`.
pub fn glyph(ch: char) -> [u8; 8] {
    let u = ch as u32;
    match u {
        0..=0x7F => font8x8::legacy::BASIC_LEGACY[u as usize],
        0xA0..=0xFF => font8x8::legacy::LATIN_LEGACY[(u - 0xA0) as usize],
        _ => font8x8::legacy::BASIC_LEGACY[b'?' as usize],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::{BLACK, WHITE};

    #[test]
    fn text_draws_inside_its_box() {
        let mut c = Canvas::new(40, 20, WHITE);
        let w = c.text(2, 2, "A1", 2, BLACK);
        assert_eq!(w, 32);
        let mut inside = 0;
        for (x, y, p) in c.image().enumerate_pixels() {
            if *p == BLACK {
                inside += 1;
                assert!((2..34).contains(&(x as i32)) && (2..18).contains(&(y as i32)));
            }
        }
        assert!(inside > 20);
    }

    #[test]
    fn shapes_are_clipped_and_filled() {
        let mut c = Canvas::new(10, 10, WHITE);
        c.fill_rect(-5, -5, 8, 8, BLACK);
        assert_eq!(c.get(2, 2), Some(BLACK));
        assert_eq!(c.get(3, 3), Some(WHITE));
        c.line(0, 9, 9, 9, BLACK);
        assert_eq!(c.get(9, 9), Some(BLACK));
        c.fill_circle(100.0, 100.0, 5.0, BLACK); // off canvas: no panic
        c.fill_polygon(&[(5.0, 0.0), (10.0, 0.0), (10.0, 5.0)], BLACK);
        assert_eq!(c.get(9, 1), Some(BLACK));
        assert_eq!(c.get(5, 4), Some(WHITE));
    }

    #[test]
    fn non_ascii_falls_back() {
        assert_eq!(glyph('\u{2603}'), glyph('?'));
        assert_ne!(glyph('°'), [0; 8]);
    }
}
