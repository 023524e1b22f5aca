//! The report's clips: per method, trial 0 of the headline protocol at the
//! first seed's last checkpoint, rendered once (`figures/videos/<run>-<it>.mp4`
//! and a PNG still) and linked. Rendering is optional: without its libraries
//! the section says what is missing.

use std::fmt::Write as _;

use tacl_render::trial::{TrialVideo, render_trial};
use tacl_train::checkpoint::Checkpoints;

use super::Ctx;

/// Writes the section.
pub(crate) fn section(ctx: &Ctx, md: &mut String) {
    let protocol = ctx.cfg.headline.unwrap_or(ctx.cfg.protocols[0]);
    let dir = ctx.fig.join("videos");
    let mut lines = Vec::new();
    for &m in &ctx.methods {
        let Some(run) = ctx.runs_of(m).next() else {
            continue;
        };
        let run_dir = ctx.layout.run_dir(&run.name);
        let Some((it, _)) = Checkpoints::new(&run_dir).latest() else {
            continue;
        };
        let stem = format!("{}-{it:08}", run.name);
        let (mp4, png) = (
            dir.join(format!("{stem}.mp4")),
            dir.join(format!("{stem}.png")),
        );
        if !(mp4.is_file() && png.is_file()) {
            let v = TrialVideo {
                run: run_dir,
                checkpoint: Some(it),
                protocol,
                trial: 0,
                seed: ctx.cfg.eval_seed,
                out: mp4.clone(),
                width: 480,
                height: 360,
                fps: 25.0,
                still: Some((png.clone(), 3.0)),
            };
            if let Err(e) = render_trial(&v) {
                lines.push(format!("- {}: no video ({e})", run.name));
                continue;
            }
        }
        lines.push(format!(
            "- {} at iteration {it}: [![{}](figures/videos/{stem}.png)](figures/videos/{stem}.mp4)",
            run.name, run.name
        ));
    }
    if lines.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "## Videos\n\nTrial 0 of {protocol} per method, the first seed's last checkpoint \
         (`tacl render`; a replay on one environment, so its outcome can differ from that trial's \
         in the evaluation).\n\n{}\n",
        lines.join("\n")
    );
}
