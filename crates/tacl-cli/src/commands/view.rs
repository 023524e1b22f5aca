//! `tacl view`: trials of a run's deterministic policy replayed in real time
//! in a window (MuJoCo's viewer), one after the other: the live counterpart
//! of `tacl render` for a machine with a display.

use anyhow::Result;

/// Arguments of `tacl view`.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    #[command(flatten)]
    pub replay: super::render::ReplayArgs,
    /// The first trial shown (as `tacl eval` numbers them).
    #[arg(long, default_value_t = 0)]
    pub trial: usize,
    /// How many trials to show one after the other, [1, 100000].
    #[arg(long, default_value_t = 10)]
    pub trials: usize,
    /// Playback speed, x real time, [0.05, 10].
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
}

/// Runs `tacl view`.
#[cfg(feature = "viewer")]
pub fn run(a: &ViewArgs) -> Result<()> {
    use tacl_render::live::{LiveView, check_display, view};
    let v = LiveView {
        first_trial: a.trial,
        trials: a.trials,
        speed: a.speed,
    };
    v.validate()?;
    crate::kernels::ensure_for_run(&a.replay.run)?;
    check_display()?;
    let replay = a.replay.open()?;
    println!(
        "{}: iteration {}; drag to orbit, Control + Alt + double-click the robot to follow it, \
         F1 for the viewer's keys, close the window to stop",
        a.replay.run.display(),
        replay.iteration()
    );
    view(&replay, &v, |t| {
        println!(
            "  {} {}: {} of {} goals{}",
            replay.what(),
            t.trial,
            t.goals.0,
            t.goals.1,
            if t.fell { ", fell" } else { "" }
        )
    })?;
    Ok(())
}

/// Runs `tacl view`: this build has no viewer.
#[cfg(not(feature = "viewer"))]
pub fn run(_: &ViewArgs) -> Result<()> {
    anyhow::bail!(
        "this tacl was built without the `viewer` feature (cargo build --release --features \
         viewer); `tacl render` writes the same replay to an MP4"
    )
}
