//! Simulation for tacl: the Unitree Go2 in MuJoCo on any height map, many
//! environments in parallel, following waypoint trajectories as in the Extreme
//! Parkour teacher task.
//!
//! * [`robot`]: the Go2 MJCF and the robot-on-terrain model;
//! * [`env`]: the vectorised environment [`VecEnv`];
//! * [`obs`] (in `env`), [`rewards`]: the observation layout and its
//!   assembly, and the named reward terms;
//! * [`config`]: every setting, TOML, with the reference's defaults;
//! * [`task`]: where the trajectories come from;
//! * [`camera`]: the student's depth camera (rays against the height map
//!   and the robot's geoms, Extreme Parkour's image pipeline);
//! * [`bench`]: the simulator benchmark.

#![warn(missing_docs)]

pub mod bench;
pub mod camera;
pub mod config;
pub mod env;
pub mod error;
pub mod math;
pub mod mjcf_terrain;
pub mod rewards;
pub mod robot;
pub mod task;

/// The most worker threads any command takes (`runner.num_threads`,
/// `--threads`): more than a large machine has cores, and few enough that a
/// thread pool and libtorch's OpenMP team still start.
pub const MAX_THREADS: usize = 256;

/// The most environments one [`VecEnv`] holds (`runner.num_envs`, `--envs`).
pub const MAX_ENVS: usize = 65_536;

pub use config::EnvConfig;
pub use env::{
    EnvSnapshot, EpisodeInfo, OneEnv, SegmentEnd, SegmentOutcome, VecEnv, obs, waypoint_completion,
};
pub use error::{Result, SimError};
pub use robot::RobotSpec;
pub use task::{FixedTasks, TaskSource, Trajectory};
