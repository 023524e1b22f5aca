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
pub mod sampler;

use serde::{Deserialize, Serialize};

pub use feasibility::{FeasibilityConfig, HardEnergy};
pub use sampler::{RandomFeasibleSampler, SamplerConfig};

/// A waypoint trajectory in world metres: the robot starts at `p0` facing
/// `p1` and tracks `p1 .. pN` in order; segment `i` is `(p_i, p_i+1)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
