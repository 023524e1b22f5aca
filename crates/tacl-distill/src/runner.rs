//! The DAgger loop (the reference's `learn_vision`, section 7): the student
//! acts (its actions, detached and noise-free, drive the environments), the
//! frozen teacher labels every step, and one update an iteration minimises
//! the action error over every step plus the yaw error over every frame,
//! backpropagating through the GRU over the iteration's frames. Checkpoints
//! restart the environments, cameras and GRU states, so a resumed run
//! continues exactly as the uninterrupted one.

use std::collections::VecDeque;
use std::path::Path;
use std::time::Instant;

use tacl_learn::optim::Adam;
use tacl_learn::student::{DepthEncoder, mean_l2_error};
use tacl_learn::tch::{self, Device, Kind, Tensor};
use tacl_sim::camera::DepthRig;
use tacl_train::core::checkpoint::RunnerState;
use tacl_train::core::folder::{self, RunLayout, StartGuard};
use tacl_train::core::runner::{Algorithm, Done, RunEnd, RunLoop, RunOptions, resume};
use tacl_train::environment::Environment;
use tacl_train::error::{Result, TrainError};
use tacl_train::metrics::{EpisodeMetrics, EpisodeStat};
use tacl_train::seeds::{self, derive_seed};

use crate::metrics::{DistillLosses, DistillPerf, DistillRecord};
use crate::tasks::distill_tasks;
use tacl_student::config::{DistillConfig, YawSource};
use tacl_student::run_dir::load_teacher;
use tacl_student::student::{Student, teacher_action, tensor, to_vec};

/// Seed purpose of the cameras' pitches and noise.
const CAMERA: u64 = 11;

/// Options of one call of [`distill`].
pub type DistillOptions = RunOptions;

/// How a call of [`distill`] ended.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DistillSummary {
    /// The run core's account of the call.
    #[serde(flatten)]
    pub run: RunEnd,
    /// The last update's action loss.
    pub action_loss: f64,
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

/// DAgger over the distillation's environments and cameras.
struct Dagger<'a> {
    cfg: &'a DistillConfig,
    teacher: &'a tacl_learn::Ppo,
    student: &'a Student,
    opt: Adam,
    /// Updates skipped for a non-finite gradient, in all.
    skipped: u64,
    env: Environment,
    rig: DepthRig,
    dev: Device,
    /// The GRU state, and the latent and yaw of the last frame.
    state: Tensor,
    held: Option<(Tensor, Tensor)>,
    new_frame: bool,
    /// The iteration's rollout, then its losses.
    rollout: Option<Rollout>,
    losses: (f64, f64, f64),
}

impl Dagger<'_> {
    /// One iteration's steps with the student acting.
    fn steps(&mut self, episodes: &mut Vec<EpisodeStat>) -> Result<Rollout> {
        let (s, dev) = (self.student, self.dev);
        let steps = self.cfg.runner.steps_per_env;
        let [w, h] = self.cfg.camera.output_px;
        let n_obs = s.actor.layout.num_obs();
        let tol = self.cfg.learn.yaw_tolerance_rad;
        let wrap = self.cfg.learn.wrap_yaw;
        let reach = self.cfg.student.yaw_scale;
        let dt_s = self.env.env.config().policy_dt_s();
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
            let obs = tensor(self.env.env.observations(), n_obs, dev);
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
            self.env.env.step(&act, self.env.tasks.as_mut())?;
            for o in self.env.env.segment_outcomes() {
                r.segments.0 += usize::from(o.success);
                r.segments.1 += 1;
            }
            episodes.extend(
                self.env
                    .env
                    .finished_episodes()
                    .iter()
                    .map(|e| EpisodeStat::of(e, dt_s)),
            );
            self.env.tasks.observe(
                self.env.env.segment_outcomes(),
                self.env.env.finished_episodes(),
            );
            let done = Tensor::from_slice(self.env.env.dones()).to_device(dev);
            self.state = DepthEncoder::reset_where(&self.state, &done);
            let t = Instant::now();
            self.new_frame = self.rig.observe(&self.env.env, self.env.env.dones());
            r.render_s += t.elapsed().as_secs_f64();
        }
        r.predicted_rows /= steps as f64;
        r.out_of_reach /= r.yaw_true.len().max(1) as f64;
        Ok(r)
    }
}

impl Algorithm for Dagger<'_> {
    type Record = DistillRecord;

    /// Restarts environments, cameras and GRU states at iteration `it`.
    fn restart(&mut self, it: u64) -> Result<()> {
        let seed = self.cfg.seed;
        let e = &mut self.env;
        e.tasks.reseed(derive_seed(seed, seeds::TASKS, it));
        e.env
            .restart(derive_seed(seed, seeds::ENV, it), e.tasks.as_mut())?;
        self.rig.restart_seeded(derive_seed(seed, CAMERA, it));
        self.new_frame = self.rig.observe(&e.env, &[]);
        self.state = self.student.encoder.zero_state(e.env.num_envs() as i64);
        self.held = None;
        Ok(())
    }

    fn collect(&mut self, _it: u64, episodes: &mut Vec<EpisodeStat>) -> Result<()> {
        self.rollout = Some(self.steps(episodes)?);
        Ok(())
    }

    fn update(&mut self, _it: u64) -> Result<()> {
        let ro = self.rollout.as_ref().expect("collected");
        self.losses = update(&mut self.opt, ro, self.cfg.learn.max_grad_norm);
        if !self.losses.2.is_finite() {
            self.skipped += 1;
        }
        // The graph ends with the update: the GRU state and the held
        // latent carry their values, not their history, into the next one.
        self.state = self.state.detach();
        self.held = self.held.take().map(|(l, y)| (l.detach(), y.detach()));
        Ok(())
    }

    fn record(&mut self, d: &Done) -> Result<DistillRecord> {
        let ro = self.rollout.take().expect("collected");
        let (action, yaw, grad_norm) = self.losses;
        Ok(DistillRecord {
            iteration: d.state.iteration,
            env_steps: d.state.env_steps,
            wall_s: d.state.wall_s,
            loss: DistillLosses {
                action,
                yaw,
                grad_norm,
                skipped_updates: self.skipped,
            },
            episode: EpisodeMetrics::of(d.window),
            segment_success: (ro.segments.1 > 0)
                .then(|| ro.segments.0 as f64 / ro.segments.1 as f64),
            yaw_predicted_share: ro.predicted_rows,
            yaw_target_out_of_reach: ro.out_of_reach,
            perf: DistillPerf {
                steps_per_s: d.steps as f64 / d.phases.iteration_s,
                collect_s: d.phases.collect_s,
                render_s: ro.render_s,
                learn_s: d.phases.learn_s,
            },
        })
    }

    fn message(&self, rec: &DistillRecord, _window: &VecDeque<EpisodeStat>) -> String {
        let completion = rec
            .episode
            .waypoint_completion
            .map_or("-".into(), |c| format!("{:.1} %", 100.0 * c));
        format!(
            "{:.0} steps/s  action loss {:.3}  yaw loss {:.3}  completion {completion}",
            rec.perf.steps_per_s, rec.loss.action, rec.loss.yaw
        )
    }

    fn save(&self, dir: &Path) -> Result<()> {
        crate::checkpoint::save(self.student, &self.opt, self.skipped, dir)?;
        let tdir = dir.join(RunLayout::TASKS);
        std::fs::create_dir_all(&tdir).map_err(|e| TrainError::io(&tdir, e))?;
        self.env.tasks.save(&tdir)
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.skipped = crate::checkpoint::load(self.student, &mut self.opt, dir)?;
        self.env.tasks.load(&dir.join(RunLayout::TASKS))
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
    let guard = StartGuard::new(out, !opts.resume);
    let cfg = folder::prepare(cfg, out, opts.resume)?;
    let r = &cfg.runner;
    // Before libtorch's workers and the simulator's pool start: they inherit it.
    let _denormals = tacl_learn::denormal::flush_denormals(r.kind.flush_denormals);
    let dev = tacl_train::config::device(&r.device)?;
    tch::set_num_threads(r.num_threads as i32);
    let mut teacher = load_teacher(out)?;
    if dev != Device::Cpu {
        teacher.ppo.vs.set_device(dev);
    }
    let tcfg = &teacher.config;
    let (terrain, mut env) = Environment::parts(tcfg, r.num_envs, r.num_threads, cfg.seed)?;
    env.set_action_delay(cfg.action_delay(&teacher));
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
    let mut alg = Dagger {
        cfg: &cfg,
        teacher: &teacher.ppo,
        student: &student,
        opt: Adam::new(student.trained_parameters(), cfg.learn.learning_rate),
        skipped: 0,
        env: Environment::assemble(tcfg.clone(), terrain, env, tasks),
        rig,
        dev,
        state: Tensor::zeros([1], (Kind::Float, dev)),
        held: None,
        new_frame: false,
        rollout: None,
        losses: (f64::NAN, f64::NAN, f64::NAN),
    };
    let mut state = RunnerState {
        method: alg.env.tasks.method(),
        ..Default::default()
    };
    if opts.resume {
        if let Some(s) = resume(out, r.save_interval, |dir| alg.load(dir))? {
            state = s;
        }
        folder::record_resume_rules(&cfg, out)?;
    }
    let call = RunLoop {
        out,
        opts,
        comm: std::sync::Arc::new(tacl_dist::Single),
        steps_per_iteration: (r.num_envs * r.steps_per_env) as u64,
        guard,
    };
    let run = call.run(r, &mut alg, state)?;
    Ok(DistillSummary {
        run,
        action_loss: alg.losses.0,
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
