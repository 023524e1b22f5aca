//! `tacl plot`: learning curves of a run from its metrics.jsonl (or
//! metrics.jsonl.gz), as PNG
//! (a distillation's: its losses and the student's episodes).

use std::path::PathBuf;

use anyhow::{Context, Result};
use tacl_plot::{LineChart, Series, line_chart};
use tacl_train::metrics::MetricsRecord;

/// Arguments of `tacl plot`.
#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// Run folder (reads metrics.jsonl).
    #[arg(long)]
    pub run: PathBuf,
    /// Output folder (default: the run folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// A value of a metrics line.
type Pick = fn(&MetricsRecord) -> Option<f64>;

/// Runs `tacl plot`.
pub fn run(a: &PlotArgs) -> Result<()> {
    if tacl_train::core::folder::RunKind::is_distillation(&a.run) {
        return plot_distill(a);
    }
    let path = a.run.join(tacl_train::core::folder::RunLayout::METRICS);
    // Plain, or compressed as committed results keep it.
    let text = tacl_train::core::folder::RunLayout::new(&a.run).read_metrics()?;
    let recs: Vec<MetricsRecord> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .with_context(|| format!("{}: line {}: not a metrics line", path.display(), i + 1))
        })
        .collect::<Result<_>>()?;
    anyhow::ensure!(
        !recs.is_empty(),
        "{}: no iterations logged yet",
        path.display()
    );
    let out = a.out.clone().unwrap_or_else(|| a.run.clone());
    std::fs::create_dir_all(&out)?;
    let series = |x: Pick, y: Pick, label: &str, scale: f64| Series {
        label: label.into(),
        points: recs
            .iter()
            .filter_map(|r| Some((x(r)?, y(r)? * scale)))
            .collect(),
        ..Default::default()
    };
    let wall_min: Pick = |r| Some(r.wall_s / 60.0);
    let steps_m: Pick = |r| Some(r.env_steps as f64 / 1e6);
    let mut written = Vec::new();
    for (x, x_label, file) in [
        (
            wall_min,
            "training wall time (min)",
            "learning-curve-wall.png",
        ),
        (
            steps_m,
            "environment steps (millions)",
            "learning-curve-steps.png",
        ),
    ] {
        let chart = LineChart {
            title: format!(
                "{}: waypoint completion and trajectory success",
                a.run.display()
            ),
            x_label: x_label.into(),
            y_label: "% of the last 100 episodes".into(),
            y_range: Some((0.0, 100.0)),
            h_lines: vec![(80.0, "80 % target".into())],
            series: vec![
                series(
                    x,
                    |r| r.episode.waypoint_completion,
                    "waypoint completion",
                    100.0,
                ),
                series(
                    x,
                    |r| r.episode.trajectory_success,
                    "trajectory success",
                    100.0,
                ),
                series(
                    x,
                    |r| r.episode.fall_rate,
                    "episodes ended by a fall",
                    100.0,
                ),
            ],
        };
        let p = out.join(file);
        line_chart(&chart, &p, 1000, 560)?;
        written.push(p);
    }
    let p = out.join("episode-length.png");
    line_chart(
        &LineChart {
            title: "mean episode length".into(),
            x_label: "training wall time (min)".into(),
            y_label: "s".into(),
            y_range: None,
            h_lines: vec![],
            series: vec![series(
                wall_min,
                |r| r.episode.length_s,
                "episode length",
                1.0,
            )],
        },
        &p,
        1000,
        400,
    )?;
    written.push(p);
    for p in written {
        println!("{}", p.display());
    }
    Ok(())
}

/// A distillation's curves: the DAgger losses and the student's episodes
/// against environment steps.
fn plot_distill(a: &PlotArgs) -> Result<()> {
    use tacl_distill::metrics::DistillRecord;
    let path = a.run.join(tacl_train::core::folder::RunLayout::METRICS);
    // Plain, or compressed as committed results keep it.
    let text = tacl_train::core::folder::RunLayout::new(&a.run).read_metrics()?;
    let recs: Vec<DistillRecord> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l).with_context(|| {
                format!(
                    "{}: line {}: not a distillation line",
                    path.display(),
                    i + 1
                )
            })
        })
        .collect::<Result<_>>()?;
    anyhow::ensure!(
        !recs.is_empty(),
        "{}: no iterations logged yet",
        path.display()
    );
    let out = a.out.clone().unwrap_or_else(|| a.run.clone());
    std::fs::create_dir_all(&out)?;
    type P = fn(&DistillRecord) -> Option<f64>;
    let series = |y: P, label: &str, scale: f64| Series {
        label: label.into(),
        points: recs
            .iter()
            .filter_map(|r| Some((r.env_steps as f64 / 1e6, y(r)? * scale)))
            .collect(),
        ..Default::default()
    };
    let x_label = "distillation environment steps (millions)";
    let losses = out.join("distill-losses.png");
    line_chart(
        &LineChart {
            title: format!("{}: DAgger losses (mean L2 error)", a.run.display()),
            x_label: x_label.into(),
            y_label: "error".into(),
            y_range: None,
            h_lines: vec![],
            series: vec![
                series(|r| Some(r.loss.action), "actions (student - teacher)", 1.0),
                series(|r| Some(r.loss.yaw), "yaw errors, rad", 1.0),
            ],
        },
        &losses,
        1000,
        480,
    )?;
    let episodes = out.join("distill-episodes.png");
    line_chart(
        &LineChart {
            title: format!("{}: the student's episodes (it acts)", a.run.display()),
            x_label: x_label.into(),
            y_label: "% of the episode window".into(),
            y_range: Some((0.0, 100.0)),
            h_lines: vec![],
            series: vec![
                series(
                    |r| r.episode.waypoint_completion,
                    "waypoint completion",
                    100.0,
                ),
                series(
                    |r| r.episode.trajectory_success,
                    "trajectory success",
                    100.0,
                ),
                series(|r| r.episode.fall_rate, "episodes ended by a fall", 100.0),
                series(
                    |r| Some(r.yaw_predicted_share),
                    "steps on the predicted yaw",
                    100.0,
                ),
            ],
        },
        &episodes,
        1000,
        480,
    )?;
    println!("{}", losses.display());
    println!("{}", episodes.display());
    Ok(())
}
