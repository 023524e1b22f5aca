//! `tacl bench learn`: a learner's steps to 20 / 40 / 60 % waypoint
//! completion on several seeds, beside reference learners' curves.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result};
use tacl_train::TrainConfig;
use tacl_train::bench_learn::{
    CurvePoint, MILESTONES, Milestones, median, milestones, reference_curve, run_curve, seed_dir,
    train_seed,
};

/// Arguments of `tacl bench learn`.
#[derive(clap::Args, Debug)]
pub struct LearnArgs {
    /// Training configuration (TOML, as `tacl train --config`).
    #[arg(long)]
    config: PathBuf,
    /// Seeds (comma-separated); each trains in <out>/seed-<seed>.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    seeds: Vec<u64>,
    /// Environment steps each seed trains (the equal budget). Range
    /// [1, 10^12].
    #[arg(long)]
    env_steps: u64,
    /// Folder of the seeds' run folders; a run already there resumes (or,
    /// trained far enough, is only read).
    #[arg(long)]
    out: PathBuf,
    /// The label of this learner in the report.
    #[arg(long, default_value = "tacl")]
    label: String,
    /// A reference learner's curves: LABEL=DIR, with DIR/seed-<seed>/curve.jsonl
    /// (as examples/rsl_rl_flat.py writes them) or a tacl run (another
    /// configuration's `bench learn --out`) for every seed. Repeatable.
    #[arg(long = "reference")]
    references: Vec<String>,
    /// Override runner.num_threads. Range [1, 256].
    #[arg(long)]
    threads: Option<usize>,
    /// Write the steps to each milestone here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Draw every curve into this PNG.
    #[arg(long)]
    figure: Option<PathBuf>,
}

/// Runs `tacl bench learn`.
pub fn run(a: &LearnArgs) -> Result<()> {
    anyhow::ensure!(!a.seeds.is_empty(), "--seeds: give at least one seed");
    anyhow::ensure!(
        (1..=1_000_000_000_000).contains(&a.env_steps),
        "--env-steps {} is outside [1, 10^12]",
        a.env_steps
    );
    let mut cfg = TrainConfig::load(&a.config)?;
    if let Some(t) = a.threads {
        cfg.runner.num_threads = t;
        cfg.validate()?;
    }
    crate::kernels::ensure(cfg.runner.kind.cpu_kernels)?;
    let mut curves: BTreeMap<String, Vec<Vec<CurvePoint>>> = BTreeMap::new();
    for &s in &a.seeds {
        eprintln!(
            "bench learn: {} seed {s} to {} env steps",
            a.label, a.env_steps
        );
        train_seed(&cfg, s, a.env_steps, &a.out)?;
        let c = run_curve(&seed_dir(&a.out, s))?;
        curves.entry(a.label.clone()).or_default().push(c);
    }
    for r in &a.references {
        let (label, dir) = r
            .split_once('=')
            .with_context(|| format!("--reference {r}: expected LABEL=DIR"))?;
        anyhow::ensure!(
            label != a.label,
            "--reference {r}: the label {label} is this learner's"
        );
        for &s in &a.seeds {
            let c = reference_curve(&seed_dir(std::path::Path::new(dir), s))?;
            curves.entry(label.to_string()).or_default().push(c);
        }
    }
    let report: Milestones = curves
        .iter()
        .map(|(l, c)| (l.clone(), milestones(c)))
        .collect();
    print_table(&report, &a.seeds);
    if let Some(p) = &a.json {
        tacl_eval::write_json(p, &report)?;
        println!("json: {}", p.display());
    }
    if let Some(p) = &a.figure {
        draw(&curves, &a.seeds, p)?;
        println!("figure: {}", p.display());
    }
    Ok(())
}

fn print_table(report: &Milestones, seeds: &[u64]) {
    let m = |s: Option<u64>| s.map_or("never".to_string(), |v| format!("{:.2} M", v as f64 / 1e6));
    println!(
        "learner  seed    {}",
        MILESTONES.map(|x| format!("to {x} %")).join("    ")
    );
    for (label, by) in report {
        for (i, s) in seeds.iter().enumerate() {
            let row: Vec<String> = MILESTONES
                .iter()
                .map(|x| m(by[&x.to_string()][i]))
                .collect();
            println!("{label:8} {s:4}    {}", row.join("    "));
        }
        let row: Vec<String> = MILESTONES
            .iter()
            .map(|x| m(median(&by[&x.to_string()])))
            .collect();
        println!("{label:8} median  {}", row.join("    "));
    }
}

fn draw(
    curves: &BTreeMap<String, Vec<Vec<CurvePoint>>>,
    seeds: &[u64],
    p: &std::path::Path,
) -> Result<()> {
    // One colour a learner, its seeds' lines under one legend entry.
    let seed_list = seeds
        .iter()
        .map(u64::to_string)
        .collect::<Vec<_>>()
        .join(", ");
    let series = curves
        .iter()
        .enumerate()
        .flat_map(|(k, (label, cs))| {
            let legend = format!("{label}, seeds {seed_list}");
            cs.iter().enumerate().map(move |(i, c)| tacl_plot::Series {
                label: if i == 0 {
                    legend.clone()
                } else {
                    String::new()
                },
                points: c
                    .iter()
                    .map(|q| (q.env_steps as f64 / 1e6, 100.0 * q.waypoint_completion))
                    .collect(),
                colour: Some(k),
                ..Default::default()
            })
        })
        .collect();
    let chart = tacl_plot::LineChart {
        title: "Waypoint completion of recent episodes, every seed".into(),
        x_label: "environment steps (M)".into(),
        y_label: "waypoint completion (%)".into(),
        y_range: Some((0.0, 100.0)),
        h_lines: MILESTONES
            .iter()
            .map(|&m| (m as f64, format!("{m} %")))
            .collect(),
        series,
    };
    tacl_plot::line_chart(&chart, p, 900, 520)?;
    Ok(())
}
