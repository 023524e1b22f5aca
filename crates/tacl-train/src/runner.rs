//! PPO training as the run core's algorithm (rsl_rl's `OnPolicyRunner.learn`
//! as Extreme Parkour runs it): collect `steps_per_env` steps of every
//! environment, compute returns, update PPO (and, every
//! `dagger_update_freq` iterations, the history encoder), let the task
//! source react; the core logs and checkpoints.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tacl_dist::Comm;
use tacl_learn::tch::{self, Device};
use tacl_learn::{Ppo, RolloutStorage, UpdateStats};
use tacl_sim::robot::NUM_JOINTS;

use crate::config::TrainConfig;
use crate::core::checkpoint::RunnerState;
use crate::core::folder::{self, RunLayout, StartGuard};
use crate::core::runner::{Algorithm, Done, RunEnd, RunLoop, RunOptions, resume};
use crate::dist::{self, rank_seed};
use crate::env_state::RankEnvState;
use crate::environment::Environment;
use crate::error::{Result, TrainError};
use crate::faults::Faults;
use crate::metrics::{EpisodeStat, MetricsRecord, PerfMetrics, RolloutMetrics, mean};
use crate::policy::{new_learner, obs_layout};
use crate::seeds::{self, derive_seed};
use crate::tasks::TrainingTasks;
use crate::terrain::Terrain;

/// How a call to [`train`] ended.
pub type TrainSummary = RunEnd;

/// Options of one call of [`train`].
pub type TrainOptions = RunOptions;

/// Trains with the task source of `cfg.tasks.source`.
pub fn train(cfg: Option<&TrainConfig>, out: &Path, opts: &TrainOptions) -> Result<TrainSummary> {
    train_with(cfg, out, opts, &mut |cfg, terrain, ctx| {
        crate::sources::task_source(cfg.tasks.source, cfg, terrain, ctx.num_envs, ctx.run_dir)
    })
}

/// What a task-source factory gets besides the configuration and terrain.
pub struct FactoryContext<'a> {
    /// The run folder.
    pub run_dir: &'a Path,
    /// The learner's device.
    pub device: Device,
    /// This rank's environments (`runner.num_envs` is all ranks').
    pub num_envs: usize,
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
    if let Some(c) = cfg {
        c.validate()?;
    }
    // Several ranks (mpirun): rank 0 alone writes the run folder; the others
    // take the configuration it runs (with this call's stopping rules).
    let comm = tacl_dist::world();
    if let Some(c) = cfg {
        // Before anything is written: every rank refuses the same way.
        dist::envs_of_rank(c, &*comm)?;
    }
    // A new run loads the initial policy the configuration names (its copy
    // in the run folder holds the same bytes): errors name the user's file.
    let given_init = cfg.and_then(|c| c.runner.kind.init_policy.clone());
    let guard = StartGuard::new(out, !opts.resume && comm.is_root());
    let cfg = dist::root_config(&*comm, || folder::prepare(cfg, out, opts.resume))?;
    let mut alg = PpoRun::build(&cfg, out, comm.clone(), make_tasks)?;
    let state = alg.start(out, opts, given_init.as_deref())?;
    let steps_per_iteration = (cfg.runner.num_envs * cfg.runner.steps_per_env) as u64;
    let call = RunLoop {
        out,
        opts,
        comm,
        steps_per_iteration,
        guard,
    };
    call.run(&cfg.runner, &mut alg, state)
}

/// PPO over one rank's environments.
struct PpoRun<'a> {
    cfg: &'a TrainConfig,
    rank: usize,
    env: Environment,
    ppo: Ppo,
    storage: RolloutStorage,
    obs: Vec<f32>,
    /// The iteration's action delay, rollout sums (step rewards, segment
    /// successes, segments) and update statistics, for its metrics line.
    delay: usize,
    sums: [f64; 3],
    stats: Option<(UpdateStats, Option<f64>)>,
    curriculum: Option<tacl_curriculum::tacl::UpdateLog>,
    comm: Arc<dyn Comm>,
    /// Whether checkpoints keep the environments' state (every run begun
    /// since they can; a run resumed from an older checkpoint goes on
    /// restarting its environments at every save interval, as it began).
    keeps_env_state: bool,
    /// Every rank's encoded environment state, on rank 0 before a save.
    env_states: Vec<Vec<u8>>,
    /// Whether the environments came back from a checkpoint (no restart).
    restored: bool,
}

impl<'a> PpoRun<'a> {
    /// The learner, then this rank's environments and task source (in this
    /// order: both draw from libtorch's generator).
    fn build(
        cfg: &'a TrainConfig,
        out: &Path,
        comm: Arc<dyn Comm>,
        make_tasks: &mut TaskFactory,
    ) -> Result<Self> {
        let rank = comm.rank();
        let n_envs = dist::envs_of_rank(cfg, &*comm)?;
        let dev = crate::config::device(&cfg.runner.device)?;
        tch::set_num_threads(cfg.runner.num_threads as i32);
        let (terrain, vec_env) = Environment::parts(
            cfg,
            n_envs,
            cfg.runner.num_threads,
            rank_seed(cfg.seed, rank),
        )?;
        tch::manual_seed(cfg.seed as i64);
        let mut ppo = new_learner(cfg, dev)?;
        ppo.set_comm(comm.clone());
        let ctx = FactoryContext {
            run_dir: out,
            device: dev,
            num_envs: n_envs,
        };
        let mut tasks = make_tasks(cfg, &terrain, &ctx)?;
        tasks.set_comm(comm.clone());
        let n_obs = obs_layout().num_obs();
        Ok(Self {
            cfg,
            rank,
            env: Environment::assemble(cfg.clone(), terrain, vec_env, tasks),
            ppo,
            storage: RolloutStorage::new(cfg.runner.steps_per_env, n_envs, n_obs, NUM_JOINTS),
            obs: vec![0.0; n_envs * n_obs],
            delay: 0,
            sums: [0.0; 3],
            stats: None,
            curriculum: None,
            comm,
            keeps_env_state: true,
            env_states: Vec::new(),
            restored: false,
        })
    }

    /// The counters to start from: a resume point's (loaded into the
    /// learner and the task source), or a new run's, from its initial
    /// policy when it names one. Every rank then holds rank 0's weights.
    fn start(
        &mut self,
        out: &Path,
        opts: &RunOptions,
        given: Option<&Path>,
    ) -> Result<RunnerState> {
        let r = &self.cfg.runner;
        let mut state = RunnerState {
            method: self.env.tasks.method(),
            ..Default::default()
        };
        let resumed = match opts.resume {
            true => resume(out, r.save_interval, |dir| self.load(dir))?,
            false => None,
        };
        if opts.resume && self.rank == 0 {
            folder::record_resume_rules(self.cfg, out)?;
        }
        if let Some(s) = resumed {
            state = s;
        } else if let Some(p) = given.or(r.kind.init_policy.as_deref()) {
            self.ppo.load_weights(p)?;
            if self.rank == 0 {
                eprintln!("initial policy from {}", p.display());
            }
        }
        self.ppo.broadcast_from_root();
        Ok(state)
    }

    fn seed(&self, purpose: u64, it: u64) -> u64 {
        rank_seed(derive_seed(self.cfg.seed, purpose, it), self.rank)
    }
}

impl Algorithm for PpoRun<'_> {
    type Record = MetricsRecord;

    fn restarts_before(&self, it: u64, first: bool, save_interval: u64) -> bool {
        match self.keeps_env_state {
            true => first && !self.restored,
            false => first || it.is_multiple_of(save_interval),
        }
    }

    fn restart(&mut self, it: u64) -> Result<()> {
        let (tasks_seed, env_seed) = (self.seed(seeds::TASKS, it), self.seed(seeds::ENV, it));
        let e = &mut self.env;
        e.tasks.reseed(tasks_seed);
        e.env.restart(env_seed, e.tasks.as_mut())?;
        Ok(())
    }

    fn collect(&mut self, it: u64, episodes: &mut Vec<EpisodeStat>) -> Result<()> {
        tch::manual_seed(self.seed(seeds::TORCH, it) as i64 & i64::MAX);
        self.delay = self.cfg.action_delay_at(it);
        let e = &mut self.env;
        e.env.set_action_delay(self.delay);
        let hist = self.ppo.is_dagger_iteration(it);
        let dt_s = self.cfg.env.policy_dt_s();
        self.sums = [0.0; 3];
        self.storage.clear();
        for _ in 0..self.cfg.runner.steps_per_env {
            self.obs.copy_from_slice(e.env.observations());
            let act = self.ppo.act(&self.obs, hist);
            e.env.step(&act.actions, e.tasks.as_mut())?;
            let (rewards, dones, time_outs) = (e.env.rewards(), e.env.dones(), e.env.time_outs());
            self.ppo.record(
                &mut self.storage,
                &self.obs,
                &act,
                rewards,
                dones,
                time_outs,
            );
            self.sums[0] += rewards.iter().map(|&x| x as f64).sum::<f64>();
            for s in e.env.segment_outcomes() {
                self.sums[1] += f64::from(u8::from(s.success));
                self.sums[2] += 1.0;
            }
            let finished = e.env.finished_episodes();
            episodes.extend(finished.iter().map(|x| EpisodeStat::of(x, dt_s)));
            e.tasks.observe(e.env.segment_outcomes(), finished);
        }
        self.ppo
            .finish_rollout(&mut self.storage, e.env.observations());
        Ok(())
    }

    fn reduce(&mut self, comm: &dyn Comm) {
        comm.sum_f64(&mut self.sums);
    }

    fn update(&mut self, it: u64) -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed(seeds::PERM, it));
        let stats = self.ppo.update(&self.storage, &mut rng);
        let dagger = match self.ppo.is_dagger_iteration(it) {
            true => self.ppo.update_dagger(&self.storage, &mut rng),
            false => None,
        };
        self.stats = Some((stats, dagger));
        Ok(())
    }

    fn end_iteration(&mut self, done: u64) -> Result<()> {
        self.curriculum = self.env.tasks.end_iteration(done)?;
        Ok(())
    }

    fn record(&mut self, d: &Done) -> Result<MetricsRecord> {
        let (stats, dagger) = self.stats.take().expect("the update ran");
        let [step_rewards, successes, segments] = self.sums;
        let steps = d.steps as f64;
        let mut record = MetricsRecord::new(
            &d.state.progress(),
            d.window,
            &stats,
            dagger,
            RolloutMetrics {
                mean_step_reward: step_rewards / steps,
                segment_success: (segments > 0.0).then(|| successes / segments),
                segments: segments as usize,
                action_delay_steps: self.delay,
            },
            PerfMetrics {
                steps_per_s: steps / d.phases.iteration_s,
                collect_s: d.phases.collect_s,
                learn_s: d.phases.learn_s,
                curriculum_s: d.phases.curriculum_s,
                allreduce_s: (self.comm.size() > 1).then_some(stats.allreduce_s),
            },
        );
        record.tasks = self
            .env
            .tasks
            .scalars()
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        record.curriculum = self.curriculum.take();
        Ok(record)
    }

    fn message(&self, rec: &MetricsRecord, window: &VecDeque<EpisodeStat>) -> String {
        let completion = rec
            .episode
            .waypoint_completion
            .map_or("-".into(), |c| format!("{:.1} %", 100.0 * c));
        let ret = mean(window.iter().map(|e| e.episode_return as f64))
            .map_or("-".into(), |c| format!("{c:.2}"));
        format!(
            "{:.0} steps/s  completion {completion}  return {ret}",
            rec.perf.steps_per_s
        )
    }

    fn after_iteration(&mut self, _it: u64, faults: &Faults) -> Result<()> {
        if let Some(p) = &faults.rank_weights {
            self.ppo.vs.save(p).map_err(|e| TrainError::io(p, e))?;
        }
        Ok(())
    }

    fn before_checkpoint(&mut self) -> Result<()> {
        self.env.tasks.before_checkpoint()?;
        if self.keeps_env_state {
            let mine = RankEnvState::of(&self.env, self.rank)?.encode()?;
            self.env_states = self.comm.gather(0, &mine);
        }
        Ok(())
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let weights = dir.join(RunLayout::POLICY);
        self.ppo
            .vs
            .save(&weights)
            .map_err(|e| TrainError::io(&weights, e))?;
        self.ppo.save_optimizer(&dir.join(RunLayout::OPTIMIZER))?;
        let tdir = dir.join(RunLayout::TASKS);
        std::fs::create_dir_all(&tdir).map_err(|e| TrainError::io(&tdir, e))?;
        self.env.tasks.save(&tdir)?;
        match self.keeps_env_state {
            true => RankEnvState::write_all(dir, &self.env_states),
            false => Ok(()),
        }
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.ppo.load_weights(&dir.join(RunLayout::POLICY))?;
        self.ppo.load_optimizer(&dir.join(RunLayout::OPTIMIZER))?;
        self.env.tasks.load(&dir.join(RunLayout::TASKS))?;
        // A checkpoint of a run that restarts its environments has none.
        self.keeps_env_state = dir.join(RunLayout::ENV_STATE).is_dir();
        self.restored = false;
        if !self.keeps_env_state {
            return Ok(());
        }
        let ranks = RankEnvState::ranks_in(dir)?;
        if ranks == self.comm.size() {
            RankEnvState::read(dir, self.rank)?.restore(&mut self.env)?;
            self.restored = true;
        } else if self.rank == 0 {
            eprintln!(
                "{}: written by {ranks} ranks, resumed by {}: the environments restart \
                 (every rank's tasks are kept)",
                dir.display(),
                self.comm.size()
            );
        }
        Ok(())
    }
}
