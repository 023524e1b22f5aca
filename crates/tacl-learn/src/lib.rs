//! Learning for tacl: PPO (rsl_rl style, as modified by Extreme Parkour) on
//! libtorch through `tch`. It knows nothing of the simulator: it sees flat
//! observation, action, reward and done arrays.
//!
//! * [`modules`]: the asymmetric actor-critic;
//! * [`storage`]: rollout storage, time-out bootstrap and GAE;
//! * [`ppo`]: the update;
//! * [`student`]: the depth student's encoder and DAgger loss (stage 2);
//! * [`denormal`]: flushing denormal floats to zero;
//! * [`kernels`]: which CPU kernels libtorch runs, and the portable ones.

#![warn(missing_docs)]

pub mod bench;
pub mod denormal;
pub mod error;
pub mod export;
pub mod export_student;
pub mod kernels;
pub mod modules;
mod onnx_graph;
pub mod optim;
pub mod ppo;
pub mod storage;
pub mod student;

pub use error::{LearnError, Result};
pub use kernels::{CpuKernels, CpuRecord};
pub use modules::{ActorCritic, Estimator, ObsLayout, PolicyConfig};
pub use ppo::{Ppo, PpoConfig, UpdateStats, load_weights, read_checked};
pub use storage::{RolloutStorage, Transition};
/// Re-export of the framework, so dependants use the same version.
pub use tch;

/// The libtorch this crate was built against (its torch wheel's version).
pub const LIBTORCH_VERSION: &str = env!("TACL_LIBTORCH_VERSION");
