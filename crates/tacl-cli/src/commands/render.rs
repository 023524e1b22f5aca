//! `tacl render`: one trial of a run's deterministic policy (the deployed
//! one, as `tacl eval` runs it), rendered by MuJoCo's own renderer with a
//! camera that follows the robot, the trial's waypoints and segments as
//! markers coloured by how each segment ended, a text overlay (run,
//! iteration, trial, time, commanded speed, outcome), encoded to H.264 MP4.

use std::path::PathBuf;

use anyhow::Result;
use tacl_eval::Protocol;
use tacl_render::trial::{TrialVideo, render_trial};

/// Arguments of `tacl render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Run folder.
    #[arg(long)]
    pub run: PathBuf,
    /// Checkpoint iteration (default: the newest that loads).
    #[arg(long)]
    pub checkpoint: Option<u64>,
    /// Protocol whose trial to render: map-a-climb, hcl-max, hcl-levels,
    /// approach or random-feasible.
    #[arg(long, default_value = "random-feasible")]
    pub protocol: String,
    /// Which trial of the protocol (as `tacl eval` numbers them), or with
    /// `--trajectory` which trajectory of the file (from 0).
    #[arg(long, default_value_t = 0)]
    pub trial: usize,
    /// Protocol sizes (a TOML file of `ProtocolConfig` fields, as `tacl eval
    /// --protocol-config`): trial K is the evaluation's trial K.
    #[arg(long)]
    pub protocol_config: Option<PathBuf>,
    /// A trajectory file (JSON, as `tasks.file` takes) on the run's own map,
    /// in place of the protocol's trials.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Also save one frame as a PNG: the one at `--still-at-s`.
    #[arg(long)]
    pub still: Option<PathBuf>,
    /// Episode time of the `--still` frame, s (the last frame when the
    /// episode ends before).
    #[arg(long, default_value_t = 3.0)]
    pub still_at_s: f64,
    /// Seed of the trials and the environment (as `tacl eval --seed`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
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
    let r = render_trial(&TrialVideo {
        run: a.run.clone(),
        checkpoint: a.checkpoint,
        protocol: Protocol::parse(&a.protocol)?,
        trial: a.trial,
        trajectory: a.trajectory.clone(),
        protocol_config: super::eval::load_protocol_config(a.protocol_config.as_deref())?,
        seed: a.seed,
        out: a.out.clone(),
        width: a.width,
        height: a.height,
        fps: a.fps,
        still: a.still.clone().map(|p| (p, a.still_at_s)),
    })?;
    println!(
        "{}: {} frames ({:.1} s of episode) of {} at iteration {}: {} of {} goals{}",
        a.out.display(),
        r.frames,
        r.episode_s,
        match &a.trajectory {
            Some(f) => format!("trajectory {} of {}", a.trial, f.display()),
            None => format!("trial {} of {}", a.trial, a.protocol),
        },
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
