//! The ablation section on random feasible trajectories: evaluator
//! accuracy, sampler energy and success per method, and how the labelled
//! segments ended.

use std::fmt::Write as _;

use tacl_eval::eval::FLAT_CROSSING_M;
use tacl_eval::{EvalReport, Protocol};

use super::Ctx;
use super::common::{pct, pooled};
use crate::config::RunSpec;
use crate::layout::{Layout, read_evals};

/// Writes the ablation table and the segment-end table.
pub(crate) fn section(ctx: &Ctx, md: &mut String) {
    let (cfg, layout, runs, methods) = (ctx.cfg, ctx.layout, ctx.runs, &ctx.methods);
    // The ablation table.
    if cfg.protocols.contains(&Protocol::RandomFeasible) {
        let _ = writeln!(md, "## Ablation (random feasible trajectories)\n");
        let _ = writeln!(
            md,
            "| method | evaluator accuracy | sampler energy | success |"
        );
        let _ = writeln!(md, "|---|---|---|---|");
        for m in methods {
            let finals: Vec<EvalReport> = ctx
                .runs_of(*m)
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
        segment_ends_table(md, layout, runs);
    }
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
