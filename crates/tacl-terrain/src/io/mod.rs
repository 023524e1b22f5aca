//! Height-map files: 16-bit grayscale PNG and NumPy `.npy` (f32, f64 or i16),
//! each with a JSON sidecar that gives the grid.
//!
//! * Array layout: columns are x; in `.npy`, row 0 is the smallest y, as in
//!   [`HeightMap`] and MuJoCo's `hfield_data`; in a PNG, the image's top row
//!   is the largest y, as MuJoCo places a height-field PNG (an image viewed
//!   the usual way is the map seen from above, +x right, +y up).
//! * Colour PNGs are read as MuJoCo reads them: the red channel.
//! * Integer files (PNG, i16 `.npy`) hold units: `height_m = offset_m +
//!   vertical_scale_m * value`, the int16 x vertical-scale convention of
//!   legged_gym (0.005 m) and MuJoCo with an explicit offset, since PNG values are
//!   unsigned.
//! * The sidecar of `name.png` or `name.npy` is `name.json`.
//!
//! Every writer goes through a temporary file in the target folder and a rename,
//! so a failed or interrupted write never leaves a half-written file in place of
//! a good one.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

mod npy;
mod png;

pub use npy::{NpyDtype, load_npy, save_npy, write_npy};
pub use png::{load_png, save_png16};

/// Where a TOML error is: the dotted key whose line it is on (the last
/// `[table]` above it and the key before `=`) with line and column, so that an
/// error names the field as a range error does.
pub fn toml_location(text: &str, e: &toml::de::Error) -> String {
    let Some(span) = e.span() else {
        return String::new();
    };
    let at = span.start.min(text.len());
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    let mut table = String::new();
    let mut key = None;
    // The lines up to the end of the one the error is on, whole.
    let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    for l in text[..end].lines() {
        let l = l.trim();
        if let Some(t) = l.strip_prefix('[').and_then(|t| t.split(']').next()) {
            table = t.trim_matches(['[', ' ']).to_string();
            key = None;
        } else if let Some((k, _)) = l.split_once('=')
            && !k.trim().is_empty()
            && !k.contains(['"', '[', '#'])
        {
            key = Some(k.trim().to_string());
        }
    }
    let field = match (table.is_empty(), key) {
        (_, None) => table,
        (true, Some(k)) => k,
        (false, Some(k)) => format!("{table}.{k}"),
    };
    if field.is_empty() {
        format!("line {line}, column {column}")
    } else {
        format!("{field} (line {line}, column {column})")
    }
}

/// Vertical quantum of Extreme Parkour and legged_gym height fields.
pub const DEFAULT_VERTICAL_SCALE_M: f64 = 0.005;

/// The grid description stored beside a height-map file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    /// Grid spacing in metres, in (0, 10].
    pub cell_size_m: f64,
    /// World x of sample (0, 0) in metres (default 0).
    #[serde(default)]
    pub origin_x_m: f64,
    /// World y of sample (0, 0) in metres (default 0).
    #[serde(default)]
    pub origin_y_m: f64,
    /// Metres per integer unit, in (0, 1]; required for PNG and i16 `.npy`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertical_scale_m: Option<f64>,
    /// Height in metres of integer value 0; required for PNG and i16 `.npy`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_m: Option<f64>,
    /// How a `.npy` array is indexed: `yx` (default; `[iy, ix]`, shape
    /// `(ny, nx)`, NumPy's and MuJoCo's order) or `xy` (`[ix, iy]`, shape
    /// `(nx, ny)`: legged_gym's and Isaac Lab's `height_field_raw`), which is
    /// transposed on read.
    #[serde(default, skip_serializing_if = "AxisOrder::is_default")]
    pub axis_order: AxisOrder,
}

/// Index order of a `.npy` height array.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AxisOrder {
    /// `[iy, ix]`: rows are y.
    #[default]
    Yx,
    /// `[ix, iy]`: rows are x.
    Xy,
}

impl AxisOrder {
    fn is_default(&self) -> bool {
        *self == AxisOrder::Yx
    }
}

impl Sidecar {
    fn validate(&self, path: &Path) -> Result<()> {
        let name = path.display().to_string();
        if !(self.cell_size_m.is_finite() && self.cell_size_m > 0.0 && self.cell_size_m <= 10.0) {
            return Err(TerrainError::field(
                &name,
                "cell_size_m",
                format!("{} is outside the range (0, 10] m", self.cell_size_m),
            ));
        }
        for (field, v) in [
            ("origin_x_m", self.origin_x_m),
            ("origin_y_m", self.origin_y_m),
        ] {
            if !(v.is_finite() && v.abs() <= 1e6) {
                return Err(TerrainError::field(
                    &name,
                    field,
                    format!("{v} is outside the range [-1e6, 1e6] m"),
                ));
            }
        }
        if let Some(vs) = self.vertical_scale_m
            && !(vs.is_finite() && vs > 0.0 && vs <= 1.0)
        {
            return Err(TerrainError::field(
                &name,
                "vertical_scale_m",
                format!("{vs} is outside the range (0, 1] m per unit"),
            ));
        }
        if let Some(off) = self.offset_m
            && !(off.is_finite() && off.abs() <= 1e4)
        {
            return Err(TerrainError::field(
                &name,
                "offset_m",
                format!("{off} is outside the range [-1e4, 1e4] m"),
            ));
        }
        Ok(())
    }

    /// `(vertical_scale_m, offset_m)`, both required for integer files.
    fn integer_scale(&self, path: &Path, kind: &str) -> Result<(f64, f64)> {
        let name = path.display().to_string();
        let missing = |field: &str| {
            TerrainError::field(
                &name,
                field,
                format!("missing; required for {kind} height maps"),
            )
        };
        Ok((
            self.vertical_scale_m
                .ok_or_else(|| missing("vertical_scale_m"))?,
            self.offset_m.ok_or_else(|| missing("offset_m"))?,
        ))
    }
}

/// The sidecar path of a height-map file: the same name with `.json`.
pub fn sidecar_path(file: &Path) -> PathBuf {
    file.with_extension("json")
}

/// Reads and validates a sidecar.
pub fn read_sidecar(path: &Path) -> Result<Sidecar> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            TerrainError::format(
                path,
                "sidecar not found (it gives cell_size_m and the grid origin)",
            )
        } else {
            TerrainError::io(path, e)
        }
    })?;
    if !text.trim_start().starts_with('{') {
        return Err(TerrainError::format(
            path,
            "invalid sidecar: expected a JSON object of named fields",
        ));
    }
    let sidecar: Sidecar = serde_json::from_str(&text)
        .map_err(|e| TerrainError::format(path, format!("invalid sidecar: {e}")))?;
    sidecar.validate(path)?;
    Ok(sidecar)
}

/// Writes a file through a temporary file in the same folder and a rename, so
/// `path` holds either its old content or the complete new one.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&mut File>) -> std::io::Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".tacl-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| TerrainError::io(dir, e))?;
    {
        let mut w = BufWriter::new(tmp.as_file_mut());
        write(&mut w)
            .and_then(|_| w.flush())
            .map_err(|e| TerrainError::io(path, e))?;
    }
    tmp.as_file()
        .sync_all()
        .map_err(|e| TerrainError::io(path, e))?;
    // Temporary files are created private; results are ordinary files.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o644))
            .map_err(|e| TerrainError::io(path, e))?;
    }
    tmp.persist(path)
        .map_err(|e| TerrainError::io(path, e.error))?;
    Ok(())
}

/// Writes `bytes` to `path` through [`write_atomic`]: the one atomic write of
/// the workspace (synced before the rename).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

fn write_sidecar(path: &Path, sidecar: &Sidecar) -> Result<()> {
    let text = serde_json::to_string_pretty(sidecar).expect("sidecar serialises");
    write_atomic(path, |w| writeln!(w, "{text}"))
}

fn grid_sidecar(map: &HeightMap) -> Sidecar {
    let [ox, oy] = map.origin_m();
    Sidecar {
        cell_size_m: map.cell_m() as f64,
        origin_x_m: ox as f64,
        origin_y_m: oy as f64,
        vertical_scale_m: None,
        offset_m: None,
        axis_order: AxisOrder::Yx,
    }
}

fn map_from_sidecar(
    path: &Path,
    sidecar: &Sidecar,
    nx: usize,
    ny: usize,
    h: Vec<f32>,
) -> Result<HeightMap> {
    HeightMap::new(
        &path.display().to_string(),
        nx,
        ny,
        sidecar.cell_size_m as f32,
        [sidecar.origin_x_m as f32, sidecar.origin_y_m as f32],
        h,
    )
}

/// Integer units of every height at `vertical_scale_m`, and their minimum.
fn to_units(map: &HeightMap, vertical_scale_m: f64) -> (Vec<i64>, i64) {
    let units: Vec<i64> = map
        .heights_m()
        .iter()
        .map(|&h| (h as f64 / vertical_scale_m).round() as i64)
        .collect();
    let min = units.iter().copied().min().unwrap_or(0);
    (units, min)
}

#[inline]
fn from_units(offset_m: f64, vertical_scale_m: f64, v: f64) -> f32 {
    (offset_m + vertical_scale_m * v) as f32
}

/// Loads a height map from a `.png` or `.npy` file and its sidecar.
pub fn load(path: &Path) -> Result<HeightMap> {
    if !path.is_file() {
        return Err(TerrainError::format(path, "height-map file not found"));
    }
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => load_png(path),
        Some("npy") => load_npy(path),
        other => Err(TerrainError::format(
            path,
            format!(
                "unsupported height-map format `{}`: expected .png (16-bit grayscale) or .npy",
                other.unwrap_or("")
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use npyz::WriterBuilder;

    use super::*;

    fn sample_map() -> HeightMap {
        let (nx, ny) = (37, 23);
        let h = (0..nx * ny)
            .map(|i| ((i as f32 * 0.37).sin() * 0.8 - 0.3) + (i % 7) as f32 * 0.013)
            .collect();
        HeightMap::new("sample", nx, ny, 0.05, [-5.0, 2.5], h).unwrap()
    }

    fn max_abs_diff(a: &HeightMap, b: &HeightMap) -> f32 {
        a.heights_m()
            .iter()
            .zip(b.heights_m())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    }

    #[test]
    fn png16_round_trip_is_exact_up_to_the_quantum() {
        let dir = tempfile::tempdir().unwrap();
        let map = sample_map();
        let p = dir.path().join("m.png");
        save_png16(&map, &p, 0.005).unwrap();
        let back = load(&p).unwrap();
        assert_eq!((back.nx(), back.ny()), (map.nx(), map.ny()));
        assert_eq!(back.origin_m(), map.origin_m());
        assert_eq!(back.cell_m(), map.cell_m());
        let err = max_abs_diff(&map, &back);
        assert!(err <= 0.0025 + 1e-6, "max error {err}");
        // A second round trip of quantised data is exact.
        let p2 = dir.path().join("m2.png");
        save_png16(&back, &p2, 0.005).unwrap();
        let again = load(&p2).unwrap();
        let err2 = max_abs_diff(&back, &again);
        assert!(err2 < 1e-6, "re-quantised error {err2}");
    }

    #[test]
    fn npy_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let map = sample_map();
        let p = dir.path().join("f.npy");
        save_npy(&map, &p, NpyDtype::F32, 0.005).unwrap();
        assert_eq!(load(&p).unwrap(), map);
        let q = dir.path().join("i.npy");
        save_npy(&map, &q, NpyDtype::I16, 0.005).unwrap();
        let back = load(&q).unwrap();
        for (a, b) in map.heights_m().iter().zip(back.heights_m()) {
            assert!((a - b).abs() <= 0.0025 + 1e-6);
        }
    }

    #[test]
    fn xy_ordered_npy_is_transposed_on_read() {
        let dir = tempfile::tempdir().unwrap();
        let map = sample_map();
        // The same heights indexed [ix, iy], as legged_gym's height_field_raw.
        let (nx, ny) = (map.nx(), map.ny());
        let h = map.heights_m();
        let xy: Vec<f32> = (0..nx * ny).map(|k| h[(k % ny) * nx + k / ny]).collect();
        let p = dir.path().join("xy.npy");
        write_npy(&p, &[nx as u64, ny as u64], xy).unwrap();
        let sidecar = Sidecar {
            axis_order: AxisOrder::Xy,
            ..grid_sidecar(&map)
        };
        write_sidecar(&sidecar_path(&p), &sidecar).unwrap();
        let back = load(&p).unwrap();
        assert_eq!((back.nx(), back.ny()), (nx, ny));
        assert_eq!(back.heights_m(), map.heights_m());
    }

    #[test]
    fn fortran_order_npy_is_transposed_on_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("fo.npy");
        // 2 x 3 array [[0,1,2],[3,4,5]] stored column-major: 0 3 1 4 2 5.
        let mut bytes = Vec::new();
        {
            let mut w = npyz::WriteOptions::new()
                .default_dtype()
                .shape(&[2, 3])
                .order(npyz::Order::Fortran)
                .writer(&mut bytes)
                .begin_nd()
                .unwrap();
            w.extend([0.0f32, 3.0, 1.0, 4.0, 2.0, 5.0]).unwrap();
            w.finish().unwrap();
        }
        std::fs::write(&p, bytes).unwrap();
        std::fs::write(dir.path().join("fo.json"), r#"{"cell_size_m": 1.0}"#).unwrap();
        let m = load(&p).unwrap();
        assert_eq!(m.heights_m(), &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
    }
}
