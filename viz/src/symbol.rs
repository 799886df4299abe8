//! Point symbols (markers): circles, squares, diamonds, triangles, stars,
//! crosses, with an optional outline so they stand out on any background.

use crate::canvas::Canvas;
use crate::color::Color;

/// The shape of a point symbol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Shape {
    Circle,
    Square,
    Diamond,
    TriangleUp,
    TriangleDown,
    Star,
    /// An upright `+`.
    Plus,
    /// A diagonal `x`.
    Cross,
    /// A ring (hollow circle).
    Ring,
}

/// The outline of `shape` with "radius" `r` around `(cx, cy)`, as a polygon.
fn outline(shape: Shape, cx: f32, cy: f32, r: f32) -> Vec<(f32, f32)> {
    match shape {
        Shape::Square => vec![
            (cx - r, cy - r),
            (cx + r, cy - r),
            (cx + r, cy + r),
            (cx - r, cy + r),
        ],
        Shape::Diamond => {
            let r = r * 1.25;
            vec![(cx, cy - r), (cx + r, cy), (cx, cy + r), (cx - r, cy)]
        }
        Shape::TriangleUp => {
            let r = r * 1.2;
            vec![
                (cx, cy - r),
                (cx + r * 0.95, cy + r * 0.75),
                (cx - r * 0.95, cy + r * 0.75),
            ]
        }
        Shape::TriangleDown => {
            let r = r * 1.2;
            vec![
                (cx, cy + r),
                (cx - r * 0.95, cy - r * 0.75),
                (cx + r * 0.95, cy - r * 0.75),
            ]
        }
        Shape::Star => {
            // Five points; the vertex table keeps the output free of trig calls.
            const OUTER: [(f32, f32); 5] = [
                (0.0, -1.0),
                (0.951_056_5, -0.309_017),
                (0.587_785_3, 0.809_017),
                (-0.587_785_3, 0.809_017),
                (-0.951_056_5, -0.309_017),
            ];
            let r = r * 1.3;
            let ri = r * 0.45;
            let mut v = Vec::with_capacity(10);
            for i in 0..5 {
                let (ox, oy) = OUTER[i];
                v.push((cx + ox * r, cy + oy * r));
                // Inner vertex: direction half-way to the next outer one.
                let (nx, ny) = OUTER[(i + 1) % 5];
                let (mx, my) = (ox + nx, oy + ny);
                let m = (mx * mx + my * my).sqrt();
                v.push((cx + mx / m * ri, cy + my / m * ri));
            }
            v
        }
        Shape::Circle | Shape::Ring | Shape::Plus | Shape::Cross => Vec::new(),
    }
}

fn fill_shape(cv: &mut Canvas, shape: Shape, cx: f32, cy: f32, r: f32, c: Color, grow: f32) {
    match shape {
        Shape::Circle => cv.fill_circle(cx, cy, r + grow, c),
        Shape::Ring => cv.circle(cx, cy, r + grow, (r * 0.45).max(1.5) + 2.0 * grow, c),
        Shape::Plus => {
            let w = (r * 0.6).max(1.5) + 2.0 * grow;
            cv.thick_line(cx - r - grow, cy, cx + r + grow, cy, w, c);
            cv.thick_line(cx, cy - r - grow, cx, cy + r + grow, w, c);
        }
        Shape::Cross => {
            let w = (r * 0.6).max(1.5) + 2.0 * grow;
            let d = r * 0.85 + grow * 0.7;
            cv.thick_line(cx - d, cy - d, cx + d, cy + d, w, c);
            cv.thick_line(cx - d, cy + d, cx + d, cy - d, w, c);
        }
        _ => {
            let pts = outline(shape, cx, cy, r);
            if grow > 0.0 {
                // Grow about the centre: good enough for convex-ish shapes at marker sizes.
                let k = 1.0 + grow / r.max(1.0) * if shape == Shape::Star { 1.6 } else { 1.15 };
                let grown: Vec<_> = pts
                    .iter()
                    .map(|&(x, y)| (cx + (x - cx) * k, cy + (y - cy) * k))
                    .collect();
                cv.fill_polygon(&grown, c);
            } else {
                cv.fill_polygon(&pts, c);
            }
        }
    }
}

/// Draws a symbol of "radius" `r` pixels centred on `(cx, cy)`, filled with
/// `fill`, with an `edge`-coloured outline `edge_px` thick if given.
pub fn draw_symbol(
    cv: &mut Canvas,
    shape: Shape,
    cx: f32,
    cy: f32,
    r: f32,
    fill: Color,
    edge: Option<(Color, f32)>,
) {
    if let Some((ec, t)) = edge {
        fill_shape(cv, shape, cx, cy, r, ec, t);
    }
    fill_shape(cv, shape, cx, cy, r, fill, 0.0);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::{BLACK, WHITE, rgb};

    #[test]
    fn every_shape_marks_its_centre_and_outline() {
        let red = rgb(255, 0, 0);
        for shape in [
            Shape::Circle,
            Shape::Square,
            Shape::Diamond,
            Shape::TriangleUp,
            Shape::TriangleDown,
            Shape::Star,
            Shape::Plus,
            Shape::Cross,
        ] {
            let mut cv = Canvas::new(40, 40, WHITE);
            draw_symbol(&mut cv, shape, 20.0, 20.0, 8.0, red, Some((BLACK, 2.0)));
            assert_eq!(cv.get(20, 20), Some(red), "{shape:?}");
            let blacks = cv.image().pixels().filter(|p| **p == BLACK).count();
            assert!(blacks > 10, "{shape:?} has an outline");
            assert_eq!(cv.get(0, 0), Some(WHITE));
        }
    }
}
