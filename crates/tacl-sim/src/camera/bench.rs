//! `tacl bench depth`: depth frames of walking robots per second. The
//! environments first step under random actions (so the robots stand, stumble
//! and lift their legs on the map); then every environment's frame is
//! rendered from its current state, over the threads, again and again for
//! about the given seconds. Only the rendering is timed.

use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use tacl_terrain::HeightMap;
use tacl_terrain::raycast::RayGrid;

use super::{CameraPose, DepthCamera, DepthCameraConfig, Pipeline, RobotGeoms};
use crate::config::EnvConfig;
use crate::env::{VecEnv, worker_pool};
use crate::error::Result;
use crate::robot::{NUM_JOINTS, RobotSpec};
use crate::task::TaskSource;

/// What the benchmark prints and writes.
#[derive(Clone, Debug, Serialize)]
pub struct DepthBench {
    /// Environments (one camera each).
    pub envs: usize,
    /// Threads.
    pub threads: usize,
    /// Rays cast per second (raw pixels of every frame).
    pub rays_per_s: f64,
    /// Frames per second, pipeline included (crop, resize, normalise).
    pub frames_per_s: f64,
    /// Pixels of a raw frame.
    pub rays_per_frame: usize,
    /// Share of rays that hit something within the far plane.
    pub hit_fraction: f64,
    /// Seconds measured.
    pub seconds: f64,
}

/// Runs the benchmark (see the module).
#[allow(clippy::too_many_arguments)]
pub fn run(
    env_cfg: EnvConfig,
    cam_cfg: DepthCameraConfig,
    robot: &RobotSpec,
    map: Arc<HeightMap>,
    tasks: &mut dyn TaskSource,
    envs: usize,
    threads: usize,
    seconds: f64,
    seed: u64,
) -> Result<DepthBench> {
    let cam = DepthCamera::new(cam_cfg)?;
    let mut env = VecEnv::new(env_cfg, robot, map.clone(), envs, threads.min(2), seed)?;
    env.reset(tasks)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut act = vec![0.0f32; envs * NUM_JOINTS];
    for _ in 0..50 {
        act.iter_mut()
            .for_each(|a| *a = rng.random_range(-1.0..=1.0));
        env.step(&act, tasks)?;
    }
    let base = env.terrain_model().layout.base_body;
    let (lo, hi) = (
        cam.config().pitch_range_deg[0],
        cam.config().pitch_range_deg[1],
    );
    let views: Vec<(CameraPose, RobotGeoms)> = (0..envs)
        .map(|i| {
            let d = env.data(i);
            let pitch = rng.random_range(lo..=hi).to_radians();
            let pose = CameraPose::of_base(cam.config(), d.xpos()[base], d.xmat()[base], pitch);
            let mut g = RobotGeoms::new(&env.terrain_model().models[0], base);
            g.update(d);
            (pose, g)
        })
        .collect();
    let pool = worker_pool(threads)?;
    let grid = RayGrid::new(map.clone());
    let (raw_len, out_len) = (cam.raw_len(), cam.output_len());
    let mut frames = 0usize;
    let mut hits = 0usize;
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        hits += pool.install(|| {
            views
                .par_iter()
                .map_init(
                    || {
                        (
                            vec![0.0f32; raw_len],
                            vec![0.0f32; out_len],
                            Pipeline::new(cam.config()),
                        )
                    },
                    |(raw, out, pipe), (pose, geoms)| {
                        cam.render(&grid, cam.config().see_robot.then_some(geoms), pose, raw);
                        pipe.run(cam.config(), raw, 0.0, out);
                        raw.iter().filter(|&&d| d < cam.config().far_m).count()
                    },
                )
                .sum::<usize>()
        });
        frames += envs;
    }
    let s = t0.elapsed().as_secs_f64();
    Ok(DepthBench {
        envs,
        threads,
        rays_per_s: (frames * raw_len) as f64 / s,
        frames_per_s: frames as f64 / s,
        rays_per_frame: raw_len,
        hit_fraction: hits as f64 / (frames * raw_len) as f64,
        seconds: s,
    })
}
