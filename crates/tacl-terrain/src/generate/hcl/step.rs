//! `parkour_step_terrain`: three steps up, one level, three down (reference
//! section 1.5c).

use rand::Rng;

use super::{HclObstacle, MID_Y, PLATFORM_LEN, SUB_NX, SUB_NY, clip_final_x};
use crate::generate::grid::UnitGrid;
use crate::generate::{CELL_M, UNIT_M, py_round, randint, uniform};

/// Per-level parameters of the step family.
#[derive(Clone, Debug, PartialEq)]
pub struct StepParams {
    /// Height of one step, units (`round((0.1 + 0.35 d) / 0.005)`).
    pub step_units: i32,
    /// Depth of a step along x, cells, `[lo, hi)`; deeper with taller steps.
    pub depth_cells: (i32, i32),
}

impl StepParams {
    /// Parameters at difficulty `d`.
    pub fn for_difficulty(d: f64) -> Self {
        let step_height = 0.1 + 0.35 * d;
        Self {
            step_units: py_round(step_height / UNIT_M),
            depth_cells: (
                py_round((0.3 + step_height) / CELL_M),
                py_round((1.5 + step_height) / CELL_M),
            ),
        }
    }
}

/// Generates one step sub-terrain.
pub fn generate(p: &StepParams, rng: &mut impl Rng) -> (UnitGrid, [[i32; 2]; 8], Vec<HclObstacle>) {
    let mut g = UnitGrid::zeros(SUB_NX, SUB_NY);
    let (dx_lo, dx_hi) = p.depth_cells;
    let (dy_lo, dy_hi) = (py_round(-0.4 / CELL_M), py_round(0.4 / CELL_M));
    let hvw = py_round(uniform(rng, 0.5, 1.0) / CELL_M);
    let mut goals = [[0; 2]; 8];
    let mut steps = Vec::with_capacity(6);
    let (mut x, mut last, mut h) = (PLATFORM_LEN, PLATFORM_LEN, 0);
    goals[0] = [PLATFORM_LEN - py_round(1.0 / CELL_M), MID_Y];
    for k in 0..6 {
        let rx = randint(rng, dx_lo, dx_hi);
        let ry = randint(rng, dy_lo, dy_hi);
        if k < 3 {
            h += p.step_units;
        } else if k > 3 {
            h -= p.step_units;
        }
        g.fill(x, x + rx, 0, SUB_NY as i32, h);
        x += rx;
        let (y0, y1) = (MID_Y + ry - hvw, MID_Y + ry + hvw);
        g.fill(last, x, 0, y0, 0);
        g.fill(last, x, y1, SUB_NY as i32, 0);
        steps.push(HclObstacle {
            x_cells: [last, x],
            y_cells: [y0, y1],
            units: [h, h],
        });
        last = x;
        goals[k + 1] = [x - rx / 2, MID_Y + ry];
    }
    goals[7] = [clip_final_x(x + randint(rng, dx_lo, dx_hi), true), MID_Y];
    (g, goals, steps)
}
