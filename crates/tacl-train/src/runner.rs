//! The training loop (rsl_rl's `OnPolicyRunner.learn` as Extreme Parkour runs
//! it): roll out `steps_per_env` steps of every environment, compute returns,
//! update PPO (and, every `dagger_update_freq` iterations, the history
//! encoder), let the task source react, log, checkpoint.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tacl_learn::tch::{self, Device};
use tacl_learn::{ObsLayout, Ppo, RolloutStorage, UpdateStats};
use tacl_sim::rewards::TERMS;
use tacl_sim::robot::NUM_JOINTS;
use tacl_sim::{RobotSpec, VecEnv};
use tacl_terrain::{HeightMap, TerrainLayers};

use crate::checkpoint::{Checkpoints, RunnerState};
use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::logger::Logger;
use crate::tasks::TrainingTasks;

/// What the runner keeps of one finished episode for its logs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStat {
    /// Episode length, s.
    pub length_s: f32,
    /// Undiscounted return.
    pub episode_return: f32,
    /// Goals reached / goals of the trajectory.
    pub waypoint_completion: f32,
    /// Every goal reached.
    pub success: bool,
    /// Ended by a fall.
    pub fell: bool,
    /// Per reward term: episode sum / episode length in s.
    pub terms_per_s: Vec<f32>,
}

/// A mix of the run seed with a purpose and an iteration (splitmix64).
pub fn derive_seed(seed: u64, purpose: u64, iteration: u64) -> u64 {
    let mut z = seed ^ purpose.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    for v in [purpose, iteration] {
        z = z.wrapping_add(v.wrapping_mul(0xBF58_476D_1CE4_E5B9) ^ 0x94D0_49BB_1331_11EB);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

const SEED_ENV: u64 = 1;
const SEED_TASKS: u64 = 2;
const SEED_TORCH: u64 = 3;
const SEED_PERM: u64 = 4;

/// The device `name` (`auto`, `cpu`, `cuda`) stands for.
pub fn device(name: &str) -> Result<Device> {
    match name {
        "cpu" => Ok(Device::Cpu),
        "cuda" if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
        "cuda" => Err(TrainError::config(
            "runner.device",
            "`cuda` was asked for, but libtorch sees no CUDA device (install the full libtorch: TACL_TORCH_FULL=1 make setup)",
        )),
        _ => Ok(Device::cuda_if_available()),
    }
}

/// The terrain of a run and its layers.
pub struct Terrain {
    /// Heights.
    pub map: Arc<HeightMap>,
    /// Traversability layers.
    pub layers: TerrainLayers,
    /// The map folder, when the map came from one.
    pub dir: Option<PathBuf>,
    /// map-hcl's predefined trajectories (HCL-E), when the map is one.
    pub hcl: Option<Vec<tacl_terrain::generate::hcl::HclTrajectory>>,
    /// map-a's platforms and blocks, when the map is one.
    pub obstacles: Option<Vec<tacl_terrain::generate::map_a::MapAObstacle>>,
}

#[derive(serde::Deserialize)]
struct HclFile {
    trajectories: Vec<tacl_terrain::generate::hcl::HclTrajectory>,
}

#[derive(serde::Deserialize)]
struct MapAFile {
    obstacles: Vec<tacl_terrain::generate::map_a::MapAObstacle>,
}

/// Builds or reads the map of `cfg`.
pub fn load_terrain(cfg: &TrainConfig) -> Result<Terrain> {
    use tacl_terrain::generate::{hcl, map_a};
    let m = &cfg.map;
    let mut hcl_trajectories = None;
    let mut obstacles = None;
    let (map, dir) = match &m.dir {
        Some(d) => {
            let file = if d.is_dir() {
                ["heightmap.png", "heightmap.npy"]
                    .iter()
                    .map(|f| d.join(f))
                    .find(|p| p.is_file())
                    .ok_or_else(|| {
                        TrainError::io(d, "no heightmap.png or heightmap.npy in this folder")
                    })?
            } else {
                d.clone()
            };
            let dir = d.is_dir().then(|| d.clone());
            if let Some(text) = dir
                .as_ref()
                .and_then(|d| std::fs::read_to_string(d.join("trajectories.json")).ok())
            {
                hcl_trajectories = serde_json::from_str::<HclFile>(&text)
                    .ok()
                    .map(|f| f.trajectories);
                obstacles = serde_json::from_str::<MapAFile>(&text)
                    .ok()
                    .map(|f| f.obstacles);
            }
            (tacl_terrain::io::load(&file)?, dir)
        }
        None => match m.preset.as_str() {
            "flat" => {
                let cell = tacl_terrain::generate::CELL_M as f32;
                let nx = (m.flat_size_m[0] / cell).round() as usize;
                let ny = (m.flat_size_m[1] / cell).round() as usize;
                (HeightMap::flat(nx, ny, cell, [0.0, 0.0], 0.0), None)
            }
            "map-a" => {
                let a = map_a::generate(&m.map_a, m.seed)?;
                obstacles = Some(a.obstacles);
                (a.map, None)
            }
            _ => {
                let h = hcl::generate(&m.map_hcl, &m.traversability, m.seed)?;
                hcl_trajectories = Some(h.trajectories);
                (h.map, None)
            }
        },
    };
    let layers = TerrainLayers::compute(&map, &m.traversability)?;
    Ok(Terrain {
        map: Arc::new(map),
        layers,
        dir,
        hcl: hcl_trajectories,
        obstacles,
    })
}

/// Builds the task source of a run (RandST or a file); other methods come
/// from the curriculum through [`train_with`].
pub fn default_tasks(cfg: &TrainConfig, terrain: &Terrain) -> Result<Box<dyn TrainingTasks>> {
    use crate::tasks::{FileTasks, RandomFeasibleTasks};
    match cfg.tasks.source.as_str() {
        "file" => {
            let file = cfg
                .tasks
                .file
                .clone()
                .or_else(|| terrain.dir.as_ref().map(|d| d.join("trajectories.json")))
                .expect("validated: a file or a map folder");
            let t = tacl_tasks::io::load(&file)?;
            if t.is_empty() {
                return Err(TrainError::io(&file, "no trajectories in the file"));
            }
            for (i, tr) in t.iter().enumerate() {
                let task = tacl_sim::Task {
                    id: tr.id,
                    waypoints_m: tr.waypoints_m.clone(),
                    level: tr.level,
                };
                task.validate(&terrain.map, 0)
                    .map_err(|e| TrainError::io(&file, format!("trajectory {i}: {e}")))?;
            }
            Ok(Box::new(FileTasks::new(t, cfg.seed)))
        }
        _ => {
            let energy = tacl_tasks::HardEnergy::new(
                terrain.map.clone(),
                terrain.layers.traversable.clone(),
                cfg.tasks.feasibility.clone(),
            )?;
            let sampler =
                tacl_tasks::RandomFeasibleSampler::new(energy, cfg.tasks.sampler.clone())?;
            Ok(Box::new(RandomFeasibleTasks::new(sampler, cfg.seed)))
        }
    }
}

/// How a call to [`train`] ended.
#[derive(Clone, Debug, Serialize)]
pub struct TrainSummary {
    /// Iterations done in all.
    pub iterations: u64,
    /// Environment steps in all.
    pub env_steps: u64,
    /// Training wall time in all, s.
    pub wall_s: f64,
    /// The last checkpoint written.
    pub checkpoint: PathBuf,
    /// Mean waypoint completion over the last episode window.
    pub waypoint_completion: f64,
}

/// Options of one call.
#[derive(Clone, Debug, Default)]
pub struct TrainOptions {
    /// Continue the run in the output folder from its newest checkpoint.
    pub resume: bool,
    /// Stop after this many iterations of this call (tests; 0: no limit).
    pub stop_after: u64,
}

/// Writes `text` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    write_atomic_bytes(path, text.as_bytes())
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|e| TrainError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| TrainError::io(path, e))
}

/// Prepares the run folder: a new run needs a folder without a run in it,
/// and gets the effective configuration; a resume reads the configuration
/// the run was started with. Returns the configuration to use.
pub fn prepare_run_dir(cfg: Option<&TrainConfig>, out: &Path, resume: bool) -> Result<TrainConfig> {
    let saved = out.join("config.toml");
    if resume {
        if !saved.is_file() {
            return Err(TrainError::Checkpoint {
                path: out.to_path_buf(),
                reason: "no run to resume here (config.toml is missing)".into(),
            });
        }
        let run_cfg = TrainConfig::load(&saved)?;
        if let Some(c) = cfg {
            let mut a = c.clone();
            let mut b = run_cfg.clone();
            // Only the stopping rules and the display may change on a resume.
            a.runner.max_iterations = 0;
            b.runner.max_iterations = 0;
            a.runner.max_wall_s = 0.0;
            b.runner.max_wall_s = 0.0;
            a.runner.max_env_steps = 0;
            b.runner.max_env_steps = 0;
            a.runner.progress = b.runner.progress;
            if a != b {
                return Err(TrainError::Config {
                    file: Some(saved),
                    field: "(whole file)".into(),
                    reason: "the configuration given differs from the run's beyond its stopping \
                             rules; resume without --config, or start a new run"
                        .into(),
                });
            }
            let mut merged = run_cfg;
            merged.runner.max_iterations = c.runner.max_iterations;
            merged.runner.max_wall_s = c.runner.max_wall_s;
            merged.runner.max_env_steps = c.runner.max_env_steps;
            merged.runner.progress = c.runner.progress;
            return Ok(merged);
        }
        return Ok(run_cfg);
    }
    let cfg = cfg.expect("a new run needs a configuration");
    if saved.exists() {
        return Err(TrainError::io(
            out,
            "already holds a run (config.toml); pass --resume to continue it or choose another --out",
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| TrainError::io(out, e))?;
    let text = toml::to_string(cfg).map_err(|e| TrainError::io(&saved, e))?;
    write_atomic(
        &saved,
        &format!("# Effective configuration of this run (every field, defaults included).\n{text}"),
    )?;
    Ok(cfg.clone())
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// The TACL loop of a run (`cvae`: the paper's model, otherwise the ablation).
pub fn build_tacl(
    cfg: &TrainConfig,
    terrain: &Terrain,
    cvae: bool,
) -> Result<tacl_curriculum::tacl::Tacl> {
    let energy = tacl_tasks::HardEnergy::new(
        terrain.map.clone(),
        terrain.layers.traversable.clone(),
        cfg.tasks.feasibility.clone(),
    )?;
    tacl_curriculum::tacl::Tacl::new(
        cfg.curriculum.clone(),
        energy,
        cfg.tasks.sampler.clone(),
        cfg.runner.num_envs,
        cvae,
        cfg.seed,
    )
    .map_err(|e| TrainError::config("curriculum", e))
}

/// Builds the task source of `cfg.tasks.source`: RandST, a file, TACL, TACL
/// without the CVAE, or HCL-E.
pub fn method_tasks(
    cfg: &TrainConfig,
    terrain: &Terrain,
    ctx: &FactoryContext,
) -> Result<Box<dyn TrainingTasks>> {
    match cfg.tasks.source.as_str() {
        m @ ("tacl" | "tacl-nocvae") => {
            let cvae = m == "tacl";
            let t = build_tacl(cfg, terrain, cvae)?;
            Ok(Box::new(crate::curriculum::TaclTasks::new(
                t,
                cvae,
                ctx.run_dir,
            )))
        }
        "hcl" => {
            let hcl = terrain.hcl.as_ref().ok_or_else(|| {
                TrainError::config(
                    "tasks.source",
                    "`hcl` needs map-hcl and its trajectories.json",
                )
            })?;
            let list = hcl
                .iter()
                .map(|h| {
                    let mut w = vec![h.spawn_m];
                    w.extend(&h.waypoints_m);
                    (
                        tacl_tasks::Trajectory {
                            id: h.id as u64,
                            waypoints_m: w,
                            level: Some(h.level as u32),
                        },
                        h.level as u32,
                        h.column,
                    )
                })
                .collect();
            Ok(Box::new(crate::curriculum::HclTasks::new(
                list,
                cfg.runner.num_envs,
                cfg.env.episode.episode_length_s as f32,
                cfg.seed,
            )?))
        }
        _ => default_tasks(cfg, terrain),
    }
}

/// Trains with the task source of `cfg.tasks.source`.
pub fn train(cfg: Option<&TrainConfig>, out: &Path, opts: &TrainOptions) -> Result<TrainSummary> {
    train_with(cfg, out, opts, &mut |cfg, terrain, ctx| {
        method_tasks(cfg, terrain, ctx)
    })
}

/// What a task-source factory gets besides the configuration and terrain.
pub struct FactoryContext<'a> {
    /// The run folder.
    pub run_dir: &'a Path,
    /// The learner's device.
    pub device: Device,
}

/// A function building the task source of a run.
pub type TaskFactory<'f> =
    dyn FnMut(&TrainConfig, &Terrain, &FactoryContext) -> Result<Box<dyn TrainingTasks>> + 'f;

/// Trains with the task source `make_tasks` builds.
pub fn train_with(
    cfg: Option<&TrainConfig>,
    out: &Path,
    opts: &TrainOptions,
    make_tasks: &mut TaskFactory,
) -> Result<TrainSummary> {
    let cfg = prepare_run_dir(cfg, out, opts.resume)?;
    let r = &cfg.runner;
    let dev = device(&r.device)?;
    tch::set_num_threads(r.num_threads as i32);
    let terrain = load_terrain(&cfg)?;
    let robot = RobotSpec::go2();
    let mut env = VecEnv::new(
        cfg.effective_env(),
        &robot,
        terrain.map.clone(),
        r.num_envs,
        r.num_threads,
        cfg.seed,
    )?;
    tch::manual_seed(cfg.seed as i64);
    let mut ppo = Ppo::new(
        ObsLayout::TEACHER,
        NUM_JOINTS,
        &cfg.policy,
        cfg.ppo.clone(),
        dev,
    )?;
    let ctx = FactoryContext {
        run_dir: out,
        device: dev,
    };
    let mut tasks = make_tasks(&cfg, &terrain, &ctx)?;
    let ckpts = Checkpoints::new(out);
    let mut state = RunnerState {
        method: tasks.name().to_string(),
        ..Default::default()
    };
    let resuming = opts.resume && ckpts.latest().is_some();
    if !resuming && let Some(p) = &r.init_policy {
        ppo.load_weights(p)?;
        eprintln!("initial policy from {}", p.display());
    }
    if opts.resume
        && let Some((_, dir)) = ckpts.latest()
    {
        state = Checkpoints::read_state(&dir)?;
        ppo.load_weights(&dir.join("policy.safetensors"))?;
        ppo.load_optimizer(&dir.join("optimizer.safetensors"))?;
        tasks.load(&dir.join("tasks"))?;
        eprintln!(
            "resuming {} from {} ({} iterations, {} env steps)",
            out.display(),
            dir.display(),
            state.iteration,
            state.env_steps
        );
    }
    let mut logger = Logger::open(out, opts.resume.then_some(state.iteration))?;
    let mut window: VecDeque<EpisodeStat> = state.episodes.iter().cloned().collect();
    let n_envs = r.num_envs;
    let n_obs = ObsLayout::TEACHER.num_obs();
    let mut storage = RolloutStorage::new(r.steps_per_env, n_envs, n_obs, NUM_JOINTS);
    let mut obs = vec![0.0f32; n_envs * n_obs];
    let start_it = state.iteration;
    let bar = progress_bar(&cfg, start_it);
    let mut last_ckpt = ckpts.latest().map(|c| c.1).unwrap_or_default();
    let call_start = Instant::now();
    let wall_at_start = state.wall_s;
    let dt_s = cfg.env.policy_dt_s();
    let mut it = start_it;
    loop {
        let budget_left = it < r.max_iterations
            && (r.max_env_steps == 0 || state.env_steps < r.max_env_steps)
            && (r.max_wall_s == 0.0 || state.wall_s < r.max_wall_s)
            && (opts.stop_after == 0 || it - start_it < opts.stop_after);
        if !budget_left {
            break;
        }
        let t0 = Instant::now();
        if it.is_multiple_of(r.save_interval) || it == start_it {
            tasks.reseed(derive_seed(cfg.seed, SEED_TASKS, it));
            env.restart(derive_seed(cfg.seed, SEED_ENV, it), tasks.as_mut())?;
        }
        tch::manual_seed(derive_seed(cfg.seed, SEED_TORCH, it) as i64 & i64::MAX);
        let delay = r.action_delay_from_iteration > 0 && it >= r.action_delay_from_iteration;
        env.set_action_delay(usize::from(delay));
        let hist = ppo.is_dagger_iteration(it);
        let mut step_rewards = 0.0f64;
        let mut segments = (0usize, 0usize);
        storage.clear();
        for _ in 0..r.steps_per_env {
            obs.copy_from_slice(env.observations());
            let act = ppo.act(&obs, hist);
            env.step(&act.actions, tasks.as_mut())?;
            ppo.record(
                &mut storage,
                &obs,
                &act,
                env.rewards(),
                env.dones(),
                env.time_outs(),
            );
            step_rewards += env.rewards().iter().map(|&x| x as f64).sum::<f64>();
            for s in env.segment_outcomes() {
                segments.0 += usize::from(s.success);
                segments.1 += 1;
            }
            for e in env.finished_episodes() {
                let length_s = (e.steps as f64 * dt_s) as f32;
                window.push_back(EpisodeStat {
                    length_s,
                    episode_return: e.episode_return as f32,
                    waypoint_completion: e.goals_reached as f32 / e.num_goals.max(1) as f32,
                    success: e.success,
                    fell: e.fell,
                    terms_per_s: e
                        .reward_terms
                        .iter()
                        .map(|&v| (v / (length_s as f64).max(dt_s)) as f32)
                        .collect(),
                });
                if window.len() > r.episode_window {
                    window.pop_front();
                }
            }
            tasks.observe(env.segment_outcomes(), env.finished_episodes());
        }
        ppo.finish_rollout(&mut storage, env.observations());
        let collect_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, SEED_PERM, it));
        let stats = ppo.update(&storage, &mut rng);
        let dagger = if hist {
            ppo.update_dagger(&storage, &mut rng)
        } else {
            None
        };
        let learn_s = t1.elapsed().as_secs_f64();
        it += 1;
        let curriculum = tasks.end_iteration(it)?;
        let iter_s = t0.elapsed().as_secs_f64();
        let steps = (n_envs * r.steps_per_env) as u64;
        state.iteration = it;
        state.env_steps += steps;
        state.wall_s = wall_at_start + call_start.elapsed().as_secs_f64();
        let record = metrics_record(
            &state,
            &window,
            &stats,
            dagger,
            MetricsStep {
                mean_step_reward: step_rewards / steps as f64,
                segments,
                steps_per_s: steps as f64 / iter_s,
                collect_s,
                learn_s,
                action_delay: usize::from(delay),
                curriculum,
                tasks: tasks.scalars(),
            },
        );
        logger.log(it, &record)?;
        let completion = mean(window.iter().map(|e| e.waypoint_completion as f64));
        if let Some(b) = &bar {
            b.set_position(it);
            b.set_message(format!(
                "{:.0} steps/s  completion {}  return {}",
                steps as f64 / iter_s,
                completion.map_or("-".into(), |c| format!("{:.1} %", 100.0 * c)),
                mean(window.iter().map(|e| e.episode_return as f64))
                    .map_or("-".into(), |c| format!("{c:.2}")),
            ));
        } else if it.is_multiple_of(10) {
            eprintln!(
                "iteration {it}/{}  {:.0} steps/s  completion {}  wall {:.0} s",
                r.max_iterations,
                steps as f64 / iter_s,
                completion.map_or("-".into(), |c| format!("{:.1} %", 100.0 * c)),
                state.wall_s
            );
        }
        let stopping = it >= r.max_iterations
            || (r.max_env_steps > 0 && state.env_steps >= r.max_env_steps)
            || (r.max_wall_s > 0.0 && state.wall_s >= r.max_wall_s)
            || (opts.stop_after > 0 && it - start_it >= opts.stop_after);
        if it.is_multiple_of(r.save_interval) || stopping {
            state.episodes = window.iter().cloned().collect();
            logger.flush();
            last_ckpt = ckpts.write(&state, r.keep_checkpoints, |dir| {
                ppo.vs
                    .save(dir.join("policy.safetensors"))
                    .map_err(|e| TrainError::io(&dir.join("policy.safetensors"), e))?;
                if abort_during_checkpoint(it) {
                    // Test hook: die like a killed process, half-way through.
                    std::process::abort();
                }
                ppo.save_optimizer(&dir.join("optimizer.safetensors"))?;
                let tdir = dir.join("tasks");
                std::fs::create_dir_all(&tdir).map_err(|e| TrainError::io(&tdir, e))?;
                tasks.save(&tdir)
            })?;
        }
    }
    logger.flush();
    if let Some(b) = bar {
        b.finish();
    }
    Ok(TrainSummary {
        iterations: state.iteration,
        env_steps: state.env_steps,
        wall_s: state.wall_s,
        checkpoint: last_ckpt,
        waypoint_completion: mean(window.iter().map(|e| e.waypoint_completion as f64))
            .unwrap_or(0.0),
    })
}

/// Whether the test hook `TACL_ABORT_DURING_CHECKPOINT=<iteration>` asks to
/// abort the process while the checkpoint of `iteration` is being written.
fn abort_during_checkpoint(iteration: u64) -> bool {
    std::env::var("TACL_ABORT_DURING_CHECKPOINT")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        == Some(iteration)
}

fn progress_bar(cfg: &TrainConfig, start: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !cfg.runner.progress || !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(cfg.runner.max_iterations);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} it ({per_sec}, ETA {eta}) {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    b.set_position(start);
    b.reset_eta();
    Some(b)
}

/// Per-iteration figures besides the episode window and the update.
struct MetricsStep {
    mean_step_reward: f64,
    segments: (usize, usize),
    steps_per_s: f64,
    collect_s: f64,
    learn_s: f64,
    action_delay: usize,
    curriculum: Option<serde_json::Value>,
    tasks: Vec<(&'static str, f64)>,
}

fn metrics_record(
    state: &RunnerState,
    window: &VecDeque<EpisodeStat>,
    stats: &UpdateStats,
    dagger: Option<f64>,
    m: MetricsStep,
) -> serde_json::Value {
    use serde_json::{Map, Value, json};
    let mut ep = Map::new();
    let avg = |f: &dyn Fn(&EpisodeStat) -> f64| mean(window.iter().map(f));
    let put = |map: &mut Map<String, Value>, k: &str, v: Option<f64>| {
        if let Some(v) = v {
            map.insert(k.into(), json!(v));
        }
    };
    put(&mut ep, "length_s", avg(&|e| e.length_s as f64));
    put(&mut ep, "return", avg(&|e| e.episode_return as f64));
    put(
        &mut ep,
        "waypoint_completion",
        avg(&|e| e.waypoint_completion as f64),
    );
    put(
        &mut ep,
        "trajectory_success",
        avg(&|e| f64::from(u8::from(e.success))),
    );
    put(&mut ep, "fall_rate", avg(&|e| f64::from(u8::from(e.fell))));
    ep.insert("count".into(), json!(window.len()));
    let mut rew = Map::new();
    for (k, (name, _)) in TERMS.iter().enumerate() {
        put(
            &mut rew,
            name,
            avg(&|e| e.terms_per_s.get(k).copied().unwrap_or(0.0) as f64),
        );
    }
    let mut rec = json!({
        "iteration": state.iteration,
        "env_steps": state.env_steps,
        "wall_s": state.wall_s,
        "method": state.method,
        "episode": ep,
        "reward": rew,
        "train": {
            "mean_step_reward": m.mean_step_reward,
            "segment_success": if m.segments.1 > 0 { Some(m.segments.0 as f64 / m.segments.1 as f64) } else { None },
            "segments": m.segments.1,
            "action_delay_steps": m.action_delay,
        },
        "loss": {
            "surrogate": stats.surrogate_loss,
            "value": stats.value_loss,
            "entropy": stats.entropy,
            "estimator": stats.estimator_loss,
            "priv_reg": stats.priv_reg_loss,
            "priv_reg_coef": stats.priv_reg_coef,
            "skipped_steps": stats.skipped_steps,
            "dagger": dagger,
        },
        "policy": {
            "learning_rate": stats.learning_rate,
            "kl": stats.kl,
            "action_std": stats.action_std,
        },
        "perf": {
            "steps_per_s": m.steps_per_s,
            "collect_s": m.collect_s,
            "learn_s": m.learn_s,
        },
    });
    let obj = rec.as_object_mut().expect("object");
    if !m.tasks.is_empty() {
        let t: Map<String, Value> = m
            .tasks
            .into_iter()
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        obj.insert("tasks".into(), Value::Object(t));
    }
    if let Some(c) = m.curriculum {
        obj.insert("curriculum".into(), c);
    }
    rec
}
