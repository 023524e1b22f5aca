//! The DAgger loop (the reference's `learn_vision`, section 7): the student
//! acts (its actions, detached and noise-free, drive the environments), the
//! frozen teacher labels every step, and one update an iteration minimises
//! the action error over every step plus the yaw error over every frame,
//! backpropagating through the GRU over the iteration's frames. Checkpoints
//! restart the environments, cameras and GRU states, so a resumed run
//! continues exactly as the uninterrupted one.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use tacl_learn::optim::Adam;
use tacl_learn::student::{DepthEncoder, mean_l2_error};
use tacl_learn::tch::{self, Device, Kind, Tensor};
use tacl_sim::VecEnv;
use tacl_sim::camera::DepthRig;
use tacl_train::checkpoint::{Checkpoints, RunnerState};
use tacl_train::error::{Result, TrainError};
use tacl_train::logger::Logger;
use tacl_train::metrics::{EpisodeMetrics, EpisodeStat, mean};
use tacl_train::run_dir::StartGuard;
use tacl_train::seeds::{self, derive_seed};
use tacl_train::terrain::load_terrain;

use crate::checkpoint::{OPTIMIZER_FILE, WEIGHTS_FILE, resume, save_optimizer};
use crate::config::{DistillConfig, YawSource};
use crate::metrics::{DistillLosses, DistillPerf, DistillRecord};
use crate::progress::{progress_bar, report};
use crate::run_dir::{self, load_teacher};
use crate::student::{Student, teacher_action, tensor, to_vec};
use crate::tasks::distill_tasks;

/// Seed purpose of the cameras' pitches and noise.
const CAMERA: u64 = 11;

/// Options of one call.
#[derive(Clone, Debug, Default)]
pub struct DistillOptions {
    /// Continue the run in the output folder from its newest resume point.
    pub resume: bool,
    /// Stop after this many iterations of this call (tests; 0: no limit).
    pub stop_after: u64,
}

/// How a call ended.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DistillSummary {
    /// Iterations in all.
    pub iterations: u64,
    /// Environment steps in all.
    pub env_steps: u64,
    /// Wall time in all, s.
    pub wall_s: f64,
    /// The last checkpoint written.
    pub checkpoint: PathBuf,
    /// The last update's action loss.
    pub action_loss: f64,
    /// Mean waypoint completion of the student's episodes in the window.
    pub waypoint_completion: f64,
}

/// What an iteration's rollout gathered for the update.
struct Rollout {
    student_actions: Vec<Tensor>,
    teacher_actions: Vec<Tensor>,
    yaw_pred: Vec<Tensor>,
    yaw_true: Vec<Tensor>,
    predicted_rows: f64,
    out_of_reach: f64,
    segments: (usize, usize),
    render_s: f64,
}

/// Whether the budget is spent.
fn budget_spent(cfg: &DistillConfig, opts: &DistillOptions, s: &RunnerState, since: u64) -> bool {
    let r = &cfg.runner;
    s.iteration >= r.max_iterations
        || (r.max_env_steps > 0 && s.env_steps >= r.max_env_steps)
        || (r.max_wall_s > 0.0 && s.wall_s >= r.max_wall_s)
        || (opts.stop_after > 0 && since >= opts.stop_after)
}

/// The loop's moving parts.
struct Loop<'a> {
    cfg: &'a DistillConfig,
    teacher: &'a tacl_learn::Ppo,
    student: &'a Student,
    env: VecEnv,
    rig: DepthRig,
    tasks: Box<dyn tacl_train::TrainingTasks>,
    dev: Device,
    state: Tensor,
    held: Option<(Tensor, Tensor)>,
    new_frame: bool,
}

impl Loop<'_> {
    /// Restarts environments, cameras and GRU states at iteration `it`.
    fn restart(&mut self, it: u64) -> Result<()> {
        let seed = self.cfg.seed;
        self.tasks.reseed(derive_seed(seed, seeds::TASKS, it));
        self.env
            .restart(derive_seed(seed, seeds::ENV, it), self.tasks.as_mut())?;
        self.rig.restart_seeded(derive_seed(seed, CAMERA, it));
        self.new_frame = self.rig.observe(&self.env, &[]);
        self.state = self.student.encoder.zero_state(self.env.num_envs() as i64);
        self.held = None;
        Ok(())
    }

    /// One iteration's steps with the student acting.
    fn rollout(&mut self, episodes: &mut Vec<EpisodeStat>) -> Result<Rollout> {
        let (s, dev) = (self.student, self.dev);
        let steps = self.cfg.runner.steps_per_env;
        let [w, h] = self.cfg.camera.output_px;
        let n_obs = s.actor.layout.num_obs();
        let tol = self.cfg.learn.yaw_tolerance_rad;
        let wrap = self.cfg.learn.wrap_yaw;
        let reach = self.cfg.student.yaw_scale;
        let dt_s = self.env.config().policy_dt_s();
        let mut r = Rollout {
            student_actions: Vec::with_capacity(steps),
            teacher_actions: Vec::with_capacity(steps),
            yaw_pred: Vec::new(),
            yaw_true: Vec::new(),
            predicted_rows: 0.0,
            out_of_reach: 0.0,
            segments: (0, 0),
            render_s: 0.0,
        };
        for _ in 0..steps {
            let obs = tensor(self.env.observations(), n_obs, dev);
            if self.new_frame || self.held.is_none() {
                let depth = tensor(self.rig.frames(), w * h, dev).view([-1, h as i64, w as i64]);
                let (out, next) = s.encode(&depth, &obs, &self.state);
                self.state = next;
                r.yaw_pred.push(out.yaw.shallow_clone());
                let target = s.true_yaw(&obs, wrap);
                r.out_of_reach += target
                    .abs()
                    .gt(reach)
                    .to_kind(Kind::Float)
                    .mean(Kind::Float)
                    .double_value(&[]);
                r.yaw_true.push(target);
                self.held = Some((out.latent, out.yaw));
            }
            let (latent, yaw) = self.held.as_ref().expect("set above");
            let yaw = yaw.detach();
            let truth = s.true_yaw(&obs, wrap);
            let close = match self.cfg.learn.yaw_source {
                YawSource::Predicted => (yaw.narrow(1, 0, 1) - truth.narrow(1, 0, 1))
                    .abs()
                    .squeeze_dim(1)
                    .lt(tol),
                YawSource::Commanded => Tensor::zeros([yaw.size()[0]], (Kind::Bool, dev)),
            };
            r.predicted_rows += close
                .to_kind(Kind::Float)
                .mean(Kind::Float)
                .double_value(&[]);
            let action = s.action(&s.actor_obs(&obs, &yaw, &truth, &close), latent);
            r.teacher_actions.push(teacher_action(self.teacher, &obs));
            let act = to_vec(&action);
            r.student_actions.push(action);
            self.env.step(&act, self.tasks.as_mut())?;
            for o in self.env.segment_outcomes() {
                r.segments.0 += usize::from(o.success);
                r.segments.1 += 1;
            }
            episodes.extend(
                self.env
                    .finished_episodes()
                    .iter()
                    .map(|e| EpisodeStat::of(e, dt_s)),
            );
            self.tasks
                .observe(self.env.segment_outcomes(), self.env.finished_episodes());
            let done = Tensor::from_slice(self.env.dones()).to_device(dev);
            self.state = DepthEncoder::reset_where(&self.state, &done);
            let t = Instant::now();
            self.new_frame = self.rig.observe(&self.env, self.env.dones());
            r.render_s += t.elapsed().as_secs_f64();
        }
        r.predicted_rows /= steps as f64;
        r.out_of_reach /= r.yaw_true.len().max(1) as f64;
        Ok(r)
    }
}

/// Distils the teacher of `cfg` (or of the run in `out` on a resume) into a
/// depth student in `out`.
pub fn distill(
    cfg: Option<&DistillConfig>,
    out: &Path,
    opts: &DistillOptions,
) -> Result<DistillSummary> {
    if let Some(c) = cfg {
        c.validate()?;
    }
    let mut guard = StartGuard::new(out, !opts.resume);
    let cfg = run_dir::prepare(cfg, out, opts.resume)?;
    let r = &cfg.runner;
    // Before libtorch's workers and the simulator's pool start: they inherit it.
    let _denormals = tacl_learn::denormal::flush_denormals(r.flush_denormals);
    let dev = tacl_train::config::device(&r.device)?;
    tch::set_num_threads(r.num_threads as i32);
    let mut teacher = load_teacher(out)?;
    if dev != Device::Cpu {
        teacher.ppo.vs.set_device(dev);
    }
    let tcfg = teacher.config.clone();
    let terrain = load_terrain(&tcfg)?;
    let env = VecEnv::new(
        tcfg.effective_env(),
        &tcfg.robot_spec()?,
        terrain.map.clone(),
        r.num_envs,
        r.num_threads,
        cfg.seed,
    )?;
    let delay = cfg.action_delay(&teacher);
    let rig = DepthRig::new(
        cfg.camera.clone(),
        &env,
        r.num_threads,
        derive_seed(cfg.seed, CAMERA, 0),
    )?;
    let tasks = distill_tasks(&cfg, &teacher, &terrain, out)?;
    // The encoder's initial weights come from libtorch's generator.
    tch::manual_seed(derive_seed(cfg.seed, seeds::TORCH, 0) as i64 & i64::MAX);
    let student = Student::new(&teacher.ppo, &tcfg.policy, cfg.student.clone(), dev)?;
    let mut opt = Adam::new(student.trained_parameters(), cfg.learn.learning_rate);
    let ckpts = Checkpoints::new(out);
    let mut state = RunnerState {
        method: tasks.method(),
        ..Default::default()
    };
    let mut skipped = 0u64;
    let mut lp = Loop {
        cfg: &cfg,
        teacher: &teacher.ppo,
        student: &student,
        env,
        rig,
        tasks,
        dev,
        state: Tensor::zeros([1], (Kind::Float, dev)),
        held: None,
        new_frame: false,
    };
    lp.env.set_action_delay(delay);
    if opts.resume
        && let Some(s) = resume(
            &ckpts,
            r.save_interval,
            &student,
            &mut opt,
            &mut skipped,
            lp.tasks.as_mut(),
        )?
    {
        state = s;
    }
    if opts.resume {
        run_dir::record_resume_rules(&cfg, out)?;
    }
    let mut logger = Logger::open(out, opts.resume.then_some(state.iteration))?;
    let mut window: VecDeque<EpisodeStat> = state.episodes.iter().cloned().collect();
    let start_it = state.iteration;
    let bar = progress_bar(&cfg, start_it);
    let call_start = Instant::now();
    let wall_at_start = state.wall_s;
    let mut last_ckpt = ckpts.latest().map(|c| c.1).unwrap_or_default();
    let mut last_loss = f64::NAN;
    let mut episodes = Vec::new();
    let mut it = start_it;
    while !budget_spent(&cfg, opts, &state, it - start_it) {
        let t0 = Instant::now();
        if it.is_multiple_of(r.save_interval) || it == start_it {
            lp.restart(it)?;
        }
        episodes.clear();
        let ro = lp.rollout(&mut episodes)?;
        for e in episodes.drain(..) {
            window.push_back(e);
            if window.len() > r.episode_window {
                window.pop_front();
            }
        }
        let collect_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let (action_loss, yaw_loss, grad_norm) = update(&mut opt, &ro, cfg.learn.max_grad_norm);
        if !grad_norm.is_finite() {
            skipped += 1;
        }
        // The graph ends with the update: the GRU state and the held
        // latent carry their values, not their history, into the next one.
        lp.state = lp.state.detach();
        lp.held = lp.held.take().map(|(l, y)| (l.detach(), y.detach()));
        let learn_s = t1.elapsed().as_secs_f64();
        it += 1;
        let steps = (r.num_envs * r.steps_per_env) as u64;
        state.iteration = it;
        state.env_steps += steps;
        state.wall_s = wall_at_start + call_start.elapsed().as_secs_f64();
        let iter_s = t0.elapsed().as_secs_f64();
        last_loss = action_loss;
        let record = DistillRecord {
            iteration: it,
            env_steps: state.env_steps,
            wall_s: state.wall_s,
            loss: DistillLosses {
                action: action_loss,
                yaw: yaw_loss,
                grad_norm,
                skipped_updates: skipped,
            },
            episode: EpisodeMetrics::of(&window),
            segment_success: (ro.segments.1 > 0)
                .then(|| ro.segments.0 as f64 / ro.segments.1 as f64),
            yaw_predicted_share: ro.predicted_rows,
            yaw_target_out_of_reach: ro.out_of_reach,
            perf: DistillPerf {
                steps_per_s: steps as f64 / iter_s,
                collect_s,
                render_s: ro.render_s,
                learn_s,
            },
        };
        logger.log(it, &record)?;
        report(bar.as_ref(), &record, r.max_iterations);
        if it.is_multiple_of(r.save_interval) || budget_spent(&cfg, opts, &state, it - start_it) {
            state.episodes = window.iter().cloned().collect();
            logger.flush();
            last_ckpt = ckpts.write(&state, r.keep_checkpoints, r.save_interval, |dir| {
                let w = dir.join(WEIGHTS_FILE);
                student.vs.save(&w).map_err(|e| TrainError::io(&w, e))?;
                save_optimizer(&opt, skipped, &dir.join(OPTIMIZER_FILE))?;
                let tdir = dir.join("tasks");
                std::fs::create_dir_all(&tdir).map_err(|e| TrainError::io(&tdir, e))?;
                lp.tasks.save(&tdir)
            })?;
            guard.disarm();
        }
    }
    guard.disarm();
    logger.flush();
    if let Some(b) = bar {
        b.finish();
    }
    Ok(DistillSummary {
        iterations: state.iteration,
        env_steps: state.env_steps,
        wall_s: state.wall_s,
        checkpoint: last_ckpt,
        action_loss: last_loss,
        waypoint_completion: mean(window.iter().map(|e| e.waypoint_completion as f64))
            .unwrap_or(0.0),
    })
}

/// One DAgger update; returns the action loss, the yaw loss and the
/// gradient norm before clipping (non-finite: the step was skipped).
fn update(opt: &mut Adam, ro: &Rollout, max_grad_norm: f64) -> (f64, f64, f64) {
    let a_s = Tensor::cat(&ro.student_actions, 0);
    let a_t = Tensor::cat(&ro.teacher_actions, 0);
    let y_p = Tensor::cat(&ro.yaw_pred, 0);
    let y_t = Tensor::cat(&ro.yaw_true, 0);
    // The two terms of `dagger_loss`, kept apart for the logs.
    let action_loss = mean_l2_error(&a_s, &a_t);
    let yaw_loss = mean_l2_error(&y_p, &y_t);
    let loss = &action_loss + &yaw_loss;
    opt.zero_grad();
    loss.backward();
    let g = opt.clip_grad_norm(max_grad_norm);
    if g.is_finite() {
        opt.step();
    }
    (action_loss.double_value(&[]), yaw_loss.double_value(&[]), g)
}
