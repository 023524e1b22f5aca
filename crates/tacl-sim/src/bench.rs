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
    /// Seconds measured for each of the two parts.
    pub seconds: f64,
}

/// Runs both parts for `seconds` each. Random actions are uniform in [-1, 1]
/// (0.25 rad around the default pose); the bare loop applies random torques
/// of up to 30 % of the limits, new every 4 steps, and restarts each robot
/// from its spawn state every 1000 steps, so both see robots moving on the
/// ground with similar contacts.
pub fn run(
    cfg: EnvConfig,
    map: Arc<HeightMap>,
    tasks: &mut dyn TaskSource,
    envs: usize,
    threads: usize,
    seconds: f64,
    seed: u64,
) -> Result<SimBench> {
    let mut env = VecEnv::new(cfg.clone(), &RobotSpec::go2(), map, envs, threads, seed)?;
    env.reset(tasks)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut actions = vec![0.0f32; envs * NUM_JOINTS];
    let budget = Duration::from_secs_f64(seconds);
    let start = Instant::now();
    let mut steps = 0u64;
    while start.elapsed() < budget {
        for a in actions.iter_mut() {
            *a = rng.random_range(-1.0..1.0);
        }
        env.step(&actions, tasks)?;
        steps += 1;
    }
    let env_s = start.elapsed().as_secs_f64();
    let policy_steps_per_s = (steps * envs as u64) as f64 / env_s;
    let physics_steps_per_s = policy_steps_per_s * cfg.control.decimation as f64;

    // Bare loop: the same model(s); spawn states from a fresh reset.
    let tm = env.terrain_model();
    let layout = tm.layout.clone();
    let mut datas: Vec<(MjData<_>, Vec<f64>, Vec<f64>, ChaCha8Rng)> = (0..envs)
        .map(|i| {
            let mut d = MjData::new(tm.models[i % tm.models.len()].clone());
            let (pos, quat) = env.base_pose(i);
            d.qpos_mut()[layout.root_qpos..layout.root_qpos + 3].copy_from_slice(&pos);
            d.qpos_mut()[layout.root_qpos + 3..layout.root_qpos + 7].copy_from_slice(&quat);
            for j in 0..NUM_JOINTS {
                d.qpos_mut()[layout.qpos_adr[j]] = cfg.control.default_joint_rad[j];
            }
            d.forward();
            let qpos0 = d.qpos().to_vec();
            let qvel0 = d.qvel().to_vec();
            (d, qpos0, qvel0, ChaCha8Rng::seed_from_u64(seed + i as u64))
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    let start = Instant::now();
    let mut raw_steps = 0u64;
    let chunk = 200u64;
    while start.elapsed() < budget {
        pool.install(|| {
            datas.par_iter_mut().for_each(|(d, qpos0, qvel0, r)| {
                for k in 0..chunk {
                    if k % 4 == 0 {
                        let ctrl = d.ctrl_mut();
                        for j in 0..NUM_JOINTS {
                            ctrl[layout.actuator[j]] = 0.3 * layout.torque_limit[j] * r.random_range(-1.0..1.0);
                        }
                    }
                    d.step();
                }
                if d.time() > 1000.0 * 0.005 {
                    d.reset();
                    d.qpos_mut().copy_from_slice(qpos0);
                    d.qvel_mut().copy_from_slice(qvel0);
                    d.forward();
                }
            });
        });
        raw_steps += chunk * envs as u64;
    }
    let raw_s = start.elapsed().as_secs_f64();
    let raw_physics_steps_per_s = raw_steps as f64 / raw_s;
    Ok(SimBench {
        envs,
        threads,
        policy_steps_per_s,
        physics_steps_per_s,
        raw_physics_steps_per_s,
        ratio: physics_steps_per_s / raw_physics_steps_per_s,
        seconds,
    })
}
