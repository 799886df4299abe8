//! Writers for the DEM test inputs: every test makes its own files (no
//! committed binaries). Shared by the `dem*` integration tests and the `dem`
//! benchmark. All writers take rows **north first**, as the files store them.
#![allow(dead_code)] // each test binary uses a different subset

use std::fmt::Write as _;
use std::io::Cursor;
use tiff::encoder::{Compression, TiffEncoder, TiffValue, colortype};
use tiff::tags::Tag;

/// An ESRI ASCII grid with `cellsize 30` at the origin; `NaN` is written as
/// the `nodata` value (which must then be given).
pub fn asc_text(width: u32, height: u32, north_first: &[f32], nodata: Option<f32>) -> String {
    assert_eq!(north_first.len(), (width * height) as usize);
    let mut s = format!(
        "ncols        {width}\nnrows        {height}\nxllcorner    500000.0\nyllcorner    4100000.0\n\
         cellsize     30.0\n"
    );
    if let Some(nd) = nodata {
        writeln!(s, "NODATA_value {nd}").unwrap();
    }
    for row in north_first.chunks(width as usize) {
        for (i, v) in row.iter().enumerate() {
            let v = if v.is_nan() {
                nodata.expect("NaN needs a nodata value")
            } else {
                *v
            };
            if i > 0 {
                s.push(' ');
            }
            write!(s, "{v}").unwrap();
        }
        s.push('\n');
    }
    s
}

/// A single-image TIFF of colour type `C`, optionally with a `GDAL_NODATA` tag.
pub fn tiff_bytes<C: colortype::ColorType>(
    width: u32,
    height: u32,
    north_first: &[C::Inner],
    nodata: Option<&str>,
    compression: Compression,
) -> Vec<u8>
where
    [C::Inner]: TiffValue,
{
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf)
            .unwrap()
            .with_compression(compression);
        let mut image = enc.new_image::<C>(width, height).unwrap();
        if let Some(nd) = nodata {
            image.encoder().write_tag(Tag::GdalNodata, nd).unwrap();
        }
        image.write_data(north_first).unwrap();
    }
    buf.into_inner()
}

/// A `f32` GeoTIFF, the commonest float DEM.
pub fn tiff_f32(width: u32, height: u32, north_first: &[f32], nodata: Option<&str>) -> Vec<u8> {
    tiff_bytes::<colortype::Gray32Float>(
        width,
        height,
        north_first,
        nodata,
        Compression::Uncompressed,
    )
}

/// A hand-made little-endian, uncompressed, *tiled* (16 x 16) 16-bit TIFF:
/// the `tiff` encoder only writes strips, and GDAL writes tiles for large
/// rasters (`-co TILED=YES`).
pub fn tiled_tiff_u16(width: u32, height: u32, north_first: &[u16]) -> Vec<u8> {
    const T: u32 = 16;
    let (across, down) = (width.div_ceil(T), height.div_ceil(T));
    let tiles = across * down;
    let tile_bytes = T * T * 2;
    let n_entries: u16 = 11;
    let ifd_at = 8u32;
    let ifd_len = 2 + 12 * u32::from(n_entries) + 4;
    let offsets_at = ifd_at + ifd_len;
    let counts_at = offsets_at + 4 * tiles;
    let data_at = counts_at + 4 * tiles;

    let mut b = Vec::new();
    b.extend_from_slice(b"II*\0");
    b.extend_from_slice(&ifd_at.to_le_bytes());
    b.extend_from_slice(&n_entries.to_le_bytes());
    let mut entry = |tag: u16, typ: u16, count: u32, value: u32| {
        b.extend_from_slice(&tag.to_le_bytes());
        b.extend_from_slice(&typ.to_le_bytes());
        b.extend_from_slice(&count.to_le_bytes());
        b.extend_from_slice(&value.to_le_bytes());
    };
    const SHORT: u16 = 3;
    const LONG: u16 = 4;
    entry(256, LONG, 1, width);
    entry(257, LONG, 1, height);
    entry(258, SHORT, 1, 16);
    entry(259, SHORT, 1, 1);
    entry(262, SHORT, 1, 1);
    entry(277, SHORT, 1, 1);
    entry(322, SHORT, 1, T);
    entry(323, SHORT, 1, T);
    // One tile: the value is the offset / count itself, not a pointer.
    entry(
        324,
        LONG,
        tiles,
        if tiles == 1 { data_at } else { offsets_at },
    );
    entry(
        325,
        LONG,
        tiles,
        if tiles == 1 { tile_bytes } else { counts_at },
    );
    entry(339, SHORT, 1, 1);
    b.extend_from_slice(&0u32.to_le_bytes());
    for t in 0..tiles {
        b.extend_from_slice(&(data_at + t * tile_bytes).to_le_bytes());
    }
    for _ in 0..tiles {
        b.extend_from_slice(&tile_bytes.to_le_bytes());
    }
    assert_eq!(b.len() as u32, data_at);
    for ty in 0..down {
        for tx in 0..across {
            for y in ty * T..(ty + 1) * T {
                for x in tx * T..(tx + 1) * T {
                    let v = if x < width && y < height {
                        north_first[(y * width + x) as usize]
                    } else {
                        0
                    };
                    b.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
    }
    b
}

/// A PNG with raw samples (`u16` values are written big-endian for 16-bit).
pub fn png_bytes(
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    samples: &[u16],
    palette: Option<&[u8]>,
    trns: Option<&[u8]>,
) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(color);
        enc.set_depth(depth);
        if let Some(p) = palette {
            enc.set_palette(p.to_vec());
        }
        if let Some(t) = trns {
            enc.set_trns(t.to_vec());
        }
        let mut w = enc.write_header().unwrap();
        let bytes: Vec<u8> = match depth {
            png::BitDepth::Sixteen => samples.iter().flat_map(|s| s.to_be_bytes()).collect(),
            png::BitDepth::Eight => samples.iter().map(|&s| s as u8).collect(),
            // Sub-byte depths: the caller passes packed bytes.
            _ => samples.iter().map(|&s| s as u8).collect(),
        };
        w.write_image_data(&bytes).unwrap();
    }
    out
}

/// A 16-bit grey PNG height map.
pub fn png_grey16(width: u32, height: u32, north_first: &[u16]) -> Vec<u8> {
    png_bytes(
        width,
        height,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        north_first,
        None,
        None,
    )
}

/// A smooth, deterministic test relief: value of cell (x, row-from-north).
pub fn relief(width: u32, height: u32) -> Vec<f32> {
    (0..width * height)
        .map(|i| {
            let (x, y) = ((i % width) as f32, (i / width) as f32);
            (1000.0 + 300.0 * (x * 0.013).sin() * (y * 0.017).cos() + 0.05 * x - 0.02 * y).round()
        })
        .collect()
}

/// Marks an IFD entry value in [`raw_tiff`] as "the offset of the data".
pub const DATA_OFFSET: u32 = u32::MAX;

/// A hand-made little-endian TIFF: one IFD with the given `(tag, type,
/// count, value)` entries (sorted by tag), then `data`. A value of
/// [`DATA_OFFSET`] is replaced by the data's offset. For files the `tiff`
/// encoder refuses to write: lies, odd tags, planar multi-band images.
pub fn raw_tiff(entries: &[(u16, u16, u32, u32)], data: &[u8]) -> Vec<u8> {
    let ifd_len = 2 + 12 * entries.len() as u32 + 4;
    let data_at = 8 + ifd_len;
    let mut b = Vec::new();
    b.extend_from_slice(b"II*\0");
    b.extend_from_slice(&8u32.to_le_bytes());
    b.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    let mut sorted = entries.to_vec();
    sorted.sort_by_key(|e| e.0);
    for (tag, typ, count, value) in sorted {
        let value = if value == DATA_OFFSET { data_at } else { value };
        b.extend_from_slice(&tag.to_le_bytes());
        b.extend_from_slice(&typ.to_le_bytes());
        b.extend_from_slice(&count.to_le_bytes());
        b.extend_from_slice(&value.to_le_bytes());
    }
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(data);
    b
}

/// A one-strip, uncompressed, single-band raw TIFF of `bits`-bit unsigned samples.
pub fn strip_tiff(
    width: u32,
    height: u32,
    bits: u16,
    extra: &[(u16, u16, u32, u32)],
    data: &[u8],
) -> Vec<u8> {
    const SHORT: u16 = 3;
    const LONG: u16 = 4;
    let mut e = vec![
        (256, LONG, 1, width),
        (257, LONG, 1, height),
        (258, SHORT, 1, u32::from(bits)),
        (259, SHORT, 1, 1),
        (262, SHORT, 1, 1),
        (273, LONG, 1, DATA_OFFSET),
        (279, LONG, 1, data.len() as u32),
    ];
    for x in extra {
        e.retain(|y| y.0 != x.0);
        e.push(*x);
    }
    raw_tiff(&e, data)
}
