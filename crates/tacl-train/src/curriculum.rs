//! The curriculum methods as task sources: TACL and its no-CVAE ablation
//! (tacl-curriculum's loop) and HCL-E (the Extreme Parkour level rule on
//! map-hcl's predefined trajectories).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_curriculum::CurriculumError;
use tacl_curriculum::hcl::HclRule;
use tacl_curriculum::tacl::{RankLabels, Tacl, TaskSet, UpdateLog, UpdateRecord};
use tacl_dist::Comm;
use tacl_sim::{EpisodeInfo, SegmentOutcome, SimError, TaskSource};
use tacl_tasks::Trajectory;
use tacl_terrain::generate::hcl::HclTrajectory;

use crate::error::{Result, TrainError};
use crate::method::Method;
use crate::tasks::{TrainingTasks, task_error};

/// TACL (or TACL without the CVAE) driving the environments.
pub struct TaclTasks {
    tacl: Tacl,
    method: Method,
    run_dir: PathBuf,
    /// Whether `curriculum/update_0000.json` (the start set) is written.
    start_saved: bool,
    comm: Arc<dyn Comm>,
    /// Labels rank 0 received from the other ranks so far.
    labels_other_ranks: u64,
}

impl TaclTasks {
    /// Wraps `tacl` for `method`; update records go under
    /// `run_dir/curriculum/`.
    pub fn new(tacl: Tacl, method: Method, run_dir: &Path) -> Self {
        Self {
            tacl,
            method,
            run_dir: run_dir.to_path_buf(),
            start_saved: false,
            comm: Arc::new(tacl_dist::Single),
            labels_other_ranks: 0,
        }
    }
}

impl TaclTasks {
    /// Rank 0's part of the end of an iteration: the start record, then an
    /// update when one is due.
    fn update(&mut self, iteration: u64) -> Result<Option<UpdateLog>> {
        if !self.start_saved
            && self.tacl.updates() == 0
            && !UpdateRecord::path(&self.run_dir, 0).exists()
        {
            // The start set, so that the figures show where the curriculum
            // began; no evaluator scores it yet.
            UpdateRecord::start(self.tacl.tasks())
                .write(&self.run_dir)
                .map_err(record_error)?;
        }
        self.start_saved = true;
        let Some(record) = self.tacl.maybe_update(iteration).map_err(record_error)? else {
            return Ok(None);
        };
        // The sampled task set of every update, for the figures.
        record.write(&self.run_dir).map_err(record_error)?;
        Ok(Some(record.log))
    }

    /// The other ranks' new labels, added on rank 0 in rank order.
    fn collect_labels(&mut self, comm: &dyn Comm) -> Result<()> {
        let mine = self.tacl.take_rank_labels();
        let bytes = if comm.is_root() {
            Vec::new()
        } else {
            serde_json::to_vec(&mine).map_err(sync_error)?
        };
        for b in comm.gather(0, &bytes).iter().skip(1) {
            let r: RankLabels = serde_json::from_slice(b).map_err(sync_error)?;
            self.labels_other_ranks += r.labels.len() as u64;
            self.tacl.add_rank_labels(r);
        }
        Ok(())
    }
}

/// A message between ranks that does not (de)serialise: a bug, named.
fn sync_error(e: serde_json::Error) -> TrainError {
    TrainError::config("curriculum", format!("ranks disagree on a message: {e}"))
}

/// A checkpoint error from the curriculum's own.
fn checkpoint_error(e: CurriculumError) -> TrainError {
    match e {
        CurriculumError::Checkpoint { path, reason } => TrainError::Checkpoint { path, reason },
        CurriculumError::Weights { path, reason } => TrainError::Checkpoint {
            path: path.into(),
            reason,
        },
        e => record_error(e),
    }
}

/// A curriculum error as the runner reports it: files by their path, the
/// rest as the curriculum's configuration.
fn record_error(e: CurriculumError) -> TrainError {
    match e {
        CurriculumError::File { path, reason } => TrainError::Io { path, reason },
        CurriculumError::Terrain(e) => TrainError::Terrain(e),
        e => TrainError::config("curriculum", e),
    }
}

impl TaskSource for TaclTasks {
    fn next_task(&mut self, env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        let t = self.tacl.next_task(env).map_err(|e| task_error(env, e))?;
        task.copy_from(&t);
        Ok(())
    }
}

impl TrainingTasks for TaclTasks {
    fn method(&self) -> Method {
        self.method
    }

    fn reseed(&mut self, seed: u64) {
        self.tacl.reseed(seed);
    }

    fn observe(&mut self, segments: &[SegmentOutcome], episodes: &[EpisodeInfo]) {
        for s in segments {
            self.tacl
                .record_segment(s.trajectory_id, s.segment as usize, s.success);
        }
        for e in episodes {
            // f64 then f32 rounds as f32 division would (53 >= 2 x 24 + 2 bits).
            self.tacl
                .record_episode(e.trajectory_id, e.waypoint_completion() as f32);
        }
    }

    fn end_iteration(&mut self, iteration: u64) -> Result<Option<UpdateLog>> {
        let comm = self.comm.clone();
        if comm.size() > 1 {
            self.collect_labels(&*comm)?;
        }
        let log = if comm.is_root() {
            self.update(iteration)?
        } else {
            None
        };
        if comm.size() > 1 {
            // Every rank draws from rank 0's set once it changes.
            let mut msg = match &log {
                Some(_) => serde_json::to_vec(&self.tacl.task_set()).map_err(sync_error)?,
                None => Vec::new(),
            };
            comm.broadcast(0, &mut msg);
            if !comm.is_root() && !msg.is_empty() {
                let t: TaskSet = serde_json::from_slice(&msg).map_err(sync_error)?;
                self.tacl.adopt_task_set(t);
            }
        }
        Ok(log)
    }

    fn scalars(&self) -> Vec<(&'static str, f64)> {
        let (s, f) = self.tacl.label_counts();
        let mut v = vec![
            ("labels_success", s as f64),
            ("labels_failure", f as f64),
            ("curriculum_completion", self.tacl.completion()),
        ];
        if self.comm.size() > 1 {
            v.push(("labels_other_ranks", self.labels_other_ranks as f64));
        }
        v
    }

    fn set_comm(&mut self, comm: Arc<dyn Comm>) {
        self.tacl.keep_rank_labels(comm.size() > 1);
        self.comm = comm;
    }

    fn save(&self, dir: &Path) -> Result<()> {
        self.tacl.save(dir).map_err(checkpoint_error)
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        self.tacl.load(dir).map_err(checkpoint_error)
    }

    fn draws(&self) -> Result<serde_json::Value> {
        crate::tasks::to_draws(&self.tacl.draws())
    }

    fn set_draws(&mut self, draws: serde_json::Value) -> Result<()> {
        self.tacl.set_draws(crate::tasks::from_draws(draws)?);
        Ok(())
    }
}

/// HCL-E: every environment keeps a column (obstacle family and instance) for
/// life and a level that the distance rule moves; it runs that sub-terrain's
/// predefined trajectory.
pub struct HclTasks {
    /// Trajectories by (level, column).
    grid: Vec<Vec<Option<Trajectory>>>,
    levels: Vec<u32>,
    columns: usize,
    rule: HclRule,
    rng: ChaCha8Rng,
    max_init_level: u32,
    started: bool,
    comm: Arc<dyn Comm>,
    /// Global index of this rank's first environment (its columns follow).
    offset: usize,
    /// Every rank's levels, on rank 0 before a checkpoint.
    all_levels: Option<Vec<u32>>,
    /// The mean level over every rank's environments.
    mean_level_all: f64,
}

impl HclTasks {
    /// HCL-E over map-hcl's lanes for `num_envs` environments; initial
    /// levels uniform in 0..=5 (reference `max_init_terrain_level`).
    pub fn new(
        lanes: &[HclTrajectory],
        num_envs: usize,
        episode_length_s: f32,
        seed: u64,
    ) -> Result<Self> {
        let levels_n = lanes.iter().map(|t| t.level as u32 + 1).max().unwrap_or(0);
        let columns = lanes.iter().map(|t| t.column + 1).max().unwrap_or(0);
        if levels_n == 0 || columns == 0 {
            return Err(TrainError::config(
                "tasks.source",
                "`hcl` needs map-hcl trajectories (with levels and columns)",
            ));
        }
        let mut grid = vec![vec![None; columns]; levels_n as usize];
        for t in lanes {
            grid[t.level][t.column] = Some(Trajectory::from(t));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let max_init_level = 5.min(levels_n - 1);
        let levels = (0..num_envs)
            .map(|_| rng.random_range(0..=max_init_level))
            .collect();
        Ok(Self {
            grid,
            levels,
            columns,
            rule: HclRule {
                levels: levels_n,
                episode_length_s,
                ..Default::default()
            },
            rng,
            max_init_level,
            started: false,
            comm: Arc::new(tacl_dist::Single),
            offset: 0,
            all_levels: None,
            mean_level_all: 0.0,
        })
    }

    /// Mean level of the environments.
    pub fn mean_level(&self) -> f64 {
        self.levels.iter().map(|&l| l as f64).sum::<f64>() / self.levels.len().max(1) as f64
    }
}

impl TaskSource for HclTasks {
    fn next_task(&mut self, env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        let col = (self.offset + env) % self.columns;
        let level = self.levels[env] as usize;
        let t = self.grid[level][col]
            .as_ref()
            .or_else(|| self.grid[level].iter().flatten().next())
            .ok_or_else(|| SimError::Task {
                id: 0,
                env,
                reason: format!("no trajectory at level {level}"),
            })?;
        task.copy_from(t);
        // The id carries the environment's level for the episode end.
        task.id = t.id;
        task.level = Some(level as u32);
        Ok(())
    }
}

impl TrainingTasks for HclTasks {
    fn method(&self) -> Method {
        Method::Hcl
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        if !self.started {
            for l in self.levels.iter_mut() {
                *l = self.rng.random_range(0..=self.max_init_level);
            }
        }
        self.started = true;
    }

    fn observe(&mut self, _segments: &[SegmentOutcome], episodes: &[EpisodeInfo]) {
        // The reference skips the rule on the initial reset; episodes that end
        // are real episodes here.
        for e in episodes {
            let l = self.levels[e.env];
            self.levels[e.env] =
                self.rule
                    .next_level(l, e.distance_m, e.command_mps, &mut self.rng);
        }
    }

    fn end_iteration(&mut self, _iteration: u64) -> Result<Option<UpdateLog>> {
        self.mean_level_all = self.comm.mean_scalar(self.mean_level());
        Ok(None)
    }

    fn scalars(&self) -> Vec<(&'static str, f64)> {
        vec![("terrain_level", self.mean_level_all)]
    }

    fn set_comm(&mut self, comm: Arc<dyn Comm>) {
        self.offset = comm.rank() * self.levels.len();
        self.comm = comm;
    }

    fn before_checkpoint(&mut self) -> Result<()> {
        if self.comm.size() == 1 {
            return Ok(());
        }
        let bytes = serde_json::to_vec(&self.levels).map_err(sync_error)?;
        let all = self.comm.gather(0, &bytes);
        self.all_levels = if self.comm.is_root() {
            let mut v = Vec::with_capacity(self.levels.len() * all.len());
            for b in &all {
                v.extend(serde_json::from_slice::<Vec<u32>>(b).map_err(sync_error)?);
            }
            Some(v)
        } else {
            None
        };
        Ok(())
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let p = dir.join("hcl_levels.json");
        let levels = self.all_levels.as_ref().unwrap_or(&self.levels);
        std::fs::write(&p, serde_json::to_string(levels).unwrap_or_default())
            .map_err(|e| TrainError::io(&p, e))
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        let p = dir.join("hcl_levels.json");
        let text = std::fs::read_to_string(&p).map_err(|e| TrainError::Checkpoint {
            path: p.clone(),
            reason: e.to_string(),
        })?;
        let levels: Vec<u32> = serde_json::from_str(&text).map_err(|e| TrainError::Checkpoint {
            path: p.clone(),
            reason: format!("corrupt: {e}"),
        })?;
        // Every rank's levels, in rank order: this rank's slice.
        let (n, total) = (self.levels.len(), self.levels.len() * self.comm.size());
        if levels.len() != total {
            return Err(TrainError::Checkpoint {
                path: p,
                reason: format!(
                    "{} levels for {total} environments ({} ranks of {n})",
                    levels.len(),
                    self.comm.size()
                ),
            });
        }
        self.levels = levels[self.offset..self.offset + n].to_vec();
        self.started = true;
        Ok(())
    }

    fn draws(&self) -> Result<serde_json::Value> {
        crate::tasks::rng_draws(&self.rng)
    }

    fn set_draws(&mut self, draws: serde_json::Value) -> Result<()> {
        crate::tasks::set_rng_draws(&mut self.rng, draws)
    }
}
