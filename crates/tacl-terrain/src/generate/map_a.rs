//! `map-a`, the unstructured training map of the paper: circular platforms and
//! rectangular blocks of random size, placement and orientation whose heights
//! rise from 0.05 m to 0.6 m along the map's length (x), on mildly rough ground.
//!
//! Default size 32 m x 16 m at 0.05 m (640 x 320 samples): long enough for 12
//! height bands with room to walk between them, wide enough for climbs from
//! every direction, and small enough (205k cells) that one MuJoCo height field
//! serves thousands of environments and an evaluation sweep visits every
//! platform. Centres are drawn band by band along x so that every height is
//! present; clearance between footprints leaves corridors for the robot.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::grid::UnitGrid;
use super::roughness::add_uniform_roughness;
use super::{CELL_M, UNIT_M, part_rng, uniform};
use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

/// Configuration of `map-a`; every field has a documented default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapAConfig {
    /// Map length along x, the direction heights increase in, m. Range [8, 500].
    pub length_m: f64,
    /// Map width along y, m. Range [4, 500].
    pub width_m: f64,
    /// Obstacles to place (fewer if they do not fit). Range [1, 10000].
    pub obstacles: usize,
    /// Bands along x that obstacle centres are drawn from in turn, so every
    /// height is present. Range [1, 1000].
    pub bands: usize,
    /// Top height at the start and at the end of the map, m (paper: 0.05 to 0.6).
    pub height_range_m: [f64; 2],
    /// Fraction of circular platforms; the rest are rectangular blocks. Range [0, 1].
    pub circle_fraction: f64,
    /// Radius range of circular platforms, m.
    pub circle_radius_m: [f64; 2],
    /// Side length range of rectangular blocks, m.
    pub box_side_m: [f64; 2],
    /// Minimum free distance between the bounding circles of two obstacles, m.
    pub clearance_m: f64,
    /// Flat band along the map border kept free of obstacles, m.
    pub margin_m: f64,
    /// Ground roughness amplitude (added everywhere, as in Extreme Parkour), m. Range [0, 0.1].
    pub roughness_m: f64,
}

impl Default for MapAConfig {
    fn default() -> Self {
        Self {
            length_m: 32.0,
            width_m: 16.0,
            obstacles: 40,
            bands: 12,
            height_range_m: [0.05, 0.6],
            circle_fraction: 0.5,
            circle_radius_m: [0.6, 1.1],
            box_side_m: [1.0, 2.2],
            clearance_m: 0.9,
            margin_m: 1.5,
            roughness_m: 0.02,
        }
    }
}

impl MapAConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(TerrainError::field("map-a configuration", field, reason))
        };
        let in_range = |v: f64, lo: f64, hi: f64| v.is_finite() && v >= lo && v <= hi;
        if !in_range(self.length_m, 8.0, 500.0) {
            return bad(
                "length_m",
                format!("{} is outside the range [8, 500]", self.length_m),
            );
        }
        if !in_range(self.width_m, 4.0, 500.0) {
            return bad(
                "width_m",
                format!("{} is outside the range [4, 500]", self.width_m),
            );
        }
        if !(1..=10_000).contains(&self.obstacles) {
            return bad(
                "obstacles",
                format!("{} is outside the range [1, 10000]", self.obstacles),
            );
        }
        if !(1..=1000).contains(&self.bands) {
            return bad(
                "bands",
                format!("{} is outside the range [1, 1000]", self.bands),
            );
        }
        for (field, [lo, hi], max) in [
            ("height_range_m", self.height_range_m, 5.0),
            ("circle_radius_m", self.circle_radius_m, 20.0),
            ("box_side_m", self.box_side_m, 40.0),
        ] {
            if !(in_range(lo, 0.0, max) && in_range(hi, lo, max)) {
                return bad(
                    field,
                    format!("[{lo}, {hi}] must satisfy 0 <= lo <= hi <= {max}"),
                );
            }
        }
        for (field, [lo, _]) in [
            ("circle_radius_m", self.circle_radius_m),
            ("box_side_m", self.box_side_m),
        ] {
            if lo <= 0.0 {
                return bad(field, format!("obstacle sizes must be positive, got {lo}"));
            }
        }
        if !in_range(self.circle_fraction, 0.0, 1.0) {
            return bad(
                "circle_fraction",
                format!("{} is outside the range [0, 1]", self.circle_fraction),
            );
        }
        if !in_range(self.clearance_m, 0.0, 20.0) {
            return bad(
                "clearance_m",
                format!("{} is outside the range [0, 20]", self.clearance_m),
            );
        }
        if !in_range(self.margin_m, 0.0, self.width_m.min(self.length_m) / 4.0) {
            return bad(
                "margin_m",
                format!(
                    "{} is outside the range [0, min(length, width) / 4]",
                    self.margin_m
                ),
            );
        }
        if !in_range(self.roughness_m, 0.0, 0.1) {
            return bad(
                "roughness_m",
                format!("{} is outside the range [0, 0.1]", self.roughness_m),
            );
        }
        Ok(())
    }
}

/// Footprint of an obstacle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Footprint {
    /// A circular platform.
    Circle {
        /// Radius, m.
        radius_m: f32,
    },
    /// A rectangular block.
    Box {
        /// Side along the block's own x axis, m.
        size_x_m: f32,
        /// Side along the block's own y axis, m.
        size_y_m: f32,
        /// Rotation of the block's x axis from world x, rad.
        yaw_rad: f32,
    },
}

/// A platform or block of `map-a`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapAObstacle {
    /// Index in the list.
    pub id: usize,
    /// Shape and size.
    #[serde(flatten)]
    pub footprint: Footprint,
    /// Centre, world m.
    pub centre_m: [f32; 2],
    /// Height of the top above the nominal ground (0), m, before roughness.
    pub top_height_m: f32,
}

impl MapAObstacle {
    /// Radius of the smallest circle around the centre holding the footprint, m.
    pub fn bounding_radius_m(&self) -> f32 {
        match self.footprint {
            Footprint::Circle { radius_m } => radius_m,
            Footprint::Box {
                size_x_m, size_y_m, ..
            } => 0.5 * size_x_m.hypot(size_y_m),
        }
    }

    /// Radius of the largest circle around the centre inside the footprint, m.
    pub fn inner_radius_m(&self) -> f32 {
        match self.footprint {
            Footprint::Circle { radius_m } => radius_m,
            Footprint::Box {
                size_x_m, size_y_m, ..
            } => 0.5 * size_x_m.min(size_y_m),
        }
    }

    /// Whether a world point lies on the footprint.
    pub fn contains(&self, x_m: f32, y_m: f32) -> bool {
        let (dx, dy) = (x_m - self.centre_m[0], y_m - self.centre_m[1]);
        match self.footprint {
            Footprint::Circle { radius_m } => dx * dx + dy * dy <= radius_m * radius_m,
            Footprint::Box {
                size_x_m,
                size_y_m,
                yaw_rad,
            } => {
                let (s, c) = yaw_rad.sin_cos();
                let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
                u.abs() <= 0.5 * size_x_m && v.abs() <= 0.5 * size_y_m
            }
        }
    }
}

/// The generated `map-a`.
#[derive(Clone, Debug)]
pub struct MapA {
    /// Heights (origin at world (0, 0)).
    pub map: HeightMap,
    /// Platforms and blocks in placement order.
    pub obstacles: Vec<MapAObstacle>,
}

fn draw_footprint(cfg: &MapAConfig, rng: &mut impl Rng) -> Footprint {
    if rng.random::<f64>() < cfg.circle_fraction {
        Footprint::Circle {
            radius_m: uniform(rng, cfg.circle_radius_m[0], cfg.circle_radius_m[1]) as f32,
        }
    } else {
        Footprint::Box {
            size_x_m: uniform(rng, cfg.box_side_m[0], cfg.box_side_m[1]) as f32,
            size_y_m: uniform(rng, cfg.box_side_m[0], cfg.box_side_m[1]) as f32,
            yaw_rad: uniform(
                rng,
                -std::f64::consts::FRAC_PI_2,
                std::f64::consts::FRAC_PI_2,
            ) as f32,
        }
    }
}

/// Generates `map-a` for `seed`.
pub fn generate(cfg: &MapAConfig, seed: u64) -> Result<MapA> {
    cfg.validate()?;
    let mut rng = part_rng(seed, &[0xA]);
    let nx = (cfg.length_m / CELL_M).round() as usize;
    let ny = (cfg.width_m / CELL_M).round() as usize;
    let (len, wid) = ((nx - 1) as f64 * CELL_M, (ny - 1) as f64 * CELL_M);
    let band_w = (len - 2.0 * cfg.margin_m) / cfg.bands as f64;
    let [h0, h1] = cfg.height_range_m;

    let mut obstacles: Vec<MapAObstacle> = Vec::with_capacity(cfg.obstacles);
    for k in 0..cfg.obstacles {
        let band = k % cfg.bands;
        for _attempt in 0..200 {
            let footprint = draw_footprint(cfg, &mut rng);
            let mut ob = MapAObstacle {
                id: obstacles.len(),
                footprint,
                centre_m: [0.0, 0.0],
                top_height_m: 0.0,
            };
            let r = ob.bounding_radius_m() as f64;
            let (x_lo, x_hi) = (
                (cfg.margin_m + band as f64 * band_w).max(cfg.margin_m + r),
                (cfg.margin_m + (band + 1) as f64 * band_w).min(len - cfg.margin_m - r),
            );
            let (y_lo, y_hi) = (cfg.margin_m + r, wid - cfg.margin_m - r);
            if x_lo > x_hi || y_lo > y_hi {
                continue;
            }
            let (cx, cy) = (uniform(&mut rng, x_lo, x_hi), uniform(&mut rng, y_lo, y_hi));
            ob.centre_m = [cx as f32, cy as f32];
            let clear = obstacles.iter().all(|o| {
                let d = ((o.centre_m[0] - ob.centre_m[0]) as f64)
                    .hypot((o.centre_m[1] - ob.centre_m[1]) as f64);
                d >= r + o.bounding_radius_m() as f64 + cfg.clearance_m
            });
            if !clear {
                continue;
            }
            let t = ((cx - cfg.margin_m) / (len - 2.0 * cfg.margin_m)).clamp(0.0, 1.0);
            let units = ((h0 + (h1 - h0) * t) / UNIT_M).round();
            ob.top_height_m = (units * UNIT_M) as f32;
            obstacles.push(ob);
            break;
        }
    }

    let mut grid = UnitGrid::zeros(nx, ny);
    for ob in &obstacles {
        let units = (ob.top_height_m as f64 / UNIT_M).round() as i32;
        let r = ob.bounding_radius_m() as f64;
        let [cx, cy] = [ob.centre_m[0] as f64, ob.centre_m[1] as f64];
        let x0 = ((cx - r) / CELL_M).floor().max(0.0) as usize;
        let x1 = (((cx + r) / CELL_M).ceil() as usize).min(nx - 1);
        let y0 = ((cy - r) / CELL_M).floor().max(0.0) as usize;
        let y1 = (((cy + r) / CELL_M).ceil() as usize).min(ny - 1);
        for x in x0..=x1 {
            for y in y0..=y1 {
                if ob.contains((x as f64 * CELL_M) as f32, (y as f64 * CELL_M) as f32) {
                    grid.set(x, y, units);
                }
            }
        }
    }
    add_uniform_roughness(&mut grid, cfg.roughness_m, CELL_M, UNIT_M, 0.075, &mut rng);
    Ok(MapA {
        map: grid.to_heightmap(CELL_M, UNIT_M, [0.0, 0.0]),
        obstacles,
    })
}
