//! The ablation section on random feasible trajectories, in the layout of
//! the paper's Table 4 (evaluator accuracy, sampler energy, success) with the
//! paper's figures beside ours and a verdict per claim; the in-loop
//! evaluator's held-out accuracy and the sampler's energy update by update;
//! and how the labelled segments ended.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use tacl_curriculum::records::UpdateRecord;
use tacl_eval::eval::FLAT_CROSSING_M;
use tacl_eval::{EvalReport, Protocol, Rate};
use tacl_plot::Series;
use tacl_train::Method;

use super::common::{chart, mean, pct, pooled};
use super::{AblationSummary, Ctx};
use crate::Result;
use crate::config::{Arm, RunSpec};
use crate::layout::{Layout, read_evals};

/// The paper's Table 4 (Map_A, 1 000 random feasible trajectories):
/// (method, evaluator accuracy, average sampler energy, success).
const PAPER_TABLE: [(Method, Option<f64>, Option<f64>, f64); 3] = [
    (Method::Randst, None, None, 0.352),
    (Method::TaclNoCvae, Some(0.673), Some(0.013), 0.474),
    (Method::Tacl, Some(0.925), Some(0.021), 0.946),
];

/// The paper's rows first (the plain methods), in its order, then every
/// other arm.
fn paper_order(arms: &[Arm]) -> Vec<Arm> {
    let mut v: Vec<Arm> = PAPER_TABLE
        .iter()
        .filter_map(|r| arms.iter().find(|a| a.plain && a.method == r.0).cloned())
        .collect();
    let rest: Vec<Arm> = arms.iter().filter(|a| !v.contains(a)).cloned().collect();
    v.extend(rest);
    v
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

/// (iteration, value) points of a figure.
type Points = Vec<(f64, f64)>;

/// Held-out accuracy of every refit of a run and the final sampler energy
/// of every adopted update, by iteration.
pub(crate) fn in_loop(layout: &Layout, run: &str) -> (Points, Points) {
    let (mut acc, mut energy) = (Vec::new(), Vec::new());
    for u in UpdateRecord::read_all(&layout.run_dir(run)) {
        let Some(f) = u.refit() else { continue };
        let it = u.log.iteration as f64;
        if let Some(a) = f.accuracy {
            acc.push((it, a));
        }
        // An update that kept its old set ran no sampler.
        if u.log.adopted {
            energy.push((it, f.sampler.final_energy));
        }
    }
    (acc, energy)
}

/// Writes the section; returns its figures by method.
pub(crate) fn section(ctx: &Ctx, md: &mut String) -> Result<BTreeMap<String, AblationSummary>> {
    let mut out = BTreeMap::new();
    if !ctx.cfg.all_protocols().contains(&Protocol::RandomFeasible) {
        return Ok(out);
    }
    let layout = ctx.layout;
    let _ = writeln!(md, "## Ablation (random feasible trajectories)\n");
    let _ = writeln!(
        md,
        "The paper's Table 4 at our scale: {} random feasible trajectories on the training map \
         (the paper: 1 000 on Map_A) at each run's last checkpoint. Evaluator accuracy: the \
         run's evaluator at that checkpoint on the labelled segments of those trials; in-loop: \
         its held-out accuracy at the refits, mean over the updates; energy: the sampler's mean \
         final energy at the last update; means over seeds, success pooled.\n",
        ctx.cfg.protocol.random_trials
    );
    let _ = writeln!(
        md,
        "| method | evaluator accuracy | in-loop accuracy | sampler energy | success | paper: accuracy | paper: energy | paper: success |\n|---|---|---|---|---|---|---|---|"
    );
    let mut rates: BTreeMap<String, Rate> = BTreeMap::new();
    let mut accs: BTreeMap<String, Rate> = BTreeMap::new();
    for arm in paper_order(&ctx.arms) {
        let m = arm.name.clone();
        let finals: Vec<EvalReport> = ctx
            .runs_of(&m)
            .filter_map(|r| read_evals(layout, &r.name, Protocol::RandomFeasible).pop())
            .collect();
        if finals.is_empty() {
            continue;
        }
        let refs: Vec<&EvalReport> = finals.iter().collect();
        let rate = pooled(&refs);
        let in_loop_acc: Vec<f64> = ctx
            .runs_of(&m)
            .flat_map(|r| in_loop(layout, &r.name).0)
            .map(|p| p.1)
            .collect();
        let s = AblationSummary {
            evaluator_accuracy: mean(
                &finals
                    .iter()
                    .filter_map(|r| r.evaluator_accuracy)
                    .collect::<Vec<_>>(),
            ),
            in_loop_accuracy: mean(&in_loop_acc),
            sampler_energy: mean(
                &finals
                    .iter()
                    .filter_map(|r| r.sampler_energy)
                    .collect::<Vec<_>>(),
            ),
            success: rate.rate,
            ci_low: rate.ci_low,
            ci_high: rate.ci_high,
            trials: rate.trials,
        };
        // The accuracy as a rate over the labelled segments, for its interval.
        if s.evaluator_accuracy.is_some() {
            let (mut right, mut n) = (0u64, 0u64);
            for r in &finals {
                if let Some(a) = r.evaluator_accuracy {
                    let k = r.segment_ends.total();
                    right += (a * k as f64).round() as u64;
                    n += k;
                }
            }
            accs.insert(m.clone(), Rate::new(right.min(n), n));
        }
        let paper = PAPER_TABLE.iter().find(|r| arm.plain && r.0 == arm.method);
        let _ = writeln!(
            md,
            "| {m} | {} | {} | {} | {} | {} | {} | {} |",
            accs.get(&m).map_or_else(|| "-".to_string(), pct),
            opt(s.in_loop_accuracy, 3),
            opt(s.sampler_energy, 3),
            pct(&rate),
            paper
                .and_then(|p| p.1)
                .map_or_else(|| "-".into(), |a| format!("{:.1} %", 100.0 * a)),
            paper.map_or_else(|| "-".into(), |p| opt(p.2, 3)),
            paper.map_or_else(|| "-".into(), |p| format!("{:.1} %", 100.0 * p.3)),
        );
        rates.insert(m.clone(), rate);
        out.insert(m, s);
    }
    let _ = writeln!(md);
    verdicts(md, &rates, &accs);
    in_loop_figures(ctx, md)?;
    segment_ends_table(md, layout, ctx.runs);
    Ok(out)
}

/// One line per claim of the paper's table: which way our intervals point.
fn verdicts(md: &mut String, rates: &BTreeMap<String, Rate>, accs: &BTreeMap<String, Rate>) {
    let verdict = |hi: &Rate, lo: &Rate| {
        if hi.separated_from(lo) {
            if hi.rate > lo.rate {
                "shown"
            } else {
                "reversed"
            }
        } else {
            "not separated"
        }
    };
    let mut lines = Vec::new();
    let claims = [
        (Method::Tacl, Method::TaclNoCvae, "success"),
        (Method::Tacl, Method::Randst, "success"),
        (Method::TaclNoCvae, Method::Randst, "success"),
        (Method::Tacl, Method::TaclNoCvae, "evaluator accuracy"),
    ];
    for (a, b, what) in claims {
        let set = if what == "success" { rates } else { accs };
        if let (Some(ra), Some(rb)) = (set.get(a.name()), set.get(b.name())) {
            lines.push(format!(
                "- {what}, {a} above {b}: {:.1} % against {:.1} %: **{}**",
                100.0 * ra.rate,
                100.0 * rb.rate,
                verdict(ra, rb)
            ));
        }
    }
    if !lines.is_empty() {
        let _ = writeln!(
            md,
            "The paper's claims at this budget (shown: 95 % intervals disjoint in the paper's \
             direction; the accuracy's interval counts the labelled segments as independent, \
             which they are not within a trial):\n\n{}\n",
            lines.join("\n")
        );
    }
}

/// The in-loop evaluator's held-out accuracy and the sampler's energy,
/// update by update, for every run with a curriculum.
fn in_loop_figures(ctx: &Ctx, md: &mut String) -> Result<()> {
    let (mut acc, mut energy) = (Vec::new(), Vec::new());
    for r in ctx.runs.iter().filter(|r| r.method.is_tacl()) {
        let (a, e) = in_loop(ctx.layout, &r.name);
        if !a.is_empty() {
            acc.push(Series {
                label: r.name.clone(),
                points: a,
                ..Default::default()
            });
        }
        if !e.is_empty() {
            energy.push(Series {
                label: r.name.clone(),
                points: e,
                ..Default::default()
            });
        }
    }
    if acc.is_empty() && energy.is_empty() {
        return Ok(());
    }
    chart(
        &ctx.fig.join("evaluator-accuracy.png"),
        "in-loop evaluator: accuracy on held-out labels at each refit",
        "iteration",
        "accuracy",
        acc,
        true,
    )?;
    chart(
        &ctx.fig.join("sampler-energy.png"),
        "sampler: mean final energy of the chains at each adopted update",
        "iteration",
        "energy",
        energy,
        false,
    )?;
    let _ = writeln!(
        md,
        "![evaluator accuracy](figures/evaluator-accuracy.png)\n\n![sampler energy](figures/sampler-energy.png)\n"
    );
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
