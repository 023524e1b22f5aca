//! The headline section: every method's success on every protocol at the
//! end of training, the pairwise comparison on the headline protocol, and
//! `summary.json`'s success figures (headline and by protocol).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use tacl_eval::{EvalReport, Rate};

use crate::Result;

use super::common::{pct, pooled};
use super::{Ctx, MethodSummary, Summary};
use crate::layout::read_evals;

/// Writes the results table and returns the summary.
pub(crate) fn headline(ctx: &Ctx, md: &mut String) -> Result<Summary> {
    let (cfg, layout) = (ctx.cfg, ctx.layout);
    // Headline table and summary.
    let headline = cfg.headline();
    let mut summary = Summary {
        title: cfg.title.clone(),
        protocol: headline,
        methods: BTreeMap::new(),
        by_protocol: BTreeMap::new(),
        ablation: BTreeMap::new(),
    };
    let _ = writeln!(md, "## Results at the end of training\n");
    let _ = writeln!(
        md,
        "| method | protocol | success | env steps | wall time | action delay |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for arm in &ctx.arms {
        let m = &arm.name;
        for p in cfg.all_protocols() {
            let finals: Vec<EvalReport> = ctx
                .runs_of(m)
                .filter_map(|r| read_evals(layout, &r.name, p).pop())
                .collect();
            if finals.is_empty() {
                continue;
            }
            let refs: Vec<&EvalReport> = finals.iter().collect();
            let rate = pooled(&refs);
            let walls: Vec<f64> = ctx
                .runs_of(m)
                .filter_map(|r| {
                    tacl_train::core::checkpoint::Checkpoints::new(&layout.run_dir(&r.name))
                        .latest()
                        .and_then(|(_, d)| {
                            tacl_train::core::checkpoint::Checkpoints::read_state(&d).ok()
                        })
                })
                .map(|s| s.wall_s)
                .collect();
            // No checkpoint left (a folder that kept only its evaluations):
            // unknown, not 0 s.
            let wall = walls.iter().fold(0.0, |a, w| a + w);
            let wall_text = if walls.is_empty() {
                "-".to_string()
            } else {
                format!("{wall:.0} s")
            };
            let steps = finals.iter().map(|f| f.env_steps).max().unwrap_or(0);
            // The delay each checkpoint trained with (docs/evaluation.md).
            let mut delays: Vec<usize> = finals.iter().map(|f| f.action_delay_steps).collect();
            delays.sort_unstable();
            delays.dedup();
            let delays: Vec<String> = delays.iter().map(|d| format!("{d} steps")).collect();
            let _ = writeln!(
                md,
                "| {m} | {p} | {} | {steps} | {wall_text} | {} |",
                pct(&rate),
                delays.join(", ")
            );
            let ms = MethodSummary {
                success: rate.rate,
                ci_low: rate.ci_low,
                ci_high: rate.ci_high,
                trials: rate.trials,
                env_steps: steps,
                wall_s: wall,
                seeds: ctx.runs_of(m).map(|r| r.seed).collect(),
                per_seed: finals.iter().map(|f| f.success.rate).collect(),
                iterations: finals.iter().map(|f| f.iteration).collect(),
            };
            if p == headline {
                summary.methods.insert(m.clone(), ms.clone());
            }
            summary
                .by_protocol
                .entry(p.name().to_string())
                .or_default()
                .insert(m.clone(), ms);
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
    Ok(summary)
}
