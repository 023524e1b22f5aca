//! The curriculum methods as task sources: TACL and its no-CVAE ablation
//! (tacl-curriculum's loop) and HCL-E (the Extreme Parkour level rule on
//! map-hcl's predefined trajectories).

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_curriculum::hcl::HclRule;
use tacl_curriculum::tacl::{Tacl, TaclState};
use tacl_sim::{EpisodeInfo, SegmentOutcome, SimError, Task, TaskSource};
use tacl_tasks::Trajectory;

use crate::error::{Result, TrainError};
use crate::tasks::{TrainingTasks, fill_task};

/// TACL (or TACL without the CVAE) driving the environments.
pub struct TaclTasks {
    tacl: Tacl,
    name: &'static str,
    run_dir: PathBuf,
    /// Whether `curriculum/update_0000.json` (the start set) is written.
    start_saved: bool,
}

impl TaclTasks {
    /// Wraps `tacl`; update logs and task sets go under `run_dir/curriculum/`.
    pub fn new(tacl: Tacl, cvae: bool, run_dir: &Path) -> Self {
        Self {
            tacl,
            name: if cvae { "tacl" } else { "tacl-nocvae" },
            run_dir: run_dir.to_path_buf(),
            start_saved: false,
        }
    }
}

impl TaskSource for TaclTasks {
    fn next_task(&mut self, env: usize, task: &mut Task) -> tacl_sim::Result<()> {
        let t = self.tacl.next_task(env).map_err(|e| SimError::Task {
            id: 0,
            env,
            reason: e.to_string(),
        })?;
        fill_task(task, &t);
        Ok(())
    }
}

impl TrainingTasks for TaclTasks {
    fn name(&self) -> &'static str {
        self.name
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
            self.tacl.record_episode(
                e.trajectory_id,
                e.goals_reached as f32 / e.num_goals.max(1) as f32,
            );
        }
    }

    fn end_iteration(&mut self, iteration: u64) -> Result<Option<serde_json::Value>> {
        let dir = self.run_dir.join("curriculum");
        let start = dir.join("update_0000.json");
        if !self.start_saved && self.tacl.updates() == 0 && !start.exists() {
            // The start set, so that the figures show where the curriculum
            // began; no evaluator scores it yet.
            std::fs::create_dir_all(&dir).map_err(|e| TrainError::io(&dir, e))?;
            let body = serde_json::json!({
                "log": {"update": 0, "iteration": 0, "trigger": "start", "adopted": true},
                "trajectories": self.tacl.tasks(),
                "difficulties": [],
            });
            crate::runner::write_atomic(&start, &body.to_string())?;
        }
        self.start_saved = true;
        let Some(log) = self
            .tacl
            .maybe_update(iteration)
            .map_err(|e| TrainError::config("curriculum", e))?
        else {
            return Ok(None);
        };
        // The sampled task set of every update, for the figures.
        std::fs::create_dir_all(&dir).map_err(|e| TrainError::io(&dir, e))?;
        let path = dir.join(format!("update_{:04}.json", log.update));
        let body = serde_json::json!({
            "log": &log,
            "trajectories": &log.trajectories,
            "difficulties": &log.difficulties,
        });
        crate::runner::write_atomic(&path, &body.to_string())?;
        Ok(Some(serde_json::to_value(&log).unwrap_or_default()))
    }

    fn scalars(&self) -> Vec<(&'static str, f64)> {
        let (s, f) = self.tacl.label_counts();
        vec![
            ("labels_success", s as f64),
            ("labels_failure", f as f64),
            ("curriculum_completion", self.tacl.completion()),
        ]
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let p = dir.join("tacl_state.json");
        let body = serde_json::to_string(&self.tacl.state()).map_err(|e| TrainError::io(&p, e))?;
        std::fs::write(&p, body).map_err(|e| TrainError::io(&p, e))?;
        let w = dir.join(format!("{}.safetensors", self.tacl.model_name()));
        self.tacl
            .save_model(&w)
            .map_err(|e| TrainError::Checkpoint {
                path: w.clone(),
                reason: e.to_string(),
            })
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        load_tacl_state(&mut self.tacl, dir)
    }
}

/// Restores a TACL loop (task set, labels, evaluator weights) from the
/// `tasks/` folder of a checkpoint.
pub fn load_tacl_state(tacl: &mut Tacl, dir: &Path) -> Result<()> {
    let p = dir.join("tacl_state.json");
    let text = std::fs::read_to_string(&p).map_err(|e| TrainError::Checkpoint {
        path: p.clone(),
        reason: e.to_string(),
    })?;
    let s: TaclState = serde_json::from_str(&text).map_err(|e| TrainError::Checkpoint {
        path: p.clone(),
        reason: format!("corrupt: {e}"),
    })?;
    let fitted = s.fitted;
    tacl.restore(s);
    let w = dir.join(format!("{}.safetensors", tacl.model_name()));
    if fitted || w.exists() {
        tacl.load_model(&w).map_err(|e| TrainError::Checkpoint {
            path: w.clone(),
            reason: e.to_string(),
        })?;
    }
    Ok(())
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
}

impl HclTasks {
    /// HCL-E over map-hcl's trajectories (`(trajectory, level, column)`) for
    /// `num_envs` environments; initial levels uniform in 0..=5 (reference
    /// `max_init_terrain_level`).
    pub fn new(
        trajectories: Vec<(Trajectory, u32, usize)>,
        num_envs: usize,
        episode_length_s: f32,
        seed: u64,
    ) -> Result<Self> {
        let levels_n = trajectories.iter().map(|t| t.1 + 1).max().unwrap_or(0);
        let columns = trajectories.iter().map(|t| t.2 + 1).max().unwrap_or(0);
        if levels_n == 0 || columns == 0 {
            return Err(TrainError::config(
                "tasks.source",
                "`hcl` needs map-hcl trajectories (with levels and columns)",
            ));
        }
        let mut grid = vec![vec![None; columns]; levels_n as usize];
        for (t, l, c) in trajectories {
            grid[l as usize][c] = Some(t);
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
        })
    }

    /// Mean level of the environments.
    pub fn mean_level(&self) -> f64 {
        self.levels.iter().map(|&l| l as f64).sum::<f64>() / self.levels.len().max(1) as f64
    }
}

impl TaskSource for HclTasks {
    fn next_task(&mut self, env: usize, task: &mut Task) -> tacl_sim::Result<()> {
        let col = env % self.columns;
        let level = self.levels[env] as usize;
        let t = self.grid[level][col]
            .as_ref()
            .or_else(|| self.grid[level].iter().flatten().next())
            .ok_or_else(|| SimError::Task {
                id: 0,
                env,
                reason: format!("no trajectory at level {level}"),
            })?;
        fill_task(task, t);
        // The id carries the environment's level for the episode end.
        task.id = t.id;
        task.level = Some(level as u32);
        Ok(())
    }
}

impl TrainingTasks for HclTasks {
    fn name(&self) -> &'static str {
        "hcl"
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

    fn scalars(&self) -> Vec<(&'static str, f64)> {
        vec![("terrain_level", self.mean_level())]
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let p = dir.join("hcl_levels.json");
        std::fs::write(&p, serde_json::to_string(&self.levels).unwrap_or_default())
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
        if levels.len() != self.levels.len() {
            return Err(TrainError::Checkpoint {
                path: p,
                reason: format!(
                    "{} levels for {} environments",
                    levels.len(),
                    self.levels.len()
                ),
            });
        }
        self.levels = levels;
        self.started = true;
        Ok(())
    }
}
