//! `parkour_terrain`: tilted stepping stones over a pit (reference section 1.5a).

use rand::Rng;

use super::{HclObstacle, MID_Y, PLATFORM_LEN, SUB_NX, SUB_NY, clip_final_x};
use crate::generate::grid::UnitGrid;
use crate::generate::{CELL_M, UNIT_M, py_round, randint, uniform};

/// Width of a stone across the course, cells (1.0 m).
pub const STONE_WIDTH: i32 = 20;
/// Length of the last stone along the course, cells (1.6 m).
pub const LAST_STONE_LEN: i32 = 32;

/// Per-level parameters of the stepping-stone family.
#[derive(Clone, Debug, PartialEq)]
pub struct ParkourParams {
    /// Edge-to-edge x gap between stones, cells, `[lo, hi)`.
    pub x_gap_cells: (i32, i32),
    /// Lateral offset of a stone centre from the centre line, cells, `[lo, hi)`.
    pub lateral_cells: (i32, i32),
    /// Range of the stone length before snapping, m.
    pub stone_len_range_m: (f64, f64),
    /// Tilt of the first five stones: heights run from -incline to +incline across the width, units.
    pub incline_units: i32,
    /// Tilt of the last stone, units.
    pub last_incline_units: i32,
}

impl ParkourParams {
    /// Parameters at difficulty `d` = level / 9, computed as the reference does.
    pub fn for_difficulty(d: f64) -> Self {
        let incline_m = 0.25 * d;
        let last_incline_m = incline_m + 0.1 - 0.1 * d;
        Self {
            x_gap_cells: (py_round(-0.1 / CELL_M), py_round((0.1 + 0.3 * d) / CELL_M)),
            lateral_cells: (py_round(0.2 / CELL_M), py_round((0.3 + 0.1 * d) / CELL_M)),
            stone_len_range_m: (0.9 - 0.3 * d, 1.0 - 0.2 * d),
            incline_units: py_round(incline_m / UNIT_M),
            last_incline_units: py_round(last_incline_m / UNIT_M),
        }
    }

    /// Stone length in cells from a drawn length: snapped to a multiple of
    /// 0.2 m (`2 * round(len / 2, 1)`), so always even.
    pub fn snap_stone_len(len_m: f64) -> i32 {
        // Python's round(x, 1) rounds the exact binary value in decimal; Rust's
        // fixed-precision formatting does the same (0.45 is 0.4500...01 -> 0.5).
        let half_rounded: f64 = format!("{:.1}", len_m / 2.0)
            .parse()
            .expect("formatted float parses");
        py_round(2.0 * half_rounded / CELL_M)
    }
}

/// Heights across a stone: `int(s * linspace(-incline, incline, 20))`.
fn tilt_profile(incline: i32, sign: i32) -> [i32; STONE_WIDTH as usize] {
    let mut out = [0; STONE_WIDTH as usize];
    let step = 2.0 * incline as f64 / (STONE_WIDTH - 1) as f64;
    for (w, v) in out.iter_mut().enumerate() {
        let lin = if w as i32 == STONE_WIDTH - 1 {
            incline as f64
        } else {
            -incline as f64 + w as f64 * step
        };
        *v = (sign as f64 * lin) as i32; // astype(int) truncates toward zero
    }
    out
}

/// Generates one sub-terrain; returns the grid (before pads and roughness),
/// the 8 goals in cells and the stones.
pub fn generate(
    p: &ParkourParams,
    rng: &mut impl Rng,
) -> (UnitGrid, [[i32; 2]; 8], Vec<HclObstacle>) {
    let mut g = UnitGrid::zeros(SUB_NX, SUB_NY);
    let pit = -py_round(uniform(rng, 0.2, 1.0) / UNIT_M);
    g.fill(0, SUB_NX as i32, 0, SUB_NY as i32, pit);
    let stone_len =
        ParkourParams::snap_stone_len(uniform(rng, p.stone_len_range_m.0, p.stone_len_range_m.1));
    let (dx_lo, dx_hi) = (stone_len + p.x_gap_cells.0, stone_len + p.x_gap_cells.1);
    let (dy_lo, dy_hi) = p.lateral_cells;
    g.fill(0, PLATFORM_LEN, 0, SUB_NY as i32, 0);

    let mut goals = [[0; 2]; 8];
    let mut stones = Vec::with_capacity(6);
    let mut x = PLATFORM_LEN - randint(rng, dx_lo, dx_hi) + stone_len / 2;
    goals[0] = [PLATFORM_LEN - stone_len / 2, MID_Y];
    let mut flag = randint(rng, 0, 2);
    for k in 0..6 {
        x += randint(rng, dx_lo, dx_hi);
        let sign = if flag == 1 { 1 } else { -1 };
        let y = MID_Y + sign * randint(rng, dy_lo, dy_hi);
        let (len, incline) = if k == 5 {
            x += LAST_STONE_LEN / 4;
            (LAST_STONE_LEN, p.last_incline_units)
        } else {
            (stone_len, p.incline_units)
        };
        let profile = tilt_profile(incline, sign);
        let (x0, x1) = (x - len / 2, x + len / 2);
        let (y0, y1) = (y - STONE_WIDTH / 2, y + STONE_WIDTH / 2);
        for xi in x0.max(0)..x1.min(SUB_NX as i32) {
            for (w, &v) in profile.iter().enumerate() {
                let yi = y0 + w as i32;
                if (0..SUB_NY as i32).contains(&yi) {
                    g.set(xi as usize, yi as usize, v);
                }
            }
        }
        stones.push(HclObstacle {
            x_cells: [x0, x1],
            y_cells: [y0, y1],
            units: [profile[0].min(profile[19]), profile[0].max(profile[19])],
        });
        goals[k + 1] = [x, y];
        flag = 1 - flag;
    }
    // Final platform after the last stone and a one-cell gap, full width.
    g.fill(
        x + LAST_STONE_LEN / 2 + 1,
        SUB_NX as i32,
        0,
        SUB_NY as i32,
        0,
    );
    goals[7] = [
        clip_final_x(x + 2 * randint(rng, dx_lo, dx_hi), false),
        MID_Y,
    ];
    (g, goals, stones)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_profile_runs_edge_to_edge() {
        let p = tilt_profile(50, 1);
        assert_eq!((p[0], p[19]), (-50, 50));
        let m = tilt_profile(50, -1);
        assert_eq!((m[0], m[19]), (50, -50));
        // Truncation toward zero, as numpy's astype(int).
        assert_eq!(tilt_profile(6, 1)[9], 0);
        assert_eq!(tilt_profile(0, 1), [0; 20]);
    }
}
