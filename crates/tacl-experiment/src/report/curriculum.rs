//! What the curriculum sampled: the task sets of the TACL runs over the map,
//! update by update, coloured by predicted difficulty; where the policy fails
//! and where the tasks go, by the height range a segment crosses.

use std::fmt::Write as _;
use std::path::Path;

use crate::Result;
use tacl_curriculum::records::{TaclState, Trigger, UpdateRecord};
use tacl_plot::Series;
use tacl_terrain::HeightMap;
use tacl_terrain::preview::{Overlay, render, save_rgb_png};

use super::Ctx;
use super::common::{chart, spread};
use crate::config::RunSpec;

/// Bins of the height range crossed, m.
const CROSSED_BINS_M: [f32; 7] = [0.0, 0.05, 0.1, 0.2, 0.3, 0.45, f32::INFINITY];

fn crossed_bin(h: f32) -> usize {
    CROSSED_BINS_M
        .windows(2)
        .position(|w| h >= w[0] && h < w[1])
        .unwrap_or(CROSSED_BINS_M.len() - 2)
}

/// Where the policy fails and where the curriculum puts its tasks, from a
/// run's last checkpoint: the failure rate of the labelled segments in the
/// queues, and the share of the current task set's segments, by the height
/// range they cross; two table rows, or nothing without a TACL state.
fn frontier_rows(name: &str, run_dir: &Path, map: &HeightMap) -> String {
    let nb = CROSSED_BINS_M.len() - 1;
    let mut rows = String::new();
    let Some((it, dir)) = tacl_train::core::checkpoint::Checkpoints::new(run_dir).latest() else {
        return rows;
    };
    let Ok(state) = TaclState::read(&dir.join("tasks")) else {
        return rows;
    };
    {
        let (mut fails, mut count) = (vec![0usize; nb], vec![0usize; nb]);
        for (seg, failed) in &state.labels {
            let k = crossed_bin(map.range_along_m(seg.start, seg.end));
            count[k] += 1;
            fails[k] += usize::from(*failed);
        }
        let mut tasks = vec![0usize; nb];
        for t in &state.tasks {
            for s in t.waypoints_m.windows(2) {
                tasks[crossed_bin(map.range_along_m(s[0], s[1]))] += 1;
            }
        }
        let n_tasks = tasks.iter().sum::<usize>().max(1);
        let _ = write!(rows, "| {name} labels, iteration {it} |");
        for k in 0..nb {
            if count[k] == 0 {
                let _ = write!(rows, " - |");
            } else {
                let _ = write!(
                    rows,
                    " {:.0} % of {} |",
                    100.0 * fails[k] as f64 / count[k] as f64,
                    count[k]
                );
            }
        }
        let _ = write!(rows, "\n| {name} tasks, iteration {it} |");
        for t in &tasks {
            let _ = write!(rows, " {:.0} % |", 100.0 * *t as f64 / n_tasks as f64);
        }
        rows.push('\n');
    }
    rows
}

/// The names of the crossed-height bins ("0.10-0.20 m", ">= 0.45 m").
fn crossed_bin_labels() -> Vec<String> {
    CROSSED_BINS_M
        .windows(2)
        .map(|w| {
            if w[1].is_finite() {
                format!("{:.2}-{:.2} m", w[0], w[1])
            } else {
                format!(">= {:.2} m", w[0])
            }
        })
        .collect()
}

/// Rows of the per-update bin table: up to eight updates spread over the run,
/// each iteration followed by its note (" (start)", " (kept)" or "").
fn bins_rows(name: &str, shares: &[Vec<(f64, f64)>], notes: &[&str]) -> String {
    let n = shares.first().map_or(0, Vec::len);
    let mut rows = String::new();
    for i in spread(&(0..n).collect::<Vec<_>>(), 8) {
        let note = notes.get(i).copied().unwrap_or("");
        let _ = write!(rows, "| {name}, {:.0}{note} |", shares[0][i].0);
        for s in shares {
            let _ = write!(rows, " {:.0} % |", 100.0 * s[i].1);
        }
        rows.push('\n');
    }
    rows.trim_end().to_string()
}

/// The table around [`frontier_rows`]' rows.
fn frontier_table(rows: &str) -> String {
    let nb = CROSSED_BINS_M.len() - 1;
    let head: String = crossed_bin_labels()
        .iter()
        .map(|l| format!(" {l} |"))
        .collect();
    format!(
        "Where the policy fails and where the curriculum puts its tasks, at each run's last \
         checkpoint, by the height range a segment crosses: the failure rate of the labelled \
         segments in the label queues (labels), and the share of the current task set's \
         segments (tasks).\n\n| run |{head}\n|---|{}\n{rows}",
        "---|".repeat(nb)
    )
}

/// Draws a task set over the map, each segment coloured by its predicted
/// difficulty (turbo: blue easy, red hard).
fn draw_sampled(map: &HeightMap, u: &UpdateRecord, path: &Path) -> Result<()> {
    let mut ov = Overlay::default();
    for (i, t) in u.trajectories.iter().enumerate() {
        for (k, w) in t.waypoints_m.windows(2).enumerate() {
            // The start set has no evaluator yet: white.
            let rgb = match u.difficulties.get(i).and_then(|d| d.get(k)) {
                Some(di) => {
                    let c = colorous::TURBO.eval_continuous(f64::from(di.clamp(0.0, 1.0)));
                    [c.r, c.g, c.b]
                }
                None => [255, 255, 255],
            };
            ov.paths.push((vec![w[0], w[1]], rgb));
        }
    }
    let img = render(map, &ov, 1400);
    save_rgb_png(&img, path)?;
    Ok(())
}

/// How a saved update is marked in the tables: the start set, an update that
/// kept the old set (its evaluator not yet trusted), or a sampled set.
fn update_note(u: &UpdateRecord) -> &'static str {
    if u.log.trigger == Trigger::Start {
        " (start)"
    } else if !u.log.adopted {
        " (kept)"
    } else {
        ""
    }
}

/// What one TACL run adds to the section besides its own figures.
struct RunPart {
    /// Mean height range crossed by the task set's segments, per update.
    height: Series,
    /// Mean predicted difficulty of the sampled segments, per update.
    difficulty: Series,
    /// Its rows of the per-bin table.
    bins_rows: String,
    /// Its rows of the frontier table.
    frontier_rows: String,
    /// Its lines of `curriculum-updates.csv`.
    csv: String,
}

/// A run's sampled task sets (first, middle, last update) and its share of
/// segments by height range crossed, update by update.
fn run_part(ctx: &Ctx, md: &mut String, r: &RunSpec) -> Result<Option<RunPart>> {
    let fig = &ctx.fig;
    let dir = ctx.layout.run_dir(&r.name);
    let updates = UpdateRecord::read_all(&dir);
    if updates.is_empty() {
        let _ = writeln!(md, "{}: no curriculum update yet.\n", r.name);
        return Ok(None);
    }
    let terrain = tacl_train::terrain::load_terrain(&r.config)?;
    let frontier = frontier_rows(&r.name, &dir, &terrain.map);
    let mut row = String::new();
    for i in spread(&(0..updates.len()).collect::<Vec<_>>(), 3) {
        let u = &updates[i];
        let it = u.log.iteration;
        let name = format!("sampled-{}-iteration{it:06}.png", r.name);
        draw_sampled(&terrain.map, u, &fig.join(&name))?;
        let _ = write!(row, "![{} at iteration {it}](figures/{name}) ", r.name);
    }
    let _ = writeln!(md, "{}: {row}\n", r.name);
    let (mut hp, mut dp, mut notes, mut csv) = (Vec::new(), Vec::new(), Vec::new(), String::new());
    // Per bin of the height range crossed: the share of the task set's
    // segments, update by update.
    let nb = CROSSED_BINS_M.len() - 1;
    let mut shares: Vec<Vec<(f64, f64)>> = vec![Vec::new(); nb];
    for u in &updates {
        let it = u.log.iteration as f64;
        notes.push(update_note(u));
        let segs: Vec<f32> = u
            .trajectories
            .iter()
            .flat_map(|t| {
                t.waypoints_m
                    .windows(2)
                    .map(|w| terrain.map.range_along_m(w[0], w[1]))
            })
            .collect();
        let mean_h = segs.iter().map(|&h| f64::from(h)).sum::<f64>() / segs.len().max(1) as f64;
        hp.push((it, mean_h));
        let mut count = vec![0usize; nb];
        for &h in &segs {
            count[crossed_bin(h)] += 1;
        }
        for (k, c) in count.iter().enumerate() {
            shares[k].push((it, *c as f64 / segs.len().max(1) as f64));
        }
        let d = u.refit().map(|f| f.mean_predicted_difficulty);
        if let Some(d) = d {
            dp.push((it, d));
        }
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{mean_h:.4},{}",
            r.name,
            u.log.update,
            u.log.iteration,
            update_note(u).trim().trim_matches(['(', ')']),
            u.log.adopted,
            d.map_or(String::new(), |d| format!("{d:.4}"))
        );
    }
    let name = format!("curriculum-bins-{}.png", r.name);
    chart(
        &fig.join(&name),
        &format!("{}: task-set segments by height range crossed", r.name),
        "iteration",
        "share of the task set's segments",
        crossed_bin_labels()
            .iter()
            .zip(&shares)
            .map(|(l, pts)| Series {
                label: l.clone(),
                points: pts.clone(),
                ..Default::default()
            })
            .collect(),
        true,
    )?;
    let _ = writeln!(md, "![{} task set by height](figures/{name})\n", r.name);
    Ok(Some(RunPart {
        height: Series {
            label: r.name.clone(),
            points: hp,
            ..Default::default()
        },
        difficulty: Series {
            label: r.name.clone(),
            points: dp,
            ..Default::default()
        },
        bins_rows: bins_rows(&r.name, &shares, &notes),
        frontier_rows: frontier,
        csv,
    }))
}

/// The file beside the report with every update of every TACL run.
pub(crate) const UPDATES_CSV: &str = "curriculum-updates.csv";

/// Writes the section, when the experiment has TACL runs.
pub(crate) fn section(ctx: &Ctx, md: &mut String) -> Result<()> {
    let tacl_runs: Vec<&RunSpec> = ctx.runs.iter().filter(|r| r.method.is_tacl()).collect();
    if tacl_runs.is_empty() {
        return Ok(());
    }
    let fig = &ctx.fig;
    let _ = writeln!(md, "## What the curriculum sampled\n");
    let notes: Vec<&str> = tacl_runs
        .iter()
        .flat_map(|r| UpdateRecord::read_all(&ctx.layout.run_dir(&r.name)))
        .map(|u| update_note(&u))
        .collect();
    let _ = writeln!(
        md,
        "Sampled task sets over the height map, each segment coloured by the evaluator's predicted \
         failure probability (blue 0, red 1), at the first, middle and last curriculum update{}; \
         and the mean height range the sampled segments cross, update by update.{}\n",
        if notes.contains(&" (start)") {
            " (the start set, drawn before any evaluator exists, in white)"
        } else {
            ""
        },
        if notes.contains(&" (kept)") {
            " \"(kept)\" marks an update whose evaluator scored below `min_adopt_accuracy` on \
             held-out labels, so that the task set stayed."
        } else {
            ""
        }
    );
    let mut parts = Vec::new();
    for r in &tacl_runs {
        parts.extend(run_part(ctx, md, r)?);
    }
    if parts.is_empty() {
        return Ok(());
    }
    chart(
        &fig.join("curriculum-height.png"),
        "height range crossed by the sampled segments",
        "iteration",
        "mean height range (m)",
        parts.iter().map(|p| p.height.clone()).collect(),
        false,
    )?;
    chart(
        &fig.join("curriculum-difficulty.png"),
        "predicted difficulty of the sampled segments",
        "iteration",
        "mean predicted failure probability",
        parts.iter().map(|p| p.difficulty.clone()).collect(),
        true,
    )?;
    let _ = writeln!(
        md,
        "![height](figures/curriculum-height.png)\n\n![difficulty](figures/curriculum-difficulty.png)\n"
    );
    let frontier: String = parts.iter().map(|p| p.frontier_rows.as_str()).collect();
    if !frontier.is_empty() {
        let _ = writeln!(md, "{}", frontier_table(&frontier));
    }
    let bins_table: String = parts.iter().map(|p| format!("{}\n", p.bins_rows)).collect();
    let _ = writeln!(
        md,
        "The task set's segments by the height range they cross, at up to eight updates \
         of each run (share of the set's segments):\n\n| run, update at iteration |{}\n|---|{}\n{bins_table}",
        crossed_bin_labels()
            .iter()
            .map(|l| format!(" {l} |"))
            .collect::<String>(),
        "---|".repeat(CROSSED_BINS_M.len() - 1)
    );
    let csv: String = std::iter::once(
        "run,update,iteration,note,adopted,mean_crossed_m,mean_predicted_difficulty\n".to_string(),
    )
    .chain(parts.iter().map(|p| p.csv.clone()))
    .collect();
    tacl_terrain::io::write_bytes_atomic(&ctx.layout.root.join(UPDATES_CSV), csv.as_bytes())?;
    let _ = writeln!(
        md,
        "Every update of every run (iteration, the mean height range its task set's segments \
         cross, their mean predicted difficulty): [{UPDATES_CSV}]({UPDATES_CSV}).\n"
    );
    Ok(())
}
