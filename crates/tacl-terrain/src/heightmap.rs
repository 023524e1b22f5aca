//! [`HeightMap`]: heights in metres sampled on a regular grid.
//!
//! Convention (the same as MuJoCo's height fields, so the simulator needs no copy
//! in another order): the grid has `nx` samples along world x and `ny` along world
//! y, stored row by row with y as the row, `heights_m[iy * nx + ix]`. Sample
//! `(ix, iy)` lies at world `(origin_x_m + ix * cell_m, origin_y_m + iy * cell_m)`.
//! The map therefore spans `(nx - 1) * cell_m` by `(ny - 1) * cell_m` metres.

use crate::error::{Result, TerrainError};

/// Largest grid side accepted, in samples (a 1 km map at 5 cm).
pub const MAX_SIDE_CELLS: usize = 20_000;

/// A height map: f32 heights in metres on a regular grid of square cells.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightMap {
    nx: usize,
    ny: usize,
    cell_m: f32,
    origin_x_m: f32,
    origin_y_m: f32,
    heights_m: Vec<f32>,
}

impl HeightMap {
    /// Builds a map from row-major heights (`heights_m[iy * nx + ix]`).
    ///
    /// Rejects an empty grid, a length that is not `nx * ny`, a non-positive or
    /// non-finite cell size or origin, and any NaN or infinite height (named by
    /// its cell). `what` names the source (a file) in the error.
    pub fn new(
        what: &str,
        nx: usize,
        ny: usize,
        cell_m: f32,
        origin_m: [f32; 2],
        heights_m: Vec<f32>,
    ) -> Result<Self> {
        let invalid = |reason: String| TerrainError::InvalidMap {
            what: what.to_string(),
            reason,
        };
        if nx < 2 || ny < 2 {
            return Err(invalid(format!(
                "empty map: {nx} x {ny} samples, at least 2 x 2 needed"
            )));
        }
        if nx > MAX_SIDE_CELLS || ny > MAX_SIDE_CELLS {
            return Err(invalid(format!(
                "map of {nx} x {ny} samples is larger than {MAX_SIDE_CELLS} per side"
            )));
        }
        if heights_m.len() != nx * ny {
            return Err(invalid(format!(
                "{} heights given for a {nx} x {ny} grid",
                heights_m.len()
            )));
        }
        if !(cell_m.is_finite() && cell_m > 0.0) {
            return Err(invalid(format!("cell size {cell_m} m is not positive")));
        }
        if !(origin_m[0].is_finite() && origin_m[1].is_finite()) {
            return Err(invalid(format!("origin {origin_m:?} is not finite")));
        }
        if let Some(i) = heights_m.iter().position(|h| !h.is_finite()) {
            return Err(invalid(format!(
                "height {} at cell (ix {}, iy {}) is not finite",
                heights_m[i],
                i % nx,
                i / nx
            )));
        }
        Ok(Self {
            nx,
            ny,
            cell_m,
            origin_x_m: origin_m[0],
            origin_y_m: origin_m[1],
            heights_m,
        })
    }

    /// A map of constant height.
    pub fn flat(nx: usize, ny: usize, cell_m: f32, origin_m: [f32; 2], height_m: f32) -> Self {
        Self::new(
            "flat map",
            nx,
            ny,
            cell_m,
            origin_m,
            vec![height_m; nx * ny],
        )
        .expect("flat map parameters are valid")
    }

    /// Samples along world x.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Samples along world y.
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Grid spacing in metres.
    pub fn cell_m(&self) -> f32 {
        self.cell_m
    }

    /// World position of sample (0, 0).
    pub fn origin_m(&self) -> [f32; 2] {
        [self.origin_x_m, self.origin_y_m]
    }

    /// Size of the covered area, `[(nx - 1) * cell, (ny - 1) * cell]`.
    pub fn extent_m(&self) -> [f32; 2] {
        [
            (self.nx - 1) as f32 * self.cell_m,
            (self.ny - 1) as f32 * self.cell_m,
        ]
    }

    /// Row-major heights, `heights_m()[iy * nx + ix]`.
    pub fn heights_m(&self) -> &[f32] {
        &self.heights_m
    }

    /// Smallest and largest height.
    pub fn range_m(&self) -> (f32, f32) {
        self.heights_m
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &h| {
                (lo.min(h), hi.max(h))
            })
    }

    /// Height of sample `(ix, iy)`; panics outside the grid.
    #[inline]
    pub fn at(&self, ix: usize, iy: usize) -> f32 {
        debug_assert!(ix < self.nx && iy < self.ny);
        self.heights_m[iy * self.nx + ix]
    }

    /// World position of sample `(ix, iy)`.
    #[inline]
    pub fn world_of(&self, ix: usize, iy: usize) -> [f32; 2] {
        [
            self.origin_x_m + ix as f32 * self.cell_m,
            self.origin_y_m + iy as f32 * self.cell_m,
        ]
    }

    /// Continuous grid coordinates of a world point (sample units).
    #[inline]
    pub fn grid_coords(&self, x_m: f32, y_m: f32) -> (f32, f32) {
        (
            (x_m - self.origin_x_m) / self.cell_m,
            (y_m - self.origin_y_m) / self.cell_m,
        )
    }

    /// Whether a world point lies inside the covered area.
    #[inline]
    pub fn contains(&self, x_m: f32, y_m: f32) -> bool {
        let (gx, gy) = self.grid_coords(x_m, y_m);
        gx >= 0.0 && gy >= 0.0 && gx <= (self.nx - 1) as f32 && gy <= (self.ny - 1) as f32
    }

    /// Nearest sample of a world point, `None` outside the map (O(1)).
    #[inline]
    pub fn nearest_cell(&self, x_m: f32, y_m: f32) -> Option<(usize, usize)> {
        let (gx, gy) = self.grid_coords(x_m, y_m);
        let (ix, iy) = (gx.round(), gy.round());
        (ix >= 0.0 && iy >= 0.0 && ix < self.nx as f32 && iy < self.ny as f32)
            .then_some((ix as usize, iy as usize))
    }

    /// Height by bilinear interpolation; points outside the map take the nearest
    /// border value. Inlined: the descriptors call it per cell from another
    /// crate.
    #[inline]
    pub fn sample_bilinear(&self, x_m: f32, y_m: f32) -> f32 {
        let (gx, gy) = self.grid_coords(x_m, y_m);
        let gx = gx.clamp(0.0, (self.nx - 1) as f32);
        let gy = gy.clamp(0.0, (self.ny - 1) as f32);
        let ix = (gx as usize).min(self.nx - 2);
        let iy = (gy as usize).min(self.ny - 2);
        let (fx, fy) = (gx - ix as f32, gy - iy as f32);
        let row0 = iy * self.nx + ix;
        let row1 = row0 + self.nx;
        let h = &self.heights_m;
        let bottom = h[row0] + fx * (h[row0 + 1] - h[row0]);
        let top = h[row1] + fx * (h[row1 + 1] - h[row1]);
        bottom + fy * (top - bottom)
    }

    /// Height range crossed along the straight line from `a_m` to `b_m`: the
    /// largest minus the smallest height on it, sampled every cell (the
    /// curriculum's and the report's measure of how much terrain a segment
    /// crosses).
    pub fn range_along_m(&self, a_m: [f32; 2], b_m: [f32; 2]) -> f32 {
        let len = (b_m[0] - a_m[0]).hypot(b_m[1] - a_m[1]);
        let n = ((len / self.cell_m).ceil() as usize).max(1);
        let (mut lo, mut hi) = (f32::MAX, f32::MIN);
        for k in 0..=n {
            let t = k as f32 / n as f32;
            let h = self.sample_bilinear(
                a_m[0] + t * (b_m[0] - a_m[0]),
                a_m[1] + t * (b_m[1] - a_m[1]),
            );
            lo = lo.min(h);
            hi = hi.max(h);
        }
        hi - lo
    }

    /// The height-scan lookup of Extreme Parkour (reference section 2.4): floor
    /// the grid coordinates, clamp to `[0, n - 2]`, and return the minimum of the
    /// sample and its +x and +y neighbours. Taking the minimum keeps a scan point
    /// just past a cliff edge from reading the top of the cliff.
    #[inline]
    pub fn scan_min3(&self, x_m: f32, y_m: f32) -> f32 {
        let (gx, gy) = self.grid_coords(x_m, y_m);
        // `as` saturates negative values at 0, which is the clamp we want.
        let ix = (gx.floor().max(0.0) as usize).min(self.nx - 2);
        let iy = (gy.floor().max(0.0) as usize).min(self.ny - 2);
        let i = iy * self.nx + ix;
        let h = &self.heights_m;
        h[i].min(h[i + 1]).min(h[i + self.nx])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> HeightMap {
        // h = 0.1 * ix + 1.0 * iy on a 0.5 m grid starting at (-1, 2).
        let (nx, ny) = (5, 4);
        let h = (0..ny)
            .flat_map(|iy| (0..nx).map(move |ix| 0.1 * ix as f32 + iy as f32))
            .collect();
        HeightMap::new("ramp", nx, ny, 0.5, [-1.0, 2.0], h).unwrap()
    }

    #[test]
    fn lookup_and_world_positions_agree() {
        let m = ramp();
        assert_eq!(m.world_of(2, 3), [0.0, 3.5]);
        assert_eq!(m.nearest_cell(0.1, 3.4), Some((2, 3)));
        assert_eq!(m.nearest_cell(-1.3, 2.0), None);
        assert_eq!(m.at(4, 1), 0.4 + 1.0);
        assert_eq!(m.extent_m(), [2.0, 1.5]);
    }

    #[test]
    fn bilinear_is_exact_on_a_plane_and_clamps_outside() {
        let m = ramp();
        // (x, y) = (-0.25, 2.75) is grid (1.5, 1.5): 0.15 + 1.5.
        assert!((m.sample_bilinear(-0.25, 2.75) - 1.65).abs() < 1e-6);
        assert!((m.sample_bilinear(-10.0, 2.0) - 0.0).abs() < 1e-6);
        assert!((m.sample_bilinear(50.0, 50.0) - (0.4 + 3.0)).abs() < 1e-6);
    }

    #[test]
    fn scan_min3_takes_the_lowest_of_three_neighbours() {
        let mut h = vec![0.0f32; 16];
        h[4 + 2] = -0.5; // (ix 2, iy 1), the +x neighbour of (1, 1)
        let m = HeightMap::new("t", 4, 4, 1.0, [0.0, 0.0], h).unwrap();
        assert_eq!(m.scan_min3(1.2, 1.9), -0.5);
        assert_eq!(m.scan_min3(0.5, 1.5), 0.0);
        // (1, 0): its +y neighbour (1, 1) is 0, +x (2, 0) is 0.
        assert_eq!(m.scan_min3(1.0, 0.0), 0.0);
        // Far outside clamps to cell (2, 0), whose +y neighbour is the low one.
        assert_eq!(m.scan_min3(100.0, -100.0), -0.5);
        assert_eq!(m.scan_min3(-100.0, 100.0), 0.0);
    }

    #[test]
    fn rejects_non_finite_and_empty() {
        let mut h = vec![0.0f32; 9];
        h[5] = f32::NAN;
        let e = HeightMap::new("x.npy", 3, 3, 0.05, [0.0, 0.0], h).unwrap_err();
        assert!(e.to_string().contains("x.npy"), "{e}");
        assert!(e.to_string().contains("ix 2, iy 1"), "{e}");
        let e = HeightMap::new("y.npy", 0, 3, 0.05, [0.0, 0.0], vec![]).unwrap_err();
        assert!(e.to_string().contains("empty map"), "{e}");
    }
}
