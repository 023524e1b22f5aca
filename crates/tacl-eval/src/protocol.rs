//! The evaluation protocols of the paper (TACL, section
//! "Evaluation"; docs/evaluation.md) and the construction of their trials. Every trial
//! is a trajectory in world metres with the labels its protocol groups by;
//! success is always trajectory-level (every waypoint reached).

use std::f32::consts::TAU;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tacl_terrain::generate::hcl::HclTrajectory;
use tacl_terrain::generate::map_a::MapAObstacle;
use tacl_terrain::{HeightMap, Mask};

use crate::error::{EvalError, Result};

/// The protocols, by their command-line names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Protocol {
    /// Climb-then-descend trajectories over every platform of map-a.
    MapAClimb,
    /// The top level of every map-hcl family on a test map of another seed.
    HclMax,
    /// Every level of every map-hcl family on the same test map: success
    /// against level (not in the paper; hcl-max at budgets too small for the
    /// top level).
    HclLevels,
    /// Step platforms of several heights approached from evenly spread directions.
    Approach,
    /// Uniformly random feasible trajectories on the run's map (the ablation).
    RandomFeasible,
}

impl Protocol {
    /// Every protocol.
    pub const ALL: [Protocol; 5] = [
        Protocol::MapAClimb,
        Protocol::HclMax,
        Protocol::HclLevels,
        Protocol::Approach,
        Protocol::RandomFeasible,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::MapAClimb => "map-a-climb",
            Protocol::HclMax => "hcl-max",
            Protocol::HclLevels => "hcl-levels",
            Protocol::Approach => "approach",
            Protocol::RandomFeasible => "random-feasible",
        }
    }

    /// Parses a command-line name; the error lists the valid ones.
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                EvalError::config(
                    "protocol",
                    format!(
                        "unknown protocol `{name}`; valid: {}",
                        Self::ALL.map(|p| p.name()).join(", ")
                    ),
                )
            })
    }
}

impl std::fmt::Display for Protocol {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Sizes of the protocols. The defaults are the paper's counts where it gives
/// them (50 trials per platform or sub-terrain, 1000 random trajectories).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProtocolConfig {
    /// map-a-climb: trials per platform (paper 50). Range [1, 10000].
    pub climb_trials_per_platform: usize,
    /// map-a-climb: distance of the first and last waypoint from the
    /// platform's edge, drawn uniformly per trial, m.
    pub climb_ground_distance_m: [f32; 2],
    /// map-a-climb: width of a height bin of the per-height table, m.
    pub height_bin_m: f32,
    /// hcl-max: rollouts per test sub-terrain (paper 50). Range [1, 10000].
    pub hcl_rollouts: usize,
    /// hcl-levels: rollouts per test sub-terrain, at every level (4 families
    /// x 10 levels x 8 sub-terrains at the reference size). Range [1, 10000].
    pub hcl_level_rollouts: usize,
    /// hcl-max and hcl-levels: seed of the test map (another seed than training; the run's
    /// map seed plus this offset).
    pub hcl_test_seed_offset: u64,
    /// approach: platform heights, m (paper: up to the training maximum 0.5 m).
    pub approach_heights_m: Vec<f32>,
    /// approach: directions, evenly spread over the full circle. Range [1, 360].
    pub approach_directions: usize,
    /// approach: trials per height and direction. Range [1, 10000].
    pub approach_trials: usize,
    /// approach: side of the square step platform, m.
    pub approach_platform_side_m: f32,
    /// approach: distance of the first and last waypoint from the platform
    /// centre, m (must exceed half the diagonal).
    pub approach_distance_m: f32,
    /// random-feasible: trajectories (paper 1000). Range [1, 100000].
    pub random_trials: usize,
    /// random-feasible: waypoints of a trajectory, the same for every run
    /// evaluated (a variant trained on longer tasks is then tried on the
    /// others' trajectories). Unset, each run's own
    /// `tasks.sampler.num_waypoints`. Range [2, 64].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub random_waypoints: Option<usize>,
    /// Every protocol: a trial's time limit, s, the same for every run
    /// evaluated (runs trained with other episode lengths, such as a variant
    /// with longer tasks, are then compared on equal terms). Unset, each
    /// run's own `env.episode.episode_length_s`. Range (0, 3600].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episode_length_s: Option<f64>,
}

impl Default for ProtocolConfig {
    fn default() -> Self {
        Self {
            climb_trials_per_platform: 50,
            climb_ground_distance_m: [0.4, 0.8],
            height_bin_m: 0.1,
            hcl_rollouts: 50,
            hcl_level_rollouts: 5,
            hcl_test_seed_offset: 1000,
            approach_heights_m: vec![0.1, 0.2, 0.3, 0.4, 0.5],
            approach_directions: 8,
            approach_trials: 10,
            approach_platform_side_m: 1.6,
            approach_distance_m: 1.8,
            random_trials: 1000,
            random_waypoints: None,
            episode_length_s: None,
        }
    }
}

impl ProtocolConfig {
    /// The environment a run's trials run in: the run's own (`env`), with
    /// this protocol's trial time limit where it sets one.
    pub fn trial_env(&self, mut env: tacl_sim::EnvConfig) -> tacl_sim::EnvConfig {
        if let Some(t) = self.episode_length_s {
            env.episode.episode_length_s = t;
        }
        env
    }

    /// Checks every field against its range.
    pub fn validate(&self) -> Result<()> {
        let count = |field: &str, v: usize, hi: usize| {
            if (1..=hi).contains(&v) {
                Ok(())
            } else {
                Err(EvalError::config(
                    field,
                    format!("{v} is out of range; the range is [1, {hi}]"),
                ))
            }
        };
        count(
            "climb_trials_per_platform",
            self.climb_trials_per_platform,
            10_000,
        )?;
        count("hcl_rollouts", self.hcl_rollouts, 10_000)?;
        count("hcl_level_rollouts", self.hcl_level_rollouts, 10_000)?;
        count("approach_directions", self.approach_directions, 360)?;
        count("approach_trials", self.approach_trials, 10_000)?;
        count("random_trials", self.random_trials, 100_000)?;
        if let Some(n) = self.random_waypoints
            && !(2..=64).contains(&n)
        {
            return Err(EvalError::config(
                "random_waypoints",
                format!("{n} is out of range; the range is [2, 64]"),
            ));
        }
        if let Some(t) = self.episode_length_s
            && !(t > 0.0 && t <= 3600.0)
        {
            return Err(EvalError::config(
                "episode_length_s",
                format!("{t} is out of range; the range is (0, 3600] s"),
            ));
        }
        let [a, b] = self.climb_ground_distance_m;
        if !(a > 0.0 && b >= a && b <= 3.0) {
            return Err(EvalError::config(
                "climb_ground_distance_m",
                format!("[{a}, {b}]: need 0 < lo <= hi <= 3 m"),
            ));
        }
        if !(self.height_bin_m > 0.0 && self.height_bin_m <= 1.0) {
            return Err(EvalError::config(
                "height_bin_m",
                format!(
                    "{} is out of range; the range is (0, 1] m",
                    self.height_bin_m
                ),
            ));
        }
        if self.approach_heights_m.is_empty()
            || self
                .approach_heights_m
                .iter()
                .any(|h| !(0.0..=1.5).contains(h))
        {
            return Err(EvalError::config(
                "approach_heights_m",
                format!(
                    "{:?}: need at least one height, each in [0, 1.5] m",
                    self.approach_heights_m
                ),
            ));
        }
        let s = self.approach_platform_side_m;
        if !(0.5..=5.0).contains(&s) {
            return Err(EvalError::config(
                "approach_platform_side_m",
                format!("{s} is out of range; the range is [0.5, 5] m"),
            ));
        }
        let half_diag = s * std::f32::consts::FRAC_1_SQRT_2;
        if !(self.approach_distance_m > half_diag + 0.2 && self.approach_distance_m <= 4.0) {
            return Err(EvalError::config(
                "approach_distance_m",
                format!(
                    "{} is out of range; the range is ({:.2}, 4] m (half the platform's diagonal + 0.2 m)",
                    self.approach_distance_m,
                    half_diag + 0.2
                ),
            ));
        }
        Ok(())
    }
}

/// What a trial is grouped by.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialLabels {
    /// Platform index (map-a-climb) or platform height index (approach).
    pub platform: Option<usize>,
    /// Platform height, m.
    pub height_m: Option<f32>,
    /// Obstacle family (hcl-max, hcl-levels).
    pub family: Option<String>,
    /// Difficulty level, 0-based (hcl-max, hcl-levels).
    pub level: Option<usize>,
    /// Approach direction, degrees in [0, 360).
    pub direction_deg: Option<f32>,
}

/// One trial: a trajectory (world m, start first) and its labels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// Waypoints, the start first.
    pub waypoints_m: Vec<[f32; 2]>,
    /// Grouping labels.
    pub labels: TrialLabels,
}

/// Distance from `c` along unit `u` to where `ob` ends, m (stepped at 1 cm).
fn edge_distance_m(ob: &MapAObstacle, u: [f32; 2]) -> f32 {
    let mut d = 0.0;
    while ob.contains(ob.centre_m[0] + d * u[0], ob.centre_m[1] + d * u[1]) && d < 10.0 {
        d += 0.01;
    }
    d
}

/// Whether `p` is open ground for a climb trial: on the map inside `margin_m`,
/// traversable, and on no obstacle.
fn on_ground(
    map: &HeightMap,
    trav: &Mask,
    obstacles: &[MapAObstacle],
    p: [f32; 2],
    margin_m: f32,
) -> bool {
    let [ox, oy] = map.origin_m();
    let [ex, ey] = map.extent_m();
    p[0] >= ox + margin_m
        && p[1] >= oy + margin_m
        && p[0] <= ox + ex - margin_m
        && p[1] <= oy + ey - margin_m
        && trav.at_world(map, p[0], p[1])
        && obstacles.iter().all(|o| !o.contains(p[0], p[1]))
}

/// map-a-climb: for every obstacle, `cfg.climb_trials_per_platform` trajectories
/// ground -> top -> ground beyond, in a uniformly random direction through the
/// platform, the end points `climb_ground_distance_m` off its edge on open
/// ground. A platform with no valid direction in 200 draws gets no trials.
pub fn map_a_climb(
    map: &HeightMap,
    traversable: &Mask,
    obstacles: &[MapAObstacle],
    cfg: &ProtocolConfig,
    seed: u64,
) -> Vec<Trial> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let [g0, g1] = cfg.climb_ground_distance_m;
    let mut out = Vec::new();
    for ob in obstacles {
        let mut made = 0;
        for _ in 0..200 * cfg.climb_trials_per_platform {
            if made == cfg.climb_trials_per_platform {
                break;
            }
            let a = rng.random_range(0.0..TAU);
            let u = [a.cos(), a.sin()];
            let back = edge_distance_m(ob, [-u[0], -u[1]]) + rng.random_range(g0..=g1);
            let fwd = edge_distance_m(ob, u) + rng.random_range(g0..=g1);
            let c = ob.centre_m;
            let start = [c[0] - back * u[0], c[1] - back * u[1]];
            let end = [c[0] + fwd * u[0], c[1] + fwd * u[1]];
            if !on_ground(map, traversable, obstacles, start, 0.5)
                || !on_ground(map, traversable, obstacles, end, 0.5)
            {
                continue;
            }
            out.push(Trial {
                waypoints_m: vec![start, c, end],
                labels: TrialLabels {
                    platform: Some(ob.id),
                    height_m: Some(ob.top_height_m),
                    direction_deg: Some(a.to_degrees()),
                    family: None,
                    level: None,
                },
            });
            made += 1;
        }
    }
    out
}

/// hcl-max: the predefined trajectory (spawn, then its 8 goals) of every
/// sub-terrain of the top level of each family, `cfg.hcl_rollouts` times.
pub fn hcl_max(trajectories: &[HclTrajectory], cfg: &ProtocolConfig) -> Vec<Trial> {
    let top = trajectories.iter().map(|t| t.level).max().unwrap_or(0);
    hcl_trials(
        trajectories.iter().filter(|t| t.level == top),
        cfg.hcl_rollouts,
    )
}

/// hcl-levels: the predefined trajectory of every sub-terrain of every level,
/// `cfg.hcl_level_rollouts` times.
pub fn hcl_levels(trajectories: &[HclTrajectory], cfg: &ProtocolConfig) -> Vec<Trial> {
    hcl_trials(trajectories.iter(), cfg.hcl_level_rollouts)
}

/// `rollouts` trials of each trajectory, labelled with its family and level.
fn hcl_trials<'a>(
    trajectories: impl Iterator<Item = &'a HclTrajectory>,
    rollouts: usize,
) -> Vec<Trial> {
    let mut out = Vec::new();
    for t in trajectories {
        let w = t.path_m();
        for _ in 0..rollouts {
            out.push(Trial {
                waypoints_m: w.clone(),
                labels: TrialLabels {
                    family: Some(t.family.name().to_string()),
                    level: Some(t.level),
                    ..Default::default()
                },
            });
        }
    }
    out
}

/// The approach map: flat ground with one square step platform per height,
/// spaced along x, each `approach_platform_side_m` wide.
pub struct ApproachMap {
    /// Heights.
    pub map: HeightMap,
    /// Centre of each platform, world m, in the order of `approach_heights_m`.
    pub centres_m: Vec<[f32; 2]>,
}

/// Builds the approach map of `cfg` (cells of `cell_m`).
pub fn approach_map(cfg: &ProtocolConfig, cell_m: f32) -> Result<ApproachMap> {
    let spacing = 2.0 * cfg.approach_distance_m + 3.0;
    let n = cfg.approach_heights_m.len();
    let (len, wid) = (spacing * n as f32, spacing);
    let nx = (len / cell_m).round() as usize + 1;
    let ny = (wid / cell_m).round() as usize + 1;
    let centres_m: Vec<[f32; 2]> = (0..n)
        .map(|k| [spacing * (k as f32 + 0.5), 0.5 * wid])
        .collect();
    let half = 0.5 * cfg.approach_platform_side_m;
    let mut h = vec![0.0f32; nx * ny];
    for iy in 0..ny {
        for ix in 0..nx {
            let (x, y) = (ix as f32 * cell_m, iy as f32 * cell_m);
            for (c, &ht) in centres_m.iter().zip(&cfg.approach_heights_m) {
                if (x - c[0]).abs() <= half && (y - c[1]).abs() <= half {
                    h[iy * nx + ix] = ht;
                }
            }
        }
    }
    Ok(ApproachMap {
        map: HeightMap::new("approach map", nx, ny, cell_m, [0.0, 0.0], h)?,
        centres_m,
    })
}

/// The approach directions of `cfg`, rad: `2 pi k / n`.
pub fn approach_directions_rad(cfg: &ProtocolConfig) -> Vec<f32> {
    let n = cfg.approach_directions;
    (0..n).map(|k| TAU * k as f32 / n as f32).collect()
}

/// approach: for every platform and direction `theta`, `approach_trials`
/// trajectories from `approach_distance_m` before the centre (coming from
/// `theta + pi`, heading `theta`), over the top, to the same distance beyond.
pub fn approach(m: &ApproachMap, cfg: &ProtocolConfig) -> Vec<Trial> {
    let d = cfg.approach_distance_m;
    let mut out = Vec::new();
    for (k, (c, &h)) in m.centres_m.iter().zip(&cfg.approach_heights_m).enumerate() {
        for a in approach_directions_rad(cfg) {
            let u = [a.cos(), a.sin()];
            let w = vec![
                [c[0] - d * u[0], c[1] - d * u[1]],
                *c,
                [c[0] + d * u[0], c[1] + d * u[1]],
            ];
            for _ in 0..cfg.approach_trials {
                out.push(Trial {
                    waypoints_m: w.clone(),
                    labels: TrialLabels {
                        platform: Some(k),
                        height_m: Some(h),
                        direction_deg: Some(a.to_degrees()),
                        family: None,
                        level: None,
                    },
                });
            }
        }
    }
    out
}
