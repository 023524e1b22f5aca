//! [`UnitGrid`]: integer heights indexed `[x][y]`, the array convention of the
//! Isaac Gym terrain generators, so the Extreme Parkour code ports line by line.

use crate::heightmap::HeightMap;

/// Integer height units on a grid, x-major (`units[x * ny + y]`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnitGrid {
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Heights in units, `units[x * ny + y]`.
    pub units: Vec<i32>,
}

impl UnitGrid {
    /// A grid of zeros.
    pub fn zeros(nx: usize, ny: usize) -> Self {
        Self {
            nx,
            ny,
            units: vec![0; nx * ny],
        }
    }

    /// Value at `(x, y)`.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> i32 {
        self.units[x * self.ny + y]
    }

    /// Sets `(x, y)`.
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, v: i32) {
        self.units[x * self.ny + y] = v;
    }

    /// Python slice bounds: negative starts clamp to 0, ends clamp to the size.
    fn span(lo: i32, hi: i32, n: usize) -> std::ops::Range<usize> {
        let lo = lo.clamp(0, n as i32) as usize;
        let hi = hi.clamp(0, n as i32) as usize;
        lo..hi.max(lo)
    }

    /// `hf[x0:x1, y0:y1] = v` with Python slice clamping.
    pub fn fill(&mut self, x0: i32, x1: i32, y0: i32, y1: i32, v: i32) {
        let ys = Self::span(y0, y1, self.ny);
        for x in Self::span(x0, x1, self.nx) {
            let row = x * self.ny;
            self.units[row + ys.start..row + ys.end].fill(v);
        }
    }

    /// Copies `sub` into this grid with its cell (0, 0) at `(x0, y0)`.
    pub fn blit(&mut self, sub: &UnitGrid, x0: usize, y0: usize) {
        for x in 0..sub.nx {
            let dst = (x0 + x) * self.ny + y0;
            self.units[dst..dst + sub.ny].copy_from_slice(&sub.units[x * sub.ny..(x + 1) * sub.ny]);
        }
    }

    /// Converts to a [`HeightMap`] (y-major, metres).
    pub fn to_heightmap(&self, cell_m: f64, unit_m: f64, origin_m: [f32; 2]) -> HeightMap {
        let mut h = vec![0.0f32; self.nx * self.ny];
        for x in 0..self.nx {
            for y in 0..self.ny {
                h[y * self.nx + x] = (self.units[x * self.ny + y] as f64 * unit_m) as f32;
            }
        }
        HeightMap::new(
            "generated map",
            self.nx,
            self.ny,
            cell_m as f32,
            origin_m,
            h,
        )
        .expect("generated maps are valid")
    }
}
