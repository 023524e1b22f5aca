//! One trial rendered to an MP4: a camera that follows the robot, the
//! trial's waypoints and segments as markers coloured by how each segment
//! ended, a text overlay (run, iteration, trial, time, commanded speed,
//! outcome), a distillation's depth frame in a corner, and optionally a PNG
//! still of one frame.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use mujoco_rs::prelude::MjData;
use tacl_eval::{Protocol, ProtocolConfig};

use crate::error::{RenderError, Result};
use crate::markers::{Progress, markers};
use crate::replay::Replay;
use crate::{FrameRenderer, Mp4Writer, View};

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
    /// The action delay, policy steps; none: the one the checkpoint last
    /// trained with (as `tacl eval`).
    pub action_delay_steps: Option<usize>,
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

/// Renders the trial `a` names into `a.out`.
pub fn render_trial(a: &TrialVideo) -> Result<Rendered> {
    check_output(a)?;
    let mut r = Replay::open(
        &a.run,
        a.checkpoint,
        a.protocol,
        &a.protocol_config,
        a.trajectory.as_deref(),
        a.seed,
    )?;
    if let Some(d) = a.action_delay_steps {
        r.set_action_delay(d)?;
    }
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

impl Replay {
    /// Renders trial `k` with the output settings of `a` (its `run`,
    /// `protocol`, `trial` and `trajectory` are not read).
    pub fn render(&self, k: usize, a: &TrialVideo) -> Result<Rendered> {
        check_output(a)?;
        let trial = self.trial(k)?;
        let cfg = &self.env;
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
