//! PNG height maps: 16- or 8-bit grey, or the red channel of a colour image
//! (as MuJoCo reads a height-field PNG); the top image row is the largest y.

use std::io::Write;
use std::path::Path;

use super::{
    AxisOrder, Sidecar, from_units, grid_sidecar, map_from_sidecar, read_sidecar, sidecar_path,
    to_units, write_atomic, write_sidecar,
};
use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

/// Loads a 16-bit or 8-bit PNG (grey, or the red channel of a colour one, as
/// MuJoCo reads it); the top image row is the largest y. Needs
/// `vertical_scale_m` and `offset_m` in the sidecar.
pub fn load_png(path: &Path) -> Result<HeightMap> {
    let sidecar_file = sidecar_path(path);
    let sidecar = read_sidecar(&sidecar_file)?;
    let (vs, off) = sidecar.integer_scale(&sidecar_file, "PNG")?;
    if sidecar.axis_order != AxisOrder::Yx {
        return Err(TerrainError::field(
            sidecar_file.display().to_string(),
            "axis_order",
            "applies to .npy arrays only (a PNG is an image: columns x, the top row +y)",
        ));
    }
    let reader = image::ImageReader::open(path)
        .map_err(|e| TerrainError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| TerrainError::io(path, e))?;
    if reader.format() != Some(image::ImageFormat::Png) {
        return Err(TerrainError::format(path, "not a PNG file"));
    }
    // The header's size, before decoding allocates for it: a PNG starts
    // with its 8-byte signature and the IHDR chunk (length, "IHDR", width,
    // height, big-endian). Anything else is left to the decoder to refuse.
    let (w, h) = ihdr_size(path)?.unwrap_or((0, 0));
    let side = crate::heightmap::MAX_SIDE_CELLS;
    if w as usize > side || h as usize > side {
        return Err(TerrainError::format(
            path,
            format!("the PNG's header says {w} x {h} pixels, larger than {side} per side"),
        ));
    }
    let img = reader
        .decode()
        .map_err(|e| TerrainError::format(path, format!("corrupt PNG: {e}")))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    use image::DynamicImage as D;
    let units: Vec<u16> = match img {
        D::ImageLuma16(b) => b.into_raw(),
        D::ImageLuma8(b) => b.into_raw().into_iter().map(u16::from).collect(),
        D::ImageLumaA16(b) => b.pixels().map(|p| p.0[0]).collect(),
        D::ImageLumaA8(b) => b.pixels().map(|p| u16::from(p.0[0])).collect(),
        D::ImageRgb16(b) => b.pixels().map(|p| p.0[0]).collect(),
        D::ImageRgba16(b) => b.pixels().map(|p| p.0[0]).collect(),
        D::ImageRgb8(b) => b.pixels().map(|p| u16::from(p.0[0])).collect(),
        D::ImageRgba8(b) => b.pixels().map(|p| u16::from(p.0[0])).collect(),
        other => {
            return Err(TerrainError::format(
                path,
                format!(
                    "unsupported PNG colour type {:?}: expected 8- or 16-bit grey or colour",
                    other.color()
                ),
            ));
        }
    };
    // Image row r is grid row h - 1 - r.
    let heights: Vec<f32> = units
        .chunks_exact(w)
        .rev()
        .flatten()
        .map(|&v| from_units(off, vs, v as f64))
        .collect();
    map_from_sidecar(path, &sidecar, w, h, heights)
}

/// Saves a map as a 16-bit grayscale PNG plus its sidecar, quantised to
/// `vertical_scale_m`; the offset is the lowest height, so every value is
/// non-negative. Fails when the height range does not fit 65 535 units.
pub fn save_png16(map: &HeightMap, path: &Path, vertical_scale_m: f64) -> Result<Sidecar> {
    let (units, min) = to_units(map, vertical_scale_m);
    let max = units.iter().copied().max().unwrap_or(0);
    if max - min > u16::MAX as i64 {
        return Err(TerrainError::format(
            path,
            format!(
                "height range {:.3} m does not fit 16 bits at {vertical_scale_m} m per unit",
                (max - min) as f64 * vertical_scale_m
            ),
        ));
    }
    // The top image row is the largest y.
    let raw: Vec<u16> = units
        .chunks_exact(map.nx())
        .rev()
        .flatten()
        .map(|&u| (u - min) as u16)
        .collect();
    let buf = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(
        map.nx() as u32,
        map.ny() as u32,
        raw,
    )
    .expect("buffer matches the grid");
    let mut encoded = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageLuma16(buf)
        .write_to(&mut encoded, image::ImageFormat::Png)
        .map_err(|e| TerrainError::format(path, format!("PNG encoding failed: {e}")))?;
    write_atomic(path, |w| w.write_all(encoded.get_ref()))?;
    let sidecar = Sidecar {
        vertical_scale_m: Some(vertical_scale_m),
        offset_m: Some(min as f64 * vertical_scale_m),
        ..grid_sidecar(map)
    };
    write_sidecar(&sidecar_path(path), &sidecar)?;
    Ok(sidecar)
}

/// Width and height from a PNG's IHDR chunk; `None` when the file is too
/// short or does not start with one.
fn ihdr_size(path: &Path) -> Result<Option<(u32, u32)>> {
    use std::io::Read;
    let mut head = [0u8; 24];
    let mut f = std::fs::File::open(path).map_err(|e| TerrainError::io(path, e))?;
    match f.read_exact(&mut head) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(TerrainError::io(path, e)),
    }
    if &head[12..16] != b"IHDR" {
        return Ok(None);
    }
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    Ok(Some((be(&head[16..20]), be(&head[20..24]))))
}
