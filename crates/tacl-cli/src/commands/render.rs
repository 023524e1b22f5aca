//! `tacl render`: one trial of a run's deterministic policy (the deployed
//! one, as `tacl eval` runs it), rendered by MuJoCo's own renderer with a
//! camera that follows the robot, the trial's waypoints and segments as
//! markers coloured by how each segment ended, a text overlay (run,
//! iteration, trial, time, commanded speed, outcome), encoded to H.264 MP4.

use std::path::{Path, PathBuf};

use anyhow::Result;
use tacl_eval::Protocol;
use tacl_render::replay::Replay;
use tacl_render::trial::{Rendered, TrialVideo, render_trial};

/// What `tacl render` and `tacl view` replay: a run's checkpoint and the
/// trials of a protocol or a trajectory file.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// Run folder.
    #[arg(long)]
    pub run: PathBuf,
    /// Checkpoint iteration (default: the newest that loads).
    #[arg(long)]
    pub checkpoint: Option<u64>,
    /// Protocol of the trials: map-a-climb, hcl-max, hcl-levels, approach
    /// or random-feasible.
    #[arg(long, default_value = "random-feasible")]
    pub protocol: String,
    /// Protocol sizes (a TOML file of `ProtocolConfig` fields, as `tacl eval
    /// --protocol-config`): trial K is the evaluation's trial K.
    #[arg(long)]
    pub protocol_config: Option<PathBuf>,
    /// A trajectory file (JSON, as `tasks.file` takes) on the run's own map,
    /// in place of the protocol's trials (`--trial K`: its K-th, from 0).
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Seed of the trials and the environment (as `tacl eval --seed`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// For a distillation: the yaw errors its student reads, `predicted` or
    /// `commanded` (as `tacl eval --student-yaw`); default the run's.
    #[arg(long)]
    pub student_yaw: Option<String>,
    /// Action delay of the replay, policy steps, [0, 7]; default the one the
    /// checkpoint last trained with (`runner.action_delay_from_iteration`).
    #[arg(long)]
    pub action_delay: Option<usize>,
}

impl ReplayArgs {
    /// The trials these arguments name.
    pub fn open(&self) -> Result<Replay> {
        let yaw = self
            .student_yaw
            .as_deref()
            .map(tacl_student::config::YawSource::parse)
            .transpose()?;
        let mut r = Replay::open(
            &self.run,
            self.checkpoint,
            Protocol::parse(&self.protocol)?,
            &super::eval::load_protocol_config(self.protocol_config.as_deref())?,
            self.trajectory.as_deref(),
            self.seed,
        )?;
        if let Some(y) = yaw {
            r.set_student_yaw(y);
        }
        if let Some(d) = self.action_delay {
            r.set_action_delay(d)?;
        }
        Ok(r)
    }
}

/// Arguments of `tacl render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub replay: ReplayArgs,
    /// Which trial (as `tacl eval` numbers them; with `--trajectory`, which
    /// trajectory of the file).
    #[arg(long, default_value_t = 0)]
    pub trial: usize,
    /// Instead of `--trial`: the trial that shows the policy best, found by
    /// replaying trials without drawing them (map-a-climb: the highest
    /// platform it climbs; hcl-max: one lane per family, one video each,
    /// `<out>-<family>.mp4`; otherwise the first trial that succeeds), as
    /// experiment reports pick their clips.
    #[arg(long, conflicts_with_all = ["trial", "trajectory"])]
    pub best: bool,
    /// Also save one frame as a PNG: the one at `--still-at-s`.
    #[arg(long)]
    pub still: Option<PathBuf>,
    /// Episode time of the `--still` frame, s (the last frame when the
    /// episode ends before).
    #[arg(long, default_value_t = 3.0)]
    pub still_at_s: f64,
    /// The MP4 to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Frame width, pixels: even, [16, 640] (the model's offscreen buffer).
    #[arg(long, default_value_t = 640)]
    pub width: usize,
    /// Frame height, pixels: even, [16, 480].
    #[arg(long, default_value_t = 480)]
    pub height: usize,
    /// Frames per second of the video, [1, 50] (one frame every
    /// round(50 / fps) policy steps of 0.02 s).
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
}

/// Runs `tacl render`.
pub fn run(a: &RenderArgs) -> Result<()> {
    let r = &a.replay;
    crate::kernels::ensure_for_run(&r.run)?;
    let v = TrialVideo {
        run: r.run.clone(),
        checkpoint: r.checkpoint,
        protocol: Protocol::parse(&r.protocol)?,
        trial: a.trial,
        trajectory: r.trajectory.clone(),
        protocol_config: super::eval::load_protocol_config(r.protocol_config.as_deref())?,
        seed: r.seed,
        action_delay_steps: r.action_delay,
        out: a.out.clone(),
        width: a.width,
        height: a.height,
        fps: a.fps,
        still: a.still.clone().map(|p| (p, a.still_at_s)),
    };
    if !a.best {
        let out = render_trial(&v)?;
        let what = match &r.trajectory {
            Some(f) => format!("trajectory {} of {}", a.trial, f.display()),
            None => format!("trial {} of {}", a.trial, r.protocol),
        };
        return report(&a.out, &what, &out, a);
    }
    let replay = r.open()?;
    let picks = tacl_render::pick::picks(&replay, v.protocol)?;
    let several = picks.len() > 1;
    for p in picks {
        let mut one = v.clone();
        if several {
            one.out = with_suffix(&a.out, &p.suffix);
            one.still = v
                .still
                .as_ref()
                .map(|(s, t)| (with_suffix(s, &p.suffix), *t));
        }
        let out = replay.render(p.trial, &one)?;
        let what = format!("trial {} of {} ({})", p.trial, r.protocol, p.caption);
        report(&one.out, &what, &out, a)?;
    }
    Ok(())
}

/// `dir/name.ext` as `dir/name<suffix>.ext`.
fn with_suffix(p: &Path, suffix: &str) -> PathBuf {
    let stem = p.file_stem().unwrap_or_default().to_string_lossy();
    let ext = p
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    p.with_file_name(format!("{stem}{suffix}{ext}"))
}

fn report(out: &Path, what: &str, r: &Rendered, a: &RenderArgs) -> Result<()> {
    println!(
        "{}: {} frames ({:.1} s of episode) of {what} at iteration {}: {} of {} goals{}",
        out.display(),
        r.frames,
        r.episode_s,
        r.iteration,
        r.goals.0,
        r.goals.1,
        if r.fell { ", fell" } else { "" }
    );
    println!(
        "rendering {:.1} frames/s at {} x {} ({:.1} s in all)",
        r.render_fps, a.width, a.height, r.wall_s
    );
    Ok(())
}
