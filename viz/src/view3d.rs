//! The 3D view (`terrain3d.png`): the height map as a solid block seen from
//! above at an angle (orthographic, default from the south-west like MATLAB's
//! default `view(-37.5, 30)`), with the 2D map's colours draped over it,
//! hill-shaded, heights exaggerated, markers as vertical pins.
//!
//! Hidden surfaces are removed with a z-buffer; the surface mesh is the
//! terrain aggregated to at most [`View3dOptions::max_mesh`] vertices a side,
//! while the draped colours keep the finer texture raster.

use crate::Marker;
use crate::canvas::{Canvas, GLYPH, text_width};
use crate::color::{
    self, Color, FRAME, INK, INK_SOFT, PAPER, Ramp, WHITE, mix, palette, rgb, scale,
};
use crate::legend::{Item, Legend, Swatch, nice_ticks};
use crate::map2d::marker_shape;
use crate::raster::{Light, Raster, obstacle_mix, region_of, region_paint};
use crate::symbol::{Shape, draw_symbol};
use nalgebra::{Matrix2, Vector2, Vector3};
use peg_world::{Region, TerrainView};

/// Options of the 3D view.
#[derive(Debug, Clone)]
pub struct View3dOptions {
    /// Title line; `None` gives "Terrain W x H, 3D view".
    pub title: Option<String>,
    /// Picture size in pixels.
    pub width: u32,
    pub height: u32,
    /// Viewer azimuth in degrees, MATLAB's convention: 0 = from the south,
    /// negative = from the south-west, positive = from the south-east.
    pub azimuth_deg: f32,
    /// Viewer elevation above the horizon in degrees (5..85).
    pub elevation_deg: f32,
    /// Height 1.0 drawn as this fraction of the grid's longer side (vertical exaggeration).
    pub relief: f32,
    /// Cap on the typical (root-mean-square) drawn slope, rise over run; it
    /// lowers the exaggeration of big grids with small features. 0 = no cap.
    pub max_slope: f32,
    /// Most surface-mesh vertices per side (bigger grids are subsampled).
    pub max_mesh: u32,
    /// Most texture texels per side for the draped colours.
    pub max_texture: u32,
    /// Draw the legend strip.
    pub legend: bool,
}

impl Default for View3dOptions {
    fn default() -> Self {
        View3dOptions {
            title: None,
            width: 1200,
            height: 900,
            azimuth_deg: -37.5,
            elevation_deg: 32.0,
            relief: 0.16,
            max_slope: 0.7,
            max_mesh: 400,
            max_texture: 1000,
            legend: true,
        }
    }
}

/// An orthographic camera: world `(x east, y north, z up)` in cell units to
/// screen pixels and a depth (larger = farther), in two steps: the azimuth
/// turns the ground `(x, y)` into (screen right, forward), then the
/// elevation takes (forward, z) to (screen up, depth).
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    /// Rows: screen right and the horizontal viewing direction, over `(x, y)`.
    azimuth: Matrix2<f32>,
    /// Rows: screen up and depth, over (forward, z).
    elevation: Matrix2<f32>,
    scale: f32,
    ox: f32,
    oy: f32,
}

impl Camera {
    fn new(azimuth_deg: f32, elevation_deg: f32) -> Camera {
        let a = azimuth_deg.to_radians();
        let e = elevation_deg.clamp(5.0, 85.0).to_radians();
        let (sa, ca) = a.sin_cos();
        let (se, ce) = (e.sin(), e.cos());
        Camera {
            azimuth: Matrix2::new(ca, sa, -sa, ca),
            elevation: Matrix2::new(se, ce, ce, -se),
            scale: 1.0,
            ox: 0.0,
            oy: 0.0,
        }
    }

    /// The horizontal viewing direction (into the screen), a unit vector.
    #[inline]
    fn forward(&self) -> Vector2<f32> {
        self.azimuth.row(1).transpose()
    }

    /// Unscaled screen up per unit of world `z`: the cosine of the elevation.
    #[inline]
    fn up_per_z(&self) -> f32 {
        self.elevation[(0, 1)]
    }

    /// Unscaled view coordinates (screen right, screen up, depth).
    #[inline]
    fn view(&self, p: Vector3<f32>) -> Vector3<f32> {
        let ground = self.azimuth * p.xy();
        let tilt = self.elevation * Vector2::new(ground.y, p.z);
        Vector3::new(ground.x, tilt.x, tilt.y)
    }

    /// Unscaled screen `(u right, v up)`.
    #[inline]
    fn uv(&self, p: Vector3<f32>) -> Vector2<f32> {
        self.view(p).xy()
    }

    /// Screen pixel `(x, y)` and depth `z` of a world point.
    #[inline]
    pub fn project(&self, p: Vector3<f32>) -> Vector3<f32> {
        let v = self.view(p);
        Vector3::new(self.ox + v.x * self.scale, self.oy - v.y * self.scale, v.z)
    }

    /// Whether a vertical face with outward horizontal normal `n` faces the viewer.
    fn faces_viewer(&self, n: Vector2<f32>) -> bool {
        n.dot(&self.forward()) < 0.0
    }
}

/// A z-buffer over the canvas.
struct ZBuf {
    w: i32,
    h: i32,
    z: Vec<f32>,
}

impl ZBuf {
    fn new(w: i32, h: i32) -> ZBuf {
        ZBuf {
            w,
            h,
            z: vec![f32::INFINITY; (w * h) as usize],
        }
    }

    /// Rasterises a screen triangle; `shade(x, y, b)` gives the colour of a
    /// visible pixel from its barycentric weights `b` (for the three vertices).
    fn triangle(
        &mut self,
        cv: &mut Canvas,
        p: [Vector3<f32>; 3],
        mut shade: impl FnMut(i32, i32, [f32; 3]) -> Color,
    ) {
        let [(x0, y0, z0), (x1, y1, z1), (x2, y2, z2)] = p.map(|v| (v.x, v.y, v.z));
        let area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
        if area.abs() < 1e-9 {
            return;
        }
        let inv = 1.0 / area;
        let bx0 = (x0.min(x1).min(x2).floor() as i32).max(0);
        let bx1 = (x0.max(x1).max(x2).ceil() as i32).min(self.w - 1);
        let by0 = (y0.min(y1).min(y2).floor() as i32).max(0);
        let by1 = (y0.max(y1).max(y2).ceil() as i32).min(self.h - 1);
        for y in by0..=by1 {
            let py = y as f32 + 0.5;
            for x in bx0..=bx1 {
                let px = x as f32 + 0.5;
                let w0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) * inv;
                let w1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) * inv;
                let w2 = 1.0 - w0 - w1;
                if w0 < -1e-5 || w1 < -1e-5 || w2 < -1e-5 {
                    continue;
                }
                let z = w0 * z0 + w1 * z1 + w2 * z2;
                let i = (y * self.w + x) as usize;
                if z < self.z[i] {
                    self.z[i] = z;
                    cv.put(x, y, shade(x, y, [w0, w1, w2]));
                }
            }
        }
    }

    fn depth(&self, x: i32, y: i32) -> f32 {
        if x < 0 || y < 0 || x >= self.w || y >= self.h {
            f32::INFINITY
        } else {
            self.z[(y * self.w + x) as usize]
        }
    }
}

/// The draped surface colours: per texel, tint + region wash + obstacles
/// (patterns are added per pixel), and the hill-shade factor.
struct Drape {
    color: Vec<Color>,
    shade: Vec<f32>,
}

fn drape(raster: &Raster, z_per_texel: f32) -> Drape {
    let ramp = Ramp::terrain();
    // Real geometry, with a little extra so that gentle relief still reads.
    let adaptive = raster.adaptive_z_scale(0.7);
    let z = z_per_texel.max(adaptive * 0.6);
    let light = Light {
        dir: Vector3::new(-0.55, 0.45, 0.704),
        min: 0.45,
        max: 1.25,
        strength: 0.9,
    };
    let shade = raster.hill_shade(z, light);
    let color = (0..raster.height.len())
        .map(|i| {
            let base = ramp.at(raster.height[i]);
            let c = match region_of(raster.region[i]) {
                Region::Go => base,
                Region::SlowGo => mix(
                    base,
                    palette::SLOW_GO_TINT,
                    palette::SLOW_GO_TINT_AMOUNT + 0.1,
                ),
                Region::NoGo => mix(base, palette::NO_GO_TINT, palette::NO_GO_TINT_AMOUNT),
            };
            match obstacle_mix(raster.obst1[i], raster.obst2[i], raster.cells[i]) {
                Some((oc, a)) => mix(c, oc, a),
                None => c,
            }
        })
        .collect();
    Drape { color, shade }
}

/// Renders the whole 3D view.
pub fn render(view: TerrainView<'_>, markers: &[Marker], opts: &View3dOptions) -> Canvas {
    let (gw, gh) = (view.width(), view.height());
    let side = gw.max(gh).max(1) as f32;
    let (cw, ch) = (opts.width.max(320) as i32, opts.height.max(240) as i32);
    let mut cv = Canvas::new(cw as u32, ch as u32, PAPER);
    // Sky-to-paper background.
    for y in 0..ch {
        let t = y as f32 / ch as f32;
        cv.fill_rect(
            0,
            y,
            cw,
            1,
            mix(rgb(214, 226, 240), PAPER, (t * 1.6).min(1.0)),
        );
    }

    let k = gw.max(gh).div_ceil(opts.max_texture.max(16)).max(1);
    let raster = Raster::build(view, k);
    // World z per unit height: `relief` of the side, but no steeper than
    // `max_slope` on a typical (root-mean-square) slope, so that big grids
    // with small features do not turn into a field of spikes.
    let rms = raster.rms_gradient() / k as f32;
    let mut zscale = opts.relief.max(0.0) * side;
    if rms > 0.0 && opts.max_slope > 0.0 {
        zscale = zscale.min(opts.max_slope / rms);
    }
    let base_z = -0.035 * side;
    let dr = drape(&raster, zscale / k as f32);

    // Mesh: vertices at texel centres, every `m`-th texel.
    let m = raster.w.max(raster.h).div_ceil(opts.max_mesh.max(8)).max(1);
    let ticks = |n: u32| -> Vec<u32> {
        let mut v: Vec<u32> = (0..n).step_by(m as usize).collect();
        if *v.last().unwrap_or(&0) != n - 1 {
            v.push(n - 1);
        }
        v
    };
    let (vx, vy) = (ticks(raster.w), ticks(raster.h));
    let world_x = |tx: u32| (tx as f32 + 0.5) * k as f32;
    let world_y = |ty: u32| (ty as f32 + 0.5) * k as f32;
    let hz = |tx: u32, ty: u32| raster.height[raster.index(tx, ty)] * zscale;

    // Fit the block into the scene area.
    let legend_h = if opts.legend {
        legend_strip_height(markers)
    } else {
        0
    };
    let top = 2 * GLYPH + 8 + GLYPH + 20;
    let (sx0, sx1, sy0, sy1) = (
        40.0,
        cw as f32 - 40.0,
        top as f32 + 30.0,
        (ch - legend_h - 56) as f32,
    );
    let mut cam = Camera::new(opts.azimuth_deg, opts.elevation_deg);
    let (mut umin, mut umax, mut vmin, mut vmax) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    let mut grow = |u: f32, v: f32| {
        umin = umin.min(u);
        umax = umax.max(u);
        vmin = vmin.min(v);
        vmax = vmax.max(v);
    };
    let (xe, ye) = (gw as f32, gh as f32);
    for (x, y) in [(0.0, 0.0), (xe, 0.0), (0.0, ye), (xe, ye)] {
        let s = cam.uv(Vector3::new(x, y, base_z));
        grow(s.x, s.y);
    }
    for &ty in &vy {
        for &tx in &vx {
            let z = hz(tx, ty);
            let s = cam.uv(Vector3::new(world_x(tx), world_y(ty), z));
            grow(s.x, s.y);
        }
    }
    let sc = ((sx1 - sx0) / (umax - umin).max(1e-3)).min((sy1 - sy0) / (vmax - vmin).max(1e-3));
    cam.scale = sc;
    cam.ox = (sx0 + sx1) / 2.0 - (umin + umax) / 2.0 * sc;
    cam.oy = (sy0 + sy1) / 2.0 + (vmin + vmax) / 2.0 * sc;

    let mut zb = ZBuf::new(cw, ch);
    let period = (side / 70.0).max(0.8); // hatch period in cells
    // Region outlines about one pixel wide, in texel units.
    let edge_w = (1.1 / (cam.scale * k as f32)).min(0.3);
    let tex = |cv_x: f32, cv_y: f32| -> Color {
        let (fx, fy) = (cv_x / k as f32, cv_y / k as f32);
        let tx = (fx as i64).clamp(0, i64::from(raster.w) - 1) as u32;
        let ty = (fy as i64).clamp(0, i64::from(raster.h) - 1) as u32;
        let i = raster.index(tx, ty);
        let mut c = dr.color[i];
        let (ux, uy) = (fx - tx as f32, fy - ty as f32);
        let here = raster.region[i];
        let differs = |x: u32, y: u32| raster.region[raster.index(x, y)] != here;
        let on_edge = (ux < edge_w && tx > 0 && differs(tx - 1, ty))
            || (ux > 1.0 - edge_w && tx + 1 < raster.w && differs(tx + 1, ty))
            || (uy < edge_w && ty > 0 && differs(tx, ty - 1))
            || (uy > 1.0 - edge_w && ty + 1 < raster.h && differs(tx, ty + 1));
        if on_edge {
            return scale(palette::REGION_EDGE, dr.shade[i].min(1.0));
        }
        if raster.k == 1 && raster.obst1[i] + raster.obst2[i] > 0 {
            // A single obstacle cell: its colour, no region pattern over it.
            return scale(c, dr.shade[i]);
        }
        match region_of(here) {
            Region::Go => {}
            Region::SlowGo => {
                if ((cv_x + cv_y) / period).rem_euclid(1.0) < 0.25 {
                    c = mix(c, palette::SLOW_GO_HATCH, 0.8);
                }
            }
            Region::NoGo => {
                if ((cv_x + cv_y) / period).rem_euclid(1.0) < 0.16
                    || ((cv_x - cv_y) / period).rem_euclid(1.0) < 0.16
                {
                    c = palette::NO_GO_HATCH;
                }
            }
        }
        scale(c, dr.shade[i])
    };

    // Surface.
    let proj: Vec<Vec<Vector3<f32>>> = vy
        .iter()
        .map(|&ty| {
            vx.iter()
                .map(|&tx| cam.project(Vector3::new(world_x(tx), world_y(ty), hz(tx, ty))))
                .collect()
        })
        .collect();
    for j in 0..vy.len().saturating_sub(1) {
        for i in 0..vx.len().saturating_sub(1) {
            let (xa, xb) = (world_x(vx[i]), world_x(vx[i + 1]));
            let (ya, yb) = (world_y(vy[j]), world_y(vy[j + 1]));
            let (p00, p10, p01, p11) = (
                proj[j][i],
                proj[j][i + 1],
                proj[j + 1][i],
                proj[j + 1][i + 1],
            );
            let wpos = [(xa, ya), (xb, ya), (xa, yb), (xb, yb)];
            for tri in [[0usize, 1, 3], [0, 3, 2]] {
                let pts = [p00, p10, p01, p11];
                let p = [pts[tri[0]], pts[tri[1]], pts[tri[2]]];
                let w = [wpos[tri[0]], wpos[tri[1]], wpos[tri[2]]];
                zb.triangle(&mut cv, p, |_, _, b| {
                    let x = b[0] * w[0].0 + b[1] * w[1].0 + b[2] * w[2].0;
                    let y = b[0] * w[0].1 + b[1] * w[1].1 + b[2] * w[2].1;
                    tex(x, y)
                });
            }
        }
    }

    // Walls facing the viewer: earth-coloured cross-sections.
    let earth = rgb(128, 98, 72);
    let walls: [(Vector2<f32>, bool, u32); 4] = [
        (Vector2::new(0.0, -1.0), true, 0),
        (Vector2::new(0.0, 1.0), true, raster.h - 1),
        (Vector2::new(-1.0, 0.0), false, 0),
        (Vector2::new(1.0, 0.0), false, raster.w - 1),
    ];
    for (normal, along_x, fixed) in walls {
        if !cam.faces_viewer(normal) {
            continue;
        }
        let f = if along_x { 0.82 } else { 0.64 };
        let wall_color = scale(earth, f);
        let pts: Vec<Vector3<f32>> = if along_x {
            vx.iter()
                .map(|&tx| Vector3::new(world_x(tx), world_y(fixed), hz(tx, fixed)))
                .collect()
        } else {
            vy.iter()
                .map(|&ty| Vector3::new(world_x(fixed), world_y(ty), hz(fixed, ty)))
                .collect()
        };
        // The same point on the block's base.
        let base = |p: Vector3<f32>| Vector3::new(p.x, p.y, base_z);
        for s in pts.windows(2) {
            let (a, b) = (s[0], s[1]);
            let at = cam.project(a);
            let bt = cam.project(b);
            let ab = cam.project(base(a));
            let bb = cam.project(base(b));
            let zr = (a.z.max(b.z) - base_z).max(1e-3);
            let shade_wall = |b_: [f32; 3], za: f32, zb_: f32, zc: f32| {
                // Faint strata every 0.1 height units.
                let z = b_[0] * za + b_[1] * zb_ + b_[2] * zc;
                let band = (((z - base_z) / zr) * 8.0) as i32 % 2 == 0;
                if band {
                    wall_color
                } else {
                    scale(wall_color, 0.93)
                }
            };
            zb.triangle(&mut cv, [at, bt, bb], |_, _, bc| {
                shade_wall(bc, a.z, b.z, base_z)
            });
            zb.triangle(&mut cv, [at, bb, ab], |_, _, bc| {
                shade_wall(bc, a.z, base_z, base_z)
            });
        }
        // Crisp edges: the top profile and the base line.
        for s in pts.windows(2) {
            let (a, b) = (cam.project(s[0]), cam.project(s[1]));
            cv.line(
                a.x as i32,
                a.y as i32,
                b.x as i32,
                b.y as i32,
                scale(earth, 0.45),
            );
            let (a, b) = (cam.project(base(s[0])), cam.project(base(s[1])));
            cv.line(a.x as i32, a.y as i32, b.x as i32, b.y as i32, FRAME);
        }
    }
    // Vertical corner edges in front.
    for (cx, cy) in [
        (0u32, 0u32),
        (raster.w - 1, 0),
        (0, raster.h - 1),
        (raster.w - 1, raster.h - 1),
    ] {
        let (x, y) = (world_x(cx), world_y(cy));
        let nx = if cx == 0 { -1.0 } else { 1.0 };
        let ny = if cy == 0 { -1.0 } else { 1.0 };
        if cam.faces_viewer(Vector2::new(nx, 0.0)) && cam.faces_viewer(Vector2::new(0.0, ny)) {
            let a = cam.project(Vector3::new(x, y, hz(cx, cy)));
            let b = cam.project(Vector3::new(x, y, base_z));
            cv.line(a.x as i32, a.y as i32, b.x as i32, b.y as i32, FRAME);
        }
    }

    draw_axes_3d(&mut cv, &cam, gw, gh, base_z);
    draw_pins(&mut cv, &zb, &cam, &raster, markers, zscale, side);
    draw_compass(&mut cv, &cam, cw - 70, top + 34);

    let title = opts
        .title
        .clone()
        .unwrap_or_else(|| format!("Terrain {gw} x {gh}, 3D view"));
    cv.text(12, 12, &title, 2, INK);
    let view_from = compass_name(opts.azimuth_deg);
    let sub = format!(
        "seen from the {view_from}, {:.0} deg above the horizon  |  heights exaggerated: 1.0 = {:.0} cells  |  light from the NW",
        opts.elevation_deg.clamp(5.0, 85.0),
        zscale
    );
    cv.text(12, 12 + 2 * GLYPH + 6, &sub, 1, INK_SOFT);
    if opts.legend {
        draw_legend_strip(
            &mut cv,
            view,
            markers,
            12,
            ch - legend_h - 8,
            cw - 24,
            legend_h,
        );
    }
    cv
}

/// "south-west" etc. for a MATLAB azimuth.
fn compass_name(az: f32) -> &'static str {
    // Viewer bearing measured clockwise from north: 180 + (-az).
    let b = (180.0 - az).rem_euclid(360.0);
    const NAMES: [&str; 8] = [
        "north",
        "north-east",
        "east",
        "south-east",
        "south",
        "south-west",
        "west",
        "north-west",
    ];
    NAMES[(((b + 22.5) / 45.0) as usize) % 8]
}

fn draw_axes_3d(cv: &mut Canvas, cam: &Camera, gw: u32, gh: u32, base_z: f32) {
    // The front edges: y = 0 (or y = H) carries the x ticks, x = 0 (or x = W) the y ticks.
    let y_edge = if cam.faces_viewer(Vector2::new(0.0, -1.0)) {
        0.0
    } else {
        gh as f32
    };
    let y_dir = if y_edge == 0.0 { -1.0 } else { 1.0 };
    let x_edge = if cam.faces_viewer(Vector2::new(-1.0, 0.0)) {
        0.0
    } else {
        gw as f32
    };
    let x_dir = if x_edge == 0.0 { -1.0 } else { 1.0 };
    // Screen direction of a world step (dx, dy) on the base plane, unit length.
    let screen_dir = |dx: f32, dy: f32| {
        let a = cam.project(Vector3::new(0.0, 0.0, base_z));
        let b = cam.project(Vector3::new(dx, dy, base_z));
        let u = (b - a).xy();
        u / u.norm().max(1e-6)
    };
    let tick = |cv: &mut Canvas, x: f32, y: f32, d: Vector2<f32>, label: &str| {
        let a = cam.project(Vector3::new(x, y, base_z));
        cv.thick_line(a.x, a.y, a.x + d.x * 7.0, a.y + d.y * 7.0, 1.0, INK);
        let tw = text_width(label, 1) as f32;
        let off = 12.0 + 0.5 * tw * d.x.abs() + 0.5 * GLYPH as f32 * d.y.abs();
        let (cx, cy) = (a.x + d.x * off, a.y + d.y * off);
        cv.text(
            (cx - tw / 2.0).round() as i32,
            (cy - GLYPH as f32 / 2.0).round() as i32,
            label,
            1,
            INK,
        );
    };
    let dx_out = screen_dir(0.0, y_dir);
    for t in nice_ticks(gw, 7) {
        tick(cv, t as f32 + 0.5, y_edge, dx_out, &t.to_string());
    }
    let dy_out = screen_dir(x_dir, 0.0);
    for t in nice_ticks(gh, 7) {
        tick(cv, x_edge, t as f32 + 0.5, dy_out, &t.to_string());
    }
    let title = |cv: &mut Canvas, x: f32, y: f32, d: Vector2<f32>, label: &str| {
        let a = cam.project(Vector3::new(x, y, base_z));
        let (cx, cy) = (a.x + d.x * 58.0, a.y + d.y * 58.0);
        cv.text_centered(cx as i32, cy as i32 - GLYPH / 2, label, 1, INK);
    };
    title(cv, gw as f32 / 2.0, y_edge, dx_out, "x (east)");
    title(cv, x_edge, gh as f32 / 2.0, dy_out, "y (north)");
}

/// Markers as vertical pins: a stem from the surface (dashed where the terrain
/// hides it), the marker symbol on top and a boxed label.
fn draw_pins(
    cv: &mut Canvas,
    zb: &ZBuf,
    cam: &Camera,
    raster: &Raster,
    markers: &[Marker],
    zscale: f32,
    side: f32,
) {
    let pin_px = 46.0;
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    for m in markers {
        let (x, y) = (m.cell.x as f32 + 0.5, m.cell.y as f32 + 0.5);
        let tx = (m.cell.x.max(0) as u32 / raster.k).min(raster.w - 1);
        let ty = (m.cell.y.max(0) as u32 / raster.k).min(raster.h - 1);
        let z = raster.height[raster.index(tx, ty)] * zscale;
        let foot = cam.project(Vector3::new(x, y, z));
        let (bx, by) = (foot.x, foot.y);
        let world_per_px = 1.0 / (cam.scale * cam.up_per_z());
        let steps = pin_px as i32;
        for s in 0..=steps {
            let zz = z + s as f32 * world_per_px;
            let p = cam.project(Vector3::new(x, y, zz));
            let (ix, iy) = (p.x as i32, p.y as i32);
            let visible = p.z <= zb.depth(ix, iy) + side * 0.01;
            if visible || s % 4 < 2 {
                cv.put(ix, iy, INK);
                cv.put(ix + 1, iy, INK);
            }
        }
        cv.fill_circle(bx + 0.5, by, 2.5, INK);
        let (hx, hy) = (bx + 0.5, by - pin_px);
        let color = palette::role(&m.label);
        draw_symbol(
            cv,
            marker_shape(m.kind),
            hx,
            hy,
            7.0,
            color,
            Some((palette::MARKER_EDGE, 2.0)),
        );
        if !m.label.is_empty() {
            let (tw, th) = (text_width(&m.label, 1) + 8, GLYPH + 6);
            let mut lx = hx as i32 + 11;
            let mut ly = hy as i32 - th / 2;
            // Nudge down past earlier labels.
            while placed.iter().any(|&(px, py, pw, ph)| {
                lx < px + pw && px < lx + tw && ly < py + ph && py < ly + th
            }) {
                ly += th + 2;
            }
            lx = lx.min(cv.width() - tw - 2);
            cv.blend_rect(lx, ly, tw, th, WHITE, 0.85);
            cv.stroke_rect(lx, ly, tw, th, 1, INK);
            cv.text(lx + 4, ly + 3, &m.label, 1, INK);
            placed.push((lx, ly, tw, th));
        }
    }
}

/// A small north arrow showing where north points in the view.
fn draw_compass(cv: &mut Canvas, cam: &Camera, cx: i32, cy: i32) {
    let north = cam.uv(Vector3::new(0.0, 1.0, 0.0));
    let n = north.norm().max(1e-6);
    let (dx, dy) = (north.x / n * 22.0, -north.y / n * 22.0);
    let (cx, cy) = (cx as f32, cy as f32);
    cv.fill_circle(cx, cy, 27.0, color::mix(WHITE, PAPER, 0.5));
    cv.circle(cx, cy, 27.0, 1.0, FRAME);
    cv.thick_line(
        cx - dx * 0.7,
        cy - dy * 0.7,
        cx + dx * 0.6,
        cy + dy * 0.6,
        2.0,
        INK,
    );
    let (px, py) = (-dy / 22.0, dx / 22.0);
    let tip = (cx + dx, cy + dy);
    let l = (cx + dx * 0.45 + px * 6.0, cy + dy * 0.45 + py * 6.0);
    let r = (cx + dx * 0.45 - px * 6.0, cy + dy * 0.45 - py * 6.0);
    cv.fill_polygon(&[tip, l, r], palette::PURSUER);
    cv.text_centered(
        (cx - dx * 0.95) as i32 + 1,
        (cy - dy * 0.95) as i32 - GLYPH / 2,
        "S",
        1,
        INK_SOFT,
    );
    cv.text_halo(
        (tip.0 + dx * 0.2) as i32 - 3,
        (tip.1 + dy * 0.2) as i32 - 4,
        "N",
        1,
        INK,
        WHITE,
    );
}

/// Height of the legend strip: its tallest column plus padding.
fn legend_strip_height(markers: &[Marker]) -> i32 {
    legend_parts(None, markers)
        .iter()
        .map(|l| l.size().1)
        .max()
        .unwrap_or(0)
        + 4
}

fn draw_legend_strip(
    cv: &mut Canvas,
    view: TerrainView<'_>,
    markers: &[Marker],
    x: i32,
    y: i32,
    w: i32,
    h: i32,
) {
    cv.fill_rect(x, y, w, h, WHITE);
    cv.stroke_rect(x, y, w, h, 1, FRAME);
    let parts = legend_parts(Some(view), markers);
    let mut cx = x + 4;
    for p in &parts {
        let (pw, _) = p.draw_bare(cv, cx, y + 2);
        cx += pw + 12;
        if cx > x + w {
            break;
        }
    }
}

/// The columns of the legend strip (counts only when a view is given).
fn legend_parts(view: Option<TerrainView<'_>>, markers: &[Marker]) -> Vec<Legend> {
    let census = view.map(|v| v.census()).unwrap_or_default();
    let go = Ramp::terrain().at(0.3);
    let mut a = Legend::new(220);
    a.heading("Height (normalised, 0..1)");
    a.push(Item::RampBar {
        ramp: Ramp::terrain(),
        lo: 0.0,
        hi: 1.0,
        ticks: vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0],
        decimals: 1,
    });
    a.note("draped over the surface,");
    a.note("hill-shaded, light from the NW");
    let mut b = Legend::new(150);
    b.heading("Regions");
    b.swatch(Swatch::Fill(go), "go");
    b.swatch(
        Swatch::Pattern(Box::new(move |x, y| region_paint(go, Region::SlowGo, x, y))),
        "slow-go",
    );
    b.swatch(
        Swatch::Pattern(Box::new(move |x, y| region_paint(go, Region::NoGo, x, y))),
        "no-go",
    );
    let mut c = Legend::new(190);
    c.heading("Obstacles (draped cells)");
    c.swatch(
        Swatch::Fill(palette::OBSTACLE_1),
        format!("type 1 (code 9)  {}", census.type1),
    );
    c.swatch(
        Swatch::Fill(palette::OBSTACLE_2),
        format!("type 2 (code 7)  {}", census.type2),
    );
    let mut parts = vec![a, b, c];
    if !markers.is_empty() {
        let mut d = Legend::new(180);
        d.heading("Agents (pins)");
        d.push(Item::Symbols(vec![
            (Shape::Circle, WHITE, "start".to_string()),
            (Shape::Star, WHITE, "destination".to_string()),
        ]));
        let mut roles: Vec<(Shape, Color, String)> = Vec::new();
        for m in markers {
            let l = m.label.to_ascii_lowercase();
            let name = ["pursuer", "evader", "rover"]
                .into_iter()
                .find(|r| l.contains(r))
                .unwrap_or(&m.label)
                .to_string();
            if !roles.iter().any(|r| r.2 == name) {
                roles.push((Shape::Square, palette::role(&m.label), name));
            }
        }
        for chunk in roles.chunks(3) {
            d.push(Item::Symbols(chunk.to_vec()));
        }
        parts.push(d);
    }
    parts
}
