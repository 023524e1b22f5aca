//! `parkour_hurdle_terrain`: hurdles across the course (reference section 1.5b).

use rand::Rng;

use super::{HclObstacle, MID_Y, PLATFORM_LEN, SUB_NY, clip_final_x};
use crate::generate::grid::UnitGrid;
use crate::generate::{CELL_M, UNIT_M, py_round, randint, uniform};

/// Per-level parameters of the hurdle family.
#[derive(Clone, Debug, PartialEq)]
pub struct HurdleParams {
    /// Hurdle thickness along x, cells (`round((0.1 + 0.3 d) / 0.05)`).
    pub thickness_cells: i32,
    /// Hurdle height, units, `[lo, hi)`.
    pub height_units: (i32, i32),
    /// Spacing between hurdles, cells, `[lo, hi)`.
    pub spacing_cells: (i32, i32),
}

impl HurdleParams {
    /// Parameters at difficulty `d`.
    pub fn for_difficulty(d: f64) -> Self {
        Self {
            thickness_cells: py_round((0.1 + 0.3 * d) / CELL_M),
            height_units: (
                py_round((0.1 + 0.1 * d) / UNIT_M),
                py_round((0.15 + 0.25 * d) / UNIT_M),
            ),
            spacing_cells: (py_round(1.2 / CELL_M), py_round(2.2 / CELL_M)),
        }
    }

    /// Thickness actually written, `2 * (T // 2)` (reference quirk 7.3).
    pub fn written_thickness_cells(&self) -> i32 {
        2 * (self.thickness_cells / 2)
    }
}

/// Generates one hurdle sub-terrain.
pub fn generate(
    p: &HurdleParams,
    rng: &mut impl Rng,
) -> (UnitGrid, [[i32; 2]; 8], Vec<HclObstacle>) {
    let mut g = UnitGrid::zeros(super::SUB_NX, SUB_NY);
    let (dx_lo, dx_hi) = p.spacing_cells;
    let (dy_lo, dy_hi) = (py_round(-0.4 / CELL_M), py_round(0.4 / CELL_M));
    let hvw = py_round(uniform(rng, 0.4, 0.8) / CELL_M);
    let half_t = p.thickness_cells / 2;
    let mut goals = [[0; 2]; 8];
    let mut hurdles = Vec::with_capacity(6);
    let mut x = PLATFORM_LEN;
    goals[0] = [PLATFORM_LEN - 1, MID_Y];
    for k in 0..6 {
        let rx = randint(rng, dx_lo, dx_hi);
        let ry = randint(rng, dy_lo, dy_hi);
        x += rx;
        let h = randint(rng, p.height_units.0, p.height_units.1);
        let (y0, y1) = (MID_Y + ry - hvw, MID_Y + ry + hvw);
        g.fill(x - half_t, x + half_t, 0, SUB_NY as i32, h);
        g.fill(x - half_t, x + half_t, 0, y0, 0);
        g.fill(x - half_t, x + half_t, y1, SUB_NY as i32, 0);
        hurdles.push(HclObstacle {
            x_cells: [x - half_t, x + half_t],
            y_cells: [y0, y1],
            units: [h, h],
        });
        goals[k + 1] = [x - rx / 2, MID_Y + ry];
    }
    goals[7] = [clip_final_x(x + randint(rng, dx_lo, dx_hi), true), MID_Y];
    (g, goals, hurdles)
}
