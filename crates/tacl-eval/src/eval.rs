//! `tacl eval`: one protocol on one checkpoint of a run.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tacl_curriculum::evaluator::Evaluator;
use tacl_curriculum::records::UpdateRecord;
use tacl_descriptors::SegmentRef;
use tacl_sim::{SegmentEnd, SegmentOutcome};
use tacl_terrain::HeightMap;
use tacl_terrain::generate::hcl;
use tacl_train::Method;
use tacl_train::export::{LoadedRun, load_run};
use tacl_train::terrain::{Terrain, load_terrain};

use crate::error::{EvalError, Result};
use crate::protocol::{self, Protocol, ProtocolConfig, Trial};
use crate::rollout::{RolloutConfig, TrialOutcome, run_trials};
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
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            protocol: ProtocolConfig::default(),
            num_envs: 256,
            num_threads: 2,
            seed: 1,
            progress: true,
        }
    }
}

/// A rate in one group of trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupRate {
    /// The group's key (platform id, height bin, family, direction, ...).
    pub key: String,
    /// Platform or bin height, m, where the group has one.
    pub height_m: Option<f32>,
    /// Approach direction, degrees, where the group has one.
    pub direction_deg: Option<f32>,
    /// Difficulty level (hcl-levels), where the group has one.
    #[serde(default)]
    pub level: Option<usize>,
    /// Success in the group.
    pub success: Rate,
    /// Mean fraction of waypoints reached.
    pub mean_completion: f64,
}

/// Segments crossing a height range under this count as flat ground in
/// [`EvalReport::flat_segment_ends`] (the first bin of the report's tables), m.
pub const FLAT_CROSSING_M: f32 = 0.05;

/// How labelled segments ended (the environment's labels: reached in time, or
/// a failure by segment timeout, fall, or the episode's end).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SegmentEnds {
    /// Reached within the segment's time limit (label success).
    pub reached: u64,
    /// Not reached within l / v + eps.
    pub timeout: u64,
    /// The robot fell on the segment.
    pub fall: u64,
    /// The episode ended (its time limit) before the segment's did.
    pub episode_end: u64,
}

impl SegmentEnds {
    /// Counts `segments`, keeping those `keep` accepts.
    pub fn count<'a>(
        segments: impl IntoIterator<Item = &'a SegmentOutcome>,
        mut keep: impl FnMut(&SegmentOutcome) -> bool,
    ) -> Self {
        let mut c = Self::default();
        for s in segments.into_iter().filter(|s| keep(s)) {
            *match s.end {
                SegmentEnd::Reached => &mut c.reached,
                SegmentEnd::Timeout => &mut c.timeout,
                SegmentEnd::Fall => &mut c.fall,
                SegmentEnd::EpisodeEnd => &mut c.episode_end,
            } += 1;
        }
        c
    }

    /// Every counted segment.
    pub fn total(&self) -> u64 {
        self.reached + self.timeout + self.fall + self.episode_end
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
            let mut s = terrain.random_feasible(cfg)?;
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

fn group_rate(
    key: String,
    height_m: Option<f32>,
    direction_deg: Option<f32>,
    o: &[&TrialOutcome],
) -> GroupRate {
    GroupRate {
        key,
        height_m,
        direction_deg,
        level: None,
        success: Rate::of(o.iter().map(|x| x.success)),
        mean_completion: mean_completion(o.iter().copied()),
    }
}

/// Mean fraction of waypoints reached.
fn mean_completion<'a>(o: impl ExactSizeIterator<Item = &'a TrialOutcome>) -> f64 {
    let n = o.len().max(1) as f64;
    o.map(|x| x.goals_reached as f64 / x.num_goals.max(1) as f64)
        .sum::<f64>()
        / n
}

/// Groups outcomes by `key` (sorted by key order of first appearance).
fn grouped<'o, K: Ord + Clone>(
    trials: &[Trial],
    outcomes: &'o [TrialOutcome],
    key: impl Fn(&Trial) -> Option<K>,
) -> BTreeMap<K, (Trial, Vec<&'o TrialOutcome>)> {
    let mut g: BTreeMap<K, (Trial, Vec<&'o TrialOutcome>)> = BTreeMap::new();
    for (t, o) in trials.iter().zip(outcomes) {
        if let Some(k) = key(t) {
            g.entry(k)
                .or_insert_with(|| (t.clone(), Vec::new()))
                .1
                .push(o);
        }
    }
    g
}

/// Summarises outcomes per the protocol's groups.
pub fn summarise(
    protocol: Protocol,
    trials: &[Trial],
    outcomes: &[TrialOutcome],
    pc: &ProtocolConfig,
) -> (Vec<GroupRate>, Vec<GroupRate>) {
    let mm = |h: f32| (h * 1000.0).round() as i64;
    let (groups, by_height) = match protocol {
        Protocol::MapAClimb => {
            let g = grouped(trials, outcomes, |t| t.labels.platform)
                .into_iter()
                .map(|(k, (t, o))| group_rate(format!("platform {k}"), t.labels.height_m, None, &o))
                .collect();
            let bin = pc.height_bin_m;
            let h = grouped(trials, outcomes, |t| {
                t.labels.height_m.map(|h| (h / bin).floor() as i64)
            })
            .into_iter()
            .map(|(b, (_, o))| {
                let (lo, hi) = (b as f32 * bin, (b + 1) as f32 * bin);
                group_rate(
                    format!("{lo:.2}-{hi:.2} m"),
                    Some(0.5 * (lo + hi)),
                    None,
                    &o,
                )
            })
            .collect();
            (g, h)
        }
        Protocol::HclMax => {
            let g = grouped(trials, outcomes, |t| t.labels.family.clone())
                .into_iter()
                .map(|(k, (_, o))| group_rate(k, None, None, &o))
                .collect();
            (g, Vec::new())
        }
        Protocol::HclLevels => {
            let with_level = |l: usize, key: String, o: &[&TrialOutcome]| GroupRate {
                level: Some(l),
                ..group_rate(key, None, None, o)
            };
            let g = grouped(trials, outcomes, |t| {
                Some((t.labels.family.clone()?, t.labels.level?))
            })
            .into_iter()
            .map(|((f, l), (_, o))| with_level(l, format!("{f} level {l}"), &o))
            .collect();
            let by_level = grouped(trials, outcomes, |t| t.labels.level)
                .into_iter()
                .map(|(l, (_, o))| with_level(l, format!("level {l}"), &o))
                .collect();
            (g, by_level)
        }
        Protocol::Approach => {
            let g = grouped(trials, outcomes, |t| {
                Some((
                    mm(t.labels.height_m.unwrap_or(0.0)),
                    mm(t.labels.direction_deg.unwrap_or(0.0)),
                ))
            })
            .into_iter()
            .map(|((h, d), (_, o))| {
                group_rate(
                    format!(
                        "{:.2} m from {:.0} deg",
                        h as f32 / 1000.0,
                        d as f32 / 1000.0
                    ),
                    Some(h as f32 / 1000.0),
                    Some(d as f32 / 1000.0),
                    &o,
                )
            })
            .collect();
            let h = grouped(trials, outcomes, |t| t.labels.height_m.map(mm))
                .into_iter()
                .map(|(h, (_, o))| {
                    group_rate(
                        format!("{:.2} m", h as f32 / 1000.0),
                        Some(h as f32 / 1000.0),
                        None,
                        &o,
                    )
                })
                .collect();
            (g, h)
        }
        Protocol::RandomFeasible => (Vec::new(), Vec::new()),
    };
    (groups, by_height)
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
    let Some(e) = Evaluator::from_checkpoint(&run.config.curriculum, m.cvae(), &dir)? else {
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

/// Evaluates `protocol` on the checkpoint `iteration` (the newest if `None`)
/// of the run in `run_dir`.
pub fn evaluate(
    run_dir: &Path,
    iteration: Option<u64>,
    protocol: Protocol,
    opts: &EvalOptions,
) -> Result<EvalReport> {
    opts.protocol.validate()?;
    if opts.num_envs == 0 || opts.num_threads == 0 {
        return Err(EvalError::config(
            "num_envs",
            "need at least one environment and one thread",
        ));
    }
    let t0 = std::time::Instant::now();
    tacl_learn::tch::set_num_threads(opts.num_threads as i32);
    let run = load_run(run_dir, iteration)?;
    let state = tacl_train::checkpoint::Checkpoints::read_state(&run.checkpoint)?;
    let terrain = load_terrain(&run.config)?;
    let (map, trials) = build_trials(protocol, &run, &terrain, opts)?;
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
        b.set_message(format!("eval {protocol} @ {}", run.iteration));
        b
    });
    let rc = RolloutConfig {
        num_envs: opts.num_envs,
        num_threads: opts.num_threads,
        seed: opts.seed,
    };
    let env_cfg = run.config.effective_env();
    let (outcomes, segments) =
        run_trials(&run.ppo, &env_cfg, map.clone(), &trials, &rc, bar.as_ref())?;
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
    if protocol == Protocol::RandomFeasible && method.is_tacl() {
        evaluator_accuracy = evaluator_accuracy_of(&run, &terrain.map, &trials, &segments)?;
        sampler_energy = sampler_energy_at(run_dir, run.iteration);
    }
    let n = outcomes.len().max(1) as f64;
    Ok(EvalReport {
        protocol,
        run: run_dir.display().to_string(),
        iteration: run.iteration,
        env_steps: state.env_steps,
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
