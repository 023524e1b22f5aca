//! Layers derived from a height map: cliff edges, pits, and where a waypoint may
//! be placed.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

/// Slack on height comparisons so that a jump of exactly 16 units of 0.005 m,
/// stored as f32 metres, still counts as 0.08 m.
const JUMP_EPS_M: f32 = 1e-5;

/// A boolean layer on the grid of a [`HeightMap`], same indexing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    nx: usize,
    ny: usize,
    cells: Vec<bool>,
}

impl Mask {
    fn new(nx: usize, ny: usize, cells: Vec<bool>) -> Self {
        debug_assert_eq!(cells.len(), nx * ny);
        Self { nx, ny, cells }
    }

    /// Samples along x.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Samples along y.
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Value at sample `(ix, iy)`.
    #[inline]
    pub fn get(&self, ix: usize, iy: usize) -> bool {
        self.cells[iy * self.nx + ix]
    }

    /// Row-major values.
    pub fn cells(&self) -> &[bool] {
        &self.cells
    }

    /// Number of set cells.
    pub fn count(&self) -> usize {
        self.cells.iter().filter(|&&c| c).count()
    }

    /// Fraction of set cells.
    pub fn fraction(&self) -> f64 {
        self.count() as f64 / self.cells.len() as f64
    }

    /// Value at the sample nearest a world point of `map`; `false` off the map.
    pub fn at_world(&self, map: &HeightMap, x_m: f32, y_m: f32) -> bool {
        map.nearest_cell(x_m, y_m)
            .is_some_and(|(ix, iy)| self.get(ix, iy))
    }

    /// Cells within Euclidean distance `radius_cells` of a set cell.
    pub fn dilate_disc(&self, radius_cells: f32) -> Mask {
        let (nx, ny) = (self.nx, self.ny);
        let r = radius_cells.max(0.0).floor() as isize;
        // Per-row prefix counts turn each disc row into an O(1) range query.
        let prefix: Vec<Vec<u32>> = (0..ny)
            .into_par_iter()
            .map(|iy| {
                let mut p = Vec::with_capacity(nx + 1);
                p.push(0u32);
                let mut acc = 0u32;
                for &c in &self.cells[iy * nx..(iy + 1) * nx] {
                    acc += c as u32;
                    p.push(acc);
                }
                p
            })
            .collect();
        let r2 = radius_cells * radius_cells;
        let half_widths: Vec<(isize, isize)> = (-r..=r)
            .map(|dy| (dy, (r2 - (dy * dy) as f32).max(0.0).sqrt().floor() as isize))
            .collect();
        let mut out = vec![false; nx * ny];
        out.par_chunks_mut(nx).enumerate().for_each(|(iy, row)| {
            for (ix, cell) in row.iter_mut().enumerate() {
                *cell = half_widths.iter().any(|&(dy, w)| {
                    let y = iy as isize + dy;
                    if y < 0 || y >= ny as isize {
                        return false;
                    }
                    let lo = (ix as isize - w).max(0) as usize;
                    let hi = ((ix as isize + w) as usize).min(nx - 1);
                    let p = &prefix[y as usize];
                    p[hi + 1] > p[lo]
                });
            }
        });
        Mask::new(nx, ny, out)
    }
}

/// Cells beside a cliff: both cells of every pair of 4-neighbours whose heights
/// differ by at least `jump_m` (reference section 1.9: 0.08 m at 0.05 m cells).
pub fn cliff_edges(map: &HeightMap, jump_m: f32) -> Mask {
    let (nx, ny) = (map.nx(), map.ny());
    let h = map.heights_m();
    let thr = jump_m - JUMP_EPS_M;
    let mut out = vec![false; nx * ny];
    out.par_chunks_mut(nx).enumerate().for_each(|(iy, row)| {
        for (ix, cell) in row.iter_mut().enumerate() {
            let c = h[iy * nx + ix];
            let jump = |jx: usize, jy: usize| (h[jy * nx + jx] - c).abs() >= thr;
            *cell = (ix > 0 && jump(ix - 1, iy))
                || (ix + 1 < nx && jump(ix + 1, iy))
                || (iy > 0 && jump(ix, iy - 1))
                || (iy + 1 < ny && jump(ix, iy + 1));
        }
    });
    Mask::new(nx, ny, out)
}

/// The edge mask exactly as Extreme Parkour's trimesh conversion returns it for
/// the `feet_edge` reward (reference section 1.9): the lower cell beside a jump
/// of at least 0.08 m along x only (a cell lower than both x-neighbours cancels
/// out), then dilated by one cell along x.
pub fn extreme_parkour_edge_mask(map: &HeightMap) -> Mask {
    let (nx, ny) = (map.nx(), map.ny());
    let h = map.heights_m();
    let thr = 0.08 - JUMP_EPS_M;
    let mut raw = vec![false; nx * ny];
    raw.par_chunks_mut(nx).enumerate().for_each(|(iy, row)| {
        let hr = &h[iy * nx..(iy + 1) * nx];
        for ix in 0..nx {
            let up = ix + 1 < nx && hr[ix + 1] - hr[ix] >= thr;
            let down = ix > 0 && hr[ix - 1] - hr[ix] >= thr;
            row[ix] = up != down;
        }
    });
    let mut out = vec![false; nx * ny];
    out.par_chunks_mut(nx).enumerate().for_each(|(iy, row)| {
        let r = &raw[iy * nx..(iy + 1) * nx];
        for ix in 0..nx {
            row[ix] = r[ix] || (ix > 0 && r[ix - 1]) || (ix + 1 < nx && r[ix + 1]);
        }
    });
    Mask::new(nx, ny, out)
}

/// Median height, the default reference ground of [`pits`].
pub fn median_height_m(map: &HeightMap) -> f32 {
    let mut v = map.heights_m().to_vec();
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// Cells more than `depth_m` below `ground_m`.
pub fn pits(map: &HeightMap, ground_m: f32, depth_m: f32) -> Mask {
    let floor = ground_m - depth_m;
    Mask::new(
        map.nx(),
        map.ny(),
        map.heights_m().par_iter().map(|&h| h < floor).collect(),
    )
}

/// Where a waypoint may be placed. Defaults follow the reference edge threshold
/// and keep every predefined Extreme Parkour waypoint traversable (the closest
/// one lies 0.15 m from an edge, on the shallowest steps).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TraversabilityConfig {
    /// Height jump between neighbouring cells that makes a cliff edge, m
    /// (Extreme Parkour: 0.08 m at 0.05 m cells). Range (0, 10].
    pub cliff_jump_m: f32,
    /// Keep-out distance from any cliff-edge cell, m. Range [0, 5].
    pub edge_margin_m: f32,
    /// Keep-out distance from the map border, m. Range [0, 50].
    pub border_margin_m: f32,
    /// A cell lower than the reference ground by more than this is a pit, m.
    /// 0.1 m separates ground roughness (at most 0.06 m) from the shallowest
    /// Extreme Parkour pit (0.2 m). Range (0, 10].
    pub pit_depth_m: f32,
    /// Reference ground height, m; `None` uses the map's median height.
    pub ground_level_m: Option<f32>,
}

impl Default for TraversabilityConfig {
    fn default() -> Self {
        Self {
            cliff_jump_m: 0.08,
            edge_margin_m: 0.1,
            border_margin_m: 0.5,
            pit_depth_m: 0.1,
            ground_level_m: None,
        }
    }
}

impl TraversabilityConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let check = |field: &str, v: f32, lo: f32, lo_open: bool, hi: f32| {
            let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                let open = if lo_open { "(" } else { "[" };
                Err(TerrainError::field(
                    "traversability configuration",
                    field,
                    format!("{v} is outside the range {open}{lo}, {hi}]"),
                ))
            }
        };
        check("cliff_jump_m", self.cliff_jump_m, 0.0, true, 10.0)?;
        check("edge_margin_m", self.edge_margin_m, 0.0, false, 5.0)?;
        check("border_margin_m", self.border_margin_m, 0.0, false, 50.0)?;
        check("pit_depth_m", self.pit_depth_m, 0.0, true, 10.0)?;
        if let Some(g) = self.ground_level_m
            && !g.is_finite()
        {
            return Err(TerrainError::field(
                "traversability configuration",
                "ground_level_m",
                "must be finite",
            ));
        }
        Ok(())
    }
}

/// The layers a task sampler needs, computed once per map.
#[derive(Clone, Debug)]
pub struct TerrainLayers {
    /// Cells beside a cliff.
    pub cliff_edges: Mask,
    /// Cells in a pit.
    pub pits: Mask,
    /// Cells where a waypoint may be placed.
    pub traversable: Mask,
    /// Reference ground height used for the pits, m.
    pub ground_level_m: f32,
}

impl TerrainLayers {
    /// Computes all layers of `map` under `cfg`.
    pub fn compute(map: &HeightMap, cfg: &TraversabilityConfig) -> Result<Self> {
        cfg.validate()?;
        let ground = cfg.ground_level_m.unwrap_or_else(|| median_height_m(map));
        let edges = cliff_edges(map, cfg.cliff_jump_m);
        let near_edge = edges.dilate_disc(cfg.edge_margin_m / map.cell_m());
        let pit = pits(map, ground, cfg.pit_depth_m);
        let (nx, ny) = (map.nx(), map.ny());
        // Border margin in cells, measured from the outermost samples.
        let b = (cfg.border_margin_m / map.cell_m() - 1e-4).ceil().max(0.0) as usize;
        let mut trav = vec![false; nx * ny];
        trav.par_chunks_mut(nx).enumerate().for_each(|(iy, row)| {
            for (ix, cell) in row.iter_mut().enumerate() {
                let inside = ix >= b && iy >= b && ix + b < nx && iy + b < ny;
                let i = iy * nx + ix;
                *cell = inside && !near_edge.cells[i] && !pit.cells[i];
            }
        });
        Ok(Self {
            cliff_edges: edges,
            pits: pit,
            traversable: Mask::new(nx, ny, trav),
            ground_level_m: ground,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 40 x 20 grid at 0.05 m, a 0.1 m step up for ix >= 25 and a 0.5 m deep pit
    /// at ix in 5..8, iy in 5..8.
    fn step_map() -> HeightMap {
        let (nx, ny) = (40, 20);
        let mut h = vec![0.0f32; nx * ny];
        for iy in 0..ny {
            for ix in 0..nx {
                if ix >= 25 {
                    h[iy * nx + ix] = 0.1;
                }
                if (5..8).contains(&ix) && (5..8).contains(&iy) {
                    h[iy * nx + ix] = -0.5;
                }
            }
        }
        HeightMap::new("step", nx, ny, 0.05, [0.0, 0.0], h).unwrap()
    }

    #[test]
    fn cliff_edges_mark_both_sides_of_a_jump_and_respect_the_threshold() {
        let m = step_map();
        let e = cliff_edges(&m, 0.08);
        assert!(e.get(24, 15) && e.get(25, 15));
        assert!(!e.get(23, 15) && !e.get(26, 15));
        // A 0.1 m jump is not an edge at a 0.12 m threshold.
        assert!(!cliff_edges(&m, 0.12).get(24, 15));
        // Exactly 16 units of 0.005 m counts as 0.08 m.
        let h: Vec<f32> = (0..4)
            .map(|ix| if ix >= 2 { 16.0 * 0.005 } else { 0.0 })
            .collect();
        let m2 = HeightMap::new("q", 4, 1 + 1, 0.05, [0.0, 0.0], [h.clone(), h].concat()).unwrap();
        assert!(cliff_edges(&m2, 0.08).get(1, 0));
    }

    #[test]
    fn extreme_parkour_mask_marks_the_lower_cell_along_x_dilated_in_x() {
        let m = step_map();
        let e = extreme_parkour_edge_mask(&m);
        // Lower cell 24 is raw; dilation covers 23..=25.
        assert!(e.get(23, 15) && e.get(24, 15) && e.get(25, 15));
        assert!(!e.get(22, 15) && !e.get(26, 15));
        // Pit cells (5..8, 5..8): the x-ends (5 and 7) are raw; 6 is lower than
        // neither neighbour. The y-direction pit boundary is not marked.
        assert!(e.get(4, 6) && e.get(8, 6) && e.get(6, 6));
        assert!(!e.get(6, 4) && !e.get(6, 3));
    }

    #[test]
    fn traversable_excludes_pits_edges_and_border() {
        let m = step_map();
        let cfg = TraversabilityConfig {
            edge_margin_m: 0.1,
            border_margin_m: 0.1,
            ..Default::default()
        };
        let l = TerrainLayers::compute(&m, &cfg).unwrap();
        assert_eq!(l.ground_level_m, 0.0);
        assert!(l.pits.get(6, 6) && !l.traversable.get(6, 6));
        // 2 cells (0.1 m) from edge cell 24: excluded; 3 cells: allowed.
        assert!(!l.traversable.get(22, 10) && l.traversable.get(21, 10));
        assert!(!l.traversable.get(27, 10) && l.traversable.get(28, 10));
        // Border margin 0.1 m = 2 cells.
        assert!(!l.traversable.get(1, 10) && l.traversable.get(2, 10));
        assert!(!l.traversable.get(38, 10) && l.traversable.get(37, 10));
    }

    #[test]
    fn config_out_of_range_is_named() {
        let cfg = TraversabilityConfig {
            edge_margin_m: -1.0,
            ..Default::default()
        };
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains("edge_margin_m") && e.contains("[0, 5]"), "{e}");
    }
}
