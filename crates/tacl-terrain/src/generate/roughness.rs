//! Ground roughness as Isaac Gym's `random_uniform_terrain` makes it (reference
//! section 1.4): uniform random integer heights on a coarse grid, bilinearly
//! interpolated to the cells, rounded half-to-even, and added to the terrain.

use rand::Rng;

use super::grid::UnitGrid;

/// Adds roughness of amplitude `amplitude_m` to every cell of `grid`.
///
/// `cell_m` is the grid spacing, `unit_m` the vertical quantum and
/// `downsampled_m` the coarse spacing (0.075 m in Extreme Parkour). The value
/// range is `[trunc(-a/unit), trunc(a/unit)]` units, as the reference truncates.
pub fn add_uniform_roughness(
    grid: &mut UnitGrid,
    amplitude_m: f64,
    cell_m: f64,
    unit_m: f64,
    downsampled_m: f64,
    rng: &mut impl Rng,
) {
    let lo = (-amplitude_m / unit_m) as i32;
    let hi = (amplitude_m / unit_m) as i32;
    if lo == hi {
        return;
    }
    let (nx, ny) = (grid.nx, grid.ny);
    let cx = ((nx as f64 * cell_m / downsampled_m) as usize).max(2);
    let cy = ((ny as f64 * cell_m / downsampled_m) as usize).max(2);
    let coarse: Vec<f64> = (0..cx * cy)
        .map(|_| rng.random_range(lo..=hi) as f64)
        .collect();
    // Both grids span the same length with linspace end points, so fine index j
    // maps to coarse coordinate j * (c - 1) / (n - 1).
    let sx = (cx - 1) as f64 / (nx - 1).max(1) as f64;
    let sy = (cy - 1) as f64 / (ny - 1).max(1) as f64;
    for x in 0..nx {
        let u = x as f64 * sx;
        let i0 = (u as usize).min(cx - 2);
        let fu = u - i0 as f64;
        for y in 0..ny {
            let v = y as f64 * sy;
            let j0 = (v as usize).min(cy - 2);
            let fv = v - j0 as f64;
            let c = |i: usize, j: usize| coarse[i * cy + j];
            let z = (1.0 - fu) * ((1.0 - fv) * c(i0, j0) + fv * c(i0, j0 + 1))
                + fu * ((1.0 - fv) * c(i0 + 1, j0) + fv * c(i0 + 1, j0 + 1));
            let idx = x * ny + y;
            grid.units[idx] += z.round_ties_even() as i32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::part_rng;

    #[test]
    fn roughness_stays_within_its_amplitude_and_is_not_flat() {
        let mut g = UnitGrid::zeros(360, 80);
        add_uniform_roughness(&mut g, 0.06, 0.05, 0.005, 0.075, &mut part_rng(3, &[1]));
        let (lo, hi) = (
            *g.units.iter().min().unwrap(),
            *g.units.iter().max().unwrap(),
        );
        assert!(lo >= -12 && hi <= 12, "{lo}..{hi}");
        assert!(hi - lo >= 16, "range {lo}..{hi} too small for 0.06 m");
        // Neighbour differences stay below the 16-unit cliff threshold almost
        // everywhere (interpolation over 1.5 cells).
        let big = (0..359 * 80)
            .filter(|&i| (g.units[i + 80] - g.units[i]).abs() >= 16)
            .count();
        assert!(big < 10, "{big} roughness jumps of 0.08 m");
    }
}
