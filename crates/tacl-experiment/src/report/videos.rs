//! The report's clips, per method at the first seed's last checkpoint on the
//! headline protocol: map-a-climb shows the highest platform the policy
//! climbs, hcl-max one lane per obstacle family, any other protocol its first
//! trial that succeeds. Trials are replayed (not drawn) to find them, then
//! drawn once (`figures/videos/<run>-<it>[-<family>].mp4`, an animated GIF
//! thumbnail of its first 6 s shown inline, a PNG still and a JSON caption);
//! clips of the run's older checkpoints are removed.
//! Rendering is optional: without its libraries the section says what is
//! missing.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};
use tacl_eval::Protocol;
use tacl_render::pick::{MAX_TRIES, Pick, find, wants};
use tacl_render::replay::Replay;
use tacl_render::trial::TrialVideo;
use tacl_train::core::checkpoint::Checkpoints;

use super::Ctx;

/// What a clip shows (`<stem>.json` beside it).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Clip {
    /// The trial, as `tacl eval` numbers them.
    trial: usize,
    /// What was looked for, e.g. "the highest platform it climbs (0.35 m)".
    caption: String,
    /// Waypoints reached in the replay, of how many.
    goals: (u32, u32),
    /// The replay ended in a fall.
    fell: bool,
}

/// Finds and renders the clips of one run; `Err` is the line to print.
fn clips_of(ctx: &Ctx, run_name: &str, it: u64, protocol: Protocol) -> Result<Vec<String>, String> {
    let dir = ctx.fig.join("videos");
    let run_dir = ctx.layout.run_dir(run_name);
    let stem = format!("{run_name}-{it:08}");
    let replay = Replay::open(
        &run_dir,
        Some(it),
        protocol,
        &ctx.cfg.protocol,
        None,
        ctx.cfg.eval_seed,
    )
    .map_err(|e| e.to_string())?;
    let mut lines = Vec::new();
    for want in wants(protocol, replay.trials()) {
        let name = format!("{stem}{}", want.suffix);
        let json = dir.join(format!("{name}.json"));
        let (mp4, png, gif) = (
            dir.join(format!("{name}.mp4")),
            dir.join(format!("{name}.png")),
            dir.join(format!("{name}.gif")),
        );
        let cached = std::fs::read_to_string(&json)
            .ok()
            .and_then(|t| serde_json::from_str::<Clip>(&t).ok())
            .filter(|_| mp4.is_file() && png.is_file() && gif.is_file());
        let clip = match cached {
            Some(c) => c,
            None => {
                let Some(Pick { trial, caption, .. }) =
                    find(&replay, &want).map_err(|e| e.to_string())?
                else {
                    continue;
                };
                let v = TrialVideo {
                    run: run_dir.clone(),
                    checkpoint: Some(it),
                    protocol,
                    trial,
                    trajectory: None,
                    protocol_config: ctx.cfg.protocol.clone(),
                    seed: ctx.cfg.eval_seed,
                    action_delay_steps: None,
                    out: mp4.clone(),
                    width: ctx.cfg.clips.width_px,
                    height: ctx.cfg.clips.height_px,
                    fps: ctx.cfg.clips.fps,
                    still: Some((png.clone(), 3.0)),
                };
                let r = replay.render(trial, &v).map_err(|e| e.to_string())?;
                let thumb_px = ctx.cfg.clips.width_px.min(200);
                tacl_render::video::gif_thumbnail(
                    &mp4,
                    &gif,
                    thumb_px,
                    5.0f64.min(ctx.cfg.clips.fps),
                    6.0,
                )
                .map_err(|e| e.to_string())?;
                let c = Clip {
                    trial,
                    caption,
                    goals: r.goals,
                    fell: r.fell,
                };
                let text = serde_json::to_string_pretty(&c).expect("a clip serialises");
                std::fs::write(&json, text).map_err(|e| format!("{}: {e}", json.display()))?;
                c
            }
        };
        lines.push(format!(
            "- {run_name} at iteration {it}, {} (trial {}: {} of {} goals{}): \
             [![{run_name}](figures/videos/{name}.gif)](figures/videos/{name}.mp4) \
             ([still](figures/videos/{name}.png))",
            clip.caption,
            clip.trial,
            clip.goals.0,
            clip.goals.1,
            if clip.fell { ", fell" } else { "" }
        ));
    }
    remove_older(&dir, run_name, it);
    Ok(lines)
}

/// Removes the clips of `run_name` at checkpoints other than `it` (a report
/// rewritten at each new checkpoint would otherwise keep them all).
fn remove_older(dir: &Path, run_name: &str, it: u64) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let prefix = format!("{run_name}-");
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(&prefix) else {
            continue;
        };
        let digits = rest
            .get(..8)
            .filter(|d| d.bytes().all(|b| b.is_ascii_digit()));
        let sep = rest.as_bytes().get(8).copied();
        if let Some(d) = digits
            && matches!(sep, Some(b'.') | Some(b'-'))
            && d.parse::<u64>().ok() != Some(it)
        {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Writes the section.
pub(crate) fn section(ctx: &Ctx, md: &mut String) {
    let protocol = ctx.cfg.headline.unwrap_or(ctx.cfg.protocols[0]);
    let dir = ctx.fig.join("videos");
    if std::fs::create_dir_all(&dir).is_err() {
        return;
    }
    let mut lines = Vec::new();
    for arm in &ctx.arms {
        let Some(run) = ctx.runs_of(&arm.name).next() else {
            continue;
        };
        let Some((it, _)) = Checkpoints::new(&ctx.layout.run_dir(&run.name)).latest() else {
            continue;
        };
        match clips_of(ctx, &run.name, it, protocol) {
            Ok(l) => lines.extend(l),
            Err(e) => lines.push(format!("- {}: no video ({e})", run.name)),
        }
    }
    if lines.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "## Videos\n\n{protocol} per method, the first seed's last checkpoint (`tacl render`). \
         Each clip replays its trial alone on one environment, so its outcome can differ from \
         that trial's in the evaluation; up to {MAX_TRIES} trials are replayed to find the one \
         shown.\n\n{}\n",
        lines.join("\n")
    );
}
