//! Pieces every report section uses: rates as text, pooling over seeds,
//! charts, evenly spread picks.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use tacl_eval::eval::GroupRate;
use tacl_eval::{EvalReport, Rate};

use crate::Result;
use tacl_plot::{LineChart, Series, line_chart};

/// The mean of `v`; `None` when it is empty.
pub(crate) fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// A rate as `12.3 % [4.5, 6.7] (n=89)`.
pub(crate) fn pct(r: &Rate) -> String {
    format!(
        "{:.1} % [{:.1}, {:.1}] (n={})",
        100.0 * r.rate,
        100.0 * r.ci_low,
        100.0 * r.ci_high,
        r.trials
    )
}

/// Pools group rates with the same key over seeds.
pub(crate) fn pool_groups(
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

/// One line per family (success against `x`), drawn to `figures/<name>` and
/// linked from the report.
pub(crate) fn family_chart(
    md: &mut String,
    fig: &Path,
    name: &str,
    title: &str,
    x: &str,
    fam: BTreeMap<String, Vec<(f64, f64)>>,
) -> Result<()> {
    let series = fam
        .into_iter()
        .map(|(label, points)| Series {
            label,
            points,
            ..Default::default()
        })
        .collect();
    chart(&fig.join(name), title, x, "success", series, true)?;
    let _ = writeln!(md, "![{title}](figures/{name})\n");
    Ok(())
}

/// The rate of every trial of `reports` together.
pub(crate) fn pooled(reports: &[&EvalReport]) -> Rate {
    Rate::new(
        reports.iter().map(|r| r.success.successes).sum(),
        reports.iter().map(|r| r.success.trials).sum(),
    )
}

/// A line chart of `series` (y in [0, 1] when `unit_y`) as a 900 x 540 PNG.
pub(crate) fn chart(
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

/// Picks at most `k` evenly spread items, the last always included.
pub(crate) fn spread<T: Clone>(v: &[T], k: usize) -> Vec<T> {
    if v.len() <= k {
        return v.to_vec();
    }
    (0..k)
        .map(|i| v[(i * (v.len() - 1)) / (k - 1).max(1)].clone())
        .collect()
}
