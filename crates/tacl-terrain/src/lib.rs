//! Terrain for tacl: the bottom of the dependency graph.
//!
//! * [`HeightMap`]: heights in metres on a regular grid, O(1) lookup, bilinear
//!   sampling and the Extreme Parkour height-scan lookup;
//! * [`io`]: 16-bit PNG and `.npy` files with a JSON sidecar, written atomically;
//! * [`layers`]: cliff edges, pits and the traversable-waypoint mask;
//! * [`generate`]: the seeded map generators `map-a` and `map-hcl`;
//! * [`preview`]: shaded-relief pictures with waypoints;
//! * [`raycast`]: rays against the surface as MuJoCo's height field has it.

#![warn(missing_docs)]

pub mod error;
pub mod generate;
pub mod heightmap;
pub mod io;
pub mod layers;
pub mod preview;
pub mod range;
pub mod raycast;

pub use error::{Result, TerrainError};
pub use generate::Preset;
pub use heightmap::HeightMap;
pub use layers::{Mask, TerrainLayers, TraversabilityConfig};
