//! NumPy `.npy` height maps: f32 or f64 metres, or int16 units scaled by the
//! sidecar; C or Fortran order, indexed `[iy, ix]` or (`axis_order = "xy"`)
//! `[ix, iy]`.

use std::path::Path;

use npyz::WriterBuilder;

use super::{
    AxisOrder, Sidecar, from_units, grid_sidecar, map_from_sidecar, read_sidecar, sidecar_path,
    to_units, write_atomic, write_sidecar,
};
use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

/// Element type of a `.npy` height map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NpyDtype {
    /// Little-endian f32 metres (`<f4`).
    F32,
    /// Little-endian int16 units (`<i2`), scaled by the sidecar.
    I16,
}

/// Loads a 2-D `.npy` array of shape `(ny, nx)`: f32 or f64 metres, or i16
/// units scaled by the sidecar.
pub fn load_npy(path: &Path) -> Result<HeightMap> {
    let sidecar_file = sidecar_path(path);
    let sidecar = read_sidecar(&sidecar_file)?;
    let bytes = std::fs::read(path).map_err(|e| TerrainError::io(path, e))?;
    let npy = npyz::NpyFile::new(&bytes[..])
        .map_err(|e| TerrainError::format(path, format!("corrupt .npy header: {e}")))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 2 {
        return Err(TerrainError::format(
            path,
            format!("array has shape {shape:?}: expected 2 dimensions (ny, nx)"),
        ));
    }
    let (rows, cols) = (shape[0] as usize, shape[1] as usize);
    let fortran = npy.order() == npyz::Order::Fortran;
    let descr = npy.dtype().descr();
    let corrupt = |e: std::io::Error| TerrainError::format(path, format!("corrupt .npy data: {e}"));
    let item = match descr.as_str() {
        "'<f8'" => 8,
        "'<i2'" => 2,
        _ => 4,
    };
    // Header: magic (6), version (2), its length (little-endian, 2 bytes in
    // version 1, else 4), the header.
    let len_bytes = if bytes.get(6) == Some(&1) { 2 } else { 4 };
    let header_len = bytes
        .get(8..8 + len_bytes)
        .map(|b| b.iter().rev().fold(0usize, |a, &x| a * 256 + x as usize))
        .unwrap_or(0);
    let want = 8 + len_bytes + header_len + rows * cols * item;
    if bytes.len() > want {
        return Err(TerrainError::format(
            path,
            format!(
                "{} bytes after the array's data ({rows} x {cols} values): not one array",
                bytes.len() - want
            ),
        ));
    }
    // A sidecar shared with the PNG beside the file (as `tacl map` writes
    // them) carries the PNG's scale; anywhere else the fields would be ignored.
    if descr != "'<i2'"
        && (sidecar.vertical_scale_m.is_some() || sidecar.offset_m.is_some())
        && !path.with_extension("png").is_file()
    {
        return Err(TerrainError::field(
            sidecar_file.display().to_string(),
            "vertical_scale_m / offset_m",
            format!(
                "apply to integer files only; {} holds metres ({descr}) and has no PNG beside \
                 it: remove them",
                path.display()
            ),
        ));
    }
    let mut heights: Vec<f32> = match descr.as_str() {
        "'<f4'" => npy.into_vec::<f32>().map_err(corrupt)?,
        "'<f8'" => npy
            .into_vec::<f64>()
            .map_err(corrupt)?
            .into_iter()
            .map(|v| v as f32)
            .collect(),
        "'<i2'" => {
            let (vs, off) = sidecar.integer_scale(&sidecar_file, "int16 .npy")?;
            npy.into_vec::<i16>()
                .map_err(corrupt)?
                .into_iter()
                .map(|v| from_units(off, vs, v as f64))
                .collect()
        }
        other => {
            return Err(TerrainError::format(
                path,
                format!("unsupported dtype {other}: expected float32, float64 or int16"),
            ));
        }
    };
    if fortran {
        // Column-major on disk: the row-major array of the transposed shape.
        heights = transpose(&heights, cols, rows);
    }
    // Grid rows are y: the array's rows unless it is indexed [ix, iy].
    let (nx, ny) = if sidecar.axis_order == AxisOrder::Xy {
        heights = transpose(&heights, rows, cols);
        (rows, cols)
    } else {
        (cols, rows)
    };
    map_from_sidecar(path, &sidecar, nx, ny, heights)
}

/// The row-major `cols x rows` transpose of the row-major `rows x cols` `v`.
fn transpose(v: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    (0..rows * cols)
        .map(|k| v[(k % rows) * cols + k / rows])
        .collect()
}

/// Writes an n-d `.npy` array of `values` (row-major), atomically.
pub fn write_npy<T: npyz::AutoSerialize>(
    path: &Path,
    shape: &[u64],
    values: impl IntoIterator<Item = T>,
) -> Result<()> {
    write_atomic(path, |w| {
        let mut npy = npyz::WriteOptions::new()
            .default_dtype()
            .shape(shape)
            .writer(w)
            .begin_nd()?;
        npy.extend(values)?;
        npy.finish()
    })
}

/// Saves a map as a `(ny, nx)` `.npy` array plus its sidecar.
pub fn save_npy(
    map: &HeightMap,
    path: &Path,
    dtype: NpyDtype,
    vertical_scale_m: f64,
) -> Result<Sidecar> {
    let shape = [map.ny() as u64, map.nx() as u64];
    let sidecar = match dtype {
        NpyDtype::F32 => {
            write_npy(path, &shape, map.heights_m().iter().copied())?;
            grid_sidecar(map)
        }
        NpyDtype::I16 => {
            let (units, _) = to_units(map, vertical_scale_m);
            if let Some(bad) = units
                .iter()
                .find(|&&u| u < i16::MIN as i64 || u > i16::MAX as i64)
            {
                return Err(TerrainError::format(
                    path,
                    format!(
                        "height {:.3} m does not fit int16 at {vertical_scale_m} m per unit",
                        *bad as f64 * vertical_scale_m
                    ),
                ));
            }
            write_npy(path, &shape, units.iter().map(|&u| u as i16))?;
            Sidecar {
                vertical_scale_m: Some(vertical_scale_m),
                offset_m: Some(0.0),
                ..grid_sidecar(map)
            }
        }
    };
    write_sidecar(&sidecar_path(path), &sidecar)?;
    Ok(sidecar)
}
