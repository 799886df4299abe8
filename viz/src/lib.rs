//! # peg-viz
//!
//! Owns the pictures: terrain maps and 3D views (`peg render`), and later
//! game maps, animations and charts. Everything here turns world data into
//! RGB images in memory; writing files is the caller's job.
//!
//! It must not compute anything a game depends on.
//!
//! Building blocks, meant for reuse by every picture:
//! - [`canvas::Canvas`]: pixels, lines, rectangles, circles, polygons, bitmap text;
//! - [`color`]: mixing, [`color::Ramp`] colour ramps, the shared [`color::palette`];
//! - [`symbol`]: point symbols (circle, star, square, ...);
//! - [`legend`]: legend panels and axis ticks;
//! - [`raster`]: terrain aggregated to pixels, hill shade, region patterns;
//! - [`map2d`]: the 2D terrain map and its frame (cell ↔ pixel);
//! - [`view3d`]: the 3D block view;
//! - [`chart`]: line charts and histograms;
//! - [`replay`]: pictures and the animation of a recorded game.
//!
//! Output is deterministic: the same inputs give the same pixels (no randomness,
//! no clocks, no threads).

pub mod canvas;
pub mod chart;
pub mod color;
pub mod demo;
pub mod game;
pub mod legend;
pub mod map2d;
pub mod raster;
pub mod replay;
pub mod snapshot;
pub mod symbol;
pub mod view3d;

pub use game::game_map;
pub use map2d::MapOptions;
pub use snapshot::SnapshotPicture;
pub use view3d::View3dOptions;

use image::RgbImage;
use peg_world::{Cell, TerrainView};

/// A labelled point of interest on a terrain picture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Marker {
    pub cell: Cell,
    pub kind: MarkerKind,
    /// Drawn next to the marker as given (e.g. "evader" or "evader start");
    /// a role word in it (`rover`, `evader`, `pursuer`) picks the colour.
    pub label: String,
}

impl Marker {
    pub fn new(cell: Cell, kind: MarkerKind, label: impl Into<String>) -> Marker {
        Marker {
            cell,
            kind,
            label: label.into(),
        }
    }
}

/// What a marker marks; the symbol follows from it (start: circle, destination: star).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum MarkerKind {
    Start,
    Destination,
}

/// Why a picture could not be produced.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    #[error("could not encode the picture as PNG: {0}")]
    Encode(#[from] image::ImageError),
    #[error("could not encode the animation as GIF: {0}")]
    Gif(String),
}

/// `terrain.png`: the 2D map with default options.
pub fn terrain_map(view: TerrainView<'_>, markers: &[Marker]) -> RgbImage {
    terrain_map_with(view, markers, &MapOptions::default())
}

/// The 2D map with a title line.
pub fn terrain_map_titled(view: TerrainView<'_>, markers: &[Marker], title: &str) -> RgbImage {
    terrain_map_with(
        view,
        markers,
        &MapOptions {
            title: Some(title.to_string()),
            ..MapOptions::default()
        },
    )
}

/// The 2D map with explicit options.
pub fn terrain_map_with(view: TerrainView<'_>, markers: &[Marker], opts: &MapOptions) -> RgbImage {
    map2d::render(view, markers, opts).into_image()
}

/// `terrain3d.png`: the 3D view with default options.
pub fn terrain_3d(view: TerrainView<'_>, markers: &[Marker]) -> RgbImage {
    terrain_3d_with(view, markers, &View3dOptions::default())
}

/// The 3D view with explicit options.
pub fn terrain_3d_with(
    view: TerrainView<'_>,
    markers: &[Marker],
    opts: &View3dOptions,
) -> RgbImage {
    view3d::render(view, markers, opts).into_image()
}

/// PNG bytes of `img` (deterministic: same image, same bytes).
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>, VizError> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Default, FilterType::Adaptive)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )?;
    Ok(out)
}
