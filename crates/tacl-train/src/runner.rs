//! The training loop (rsl_rl's `OnPolicyRunner.learn` as Extreme Parkour runs
//! it): roll out `steps_per_env` steps of every environment, compute returns,
//! update PPO (and, every `dagger_update_freq` iterations, the history
//! encoder), let the task source react, log, checkpoint.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tacl_learn::RolloutStorage;
use tacl_learn::tch::{self, Device};
use tacl_sim::VecEnv;
use tacl_sim::robot::NUM_JOINTS;

use crate::checkpoint::{Checkpoints, RunnerState};
use crate::config::{RunnerConfig, TrainConfig};
use crate::dist::{self, rank_seed};
use crate::error::{Result, TrainError};
use crate::logger::Logger;
use crate::metrics::{EpisodeStat, MetricsRecord, PerfMetrics, RolloutMetrics, mean};
use crate::policy::{new_learner, obs_layout};
use crate::run_dir::{StartGuard, prepare_run_dir, record_resume_rules};
use crate::seeds::{self, derive_seed};
use crate::tasks::TrainingTasks;
use crate::terrain::{Terrain, load_terrain};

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
    /// The budget that ended this call (a stopping rule and its value).
    pub stopped_by: String,
    /// Iterations this call ran (0 when the run's budget was already spent).
    pub iterations_this_call: u64,
}

/// Options of one call.
#[derive(Clone, Debug, Default)]
pub struct TrainOptions {
    /// Continue the run in the output folder from its newest checkpoint.
    pub resume: bool,
    /// Stop after this many iterations of this call (tests; 0: no limit).
    pub stop_after: u64,
    /// Write no checkpoint (`tacl bench train`: the loop without its disk writes).
    pub no_checkpoints: bool,
}

/// Trains with the task source of `cfg.tasks.source`.
pub fn train(cfg: Option<&TrainConfig>, out: &Path, opts: &TrainOptions) -> Result<TrainSummary> {
    train_with(cfg, out, opts, &mut |cfg, terrain, ctx| {
        crate::sources::task_source(cfg.tasks.source, cfg, terrain, ctx.run_dir)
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

/// Whether the budget of `r` is spent after `it` iterations in all, of which
/// `since_start` in this call: the one stopping rule.
fn budget_spent(
    r: &RunnerConfig,
    opts: &TrainOptions,
    state: &RunnerState,
    since_start: u64,
) -> bool {
    stop_reason(r, opts, state, since_start).is_some()
}

/// Which budget, if any, is spent: the first of the stopping rules that holds,
/// named by its setting and value.
fn stop_reason(
    r: &RunnerConfig,
    opts: &TrainOptions,
    state: &RunnerState,
    since_start: u64,
) -> Option<String> {
    if state.iteration >= r.max_iterations {
        Some(format!("runner.max_iterations = {}", r.max_iterations))
    } else if r.max_env_steps > 0 && state.env_steps >= r.max_env_steps {
        Some(format!("runner.max_env_steps = {}", r.max_env_steps))
    } else if r.max_wall_s > 0.0 && state.wall_s >= r.max_wall_s {
        Some(format!(
            "runner.max_wall_s = {} (the run's wall time is {:.1} s)",
            r.max_wall_s, state.wall_s
        ))
    } else if opts.stop_after > 0 && since_start >= opts.stop_after {
        Some(format!("{} iterations of this call", opts.stop_after))
    } else {
        None
    }
}

/// Trains with the task source `make_tasks` builds.
pub fn train_with(
    cfg: Option<&TrainConfig>,
    out: &Path,
    opts: &TrainOptions,
    make_tasks: &mut TaskFactory,
) -> Result<TrainSummary> {
    if let Some(c) = cfg {
        c.validate()?;
    }
    // Several ranks (mpirun): rank 0 alone writes the run folder; the others
    // take the configuration it runs (with this call's stopping rules).
    let comm = tacl_dist::world();
    let (root, rank) = (comm.is_root(), comm.rank());
    if let Some(c) = cfg {
        // Before anything is written: every rank refuses the same way.
        dist::envs_of_rank(c, &*comm)?;
    }
    // A new run loads the initial policy the configuration names (its copy
    // in the run folder holds the same bytes): errors name the user's file.
    let given_init = cfg.and_then(|c| c.runner.init_policy.clone());
    let mut guard = StartGuard::new(out, !opts.resume && root);
    let cfg = dist::root_config(&*comm, || prepare_run_dir(cfg, out, opts.resume))?;
    let r = &cfg.runner;
    let n_envs = dist::envs_of_rank(&cfg, &*comm)?;
    let mut rank_cfg = cfg.clone();
    rank_cfg.runner.num_envs = n_envs;
    let dev = crate::config::device(&r.device)?;
    tch::set_num_threads(r.num_threads as i32);
    let terrain = load_terrain(&cfg)?;
    let robot = cfg.robot_spec()?;
    let mut env = VecEnv::new(
        cfg.effective_env(),
        &robot,
        terrain.map.clone(),
        n_envs,
        r.num_threads,
        rank_seed(cfg.seed, rank),
    )?;
    tch::manual_seed(cfg.seed as i64);
    let mut ppo = new_learner(&cfg, dev)?;
    ppo.set_comm(comm.clone());
    let ctx = FactoryContext {
        run_dir: out,
        device: dev,
    };
    let mut tasks = make_tasks(&rank_cfg, &terrain, &ctx)?;
    tasks.set_comm(comm.clone());
    let ckpts = Checkpoints::new(out);
    let mut state = RunnerState {
        method: tasks.method(),
        ..Default::default()
    };
    let resumed = if opts.resume {
        resume(&ckpts, r.save_interval, &mut ppo, tasks.as_mut(), out)?
    } else {
        None
    };
    if opts.resume && root {
        record_resume_rules(&cfg, out)?;
    }
    if let Some(s) = resumed {
        state = s;
    } else if let Some(p) = given_init.as_ref().or(r.init_policy.as_ref()) {
        ppo.load_weights(p)?;
        if root {
            eprintln!("initial policy from {}", p.display());
        }
    }
    ppo.broadcast_from_root();
    let mut logger = match root {
        true => Some(Logger::open(out, opts.resume.then_some(state.iteration))?),
        false => None,
    };
    let mut window: VecDeque<EpisodeStat> = state.episodes.iter().cloned().collect();
    let n_obs = obs_layout().num_obs();
    let mut storage = RolloutStorage::new(r.steps_per_env, n_envs, n_obs, NUM_JOINTS);
    let mut obs = vec![0.0f32; n_envs * n_obs];
    let start_it = state.iteration;
    let bar = progress_bar(&cfg, start_it).filter(|_| root);
    let mut last_ckpt = ckpts.latest().map(|c| c.1).unwrap_or_default();
    let call_start = Instant::now();
    let wall_at_start = state.wall_s;
    let dt_s = cfg.env.policy_dt_s();
    let mut it = start_it;
    let mut episodes = Vec::new();
    let hooks = dist::RankHooks::from_env(rank);
    while !budget_spent(r, opts, &state, it - start_it) {
        let t0 = Instant::now();
        if it.is_multiple_of(r.save_interval) || it == start_it {
            tasks.reseed(rank_seed(derive_seed(cfg.seed, seeds::TASKS, it), rank));
            env.restart(
                rank_seed(derive_seed(cfg.seed, seeds::ENV, it), rank),
                tasks.as_mut(),
            )?;
        }
        tch::manual_seed(
            rank_seed(derive_seed(cfg.seed, seeds::TORCH, it), rank) as i64 & i64::MAX,
        );
        let delay = cfg.action_delay_at(it);
        env.set_action_delay(delay);
        let hist = ppo.is_dagger_iteration(it);
        let mut step_rewards = 0.0f64;
        let mut segments = (0usize, 0usize);
        episodes.clear();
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
            episodes.extend(
                env.finished_episodes()
                    .iter()
                    .map(|e| EpisodeStat::of(e, dt_s)),
            );
            tasks.observe(env.segment_outcomes(), env.finished_episodes());
        }
        ppo.finish_rollout(&mut storage, env.observations());
        dist::gather_episodes(&*comm, &mut episodes);
        for e in episodes.drain(..) {
            window.push_back(e);
            if window.len() > r.episode_window {
                window.pop_front();
            }
        }
        let mut sums = [step_rewards, segments.0 as f64, segments.1 as f64];
        comm.sum_f64(&mut sums);
        let (step_rewards, segments) = (sums[0], (sums[1] as usize, sums[2] as usize));
        let collect_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let mut rng =
            ChaCha8Rng::seed_from_u64(rank_seed(derive_seed(cfg.seed, seeds::PERM, it), rank));
        let stats = ppo.update(&storage, &mut rng);
        let dagger = if hist {
            ppo.update_dagger(&storage, &mut rng)
        } else {
            None
        };
        let learn_s = t1.elapsed().as_secs_f64();
        it += 1;
        let t2 = Instant::now();
        let curriculum = tasks.end_iteration(it)?;
        let curriculum_s = t2.elapsed().as_secs_f64();
        let iter_s = t0.elapsed().as_secs_f64();
        let steps = (r.num_envs * r.steps_per_env) as u64;
        state.iteration = it;
        state.env_steps += steps;
        // Rank 0's clock for every rank: the stopping rules must agree.
        state.wall_s = dist::root_value(&*comm, wall_at_start + call_start.elapsed().as_secs_f64());
        let mut record = MetricsRecord::new(
            &state.progress(),
            &window,
            &stats,
            dagger,
            RolloutMetrics {
                mean_step_reward: step_rewards / steps as f64,
                segment_success: (segments.1 > 0).then(|| segments.0 as f64 / segments.1 as f64),
                segments: segments.1,
                action_delay_steps: delay,
            },
            PerfMetrics {
                steps_per_s: steps as f64 / iter_s,
                collect_s,
                learn_s,
                curriculum_s,
                allreduce_s: (comm.size() > 1).then_some(stats.allreduce_s),
            },
        );
        record.tasks = tasks
            .scalars()
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        record.curriculum = curriculum;
        hooks.after_iteration(it, &ppo)?;
        let checkpoint_due = !opts.no_checkpoints
            && (it.is_multiple_of(r.save_interval) || budget_spent(r, opts, &state, it - start_it));
        if checkpoint_due {
            tasks.before_checkpoint()?;
        }
        let Some(logger) = logger.as_mut() else {
            continue;
        };
        logger.log(it, &record)?;
        report_progress(bar.as_ref(), &state, &window, steps as f64 / iter_s, r);
        if checkpoint_due {
            state.episodes = window.iter().cloned().collect();
            logger.flush();
            last_ckpt = ckpts.write(&state, r.keep_checkpoints, r.save_interval, |dir| {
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
            guard.disarm();
        }
    }
    guard.disarm();
    if let Some(l) = logger.as_mut() {
        l.flush();
    }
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
        stopped_by: stop_reason(r, opts, &state, it - start_it).unwrap_or_default(),
        iterations_this_call: it - start_it,
    })
}

/// Loads the newest whole resume point of `ckpts` into `ppo` and `tasks`
/// and returns its counters; `None` when there is none (the run starts over).
/// A checkpoint that does not load is named in a warning and the one before
/// it is tried; a newer checkpoint off the save interval is recomputed.
fn resume(
    ckpts: &Checkpoints,
    save_interval: u64,
    ppo: &mut tacl_learn::Ppo,
    tasks: &mut dyn TrainingTasks,
    out: &Path,
) -> Result<Option<RunnerState>> {
    let newest = ckpts.latest();
    let loaded = ckpts.load_resume_point(save_interval, |dir| {
        ppo.load_weights(&dir.join("policy.safetensors"))?;
        ppo.load_optimizer(&dir.join("optimizer.safetensors"))?;
        tasks.load(&dir.join("tasks"))
    })?;
    if let Some((it, dir, state)) = loaded {
        eprintln!(
            "resuming {} from {} ({} iterations, {} env steps)",
            out.display(),
            dir.display(),
            state.iteration,
            state.env_steps
        );
        if let Some((n, _)) = newest.as_ref().filter(|(n, _)| *n > it) {
            eprintln!(
                "  (the newest checkpoint is after {n} iterations: iterations {it}..{n} are \
                 recomputed, exactly as before)"
            );
        }
        return Ok(Some(state));
    }
    if let Some((n, _)) = newest {
        eprintln!(
            "resuming {}: no checkpoint on the save interval of {save_interval} yet; iterations \
             0..{n} are recomputed, exactly as before",
            out.display()
        );
    }
    Ok(None)
}

/// Whether the test hook `TACL_ABORT_DURING_CHECKPOINT=<iteration>` asks to
/// abort the process while the checkpoint of `iteration` is being written.
fn abort_during_checkpoint(iteration: u64) -> bool {
    std::env::var("TACL_ABORT_DURING_CHECKPOINT")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        == Some(iteration)
}

/// The progress bar, or the line every 10 iterations without a terminal.
fn report_progress(
    bar: Option<&indicatif::ProgressBar>,
    state: &RunnerState,
    window: &VecDeque<EpisodeStat>,
    steps_per_s: f64,
    r: &RunnerConfig,
) {
    let it = state.iteration;
    let completion = mean(window.iter().map(|e| e.waypoint_completion as f64))
        .map_or("-".into(), |c| format!("{:.1} %", 100.0 * c));
    if let Some(b) = bar {
        b.set_position(it);
        b.set_message(format!(
            "{steps_per_s:.0} steps/s  completion {completion}  return {}",
            mean(window.iter().map(|e| e.episode_return as f64))
                .map_or("-".into(), |c| format!("{c:.2}")),
        ));
    } else if it.is_multiple_of(10) {
        // The run's mean pace so far (curriculum updates included).
        let eta_s = state.wall_s / it.max(1) as f64 * r.max_iterations.saturating_sub(it) as f64;
        let eta = eta_s.round() as u64;
        eprintln!(
            "iteration {it}/{}  {steps_per_s:.0} steps/s  completion {completion}  wall {:.0} s  \
             ETA {}:{:02}:{:02}",
            r.max_iterations,
            state.wall_s,
            eta / 3600,
            eta / 60 % 60,
            eta % 60
        );
    }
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
