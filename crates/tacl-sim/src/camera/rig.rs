//! One depth camera per environment of a [`VecEnv`], on the reference's
//! clock: a frame every `update_interval_steps` policy steps, the policy
//! seeing the one `latency_frames` renders old, a pitch drawn once per
//! environment. An environment that started a new episode since the last
//! render gets every slot of its history filled with its first new frame
//! (the reference fills both of its slots when the episode is one step old),
//! so no frame of an old episode reaches a new one.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tacl_terrain::raycast::RayGrid;

use super::{CameraPose, DepthCamera, DepthCameraConfig, Pipeline, RobotGeoms};
use crate::env::{VecEnv, worker_pool};
use crate::error::Result;

/// The cameras of every environment and their frame histories.
pub struct DepthRig {
    cam: DepthCamera,
    grid: RayGrid,
    pitch_rad: Vec<f64>,
    geoms: Vec<RobotGeoms>,
    /// Per environment, `latency_frames + 1` frames, oldest first.
    history: Vec<Vec<f32>>,
    /// What the policy sees, `num_envs x output_len`.
    seen: Vec<f32>,
    fresh: Vec<bool>,
    noise: Vec<ChaCha8Rng>,
    steps: u64,
    pool: rayon::ThreadPool,
    base_body: usize,
}

/// One noise generator per environment.
fn noise_streams(n: usize, seed: u64) -> Vec<ChaCha8Rng> {
    (0..n)
        .map(|i| ChaCha8Rng::seed_from_u64(seed ^ (0x5EED_0000 + i as u64)))
        .collect()
}

impl DepthRig {
    /// Cameras of `cfg` on every environment of `env`, rendered over
    /// `threads` threads, pitches and noise drawn from `seed`.
    pub fn new(cfg: DepthCameraConfig, env: &VecEnv, threads: usize, seed: u64) -> Result<Self> {
        let cam = DepthCamera::new(cfg)?;
        let n = env.num_envs();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let [lo, hi] = cam.config().pitch_range_deg;
        let pitch_rad = (0..n)
            .map(|_| rng.random_range(lo..=hi).to_radians())
            .collect();
        let tm = env.terrain_model();
        let base_body = tm.layout.base_body;
        let geoms = (0..n)
            .map(|_| RobotGeoms::new(&tm.models[0], base_body))
            .collect();
        let slots = cam.config().latency_frames + 1;
        let len = cam.output_len();
        Ok(Self {
            grid: RayGrid::new(env.map_arc()),
            pitch_rad,
            geoms,
            history: vec![vec![0.0; slots * len]; n],
            seen: vec![0.0; n * len],
            fresh: vec![true; n],
            noise: noise_streams(n, seed),
            steps: 0,
            pool: worker_pool(threads)?,
            base_body,
            cam,
        })
    }

    /// The camera.
    pub fn camera(&self) -> &DepthCamera {
        &self.cam
    }

    /// Each environment's pitch, rad.
    pub fn pitch_rad(&self) -> &[f64] {
        &self.pitch_rad
    }

    /// The frames the policy sees, `num_envs x (output height x width)`.
    pub fn frames(&self) -> &[f32] {
        &self.seen
    }

    /// Every environment starts over (the environment was restarted): the
    /// next [`Self::observe`] renders and fills every history.
    pub fn restart(&mut self) {
        self.steps = 0;
        self.fresh.iter_mut().for_each(|f| *f = true);
    }

    /// [`Self::restart`] with the frames' noise drawn afresh from `seed`
    /// (the pitches stay): a run that restarts at its checkpoints draws the
    /// same noise after a resume.
    pub fn restart_seeded(&mut self, seed: u64) {
        self.restart();
        self.noise = noise_streams(self.noise.len(), seed);
    }

    /// Call after every `env.step` (and once after a reset or restart, with
    /// `dones` all false or empty): counts the step, remembers which environments
    /// restarted, and on a render step renders every environment. Returns
    /// whether new frames arrived.
    pub fn observe(&mut self, env: &VecEnv, dones: &[bool]) -> bool {
        for (f, &d) in self.fresh.iter_mut().zip(dones) {
            *f |= d;
        }
        let every = self.cam.config().update_interval_steps as u64;
        let due = self.steps.is_multiple_of(every);
        self.steps += 1;
        if !due {
            return false;
        }
        let (cam, grid, base) = (&self.cam, &self.grid, self.base_body);
        let cfg = cam.config();
        let len = cam.output_len();
        let slots = cfg.latency_frames + 1;
        let noise_m = cfg.noise_m;
        let see_robot = cfg.see_robot;
        let pitch = &self.pitch_rad;
        let (raw_len, out_len) = (cam.raw_len(), len);
        self.pool.install(|| {
            self.history
                .par_iter_mut()
                .zip(self.seen.par_chunks_mut(len))
                .zip(self.geoms.par_iter_mut())
                .zip(self.noise.par_iter_mut())
                .zip(self.fresh.par_iter_mut())
                .enumerate()
                .for_each_init(
                    || {
                        (
                            vec![0.0f32; raw_len],
                            vec![0.0f32; out_len],
                            Pipeline::new(cfg),
                        )
                    },
                    |(raw, frame, pipe), (i, ((((hist, seen), geoms), rng), fresh))| {
                        let d = env.data(i);
                        let pose =
                            CameraPose::of_base(cfg, d.xpos()[base], d.xmat()[base], pitch[i]);
                        if see_robot {
                            geoms.update(d);
                        }
                        cam.render(grid, see_robot.then_some(&*geoms), &pose, raw);
                        let offset = if noise_m > 0.0 {
                            rng.random_range(-noise_m..=noise_m)
                        } else {
                            0.0
                        };
                        pipe.run(cfg, raw, offset, frame);
                        if *fresh {
                            for s in 0..slots {
                                hist[s * len..(s + 1) * len].copy_from_slice(frame);
                            }
                            *fresh = false;
                        } else {
                            hist.copy_within(len.., 0);
                            hist[(slots - 1) * len..].copy_from_slice(frame);
                        }
                        seen.copy_from_slice(&hist[..len]);
                    },
                );
        });
        true
    }
}
