//! `parkour_gap_terrain`: narrow platforms separated by full-width gaps over a
//! pit (reference section 1.5d).

use rand::Rng;

use super::{HclObstacle, MID_Y, PLATFORM_LEN, SUB_NX, SUB_NY, clip_final_x};
use crate::generate::grid::UnitGrid;
use crate::generate::{CELL_M, UNIT_M, py_round, randint, uniform};

/// Per-level parameters of the gap family.
#[derive(Clone, Debug, PartialEq)]
pub struct GapParams {
    /// Gap width, cells (`round((0.1 + 0.7 d) / 0.05)`).
    pub gap_cells: i32,
    /// Length of gap plus platform along x, cells, `[lo, hi)`.
    pub segment_cells: (i32, i32),
}

impl GapParams {
    /// Parameters at difficulty `d`.
    pub fn for_difficulty(d: f64) -> Self {
        let gap = py_round((0.1 + 0.7 * d) / CELL_M);
        Self {
            gap_cells: gap,
            segment_cells: (py_round(0.8 / CELL_M) + gap, py_round(1.5 / CELL_M) + gap),
        }
    }

    /// Gap width actually written, `2 * (G // 2)` (reference quirk 7.3).
    pub fn written_gap_cells(&self) -> i32 {
        2 * (self.gap_cells / 2)
    }
}

/// Generates one gap sub-terrain.
pub fn generate(p: &GapParams, rng: &mut impl Rng) -> (UnitGrid, [[i32; 2]; 8], Vec<HclObstacle>) {
    let mut g = UnitGrid::zeros(SUB_NX, SUB_NY);
    let (dy_lo, dy_hi) = (py_round(-0.4 / CELL_M), py_round(0.4 / CELL_M));
    let depth = -py_round(uniform(rng, 0.2, 1.0) / UNIT_M);
    let hvw = py_round(uniform(rng, 0.6, 1.2) / CELL_M);
    let half_g = p.gap_cells / 2;
    let (dx_lo, dx_hi) = p.segment_cells;
    let mut goals = [[0; 2]; 8];
    let mut gaps = Vec::with_capacity(6);
    let (mut x, mut last) = (PLATFORM_LEN, PLATFORM_LEN);
    goals[0] = [PLATFORM_LEN - 1, MID_Y];
    for k in 0..6 {
        let rx = randint(rng, dx_lo, dx_hi);
        x += rx;
        let ry = randint(rng, dy_lo, dy_hi);
        g.fill(x - half_g, x + half_g, 0, SUB_NY as i32, depth);
        g.fill(last, x, 0, MID_Y + ry - hvw, depth);
        g.fill(last, x, MID_Y + ry + hvw, SUB_NY as i32, depth);
        gaps.push(HclObstacle {
            x_cells: [x - half_g, x + half_g],
            y_cells: [0, SUB_NY as i32],
            units: [depth, depth],
        });
        last = x;
        goals[k + 1] = [x - rx / 2, MID_Y + ry];
    }
    goals[7] = [clip_final_x(x + randint(rng, dx_lo, dx_hi), true), MID_Y];
    (g, goals, gaps)
}
