//! One trial of a run's deterministic policy (the deployed one, as
//! `tacl eval` runs it) rendered to an MP4: a camera that follows the robot,
//! the trial's waypoints and segments as markers coloured by how each
//! segment ended, a text overlay (run, iteration, trial, time, commanded
//! speed, outcome), and optionally a PNG still of one frame. [`Replay`] also
//! replays trials without drawing them, to pick which one to show. A
//! distillation's run folder (`tacl distill`) replays its depth student on
//! the teacher's map, the frame the student sees drawn in a corner.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use mujoco_rs::prelude::MjData;
use tacl_distill::policy::StudentPolicy;
use tacl_distill::student::Student;
use tacl_eval::protocol::Trial;
use tacl_eval::rollout::{TeacherPolicy, TrialPolicy};
use tacl_eval::{EvalOptions, Protocol, ProtocolConfig};
use tacl_sim::camera::DepthCameraConfig;
use tacl_sim::{EpisodeInfo, SegmentEnd, TaskSource, Trajectory, VecEnv};
use tacl_terrain::HeightMap;
use tacl_train::export::LoadedRun;

use crate::error::{RenderError, Result};
use crate::{FrameRenderer, Marker, Mp4Writer, View};

/// What to render.
#[derive(Clone, Debug)]
pub struct TrialVideo {
    /// Run folder.
    pub run: PathBuf,
    /// Checkpoint iteration (none: the newest that loads).
    pub checkpoint: Option<u64>,
    /// The protocol whose trial it is.
    pub protocol: Protocol,
    /// Which trial, as `tacl eval` numbers them (with `trajectory`: which
    /// trajectory of the file, from 0).
    pub trial: usize,
    /// A trajectory file (as `tasks.file` takes) on the run's own map, in
    /// place of the protocol's trials.
    pub trajectory: Option<PathBuf>,
    /// Sizes of the protocol's trials (as `tacl eval --protocol-config`),
    /// so that trial k is the evaluation's trial k.
    pub protocol_config: ProtocolConfig,
    /// Seed of the trials and the environment.
    pub seed: u64,
    /// The MP4.
    pub out: PathBuf,
    /// Frame size, pixels (even, within the model's offscreen buffer).
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// Frames per second, [1, 50].
    pub fps: f64,
    /// Also save the frame at this episode time, s, as a PNG (the last
    /// frame when the episode ends before).
    pub still: Option<(PathBuf, f64)>,
}

/// Hands the one trial to the environment, every time it asks.
struct OneTrial(Vec<[f32; 2]>);

impl TaskSource for OneTrial {
    fn next_task(&mut self, _env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        task.id = 0;
        task.level = None;
        task.waypoints_m.clear();
        task.waypoints_m.extend_from_slice(&self.0);
        Ok(())
    }
}

/// How far a trial has come, for its markers: the waypoints reached, and
/// how the episode ended once it has.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Progress {
    /// Waypoints reached (the start excluded).
    pub reached: usize,
    /// The episode is over: `Some(fell)`.
    pub ended: Option<bool>,
}

const BLUE: [f32; 4] = [0.2, 0.4, 1.0, 1.0];
const GREEN: [f32; 4] = [0.1, 0.85, 0.2, 1.0];
const YELLOW: [f32; 4] = [1.0, 0.9, 0.1, 1.0];
const ORANGE: [f32; 4] = [1.0, 0.55, 0.0, 1.0];
const RED: [f32; 4] = [0.9, 0.1, 0.1, 1.0];
const WHITE: [f32; 4] = [0.95, 0.95, 0.95, 1.0];

/// Waypoint `k` (0 = the start): blue start, green reached, yellow the
/// current goal, red where a fall ended the episode, orange where it ran out
/// of time, white ahead.
fn waypoint_colour(k: usize, p: Progress) -> [f32; 4] {
    match k {
        0 => BLUE,
        k if k <= p.reached => GREEN,
        k if k == p.reached + 1 => match p.ended {
            None => YELLOW,
            Some(true) => RED,
            Some(false) => ORANGE,
        },
        _ => WHITE,
    }
}

/// The dots of segment `i`: its curriculum label once it has one (green in
/// time, orange over its time limit, red at a fall or the episode's end;
/// a late waypoint is still reached), else the colour of its end waypoint.
fn segment_colour(i: usize, ends: &[Option<SegmentEnd>], p: Progress) -> [f32; 4] {
    match ends.get(i).copied().flatten() {
        Some(SegmentEnd::Reached) => GREEN,
        Some(SegmentEnd::Timeout) => ORANGE,
        Some(SegmentEnd::Fall) | Some(SegmentEnd::EpisodeEnd) => RED,
        None => waypoint_colour(i + 1, p),
    }
}

/// What a rendered trial came to.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// Frames written.
    pub frames: usize,
    /// Episode seconds shown.
    pub episode_s: f64,
    /// The checkpoint's iteration.
    pub iteration: u64,
    /// Goals reached, of how many.
    pub goals: (u32, u32),
    /// The episode ended in a fall.
    pub fell: bool,
    /// Frames/s of the renderer alone.
    pub render_fps: f64,
    /// Wall time in all, s.
    pub wall_s: f64,
}

/// The waypoints (spheres) and the segments between them (dots every
/// 0.2 m), coloured by the trial's progress and the segments' labels.
pub(crate) fn markers(
    w: &[[f32; 2]],
    ends: &[Option<SegmentEnd>],
    progress: Progress,
    map: &tacl_terrain::HeightMap,
) -> Vec<Marker> {
    let at =
        |x: f32, y: f32, lift: f64| [x as f64, y as f64, map.sample_bilinear(x, y) as f64 + lift];
    let mut out: Vec<Marker> = w
        .iter()
        .enumerate()
        .map(|(k, p)| Marker {
            pos_m: at(p[0], p[1], 0.05),
            radius_m: 0.08,
            rgba: waypoint_colour(k, progress),
        })
        .collect();
    for (i, s) in w.windows(2).enumerate() {
        let len = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
        let n = (len / 0.2).floor() as usize;
        let mut rgba = segment_colour(i, ends, progress);
        rgba[3] = 0.8;
        for j in 1..n {
            let t = j as f32 / n as f32;
            let (x, y) = (
                s[0][0] + t * (s[1][0] - s[0][0]),
                s[0][1] + t * (s[1][1] - s[0][1]),
            );
            out.push(Marker {
                pos_m: at(x, y, 0.03),
                radius_m: 0.025,
                rgba,
            });
        }
    }
    out.truncate(crate::frame::MAX_MARKERS);
    out
}

/// Renders the trial `a` names into `a.out`.
pub fn render_trial(a: &TrialVideo) -> Result<Rendered> {
    check_output(a)?;
    let r = Replay::open(
        &a.run,
        a.checkpoint,
        a.protocol,
        &a.protocol_config,
        a.trajectory.as_deref(),
        a.seed,
    )?;
    r.render(a.trial, a)
}

/// Ranges of the output settings, checked before anything is loaded.
fn check_output(a: &TrialVideo) -> Result<()> {
    if !(a.fps.is_finite() && (1.0..=50.0).contains(&a.fps)) {
        return Err(RenderError::Config {
            field: "--fps".into(),
            reason: format!("{} is outside [1, 50]", a.fps),
        });
    }
    if let Some((_, t_s)) = &a.still
        && !(t_s.is_finite() && *t_s >= 0.0)
    {
        return Err(RenderError::Config {
            field: "--still-at-s".into(),
            reason: format!("{t_s} is outside [0, inf)"),
        });
    }
    crate::video::check_size(a.width, a.height)
}

/// A distillation's student and its camera.
struct StudentParts {
    student: Student,
    camera: DepthCameraConfig,
    learn: tacl_distill::config::LearnConfig,
    iteration: u64,
}

/// A run's checkpoint and a set of trials to replay one at a time, each on
/// one environment with the deterministic policy: the same trial and seed
/// replay the same episode, drawn or not.
pub struct Replay {
    run: LoadedRun,
    student: Option<StudentParts>,
    run_dir: PathBuf,
    map: Arc<HeightMap>,
    trials: Vec<Trial>,
    /// How the overlay names trial k: "<what> k".
    what: String,
    seed: u64,
}

impl Replay {
    /// The trials of `protocol` (sized by `protocol_config`) on the run's checkpoint (the newest that
    /// loads when `checkpoint` is none), or of a trajectory file on the run's
    /// own map.
    pub fn open(
        run_dir: &Path,
        checkpoint: Option<u64>,
        protocol: Protocol,
        protocol_config: &ProtocolConfig,
        trajectory: Option<&Path>,
        seed: u64,
    ) -> Result<Self> {
        let (run, student) = if tacl_distill::run_dir::is_distill_run(run_dir) {
            let s = tacl_distill::eval::load_student(run_dir, checkpoint)?;
            let parts = StudentParts {
                student: s.student,
                camera: s.config.camera,
                learn: s.config.learn,
                iteration: s.state.iteration,
            };
            (s.teacher, Some(parts))
        } else {
            (tacl_train::export::load_run(run_dir, checkpoint)?, None)
        };
        let terrain = tacl_train::terrain::load_terrain(&run.config)?;
        let (map, trials, what) = match trajectory {
            None => {
                let opts = EvalOptions {
                    protocol: protocol_config.clone(),
                    num_envs: 1,
                    num_threads: 1,
                    seed,
                    progress: false,
                };
                let (map, trials) = tacl_eval::eval::build_trials(protocol, &run, &terrain, &opts)?;
                (map, trials, format!("{protocol} trial"))
            }
            Some(file) => {
                let all = tacl_tasks::io::load(file).map_err(|e| RenderError::Config {
                    field: "--trajectory".into(),
                    reason: e.to_string(),
                })?;
                let mut trials = Vec::with_capacity(all.len());
                for (k, t) in all.into_iter().enumerate() {
                    t.check_on(&terrain.map).map_err(|r| RenderError::Config {
                        field: "--trajectory".into(),
                        reason: format!("{}: trajectory {k}: {r}", file.display()),
                    })?;
                    trials.push(Trial {
                        waypoints_m: t.waypoints_m,
                        labels: Default::default(),
                    });
                }
                let name = file.file_name().unwrap_or_default().to_string_lossy();
                (terrain.map.clone(), trials, format!("{name} trajectory"))
            }
        };
        Ok(Self {
            run,
            student,
            run_dir: run_dir.to_path_buf(),
            map,
            trials,
            what,
            seed,
        })
    }

    /// A distillation's student reads the yaw errors of `yaw` (its run's
    /// `learn.yaw_source` until this is called); no effect on a teacher.
    pub fn set_student_yaw(&mut self, yaw: tacl_distill::config::YawSource) {
        if let Some(s) = &mut self.student {
            s.learn.yaw_source = yaw;
        }
    }

    /// The trials, as `tacl eval` numbers them.
    pub fn trials(&self) -> &[Trial] {
        &self.trials
    }

    /// The checkpoint's iteration (the student's, for a distillation).
    pub fn iteration(&self) -> u64 {
        self.student
            .as_ref()
            .map_or(self.run.iteration, |s| s.iteration)
    }

    /// The map the trials run on.
    pub fn map(&self) -> &Arc<HeightMap> {
        &self.map
    }

    /// The run's robot.
    pub fn robot(&self) -> Result<tacl_sim::RobotSpec> {
        Ok(self.run.config.robot_spec()?)
    }

    /// Seconds of one policy step.
    pub fn policy_dt_s(&self) -> f64 {
        self.run.config.effective_env().policy_dt_s()
    }

    /// How the overlay names a trial ("<protocol> trial", "<file> trajectory").
    pub fn what(&self) -> &str {
        &self.what
    }

    pub(crate) fn trial(&self, k: usize) -> Result<&Trial> {
        self.trials.get(k).ok_or_else(|| RenderError::Config {
            field: "--trial".into(),
            reason: format!(
                "--trial {k} is outside [0, {}) (the {}s of this run)",
                self.trials.len(),
                self.what
            ),
        })
    }

    /// Runs trial `k` to its end, calling `each` before every step and once
    /// more at the end (with the episode's outcome, and the depth frame a
    /// student sees).
    pub(crate) fn episode(
        &self,
        k: usize,
        mut each: impl FnMut(
            &VecEnv,
            u64,
            &[Option<SegmentEnd>],
            Option<&EpisodeInfo>,
            Option<&[f32]>,
        ) -> Result<()>,
    ) -> Result<EpisodeInfo> {
        let trial = self.trial(k)?;
        let mut cfg = self.run.config.effective_env();
        cfg.episode.init_at_random_episode_length = false;
        let robot = self.run.config.robot_spec()?;
        let mut env = VecEnv::new(cfg, &robot, self.map.clone(), 1, 1, self.seed)?;
        let mut source = OneTrial(trial.waypoints_m.clone());
        env.reset(&mut source)?;
        let mut teacher = TeacherPolicy(&self.run.ppo);
        let mut student = self.student.as_ref().map(|s| {
            StudentPolicy::new(
                &s.student,
                s.camera.clone(),
                s.learn.yaw_source,
                s.learn.wrap_yaw,
                1,
                self.seed,
            )
        });
        let policy: &mut dyn TrialPolicy = match student.as_mut() {
            Some(s) => s,
            None => &mut teacher,
        };
        policy.start(&env)?;
        let mut ends: Vec<Option<SegmentEnd>> = vec![None; trial.waypoints_m.len() - 1];
        let mut step = 0u64;
        loop {
            let policy: &mut dyn TrialPolicy = match student.as_mut() {
                Some(s) => s,
                None => &mut teacher,
            };
            let actions = policy.act(&env)?;
            let depth = student.as_ref().and_then(|s| s.frame(0));
            if let Some(e) = env.finished_episodes().first().cloned() {
                each(&env, step, &ends, Some(&e), depth)?;
                return Ok(e);
            }
            each(&env, step, &ends, None, depth)?;
            env.step(&actions, &mut source)?;
            let policy: &mut dyn TrialPolicy = match student.as_mut() {
                Some(s) => s,
                None => &mut teacher,
            };
            policy.stepped(&env)?;
            step += 1;
            for s in env.segment_outcomes() {
                if let Some(e) = ends.get_mut(s.segment as usize) {
                    *e = Some(s.end);
                }
            }
        }
    }

    /// How trial `k` ends when replayed (not drawn).
    pub fn outcome(&self, k: usize) -> Result<EpisodeInfo> {
        self.episode(k, |_, _, _, _, _| Ok(()))
    }

    /// Renders trial `k` with the output settings of `a` (its `run`,
    /// `protocol`, `trial` and `trajectory` are not read).
    pub fn render(&self, k: usize, a: &TrialVideo) -> Result<Rendered> {
        check_output(a)?;
        let trial = self.trial(k)?;
        let cfg = self.run.config.effective_env();
        let dt_s = cfg.policy_dt_s();
        let every = ((1.0 / dt_s) / a.fps).round().max(1.0) as u64;
        let max_steps = (cfg.episode.episode_length_s / dt_s).ceil() as u64;
        let robot = self.run.config.robot_spec()?;
        let (model, layout) = crate::shaded_model(&robot, &self.map)?;
        let model = Arc::new(model);
        let base = layout.base_body;
        let mut renderer = FrameRenderer::new(&model, a.width, a.height, base, View::default())?;
        if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                RenderError::Encoder(format!("{}: cannot create: {e}", dir.display()))
            })?;
        }
        let mut video = Mp4Writer::create(&a.out, a.width, a.height, 1.0 / (dt_s * every as f64))?;
        let mut shown = MjData::new(model.clone());
        let w = &trial.waypoints_m;
        let bar = indicatif::ProgressBar::new(max_steps);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "render [{bar:30}] {pos}/{len} steps  {per_sec}  ETA {eta}",
            )
            .expect("valid template"),
        );
        let t0 = Instant::now();
        let mut render_s = 0.0;
        let mut last_step = 0u64;
        let mut still: Option<Vec<u8>> = None;
        let run_name = self.run_dir.display().to_string();
        let iteration = self.iteration();
        let e = self.episode(k, |env, step, ends, outcome, depth| {
            bar.set_position(step);
            last_step = step;
            // The environment restarts as its episode ends: the outcome's
            // frame shows the state before, with the final count.
            let progress = match outcome {
                None => {
                    let d = env.data(0);
                    shown.qpos_mut().copy_from_slice(d.qpos());
                    shown.qvel_mut().copy_from_slice(d.qvel());
                    Progress {
                        reached: env.goals_reached(0),
                        ended: None,
                    }
                }
                Some(e) => Progress {
                    reached: e.goals_reached as usize,
                    ended: Some(e.fell),
                },
            };
            if !(step.is_multiple_of(every) || outcome.is_some()) {
                return Ok(());
            }
            shown.forward();
            let markers = markers(w, ends, progress, &self.map);
            let tr = Instant::now();
            let mut frame = renderer.render(&mut shown, &markers)?.to_vec();
            render_s += tr.elapsed().as_secs_f64();
            let status = match outcome {
                Some(e) if e.fell => format!("fell, {} of {} goals", e.goals_reached, e.num_goals),
                Some(e) => format!("ended, {} of {} goals", e.goals_reached, e.num_goals),
                None => format!("{} of {} goals", progress.reached, ends.len()),
            };
            let lines = [
                format!("{run_name}  iteration {iteration}"),
                format!("{} {k}  t {:.1} s", self.what, step as f64 * dt_s),
                format!("command {:.2} m/s  {status}", env.command(0)),
            ];
            let px = (a.height as f32 / 28.0).clamp(8.0, 22.0);
            crate::overlay::draw_lines(&mut frame, a.width, &lines, px);
            if let (Some(d), Some(s)) = (depth, &self.student) {
                let [w, h] = s.camera.output_px;
                crate::overlay::draw_depth_inset(&mut frame, a.width, a.height, d, w, h);
            }
            video.write_frame(&frame)?;
            if let Some((_, t_s)) = &a.still
                && (still.is_none() || step as f64 * dt_s <= *t_s)
            {
                still = Some(frame);
            }
            Ok(())
        })?;
        bar.finish_and_clear();
        let n = video.finish()?;
        if let (Some((path, _)), Some(f)) = (&a.still, still) {
            image::RgbImage::from_raw(a.width as u32, a.height as u32, f)
                .expect("a frame is width x height x 3")
                .save(path)
                .map_err(|e| RenderError::Encoder(format!("{}: {e}", path.display())))?;
        }
        Ok(Rendered {
            frames: n,
            episode_s: last_step as f64 * dt_s,
            iteration,
            goals: (e.goals_reached, e.num_goals),
            fell: e.fell,
            render_fps: n as f64 / render_s.max(1e-9),
            wall_s: t0.elapsed().as_secs_f64(),
        })
    }
}
