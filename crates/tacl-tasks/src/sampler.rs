//! Uniformly random feasible trajectories: RandST's training tasks and the
//! curriculum's evaluation rollouts.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::feasibility::HardEnergy;
use crate::{Result, TaskError, Trajectory};

/// How random trajectories are drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplerConfig {
    /// Waypoints per trajectory, `N + 1` (default 5: four segments, which fit a
    /// 20 s episode at the slower commands). Range [2, 64].
    pub num_waypoints: usize,
    /// Tries for the next waypoint before the trajectory starts over. Range [1, 10000].
    pub tries_per_waypoint: usize,
    /// Whole-trajectory restarts before giving up. Range [1, 100000].
    pub max_restarts: usize,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        Self {
            num_waypoints: 5,
            tries_per_waypoint: 50,
            max_restarts: 1000,
        }
    }
}

/// Draws trajectories whose start is uniform over the traversable cells and
/// whose every next waypoint is at a uniform heading and a uniform length
/// within the segment limits, accepting only feasible waypoints (`E_hard = 0`).
pub struct RandomFeasibleSampler {
    energy: HardEnergy,
    cfg: SamplerConfig,
    starts: Vec<[f32; 2]>,
    next_id: u64,
}

impl RandomFeasibleSampler {
    /// A sampler under `energy`'s map, mask and limits.
    pub fn new(energy: HardEnergy, cfg: SamplerConfig) -> Result<Self> {
        if !(2..=64).contains(&cfg.num_waypoints) {
            return Err(TaskError::Config {
                field: "num_waypoints".into(),
                reason: format!("{} is outside the range [2, 64]", cfg.num_waypoints),
            });
        }
        if cfg.tries_per_waypoint == 0 || cfg.max_restarts == 0 {
            return Err(TaskError::Config {
                field: "tries_per_waypoint".into(),
                reason: "tries and restarts must be at least 1".into(),
            });
        }
        let map = energy.map();
        let starts: Vec<[f32; 2]> = (0..map.ny())
            .flat_map(|iy| (0..map.nx()).map(move |ix| (ix, iy)))
            .map(|(ix, iy)| map.world_of(ix, iy))
            .filter(|&p| energy.waypoint(p) == 0.0)
            .collect();
        if starts.is_empty() {
            return Err(TaskError::Infeasible {
                attempts: 0,
                reason: "the map has no feasible waypoint cell".into(),
            });
        }
        Ok(Self {
            energy,
            cfg,
            starts,
            next_id: 0,
        })
    }

    /// The feasibility rule.
    pub fn energy(&self) -> &HardEnergy {
        &self.energy
    }

    /// Fraction of the map's cells that may hold a waypoint.
    pub fn feasible_cells(&self) -> usize {
        self.starts.len()
    }

    /// Draws one feasible trajectory.
    pub fn sample(&mut self, rng: &mut impl Rng) -> Result<Trajectory> {
        let lim = self.energy.config().clone();
        let mut w = Vec::with_capacity(self.cfg.num_waypoints);
        for _ in 0..self.cfg.max_restarts {
            w.clear();
            w.push(self.starts[rng.random_range(0..self.starts.len())]);
            while w.len() < self.cfg.num_waypoints {
                let last = *w.last().expect("start pushed");
                let mut placed = false;
                for _ in 0..self.cfg.tries_per_waypoint {
                    let a = rng.random_range(0.0..std::f32::consts::TAU);
                    let l = rng.random_range(lim.min_segment_m..=lim.max_segment_m);
                    let p = [last[0] + l * a.cos(), last[1] + l * a.sin()];
                    if self.energy.waypoint(p) == 0.0
                        && self.energy.segment((p[0] - last[0]).hypot(p[1] - last[1])) == 0.0
                    {
                        w.push(p);
                        placed = true;
                        break;
                    }
                }
                if !placed {
                    break;
                }
            }
            if w.len() == self.cfg.num_waypoints {
                let id = self.next_id;
                self.next_id += 1;
                return Ok(Trajectory {
                    id,
                    waypoints_m: w,
                    level: None,
                });
            }
        }
        Err(TaskError::Infeasible {
            attempts: self.cfg.max_restarts,
            reason: format!(
                "no chain of {} waypoints with segments of {}-{} m",
                self.cfg.num_waypoints, lim.min_segment_m, lim.max_segment_m
            ),
        })
    }
}
