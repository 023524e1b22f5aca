//! The Extreme Parkour curriculum map, `map-hcl` (reference section 1): four
//! obstacle families (stepping stones, hurdles, steps, gaps) x 10 difficulty
//! levels x 8 instances, each sub-terrain 18 m x 4 m with its start platform,
//! pads, roughness and predefined 8-waypoint trajectory.
//!
//! Layout: level `i` is the row along x (sub-terrain x in `[18 i, 18 i + 18)`),
//! column `j` along y (`[4 j, 4 j + 4)`); columns 0-7 are stones, 8-15 hurdles,
//! 16-23 steps, 24-31 gaps (Extreme Parkour's order without `parkour_flat`). A
//! 5 m flat border surrounds the map, so sample (0, 0) is at world (-5, -5).
//!
//! Choices on the reference's quirks (section 7): obstacle extents keep the
//! `2 * (n // 2)` cell counts (7.3), pads are 2 cells (7.5), roughness is added
//! everywhere including obstacle tops and pits (7.6), and the stones' final goal
//! is not clipped (as in the reference). Draws come from our own seeded
//! generator, so the distributions match the reference but not numpy's draws.
//!
//! One choice beyond section 7: stepping stones may overlap the start platform
//! and each other (negative x gaps, the 1.6 m last stone), which can leave a
//! goal on or right beside a cliff edge between two stones. Such a goal is
//! moved to the nearest traversable cell within `goal_snap_radius_m` (0.3 m,
//! inside the 0.2 m + reach tolerance of goal detection), and the shift is
//! recorded per goal in `goal_shift_m`. On seeds 1-4 this moves under 1 % of the
//! goals, all on stepping-stone sub-terrains of level 5 and up.

pub mod gap;
pub mod hurdle;
pub mod parkour;
pub mod step;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::grid::UnitGrid;
use super::roughness::add_uniform_roughness;
use super::{CELL_M, UNIT_M, part_rng, uniform};
use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;
use crate::layers::{TerrainLayers, TraversabilityConfig};

/// Sub-terrain length along x, cells (18 m).
pub const SUB_NX: usize = 360;
/// Sub-terrain width along y, cells (4 m).
pub const SUB_NY: usize = 80;
/// Centre line of a sub-terrain, cells.
pub const MID_Y: i32 = 40;
/// Start platform length, cells (2.5 m).
pub const PLATFORM_LEN: i32 = 50;
/// Edge pads set to height 0 on every side of a sub-terrain, cells (0.1 m).
pub const PAD_CELLS: i32 = 2;
/// Spawn point inside a sub-terrain, m (1 m into the platform, centred).
pub const SPAWN_IN_SUB_M: [f64; 2] = [1.0, 2.0];

/// An obstacle family of the curriculum map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// Tilted stepping stones over a pit (`parkour_terrain`).
    Parkour,
    /// Hurdles (`parkour_hurdle_terrain`).
    Hurdle,
    /// Three steps up and three down (`parkour_step_terrain`).
    Step,
    /// Gaps between narrow platforms (`parkour_gap_terrain`).
    Gap,
}

impl Family {
    /// All families in column order.
    pub const ALL: [Family; 4] = [Family::Parkour, Family::Hurdle, Family::Step, Family::Gap];

    /// Name in files.
    pub fn name(self) -> &'static str {
        match self {
            Family::Parkour => "parkour",
            Family::Hurdle => "hurdle",
            Family::Step => "step",
            Family::Gap => "gap",
        }
    }
}

/// An obstacle as written into a sub-terrain, in sub-terrain cells.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct HclObstacle {
    /// `[start, end)` along x.
    pub x_cells: [i32; 2],
    /// `[start, end)` along y.
    pub y_cells: [i32; 2],
    /// Lowest and highest height written, units of 0.005 m (before roughness).
    pub units: [i32; 2],
}

/// The reference's final-goal clip: past the sub-terrain end, the goal moves to
/// 0.5 m before it (cell 351).
pub(crate) fn clip_final_x(x: i32, clip: bool) -> i32 {
    if clip && x > SUB_NX as i32 {
        SUB_NX as i32 - py_floor_div(0.5, CELL_M)
    } else {
        x
    }
}

fn py_floor_div(a: f64, b: f64) -> i32 {
    (a / b).floor() as i32
}

/// One generated sub-terrain.
#[derive(Clone, Debug)]
pub struct SubTerrain {
    /// Heights in units, 360 x 80, x-major.
    pub grid: UnitGrid,
    /// The 8 goals, sub-terrain cells `[x, y]`.
    pub goals_cells: [[i32; 2]; 8],
    /// Obstacles in the order written.
    pub obstacles: Vec<HclObstacle>,
    /// Roughness amplitude drawn for this sub-terrain, m.
    pub roughness_m: f64,
}

/// Generates the sub-terrain of `family` at difficulty `d` in `[0, 1]`.
/// `roughness_m` is the range of the per-sub-terrain roughness amplitude.
pub fn generate_sub_terrain(
    family: Family,
    d: f64,
    roughness_m: [f64; 2],
    rng: &mut impl rand::Rng,
) -> SubTerrain {
    let (mut grid, goals_cells, obstacles) = match family {
        Family::Parkour => parkour::generate(&parkour::ParkourParams::for_difficulty(d), rng),
        Family::Hurdle => hurdle::generate(&hurdle::HurdleParams::for_difficulty(d), rng),
        Family::Step => step::generate(&step::StepParams::for_difficulty(d), rng),
        Family::Gap => gap::generate(&gap::GapParams::for_difficulty(d), rng),
    };
    let (nx, ny) = (SUB_NX as i32, SUB_NY as i32);
    grid.fill(0, PAD_CELLS, 0, ny, 0);
    grid.fill(nx - PAD_CELLS, nx, 0, ny, 0);
    grid.fill(0, nx, 0, PAD_CELLS, 0);
    grid.fill(0, nx, ny - PAD_CELLS, ny, 0);
    // Roughness last, so its draws never shift the obstacle geometry.
    let amp = if roughness_m[1] > roughness_m[0] {
        uniform(rng, roughness_m[0], roughness_m[1])
    } else {
        roughness_m[0]
    };
    add_uniform_roughness(&mut grid, amp, CELL_M, UNIT_M, 0.075, rng);
    SubTerrain {
        grid,
        goals_cells,
        obstacles,
        roughness_m: amp,
    }
}

/// Configuration of the curriculum map; the defaults are the reference's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HclConfig {
    /// Difficulty levels (rows along x); level `i` has difficulty `i / (levels - 1)`. Range [2, 20].
    pub levels: usize,
    /// Instances (columns) per family and level. Range [1, 32].
    pub instances: usize,
    /// Families in column order (each gets `instances` columns).
    pub families: Vec<Family>,
    /// Flat border around the map, m (reference 5 m). Range [0, 20].
    pub border_m: f64,
    /// Range of the roughness amplitude drawn per sub-terrain, m (reference
    /// [0.02, 0.06]; evaluation uses [0.02, 0.02]). Each in [0, 0.2], lo <= hi.
    pub roughness_m: [f64; 2],
    /// A goal on a non-traversable cell moves to the nearest traversable cell
    /// within this distance, m. Range [0, 1]; 0 keeps every goal where the
    /// reference puts it.
    pub goal_snap_radius_m: f64,
}

impl Default for HclConfig {
    fn default() -> Self {
        Self {
            levels: 10,
            instances: 8,
            families: Family::ALL.to_vec(),
            border_m: 5.0,
            roughness_m: [0.02, 0.06],
            goal_snap_radius_m: 0.3,
        }
    }
}

impl HclConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(TerrainError::field("map-hcl configuration", field, reason))
        };
        if !(2..=20).contains(&self.levels) {
            return bad(
                "levels",
                format!("{} is outside the range [2, 20]", self.levels),
            );
        }
        if !(1..=32).contains(&self.instances) {
            return bad(
                "instances",
                format!("{} is outside the range [1, 32]", self.instances),
            );
        }
        if self.families.is_empty() {
            return bad("families", "at least one family is needed".into());
        }
        if !(self.border_m.is_finite() && (0.0..=20.0).contains(&self.border_m)) {
            return bad(
                "border_m",
                format!("{} is outside the range [0, 20]", self.border_m),
            );
        }
        let [lo, hi] = self.roughness_m;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= 0.2) {
            return bad(
                "roughness_m",
                format!("[{lo}, {hi}] must satisfy 0 <= lo <= hi <= 0.2"),
            );
        }
        if !(self.goal_snap_radius_m.is_finite() && (0.0..=1.0).contains(&self.goal_snap_radius_m))
        {
            return bad(
                "goal_snap_radius_m",
                format!("{} is outside the range [0, 1]", self.goal_snap_radius_m),
            );
        }
        Ok(())
    }
}

/// A predefined trajectory of the curriculum map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HclTrajectory {
    /// Index in the list (level-major: `level * columns + column`).
    pub id: usize,
    /// Obstacle family.
    pub family: Family,
    /// Difficulty level, 0-based.
    pub level: usize,
    /// Instance within its family and level, 0-based.
    pub instance: usize,
    /// Column of the sub-terrain on the map.
    pub column: usize,
    /// Where the robot spawns (facing +x), world m.
    pub spawn_m: [f32; 2],
    /// The 8 goals in order, world m. As a task, the trajectory is
    /// `[spawn, goal 0, ..., goal 7]`.
    pub waypoints_m: Vec<[f32; 2]>,
    /// How far each goal was moved off a non-traversable cell, m (0 = where the
    /// reference generator put it).
    pub goal_shift_m: Vec<f32>,
    /// World origin of the sub-terrain (its corner), m.
    pub sub_terrain_origin_m: [f32; 2],
    /// Obstacles as written, in sub-terrain cells.
    pub obstacles: Vec<HclObstacle>,
}

impl HclTrajectory {
    /// The lane as a task: `[spawn, goal 0, ..., goal 7]`, world m.
    pub fn path_m(&self) -> Vec<[f32; 2]> {
        let mut w = Vec::with_capacity(self.waypoints_m.len() + 1);
        w.push(self.spawn_m);
        w.extend(&self.waypoints_m);
        w
    }
}

/// The generated curriculum map.
#[derive(Clone, Debug)]
pub struct HclMap {
    /// Heights.
    pub map: HeightMap,
    /// One predefined trajectory per sub-terrain.
    pub trajectories: Vec<HclTrajectory>,
}

/// Moves `p` to the nearest traversable sample within `radius_m`; returns the
/// new point and the shift (0 when `p` already is traversable or nothing is).
fn snap_to_traversable(
    map: &HeightMap,
    layers: &TerrainLayers,
    p: [f32; 2],
    radius_m: f64,
) -> ([f32; 2], f32) {
    let Some((ix, iy)) = map.nearest_cell(p[0], p[1]) else {
        return (p, 0.0);
    };
    if layers.traversable.get(ix, iy) {
        return (p, 0.0);
    }
    let r = (radius_m / map.cell_m() as f64).floor() as i64;
    let mut best: Option<(i64, usize, usize)> = None;
    for dy in -r..=r {
        for dx in -r..=r {
            let d2 = dx * dx + dy * dy;
            let (x, y) = (ix as i64 + dx, iy as i64 + dy);
            if d2 > r * r || x < 0 || y < 0 || x >= map.nx() as i64 || y >= map.ny() as i64 {
                continue;
            }
            if layers.traversable.get(x as usize, y as usize) && best.is_none_or(|b| d2 < b.0) {
                best = Some((d2, x as usize, y as usize));
            }
        }
    }
    match best {
        Some((d2, x, y)) => (map.world_of(x, y), (d2 as f32).sqrt() * map.cell_m()),
        None => (p, 0.0),
    }
}

/// Generates the curriculum map for `seed`; `trav` is the traversability rule
/// the predefined goals are checked against.
pub fn generate(cfg: &HclConfig, trav: &TraversabilityConfig, seed: u64) -> Result<HclMap> {
    cfg.validate()?;
    trav.validate()?;
    let cols = cfg.families.len() * cfg.instances;
    let border = (cfg.border_m / CELL_M).round() as usize;
    let (nx, ny) = (cfg.levels * SUB_NX + 2 * border, cols * SUB_NY + 2 * border);
    let subs: Vec<(usize, usize, Family, usize, SubTerrain)> = (0..cfg.levels * cols)
        .into_par_iter()
        .map(|k| {
            let (level, col) = (k / cols, k % cols);
            let family = cfg.families[col / cfg.instances];
            let instance = col % cfg.instances;
            let d = level as f64 / (cfg.levels - 1) as f64;
            let fam_idx = Family::ALL.iter().position(|&f| f == family).unwrap() as u64;
            let mut rng = part_rng(seed, &[fam_idx, level as u64, instance as u64]);
            (
                level,
                col,
                family,
                instance,
                generate_sub_terrain(family, d, cfg.roughness_m, &mut rng),
            )
        })
        .collect();
    let mut full = UnitGrid::zeros(nx, ny);
    let mut trajectories = Vec::with_capacity(subs.len());
    for (id, (level, col, family, instance, sub)) in subs.into_iter().enumerate() {
        full.blit(&sub.grid, border + level * SUB_NX, border + col * SUB_NY);
        let ox = level as f64 * SUB_NX as f64 * CELL_M;
        let oy = col as f64 * SUB_NY as f64 * CELL_M;
        let world = |c: [i32; 2]| {
            [
                (ox + c[0] as f64 * CELL_M) as f32,
                (oy + c[1] as f64 * CELL_M) as f32,
            ]
        };
        trajectories.push(HclTrajectory {
            id,
            family,
            level,
            instance,
            column: col,
            spawn_m: [
                (ox + SPAWN_IN_SUB_M[0]) as f32,
                (oy + SPAWN_IN_SUB_M[1]) as f32,
            ],
            waypoints_m: sub.goals_cells.iter().map(|&c| world(c)).collect(),
            goal_shift_m: vec![0.0; 8],
            sub_terrain_origin_m: [ox as f32, oy as f32],
            obstacles: sub.obstacles,
        });
    }
    let origin = -(border as f64 * CELL_M) as f32;
    let map = full.to_heightmap(CELL_M, UNIT_M, [origin, origin]);
    if cfg.goal_snap_radius_m > 0.0 {
        let layers = TerrainLayers::compute(&map, trav)?;
        for t in &mut trajectories {
            for (p, shift) in t.waypoints_m.iter_mut().zip(&mut t.goal_shift_m) {
                (*p, *shift) = snap_to_traversable(&map, &layers, *p, cfg.goal_snap_radius_m);
            }
        }
    }
    Ok(HclMap { map, trajectories })
}
