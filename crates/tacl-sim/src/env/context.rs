//! What every environment's step reads and no one writes: the
//! configuration, the model layout, the terrain, the reward scales and the
//! step's schedule (pushes, heading refresh, action delay).

use std::sync::Arc;

use tacl_terrain::{HeightMap, Mask};

use crate::config::EnvConfig;
use crate::rewards::{self, NUM_TERMS};
use crate::robot::{BucketParams, Layout, TerrainModel};

/// What the environments share and no step changes: the configuration, the
/// terrain, its edge mask and the compiled model(s).
pub(crate) struct Scene {
    pub(crate) cfg: EnvConfig,
    pub(crate) map: Arc<HeightMap>,
    pub(crate) edge: Mask,
    pub(crate) model: TerrainModel,
}

/// Read-only context of a step, shared by all threads.
pub(crate) struct Shared<'a> {
    pub(crate) cfg: &'a EnvConfig,
    pub(crate) layout: &'a Layout,
    pub(crate) buckets: &'a [BucketParams],
    pub(crate) map: &'a HeightMap,
    pub(crate) edge: &'a Mask,
    pub(crate) ground_m: f64,
    pub(crate) scales: [f64; NUM_TERMS],
    pub(crate) dt_s: f64,
    pub(crate) max_steps: u32,
    pub(crate) resample_steps: u32,
    pub(crate) push_now: bool,
    pub(crate) refresh_now: bool,
    pub(crate) delay: usize,
    pub(crate) record: bool,
}

/// The read-only context of a step at `global_step` (no control recording).
pub(crate) fn shared(scene: &Scene, global_step: u64, delay: usize) -> Shared<'_> {
    let (cfg, model, map, edge) = (&scene.cfg, &scene.model, &*scene.map, &scene.edge);
    let dt_s = cfg.policy_dt_s();
    let rd = &cfg.randomization;
    let push_every = (rd.push_interval_s / dt_s).ceil().max(1.0) as u64;
    Shared {
        cfg,
        layout: &model.layout,
        buckets: &model.buckets,
        map,
        edge,
        ground_m: model.ground_level_m as f64,
        scales: rewards::scaled(&cfg.rewards, dt_s),
        dt_s,
        max_steps: cfg.max_episode_steps(),
        resample_steps: (cfg.episode.command_resample_s / dt_s).round().max(1.0) as u32,
        push_now: rd.push && global_step.is_multiple_of(push_every),
        refresh_now: global_step.is_multiple_of(cfg.goals.refresh_steps as u64),
        delay,
        record: false,
    }
}

/// The seed of environment `i`'s generator.
pub(crate) fn env_seed(seed: u64, i: usize) -> u64 {
    seed ^ (0x5EED_0000_0000 + i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}
