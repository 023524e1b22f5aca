//! The arms side by side, when an experiment has variants: success and
//! waypoint completion on the headline protocol, where each curriculum arm
//! put its tasks (the share of its last task set's segments that cross an
//! obstacle) and how well its evaluator predicted, in one table.

use std::fmt::Write as _;

use tacl_curriculum::records::UpdateRecord;
use tacl_eval::{EvalReport, Protocol};

use super::Ctx;
use super::ablation::in_loop;
use super::common::{mean, pct, pooled};
use crate::Result;
use crate::layout::read_evals;

/// The share of a run's last task set's segments that cross at least the
/// experiment's `obstacle_crossing_m` of height range; `None` without
/// curriculum records.
fn obstacle_share(ctx: &Ctx, run: &crate::config::RunSpec) -> Result<Option<f64>> {
    let Some(last) = UpdateRecord::read_all(&ctx.layout.run_dir(&run.name)).pop() else {
        return Ok(None);
    };
    let map = tacl_train::terrain::load_terrain(&run.config)?.map;
    let (mut obstacle, mut all) = (0usize, 0usize);
    for t in &last.trajectories {
        for w in t.waypoints_m.windows(2) {
            all += 1;
            obstacle += usize::from(map.range_along_m(w[0], w[1]) >= ctx.cfg.obstacle_crossing_m);
        }
    }
    Ok((all > 0).then(|| obstacle as f64 / all as f64))
}

/// The mean of `v` as a percentage, `-` when it is empty.
fn mean_pct(v: &[f64]) -> String {
    mean(v).map_or_else(|| "-".into(), |m| format!("{:.1} %", 100.0 * m))
}

/// Writes the table (nothing without variants).
pub(crate) fn section(ctx: &Ctx, md: &mut String) -> Result<()> {
    if ctx.cfg.variants.is_empty() {
        return Ok(());
    }
    let h = ctx.cfg.headline();
    let crossing_m = ctx.cfg.obstacle_crossing_m;
    let _ = writeln!(
        md,
        "## Arms side by side\n\n\
         At each run's last checkpoint: {h} success (seeds pooled) and waypoint completion \
         (trial-weighted); the share of the last task set's segments crossing at least \
         {crossing_m} m of height range (obstacle segments, `obstacle_crossing_m`); the in-loop evaluator's \
         held-out accuracy, mean over the refits; the evaluator's accuracy on the labelled \
         segments of the random-feasible trials (when evaluated). Means over seeds.\n\n\
         | arm | {h} success | {h} completion | obstacle segments | in-loop accuracy | evaluator accuracy |\n\
         |---|---|---|---|---|---|"
    );
    for arm in &ctx.arms {
        let finals: Vec<EvalReport> = ctx
            .runs_of(&arm.name)
            .filter_map(|r| read_evals(ctx.layout, &r.name, h).pop())
            .collect();
        let refs: Vec<&EvalReport> = finals.iter().collect();
        let trials: u64 = finals.iter().map(|e| e.success.trials).sum();
        let completion = finals
            .iter()
            .map(|e| e.mean_completion * e.success.trials as f64)
            .sum::<f64>()
            / trials.max(1) as f64;
        let mut shares = Vec::new();
        for r in ctx.runs_of(&arm.name) {
            shares.extend(obstacle_share(ctx, r)?);
        }
        let in_loop_acc: Vec<f64> = ctx
            .runs_of(&arm.name)
            .flat_map(|r| in_loop(ctx.layout, &r.name).0)
            .map(|p| p.1)
            .collect();
        let trial_acc: Vec<f64> = ctx
            .runs_of(&arm.name)
            .filter_map(|r| read_evals(ctx.layout, &r.name, Protocol::RandomFeasible).pop())
            .filter_map(|e| e.evaluator_accuracy)
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            arm.name,
            if finals.is_empty() {
                "-".into()
            } else {
                pct(&pooled(&refs))
            },
            if finals.is_empty() {
                "-".into()
            } else {
                format!("{:.1} %", 100.0 * completion)
            },
            mean_pct(&shares),
            mean_pct(&in_loop_acc),
            mean_pct(&trial_acc)
        );
    }
    let _ = writeln!(md);
    Ok(())
}
