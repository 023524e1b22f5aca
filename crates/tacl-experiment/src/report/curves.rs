//! Success along training for every protocol, and each protocol's own
//! figures: by platform height, by family, by level, by approach direction.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use tacl_eval::{EvalReport, Protocol, Rate};

use crate::Result;
use tacl_plot::Series;

use super::Ctx;
use super::common::{chart, family_chart, pct, pool_groups, pooled, spread};
use crate::config::{Arm, RunSpec};
use crate::layout::{Layout, read_evals};

/// Success against environment steps, one line per method, per protocol.
pub(crate) fn learning_curves(ctx: &Ctx, md: &mut String) -> Result<()> {
    let (cfg, layout, fig) = (ctx.cfg, ctx.layout, &ctx.fig);
    // Learning curves of every protocol.
    let _ = writeln!(md, "\n## Success along training\n");
    for &p in &cfg.protocols {
        let mut series = Vec::new();
        for arm in &ctx.arms {
            let m = &arm.name;
            let mut by_it: BTreeMap<u64, Vec<EvalReport>> = BTreeMap::new();
            for r in ctx.runs_of(m) {
                for e in read_evals(layout, &r.name, p) {
                    by_it.entry(e.iteration).or_default().push(e);
                }
            }
            // The seeds' trials pooled at each checkpoint, with the 95 %
            // interval as a band.
            let rates: Vec<(f64, Rate)> = by_it
                .values()
                .map(|v| {
                    let refs: Vec<&EvalReport> = v.iter().collect();
                    (v[0].env_steps as f64 / 1e6, pooled(&refs))
                })
                .collect();
            series.push(Series {
                label: m.clone(),
                points: rates.iter().map(|(x, r)| (*x, r.rate)).collect(),
                band: rates
                    .iter()
                    .map(|(x, r)| (*x, r.ci_low, r.ci_high))
                    .collect(),
                colour: None,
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
    Ok(())
}

/// The per-height, per-family, per-level and per-direction figures.
pub(crate) fn protocol_figures(ctx: &Ctx, md: &mut String) -> Result<()> {
    let (layout, runs, fig) = (ctx.layout, ctx.runs, &ctx.fig);
    // Per-height, per-family and per-direction figures.
    for p in ctx.cfg.all_protocols() {
        for arm in &ctx.arms {
            let m = &arm.name;
            let mut by_it: BTreeMap<u64, Vec<EvalReport>> = BTreeMap::new();
            for r in ctx.runs_of(m) {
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
                                ..Default::default()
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
                        md,
                        fig,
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
                            md,
                            fig,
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
                        ..Default::default()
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
            levels_comparison(md, fig, layout, &ctx.arms, runs)?;
        }
    }
    Ok(())
}

/// hcl-levels at each run's last checkpoint, methods side by side: success
/// and waypoint completion against level, pooled over families and seeds, as
/// figures and a table. Completion still separates methods where no trial
/// reaches every waypoint.
fn levels_comparison(
    md: &mut String,
    fig: &Path,
    layout: &Layout,
    arms: &[Arm],
    runs: &[RunSpec],
) -> Result<()> {
    // Per method and level: the pooled success and the trial-weighted completion.
    let mut cols: Vec<BTreeMap<usize, (Rate, f64)>> = Vec::new();
    for arm in arms {
        let mut acc: BTreeMap<usize, (u64, u64, f64)> = BTreeMap::new();
        for r in runs.iter().filter(|r| r.arm == arm.name) {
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
        let series = arms
            .iter()
            .zip(&cols)
            .map(|(a, c)| Series {
                label: a.name.clone(),
                points: c.iter().map(|(l, v)| (*l as f64, pick(v))).collect(),
                ..Default::default()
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
        arms.iter()
            .map(|a| format!("{} success, completion", a.name))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(arms.len())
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
