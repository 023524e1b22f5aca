//! A height map from an MJCF scene: MuJoCo itself compiles the file, so the
//! terrain means in tacl what it means in MuJoCo: the `<hfield>`'s file
//! (PNG read as MuJoCo reads it: the red channel at 8 bits, top image row
//! at +y), its normalisation to [0, 1], its size (half-extents, elevation)
//! and the position of the geom that uses it.

use std::path::Path;
use std::sync::Arc;

use mujoco_rs::prelude::{MjData, MjModel, MjtGeomBase};
use tacl_terrain::HeightMap;

use crate::error::{Result, SimError};

/// The terrain of the MJCF file at `path`: its one height-field geom,
/// unrotated, on a grid of square cells.
pub fn heightmap_from_mjcf(path: &Path) -> Result<HeightMap> {
    let bad = |reason: String| SimError::File {
        path: path.to_path_buf(),
        reason,
    };
    let model = MjModel::from_xml(path).map_err(|e| bad(format!("does not compile: {e}")))?;
    let hfield_geoms: Vec<usize> = model
        .geom_type()
        .iter()
        .enumerate()
        .filter(|(_, t)| **t == MjtGeomBase::mjGEOM_HFIELD)
        .map(|(g, _)| g)
        .collect();
    let [g] = hfield_geoms[..] else {
        return Err(bad(format!(
            "has {} height-field geoms; a terrain scene needs exactly one",
            hfield_geoms.len()
        )));
    };
    let h = model.geom_dataid()[g] as usize;
    let [rx, ry, top, _bottom] = model.hfield_size()[h];
    let (nrow, ncol) = (
        model.hfield_nrow()[h] as usize,
        model.hfield_ncol()[h] as usize,
    );
    let adr = model.hfield_adr()[h] as usize;
    let data = model.hfield_data()[adr..adr + nrow * ncol].to_vec();
    let model = Arc::new(model);
    let mut d = MjData::new(model.clone());
    d.forward();
    let pos = d.geom_xpos()[g];
    let m = d.geom_xmat()[g];
    let identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    if m.iter().zip(identity).any(|(a, b)| (a - b).abs() > 1e-9) {
        return Err(bad(
            "the height-field geom is rotated; tacl takes height fields aligned with the world axes"
                .into(),
        ));
    }
    if nrow < 2 || ncol < 2 {
        return Err(bad(format!("the height field has {nrow} x {ncol} samples")));
    }
    let (dx, dy) = (2.0 * rx / (ncol - 1) as f64, 2.0 * ry / (nrow - 1) as f64);
    if (dx - dy).abs() > 1e-6 * dx.max(dy) {
        return Err(bad(format!(
            "the height field's cells are {dx} m x {dy} m (size {rx} {ry} over {ncol} x {nrow} \
             samples); tacl needs square cells"
        )));
    }
    // hfield_data row 0 is the smallest y, as in HeightMap.
    let heights: Vec<f32> = data
        .iter()
        .map(|&v| (pos[2] + top * v as f64) as f32)
        .collect();
    HeightMap::new(
        &path.display().to_string(),
        ncol,
        nrow,
        dx as f32,
        [(pos[0] - rx) as f32, (pos[1] - ry) as f32],
        heights,
    )
    .map_err(|e| bad(e.to_string()))
}
