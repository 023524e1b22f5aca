//! `tacl eval`: one protocol on one checkpoint of a run.

use std::path::Path;
use std::sync::Arc;

use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tacl_curriculum::evaluator::Evaluator;
use tacl_curriculum::records::UpdateRecord;
use tacl_descriptors::SegmentRef;
use tacl_sim::SegmentOutcome;
use tacl_terrain::HeightMap;
use tacl_terrain::generate::hcl;
use tacl_train::Method;
use tacl_train::export::{LoadedRun, load_run};
use tacl_train::terrain::{Terrain, load_terrain};

use crate::error::{EvalError, Result};
use crate::groups::mean_completion;
pub use crate::groups::{FLAT_CROSSING_M, GroupRate, SegmentEnds, summarise};
use crate::protocol::{self, Protocol, ProtocolConfig, Trial};
use crate::rollout::{RolloutConfig, TeacherPolicy, TrialPolicy, run_trials};
use crate::wilson::Rate;

/// Options of one evaluation.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// Protocol sizes.
    pub protocol: ProtocolConfig,
    /// Parallel environments.
    pub num_envs: usize,
    /// Threads.
    pub num_threads: usize,
    /// Seed of the trials and the environments.
    pub seed: u64,
    /// Show a progress bar.
    pub progress: bool,
    /// The action delay of the trials, policy steps (range [0, 7]); `None`:
    /// the one the checkpoint last trained with
    /// (`runner.action_delay_from_iteration`).
    pub action_delay_steps: Option<usize>,
    /// Act with the training policy instead of the deployed actor: actions
    /// sampled around the same mean with the learned std, as the rollout
    /// samples them (libtorch's generator seeded from `seed`), what
    /// collected the training data. Training runs only.
    pub stochastic: bool,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            protocol: ProtocolConfig::default(),
            num_envs: 256,
            num_threads: 2,
            seed: 1,
            progress: true,
            action_delay_steps: None,
            stochastic: false,
        }
    }
}

/// The result of one protocol on one checkpoint (what `--json` writes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// The protocol.
    pub protocol: Protocol,
    /// The run folder.
    pub run: String,
    /// Training iterations of the checkpoint.
    pub iteration: u64,
    /// Environment steps of the checkpoint.
    pub env_steps: u64,
    /// The action delay of the trials, policy steps (the checkpoint's own
    /// unless overridden). Reports written before it was recorded read 0,
    /// the delay they ran with.
    #[serde(default)]
    pub action_delay_steps: usize,
    /// Whether the trials ran the training policy (sampled actions,
    /// [`EvalOptions::stochastic`]) rather than the deployed actor.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stochastic: bool,
    /// The run's method.
    pub method: Method,
    /// Success over every trial.
    pub success: Rate,
    /// Mean fraction of waypoints reached over every trial.
    pub mean_completion: f64,
    /// Fraction of trials that ended in a fall.
    pub fall_rate: f64,
    /// Per group: platform (map-a-climb), family (hcl-max), family and level
    /// (hcl-levels), height and direction (approach).
    pub groups: Vec<GroupRate>,
    /// Per height bin (map-a-climb), height (approach) or level over every
    /// family (hcl-levels).
    pub by_height: Vec<GroupRate>,
    /// Mean over the groups' rates (hcl-max: the paper's mean over families).
    pub mean_group_success: f64,
    /// random-feasible: the checkpoint's evaluator on this protocol's
    /// segment labels (failure predicted when d > 0.5).
    pub evaluator_accuracy: Option<f64>,
    /// random-feasible: mean final energy of the sampler at the run's last
    /// curriculum update before the checkpoint.
    pub sampler_energy: Option<f64>,
    /// Labelled segments the accuracy is computed on.
    pub labelled_segments: usize,
    /// How the labelled segments ended.
    #[serde(default)]
    pub segment_ends: SegmentEnds,
    /// The same, for the segments that cross less than [`FLAT_CROSSING_M`].
    #[serde(default)]
    pub flat_segment_ends: SegmentEnds,
    /// Wall time of the evaluation, s.
    pub wall_s: f64,
}

/// The map and trials of `protocol` for a run.
pub fn build_trials(
    protocol: Protocol,
    run: &LoadedRun,
    terrain: &Terrain,
    opts: &EvalOptions,
) -> Result<(Arc<HeightMap>, Vec<Trial>)> {
    let cfg = &run.config;
    let pc = &opts.protocol;
    let mismatch = |reason: String| EvalError::MapMismatch {
        protocol: protocol.name().into(),
        reason,
    };
    let describe_map = || match &cfg.map.dir {
        Some(d) => format!("the map folder {}", d.display()),
        None => format!("the `{}` preset", cfg.map.preset),
    };
    Ok(match protocol {
        Protocol::MapAClimb => {
            let obstacles = terrain.obstacles.as_ref().ok_or_else(|| {
                mismatch(format!(
                    "needs a run on map-a (its platforms); this run trains on {}",
                    describe_map()
                ))
            })?;
            let t = protocol::map_a_climb(
                &terrain.map,
                &terrain.layers.traversable,
                obstacles,
                pc,
                opts.seed,
            );
            (terrain.map.clone(), t)
        }
        Protocol::HclMax | Protocol::HclLevels => {
            if terrain.hcl.is_none() {
                return Err(mismatch(format!(
                    "needs a run on map-hcl; this run trains on {}",
                    describe_map()
                )));
            }
            let seed = cfg.map.seed + pc.hcl_test_seed_offset;
            // Evaluation roughness is the reference's fixed 0.02 m.
            let hc = hcl::HclConfig {
                roughness_m: [0.02, 0.02],
                ..cfg.map.map_hcl.clone()
            };
            let h = hcl::generate(&hc, &cfg.map.traversability, seed)?;
            let t = if protocol == Protocol::HclMax {
                protocol::hcl_max(&h.trajectories, pc)
            } else {
                protocol::hcl_levels(&h.trajectories, pc)
            };
            (Arc::new(h.map), t)
        }
        Protocol::Approach => {
            let m = protocol::approach_map(pc, terrain.map.cell_m())?;
            let t = protocol::approach(&m, pc);
            (Arc::new(m.map), t)
        }
        Protocol::RandomFeasible => {
            let mut cfg = cfg.clone();
            if let Some(n) = pc.random_waypoints {
                cfg.tasks.sampler.num_waypoints = n;
            }
            let mut s = terrain.random_feasible(&cfg)?;
            let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
            let mut t = Vec::with_capacity(pc.random_trials);
            for _ in 0..pc.random_trials {
                t.push(Trial {
                    waypoints_m: s.sample(&mut rng)?.waypoints_m,
                    labels: Default::default(),
                });
            }
            (terrain.map.clone(), t)
        }
    })
}

/// The mean final sampler energy of the run's last adopted curriculum update
/// at or before `iteration` (`curriculum/update_*.json`).
pub fn sampler_energy_at(run_dir: &Path, iteration: u64) -> Option<f64> {
    UpdateRecord::read_all(run_dir)
        .into_iter()
        // An update that kept its old set ran no sampler.
        .filter(|u| u.log.adopted && u.log.iteration <= iteration)
        .filter_map(|u| Some((u.log.iteration, u.refit()?.sampler.final_energy)))
        .max_by_key(|u| u.0)
        .map(|u| u.1)
}

/// The accuracy of the run's evaluator at the checkpoint (failure predicted
/// above 0.5, prior-corrected as its sampler read it) on the labelled
/// segments of `trials`; `None` before the run fitted one.
fn evaluator_accuracy_of(
    run: &LoadedRun,
    map: &HeightMap,
    trials: &[Trial],
    segments: &[SegmentOutcome],
) -> Result<Option<f64>> {
    let m = run.config.tasks.source;
    let dir = run.checkpoint.join("tasks");
    let Some(e) = Evaluator::from_checkpoint(
        &run.config.curriculum.descriptors,
        &run.config.curriculum.model,
        m.cvae(),
        &dir,
    )?
    else {
        return Ok(None);
    };
    if segments.is_empty() {
        return Ok(None);
    }
    let refs: Vec<SegmentRef> = segments
        .iter()
        .map(|s| {
            SegmentRef::along(
                &trials[s.trajectory_id as usize].waypoints_m,
                s.segment as usize,
            )
        })
        .collect();
    let d = e.predict(map, &refs);
    let right = d
        .iter()
        .zip(segments)
        .filter(|(d, s)| (**d > 0.5) != s.success)
        .count();
    Ok(Some(right as f64 / segments.len() as f64))
}

/// Checks the options that do not depend on a run.
pub fn check_options(opts: &EvalOptions) -> Result<()> {
    opts.protocol.validate()?;
    if opts.num_envs == 0 {
        return Err(EvalError::config(
            "num_envs",
            "need at least one environment",
        ));
    }
    if let Some(d) = opts.action_delay_steps
        && d > 7
    {
        return Err(EvalError::config(
            "--action-delay",
            format!("{d} steps is outside [0, 7]"),
        ));
    }
    if !(1..=tacl_sim::MAX_THREADS).contains(&opts.num_threads) {
        return Err(EvalError::config(
            "--threads",
            format!(
                "{} is outside [1, {}]",
                opts.num_threads,
                tacl_sim::MAX_THREADS
            ),
        ));
    }
    Ok(())
}

/// Evaluates `protocol` on the checkpoint `iteration` (the newest if `None`)
/// of the run in `run_dir`, with its deployed actor.
pub fn evaluate(
    run_dir: &Path,
    iteration: Option<u64>,
    protocol: Protocol,
    opts: &EvalOptions,
) -> Result<EvalReport> {
    check_options(opts)?;
    tacl_learn::tch::set_num_threads(opts.num_threads as i32);
    let run = load_run(run_dir, iteration)?;
    let state = tacl_train::core::checkpoint::Checkpoints::read_state(&run.checkpoint)?;
    let subject = Subject {
        run: run_dir.display().to_string(),
        iteration: run.iteration,
        env_steps: state.env_steps,
        curriculum_of: Some(run_dir),
        trained_action_delay: run.config.trained_action_delay(run.iteration),
    };
    match opts.stochastic {
        true => {
            let mut p = crate::rollout::TrainingPolicy::new(&run.ppo, opts.seed);
            evaluate_policy(&run, &mut p, &subject, protocol, opts)
        }
        false => evaluate_policy(&run, &mut TeacherPolicy(&run.ppo), &subject, protocol, opts),
    }
}

/// What an evaluation is of, for its report.
pub struct Subject<'a> {
    /// The run folder named in the report.
    pub run: String,
    /// Its training iterations.
    pub iteration: u64,
    /// Its environment steps.
    pub env_steps: u64,
    /// The curriculum run whose evaluator and sampler the random-feasible
    /// figures read (the evaluated run itself; `None` for a student).
    pub curriculum_of: Option<&'a Path>,
    /// The action delay it last trained with, policy steps: the trials'
    /// unless the options override it.
    pub trained_action_delay: usize,
}

/// Evaluates `protocol` with `policy` on the map and trials of `run` (its
/// configuration: map, robot, environment).
pub fn evaluate_policy(
    run: &LoadedRun,
    policy: &mut dyn TrialPolicy,
    subject: &Subject,
    protocol: Protocol,
    opts: &EvalOptions,
) -> Result<EvalReport> {
    check_options(opts)?;
    let t0 = std::time::Instant::now();
    let terrain = load_terrain(&run.config)?;
    let (map, trials) = build_trials(protocol, run, &terrain, opts)?;
    if trials.is_empty() {
        return Err(EvalError::MapMismatch {
            protocol: protocol.name().into(),
            reason: "the map gives no trials (no platform with open ground around it)".into(),
        });
    }
    let bar = opts.progress.then(|| {
        let b = ProgressBar::new(trials.len() as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{msg} [{bar:30}] {pos}/{len} trials  {per_sec}  ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b.set_message(format!("eval {protocol} @ {}", subject.iteration));
        b
    });
    let rc = RolloutConfig {
        num_envs: opts.num_envs,
        num_threads: opts.num_threads,
        seed: opts.seed,
        robot: run.config.robot_spec()?,
    };
    let mut env_cfg = opts.protocol.trial_env(run.config.effective_env());
    let action_delay_steps = opts
        .action_delay_steps
        .unwrap_or(subject.trained_action_delay);
    env_cfg.control.action_delay_steps = action_delay_steps;
    let (outcomes, segments) =
        run_trials(policy, &env_cfg, map.clone(), &trials, &rc, bar.as_ref())?;
    let segment_ends = SegmentEnds::count(&segments, |_| true);
    let flat_segment_ends = SegmentEnds::count(&segments, |s| {
        let w = &trials[s.trajectory_id as usize].waypoints_m;
        let i = s.segment as usize;
        map.range_along_m(w[i], w[i + 1]) < FLAT_CROSSING_M
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let (groups, by_height) = summarise(protocol, &trials, &outcomes, &opts.protocol);
    let mean_group_success = if groups.is_empty() {
        Rate::of(outcomes.iter().map(|o| o.success)).rate
    } else {
        groups.iter().map(|g| g.success.rate).sum::<f64>() / groups.len() as f64
    };
    let mut evaluator_accuracy = None;
    let mut sampler_energy = None;
    let method = run.config.tasks.source;
    if let Some(dir) = subject.curriculum_of
        && protocol == Protocol::RandomFeasible
        && method.is_tacl()
    {
        evaluator_accuracy = evaluator_accuracy_of(run, &terrain.map, &trials, &segments)?;
        sampler_energy = sampler_energy_at(dir, run.iteration);
    }
    let n = outcomes.len().max(1) as f64;
    Ok(EvalReport {
        protocol,
        run: subject.run.clone(),
        iteration: subject.iteration,
        env_steps: subject.env_steps,
        action_delay_steps,
        stochastic: opts.stochastic,
        method,
        success: Rate::of(outcomes.iter().map(|o| o.success)),
        mean_completion: mean_completion(outcomes.iter()),
        fall_rate: outcomes.iter().filter(|o| o.fell).count() as f64 / n,
        groups,
        by_height,
        mean_group_success,
        evaluator_accuracy,
        sampler_energy,
        labelled_segments: segments.len(),
        segment_ends,
        flat_segment_ends,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// Writes `value` as pretty JSON, atomically (an evaluation, a summary).
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| EvalError::io(d, e))?;
    }
    let body = serde_json::to_string_pretty(value).map_err(|e| EvalError::io(path, e))?;
    tacl_terrain::io::write_bytes_atomic(path, body.as_bytes())?;
    Ok(())
}
