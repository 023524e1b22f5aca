//! Rays against a height map's surface, as MuJoCo's height field shapes it:
//! every cell is two triangles split along its diagonal from vertex
//! `(ix, iy)` to `(ix + 1, iy + 1)` (MuJoCo's `mj_rayHfield`), vertices at
//! the map's samples. The ray walks the cells it crosses in order (a 2-D
//! grid traversal) and stops at the first hit, so a ray costs the cells up to
//! its hit, not the map; [`RayGrid`] keeps the highest sample of every 8 x 8
//! block so that a ray skips blocks it passes above. The field's skirt and base box below the map's
//! lowest sample are not modelled: rays that leave the map's footprint miss.
//! Heights are f32 metres, distances f32: about 0.1 mm at 2 m.

use std::sync::Arc;

use crate::HeightMap;

/// Cells per side of a block of [`RayGrid`].
const BLOCK: usize = 8;

/// A height map with the highest sample of every 8 x 8-cell block, so that a
/// ray skips whole blocks it passes above (most of a depth camera's rays
/// travel above the ground before they meet it, or never do).
#[derive(Clone, Debug)]
pub struct RayGrid {
    map: Arc<HeightMap>,
    bnx: usize,
    block_max: Vec<f32>,
    max_m: f32,
}

impl RayGrid {
    /// The grid of `map` (one pass over its samples).
    pub fn new(map: Arc<HeightMap>) -> Self {
        let (nx, ny) = (map.nx(), map.ny());
        let (bnx, bny) = ((nx - 1).div_ceil(BLOCK), (ny - 1).div_ceil(BLOCK));
        let mut block_max = vec![f32::NEG_INFINITY; bnx * bny];
        let h = map.heights_m();
        for iy in 0..ny {
            // A block's cells use the vertices up to its far edge: a sample on
            // a block boundary belongs to the blocks on both sides.
            let bys = [iy / BLOCK, iy.saturating_sub(1) / BLOCK];
            for ix in 0..nx {
                let v = h[iy * nx + ix];
                for by in bys {
                    for bx in [ix / BLOCK, ix.saturating_sub(1) / BLOCK] {
                        if bx < bnx && by < bny {
                            let m = &mut block_max[by * bnx + bx];
                            *m = m.max(v);
                        }
                    }
                }
            }
        }
        Self {
            max_m: map.range_m().1,
            map,
            bnx,
            block_max,
        }
    }

    /// The map.
    pub fn map(&self) -> &HeightMap {
        &self.map
    }

    /// Distance along `dir` (unit length, world frame) from `origin` to the
    /// first point of the surface within `max_t`, or `None`.
    pub fn ray(&self, origin: [f32; 3], dir: [f32; 3], max_t: f32) -> Option<f32> {
        let map = &self.map;
        let cell = map.cell_m();
        let [ox, oy] = map.origin_m();
        let (nx, ny) = (map.nx(), map.ny());
        // Grid coordinates: vertex (ix, iy) at (ix, iy); one unit a cell.
        let p = [(origin[0] - ox) / cell, (origin[1] - oy) / cell, origin[2]];
        let d = [dir[0] / cell, dir[1] / cell, dir[2]];
        let (t0, t1) = clip(p, d, (nx - 1) as f32, (ny - 1) as f32, max_t)?;
        // Level or rising above the highest sample: nothing to meet.
        if d[2] >= 0.0 && p[2] + t0 * d[2] > self.max_m {
            return None;
        }
        let b = BLOCK as f32;
        let (bnx, bny) = (
            self.bnx as isize,
            self.block_max.len() as isize / self.bnx as isize,
        );
        let mut walk = Walk::new([p[0] / b, p[1] / b], [d[0] / b, d[1] / b], t0, t1, bnx, bny);
        loop {
            let (bx, by, ta, tb) = walk.current();
            let top = self.block_max[by as usize * self.bnx + bx as usize];
            let zmin = (p[2] + ta * d[2]).min(p[2] + tb * d[2]);
            if zmin <= top
                && let Some(t) = self.cells(p, d, ta, tb)
            {
                return Some(t);
            }
            if d[2] >= 0.0 && p[2] + tb * d[2] > self.max_m {
                return None;
            }
            if !walk.advance() {
                return None;
            }
        }
    }

    /// The cells the ray crosses over `[ta, tb]`, in order.
    fn cells(&self, p: [f32; 3], d: [f32; 3], ta: f32, tb: f32) -> Option<f32> {
        let map = &self.map;
        let nx = map.nx();
        let h = map.heights_m();
        let at = |ix: usize, iy: usize| h[iy * nx + ix];
        let mut walk = Walk::new(
            [p[0], p[1]],
            [d[0], d[1]],
            ta,
            tb,
            nx as isize - 1,
            map.ny() as isize - 1,
        );
        loop {
            let (cx, cy, a, b) = walk.current();
            let (ix, iy) = (cx as usize, cy as usize);
            let hs = [
                at(ix, iy),
                at(ix + 1, iy),
                at(ix, iy + 1),
                at(ix + 1, iy + 1),
            ];
            let zmin = (p[2] + a * d[2]).min(p[2] + b * d[2]);
            if zmin <= hs[0].max(hs[1]).max(hs[2]).max(hs[3])
                && let Some(t) =
                    hit_in_cell([p[0] - cx as f32, p[1] - cy as f32, p[2]], d, hs, a, b)
            {
                return Some(t);
            }
            if !walk.advance() {
                return None;
            }
        }
    }
}

/// `[0, max_t]` clipped to the footprint `[0, xmax] x [0, ymax]` of a ray
/// from `p` along `d` (grid units).
fn clip(p: [f32; 3], d: [f32; 3], xmax: f32, ymax: f32, max_t: f32) -> Option<(f32, f32)> {
    let (mut t0, mut t1) = (0.0f32, max_t);
    for (q, v, hi) in [(p[0], d[0], xmax), (p[1], d[1], ymax)] {
        if v.abs() < 1e-12 {
            if q < 0.0 || q > hi {
                return None;
            }
        } else {
            let (a, b) = ((0.0 - q) / v, (hi - q) / v);
            let (a, b) = if a < b { (a, b) } else { (b, a) };
            t0 = t0.max(a);
            t1 = t1.min(b);
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// A 2-D grid traversal (Amanatides and Woo) of unit squares `[0, nx) x
/// [0, ny)` along `p + t d` over `[t0, t1]`.
struct Walk {
    c: [isize; 2],
    step: [isize; 2],
    next: [f32; 2],
    delta: [f32; 2],
    n: [isize; 2],
    ta: f32,
    t1: f32,
}

impl Walk {
    fn new(p: [f32; 2], d: [f32; 2], t0: f32, t1: f32, nx: isize, ny: isize) -> Self {
        // The square of a point just inside the interval (robust at edges).
        let mid = t0 + 0.5 * (t1 - t0).min(1e-3);
        let n = [nx, ny];
        let mut c = [0isize; 2];
        let mut step = [1isize; 2];
        let mut next = [f32::INFINITY; 2];
        let mut delta = [f32::INFINITY; 2];
        for k in 0..2 {
            c[k] = ((p[k] + mid * d[k]).floor() as isize).clamp(0, n[k] - 1);
            if d[k].abs() >= 1e-12 {
                step[k] = if d[k] > 0.0 { 1 } else { -1 };
                let edge = if d[k] > 0.0 { c[k] + 1 } else { c[k] } as f32;
                next[k] = (edge - p[k]) / d[k];
                delta[k] = 1.0 / d[k].abs();
            }
        }
        Self {
            c,
            step,
            next,
            delta,
            n,
            ta: t0,
            t1,
        }
    }

    /// The current square and its interval.
    fn current(&self) -> (isize, isize, f32, f32) {
        let tb = self.next[0].min(self.next[1]).min(self.t1);
        (self.c[0], self.c[1], self.ta, tb)
    }

    /// Moves to the next square; false past the interval or the grid.
    fn advance(&mut self) -> bool {
        let tb = self.next[0].min(self.next[1]);
        if tb >= self.t1 {
            return false;
        }
        let k = usize::from(self.next[1] < self.next[0]);
        self.c[k] += self.step[k];
        self.next[k] += self.delta[k];
        self.ta = tb;
        (0..self.n[k]).contains(&self.c[k])
    }
}

/// First crossing of the surface over one cell within `[ta, tb]`. `p` is the
/// ray's origin in the cell's coordinates (u, v in cell units, z in metres),
/// `d` its direction in the same units; the cell's surface is the two
/// triangles `u >= v` (vertices 00, 11, 10) and `u <= v` (00, 11, 01).
fn hit_in_cell(p: [f32; 3], d: [f32; 3], h: [f32; 4], ta: f32, tb: f32) -> Option<f32> {
    let [h00, h10, h01, h11] = h;
    // Height of the ray above the surface, linear in t on each triangle.
    let above = |t: f32, lower: bool| {
        let (u, v) = (p[0] + t * d[0], p[1] + t * d[1]);
        let surf = if lower {
            h00 + (h10 - h00) * u + (h11 - h10) * v
        } else {
            h00 + (h11 - h01) * u + (h01 - h00) * v
        };
        p[2] + t * d[2] - surf
    };
    // Split [ta, tb] where the ray crosses the diagonal u = v.
    let du = d[0] - d[1];
    let mut cuts = [ta, tb, tb];
    let mut n = 2;
    if du.abs() > 1e-12 {
        let tc = (p[1] - p[0]) / du;
        if tc > ta && tc < tb {
            cuts = [ta, tc, tb];
            n = 3;
        }
    }
    for w in cuts[..n].windows(2) {
        let (a, b) = (w[0], w[1]);
        let m = 0.5 * (a + b);
        let lower = p[0] + m * d[0] >= p[1] + m * d[1];
        let (fa, fb) = (above(a, lower), above(b, lower));
        // MuJoCo's triangles are two-sided: a crossing either way is a hit.
        if (fa >= 0.0) != (fb > 0.0) && fa != fb {
            return Some(a + (b - a) * fa / (fa - fb));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn norm(v: [f32; 3]) -> [f32; 3] {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / n, v[1] / n, v[2] / n]
    }

    #[test]
    fn a_ray_straight_down_hits_the_height_below() {
        let mut h = vec![0.0f32; 20 * 20];
        h[5 * 20 + 7] = 0.4;
        let map = RayGrid::new(Arc::new(
            HeightMap::new("t", 20, 20, 0.1, [0.0, 0.0], h).unwrap(),
        ));
        let t = map.ray([0.7, 0.5, 1.0], [0.0, 0.0, -1.0], 5.0).unwrap();
        assert!((t - 0.6).abs() < 1e-5, "{t}");
        let t = map.ray([1.5, 1.5, 1.0], [0.0, 0.0, -1.0], 5.0).unwrap();
        assert!((t - 1.0).abs() < 1e-5, "{t}");
        // Beyond the range, or off the map: no hit.
        assert!(map.ray([1.5, 1.5, 1.0], [0.0, 0.0, -1.0], 0.9).is_none());
        assert!(map.ray([5.0, 1.5, 1.0], [0.0, 0.0, -1.0], 5.0).is_none());
    }

    #[test]
    fn a_slanted_ray_meets_a_wall_at_its_face() {
        // A 0.3 m step up from x = 1.0 m on (cell 0.05); a ray along +x at
        // z = 0.1 hits its face, which MuJoCo's triangles slope over one cell.
        let (nx, ny) = (60, 20);
        let h: Vec<f32> = (0..nx * ny)
            .map(|k| {
                if (k % nx) as f32 * 0.05 >= 1.0 {
                    0.3
                } else {
                    0.0
                }
            })
            .collect();
        let map = RayGrid::new(Arc::new(
            HeightMap::new("t", nx, ny, 0.05, [0.0, 0.0], h).unwrap(),
        ));
        let t = map.ray([0.2, 0.5, 0.1], [1.0, 0.0, 0.0], 5.0).unwrap();
        // The face runs from (0.95, 0) to (1.0, 0.3): z = 0.1 at x = 0.95 + 0.05/3.
        assert!((t - (0.75 + 0.05 / 3.0)).abs() < 1e-4, "{t}");
        // A ray from above towards the far side lands on the top.
        let d = norm([1.0, 0.0, -1.0]);
        let t = map.ray([1.0, 0.5, 1.0], d, 5.0).unwrap();
        assert!((t - 0.7 * 2f32.sqrt()).abs() < 1e-4, "{t}");
    }

    #[test]
    fn skipping_blocks_finds_the_hits_of_the_cell_by_cell_walk() {
        use rand::{Rng, SeedableRng};
        let (nx, ny) = (97, 83);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let h: Vec<f32> = (0..nx * ny)
            .map(|k| {
                let (x, y) = ((k % nx) as f32, (k / nx) as f32);
                let block = if (x as usize / 13 + y as usize / 11).is_multiple_of(3) {
                    0.3
                } else {
                    0.0
                };
                block + 0.05 * (0.3 * x).sin() + rng.random_range(0.0..0.01)
            })
            .collect();
        let map = Arc::new(HeightMap::new("t", nx, ny, 0.05, [1.0, -2.0], h).unwrap());
        let grid = RayGrid::new(map.clone());
        let (mut hits, mut n) = (0, 0);
        for _ in 0..4000 {
            let o = [
                rng.random_range(1.0..5.8),
                rng.random_range(-2.0..2.1),
                rng.random_range(0.2..0.8),
            ];
            let d = norm([
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-0.8..0.3),
            ]);
            let fast = grid.ray(o, d, 3.0);
            let cell = map.cell_m();
            let p = [(o[0] - 1.0) / cell, (o[1] + 2.0) / cell, o[2]];
            let dd = [d[0] / cell, d[1] / cell, d[2]];
            let slow = clip(p, dd, (nx - 1) as f32, (ny - 1) as f32, 3.0)
                .and_then(|(a, b)| grid.cells(p, dd, a, b));
            assert_eq!(
                fast.is_some(),
                slow.is_some(),
                "{o:?} {d:?}: {fast:?} {slow:?}"
            );
            if let (Some(a), Some(b)) = (fast, slow) {
                assert!((a - b).abs() < 1e-4, "{a} {b}");
                hits += 1;
            }
            n += 1;
        }
        assert!(hits > n / 4 && hits < n, "{hits} of {n}");
    }
}
