//! `tacl bench sim`: the full environment under random actions against a bare
//! loop of `mj_step` on the same threads, model and terrain.

use std::sync::Arc;
use std::time::{Duration, Instant};

use mujoco_rs::prelude::MjData;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use tacl_terrain::HeightMap;

use crate::config::EnvConfig;
use crate::env::VecEnv;
use crate::error::Result;
use crate::robot::{NUM_JOINTS, RobotSpec};
use crate::task::TaskSource;

/// What the benchmark prints and writes.
#[derive(Clone, Debug, Serialize)]
pub struct SimBench {
    /// Environments.
    pub envs: usize,
    /// Threads.
    pub threads: usize,
    /// Policy steps per second of the full environment (all environments together).
    pub policy_steps_per_s: f64,
    /// Physics steps per second of the full environment (policy steps x decimation).
    pub physics_steps_per_s: f64,
    /// Physics steps per second of the bare `mj_step` loop.
    pub raw_physics_steps_per_s: f64,
    /// `physics_steps_per_s / raw_physics_steps_per_s`.
    pub ratio: f64,
    /// Seconds of environment stepping measured.
    pub seconds: f64,
}

/// Runs the environment for about `seconds` of stepping under random actions
/// (uniform in [-1, 1], i.e. +-0.25 rad around the default pose), in bursts of
/// 5 policy steps. Before each burst every environment's `MjData` is copied
/// (not timed); after it the copies replay the torques the environment applied
/// at every physics step with bare `mj_step` calls (timed). The bare loop
/// therefore does the same physics from the same states, and the ratio
/// isolates what the environment adds around `mj_step` (PD, contacts, rewards,
/// observations, resets, threading).
#[allow(clippy::too_many_arguments)]
pub fn run(
    cfg: EnvConfig,
    robot: &RobotSpec,
    map: Arc<HeightMap>,
    tasks: &mut dyn TaskSource,
    envs: usize,
    threads: usize,
    seconds: f64,
    seed: u64,
) -> Result<SimBench> {
    let mut env = VecEnv::new(cfg.clone(), robot, map, envs, threads, seed)?;
    env.reset(tasks)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut actions = vec![0.0f32; envs * NUM_JOINTS];
    let tm = env.terrain_model();
    let actuators = tm.layout.actuator;
    let mut copies: Vec<(MjData<_>, Vec<[f64; NUM_JOINTS]>)> = (0..envs)
        .map(|i| {
            (
                MjData::new(tm.models[i % tm.models.len()].clone()),
                Vec::new(),
            )
        })
        .collect();
    let pool = crate::env::worker_pool(threads)?;
    let burst = 5u64;
    let (mut env_time, mut raw_time) = (Duration::ZERO, Duration::ZERO);
    let (mut steps, mut raw_steps) = (0u64, 0u64);
    let budget = Duration::from_secs_f64(seconds);
    while env_time < budget {
        for (i, (c, _)) in copies.iter_mut().enumerate() {
            env.data(i).copy_to(c).expect("same model");
        }
        env.record_controls(true);
        let t = Instant::now();
        for _ in 0..burst {
            for a in actions.iter_mut() {
                *a = rng.random_range(-1.0..1.0);
            }
            env.step(&actions, tasks)?;
        }
        env_time += t.elapsed();
        steps += burst;
        for (i, (_, log)) in copies.iter_mut().enumerate() {
            log.clear();
            log.extend_from_slice(env.control_log(i));
            raw_steps += log.len() as u64;
        }
        env.record_controls(false);
        let t = Instant::now();
        pool.install(|| {
            copies.par_iter_mut().for_each(|(d, log)| {
                for tau in log.iter() {
                    let ctrl = d.ctrl_mut();
                    for j in 0..NUM_JOINTS {
                        ctrl[actuators[j]] = tau[j];
                    }
                    d.step();
                }
            });
        });
        raw_time += t.elapsed();
    }
    let policy_steps_per_s = (steps * envs as u64) as f64 / env_time.as_secs_f64();
    let physics_steps_per_s = policy_steps_per_s * cfg.control.decimation as f64;
    let raw_physics_steps_per_s = raw_steps as f64 / raw_time.as_secs_f64();
    Ok(SimBench {
        envs,
        threads,
        policy_steps_per_s,
        physics_steps_per_s,
        raw_physics_steps_per_s,
        ratio: physics_steps_per_s / raw_physics_steps_per_s,
        seconds: env_time.as_secs_f64(),
    })
}
