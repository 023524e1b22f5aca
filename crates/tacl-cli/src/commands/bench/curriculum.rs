//! `tacl bench curriculum`: the curriculum against a known answer.

use std::path::PathBuf;

use anyhow::{Context, Result};

#[derive(clap::Args, Debug)]
pub struct CurriculumArgs {
    /// Write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write one PNG per method and capability here: the sampled
    /// trajectories over map-a, coloured by predicted difficulty.
    #[arg(long)]
    figures: Option<PathBuf>,
    /// Threads (rayon and libtorch).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Curriculum settings to benchmark instead of the defaults: a TOML file
    /// shaped like a training configuration's `[curriculum]` table (its
    /// `descriptors`, `model`, `sampler` and `prior_correction` are read).
    #[arg(long)]
    config: Option<PathBuf>,
}

pub fn run(a: &CurriculumArgs) -> Result<()> {
    use tacl_curriculum::bench::{self as cb, BenchConfig};
    super::check_threads(&[a.threads])?;
    tacl_learn::tch::set_num_threads(a.threads as i32);
    tacl_learn::tch::manual_seed(a.seed as i64);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()?;
    let (map, energy) = super::map_a_energy()?;
    let mut cfg = BenchConfig {
        seed: a.seed,
        ..Default::default()
    };
    if let Some(p) = &a.config {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("{}: cannot read", p.display()))?;
        let c: tacl_curriculum::tacl::TaclConfig = toml::from_str(&text).map_err(|e| {
            let at = tacl_train::config::toml_location(&text, &e);
            anyhow::anyhow!("{}: {at}: {}", p.display(), e.message())
        })?;
        c.validate()
            .with_context(|| format!("{}: invalid", p.display()))?;
        cfg.descriptors = c.descriptors;
        cfg.model = c.model;
        cfg.sampler = c.sampler;
        cfg.prior_correction = c.prior_correction;
    }
    eprintln!(
        "bench curriculum: known-answer capability model on map-a, {} threads ...",
        a.threads
    );
    let (r, samples) = pool.install(|| cb::run(&energy, &cfg))?;
    println!(
        "evaluator accuracy          {:.4} (Bayes {:.4}, no-CVAE {:.4}; {} held-out segments)",
        r.evaluator_accuracy, r.bayes_accuracy, r.evaluator_accuracy_nocvae, r.test_segments
    );
    println!(
        "calibration error           {:.4}; by capability {:.3?} (known answer as the scorer: {:.3?})",
        r.calibration_error,
        r.calibration_error_by_capability,
        r.oracle_calibration_error_by_capability
    );
    println!(
        "sampled segments            mean target {:.3}, predicted {:.3}, true failure {:.3} (label failure rate {:.3})",
        r.mean_target,
        r.sampled_mean_predicted_difficulty,
        r.sampled_mean_true_failure,
        r.label_failure_rate
    );
    for (t, p, k) in &r.calibration_bins {
        println!("  target {t:.3}: true failure rate {p:.3} ({k} segments)");
    }
    println!(
        "crossed height by capability {:?} m for {:?} m (random segments {:.3} m)",
        r.mean_crossed_height_by_capability, r.capabilities_m, r.random_crossed_height_m
    );
    println!(
        "abs height change by capability {:.3?} m (drops counted fully)",
        r.mean_abs_height_change_by_capability
    );
    println!("descriptors/s               {:.0}", r.descriptors_per_s);
    println!(
        "sampler segment evals/s     {:.0} (median of {} runs of {:.3?} s)",
        r.sampler_segment_evals_per_s,
        r.sampler_seconds_runs.len(),
        r.sampler_seconds_runs
    );
    println!(
        "update                      {:.2} s (refit {:.2} s, sampler {:.2} s: start {:.2} s, MH patches {:.2} s, MH scoring {:.2} s), acceptance {:.3}",
        r.update_seconds,
        r.fit_seconds,
        r.sampler_seconds,
        r.sampler_construct_seconds,
        r.sampler_patch_seconds,
        r.sampler_score_seconds,
        r.acceptance
    );
    if let Some(dir) = &a.figures {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
        for s in &samples {
            let mut ov = tacl_terrain::preview::Overlay::default();
            for (t, d) in s.sampled.trajectories.iter().zip(&s.sampled.difficulties) {
                for (w, di) in t.waypoints_m.windows(2).zip(d) {
                    let c = colorous::TURBO.eval_continuous(di.clamp(0.0, 1.0) as f64);
                    ov.paths.push((vec![w[0], w[1]], [c.r, c.g, c.b]));
                }
            }
            let img = tacl_terrain::preview::render(&map, &ov, 1600);
            let path = dir.join(format!(
                "sampled-{}-capability-{:.2}.png",
                s.method, s.capability_m
            ));
            tacl_terrain::preview::save_rgb_png(&img, &path)?;
            println!("figure                      {}", path.display());
        }
    }
    if let Some(p) = &a.json {
        std::fs::write(p, serde_json::to_string_pretty(&r)?)
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    Ok(())
}
