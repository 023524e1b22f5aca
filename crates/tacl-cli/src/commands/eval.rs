//! `tacl eval`: one evaluation protocol on one checkpoint of a run.

use std::path::PathBuf;

use anyhow::Result;
use tacl_eval::{EvalOptions, Protocol, ProtocolConfig};

/// Arguments of `tacl eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Run folder: a training run (its policy), or a distillation of
    /// `tacl distill` (its depth student, on the teacher's map).
    #[arg(long)]
    pub run: PathBuf,
    /// Checkpoint (iterations done); default the newest.
    #[arg(long)]
    pub checkpoint: Option<u64>,
    /// map-a-climb, hcl-max, hcl-levels, approach or random-feasible.
    #[arg(long)]
    pub protocol: String,
    /// Write the result here as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Protocol sizes (a TOML file of `ProtocolConfig` fields); defaults are the paper's counts.
    #[arg(long)]
    pub protocol_config: Option<PathBuf>,
    /// Parallel environments.
    #[arg(long, default_value_t = 256)]
    pub envs: usize,
    /// Threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Seed of the trials and environments.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also render the first `--videos` trials as MP4s into this folder
    /// (`trial-<k>.mp4`, 480 x 360; see `tacl render`).
    #[arg(long)]
    pub video: Option<PathBuf>,
    /// For a distillation: also evaluate its teacher (the run's copy) with
    /// the same protocol, trials and seed, and print the two side by side
    /// (`--json` then writes `{"student": ..., "teacher": ...}`).
    #[arg(long)]
    pub with_teacher: bool,
    /// For a distillation: the yaw errors its actor reads, `predicted` (the
    /// encoder's) or `commanded` (the true ones); default the run's
    /// `learn.yaw_source`.
    #[arg(long)]
    pub student_yaw: Option<String>,
    /// How many trials `--video` renders. Range [1, 100].
    #[arg(long, default_value_t = 3, requires = "video")]
    pub videos: usize,
    /// Action delay of the trials, policy steps, [0, 7]; default the one the
    /// checkpoint last trained with (`runner.action_delay_from_iteration`;
    /// for a student, its distillation's). The JSON records it.
    #[arg(long)]
    pub action_delay: Option<usize>,
    /// Act with the training policy (actions sampled around the mean with
    /// the learned std, as the rollout samples them) instead of the deployed
    /// deterministic actor: how far the two differ. Training runs only.
    #[arg(long)]
    pub stochastic: bool,
}

/// The protocol sizes of `--protocol-config` (the paper's counts without one).
pub fn load_protocol_config(path: Option<&std::path::Path>) -> Result<ProtocolConfig> {
    let Some(p) = path else {
        return Ok(ProtocolConfig::default());
    };
    let text = std::fs::read_to_string(p).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    let pc = toml::from_str::<ProtocolConfig>(&text).map_err(|e| {
        let at = tacl_train::config::toml_location(&text, &e);
        anyhow::anyhow!("{}: {at}: {}", p.display(), e.message())
    })?;
    pc.validate()
        .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    Ok(pc)
}

/// Runs `tacl eval`.
pub fn run(a: &EvalArgs) -> Result<()> {
    let protocol = Protocol::parse(&a.protocol)?;
    anyhow::ensure!(
        (1..=100).contains(&a.videos),
        "--videos {} is outside [1, 100]",
        a.videos
    );
    let pc = load_protocol_config(a.protocol_config.as_deref())?;
    crate::kernels::ensure_for_run(&a.run)?;
    let opts = EvalOptions {
        protocol: pc.clone(),
        num_envs: a.envs,
        num_threads: a.threads,
        seed: a.seed,
        progress: true,
        action_delay_steps: a.action_delay,
        stochastic: a.stochastic,
    };
    let student = tacl_train::core::folder::RunKind::is_distillation(&a.run);
    anyhow::ensure!(
        !(student && a.stochastic),
        "--stochastic needs a training run; {} is a distillation, whose student acts \
         deterministically",
        a.run.display()
    );
    anyhow::ensure!(
        student || !a.with_teacher,
        "--with-teacher needs a distillation (tacl distill); {} is a training run",
        a.run.display()
    );
    let yaw = a
        .student_yaw
        .as_deref()
        .map(tacl_student::config::YawSource::parse)
        .transpose()?;
    anyhow::ensure!(
        student || yaw.is_none(),
        "--student-yaw needs a distillation (tacl distill); {} is a training run",
        a.run.display()
    );
    let r = if student {
        tacl_student::eval::evaluate(&a.run, a.checkpoint, protocol, &opts, yaw)?
    } else {
        tacl_eval::evaluate(&a.run, a.checkpoint, protocol, &opts)?
    };
    if a.with_teacher {
        let dir = a.run.join(tacl_train::core::folder::RunLayout::TEACHER);
        let t = tacl_eval::evaluate(&dir, None, protocol, &opts)?;
        print_report(protocol, &a.run, &r);
        print_report(protocol, &dir, &t);
        let pct = |x: f64| 100.0 * x;
        println!(
            "student against teacher: success {:.1} % against {:.1} % ({:+.1} points), \
             intervals {}",
            pct(r.success.rate),
            pct(t.success.rate),
            pct(r.success.rate - t.success.rate),
            if r.success.separated_from(&t.success) {
                "disjoint"
            } else {
                "overlapping"
            }
        );
        if let Some(p) = &a.json {
            tacl_eval::write_json(p, &serde_json::json!({ "student": r, "teacher": t }))?;
        }
        return Ok(());
    }
    print_report(protocol, &a.run, &r);
    if let Some(p) = &a.json {
        tacl_eval::write_json(p, &r)?;
    }
    if let Some(dir) = &a.video {
        // Each video replays its trial alone, on one environment: its outcome
        // is printed, and can differ from the trial's within the evaluation
        // (another environment's randomisation).
        for k in 0..a.videos.min(r.success.trials as usize) {
            let args = tacl_render::trial::TrialVideo {
                run: a.run.clone(),
                checkpoint: Some(r.iteration),
                protocol,
                trial: k,
                trajectory: None,
                protocol_config: pc.clone(),
                seed: a.seed,
                action_delay_steps: Some(r.action_delay_steps),
                out: dir.join(format!("trial-{k}.mp4")),
                width: 480,
                height: 360,
                fps: 25.0,
                still: None,
            };
            let v = tacl_render::trial::render_trial(&args)?;
            println!(
                "  video {}: {} of {} goals{}",
                args.out.display(),
                v.goals.0,
                v.goals.1,
                if v.fell { ", fell" } else { "" }
            );
        }
    }
    Ok(())
}

/// Prints one report: the headline line, the groups, how segments ended.
fn print_report(protocol: Protocol, run: &std::path::Path, r: &tacl_eval::EvalReport) {
    let pct = |x: f64| 100.0 * x;
    println!(
        "{} on {} (iteration {}, {} env steps, action delay {} steps{}): success {:.1} % \
         [{:.1}, {:.1}] over {} trials, waypoint completion {:.1} %, falls {:.1} %, {:.0} s",
        protocol,
        run.display(),
        r.iteration,
        r.env_steps,
        r.action_delay_steps,
        if r.stochastic {
            ", training policy"
        } else {
            ""
        },
        pct(r.success.rate),
        pct(r.success.ci_low),
        pct(r.success.ci_high),
        r.success.trials,
        pct(r.mean_completion),
        pct(r.fall_rate),
        r.wall_s
    );
    for g in r.by_height.iter().chain(&r.groups) {
        println!(
            "  {:<24} {:5.1} % [{:5.1}, {:5.1}]  n={}",
            g.key,
            pct(g.success.rate),
            pct(g.success.ci_low),
            pct(g.success.ci_high),
            g.success.trials
        );
    }
    for (what, e) in [
        ("labelled segments", &r.segment_ends),
        ("on flat ground", &r.flat_segment_ends),
    ] {
        let f = |k: u64| 100.0 * k as f64 / e.total().max(1) as f64;
        println!(
            "  {what:<17} {:>6}: reached {:.1} %, timeout {:.1} %, fall {:.1} %, episode end {:.1} %",
            e.total(),
            f(e.reached),
            f(e.timeout),
            f(e.fall),
            f(e.episode_end)
        );
    }
    if let Some(acc) = r.evaluator_accuracy {
        println!(
            "  evaluator accuracy {:.3} on {} labelled segments",
            acc, r.labelled_segments
        );
    }
    if let Some(e) = r.sampler_energy {
        println!("  sampler energy (last update) {e:.4}");
    }
}
