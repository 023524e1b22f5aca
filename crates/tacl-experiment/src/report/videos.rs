//! The report's clips, per method at the first seed's last checkpoint on the
//! headline protocol: map-a-climb shows the highest platform the policy
//! climbs, hcl-max one lane per obstacle family, any other protocol its first
//! trial that succeeds. Trials are replayed (not drawn) to find them, then
//! drawn once (`figures/videos/<run>-<it>[-<family>].mp4`, a PNG still and a
//! JSON caption); clips of the run's older checkpoints are removed.
//! Rendering is optional: without its libraries the section says what is
//! missing.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};
use tacl_eval::Protocol;
use tacl_eval::protocol::Trial;
use tacl_render::trial::{Replay, TrialVideo};
use tacl_train::checkpoint::Checkpoints;

use super::Ctx;

/// Most trials replayed to find one clip's trial.
const MAX_TRIES: usize = 24;
/// map-a-climb: trials of each platform height tried before the next lower.
const TRIES_PER_HEIGHT: usize = 3;

/// What a clip shows (`<stem>.json` beside it).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Clip {
    /// The trial, as `tacl eval` numbers them.
    trial: usize,
    /// What was looked for, e.g. "the highest platform climbed, 0.35 m".
    caption: String,
    /// Waypoints reached in the replay, of how many.
    goals: (u32, u32),
    /// The replay ended in a fall.
    fell: bool,
}

/// A clip to find: its name suffix, what it shows, the trials to try in order.
struct Want {
    suffix: String,
    caption: Box<dyn Fn(&Trial) -> String>,
    candidates: Vec<usize>,
}

/// The clips of one run's trials of `protocol`.
fn wants(protocol: Protocol, trials: &[Trial]) -> Vec<Want> {
    match protocol {
        Protocol::MapAClimb => {
            let mut order: Vec<usize> = (0..trials.len()).collect();
            let h = |k: usize| trials[k].labels.height_m.unwrap_or(0.0);
            order.sort_by(|&a, &b| h(b).total_cmp(&h(a)));
            let mut candidates = Vec::new();
            let mut per = 0;
            for (i, &k) in order.iter().enumerate() {
                per = if i > 0 && h(order[i - 1]) == h(k) {
                    per + 1
                } else {
                    0
                };
                if per < TRIES_PER_HEIGHT {
                    candidates.push(k);
                }
            }
            vec![Want {
                suffix: String::new(),
                caption: Box::new(|t| {
                    format!(
                        "the highest platform it climbs ({:.2} m)",
                        t.labels.height_m.unwrap_or(0.0)
                    )
                }),
                candidates,
            }]
        }
        Protocol::HclMax => {
            let families: BTreeSet<&str> = trials
                .iter()
                .filter_map(|t| t.labels.family.as_deref())
                .collect();
            families
                .into_iter()
                .map(|f| {
                    // Rollouts of a lane repeat its waypoints: one try a lane.
                    let mut seen: Vec<&[[f32; 2]]> = Vec::new();
                    let candidates = (0..trials.len())
                        .filter(|&k| trials[k].labels.family.as_deref() == Some(f))
                        .filter(|&k| {
                            let w = trials[k].waypoints_m.as_slice();
                            let new = !seen.contains(&w);
                            seen.push(w);
                            new
                        })
                        .collect();
                    let name = f.to_string();
                    Want {
                        suffix: format!("-{f}"),
                        caption: Box::new(move |_| format!("a {name} lane")),
                        candidates,
                    }
                })
                .collect()
        }
        _ => vec![Want {
            suffix: String::new(),
            caption: Box::new(|_| "its first trial that succeeds".into()),
            candidates: (0..trials.len().min(MAX_TRIES)).collect(),
        }],
    }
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
        let (mp4, png) = (
            dir.join(format!("{name}.mp4")),
            dir.join(format!("{name}.png")),
        );
        let cached = std::fs::read_to_string(&json)
            .ok()
            .and_then(|t| serde_json::from_str::<Clip>(&t).ok())
            .filter(|_| mp4.is_file() && png.is_file());
        let clip = match cached {
            Some(c) => c,
            None => {
                let Some(&first) = want.candidates.first() else {
                    continue;
                };
                let mut pick = None;
                for &k in want.candidates.iter().take(MAX_TRIES) {
                    let e = replay.outcome(k).map_err(|e| e.to_string())?;
                    if e.goals_reached == e.num_goals {
                        pick = Some(k);
                        break;
                    }
                }
                let trial = pick.unwrap_or(first);
                let v = TrialVideo {
                    run: run_dir.clone(),
                    checkpoint: Some(it),
                    protocol,
                    trial,
                    trajectory: None,
                    protocol_config: ctx.cfg.protocol.clone(),
                    seed: ctx.cfg.eval_seed,
                    out: mp4.clone(),
                    width: 480,
                    height: 360,
                    fps: 25.0,
                    still: Some((png.clone(), 3.0)),
                };
                let r = replay.render(trial, &v).map_err(|e| e.to_string())?;
                let caption = (want.caption)(&replay.trials()[trial]);
                let caption = match pick {
                    Some(_) => caption,
                    None => format!(
                        "{caption}: none of the {} trials tried succeeds, the first shown",
                        want.candidates.len().min(MAX_TRIES)
                    ),
                };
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
             [![{run_name}](figures/videos/{name}.png)](figures/videos/{name}.mp4)",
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
    for &m in &ctx.methods {
        let Some(run) = ctx.runs_of(m).next() else {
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
