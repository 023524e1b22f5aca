//! The experiment report: `report.md`, its PNG figures and `summary.json`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};
use tacl_plot::{LineChart, Series, line_chart};
use tacl_tasks::Trajectory;
use tacl_terrain::HeightMap;
use tacl_terrain::preview::{Overlay, render, save_rgb_png};

use crate::error::{EvalError, Result};
use crate::eval::{EvalReport, FLAT_CROSSING_M, GroupRate};
use crate::experiment::{ExperimentConfig, Layout, RunSpec, read_evals, write_json};
use crate::protocol::Protocol;
use crate::wilson::Rate;

/// One method's headline figures (pooled over seeds at each run's last
/// evaluated checkpoint).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MethodSummary {
    /// Success on the headline protocol, pooled over seeds.
    pub success: f64,
    /// Lower end of its 95 % Wilson interval.
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
    /// Trials pooled.
    pub trials: u64,
    /// Environment steps per run.
    pub env_steps: u64,
    /// Training wall time summed over the method's runs, s.
    pub wall_s: f64,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Success of each seed's run.
    pub per_seed: Vec<f64>,
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// The experiment's title.
    pub title: String,
    /// The headline protocol.
    pub protocol: Protocol,
    /// By method.
    pub methods: BTreeMap<String, MethodSummary>,
}

fn pct(r: &Rate) -> String {
    format!(
        "{:.1} % [{:.1}, {:.1}] (n={})",
        100.0 * r.rate,
        100.0 * r.ci_low,
        100.0 * r.ci_high,
        r.trials
    )
}

/// Pools group rates with the same key over seeds.
fn pool_groups(
    reports: &[&EvalReport],
    pick: impl Fn(&EvalReport) -> &Vec<GroupRate>,
) -> Vec<(GroupRate, Rate)> {
    let mut acc: BTreeMap<String, (GroupRate, u64, u64)> = BTreeMap::new();
    for r in reports {
        for g in pick(r) {
            let e = acc
                .entry(g.key.clone())
                .or_insert_with(|| (g.clone(), 0, 0));
            e.1 += g.success.successes;
            e.2 += g.success.trials;
        }
    }
    let mut v: Vec<(GroupRate, Rate)> = acc
        .into_values()
        .map(|(g, s, n)| (g, Rate::new(s, n)))
        .collect();
    v.sort_by(|a, b| {
        (a.0.height_m, a.0.direction_deg, a.0.level, a.0.key.clone())
            .partial_cmp(&(b.0.height_m, b.0.direction_deg, b.0.level, b.0.key.clone()))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    v
}

/// hcl-levels at each run's last checkpoint, methods side by side: success
/// and waypoint completion against level, pooled over families and seeds, as
/// figures and a table. Completion still separates methods where no trial
/// reaches every waypoint.
fn levels_comparison(
    md: &mut String,
    fig: &Path,
    layout: &Layout,
    methods: &[&str],
    runs: &[RunSpec],
) -> Result<()> {
    // Per method and level: the pooled success and the trial-weighted completion.
    let mut cols: Vec<BTreeMap<usize, (Rate, f64)>> = Vec::new();
    for m in methods {
        let mut acc: BTreeMap<usize, (u64, u64, f64)> = BTreeMap::new();
        for r in runs.iter().filter(|r| r.method == *m) {
            let Some(e) = read_evals(layout, &r.name, Protocol::HclLevels).pop() else {
                continue;
            };
            for g in &e.by_height {
                if let Some(l) = g.level {
                    let a = acc.entry(l).or_default();
                    a.0 += g.success.successes;
                    a.1 += g.success.trials;
                    a.2 += g.mean_completion * g.success.trials as f64;
                }
            }
        }
        cols.push(
            acc.into_iter()
                .map(|(l, (s, n, c))| (l, (Rate::new(s, n), c / n.max(1) as f64)))
                .collect(),
        );
    }
    let _ = writeln!(
        md,
        "hcl-levels at the last checkpoint, every family and seed pooled:\n"
    );
    for (name, what, pick) in [
        (
            "levels.png",
            "success",
            (|v: &(Rate, f64)| v.0.rate) as fn(&(Rate, f64)) -> f64,
        ),
        ("levels-completion.png", "waypoint completion", |v| v.1),
    ] {
        let series = methods
            .iter()
            .zip(&cols)
            .map(|(m, c)| Series {
                label: m.to_string(),
                points: c.iter().map(|(l, v)| (*l as f64, pick(v))).collect(),
            })
            .collect();
        chart(
            &fig.join(name),
            &format!("hcl-levels: {what} against level, last checkpoint"),
            "level",
            what,
            series,
            true,
        )?;
        let _ = writeln!(md, "![{what} by level](figures/{name})\n");
    }
    let _ = writeln!(
        md,
        "| level | {} |\n|---|{}",
        methods
            .iter()
            .map(|m| format!("{m} success, completion"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(methods.len())
    );
    let all: std::collections::BTreeSet<usize> =
        cols.iter().flat_map(|c| c.keys().copied()).collect();
    for l in all {
        let cells: Vec<String> = cols
            .iter()
            .map(|c| {
                c.get(&l).map_or("-".into(), |(r, comp)| {
                    format!("{}, {:.1} %", pct(r), 100.0 * comp)
                })
            })
            .collect();
        let _ = writeln!(md, "| {l} | {} |", cells.join(" | "));
    }
    let _ = writeln!(md);
    Ok(())
}

/// How the labelled segments of random-feasible ended at each run's last
/// checkpoint, over all segments and over flat ground: which failures are
/// falls and which are timeouts or the episode's end.
fn segment_ends_table(md: &mut String, layout: &Layout, runs: &[RunSpec]) {
    let rows: Vec<(String, EvalReport)> = runs
        .iter()
        .filter_map(|r| {
            read_evals(layout, &r.name, Protocol::RandomFeasible)
                .pop()
                .map(|e| (r.name.clone(), e))
        })
        .filter(|(_, e)| e.segment_ends.total() > 0)
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "How the labelled segments of these rollouts ended, at each run's last checkpoint \
         (flat: crossing less than {FLAT_CROSSING_M} m):\n\n\
         | run | segments | reached | timeout | fall | episode end |\n|---|---|---|---|---|---|"
    );
    for (name, e) in &rows {
        for (what, c) in [("all", &e.segment_ends), ("flat", &e.flat_segment_ends)] {
            let f = |k: u64| format!("{:.1} %", 100.0 * k as f64 / c.total().max(1) as f64);
            let _ = writeln!(
                md,
                "| {name} ({what}) | {} | {} | {} | {} | {} |",
                c.total(),
                f(c.reached),
                f(c.timeout),
                f(c.fall),
                f(c.episode_end)
            );
        }
    }
    let _ = writeln!(md);
}

/// One line per family (success against `x`), drawn to `figures/<name>` and
/// linked from the report.
fn family_chart(
    md: &mut String,
    fig: &Path,
    name: &str,
    title: &str,
    x: &str,
    fam: BTreeMap<String, Vec<(f64, f64)>>,
) -> Result<()> {
    let series = fam
        .into_iter()
        .map(|(label, points)| Series { label, points })
        .collect();
    chart(&fig.join(name), title, x, "success", series, true)?;
    let _ = writeln!(md, "![{title}](figures/{name})\n");
    Ok(())
}

fn pooled(reports: &[&EvalReport]) -> Rate {
    Rate::new(
        reports.iter().map(|r| r.success.successes).sum(),
        reports.iter().map(|r| r.success.trials).sum(),
    )
}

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
    let Some((it, dir)) = tacl_train::checkpoint::Checkpoints::new(run_dir).latest() else {
        return rows;
    };
    let Ok(text) = std::fs::read_to_string(dir.join("tasks").join("tacl_state.json")) else {
        return rows;
    };
    let Ok(state) = serde_json::from_str::<serde_json::Value>(&text) else {
        return rows;
    };
    {
        let point = |v: &serde_json::Value| -> Option<[f32; 2]> {
            Some([v.get(0)?.as_f64()? as f32, v.get(1)?.as_f64()? as f32])
        };
        let (mut fails, mut count) = (vec![0usize; nb], vec![0usize; nb]);
        for l in state["labels"].as_array().into_iter().flatten() {
            let (Some(a), Some(b), Some(f)) =
                (point(&l[0]["start"]), point(&l[0]["end"]), l[1].as_bool())
            else {
                continue;
            };
            let k = crossed_bin(map.range_along_m(a, b));
            count[k] += 1;
            fails[k] += usize::from(f);
        }
        let mut tasks = vec![0usize; nb];
        for t in state["tasks"].as_array().into_iter().flatten() {
            let w: Vec<[f32; 2]> = t["waypoints_m"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(point)
                .collect();
            for s in w.windows(2) {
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

/// One saved curriculum update of a run.
#[derive(Clone, Debug, Deserialize)]
pub struct SavedUpdate {
    /// The log (iteration, accuracy, sampler figures, ...).
    pub log: serde_json::Value,
    /// The sampled task set.
    pub trajectories: Vec<Trajectory>,
    /// Predicted difficulty per segment.
    pub difficulties: Vec<Vec<f32>>,
}

/// The curriculum updates a run saved, in order.
pub fn read_updates(run_dir: &Path) -> Vec<SavedUpdate> {
    let mut files: Vec<_> = std::fs::read_dir(run_dir.join("curriculum"))
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    files
        .iter()
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .filter_map(|t| serde_json::from_str(&t).ok())
        .collect()
}

/// Draws a task set over the map, each segment coloured by its predicted
/// difficulty (turbo: blue easy, red hard).
pub fn draw_sampled(map: &HeightMap, u: &SavedUpdate, path: &Path) -> Result<()> {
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

fn chart(
    path: &Path,
    title: &str,
    x: &str,
    y: &str,
    series: Vec<Series>,
    unit_y: bool,
) -> Result<()> {
    line_chart(
        &LineChart {
            title: title.into(),
            x_label: x.into(),
            y_label: y.into(),
            y_range: unit_y.then_some((0.0, 1.0)),
            h_lines: vec![],
            series,
        },
        path,
        900,
        540,
    )?;
    Ok(())
}

/// How a saved update is marked in the tables: the start set, an update that
/// kept the old set (its evaluator not yet trusted), or a sampled set.
fn update_note(u: &SavedUpdate) -> &'static str {
    if u.log["trigger"].as_str() == Some("start") {
        " (start)"
    } else if u.log["adopted"].as_bool() == Some(false) {
        " (kept)"
    } else {
        ""
    }
}

/// Picks at most `k` evenly spread items, the last always included.
fn spread<T: Clone>(v: &[T], k: usize) -> Vec<T> {
    if v.len() <= k {
        return v.to_vec();
    }
    (0..k)
        .map(|i| v[(i * (v.len() - 1)) / (k - 1).max(1)].clone())
        .collect()
}

/// Writes `report.md`, the figures and `summary.json`.
pub fn write(cfg: &ExperimentConfig, layout: &Layout, runs: &[RunSpec]) -> Result<Summary> {
    let fig = layout.figures();
    std::fs::create_dir_all(&fig).map_err(|e| EvalError::io(&fig, e))?;
    let mut md = String::new();
    let _ = writeln!(md, "# {}\n", cfg.title);
    let _ = writeln!(
        md,
        "Methods {} x seeds {:?}, {} environment steps each, checkpoints evaluated every {} iterations. \
         Every success is trajectory-level (every waypoint reached), with its 95 % Wilson interval; \
         rates pool the seeds' trials.\n",
        cfg.methods.join(", "),
        cfg.seeds,
        cfg.env_steps,
        cfg.eval_every_iterations
    );
    let methods: Vec<&str> = cfg.methods.iter().map(String::as_str).collect();
    let runs_of = |m: &str| {
        let m = m.to_string();
        runs.iter().filter(move |r| r.method == m)
    };

    // Headline table and summary.
    let headline = cfg.headline();
    let mut summary = Summary {
        title: cfg.title.clone(),
        protocol: headline,
        methods: BTreeMap::new(),
    };
    let _ = writeln!(md, "## Results at the end of training\n");
    let _ = writeln!(
        md,
        "| method | protocol | success | env steps | wall time |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for m in &methods {
        for &p in &cfg.protocols {
            let finals: Vec<EvalReport> = runs_of(m)
                .filter_map(|r| read_evals(layout, &r.name, p).pop())
                .collect();
            if finals.is_empty() {
                continue;
            }
            let refs: Vec<&EvalReport> = finals.iter().collect();
            let rate = pooled(&refs);
            let wall: f64 = runs_of(m)
                .filter_map(|r| {
                    tacl_train::checkpoint::Checkpoints::new(&layout.run_dir(&r.name))
                        .latest()
                        .and_then(|(_, d)| tacl_train::checkpoint::Checkpoints::read_state(&d).ok())
                })
                .map(|s| s.wall_s)
                .sum();
            let steps = finals.iter().map(|f| f.env_steps).max().unwrap_or(0);
            let _ = writeln!(
                md,
                "| {m} | {p} | {} | {steps} | {:.0} s |",
                pct(&rate),
                wall
            );
            if p == headline {
                summary.methods.insert(
                    m.to_string(),
                    MethodSummary {
                        success: rate.rate,
                        ci_low: rate.ci_low,
                        ci_high: rate.ci_high,
                        trials: rate.trials,
                        env_steps: steps,
                        wall_s: wall,
                        seeds: runs_of(m).map(|r| r.seed).collect(),
                        per_seed: finals.iter().map(|f| f.success.rate).collect(),
                    },
                );
            }
        }
    }
    let ms: Vec<(&String, &MethodSummary)> = summary.methods.iter().collect();
    for (i, a) in ms.iter().enumerate() {
        for b in &ms[i + 1..] {
            let (ra, rb) = (
                Rate {
                    rate: a.1.success,
                    ci_low: a.1.ci_low,
                    ci_high: a.1.ci_high,
                    ..Default::default()
                },
                Rate {
                    rate: b.1.success,
                    ci_low: b.1.ci_low,
                    ci_high: b.1.ci_high,
                    ..Default::default()
                },
            );
            let _ = writeln!(
                md,
                "\n{} vs {} on {headline}: {:.1} % vs {:.1} %, intervals {}.",
                a.0,
                b.0,
                100.0 * a.1.success,
                100.0 * b.1.success,
                if ra.separated_from(&rb) {
                    "do not overlap"
                } else {
                    "overlap (not separated)"
                }
            );
        }
    }

    // Learning curves of every protocol.
    let _ = writeln!(md, "\n## Success along training\n");
    for &p in &cfg.protocols {
        let mut series = Vec::new();
        for m in &methods {
            let mut by_it: BTreeMap<u64, Vec<EvalReport>> = BTreeMap::new();
            for r in runs_of(m) {
                for e in read_evals(layout, &r.name, p) {
                    by_it.entry(e.iteration).or_default().push(e);
                }
            }
            let pts = by_it
                .values()
                .map(|v| {
                    let refs: Vec<&EvalReport> = v.iter().collect();
                    (v[0].env_steps as f64 / 1e6, pooled(&refs).rate)
                })
                .collect();
            series.push(Series {
                label: m.to_string(),
                points: pts,
            });
        }
        let name = format!("learning-{}.png", p.name());
        chart(
            &fig.join(&name),
            &format!("{p}: success along training"),
            "environment steps (millions)",
            "success",
            series,
            true,
        )?;
        let _ = writeln!(md, "![{p}](figures/{name})\n");
    }

    // Per-height, per-family and per-direction figures.
    for &p in &cfg.protocols {
        for m in &methods {
            let mut by_it: BTreeMap<u64, Vec<EvalReport>> = BTreeMap::new();
            for r in runs_of(m) {
                for e in read_evals(layout, &r.name, p) {
                    by_it.entry(e.iteration).or_default().push(e);
                }
            }
            let its: Vec<u64> = by_it.keys().copied().collect();
            let shown = spread(&its, 5);
            match p {
                Protocol::MapAClimb | Protocol::Approach => {
                    let series = shown
                        .iter()
                        .map(|it| {
                            let refs: Vec<&EvalReport> = by_it[it].iter().collect();
                            Series {
                                label: format!("iteration {it}"),
                                points: pool_groups(&refs, |r| &r.by_height)
                                    .into_iter()
                                    .map(|(g, r)| (f64::from(g.height_m.unwrap_or(0.0)), r.rate))
                                    .collect(),
                            }
                        })
                        .collect();
                    let name = format!("by-height-{}-{m}.png", p.name());
                    chart(
                        &fig.join(&name),
                        &format!("{m}, {p}: success against platform height"),
                        "platform height (m)",
                        "success",
                        series,
                        true,
                    )?;
                    let _ = writeln!(md, "![{m} {p} by height](figures/{name})\n");
                }
                Protocol::HclMax => {
                    let mut fam: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
                    for (it, v) in &by_it {
                        let refs: Vec<&EvalReport> = v.iter().collect();
                        let _ = it;
                        for (g, r) in pool_groups(&refs, |r| &r.groups) {
                            fam.entry(g.key)
                                .or_default()
                                .push((v[0].env_steps as f64 / 1e6, r.rate));
                        }
                    }
                    family_chart(
                        &mut md,
                        &fig,
                        &format!("families-{m}.png"),
                        &format!("{m}, hcl-max: success per family"),
                        "environment steps (millions)",
                        fam,
                    )?;
                }
                Protocol::HclLevels => {
                    if let Some(last) = its.last() {
                        let refs: Vec<&EvalReport> = by_it[last].iter().collect();
                        let mut fam: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
                        for (g, r) in pool_groups(&refs, |r| &r.groups) {
                            // Keys are "<family> level <l>" (eval::summarise).
                            let f = g.key.rsplit_once(" level ").map_or(&*g.key, |(f, _)| f);
                            fam.entry(f.to_string())
                                .or_default()
                                .push((g.level.unwrap_or(0) as f64, r.rate));
                        }
                        family_chart(
                            &mut md,
                            &fig,
                            &format!("levels-{m}.png"),
                            &format!("{m}, hcl-levels: success against level (iteration {last})"),
                            "level",
                            fam,
                        )?;
                    }
                }
                Protocol::RandomFeasible => {}
            }
            if p == Protocol::Approach
                && let Some(last) = its.last()
            {
                let refs: Vec<&EvalReport> = by_it[last].iter().collect();
                let mut by_h: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
                for (g, r) in pool_groups(&refs, |r| &r.groups) {
                    let h = (g.height_m.unwrap_or(0.0) * 1000.0).round() as i64;
                    by_h.entry(h)
                        .or_default()
                        .push((f64::from(g.direction_deg.unwrap_or(0.0)), r.rate));
                }
                let series = by_h
                    .into_iter()
                    .map(|(h, pts)| Series {
                        label: format!("{:.2} m", h as f64 / 1000.0),
                        points: pts,
                    })
                    .collect();
                let name = format!("directions-{m}.png");
                chart(
                    &fig.join(&name),
                    &format!("{m}, approach: success by direction (iteration {last})"),
                    "approach direction (deg)",
                    "success",
                    series,
                    true,
                )?;
                let _ = writeln!(md, "![{m} directions](figures/{name})\n");
            }
        }
        if p == Protocol::HclLevels {
            levels_comparison(&mut md, &fig, layout, &methods, runs)?;
        }
    }

    // The curriculum: sampled task sets over the map and where they go.
    let tacl_runs: Vec<&RunSpec> = runs
        .iter()
        .filter(|r| r.method.starts_with("tacl"))
        .collect();
    if !tacl_runs.is_empty() {
        let _ = writeln!(md, "## What the curriculum sampled\n");
        let notes: Vec<&str> = tacl_runs
            .iter()
            .flat_map(|r| read_updates(&layout.run_dir(&r.name)))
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
        let mut height_series = Vec::new();
        let mut table = String::new();
        let mut frontier = String::new();
        let mut bins_table = String::new();
        let mut diff_series = Vec::new();
        for r in &tacl_runs {
            let dir = layout.run_dir(&r.name);
            let updates = read_updates(&dir);
            if updates.is_empty() {
                let _ = writeln!(md, "{}: no curriculum update yet.\n", r.name);
                continue;
            }
            let terrain = tacl_train::runner::load_terrain(&r.config)?;
            frontier.push_str(&frontier_rows(&r.name, &dir, &terrain.map));
            let idx: Vec<usize> = spread(&(0..updates.len()).collect::<Vec<_>>(), 3);
            let mut row = String::new();
            for i in idx {
                let u = &updates[i];
                let it = u.log["iteration"].as_u64().unwrap_or(0);
                let name = format!("sampled-{}-iteration{it:06}.png", r.name);
                draw_sampled(&terrain.map, u, &fig.join(&name))?;
                let _ = write!(row, "![{} at iteration {it}](figures/{name}) ", r.name);
            }
            let _ = writeln!(md, "{}: {row}\n", r.name);
            let mut hp = Vec::new();
            let mut dp = Vec::new();
            // Per bin of the height range crossed: the share of the task
            // set's segments, update by update.
            let nb = CROSSED_BINS_M.len() - 1;
            let mut shares: Vec<Vec<(f64, f64)>> = vec![Vec::new(); nb];
            let mut notes = Vec::new();
            let _ = write!(table, "| {} |", r.name);
            for u in &updates {
                let it = u.log["iteration"].as_u64().unwrap_or(0) as f64;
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
                let mean_h =
                    segs.iter().map(|&h| f64::from(h)).sum::<f64>() / segs.len().max(1) as f64;
                hp.push((it, mean_h));
                let mut count = vec![0usize; nb];
                for &h in &segs {
                    count[crossed_bin(h)] += 1;
                }
                for (k, c) in count.iter().enumerate() {
                    shares[k].push((it, *c as f64 / segs.len().max(1) as f64));
                }
                let note = update_note(u);
                match u.log["mean_predicted_difficulty"].as_f64() {
                    Some(d) => {
                        let _ = write!(table, " {it:.0}{note}: {mean_h:.3} m, d {d:.2} |");
                        dp.push((it, d));
                    }
                    None => {
                        let _ = write!(table, " {it:.0}{note}: {mean_h:.3} m |");
                    }
                }
            }
            let _ = writeln!(table);
            let labels = crossed_bin_labels();
            let name = format!("curriculum-bins-{}.png", r.name);
            chart(
                &fig.join(&name),
                &format!("{}: task-set segments by height range crossed", r.name),
                "iteration",
                "share of the task set's segments",
                labels
                    .iter()
                    .zip(&shares)
                    .map(|(l, pts)| Series {
                        label: l.clone(),
                        points: pts.clone(),
                    })
                    .collect(),
                true,
            )?;
            let _ = writeln!(md, "![{} task set by height](figures/{name})\n", r.name);
            let _ = writeln!(bins_table, "{}", bins_rows(&r.name, &shares, &notes));
            height_series.push(Series {
                label: r.name.clone(),
                points: hp,
            });
            diff_series.push(Series {
                label: r.name.clone(),
                points: dp,
            });
        }
        if !height_series.is_empty() {
            chart(
                &fig.join("curriculum-height.png"),
                "height range crossed by the sampled segments",
                "iteration",
                "mean height range (m)",
                height_series,
                false,
            )?;
            chart(
                &fig.join("curriculum-difficulty.png"),
                "predicted difficulty of the sampled segments",
                "iteration",
                "mean predicted failure probability",
                diff_series,
                true,
            )?;
            let _ = writeln!(
                md,
                "![height](figures/curriculum-height.png)\n\n![difficulty](figures/curriculum-difficulty.png)\n"
            );
            if !frontier.is_empty() {
                let _ = writeln!(md, "{}", frontier_table(&frontier));
            }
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
            let cols = table
                .lines()
                .map(|l| l.matches('|').count().saturating_sub(2))
                .max()
                .unwrap_or(0);
            let _ = writeln!(
                md,
                "Per update (iteration: mean height range crossed, mean predicted difficulty d):\n\n| run |{}\n|---|{}\n{table}",
                (1..=cols)
                    .map(|i| format!(" update {i} |"))
                    .collect::<String>(),
                "---|".repeat(cols)
            );
        }
    }

    // The ablation table.
    if cfg.protocols.contains(&Protocol::RandomFeasible) {
        let _ = writeln!(md, "## Ablation (random feasible trajectories)\n");
        let _ = writeln!(
            md,
            "| method | evaluator accuracy | sampler energy | success |"
        );
        let _ = writeln!(md, "|---|---|---|---|");
        for m in &methods {
            let finals: Vec<EvalReport> = runs_of(m)
                .filter_map(|r| read_evals(layout, &r.name, Protocol::RandomFeasible).pop())
                .collect();
            if finals.is_empty() {
                continue;
            }
            let mean = |f: &dyn Fn(&EvalReport) -> Option<f64>| {
                let v: Vec<f64> = finals.iter().filter_map(f).collect();
                if v.is_empty() {
                    "-".to_string()
                } else {
                    format!("{:.3}", v.iter().sum::<f64>() / v.len() as f64)
                }
            };
            let refs: Vec<&EvalReport> = finals.iter().collect();
            let _ = writeln!(
                md,
                "| {m} | {} | {} | {} |",
                mean(&|r| r.evaluator_accuracy),
                mean(&|r| r.sampler_energy),
                pct(&pooled(&refs))
            );
        }
        let _ = writeln!(md);
        segment_ends_table(&mut md, layout, runs);
    }
    let _ = writeln!(
        md,
        "Every number above comes from `evals/<run>/<protocol>-<iteration>.json`; runs are in `runs/`."
    );
    tacl_train::runner::write_atomic(&layout.root.join("report.md"), &md)?;
    write_json(&layout.root.join("summary.json"), &summary)?;
    Ok(summary)
}
