//! `tacl bench`: benchmarks that print their figures (never run as tests).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use tacl_sim::bench;
use tacl_tasks::{FeasibilityConfig, HardEnergy, RandomFeasibleSampler, SamplerConfig};
use tacl_terrain::{TerrainLayers, TraversabilityConfig};

use tacl_sim::{EnvConfig, RobotSpec};
use tacl_terrain::generate::map_a::{self, MapAConfig};
use tacl_train::tasks::RandomFeasibleTasks;

/// Arguments of `tacl bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchKind,
}

#[derive(clap::Subcommand, Debug)]
enum BenchKind {
    /// The full environment under random actions against a bare mj_step loop
    /// on the same threads, model and terrain (built-in map-a, seed 1).
    Sim(SimArgs),
    /// One PPO update (5 epochs x 4 minibatches) at the reference network
    /// sizes, against the same update in PyTorch from Python (bench/ppo_torch.py).
    Ppo(PpoArgs),
    /// The curriculum against a known answer: a synthetic capability model
    /// (not a policy) with known failure probabilities replaces the robot, on
    /// map-a (seed 1).
    Curriculum(CurriculumArgs),
}

#[derive(clap::Args, Debug)]
struct CurriculumArgs {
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

fn run_curriculum(a: &CurriculumArgs) -> Result<()> {
    use tacl_curriculum::bench::{self as cb, BenchConfig};
    anyhow::ensure!(a.threads > 0, "--threads must be positive");
    tacl_learn::tch::set_num_threads(a.threads as i32);
    tacl_learn::tch::manual_seed(a.seed as i64);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()?;
    let map = Arc::new(map_a::generate(&MapAConfig::default(), 1)?.map);
    let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default())?;
    let energy = HardEnergy::new(
        map.clone(),
        layers.traversable.clone(),
        FeasibilityConfig::default(),
    )?;
    let mut cfg = BenchConfig {
        seed: a.seed,
        ..Default::default()
    };
    if let Some(p) = &a.config {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("{}: cannot read", p.display()))?;
        let c: tacl_curriculum::tacl::TaclConfig =
            toml::from_str(&text).with_context(|| format!("{}: invalid", p.display()))?;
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

#[derive(clap::Args, Debug)]
struct PpoArgs {
    /// Environments of the synthetic batch.
    #[arg(long, default_value_t = 4096)]
    envs: usize,
    /// Steps per environment (batch = envs x steps).
    #[arg(long, default_value_t = 24)]
    steps: usize,
    /// libtorch threads, for both sides.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Python with the full torch 2.13.0 wheel (`TACL_TORCH_FULL=1 make setup`).
    #[arg(long, default_value = ".venv/bin/python")]
    python: PathBuf,
    /// The PyTorch side.
    #[arg(long, default_value = "bench/ppo_torch.py")]
    script: PathBuf,
    /// Write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Timed updates per side after the warm-up; each side reports its
    /// median (single updates vary by 10 % from run to run).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
}

#[derive(serde::Serialize)]
struct PpoFigures {
    envs: usize,
    steps: usize,
    threads: usize,
    tacl_samples_per_s: f64,
    torch_samples_per_s: f64,
    ratio: f64,
    peak_gflops: f64,
    gflops: f64,
    tacl_update_s: f64,
    torch_update_s: f64,
    repeats: usize,
    /// `OMP_WAIT_POLICY` of both sides (the program sets PASSIVE unless told).
    omp_wait_policy: String,
}

fn run_ppo(a: &PpoArgs) -> Result<()> {
    anyhow::ensure!(
        a.envs > 0 && a.steps > 0 && a.threads > 0,
        "--envs, --steps and --threads must be positive"
    );
    eprintln!(
        "bench ppo: batch {} x {} on {} threads ...",
        a.steps, a.envs, a.threads
    );
    let r = tacl_learn::bench::ppo_update(
        tacl_train::policy::obs_layout(),
        a.envs,
        a.steps,
        a.threads,
        a.seed,
        a.repeats,
    )?;
    let peak = tacl_learn::bench::matmul_peak_gflops(2048, a.threads);
    let out = std::process::Command::new(&a.python)
        .arg(&a.script)
        .args([
            "--envs",
            &a.envs.to_string(),
            "--steps",
            &a.steps.to_string(),
        ])
        .args([
            "--threads",
            &a.threads.to_string(),
            "--seed",
            &a.seed.to_string(),
            "--repeats",
            &a.repeats.to_string(),
        ])
        .output()
        .with_context(|| format!("{}: cannot run", a.python.display()))?;
    if !out.status.success() {
        anyhow::bail!(
            "{} {} failed (a Python-importable torch needs `TACL_TORCH_FULL=1 make setup`):\n{}",
            a.python.display(),
            a.script.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let torch: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("PyTorch side printed no JSON")?;
    let torch_sps = torch["samples_per_s"]
        .as_f64()
        .context("PyTorch side: no samples_per_s")?;
    let f = PpoFigures {
        envs: a.envs,
        steps: a.steps,
        threads: a.threads,
        tacl_samples_per_s: r.samples_per_s,
        torch_samples_per_s: torch_sps,
        ratio: r.samples_per_s / torch_sps,
        peak_gflops: peak,
        gflops: r.gflops,
        tacl_update_s: r.seconds,
        torch_update_s: torch["seconds"].as_f64().unwrap_or(f64::NAN),
        repeats: a.repeats,
        omp_wait_policy: std::env::var("OMP_WAIT_POLICY").unwrap_or_default(),
    };
    let text = serde_json::to_string_pretty(&f)?;
    println!("{text}");
    if let Some(p) = &a.json {
        tacl_terrain::io::write_atomic(p, |w| std::io::Write::write_all(w, text.as_bytes()))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
struct SimArgs {
    /// Environments.
    #[arg(long, default_value_t = 64)]
    envs: usize,
    /// Threads.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Seconds of environment stepping to measure (the bare loop replays them).
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Environment configuration (TOML); defaults are the reference's.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Robot MJCF (same joint, foot and base names as the built-in Go2).
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Runs `tacl bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.what {
        BenchKind::Ppo(a) => run_ppo(a),
        BenchKind::Curriculum(a) => run_curriculum(a),
        BenchKind::Sim(a) => {
            anyhow::ensure!(
                a.seconds > 0.0 && a.seconds <= 3600.0,
                "--seconds {} is outside (0, 3600]",
                a.seconds
            );
            let cfg = match &a.config {
                Some(p) => EnvConfig::load(p)?,
                None => EnvConfig::default(),
            };
            let robot = match &a.robot {
                Some(p) => RobotSpec::from_file(p)?,
                None => RobotSpec::go2(),
            };
            let map = Arc::new(map_a::generate(&MapAConfig::default(), 1)?.map);
            let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default())?;
            let energy = HardEnergy::new(
                map.clone(),
                layers.traversable.clone(),
                FeasibilityConfig::default(),
            )?;
            let mut tasks = RandomFeasibleTasks::new(
                RandomFeasibleSampler::new(energy, SamplerConfig::default())?,
                a.seed,
            );
            eprintln!(
                "bench sim: {} envs on {} threads, {} s of stepping ...",
                a.envs, a.threads, a.seconds
            );
            let r = bench::run(
                cfg,
                &robot,
                map.clone(),
                &mut tasks,
                a.envs,
                a.threads,
                a.seconds,
                a.seed,
            )?;
            let text = serde_json::to_string_pretty(&r)?;
            println!("{text}");
            if let Some(p) = &a.json {
                tacl_terrain::io::write_atomic(p, |w| {
                    std::io::Write::write_all(w, text.as_bytes())
                })
                .with_context(|| format!("{}: cannot write", p.display()))?;
            }
            Ok(())
        }
    }
}
