//! PNG height-map reader (`SPEC §2`, imported terrain: "8/16-bit PNG height map").
//!
//! Accepted: 8- or 16-bit samples of
//! - greyscale, the usual height map;
//! - greyscale + alpha, where a fully transparent pixel (alpha 0) is no data;
//! - RGB / RGBA, only if R = G = B in every pixel (image editors often save
//!   grey pictures as RGB); RGBA alpha 0 is no data;
//! - 8-bit palette images whose used entries are grey (R = G = B), with a
//!   `tRNS` alpha of 0 meaning no data.
//!
//! A `tRNS` chunk on a greyscale or RGB image (one fully transparent colour)
//! marks that value as no data. 1-, 2- and 4-bit images are rejected: 16, 4
//! or 2 height levels are not a DEM, and the likely cause is a mis-saved file.
//! Heights are the raw sample values (0..=255 or 0..=65535); the normalisation
//! to `[0, 1]` happens later, like for every other format.

use super::{DemError, MAX_CELLS, MAX_EXPANSION, Raster, SMALL_RAW_BYTES};
use png::{BitDepth, ColorType, Transformations};
use std::io::Cursor;

/// Parses a PNG height map. `name` is the file name used in errors.
pub fn parse_png(bytes: &[u8], name: &str) -> Result<Raster, DemError> {
    let decode = |e: png::DecodingError| DemError::Decode {
        name: name.to_owned(),
        format: "PNG",
        detail: e.to_string(),
    };
    let field = |field: &str, problem: String| DemError::Field {
        name: name.to_owned(),
        field: field.to_owned(),
        problem,
    };

    // The decoder's default limit (64 MiB) bounds its own buffers (a few
    // rows, text chunks); the output buffer is ours and is checked below,
    // before it is allocated.
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    // Identity: we need the file's own bit depth and colour type, not an
    // expanded 8-bit RGBA picture.
    decoder.set_transformations(Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(decode)?;
    let info = reader.info();
    let (width, height) = (info.width, info.height);
    let (color, depth) = (info.color_type, info.bit_depth);
    let cells = u64::from(width) * u64::from(height);
    if width == 0 || height == 0 || cells > MAX_CELLS {
        return Err(field(
            "IHDR width x height",
            format!("{width} x {height}, expected at least 1 x 1 and at most {MAX_CELLS} cells"),
        ));
    }
    let bytes_per_sample = match depth {
        BitDepth::Eight => 1,
        BitDepth::Sixteen => 2,
        other => {
            return Err(field(
                "IHDR bit depth",
                format!(
                    "{}-bit samples are not supported (8- or 16-bit grey)",
                    other as u8
                ),
            ));
        }
    };
    let channels: usize = match color {
        ColorType::Grayscale | ColorType::Indexed => 1,
        ColorType::GrayscaleAlpha => 2,
        ColorType::Rgb => 3,
        ColorType::Rgba => 4,
    };
    let raw = cells * (channels * bytes_per_sample) as u64;
    if raw > SMALL_RAW_BYTES && raw > bytes.len() as u64 * MAX_EXPANSION {
        return Err(field(
            "IHDR width x height",
            format!(
                "{width} x {height} pixels cannot come from a file of {} bytes",
                bytes.len()
            ),
        ));
    }
    let trns = info.trns.as_deref().map(<[u8]>::to_vec);
    let palette = info.palette.as_deref().map(<[u8]>::to_vec);

    let size = reader.output_buffer_size().ok_or_else(|| {
        field(
            "IHDR width x height",
            format!("{width} x {height} is too large to decode"),
        )
    })?;
    let mut buf = vec![0u8; size];
    let out = reader.next_frame(&mut buf).map_err(decode)?;
    let line = out.line_size;
    let (w, h) = (width as usize, height as usize);
    if line < w * channels * bytes_per_sample || buf.len() < line * h {
        return Err(field(
            "image data",
            "decoded rows are shorter than the image width".into(),
        ));
    }

    let sample = |row: &[u8], i: usize| -> u16 {
        if bytes_per_sample == 1 {
            u16::from(row[i])
        } else {
            u16::from_be_bytes([row[2 * i], row[2 * i + 1]])
        }
    };
    // The tRNS colour of a grey or RGB image, in sample units. The decoder
    // hands 8-bit keys over as one byte per channel, 16-bit ones as two.
    let key: Option<[u16; 3]> = trns.as_deref().and_then(|t| {
        let channel = |i: usize| -> Option<u16> {
            if bytes_per_sample == 1 {
                t.get(i).copied().map(u16::from)
            } else {
                Some(u16::from_be_bytes([*t.get(2 * i)?, *t.get(2 * i + 1)?]))
            }
        };
        match color {
            ColorType::Grayscale => channel(0).map(|g| [g, g, g]),
            ColorType::Rgb => Some([channel(0)?, channel(1)?, channel(2)?]),
            _ => None,
        }
    });
    let not_grey = |x: usize, y: usize, rgb: [u16; 3]| {
        field(
            "colour type",
            format!(
                "pixel at column {x}, row {y} (row 0 = north) is RGB {rgb:?}; a height map must be \
                 grey (R = G = B in every pixel)"
            ),
        )
    };

    let mut data = Vec::with_capacity(w * h);
    for (y, row) in buf.chunks_exact(line).take(h).enumerate() {
        for x in 0..w {
            let v = match color {
                ColorType::Grayscale => {
                    let g = sample(row, x);
                    if key.is_some_and(|k| k[0] == g) {
                        f32::NAN
                    } else {
                        f32::from(g)
                    }
                }
                ColorType::GrayscaleAlpha => {
                    let (g, a) = (sample(row, 2 * x), sample(row, 2 * x + 1));
                    if a == 0 { f32::NAN } else { f32::from(g) }
                }
                ColorType::Rgb | ColorType::Rgba => {
                    let rgb = [
                        sample(row, channels * x),
                        sample(row, channels * x + 1),
                        sample(row, channels * x + 2),
                    ];
                    let transparent =
                        color == ColorType::Rgba && sample(row, channels * x + 3) == 0;
                    if transparent || key == Some(rgb) {
                        f32::NAN
                    } else if rgb[0] != rgb[1] || rgb[1] != rgb[2] {
                        return Err(not_grey(x, y, rgb));
                    } else {
                        f32::from(rgb[0])
                    }
                }
                ColorType::Indexed => {
                    let i = usize::from(row[x]);
                    let entry = palette.as_deref().and_then(|p| p.get(3 * i..3 * i + 3));
                    let Some(&[r, g, b]) = entry else {
                        return Err(field(
                            "PLTE",
                            format!(
                                "pixel at column {x}, row {y} uses palette entry {i}, which the palette does not have"
                            ),
                        ));
                    };
                    if trns.as_deref().and_then(|t| t.get(i)) == Some(&0) {
                        f32::NAN
                    } else if r != g || g != b {
                        return Err(not_grey(x, y, [r, g, b].map(u16::from)));
                    } else {
                        f32::from(r)
                    }
                }
            };
            data.push(v);
        }
    }
    Ok(Raster::from_north_first(width, height, data))
}
