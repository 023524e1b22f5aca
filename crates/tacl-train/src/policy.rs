//! The learner of a run: the simulator's teacher observation layout handed to
//! the learner, and the PPO learner built for a run's configuration.

use tacl_learn::tch::Device;
use tacl_learn::{ObsLayout, Ppo};
use tacl_sim::robot::NUM_JOINTS;

use crate::config::TrainConfig;
use crate::error::Result;

/// The teacher observation as the simulator lays it out (tacl-sim's `obs`).
pub fn obs_layout() -> ObsLayout {
    crate::config::teacher_obs_layout()
}

/// The PPO learner of `cfg` on `device`: the teacher observation, the Go2's
/// joints, the configured networks (initialised from libtorch's generator).
pub fn new_learner(cfg: &TrainConfig, device: Device) -> Result<Ppo> {
    Ok(Ppo::new(
        obs_layout(),
        NUM_JOINTS,
        &cfg.policy,
        cfg.ppo.clone(),
        device,
    )?)
}
