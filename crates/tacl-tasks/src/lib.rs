//! Tasks for tacl: waypoint trajectories `p0 .. pN` on a height map.
//!
//! * [`Trajectory`] and trajectory files ([`io`]);
//! * [`feasibility`]: the hard energy `E_hard` of the paper (off the map or in
//!   its border margin, segments too long or too short, waypoints on
//!   non-traversable cells) with named penalties;
//! * [`sampler`]: uniformly random feasible trajectories (RandST, and the
//!   source of evaluation rollouts).

#![warn(missing_docs)]

pub mod feasibility;
pub mod io;
pub mod rng_state;
pub mod sampler;

use serde::{Deserialize, Serialize};
use tacl_terrain::HeightMap;
use tacl_terrain::generate::hcl::HclTrajectory;

pub use feasibility::{FeasibilityConfig, HardEnergy};
pub use sampler::{RandomFeasibleSampler, SamplerConfig};

/// A waypoint trajectory in world metres: the robot starts at `p0` facing
/// `p1` and tracks `p1 .. pN` in order; segment `i` is `(p_i, p_i+1)`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Caller's id.
    pub id: u64,
    /// Waypoints `p0 .. pN`, world m.
    pub waypoints_m: Vec<[f32; 2]>,
    /// Terrain level (map-hcl trajectories), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<u32>,
}

impl Trajectory {
    /// Copies `other` into `self`, reusing the waypoint storage (environments
    /// take a new task at every reset without allocating).
    pub fn copy_from(&mut self, other: &Trajectory) {
        self.id = other.id;
        self.level = other.level;
        self.waypoints_m.clear();
        self.waypoints_m.extend_from_slice(&other.waypoints_m);
    }

    /// Checks the trajectory against `map`: at least 2 finite waypoints, all
    /// on the map; the error says which waypoint and why.
    pub fn check_on(&self, map: &HeightMap) -> std::result::Result<(), String> {
        check_waypoints(&self.waypoints_m, map)
    }

    /// Number of goals `N` (= segments): what the robot tracks after `p0`.
    pub fn num_goals(&self) -> usize {
        self.num_segments()
    }

    /// Number of segments `N`.
    pub fn num_segments(&self) -> usize {
        self.waypoints_m.len().saturating_sub(1)
    }

    /// Length of segment `i`, m.
    pub fn segment_length_m(&self, i: usize) -> f32 {
        let (a, b) = (self.waypoints_m[i], self.waypoints_m[i + 1]);
        (b[0] - a[0]).hypot(b[1] - a[1])
    }
}

impl From<&HclTrajectory> for Trajectory {
    /// A map-hcl lane as a task: its spawn, then its goals, with its level.
    fn from(h: &HclTrajectory) -> Self {
        Trajectory {
            id: h.id as u64,
            waypoints_m: h.path_m(),
            level: Some(h.level as u32),
        }
    }
}

/// Checks waypoints against `map`: at least 2, every one finite and on the
/// map; the error says which waypoint and why.
pub fn check_waypoints(
    waypoints_m: &[[f32; 2]],
    map: &HeightMap,
) -> std::result::Result<(), String> {
    if waypoints_m.len() < 2 {
        return Err(format!(
            "{} waypoints; at least 2 are needed",
            waypoints_m.len()
        ));
    }
    for (i, p) in waypoints_m.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(format!("waypoint {i} {p:?} is not finite"));
        }
        if !map.contains(p[0], p[1]) {
            let [ox, oy] = map.origin_m();
            let [ex, ey] = map.extent_m();
            return Err(format!(
                "waypoint {i} ({}, {}) is off the map (x {ox}..{}, y {oy}..{})",
                p[0],
                p[1],
                ox + ex,
                oy + ey
            ));
        }
    }
    Ok(())
}

/// Errors of the tasks crate.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// A trajectory file could not be read or is malformed.
    #[error("{path}: {reason}")]
    File {
        /// File concerned.
        path: std::path::PathBuf,
        /// What is wrong (with the trajectory index where there is one).
        reason: String,
    },
    /// A configuration field out of range.
    #[error("task configuration: field `{field}`: {reason}")]
    Config {
        /// Field name.
        field: String,
        /// What is wrong, with the range.
        reason: String,
    },
    /// No feasible trajectory could be drawn.
    #[error("no feasible trajectory found on this map after {attempts} attempts: {reason}")]
    Infeasible {
        /// Attempts made.
        attempts: usize,
        /// Why, in words.
        reason: String,
    },
}

/// Result alias of the tasks crate.
pub type Result<T, E = TaskError> = std::result::Result<T, E>;
