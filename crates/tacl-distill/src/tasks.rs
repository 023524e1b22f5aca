//! The task source of a distillation: a method's source on the teacher's
//! map, by default the teacher's own with its state at the teacher
//! checkpoint (a TACL teacher's last task set, HCL-E's levels spread over
//! the distillation's environments), frozen there.

use std::path::Path;

use tacl_curriculum::tacl::UpdateLog;
use tacl_sim::{EpisodeInfo, SegmentOutcome, TaskSource, Trajectory};
use tacl_train::error::{Result, TrainError};
use tacl_train::export::LoadedRun;
use tacl_train::sources::task_source;
use tacl_train::terrain::Terrain;
use tacl_train::{Method, TrainingTasks};

use tacl_student::config::DistillConfig;

/// A source that hands out tasks as it was and never adapts.
struct Frozen(Box<dyn TrainingTasks>);

impl TaskSource for Frozen {
    fn next_task(&mut self, env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        self.0.next_task(env, task)
    }
}

impl TrainingTasks for Frozen {
    fn method(&self) -> Method {
        self.0.method()
    }
    fn reseed(&mut self, seed: u64) {
        self.0.reseed(seed);
    }
    fn observe(&mut self, _segments: &[SegmentOutcome], _episodes: &[EpisodeInfo]) {}
    fn end_iteration(&mut self, _iteration: u64) -> Result<Option<UpdateLog>> {
        Ok(None)
    }
    fn scalars(&self) -> Vec<(&'static str, f64)> {
        self.0.scalars()
    }
    fn save(&self, dir: &Path) -> Result<()> {
        self.0.save(dir)
    }
    fn load(&mut self, dir: &Path) -> Result<()> {
        self.0.load(dir)
    }
    fn draws(&self) -> Result<serde_json::Value> {
        self.0.draws()
    }
    fn set_draws(&mut self, draws: serde_json::Value) -> Result<()> {
        self.0.set_draws(draws)
    }
}

/// The file HCL-E keeps its per-environment levels in.
const HCL_LEVELS: &str = "hcl_levels.json";

/// `levels` of `m` environments spread over `n`: environment `i` takes the
/// level of the teacher's environment `i * m / n`, so the distribution of
/// levels is kept.
pub fn resize_levels(levels: &[u32], n: usize) -> Vec<u32> {
    let m = levels.len();
    if m == 0 {
        return vec![0; n];
    }
    (0..n).map(|i| levels[i * m / n]).collect()
}

/// Loads HCL-E's state of the teacher (`dir`) into `source` for `n`
/// environments, the teacher's levels spread over them.
fn load_resized_levels(
    source: &mut dyn TrainingTasks,
    dir: &Path,
    n: usize,
    out: &Path,
) -> Result<()> {
    let p = dir.join(HCL_LEVELS);
    let text = std::fs::read_to_string(&p).map_err(|e| TrainError::io(&p, e))?;
    let levels: Vec<u32> = serde_json::from_str(&text).map_err(|e| TrainError::Checkpoint {
        path: p.clone(),
        reason: format!("corrupt: {e}"),
    })?;
    let staging = out.join(".teacher-levels");
    std::fs::create_dir_all(&staging).map_err(|e| TrainError::io(&staging, e))?;
    let q = staging.join(HCL_LEVELS);
    let body = serde_json::to_string(&resize_levels(&levels, n)).unwrap_or_default();
    std::fs::write(&q, body).map_err(|e| TrainError::io(&q, e))?;
    let loaded = source.load(&staging);
    let _ = std::fs::remove_dir_all(&staging);
    loaded
}

/// The task source of `cfg` for the teacher `teacher` on `terrain`; a
/// curriculum that adapts writes its records into `out`.
pub fn distill_tasks(
    cfg: &DistillConfig,
    teacher: &LoadedRun,
    terrain: &Terrain,
    out: &Path,
) -> Result<Box<dyn TrainingTasks>> {
    let mut tcfg = teacher.config.clone();
    let method = cfg.tasks.source.unwrap_or(tcfg.tasks.source);
    tcfg.tasks.source = method;
    tcfg.seed = cfg.seed;
    let mut source = task_source(method, &tcfg, terrain, cfg.runner.num_envs, out)?;
    if cfg.tasks.source.is_none() {
        let dir = teacher.checkpoint.join("tasks");
        if method == Method::Hcl && teacher.config.runner.num_envs != cfg.runner.num_envs {
            load_resized_levels(source.as_mut(), &dir, cfg.runner.num_envs, out)?;
        } else {
            source.load(&dir)?;
        }
    }
    Ok(if cfg.tasks.frozen {
        Box::new(Frozen(source))
    } else {
        source
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn levels_spread_over_fewer_or_more_environments() {
        let l = [0, 0, 1, 1, 2, 2, 3, 3];
        assert_eq!(super::resize_levels(&l, 4), [0, 1, 2, 3]);
        assert_eq!(super::resize_levels(&l, 8), l);
        assert_eq!(super::resize_levels(&[5, 7], 4), [5, 5, 7, 7]);
        assert_eq!(super::resize_levels(&[], 2), [0, 0]);
    }
}
