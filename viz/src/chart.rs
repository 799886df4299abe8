//! Charts: line charts and histograms with axes, ticks, labels and a key,
//! drawn with the bitmap font. Used for `learn.png` (path length and
//! violations per run), `distance.png` of `peg replay` (distance between
//! pursuer and evader over time, thesis figure 69) and the latency
//! histogram of `peg bench`.
//!
//! A chart is drawn into a rectangle of a [`Canvas`] ([`draw_line_chart`],
//! [`draw_histogram`]), so that several can share a picture; the
//! `*_chart` functions return whole pictures.

use crate::canvas::{Canvas, GLYPH, text_width};
use crate::color::{self, Color, FRAME, INK, INK_SOFT, PAPER, WHITE, rgb};
use crate::symbol::{Shape, draw_symbol};
use image::RgbImage;

/// Gridlines, lighter than any data.
const GRID: Color = rgb(222, 222, 218);
const MARGIN: i32 = 12;

/// The colour of a role on white paper: the map colours, with the evader's
/// yellow darkened so that a thin line reads.
pub fn role_ink(label: &str) -> Color {
    let l = label.to_ascii_lowercase();
    if l.contains("evader") {
        rgb(214, 160, 0)
    } else if l.contains("pursuer") {
        color::palette::PURSUER
    } else if l.contains("rover") {
        color::palette::ROVER
    } else {
        rgb(40, 90, 200)
    }
}

/// Colours for groups that are not roles (turn and overhead per
/// transport...), told apart in order; all readable on white.
const CATEGORY_INKS: [Color; 6] = [
    rgb(40, 90, 200),
    rgb(230, 120, 20),
    rgb(40, 150, 80),
    rgb(130, 70, 170),
    rgb(20, 140, 150),
    rgb(120, 100, 80),
];

/// The colour of group `i` named `label`: its role's ink when it names a
/// role, else the `i`-th category colour.
pub fn group_ink(label: &str, i: usize) -> Color {
    let l = label.to_ascii_lowercase();
    if ["evader", "pursuer", "rover"].iter().any(|r| l.contains(r)) {
        role_ink(label)
    } else {
        CATEGORY_INKS[i % CATEGORY_INKS.len()]
    }
}

/// One line of a line chart.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub color: Color,
    /// Points in data coordinates, in x order.
    pub points: Vec<(f64, f64)>,
    /// Draw a symbol on every point (for few points, e.g. runs).
    pub markers: bool,
}

/// A horizontal reference line (e.g. the capture radius).
#[derive(Debug, Clone)]
pub struct RefLine {
    pub y: f64,
    pub label: String,
    pub color: Color,
}

/// A line chart.
#[derive(Debug, Clone, Default)]
pub struct LineChart {
    pub title: String,
    /// A line of small text under the title (may be empty).
    pub subtitle: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub ref_lines: Vec<RefLine>,
    /// Ticks on whole numbers only (runs, ticks).
    pub integer_x: bool,
}

/// A histogram: counts of `values` in equal bins.
#[derive(Debug, Clone, Default)]
pub struct Histogram {
    pub title: String,
    /// A line of small text under the title (may be empty).
    pub subtitle: String,
    pub x_label: String,
    /// One group of values per label, drawn over each other, translucent.
    pub groups: Vec<(String, Color, Vec<f64>)>,
    /// How many bins across the range.
    pub bins: usize,
    /// The range's upper end: values above it go into the last bin, whose
    /// label says so. `None`: the largest value.
    pub clip_at: Option<f64>,
}

/// Axis ticks for `[lo, hi]`: about `max` steps of 1, 2 or 5 × 10ⁿ (whole
/// numbers when `integer`). Returns (ticks, step).
pub fn ticks(lo: f64, hi: f64, max: usize, integer: bool) -> (Vec<f64>, f64) {
    let span = (hi - lo).abs().max(1e-12);
    let raw = span / max.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let mut step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    if integer {
        step = step.max(1.0).round();
    }
    let first = (lo / step).ceil() * step;
    let mut out = Vec::new();
    let mut t = first;
    while t <= hi + step * 1e-9 {
        out.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    (out, step)
}

/// A tick label with as many decimals as the step needs.
fn tick_label(v: f64, step: f64) -> String {
    let dec = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.dec$}")
}

/// The plot area of a chart in a box, and the data range it shows.
struct Axes {
    x0: i32,
    y0: i32,
    w: i32,
    h: i32,
    xlo: f64,
    xhi: f64,
    ylo: f64,
    yhi: f64,
}

impl Axes {
    fn px(&self, x: f64, y: f64) -> (f32, f32) {
        let fx = (x - self.xlo) / (self.xhi - self.xlo).max(1e-12);
        let fy = (y - self.ylo) / (self.yhi - self.ylo).max(1e-12);
        (
            self.x0 as f32 + (fx * self.w as f64) as f32,
            self.y0 as f32 + self.h as f32 - (fy * self.h as f64) as f32,
        )
    }
}

/// Title, frame, gridlines, tick labels and axis titles in the box
/// `(x, y, w, h)`; returns the plot area. `key` is drawn as a row under the title.
#[allow(clippy::too_many_arguments)]
fn frame(
    cv: &mut Canvas,
    (x, y, w, h): (i32, i32, i32, i32),
    (title, subtitle): (&str, &str),
    x_label: &str,
    y_label: &str,
    (xlo, xhi, ylo, yhi): (f64, f64, f64, f64),
    integer_x: bool,
    key: &[(String, Color, bool)],
) -> Axes {
    cv.text(x, y, title, 2, INK);
    let mut ky = y + 2 * GLYPH + 6;
    if !subtitle.is_empty() {
        cv.text(x, ky, subtitle, 1, INK_SOFT);
        ky += GLYPH + 6;
    }
    let mut kx = x;
    for (label, c, dashed) in key {
        let lw = 22 + text_width(label, 1) + 16;
        if kx + lw > x + w {
            kx = x;
            ky += GLYPH + 6;
        }
        if *dashed {
            for dx in [0, 7, 14] {
                cv.fill_rect(kx + dx, ky + GLYPH / 2 - 1, 5, 2, *c);
            }
        } else {
            cv.fill_rect(kx, ky + GLYPH / 2 - 1, 18, 3, *c);
        }
        cv.text(kx + 22, ky, label, 1, INK);
        kx += lw;
    }
    let top = ky + GLYPH + 12;
    let (yt, ystep) = ticks(ylo, yhi, ((h - (top - y)) / 40).max(2) as usize, false);
    let ylab_w = yt
        .iter()
        .map(|v| text_width(&tick_label(*v, ystep), 1))
        .max()
        .unwrap_or(0);
    let left = x + GLYPH + 8 + ylab_w + 6;
    let bottom = y + h - (GLYPH + 6 + GLYPH + 8);
    let ax = Axes {
        x0: left,
        y0: top,
        w: (x + w - left - 4).max(10),
        h: (bottom - top).max(10),
        xlo,
        xhi,
        ylo,
        yhi,
    };
    cv.fill_rect(ax.x0, ax.y0, ax.w, ax.h, WHITE);
    let (xt, xstep) = ticks(xlo, xhi, (ax.w / 70).max(2) as usize, integer_x);
    for &v in &yt {
        let (_, py) = ax.px(xlo, v);
        let py = py.round() as i32;
        cv.fill_rect(ax.x0, py, ax.w, 1, GRID);
        cv.fill_rect(ax.x0 - 5, py, 5, 1, INK);
        cv.text_right(ax.x0 - 8, py - GLYPH / 2, &tick_label(v, ystep), 1, INK);
    }
    for &v in &xt {
        let (px, _) = ax.px(v, ylo);
        let px = px.round() as i32;
        cv.fill_rect(px, ax.y0, 1, ax.h, GRID);
        cv.fill_rect(px, ax.y0 + ax.h, 1, 5, INK);
        cv.text_centered(px, ax.y0 + ax.h + 8, &tick_label(v, xstep), 1, INK);
    }
    cv.stroke_rect(ax.x0 - 1, ax.y0 - 1, ax.w + 2, ax.h + 2, 1, FRAME);
    cv.text_centered(ax.x0 + ax.w / 2, y + h - GLYPH - 2, x_label, 1, INK_SOFT);
    let lw = text_width(y_label, 1);
    cv.text_vertical(x, ax.y0 + ax.h / 2 - lw / 2, y_label, 1, INK_SOFT);
    ax
}

/// Draws `chart` into the box `(x, y, w, h)` of `cv`.
pub fn draw_line_chart(cv: &mut Canvas, rect: (i32, i32, i32, i32), chart: &LineChart) {
    let pts = chart.series.iter().flat_map(|s| s.points.iter());
    let (mut xlo, mut xhi, mut ylo, mut yhi) = (f64::MAX, f64::MIN, 0.0f64, f64::MIN);
    for &(x, y) in pts {
        if x.is_finite() && y.is_finite() {
            xlo = xlo.min(x);
            xhi = xhi.max(x);
            ylo = ylo.min(y);
            yhi = yhi.max(y);
        }
    }
    for r in &chart.ref_lines {
        yhi = yhi.max(r.y);
    }
    if xlo > xhi {
        (xlo, xhi) = (0.0, 1.0);
    }
    if xhi - xlo < 1e-9 {
        (xlo, xhi) = (xlo - 1.0, xhi + 1.0);
    }
    if chart.series.iter().any(|s| s.markers) {
        // Room for the symbols at both ends.
        let pad = (xhi - xlo) * 0.02;
        (xlo, xhi) = (xlo - pad, xhi + pad);
    }
    if yhi <= ylo {
        yhi = ylo + 1.0;
    }
    // Head room, then round up to a tick.
    let (_, step) = ticks(ylo, yhi * 1.05, 6, false);
    yhi = ((yhi * 1.05) / step).ceil() * step;
    let key: Vec<(String, Color, bool)> = chart
        .series
        .iter()
        .map(|s| (s.label.clone(), s.color, false))
        .chain(
            chart
                .ref_lines
                .iter()
                .map(|r| (r.label.clone(), r.color, true)),
        )
        .collect();
    let ax = frame(
        cv,
        rect,
        (&chart.title, &chart.subtitle),
        &chart.x_label,
        &chart.y_label,
        (xlo, xhi, ylo, yhi),
        chart.integer_x,
        &key,
    );
    for r in &chart.ref_lines {
        let (_, py) = ax.px(xlo, r.y);
        cv.dashed_line(
            ax.x0,
            py.round() as i32,
            ax.x0 + ax.w - 1,
            py.round() as i32,
            (6, 4),
            r.color,
        );
    }
    for s in &chart.series {
        let pts: Vec<(f32, f32)> = s
            .points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|&(x, y)| ax.px(x, y))
            .collect();
        for w in pts.windows(2) {
            cv.thick_line(w[0].0, w[0].1, w[1].0, w[1].1, 2.0, s.color);
        }
        if s.markers || pts.len() == 1 {
            for &(px, py) in &pts {
                draw_symbol(cv, Shape::Circle, px, py, 3.5, s.color, Some((INK, 1.0)));
            }
        }
    }
}

/// Draws `h` into the box `(x, y, w, h)` of `cv`.
pub fn draw_histogram(cv: &mut Canvas, rect: (i32, i32, i32, i32), hist: &Histogram) {
    let all = hist.groups.iter().flat_map(|g| g.2.iter().copied());
    let max = all.filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    let hi = hist.clip_at.unwrap_or(max).max(1e-9);
    let bins = hist.bins.max(1);
    let width = hi / bins as f64;
    let mut counts: Vec<Vec<u64>> = Vec::new();
    let mut clipped = false;
    for (_, _, vals) in &hist.groups {
        let mut c = vec![0u64; bins];
        for &v in vals.iter().filter(|v| v.is_finite()) {
            if v > hi {
                clipped = true;
            }
            let b = ((v.max(0.0) / width) as usize).min(bins - 1);
            c[b] += 1;
        }
        counts.push(c);
    }
    let top = counts.iter().flatten().copied().max().unwrap_or(0).max(1) as f64;
    let (_, step) = ticks(0.0, top * 1.05, 6, true);
    let yhi = ((top * 1.05) / step).ceil() * step;
    let key: Vec<(String, Color, bool)> = hist
        .groups
        .iter()
        .map(|(l, c, v)| (format!("{l} ({} values)", v.len()), *c, false))
        .collect();
    let x_label = if clipped {
        format!(
            "{} (last bin: all above {})",
            hist.x_label,
            tick_label(hi, width)
        )
    } else {
        hist.x_label.clone()
    };
    let ax = frame(
        cv,
        rect,
        (&hist.title, &hist.subtitle),
        &x_label,
        "count",
        (0.0, hi, 0.0, yhi),
        false,
        &key,
    );
    let alpha = if hist.groups.len() > 1 { 0.55 } else { 0.85 };
    for (g, (_, c, _)) in hist.groups.iter().enumerate() {
        for (b, &n) in counts[g].iter().enumerate() {
            if n == 0 {
                continue;
            }
            let (x0, y0) = ax.px(b as f64 * width, n as f64);
            let (x1, y1) = ax.px((b + 1) as f64 * width, 0.0);
            let (x0, x1) = (x0.round() as i32, x1.round() as i32);
            let (y0, y1) = (y0.round() as i32, y1.round() as i32);
            cv.blend_rect(x0, y0, (x1 - x0).max(1), y1 - y0, *c, alpha);
            cv.stroke_rect(x0, y0, (x1 - x0).max(1), y1 - y0, 1, color::scale(*c, 0.6));
        }
    }
}

/// A line chart as a picture of `w x h` pixels.
pub fn line_chart(chart: &LineChart, w: u32, h: u32) -> RgbImage {
    let mut cv = Canvas::new(w, h, PAPER);
    draw_line_chart(
        &mut cv,
        (MARGIN, MARGIN, w as i32 - 2 * MARGIN, h as i32 - 2 * MARGIN),
        chart,
    );
    cv.into_image()
}

/// A histogram as a picture of `w x h` pixels.
pub fn histogram_chart(hist: &Histogram, w: u32, h: u32) -> RgbImage {
    let mut cv = Canvas::new(w, h, PAPER);
    draw_histogram(
        &mut cv,
        (MARGIN, MARGIN, w as i32 - 2 * MARGIN, h as i32 - 2 * MARGIN),
        hist,
    );
    cv.into_image()
}

/// One agent's numbers in one run of `peg learn`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPoint {
    pub run: u32,
    pub role: String,
    pub path_length: f64,
    pub violations: f64,
}

/// `learn.png`: path length (top) and violations (bottom) per run, one
/// line per agent (thesis tables 23-25 as a picture).
pub fn learn_chart(title: &str, points: &[RunPoint]) -> RgbImage {
    let (w, h) = (900u32, 760u32);
    let mut roles: Vec<&str> = Vec::new();
    for p in points {
        if !roles.contains(&p.role.as_str()) {
            roles.push(&p.role);
        }
    }
    let series = |f: &dyn Fn(&RunPoint) -> f64| -> Vec<Series> {
        roles
            .iter()
            .map(|r| Series {
                label: r.to_string(),
                color: role_ink(r),
                points: points
                    .iter()
                    .filter(|p| p.role == *r)
                    .map(|p| (f64::from(p.run), f(p)))
                    .collect(),
                markers: true,
            })
            .collect()
    };
    let mut cv = Canvas::new(w, h, PAPER);
    cv.text(MARGIN, MARGIN, title, 2, INK);
    let half = (h as i32 - 2 * MARGIN - 2 * GLYPH - 10) / 2;
    let y1 = MARGIN + 2 * GLYPH + 24;
    draw_line_chart(
        &mut cv,
        (MARGIN, y1, w as i32 - 2 * MARGIN, half - 8),
        &LineChart {
            title: "Path length per run (moves)".into(),
            subtitle: String::new(),
            x_label: "run".into(),
            y_label: "moves".into(),
            series: series(&|p| p.path_length),
            ref_lines: Vec::new(),
            integer_x: true,
        },
    );
    draw_line_chart(
        &mut cv,
        (MARGIN, y1 + half + 8, w as i32 - 2 * MARGIN, half - 8),
        &LineChart {
            title: "Violations per run".into(),
            subtitle: String::new(),
            x_label: "run".into(),
            y_label: "violations".into(),
            series: series(&|p| p.violations),
            ref_lines: Vec::new(),
            integer_x: true,
        },
    );
    cv.into_image()
}

/// The latency histogram of `peg bench`: decision times in microseconds
/// per agent (or per layout), overlaid; the range ends at the largest
/// group's 99.5th percentile so that one slow outlier does not squash the rest.
pub fn latency_histogram(
    title: &str,
    subtitle: &str,
    x_label: &str,
    groups: &[(&str, &[f64])],
) -> RgbImage {
    let mut clip = 0.0f64;
    for (_, v) in groups {
        let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        s.sort_by(f64::total_cmp);
        if let Some(&q) = s.get(((s.len() as f64 * 0.995) as usize).min(s.len().saturating_sub(1)))
        {
            clip = clip.max(q);
        }
    }
    let hist = Histogram {
        title: title.to_string(),
        subtitle: subtitle.to_string(),
        x_label: x_label.into(),
        groups: groups
            .iter()
            .enumerate()
            .map(|(i, (l, v))| (l.to_string(), group_ink(l, i), v.to_vec()))
            .collect(),
        bins: 40,
        clip_at: (clip > 0.0).then_some(clip),
    };
    histogram_chart(&hist, 900, 520)
}

/// One row of an interval chart: a mean (or rate) and its confidence
/// interval; `lo`/`hi` not finite when there is none.
#[derive(Debug, Clone, PartialEq)]
pub struct IntervalRow {
    pub label: String,
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
}

/// A panel of an interval chart: one quantity, one row per group.
#[derive(Debug, Clone, Default)]
pub struct IntervalPanel {
    pub title: String,
    pub rows: Vec<IntervalRow>,
    /// The axis range's ends (e.g. `(0, 1)` for rates); from the data when `None`.
    pub range: Option<(f64, f64)>,
}

/// Height of one row of an interval panel, in pixels.
const ROW_H: i32 = 18;

/// Pixel height of `panel` drawn by [`draw_interval_panel`].
pub fn interval_panel_height(panel: &IntervalPanel) -> i32 {
    2 * GLYPH + 10 + ROW_H * panel.rows.len().max(1) as i32 + GLYPH + 16
}

/// Draws `panel` into the box `(x, y, w, _)`: the group labels on the left,
/// a dot at each mean and a bar with end caps across its interval
/// (a forest plot), the value axis under the rows.
pub fn draw_interval_panel(
    cv: &mut Canvas,
    (x, y, w, _): (i32, i32, i32, i32),
    panel: &IntervalPanel,
) {
    cv.text(x, y, &panel.title, 1, INK);
    let top = y + GLYPH + 8;
    let label_w = panel
        .rows
        .iter()
        .map(|r| text_width(&r.label, 1))
        .max()
        .unwrap_or(0)
        .min(w / 2);
    let x0 = x + label_w + 10;
    let pw = (x + w - x0 - 12).max(20);
    let (mut lo, mut hi) = panel.range.unwrap_or((f64::MAX, f64::MIN));
    if panel.range.is_none() {
        for r in &panel.rows {
            for v in [r.mean, r.lo, r.hi] {
                if v.is_finite() {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
        }
        if lo > hi {
            (lo, hi) = (0.0, 1.0);
        }
        let pad = ((hi - lo) * 0.05).max(if hi.abs() > 0.0 { hi.abs() * 0.02 } else { 0.5 });
        (lo, hi) = (lo - pad, hi + pad);
    }
    let n = panel.rows.len().max(1) as i32;
    let ph = ROW_H * n;
    let px = |v: f64| x0 as f32 + ((v - lo) / (hi - lo).max(1e-12) * pw as f64) as f32;
    cv.fill_rect(x0, top, pw, ph, WHITE);
    let (xt, step) = ticks(lo, hi, (pw / 70).max(2) as usize, false);
    for &v in &xt {
        let p = px(v).round() as i32;
        cv.fill_rect(p, top, 1, ph, GRID);
        cv.fill_rect(p, top + ph, 1, 5, INK);
        cv.text_centered(p, top + ph + 8, &tick_label(v, step), 1, INK);
    }
    cv.stroke_rect(x0 - 1, top - 1, pw + 2, ph + 2, 1, FRAME);
    let ink = rgb(40, 90, 200);
    for (i, r) in panel.rows.iter().enumerate() {
        let cy = top + ROW_H * i as i32 + ROW_H / 2;
        let mut label = r.label.clone();
        while text_width(&label, 1) > label_w && label.chars().count() > 2 {
            label.pop();
            label.pop();
            label.push('~');
        }
        cv.text_right(x0 - 8, cy - GLYPH / 2, &label, 1, INK);
        if r.lo.is_finite() && r.hi.is_finite() {
            let (a, b) = (px(r.lo), px(r.hi));
            cv.thick_line(a, cy as f32, b, cy as f32, 2.0, ink);
            for e in [a, b] {
                cv.thick_line(e, cy as f32 - 4.0, e, cy as f32 + 4.0, 2.0, ink);
            }
        }
        if r.mean.is_finite() {
            draw_symbol(
                cv,
                Shape::Circle,
                px(r.mean),
                cy as f32,
                3.5,
                ink,
                Some((INK, 1.0)),
            );
        }
    }
}

/// A picture of interval panels, two columns, under a title and a subtitle
/// (`peg sweep --summary`: mean and 95 % interval per group).
pub fn interval_chart(title: &str, subtitle: &str, panels: &[IntervalPanel]) -> RgbImage {
    let w = 1100i32;
    let col_w = (w - 3 * MARGIN) / 2;
    let head = 2 * GLYPH + 10 + GLYPH + 14;
    let rows: Vec<&[IntervalPanel]> = panels.chunks(2).collect();
    let heights: Vec<i32> = rows
        .iter()
        .map(|r| r.iter().map(interval_panel_height).max().unwrap_or(0) + 12)
        .collect();
    let h = MARGIN * 2 + head + heights.iter().sum::<i32>();
    let mut cv = Canvas::new(w as u32, h.max(80) as u32, PAPER);
    cv.text(MARGIN, MARGIN, title, 2, INK);
    cv.text(MARGIN, MARGIN + 2 * GLYPH + 8, subtitle, 1, INK_SOFT);
    let mut y = MARGIN + head;
    for (r, ht) in rows.iter().zip(&heights) {
        for (c, p) in r.iter().enumerate() {
            let x = MARGIN + c as i32 * (col_w + MARGIN);
            draw_interval_panel(&mut cv, (x, y, col_w, *ht), p);
        }
        y += ht;
    }
    cv.into_image()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distinct(img: &RgbImage) -> usize {
        let mut c: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        c.sort_unstable();
        c.dedup();
        c.len()
    }

    #[test]
    fn ticks_are_round() {
        let (t, s) = ticks(0.0, 412.0, 6, true);
        assert_eq!(s, 100.0);
        assert_eq!(t, vec![0.0, 100.0, 200.0, 300.0, 400.0]);
        let (t, s) = ticks(1.0, 5.0, 10, true);
        assert_eq!(s, 1.0);
        assert_eq!(t.len(), 5);
        let (_, s) = ticks(0.0, 0.7, 6, false);
        assert!((s - 0.2).abs() < 1e-12);
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
    }

    #[test]
    fn learn_chart_draws_both_agents() {
        let pts: Vec<RunPoint> = (1..=5)
            .flat_map(|r| {
                [("evader", 0.0), ("pursuer", 100.0)].map(|(role, off)| RunPoint {
                    run: r,
                    role: role.into(),
                    path_length: 300.0 - 10.0 * f64::from(r) + off,
                    violations: f64::from(r % 3) + off / 20.0,
                })
            })
            .collect();
        let img = learn_chart("test", &pts);
        assert_eq!((img.width(), img.height()), (900, 760));
        let ev = role_ink("evader");
        let pu = role_ink("pursuer");
        let n_ev = img.pixels().filter(|p| **p == ev).count();
        let n_pu = img.pixels().filter(|p| **p == pu).count();
        assert!(n_ev > 500 && n_pu > 500, "{n_ev} {n_pu}");
        // Paper, plot, grid, ink, soft ink, frame and the two agents.
        assert!(distinct(&img) >= 8);
    }

    #[test]
    fn histogram_counts_land_in_bars() {
        let v: Vec<f64> = (0..1000).map(|i| f64::from(i % 100) + 0.5).collect();
        let img = latency_histogram(
            "latency",
            "",
            "decision time (us)",
            &[("evader", &v), ("pursuer", &[5.0; 10])],
        );
        assert_eq!((img.width(), img.height()), (900, 520));
        assert!(distinct(&img) > 8);
        // Some bar pixels of the evader's colour (blended over white).
        let bar = color::mix(WHITE, role_ink("evader"), 0.55);
        assert!(img.pixels().filter(|p| **p == bar).count() > 1000);
    }

    #[test]
    fn empty_charts_do_not_panic() {
        let img = line_chart(&LineChart::default(), 400, 300);
        assert_eq!(img.width(), 400);
        let img = latency_histogram("none", "", "us", &[]);
        assert_eq!(img.height(), 520);
    }
    #[test]
    fn interval_chart_draws_every_row() {
        let panel = |title: &str| IntervalPanel {
            title: title.into(),
            rows: vec![
                IntervalRow {
                    label: "low".into(),
                    mean: 0.4,
                    lo: 0.2,
                    hi: 0.6,
                },
                IntervalRow {
                    label: "high".into(),
                    mean: 0.7,
                    lo: f64::NAN,
                    hi: f64::NAN,
                },
            ],
            range: Some((0.0, 1.0)),
        };
        let img = interval_chart("t", "s", &[panel("a"), panel("b"), panel("c")]);
        assert_eq!(img.width(), 1100);
        assert!(img.height() as i32 >= 2 * interval_panel_height(&panel("a")));
        let ink = rgb(40, 90, 200);
        assert!(img.pixels().any(|p| p.0 == [ink.0[0], ink.0[1], ink.0[2]]));
    }

    #[test]
    fn groups_that_are_not_roles_get_distinct_inks() {
        let names = [
            "turn, in process",
            "turn, iceoryx2",
            "overhead, iceoryx2",
            "turn, uds",
            "overhead, uds",
        ];
        let inks: Vec<Color> = names
            .iter()
            .enumerate()
            .map(|(i, n)| group_ink(n, i))
            .collect();
        for a in 0..inks.len() {
            for b in a + 1..inks.len() {
                assert_ne!(inks[a], inks[b], "{} and {}", names[a], names[b]);
            }
        }
        assert_eq!(group_ink("evader", 3), role_ink("evader"));
    }
}
